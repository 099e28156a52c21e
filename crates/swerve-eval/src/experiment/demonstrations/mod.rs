//! Any demonstrated motion (Sec. IV-A, IV-E; beyond the paper, which tests straight lines
//! only): the 30 LASA handwriting shapes, real human demonstrations, each learned as a DMP and
//! replayed from its own start to its own goal with obstacles on and beside its path.
//!
//! Each shape (0.2-0.5 m, 2-6 s; `data/lasa/`) is put in 3-D flat (the horizontal plane) and
//! on a plane tilted by [`TILT_DEG`] about the world x axis. Per shape, placement, layout and
//! `Delta` in [`CLEARANCES`], [`DRAWS`] seeded scenes: one obstacle (random semi-axes in
//! [`SEMI_AXES`], random rotation) centred on the demonstrated path at a random arc position
//! in 30-70 % (`on path`), one beside it (its centre off the path across the heading by 0.5-1
//! times its extent plus `Delta`: the path passes within `Delta` without meeting the centre;
//! `off path`), or two on the path at 25-45 % and 55-75 % (`two`). A scene whose start or goal
//! lies within `Delta` of an obstacle is drawn again (no motion can keep `Delta` there).
//!
//! Three planners: the paper's method (decisions across the baseline start -> goal, one
//! shot), swerve with the decisions across the baseline (what the project did before), and
//! swerve (decisions where the pre-planned path passes each obstacle). Measured per scene:
//! the clearance (exact, against the ellipsoids), collisions, arrival (1 mm, at rest, within 3
//! `tau T`), the convergence at `tau T`, the time to arrive (as a multiple of the
//! demonstration's `T`), the overshoot past the goal along the approach, and how far the path
//! strays from the obstacle-free rollout where it is more than `2 Delta` from every obstacle
//! ([`stray`], which also says where along the path). Per shape, with no obstacle: whether
//! the learned primitive settles at its goal once `T` is over ([`settling`]).

pub mod settling;
pub mod stray;

use nalgebra::{Rotation3, Unit, Vector2, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use swerve::action::demonstration::{Demonstration, DemonstrationPlane};
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::planner::{Plan, PlanRequest, Planner, PlannerOptions};

use super::{Context, Experiment, Outcome, max, mean, median, min};
use crate::error::{Error, Result};
use crate::report::{Table, metres};
pub use stray::Stray;

/// The requested clearances `Delta` (m).
pub const CLEARANCES: [f64; 3] = [0.03, 0.05, 0.10];
/// The obstacles' semi-axes range (m).
pub const SEMI_AXES: (f64, f64) = (0.02, 0.08);
/// Scenes per shape, placement, layout and clearance.
pub const DRAWS: usize = 2;
/// The tilted placement's angle about world x (degrees).
pub const TILT_DEG: f64 = 40.0;

/// Where a shape's plane lies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placement {
    /// The horizontal plane.
    Flat,
    /// Tilted by [`TILT_DEG`] about world x.
    Tilted,
}

/// The obstacles of a scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// One, centred on the path.
    OnPath,
    /// One, beside the path.
    OffPath,
    /// Two on the path.
    Two,
}

impl Layout {
    /// All layouts, in report order.
    pub const ALL: [Layout; 3] = [Layout::OnPath, Layout::OffPath, Layout::Two];

    /// Its name in the tables.
    pub fn name(self) -> &'static str {
        match self {
            Layout::OnPath => "on path",
            Layout::OffPath => "off path",
            Layout::Two => "two",
        }
    }
}

/// The planners compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// [`PlannerOptions::paper`].
    Paper,
    /// swerve with its decisions across the baseline.
    Baseline,
    /// swerve.
    Swerve,
}

impl Method {
    /// All methods, in report order.
    pub const ALL: [Method; 3] = [Method::Paper, Method::Baseline, Method::Swerve];

    /// Its name in the tables.
    pub fn name(self) -> &'static str {
        match self {
            Method::Paper => "paper method",
            Method::Baseline => "swerve, baseline decisions",
            Method::Swerve => "swerve",
        }
    }

    /// Its planner options.
    pub fn options(self) -> PlannerOptions {
        match self {
            Method::Paper => PlannerOptions::paper(),
            Method::Baseline => {
                let mut o = PlannerOptions::default();
                o.path_relative = false;
                o
            }
            Method::Swerve => PlannerOptions::default(),
        }
    }
}

