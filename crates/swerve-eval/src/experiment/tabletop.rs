//! Table III: table-top scenes seen by the synthetic depth camera, perceived, planned, and
//! measured against the ground truth (Sec. V-D, Figs 1 and 9).
//!
//! Each scene (a regular box, an irregular pile of bottles, six obstacles in clutter) stands
//! on a table whose top is `z = 0`; the end-effector moves from `(0, 0, 0.15)` to
//! `(1, 0, 0.15)`, a straight pre-planned path through the objects. A Kinect-like camera
//! ([`SyntheticCamera::kinect`]) in front of the table renders one noisy, occluded frame; the
//! perception of Sec. V-D turns it into the unified ellipsoids: voxel grid, RANSAC table,
//! Euclidean clusters ([`segment`]), then per cluster the Minkowski dilation by the
//! end-effector's box ([`dilate`]) and the ellipsoid fit of eq. (11) ([`fit_ellipsoid`]).
//! The table plane becomes the route constraint. Both paths are then measured against the
//! TRUE shapes dilated by the end-effector box ([`DilatedSolid`], exact): clearance, collisions,
//! obstacles passed closer than `Delta`, and the lowest height above the table.

use nalgebra::{Matrix3, Vector2, Vector3};
use swerve::action::trajectory::Trajectory;
use swerve::decision::cost_rings::TableConstraint;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::geometry::fit::{FitOptions, fit_ellipsoid};
use swerve::perception::dilation::{EndEffectorBox, dilate};
use swerve::perception::segmentation::{SegmentationOptions, segment};
use swerve::perception::synthetic::{
    Solid, SyntheticCamera, SyntheticScene, TableTop, look_at, render,
};
use swerve::planner::{Plan, PlanRequest, Planner, PlannerOptions};

use super::{Context, Experiment, Outcome};
use crate::error::{Error, Result};
use crate::experiment::novel::plan_figure;
use crate::report::{Table, metres};
use crate::truth::DilatedSolid;

/// The requested clearance (m).
pub const CLEARANCE: f64 = 0.15;
/// Half-extents of the end-effector's box (m): a 6 x 6 x 6 cm gripper.
pub const END_EFFECTOR: [f64; 3] = [0.03, 0.03, 0.03];
/// Height of the start and the goal above the table (m).
pub const HEIGHT: f64 = 0.15;
/// Paper's Table III, modulated path: clearance and convergence per scene.
pub const PAPER_TABLE3: [(f64, f64); 3] = [(0.168, 9.58e-3), (0.163, 4.17e-3), (0.172, 1.29e-2)];
/// Paper's Table III, pre-planned path: collisions and obstacles closer than `Delta`.
pub const PAPER_PREPLANNED: [(usize, usize); 3] = [(1, 1), (1, 1), (2, 5)];

fn cuboid(c: [f64; 3], h: [f64; 3]) -> Solid {
    Solid::Cuboid {
        center: Vector3::from(c),
        half_extents: Vector3::from(h),
        rotation: Matrix3::identity(),
    }
}

/// An upright cylinder standing on the table at `(x, y)`.
fn bottle(x: f64, y: f64, radius: f64, height: f64) -> Solid {
    Solid::Cylinder {
        center: Vector3::new(x, y, height / 2.0),
        radius,
        half_height: height / 2.0,
        rotation: Matrix3::identity(),
    }
}

/// The three scenes of Table III: name, figure of the paper, objects.
pub fn scenes() -> Vec<(&'static str, &'static str, Vec<Solid>)> {
    vec![
        (
            "regular",
            "Fig. 1",
            vec![cuboid([0.5, 0.0, 0.1], [0.08, 0.12, 0.1])],
        ),
        (
            "irregular",
            "Fig. 9c",
            vec![
                bottle(0.47, -0.04, 0.035, 0.22),
                bottle(0.53, 0.02, 0.035, 0.25),
                bottle(0.46, 0.05, 0.03, 0.18),
                bottle(0.55, -0.07, 0.03, 0.16),
            ],
        ),
        (
            "multi-obs",
            "Fig. 9b",
            vec![
                cuboid([0.22, 0.03, 0.06], [0.04, 0.05, 0.06]),
                bottle(0.38, -0.12, 0.03, 0.2),
                cuboid([0.52, 0.14, 0.05], [0.05, 0.04, 0.05]),
                bottle(0.6, -0.02, 0.035, 0.24),
                cuboid([0.78, -0.1, 0.07], [0.05, 0.06, 0.07]),
                bottle(0.82, 0.16, 0.03, 0.14),
            ],
        ),
    ]
}

