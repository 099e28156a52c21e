//! Tests of the scene figure: its frames, ranges and drawing.

use super::*;
use crate::plot::palette::MODULATED;
use swerve::decision::cost_rings::TableConstraint;
use swerve::decision::regressor_chain::CouplingParameters;
use swerve::planner::{ParameterPredictor, PlanRequest, Planner, PlannerOptions};

struct Fixed;
impl ParameterPredictor for Fixed {
    fn predict(&self, _: swerve::decision::Section, _: f64) -> swerve::Result<CouplingParameters> {
        Ok(CouplingParameters {
            alpha: 1000.0,
            psi: 1.0,
            kappa: 30.0,
        })
    }
}

/// The scene: start and goal far from the world's origin, the baseline along
/// neither axis, an obstacle on the way and a table under it.
fn plan() -> Plan {
    let start = Vector3::new(0.67, -0.19, 0.14);
    let goal = Vector3::new(0.40, 0.20, 0.17);
    let request = PlanRequest {
        start,
        goal,
        requested_clearance: 0.05,
        obstacles: vec![
            Ellipsoid::axis_aligned((start + goal) / 2.0, Vector3::new(0.04, 0.05, 0.06)).unwrap(),
        ],
        table: Some(TableConstraint::new(Vector3::z(), -0.02, 0.01).unwrap()),
        workspace: None,
    };
    let dmp = swerve::action::dmp::Dmp::straight_line(Default::default()).unwrap();
    Planner {
        dmp: &dmp,
        predictor: &Fixed,
        options: PlannerOptions::default(),
    }
    .plan(&request)
    .unwrap()
}

fn inside(range: (f64, f64), v: f64) -> bool {
    range.0 < v && v < range.1
}

#[test]
fn world_ranges_contain_the_scene_s_world_coordinates() {
    let plan = plan();
    let fig = SceneFigure::from_plan(&plan, "t", FigureOptions::default());
    assert_eq!(fig.frame, DrawFrame::World);
    let world = [
        Vector3::new(0.67, -0.19, 0.14),
        Vector3::new(0.40, 0.20, 0.17),
        plan.obstacles[0].ellipsoid.center,
    ];
    let (top_x, top_y) = fig.panel_ranges(0, 1, 1.2);
    let side = fig.side_axis();
    let (side_h, side_z) = fig.panel_ranges(side, 2, 1.2);
    for p in &world {
        assert!(
            inside(top_x, p.x) && inside(top_y, p.y),
            "{p:?} {top_x:?} {top_y:?}"
        );
        assert!(inside(side_h, p[side]) && inside(side_z, p.z), "{p:?}");
    }
    // The baseline runs more along y than along x: the side view is y-z.
    assert_eq!(side, 1);
    // The obstacle's whole extent, the table's height and the detour point are in view.
    let e = &plan.obstacles[0].ellipsoid;
    assert!(side_z.0 < 0.02 && side_z.1 > e.center.z + e.semi_axes.z);
    for m in &fig.markers {
        assert!(
            inside(top_x, m.x) && inside(top_y, m.y) && inside(side_z, m.z),
            "{m:?}"
        );
    }
    // Equal scales: the spans keep the plot's aspect.
    assert!(((top_x.1 - top_x.0) / (top_y.1 - top_y.0) - 1.2).abs() < 1e-9);
    // The 3-D cube holds them too.
    let (c, s) = fig.cube();
    for p in &world {
        assert!(((p - c).abs().max()) < s / 2.0, "{p:?}");
    }
    assert_eq!(fig.frame.axis_label(0), "world x [m]");
}

#[test]
fn the_local_frame_puts_the_start_at_the_origin() {
    let plan = plan();
    let fig = SceneFigure::from_plan(
        &plan,
        "t",
        FigureOptions {
            frame: DrawFrame::Local,
            view: None,
        },
    );
    let start = fig.start.unwrap();
    assert!(start.norm() < 1e-12, "{start:?}");
    let first = fig.paths[1].points[0];
    assert!(first.norm() < 1e-9, "{first:?}");
    let goal = fig.goal.unwrap();
    let length = (Vector3::new(0.40, 0.20, 0.17) - Vector3::new(0.67, -0.19, 0.14)).norm();
    assert!(
        (goal - Vector3::new(length, 0.0, 0.0)).norm() < 0.01,
        "{goal:?}"
    );
    assert_eq!(fig.side_axis(), 0);
    assert!(
        fig.frame
            .axis_label(0)
            .starts_with("local x (start -> goal)")
    );
    // The detour points are the planner's own (local) ones.
    let detours: Vec<_> = plan
        .obstacles
        .iter()
        .filter_map(|o| o.route.as_ref().map(|r| r.detour))
        .collect();
    assert_eq!(fig.markers, detours);
    // The table is where the plan puts it under the start.
    let t = fig.table.unwrap();
    let under = plan.table_height_under_start().unwrap();
    assert!((t.height_at(0.0, 0.0).unwrap() - under).abs() < 1e-12);
    // The default view looks along local y.
    let v = fig.view_3d();
    assert!((v.azimuth + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
}

#[test]
fn world_and_local_figures_are_the_same_scene() {
    let plan = plan();
    let world = SceneFigure::from_plan(&plan, "t", FigureOptions::default());
    let local = SceneFigure::from_plan(
        &plan,
        "t",
        FigureOptions {
            frame: DrawFrame::Local,
            view: None,
        },
    );
    for (w, l) in world.markers.iter().zip(&local.markers) {
        assert!((plan.frame.to_local_point(w) - l).norm() < 1e-12);
    }
    let (w, l) = (&world.ellipsoids[0], &local.ellipsoids[0]);
    assert!((plan.frame.to_local_point(&w.center) - l.center).norm() < 1e-12);
    let (wt, lt) = (world.table.unwrap(), local.table.unwrap());
    let p = Vector3::new(0.5, 0.1, 0.02);
    let q = plan.frame.to_local_point(&p);
    assert!((wt.normal.dot(&p) + wt.offset - (lt.normal.dot(&q) + lt.offset)).abs() < 1e-12);
}

#[test]
fn draws_png_and_svg_with_content() {
    let dir = std::env::temp_dir().join(format!("swerve-scene-figure-{}", std::process::id()));
    let mut fig = SceneFigure::from_plan(&plan(), "test", FigureOptions::default());
    fig.paths.push(PathLayer {
        label: "third".into(),
        points: vec![Vector3::new(0.5, 0.0, 0.1), Vector3::new(0.6, 0.1, 0.1)],
        color: MODULATED,
    });
    fig.draw(&dir.join("scene.png")).unwrap();
    let bytes = std::fs::read(dir.join("scene.png")).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    assert!(
        bytes.len() > 20_000,
        "a PNG of {} bytes has no content",
        bytes.len()
    );
    fig.draw(&dir.join("scene.svg")).unwrap();
    let svg = std::fs::read_to_string(dir.join("scene.svg")).unwrap();
    for text in ["modulated", "world x [m]", "detour points", "3-D view"] {
        assert!(svg.contains(text), "no `{text}` in the SVG");
    }
    if std::env::var_os("SWERVE_KEEP_FIGURES").is_none() {
        std::fs::remove_dir_all(&dir).ok();
    }
}