/// One learned shape in one placement.
#[derive(Debug, Clone)]
pub struct PlacedShape {
    /// The LASA shape's name.
    pub name: String,
    /// Its placement.
    pub placement: Placement,
    /// The demonstration in 3-D.
    pub demo: Demonstration,
    /// The DMP learned from it.
    pub dmp: Dmp,
}

/// One scene.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Index into the placed shapes.
    pub shape: usize,
    /// The obstacles' layout.
    pub layout: Layout,
    /// The request (the demonstration's own start and goal).
    pub request: PlanRequest,
}

/// What one planner made of one scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// The smallest clearance to any obstacle (m).
    pub clearance: f64,
    /// Whether the path entered an obstacle.
    pub collided: bool,
    /// Whether it arrived.
    pub arrived: bool,
    /// Distance to the goal at `tau T` (m).
    pub convergence: f64,
    /// Arrival time over the demonstration's duration, if it arrived.
    pub arrival: Option<f64>,
    /// Overshoot past the goal along the approach (m; [`swerve::planner::PathMetrics::overshoot`],
    /// a run through the goal and back included).
    pub overshoot: f64,
    /// The largest distance from the obstacle-free rollout of the path's samples more than
    /// `2 Delta` from every obstacle, and where it lies ([`stray`]).
    pub stray: Stray,
}

/// The LASA shapes of `dir` (`*.csv`, sorted by name), each put on both planes and learned.
pub fn placed_shapes(dir: &std::path::Path, params: DmpParams) -> Result<Vec<PlacedShape>> {
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(dir)
        .map_err(|source| Error::Io {
            path: dir.display().to_string(),
            source,
        })?
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(Error::Experiment(format!(
            "{}: no LASA shape (*.csv)",
            dir.display()
        )));
    }
    let tilt = TILT_DEG.to_radians();
    let planes = [
        (Placement::Flat, Vector3::x(), Vector3::y()),
        (
            Placement::Tilted,
            Vector3::x(),
            Vector3::new(0.0, tilt.cos(), tilt.sin()),
        ),
    ];
    let mut shapes = Vec::with_capacity(2 * files.len());
    for path in files {
        let planar = Demonstration::<2>::read_csv(&path)?;
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        for (placement, x, y) in planes {
            let plane = DemonstrationPlane::new(Vector3::new(0.5, 0.0, 0.3), x, y)?;
            let demo = Demonstration::on_plane(&planar, &plane)?;
            let dmp = Dmp::learn(&demo, params)?;
            shapes.push(PlacedShape {
                name: name.clone(),
                placement,
                demo,
                dmp,
            });
        }
    }
    Ok(shapes)
}

/// The point at arc fraction `s` of `points`, with the unit tangent there.
fn at_arc(points: &[Vector3<f64>], s: f64) -> (Vector3<f64>, Vector3<f64>) {
    let lengths: Vec<f64> = points.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
    let total: f64 = lengths.iter().sum();
    let mut run = 0.0;
    for (i, l) in lengths.iter().enumerate() {
        if run + l >= s * total && *l > 0.0 {
            let f = (s * total - run) / l;
            let tangent = (points[i + 1] - points[i]) / *l;
            return (points[i] + (points[i + 1] - points[i]) * f, tangent);
        }
        run += l;
    }
    let n = points.len();
    (points[n - 1], (points[n - 1] - points[n - 2]).normalize())
}

/// A random ellipsoid centred at `center` (semi-axes in [`SEMI_AXES`], random rotation).
fn random_ellipsoid(rng: &mut ChaCha8Rng, center: Vector3<f64>) -> Result<Ellipsoid> {
    let semi = Vector3::from_fn(|_, _| rng.random_range(SEMI_AXES.0..SEMI_AXES.1));
    let axis = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
    let angle = rng.random_range(0.0..std::f64::consts::PI);
    let rotation = match Unit::try_new(axis, 1e-6) {
        Some(a) => Rotation3::from_axis_angle(&a, angle).into_inner(),
        None => nalgebra::Matrix3::identity(),
    };
    Ok(Ellipsoid::new(center, semi, rotation)?)
}

/// A unit vector orthogonal to `tangent`, at a random angle round it.
fn random_across(rng: &mut ChaCha8Rng, tangent: &Vector3<f64>) -> Vector3<f64> {
    let reference = if tangent.z.abs() < 0.9 {
        Vector3::z()
    } else {
        Vector3::x()
    };
    let a = tangent.cross(&reference).normalize();
    let b = tangent.cross(&a);
    let angle = rng.random_range(0.0..std::f64::consts::TAU);
    a * angle.cos() + b * angle.sin()
}