/// What the pipeline saw and the plan made from it.
#[derive(Debug, Clone)]
pub struct Perceived {
    /// The unified ellipsoids (one per cluster).
    pub obstacles: Vec<Ellipsoid>,
    /// The table constraint from the fitted plane.
    pub table: TableConstraint,
    /// Points of the frame (world) and their segmentation labels, for the figure.
    pub cloud: (Vec<Vector3<f64>>, Vec<u32>),
}

/// Renders `objects` on the table from the camera and perceives the frame.
pub fn perceive(objects: &[Solid], seed: u64) -> Result<Perceived> {
    let scene = SyntheticScene {
        table: Some(TableTop {
            center: Vector3::new(0.5, 0.0, 0.0),
            half_extents: Vector2::new(0.75, 0.5),
            rotation: Matrix3::identity(),
        }),
        objects: objects.to_vec(),
    };
    let eye = Vector3::new(0.5, -0.9, 0.75);
    let pose = look_at(&eye, &Vector3::new(0.5, 0.0, 0.05), &Vector3::z())?;
    let frame = render(&scene, &SyntheticCamera::kinect(pose, seed))?;
    let world = frame.cloud.transformed(&frame.camera_pose);
    let points = world.points().to_vec();
    let options = SegmentationOptions::default();
    let seg = segment(&points, &eye, &options)?;
    let plane = seg
        .table
        .ok_or_else(|| Error::Experiment("no table found in the synthetic frame".into()))?;
    let ee = EndEffectorBox::axis_aligned(Vector3::from(END_EFFECTOR));
    let obstacles = seg
        .clusters
        .iter()
        .map(|cluster| {
            let pts: Vec<Vector3<f64>> = cluster.iter().map(|&i| points[i as usize]).collect();
            let dilated = dilate(&pts, &ee, options.voxel_size)?;
            Ok(fit_ellipsoid(&dilated, &FitOptions::default())?.ellipsoid)
        })
        .collect::<Result<Vec<_>>>()?;
    // normal . p + offset = 0 is the plane; the constraint's surface is normal . p = -offset.
    let table = TableConstraint::new(plane.normal, -plane.offset, END_EFFECTOR[2])?;
    Ok(Perceived {
        obstacles,
        table,
        cloud: (points, seg.labels),
    })
}

/// Metrics of a path against the ground truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthMetrics {
    /// Minimum exact signed distance to any dilated true solid (m).
    pub clearance: f64,
    /// Distance of the final position to the goal (m).
    pub convergence: f64,
    /// True solids entered.
    pub collisions: usize,
    /// True solids passed closer than `Delta`.
    pub below_clearance: usize,
    /// Lowest height of the end-effector's reference point above the true table top (m).
    pub lowest: f64,
}