/// The obstacles of one scene of `layout` on the path `points`, or `None` after 20 draws
/// that all put the start or the goal within `clearance` of an obstacle.
fn obstacles(
    rng: &mut ChaCha8Rng,
    points: &[Vector3<f64>],
    layout: Layout,
    clearance: f64,
) -> Result<Option<Vec<Ellipsoid>>> {
    let (start, goal) = (points[0], points[points.len() - 1]);
    for _ in 0..20 {
        let arcs: Vec<f64> = match layout {
            Layout::OnPath | Layout::OffPath => vec![rng.random_range(0.3..0.7)],
            Layout::Two => vec![rng.random_range(0.25..0.45), rng.random_range(0.55..0.75)],
        };
        let mut drawn = Vec::with_capacity(arcs.len());
        for s in arcs {
            let (point, tangent) = at_arc(points, s);
            let mut e = random_ellipsoid(rng, point)?;
            if layout == Layout::OffPath {
                let n = random_across(rng, &tangent);
                let offset = rng.random_range(0.5..1.0) * (e.half_width(&n) + clearance);
                e.center = point + n * offset;
            }
            drawn.push(e);
        }
        let clear = |p: &Vector3<f64>| drawn.iter().all(|e| e.signed_distance(p) > clearance);
        if clear(&start) && clear(&goal) {
            return Ok(Some(drawn));
        }
    }
    Ok(None)
}

/// Every scene of the experiment (seeded; independent of the thread count).
pub fn scenes(shapes: &[PlacedShape], seed: u64) -> Result<Vec<Scene>> {
    let mut all = Vec::new();
    for (shape_index, shape) in shapes.iter().enumerate() {
        let points = shape.demo.positions();
        for (layout_index, layout) in Layout::ALL.into_iter().enumerate() {
            for (k, &clearance) in CLEARANCES.iter().enumerate() {
                for draw in 0..DRAWS {
                    let mut rng = ChaCha8Rng::seed_from_u64(seed);
                    let unit = ((shape_index * 3 + layout_index) * CLEARANCES.len() + k) * DRAWS;
                    rng.set_stream((unit + draw) as u64);
                    let Some(obstacles) = obstacles(&mut rng, points, layout, clearance)? else {
                        continue;
                    };
                    all.push(Scene {
                        shape: shape_index,
                        layout,
                        request: PlanRequest {
                            start: points[0],
                            goal: points[points.len() - 1],
                            requested_clearance: clearance,
                            obstacles,
                            table: None,
                            workspace: None,
                        },
                    });
                }
            }
        }
    }
    Ok(all)
}

/// What `plan` made of `scene`.
pub fn measure_plan(plan: &Plan, scene: &Scene, duration: f64) -> Measured {
    let m = &plan.metrics;
    let delta = scene.request.requested_clearance;
    let stray = stray::measure(
        &plan.modulated.positions,
        &plan.preplanned.positions,
        &scene.request.obstacles,
        delta,
    );
    Measured {
        clearance: m.min_clearance,
        collided: m.collisions > 0,
        arrived: m.arrived,
        convergence: m.convergence,
        arrival: m.arrival_time.map(|t| t / duration),
        overshoot: m.overshoot,
        stray,
    }
}

/// Plans every scene with every method (in parallel; the results in scene order).
pub fn measure(
    ctx: &Context,
    shapes: &[PlacedShape],
    scenes: &[Scene],
) -> Result<Vec<[Measured; 3]>> {
    ctx.progress
        .stage("demonstrations", (scenes.len() * Method::ALL.len()) as u64);
    let measured = scenes
        .par_iter()
        .map(|scene| {
            let shape = &shapes[scene.shape];
            let one = |method: Method| -> Result<Measured> {
                let planner = Planner {
                    dmp: &shape.dmp,
                    predictor: ctx.section_clearance,
                    options: method.options(),
                };
                let plan = planner.plan(&scene.request)?;
                ctx.progress.advance(1);
                Ok(measure_plan(&plan, scene, shape.dmp.duration()))
            };
            Ok([
                one(Method::Paper)?,
                one(Method::Baseline)?,
                one(Method::Swerve)?,
            ])
        })
        .collect::<Result<Vec<_>>>();
    ctx.progress.finish();
    measured
}

/// The summary row of `rows` (one method's results of some scenes) at clearance `delta`.
fn summary(label: Vec<String>, rows: &[Measured], delta: f64) -> Vec<String> {
    let n = rows.len();
    let clearances: Vec<f64> = rows.iter().map(|r| r.clearance).collect();
    let share = |f: &dyn Fn(&Measured) -> bool| rows.iter().filter(|r| f(r)).count();
    let arrivals: Vec<f64> = rows.iter().filter_map(|r| r.arrival).collect();
    let mut row = label;
    row.extend([
        n.to_string(),
        share(&|r| r.collided).to_string(),
        metres(mean(&clearances)),
        metres(min(&clearances)),
        format!(
            "{:.1} %",
            100.0 * share(&|r| r.clearance >= 0.8 * delta) as f64 / n.max(1) as f64
        ),
        format!("{} / {n}", share(&|r| r.arrived)),
        metres(max(&rows.iter().map(|r| r.convergence).collect::<Vec<_>>())),
        format!("{:.2}", median(&arrivals)),
        metres(max(&rows.iter().map(|r| r.overshoot).collect::<Vec<_>>())),
        metres(median(
            &rows.iter().map(|r| r.stray.distance).collect::<Vec<_>>(),
        )),
        metres(max(&rows
            .iter()
            .map(|r| r.stray.distance)
            .collect::<Vec<_>>())),
    ]);
    row
}

/// The table: per method, layout and clearance, then per method over everything.
pub fn table(scenes: &[Scene], measured: &[[Measured; 3]]) -> Table {
    let mut t = Table::new(
        "LASA shapes with obstacles: per method, layout and Delta (flat and tilted planes together)",
        &[
            "method",
            "obstacles",
            "Delta [m]",
            "scenes",
            "collisions",
            "clearance mean [m]",
            "clearance min [m]",
            "clearance >= 0.8 Delta",
            "arrived",
            "convergence at tau T, max [m]",
            "arrival / T, median",
            "overshoot past the goal, max [m]",
            "stray median [m]",
            "stray max [m]",
        ],
    );
    for (m, method) in Method::ALL.into_iter().enumerate() {
        for layout in Layout::ALL {
            for &delta in &CLEARANCES {
                let rows: Vec<Measured> = scenes
                    .iter()
                    .zip(measured)
                    .filter(|(s, _)| s.layout == layout && s.request.requested_clearance == delta)
                    .map(|(_, r)| r[m])
                    .collect();
                let label = vec![
                    method.name().to_string(),
                    layout.name().to_string(),
                    format!("{delta:.2}"),
                ];
                t.push(summary(label, &rows, delta));
            }
        }
    }
    t
}

/// The aggregate over every scene of one method: collisions, share keeping `0.8 Delta`, the
/// mean clearance over `Delta`, arrivals, the largest overshoot and stray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Totals {
    /// Scenes.
    pub scenes: usize,
    /// Scenes with a collision.
    pub collisions: usize,
    /// Share of scenes whose clearance is at least `0.8 Delta`.
    pub kept: f64,
    /// Mean of clearance / `Delta`.
    pub mean_ratio: f64,
    /// Scenes that arrived.
    pub arrived: usize,
    /// Largest overshoot (m).
    pub overshoot: f64,
    /// Largest stray (m).
    pub stray: f64,
}

/// The totals of method `m` over all scenes.
pub fn totals(scenes: &[Scene], measured: &[[Measured; 3]], m: usize) -> Totals {
    let n = scenes.len();
    let rows: Vec<(f64, Measured)> = scenes
        .iter()
        .zip(measured)
        .map(|(s, r)| (s.request.requested_clearance, r[m]))
        .collect();
    Totals {
        scenes: n,
        collisions: rows.iter().filter(|(_, r)| r.collided).count(),
        kept: rows.iter().filter(|(d, r)| r.clearance >= 0.8 * d).count() as f64 / n.max(1) as f64,
        mean_ratio: mean(
            &rows
                .iter()
                .map(|(d, r)| r.clearance / d)
                .collect::<Vec<_>>(),
        ),
        arrived: rows.iter().filter(|(_, r)| r.arrived).count(),
        overshoot: max(&rows.iter().map(|(_, r)| r.overshoot).collect::<Vec<_>>()),
        stray: max(&rows
            .iter()
            .map(|(_, r)| r.stray.distance)
            .collect::<Vec<_>>()),
    }
}