/// Measures `traj` against the dilated true solids.
pub fn truth_metrics(
    traj: &Trajectory,
    truth: &[DilatedSolid],
    goal: &Vector3<f64>,
) -> TruthMetrics {
    let per: Vec<f64> = truth
        .iter()
        .map(|s| {
            traj.positions
                .iter()
                .map(|p| s.signed_distance(p))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    TruthMetrics {
        clearance: per.iter().copied().fold(f64::INFINITY, f64::min),
        convergence: traj
            .final_position()
            .map_or(f64::INFINITY, |p| (p - goal).norm()),
        collisions: per.iter().filter(|&&d| d <= 0.0).count(),
        below_clearance: per.iter().filter(|&&d| d < CLEARANCE).count(),
        lowest: traj
            .positions
            .iter()
            .map(|p| p.z)
            .fold(f64::INFINITY, f64::min),
    }
}

/// One scene's results.
#[derive(Debug, Clone)]
pub struct SceneResult {
    /// Its name.
    pub name: &'static str,
    /// Objects perceived.
    pub perceived: Perceived,
    /// The plan of each method (`[paper, refined]`).
    pub plans: [Plan; 2],
    /// Pre-planned path against the truth.
    pub preplanned: TruthMetrics,
    /// Modulated paths against the truth (`[paper, refined]`).
    pub modulated: [TruthMetrics; 2],
}

/// Runs one scene through perception and both planners.
pub fn run_scene(
    ctx: &Context,
    name: &'static str,
    objects: &[Solid],
    seed: u64,
) -> Result<SceneResult> {
    let perceived = perceive(objects, seed)?;
    let truth = objects
        .iter()
        .map(|s| DilatedSolid::new(*s, Vector3::from(END_EFFECTOR)))
        .collect::<Result<Vec<_>>>()?;
    let request = PlanRequest {
        start: Vector3::new(0.0, 0.0, HEIGHT),
        goal: Vector3::new(1.0, 0.0, HEIGHT),
        clearance: CLEARANCE,
        obstacles: perceived.obstacles.clone(),
        table: Some(perceived.table),
        workspace: None,
    };
    let plan = |options| {
        Planner {
            dmp: &ctx.dmp,
            predictor: ctx.section_clearance,
            options,
        }
        .plan(&request)
    };
    let plans = [
        plan(PlannerOptions::paper())?,
        plan(PlannerOptions::default())?,
    ];
    let preplanned = truth_metrics(&plans[0].preplanned, &truth, &request.goal);
    let modulated = [
        truth_metrics(&plans[0].modulated, &truth, &request.goal),
        truth_metrics(&plans[1].modulated, &truth, &request.goal),
    ];
    Ok(SceneResult {
        name,
        perceived,
        plans,
        preplanned,
        modulated,
    })
}

/// Runs Table III.
pub fn run(ctx: &Context) -> Result<Outcome> {
    let mut out = Outcome::new(Experiment::Tabletop);
    let mut t = Table::new(
        format!(
            "Table III: pre-planned (pp.) and modulated (mod.) paths against the true shapes dilated by the end-effector box (Delta = {CLEARANCE} m)"
        ),
        &[
            "scene",
            "path",
            "obstacles seen",
            "clearance [m]",
            "convergence [m]",
            "collisions & Delta < 0.15",
            "lowest z above table [m]",
            "paper",
        ],
    );
    let all = scenes();
    ctx.progress.stage("tabletop", all.len() as u64);
    for (k, (name, fig, objects)) in all.iter().enumerate() {
        let r = run_scene(ctx, name, objects, ctx.seed.wrapping_add(k as u64))?;
        let seen = r.perceived.obstacles.len().to_string();
        let (pc, pb) = PAPER_PREPLANNED[k];
        t.push(vec![
            format!("{name} ({fig})"),
            "pp.".into(),
            seen.clone(),
            metres(r.preplanned.clearance),
            metres(r.preplanned.convergence),
            format!(
                "{} & {}",
                r.preplanned.collisions, r.preplanned.below_clearance
            ),
            metres(r.preplanned.lowest),
            format!("fail, fail, {pc} & {pb}"),
        ]);
        let (pcl, pcv) = PAPER_TABLE3[k];
        for (m, label) in ["mod. (paper method)", "mod. (swerve refined)"]
            .into_iter()
            .enumerate()
        {
            let mm = r.modulated[m];
            t.push(vec![
                format!("{name} ({fig})"),
                label.into(),
                seen.clone(),
                metres(mm.clearance),
                metres(mm.convergence),
                format!("{} & {}", mm.collisions, mm.below_clearance),
                metres(mm.lowest),
                format!("{}, {}, 0 & 0", metres(pcl), metres(pcv)),
            ]);
            out.check(
                format!("{name}, {label}: collision-free with clearance >= 0.15 m against the true shapes"),
                format!("clearance {} m, {} collisions", metres(mm.clearance), mm.collisions),
                mm.collisions == 0 && mm.clearance >= CLEARANCE,
            );
        }
        out.check(
            format!("{name}: the pre-planned path collides"),
            format!("{} collisions", r.preplanned.collisions),
            r.preplanned.collisions > 0,
        );
        let title = format!(
            "Table III {name} ({fig}): perceived unified ellipsoids, pre-planned (blue) and modulated (red, refined)"
        );
        let mut fig_scene = plan_figure(title, &r.plans[1]);
        fig_scene.table_z = Some(0.0);
        fig_scene.draw(&out.figure(ctx, &format!("{name}.png")))?;
        let (points, labels) = &r.perceived.cloud;
        let finite: Vec<usize> = (0..points.len())
            .filter(|&i| points[i].iter().all(|c| c.is_finite()))
            .step_by(4)
            .collect();
        let pts: Vec<Vector3<f64>> = finite.iter().map(|&i| points[i]).collect();
        let lbl: Vec<u32> = finite.iter().map(|&i| labels[i]).collect();
        let cloud_path = out.figure(ctx, &format!("{name}_cloud.png"));
        crate::plot::cloud::draw_segmented_cloud(
            &cloud_path,
            &pts,
            &lbl,
            &r.perceived.obstacles,
            &Vector3::z(),
            (1200, 550),
        )
        .map_err(|e| Error::Plot {
            path: cloud_path.display().to_string(),
            why: e.to_string(),
        })?;
        ctx.progress.advance(1);
    }
    ctx.progress.finish();
    out.table(ctx, "table3", t)?;
    out.notes.push(format!(
        "One synthetic Kinect frame per scene (camera at (0.5, -0.9, 0.75) looking at the table, depth noise 1.5e-3 z^2), default segmentation, end-effector box {:?} m (edges), robust ellipsoid fit; table top z = 0, start and goal {HEIGHT} m above it.",
        END_EFFECTOR.map(|h| 2.0 * h)
    ));
    Ok(out)
}