/// Runs the experiment: tables, targets and the figure grid.
pub fn run(ctx: &Context) -> Result<Outcome> {
    let mut outcome = Outcome::new(Experiment::Demonstrations);
    let Some(data) = &ctx.scans else {
        outcome
            .notes
            .push("No data folder (`--scans DIR`): the LASA shapes were skipped.".into());
        return Ok(outcome);
    };
    let shapes = placed_shapes(&data.join("lasa"), *ctx.dmp.params())?;
    let scenes = scenes(&shapes, ctx.seed)?;
    let measured = measure(ctx, &shapes, &scenes)?;
    outcome.table(ctx, "lasa", table(&scenes, &measured))?;
    outcome.table(ctx, "stray", stray::table(&scenes, &measured))?;
    let settling = settling::measure(&shapes)?;
    outcome.table(ctx, "settling", settling::table(&settling))?;
    let swerve = totals(&scenes, &measured, 2);
    outcome.check(
        "0 collisions (swerve)",
        format!("{} of {}", swerve.collisions, swerve.scenes),
        swerve.collisions == 0,
    );
    outcome.check(
        "clearance >= 0.8 Delta in >= 95 % of scenes (swerve)",
        format!("{:.1} %", 100.0 * swerve.kept),
        swerve.kept >= 0.95,
    );
    outcome.check(
        "mean clearance within +-20 % of Delta (swerve)",
        format!("{:.2} Delta", swerve.mean_ratio),
        (swerve.mean_ratio - 1.0).abs() <= 0.2,
    );
    outcome.check(
        "every motion arrives within 3 tau T (swerve)",
        format!("{} of {}", swerve.arrived, swerve.scenes),
        swerve.arrived == swerve.scenes,
    );
    outcome.check(
        "no overshoot past the goal > 5 mm (swerve)",
        format!("{:.1} mm at most", swerve.overshoot * 1e3),
        swerve.overshoot <= 5e-3,
    );
    outcome.check(
        "away from the obstacles (> 2 Delta) within 5 mm of the obstacle-free rollout (swerve)",
        format!("{:.1} mm at most", swerve.stray * 1e3),
        swerve.stray <= 5e-3,
    );
    let worst = settling
        .iter()
        .max_by(|a, b| a.run_through().total_cmp(&b.run_through()));
    if let Some(worst) = worst {
        outcome.check(
            "every primitive settles at its goal after T, no obstacle (run-through <= 5 mm)",
            format!(
                "{:.1} mm at most ({}); {} of {} shapes over 5 mm",
                worst.run_through() * 1e3,
                worst.name,
                settling.iter().filter(|s| s.run_through() > 5e-3).count(),
                settling.len()
            ),
            worst.run_through() <= 5e-3,
        );
    }
    for (m, method) in Method::ALL.into_iter().enumerate().take(2) {
        let t = totals(&scenes, &measured, m);
        outcome.notes.push(format!(
            "{}: {} collisions in {}, {:.1} % keep 0.8 Delta, mean clearance {:.2} Delta, {} arrive.",
            method.name(),
            t.collisions,
            t.scenes,
            100.0 * t.kept,
            t.mean_ratio,
            t.arrived
        ));
    }
    let figure = outcome.figure(ctx, "lasa_grid.png");
    crate::plot::grid::draw_shapes(&figure, &grid_panels(ctx, &shapes)?)?;
    Ok(outcome)
}

/// One panel per flat shape: an obstacle on its path at 50 % (`Delta` = 0.05), the
/// pre-planned and swerve's paths, seen from above.
fn grid_panels(ctx: &Context, shapes: &[PlacedShape]) -> Result<Vec<crate::plot::grid::Panel>> {
    shapes
        .par_iter()
        .filter(|s| s.placement == Placement::Flat)
        .map(|shape| {
            let points = shape.demo.positions();
            let (center, _) = at_arc(points, 0.5);
            let obstacle = Ellipsoid::new(
                center,
                Vector3::new(0.04, 0.03, 0.03),
                nalgebra::Matrix3::identity(),
            )?;
            let request = PlanRequest::new(points[0], points[points.len() - 1], 0.05)
                .obstacles(vec![obstacle]);
            let plan = Planner {
                dmp: &shape.dmp,
                predictor: ctx.section_clearance,
                options: PlannerOptions::default(),
            }
            .plan(&request)?;
            let xy = |p: &Vector3<f64>| Vector2::new(p.x, p.y);
            let outline = (0..48)
                .map(|i| {
                    let a = std::f64::consts::TAU * i as f64 / 48.0;
                    xy(&obstacle.support(&Vector3::new(a.cos(), a.sin(), 0.0)))
                })
                .collect();
            Ok(crate::plot::grid::Panel {
                title: shape.name.clone(),
                preplanned: plan.preplanned.positions.iter().map(xy).collect(),
                modulated: plan.modulated.positions.iter().map(xy).collect(),
                obstacles: vec![outline],
            })
        })
        .collect()
}
