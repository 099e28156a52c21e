//! Obstacles that appear and move while the robot moves (Sec. I's motivating example: an
//! obstacle that "suddenly appears in the middle of a pre-planned trajectory"); beyond the
//! paper, which perceives a static scene once and decides once.
//!
//! Four seeded families of scenes, each on two demonstrations (the default straight line,
//! 1 m in 2.5 s, and the LASA shape [`CURVED_SHAPE`] scaled to a path of [`CURVED_LENGTH`],
//! flat), `Delta` = [`DELTA`], obstacles with random semi-axes in [`SEMI_AXES`] and a random
//! rotation:
//! - **appears**: a still obstacle appears at 20-80 % of the nominal duration, centred on the
//!   pre-planned path ahead of where the system then is (between just clear of it and where
//!   the goal stays clear);
//! - **crosses**: one crosses the path (horizontally, across its heading, from either side)
//!   at a speed in [`SPEEDS`], at 30-70 % of the path's length, reaching it within
//!   [`CROSSING_JITTER`] of the instant the pre-planned motion is there;
//! - **head-on**: one appears (at 0-40 % of the duration) on the path ahead and comes back
//!   along it towards the start at a speed in [`SPEEDS`] (waypoints along the path; it
//!   vanishes at the start);
//! - **several**: 2-3 at once, each crossing or head-on as above.
//!
//! A scene is *feasible* when every obstacle appears at least [`FEASIBLE_AHEAD`] ahead of the
//! system along the pre-planned path and moves at most [`FEASIBLE_SPEED`] (the issue's
//! definition); "ahead" is measured on the pre-planned path, at the obstacle's appearance:
//! from where the system is then to the obstacle's centre (appears, head-on) or to the point
//! where its track crosses the path (crosses).
//!
//! Three methods on the same scenes, perception at [`RATE`] Hz with one frame of latency:
//! swerve online (`ClosedLoopOptions::default()`: prediction on, 5 mm tolerance); the paper's
//! open loop (decided once: [`Planner::plan`] for the obstacles present at `t = 0` where they
//! are then, its modulated path measured against the moving obstacles); and re-deciding at
//! every frame for the obstacles where they are seen (no prediction, tolerance 1 nm). For
//! re-planning from scratch at each frame, what a user might do instead, only the cost is
//! measured: [`Planner::plan`] from the executed position at a few frames, for the obstacles
//! as seen then. The planner is `PlannerOptions::default()` in all three.
//!
//! Every metric is measured against where each obstacle was at each tick
//! ([`moving_path_metrics`]). Timings are wall-clock, on whatever else the machine runs: they
//! vary from run to run and are kept out of the determinism the tests check.

use std::time::Instant;

use nalgebra::{Rotation3, Unit, Vector2, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use swerve::action::coupling::NoCoupling;
use swerve::action::demonstration::{Demonstration, DemonstrationPlane};
use swerve::action::dmp::{Dmp, Motion};
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::geometry::moving::{MovingEllipsoid, ObstacleMotion};
use swerve::planner::{
    ClosedLoopOptions, PlanRequest, Planner, PlannerOptions, Redecision, SimulatedSensor,
    moving_path_metrics, simulate,
};

use super::{Context, Experiment, Outcome, max, mean, median, min};
use crate::error::{Error, Result};
use crate::plot::dynamic::{DynamicFigure, Instant as Snapshot, Panel};
use crate::report::{Table, metres};

/// The requested clearance `Delta` (m).
pub const DELTA: f64 = 0.05;
/// Scenes per family and demonstration when none is asked for: the 1,000 (8,000
/// scenes, three methods each: about 40 s on two shared cores).
pub const DEFAULT_SCENES: usize = 1000;
/// Perception's frame rate (Hz).
pub const RATE: f64 = 30.0;
/// The obstacles' semi-axes range (m).
pub const SEMI_AXES: (f64, f64) = (0.03, 0.08);
/// The moving obstacles' speed range (m/s).
pub const SPEEDS: (f64, f64) = (0.05, 0.3);
/// How far (s) a crossing obstacle's instant on the path may differ from the pre-planned
/// motion's.
pub const CROSSING_JITTER: f64 = 0.25;
/// A feasible scene's obstacles appear at least this far ahead along the path (m).
pub const FEASIBLE_AHEAD: f64 = 0.3;
/// A feasible scene's obstacles move at most this fast (m/s).
pub const FEASIBLE_SPEED: f64 = 0.2;
/// The LASA shape of the curved demonstration.
pub const CURVED_SHAPE: &str = "Trapezoid";
/// The curved demonstration's path length after scaling (m).
pub const CURVED_LENGTH: f64 = 1.0;
/// Scenes (the first of each family and demonstration) whose re-planning cost is timed.
pub const REPLAN_SCENES: usize = 10;
/// Frames timed per such scene (evenly spread over its motion).
pub const REPLAN_FRAMES: usize = 4;

/// A family of scenes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// A still obstacle appears on the path.
    Appears,
    /// One crosses the path.
    Crosses,
    /// One comes head-on along the path.
    HeadOn,
    /// 2-3 moving at once.
    Several,
}

impl Family {
    /// All, in report order.
    pub const ALL: [Family; 4] = [
        Family::Appears,
        Family::Crosses,
        Family::HeadOn,
        Family::Several,
    ];

    /// Its name in the tables.
    pub fn name(self) -> &'static str {
        match self {
            Family::Appears => "appears",
            Family::Crosses => "crosses",
            Family::HeadOn => "head-on",
            Family::Several => "2-3 moving",
        }
    }
}

/// The methods compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// The online loop with prediction.
    Online,
    /// Decided once at the start (the paper's open loop).
    Once,
    /// Re-decided at every frame for the obstacles where they are seen.
    EveryFrame,
}

impl Method {
    /// All, in report order.
    pub const ALL: [Method; 3] = [Method::Online, Method::Once, Method::EveryFrame];

    /// Its name in the tables.
    pub fn name(self) -> &'static str {
        match self {
            Method::Online => "swerve online",
            Method::Once => "decided once (paper)",
            Method::EveryFrame => "every frame, as seen",
        }
    }
}

/// A demonstration with its pre-planned path, which the scenes are drawn along.
#[derive(Debug, Clone)]
pub struct Demonstrated {
    /// Its name in the tables.
    pub name: &'static str,
    /// The primitive.
    pub dmp: Dmp,
    /// Start (world frame).
    pub start: Vector3<f64>,
    /// Goal.
    pub goal: Vector3<f64>,
    /// The obstacle-free rollout: sample times (s).
    pub t: Vec<f64>,
    /// Its positions.
    pub path: Vec<Vector3<f64>>,
    /// The arc length at each position (m).
    pub arc: Vec<f64>,
}

impl Demonstrated {
    /// `dmp` from `start` to `goal`, its pre-planned path rolled out.
    pub fn new(
        name: &'static str,
        dmp: Dmp,
        start: Vector3<f64>,
        goal: Vector3<f64>,
    ) -> Result<Self> {
        let arrival = PlannerOptions::default().arrival;
        let motion = dmp.rollout_arriving(&start, &goal, 1.0, &NoCoupling, &arrival)?;
        let path = motion.trajectory.positions;
        let arc = swerve::geometry::arc_lengths(&path);
        Ok(Self {
            name,
            dmp,
            start,
            goal,
            t: motion.trajectory.t,
            path,
            arc,
        })
    }

    /// The path's length (m).
    pub fn length(&self) -> f64 {
        self.arc.last().copied().unwrap_or(0.0)
    }

    /// The arc length where the pre-planned motion is at time `t`.
    fn arc_at_time(&self, t: f64) -> f64 {
        let i = self.t.partition_point(|&ti| ti <= t).saturating_sub(1);
        self.arc[i.min(self.arc.len() - 1)]
    }

    /// When the pre-planned motion reaches arc length `s`.
    fn time_at_arc(&self, s: f64) -> f64 {
        let i = self.arc.partition_point(|&a| a < s).min(self.t.len() - 1);
        self.t[i]
    }

    /// The point at arc length `s` and the unit tangent there.
    fn at_arc(&self, s: f64) -> (Vector3<f64>, Vector3<f64>) {
        let n = self.path.len();
        let i = self.arc.partition_point(|&a| a < s).clamp(1, n - 1);
        let (a, b) = (self.path[i - 1], self.path[i]);
        let l = self.arc[i] - self.arc[i - 1];
        let f = match l > 0.0 {
            true => ((s - self.arc[i - 1]) / l).clamp(0.0, 1.0),
            false => 0.0,
        };
        let tangent = (b - a).try_normalize(1e-12).unwrap_or_else(Vector3::x);
        (a + (b - a) * f, tangent)
    }
}

/// The two demonstrations: the context's straight line (0 -> 1 m along x) and
/// [`CURVED_SHAPE`] from `lasa` (a folder of planar CSVs), scaled to [`CURVED_LENGTH`] and
/// put on the horizontal plane.
pub fn demonstrations(ctx: &Context, lasa: &std::path::Path) -> Result<Vec<Demonstrated>> {
    let straight = Demonstrated::new(
        "straight",
        ctx.dmp.clone(),
        Vector3::zeros(),
        Vector3::new(1.0, 0.0, 0.0),
    )?;
    let file = lasa.join(format!("{CURVED_SHAPE}.csv"));
    let planar = Demonstration::<2>::read_csv(&file)?;
    let points = planar.positions();
    let length: f64 = points.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    if length.is_nan() || length <= 0.0 {
        return Err(Error::Experiment(format!(
            "{}: the demonstration does not move",
            file.display()
        )));
    }
    let scale = CURVED_LENGTH / length;
    let scaled = Demonstration::<2>::new(
        planar.t().to_vec(),
        points.iter().map(|p| p * scale).collect(),
        None,
        None,
    )?;
    let plane = DemonstrationPlane::new(Vector3::zeros(), Vector3::x(), Vector3::y())?;
    let demo = Demonstration::on_plane(&scaled, &plane)?;
    let dmp = Dmp::learn(&demo, *ctx.dmp.params())?;
    let positions = demo.positions();
    let curved = Demonstrated::new("curved", dmp, positions[0], positions[positions.len() - 1])?;
    Ok(vec![straight, curved])
}

/// One scene.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Its family.
    pub family: Family,
    /// Index into the demonstrations.
    pub demo: usize,
    /// Its draw within the family and demonstration.
    pub draw: usize,
    /// The obstacles.
    pub obstacles: Vec<MovingEllipsoid>,
    /// The smallest distance ahead along the path at which an obstacle appeared (m).
    pub ahead: f64,
    /// The fastest obstacle's speed (m/s).
    pub speed: f64,
}

impl Scene {
    /// Whether the issue counts it feasible.
    pub fn feasible(&self) -> bool {
        self.ahead >= FEASIBLE_AHEAD && self.speed <= FEASIBLE_SPEED
    }
}

/// One drawn obstacle with its distance ahead at appearance and its speed.
struct Drawn {
    obstacle: MovingEllipsoid,
    ahead: f64,
    speed: f64,
}

/// A random ellipsoid centred at `center`: semi-axes in [`SEMI_AXES`], random rotation.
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

/// The farthest arc length an obstacle of largest semi-axis `r` may be centred at on the
/// path with the goal at least `Delta` (and 1 cm) clear of it.
fn last_arc(demo: &Demonstrated, r: f64) -> f64 {
    demo.length() - r - DELTA - 0.01
}

/// Whether the start (at `t = 0`) and the goal (from half the nominal duration to three
/// times it) are more than `Delta` (and 1 cm) from `o`: no motion could keep `Delta` there,
/// and a path may come back near its goal (the arc length alone does not tell).
fn ends_clear(demo: &Demonstrated, o: &MovingEllipsoid) -> bool {
    let far = |e: Option<Ellipsoid>, p: &Vector3<f64>| {
        e.is_none_or(|e| e.signed_distance(p) > DELTA + 0.01)
    };
    let duration = demo.dmp.duration();
    far(o.at(0.0), &demo.start)
        && (0..=50).all(|k| far(o.at(duration * (0.5 + k as f64 / 20.0)), &demo.goal))
}

/// An obstacle appearing on the path at 20-80 % of the duration, or `None` when 20 draws
/// leave no room ahead.
fn appearing(rng: &mut ChaCha8Rng, demo: &Demonstrated) -> Result<Option<Drawn>> {
    for _ in 0..20 {
        let t = rng.random_range(0.2..0.8) * demo.dmp.duration();
        let mut e = random_ellipsoid(rng, Vector3::zeros())?;
        let r = e.semi_axes.max();
        let here = demo.arc_at_time(t);
        let (from, to) = (here + r + 0.01, last_arc(demo, r));
        if from >= to {
            continue;
        }
        let s = rng.random_range(from..to);
        e.center = demo.at_arc(s).0;
        let mut obstacle = MovingEllipsoid::fixed(e);
        obstacle.appears_at = t;
        if !ends_clear(demo, &obstacle) {
            continue;
        }
        return Ok(Some(Drawn {
            obstacle,
            ahead: s - here,
            speed: 0.0,
        }));
    }
    Ok(None)
}

/// An obstacle crossing the path at 30-70 % of its length, from either side, or `None`
/// when 20 draws all come near the start or the goal.
fn crossing(rng: &mut ChaCha8Rng, demo: &Demonstrated) -> Result<Option<Drawn>> {
    for _ in 0..20 {
        let s = rng.random_range(0.3..0.7) * demo.length();
        let (point, tangent) = demo.at_arc(s);
        let across = Vector3::z()
            .cross(&tangent)
            .try_normalize(1e-9)
            .unwrap_or_else(Vector3::y);
        let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let speed = rng.random_range(SPEEDS.0..SPEEDS.1);
        let meets = demo.time_at_arc(s) + rng.random_range(-CROSSING_JITTER..CROSSING_JITTER);
        let velocity = across * (-side * speed);
        let mut obstacle = MovingEllipsoid::fixed(random_ellipsoid(rng, point - velocity * meets)?);
        obstacle.motion = ObstacleMotion::Velocity(velocity);
        if !ends_clear(demo, &obstacle) {
            continue;
        }
        return Ok(Some(Drawn {
            obstacle,
            ahead: s,
            speed,
        }));
    }
    Ok(None)
}

/// An obstacle appearing on the path ahead (at 0-40 % of the duration) and coming back
/// along it to the start, or `None` when 20 draws leave no room ahead.
fn head_on(rng: &mut ChaCha8Rng, demo: &Demonstrated) -> Result<Option<Drawn>> {
    for _ in 0..20 {
        let t = rng.random_range(0.0..0.4) * demo.dmp.duration();
        let speed = rng.random_range(SPEEDS.0..SPEEDS.1);
        let e = random_ellipsoid(rng, Vector3::zeros())?;
        let r = e.semi_axes.max();
        let here = demo.arc_at_time(t);
        let (from, to) = (here + r + 0.01, last_arc(demo, r));
        if from >= to {
            continue;
        }
        let s0 = rng.random_range(from..to);
        // Waypoints every 2 cm of the path, from s0 back to the start.
        let steps = (s0 / 0.02).ceil().max(1.0) as usize;
        let waypoints = (0..=steps)
            .map(|k| {
                let s = s0 * (1.0 - k as f64 / steps as f64);
                (t + (s0 - s) / speed, demo.at_arc(s).0)
            })
            .collect();
        let mut obstacle = MovingEllipsoid::fixed(e);
        obstacle.appears_at = t;
        obstacle.vanishes_at = t + s0 / speed;
        obstacle.motion = ObstacleMotion::Waypoints(waypoints);
        if !ends_clear(demo, &obstacle) {
            continue;
        }
        return Ok(Some(Drawn {
            obstacle,
            ahead: s0 - here,
            speed,
        }));
    }
    Ok(None)
}

/// The obstacles of one scene of `family`, or `None` when no room was found.
fn draw(rng: &mut ChaCha8Rng, demo: &Demonstrated, family: Family) -> Result<Option<Vec<Drawn>>> {
    Ok(match family {
        Family::Appears => appearing(rng, demo)?.map(|d| vec![d]),
        Family::Crosses => crossing(rng, demo)?.map(|d| vec![d]),
        Family::HeadOn => head_on(rng, demo)?.map(|d| vec![d]),
        Family::Several => {
            let n = rng.random_range(2..=3);
            let mut all = Vec::with_capacity(n);
            for _ in 0..n {
                let one = match rng.random_bool(0.5) {
                    true => crossing(rng, demo)?,
                    false => head_on(rng, demo)?,
                };
                let Some(one) = one else { return Ok(None) };
                all.push(one);
            }
            Some(all)
        }
    })
}

/// The `n` scenes of each family and demonstration (seeded per scene: the first `n` of a
/// larger count are the same scenes; independent of the thread count).
pub fn scenes(demos: &[Demonstrated], n: usize, seed: u64) -> Result<Vec<Scene>> {
    let mut all = Vec::with_capacity(Family::ALL.len() * demos.len() * n);
    for (f, family) in Family::ALL.into_iter().enumerate() {
        for (d, demo) in demos.iter().enumerate() {
            for k in 0..n {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream((((f * demos.len() + d) as u64) << 32) + k as u64);
                let Some(drawn) = draw(&mut rng, demo, family)? else {
                    continue;
                };
                all.push(Scene {
                    family,
                    demo: d,
                    draw: k,
                    ahead: drawn.iter().map(|x| x.ahead).fold(f64::INFINITY, f64::min),
                    speed: drawn.iter().map(|x| x.speed).fold(0.0, f64::max),
                    obstacles: drawn.into_iter().map(|x| x.obstacle).collect(),
                });
            }
        }
    }
    Ok(all)
}

/// What one method made of one scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// The smallest clearance to any obstacle where it was at each tick (m).
    pub clearance: f64,
    /// Whether the path entered an obstacle.
    pub collided: bool,
    /// Whether it arrived.
    pub arrived: bool,
    /// When it arrived (s), if it did.
    pub arrival_time: Option<f64>,
    /// How far it went past the goal along its approach (m;
    /// [`swerve::planner::PathMetrics::overshoot`]).
    pub overshoot: f64,
    /// Decisions taken after the start's.
    pub redecisions: usize,
}

/// One scene's results: per method, its measures and its wall-clock time (s; the loop's
/// simulation, or the one plan), and the times (s) of the re-plans from scratch.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneResult {
    /// Per method ([`Method::ALL`]'s order).
    pub measured: [Measured; 3],
    /// Per method, wall-clock seconds.
    pub seconds: [f64; 3],
    /// Seconds of each timed re-plan from scratch (empty for most scenes).
    pub replans: Vec<f64>,
}

/// The request of `demo` (no obstacles: the loop's sensor gives them).
fn request(demo: &Demonstrated) -> PlanRequest {
    PlanRequest {
        start: demo.start,
        goal: demo.goal,
        requested_clearance: DELTA,
        obstacles: Vec::new(),
        table: None,
        workspace: None,
    }
}

fn planner<'a>(
    ctx: &'a Context,
    demo: &'a Demonstrated,
) -> Planner<'a, dyn 'a + swerve::planner::ParameterPredictor + Sync> {
    Planner {
        dmp: &demo.dmp,
        predictor: ctx.section_clearance,
        options: PlannerOptions::default(),
    }
}

/// The measures of `motion` against the scene's obstacles.
fn measured(motion: &Motion, scene: &Scene, demo: &Demonstrated, redecisions: usize) -> Measured {
    let (m, _) = moving_path_metrics(motion, &scene.obstacles, &demo.goal, DELTA);
    Measured {
        clearance: m.min_clearance,
        collided: m.collisions > 0,
        arrived: m.arrived,
        arrival_time: m.arrival_time,
        overshoot: m.overshoot,
        redecisions,
    }
}

/// The closed loop with `options`: its measures, its seconds and its executed motion.
fn closed_loop(
    ctx: &Context,
    demo: &Demonstrated,
    scene: &Scene,
    options: &ClosedLoopOptions,
) -> Result<(Measured, f64, Motion)> {
    let mut sensor = SimulatedSensor::new(&scene.obstacles, RATE)?;
    let started = Instant::now();
    let run = simulate(
        planner(ctx, demo),
        &request(demo),
        &mut sensor,
        scene.obstacles.len(),
        options,
    )?;
    let seconds = started.elapsed().as_secs_f64();
    let m = measured(&run.executed, scene, demo, responses(&run.redecisions));
    Ok((m, seconds, run.executed))
}

/// The re-decisions after the first that answered perception (not a refinement's).
fn responses(redecisions: &[Redecision]) -> usize {
    redecisions.iter().filter(|r| !r.refined).count() - 1
}

/// The paper's open loop: one plan for the obstacles present at `t = 0`.
fn once(ctx: &Context, demo: &Demonstrated, scene: &Scene) -> Result<(Measured, f64)> {
    let request = PlanRequest {
        obstacles: scene.obstacles.iter().filter_map(|o| o.at(0.0)).collect(),
        ..request(demo)
    };
    let started = Instant::now();
    let plan = planner(ctx, demo).plan(&request)?;
    let seconds = started.elapsed().as_secs_f64();
    let dt = demo.dmp.params().dt;
    let len = plan.modulated.len();
    let motion = Motion {
        nominal: ((plan.time_scale * demo.dmp.duration() / dt).round() as usize).min(len - 1),
        arrived: plan.metrics.arrived,
        trajectory: plan.modulated,
    };
    Ok((measured(&motion, scene, demo, 0), seconds))
}

/// The seconds of [`REPLAN_FRAMES`] plans from scratch along `executed`: from its position
/// at evenly spread frames to the goal, for the obstacles there then. A frame whose plan
/// fails (e.g. the position is inside an obstacle) is not timed.
fn replans(ctx: &Context, demo: &Demonstrated, scene: &Scene, executed: &Motion) -> Vec<f64> {
    let trajectory = &executed.trajectory;
    let end = trajectory.t.last().copied().unwrap_or(0.0);
    (1..=REPLAN_FRAMES)
        .filter_map(|k| {
            let t = ((end * k as f64 / (REPLAN_FRAMES + 1) as f64) * RATE).floor() / RATE;
            let i = trajectory
                .t
                .partition_point(|&ti| ti < t)
                .min(trajectory.len() - 1);
            let request = PlanRequest {
                start: trajectory.positions[i],
                obstacles: scene.obstacles.iter().filter_map(|o| o.at(t)).collect(),
                ..request(demo)
            };
            let started = Instant::now();
            let plan = planner(ctx, demo).plan(&request);
            plan.ok().map(|_| started.elapsed().as_secs_f64())
        })
        .collect()
}

/// Runs one scene with every method.
fn run_scene(ctx: &Context, demos: &[Demonstrated], scene: &Scene) -> Result<SceneResult> {
    let demo = &demos[scene.demo];
    let context = |e: Error| {
        Error::Experiment(format!(
            "dynamic: {} scene {} ({}): {e}",
            scene.family.name(),
            scene.draw,
            demo.name
        ))
    };
    let (online, online_s, _) =
        closed_loop(ctx, demo, scene, &ClosedLoopOptions::default()).map_err(context)?;
    let (decided, once_s) = once(ctx, demo, scene).map_err(context)?;
    let mut every = ClosedLoopOptions::default();
    every.predict = false;
    every.tolerance = 1e-9;
    let (seen, seen_s, executed) = closed_loop(ctx, demo, scene, &every).map_err(context)?;
    let replans = match scene.draw < REPLAN_SCENES {
        true => replans(ctx, demo, scene, &executed),
        false => Vec::new(),
    };
    Ok(SceneResult {
        measured: [online, decided, seen],
        seconds: [online_s, once_s, seen_s],
        replans,
    })
}

/// Runs every scene with every method (in parallel; the results in scene order).
pub fn measure(
    ctx: &Context,
    demos: &[Demonstrated],
    scenes: &[Scene],
) -> Result<Vec<SceneResult>> {
    ctx.progress.stage("dynamic", scenes.len() as u64);
    let results = scenes
        .par_iter()
        .map(|scene| {
            let r = run_scene(ctx, demos, scene);
            ctx.progress.advance(1);
            r
        })
        .collect::<Result<Vec<_>>>();
    ctx.progress.finish();
    results
}

/// The summary of one method over some scenes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Scenes.
    pub scenes: usize,
    /// Scenes with a collision.
    pub collisions: usize,
    /// Mean of the clearances (m).
    pub clearance_mean: f64,
    /// Smallest clearance (m).
    pub clearance_min: f64,
    /// Share of scenes whose clearance is at least `0.8 Delta`.
    pub kept: f64,
    /// Share of scenes that arrived.
    pub arrived: f64,
    /// Mean arrival time over those that arrived (s).
    pub arrival_time: f64,
    /// Largest overshoot past the goal (m).
    pub overshoot: f64,
    /// Mean re-decisions per scene.
    pub redecisions: f64,
    /// Median over scenes of the wall-clock time per decision (s): the loop's or plan's
    /// time over its decisions, the start's included.
    pub per_decision: f64,
}

/// The summary of method `m` over `rows`.
pub fn summarise(rows: &[&SceneResult], m: usize) -> Summary {
    let n = rows.len();
    let of = |r: &&SceneResult| r.measured[m];
    let clearances: Vec<f64> = rows.iter().map(|r| of(r).clearance).collect();
    let count = |f: &dyn Fn(&Measured) -> bool| rows.iter().filter(|r| f(&of(r))).count();
    let arrivals: Vec<f64> = rows.iter().filter_map(|r| of(r).arrival_time).collect();
    let per: Vec<f64> = rows
        .iter()
        .map(|r| r.seconds[m] / (of(r).redecisions + 1) as f64)
        .collect();
    let share = |k: usize| k as f64 / n.max(1) as f64;
    Summary {
        scenes: n,
        collisions: count(&|r| r.collided),
        clearance_mean: mean(&clearances),
        clearance_min: min(&clearances),
        kept: share(count(&|r| r.clearance >= 0.8 * DELTA)),
        arrived: share(count(&|r| r.arrived)),
        arrival_time: mean(&arrivals),
        overshoot: max(&rows.iter().map(|r| of(r).overshoot).collect::<Vec<_>>()),
        redecisions: mean(
            &rows
                .iter()
                .map(|r| of(r).redecisions as f64)
                .collect::<Vec<_>>(),
        ),
        per_decision: median(&per),
    }
}

/// The rows of one family, demonstration and feasibility.
fn group<'a>(
    scenes: &[Scene],
    results: &'a [SceneResult],
    family: Family,
    demo: usize,
    feasible: bool,
) -> Vec<&'a SceneResult> {
    scenes
        .iter()
        .zip(results)
        .filter(|(s, _)| s.family == family && s.demo == demo && s.feasible() == feasible)
        .map(|(_, r)| r)
        .collect()
}

/// The table: per family, demonstration, feasibility and method.
pub fn table(demos: &[Demonstrated], scenes: &[Scene], results: &[SceneResult]) -> Table {
    let mut t = Table::new(
        format!(
            "Obstacles that appear and move (Delta = {DELTA} m, perception {RATE} Hz, one frame of latency): per family, demonstration, feasibility and method"
        ),
        &[
            "family",
            "demonstration",
            "feasible",
            "method",
            "scenes",
            "collisions",
            "clearance mean [m]",
            "clearance min [m]",
            "clearance >= 0.8 Delta",
            "arrived",
            "arrival time, mean [s]",
            "overshoot past the goal, max [m]",
            "re-decisions per scene",
            "time per decision, median [ms]",
        ],
    );
    for family in Family::ALL {
        for (d, demo) in demos.iter().enumerate() {
            for feasible in [true, false] {
                let rows = group(scenes, results, family, d, feasible);
                if rows.is_empty() {
                    continue;
                }
                for (m, method) in Method::ALL.into_iter().enumerate() {
                    let s = summarise(&rows, m);
                    t.push(vec![
                        family.name().into(),
                        demo.name.into(),
                        if feasible { "yes" } else { "no" }.into(),
                        method.name().into(),
                        s.scenes.to_string(),
                        s.collisions.to_string(),
                        metres(s.clearance_mean),
                        metres(s.clearance_min),
                        format!("{:.1} %", 100.0 * s.kept),
                        format!("{:.1} %", 100.0 * s.arrived),
                        format!("{:.2}", s.arrival_time),
                        metres(s.overshoot),
                        format!("{:.1}", s.redecisions),
                        format!("{:.3}", s.per_decision * 1e3),
                    ]);
                }
            }
        }
    }
    t
}

/// The cost of re-planning from scratch, per family and demonstration.
pub fn replan_table(demos: &[Demonstrated], scenes: &[Scene], results: &[SceneResult]) -> Table {
    let mut t = Table::new(
        format!(
            "Re-planning from scratch at a frame (Planner::plan from the executed position, obstacles as seen; {REPLAN_FRAMES} frames of each of the first {REPLAN_SCENES} scenes) against swerve online's time per decision"
        ),
        &[
            "family",
            "demonstration",
            "plans timed",
            "re-plan, median [ms]",
            "re-plan per second at 30 Hz [ms]",
            "online, per decision, median [ms]",
        ],
    );
    for family in Family::ALL {
        for (d, demo) in demos.iter().enumerate() {
            let rows: Vec<&SceneResult> = scenes
                .iter()
                .zip(results)
                .filter(|(s, _)| s.family == family && s.demo == d)
                .map(|(_, r)| r)
                .collect();
            let times: Vec<f64> = rows
                .iter()
                .flat_map(|r| r.replans.iter().copied())
                .collect();
            let replan = median(&times);
            t.push(vec![
                family.name().into(),
                demo.name.into(),
                times.len().to_string(),
                format!("{:.3}", replan * 1e3),
                format!("{:.1}", replan * RATE * 1e3),
                format!("{:.3}", summarise(&rows, 0).per_decision * 1e3),
            ]);
        }
    }
    t
}

/// The online method's totals over the feasible scenes: scenes, collisions, share keeping
/// `0.8 Delta`, arrivals.
pub fn feasible_totals(scenes: &[Scene], results: &[SceneResult]) -> Summary {
    let rows: Vec<&SceneResult> = scenes
        .iter()
        .zip(results)
        .filter(|(s, _)| s.feasible())
        .map(|(_, r)| r)
        .collect();
    summarise(&rows, 0)
}

/// Runs the experiment: tables, targets, the figure.
pub fn run(ctx: &Context) -> Result<Outcome> {
    let mut outcome = Outcome::new(Experiment::Dynamic);
    let Some(data) = &ctx.scans else {
        outcome
            .notes
            .push("No data folder (`--scans DIR`): the curved demonstration's LASA shape is missing; skipped.".into());
        return Ok(outcome);
    };
    let demos = demonstrations(ctx, &data.join("lasa"))?;
    let n = ctx.dynamic_scenes;
    let scenes = scenes(&demos, n, ctx.seed)?;
    let results = measure(ctx, &demos, &scenes)?;
    outcome.table(ctx, "dynamic", table(&demos, &scenes, &results))?;
    outcome.table(ctx, "replan", replan_table(&demos, &scenes, &results))?;
    let t = feasible_totals(&scenes, &results);
    outcome.check(
        "feasible scenes: 0 collisions (swerve online)",
        format!("{} of {}", t.collisions, t.scenes),
        t.collisions == 0,
    );
    outcome.check(
        "feasible scenes: clearance >= 0.8 Delta in >= 95 % (swerve online)",
        format!("{:.1} %", 100.0 * t.kept),
        t.kept >= 0.95,
    );
    outcome.check(
        "feasible scenes: every motion arrives (swerve online)",
        format!("{:.1} %", 100.0 * t.arrived),
        t.arrived == 1.0,
    );
    let all: Vec<&SceneResult> = results.iter().collect();
    let every = summarise(&all, 0);
    outcome.check(
        "every scene: no overshoot past the goal > 5 mm (swerve online)",
        format!("{:.1} mm at most", 1e3 * every.overshoot),
        every.overshoot <= 5e-3,
    );
    let feasible = scenes.iter().filter(|s| s.feasible()).count();
    outcome.notes.push(format!(
        "{n} scenes drawn per family and demonstration ({} in all, {feasible} feasible: every obstacle appears >= {FEASIBLE_AHEAD} m ahead along the pre-planned path and moves <= {FEASIBLE_SPEED} m/s); `--scenes N` changes the count.",
        scenes.len()
    ));
    outcome.notes.push(format!(
        "Curved demonstration: LASA {CURVED_SHAPE} scaled to a {CURVED_LENGTH} m path, flat. The decided-once method plans for the obstacles present at t = 0 where they are then; an obstacle that appears later is not in its plan."
    ));
    outcome.notes.push(
        "Online, each re-decision installs the regressor chain's prediction for the section, from the current state, at once; its refinement (check rollouts of the rest of the motion, the requested clearances corrected by the misses, at most two rounds) then runs in slices, 500 integration steps per 5 ms tick (`OnlineAvoidance::refine`), and better decisions replace the chain's when a round ends. The chain, trained on one straight 1 m motion, falls short of Delta on the curved demonstration's bends without it.".into(),
    );
    outcome.notes.push(
        "Times are wall-clock on a shared machine, scenes run in parallel: they vary from run to run. The time per decision is the loop's whole simulation (every control tick included) over its decisions, so it bounds a re-decision's cost from above.".into(),
    );
    let figure = outcome.figure(ctx, "dynamic.png");
    DynamicFigure {
        panels: examples(ctx, &demos, &scenes, &results)?,
    }
    .draw(&figure)?;
    Ok(outcome)
}

/// One example panel per family and demonstration: the first feasible scene, executed by
/// swerve online.
fn examples(
    ctx: &Context,
    demos: &[Demonstrated],
    scenes: &[Scene],
    results: &[SceneResult],
) -> Result<Vec<Panel>> {
    let mut picked = Vec::new();
    for family in Family::ALL {
        for d in 0..demos.len() {
            if let Some((s, r)) = scenes
                .iter()
                .zip(results)
                .find(|(s, _)| s.family == family && s.demo == d && s.feasible())
            {
                picked.push((s, r.measured[0]));
            }
        }
    }
    picked
        .into_par_iter()
        .map(|(scene, m)| panel(ctx, &demos[scene.demo], scene, &m))
        .collect()
}

/// The top view of `scene` executed online.
fn panel(ctx: &Context, demo: &Demonstrated, scene: &Scene, m: &Measured) -> Result<Panel> {
    let (_, _, executed) = closed_loop(ctx, demo, scene, &ClosedLoopOptions::default())?;
    let xy = |p: &Vector3<f64>| Vector2::new(p.x, p.y);
    let trajectory = &executed.trajectory;
    let end = trajectory.t.last().copied().unwrap_or(0.0);
    let tracks = scene
        .obstacles
        .iter()
        .map(|o| {
            (0..=100)
                .map(|k| end * k as f64 / 100.0)
                .filter_map(|t| o.at(t).map(|e| xy(&e.center)))
                .collect()
        })
        .collect();
    let instants = (0..4)
        .map(|k| {
            let t = end * (0.2 + 0.2 * k as f64);
            let i = trajectory
                .t
                .partition_point(|&ti| ti < t)
                .min(trajectory.len() - 1);
            Snapshot {
                time: t,
                system: xy(&trajectory.positions[i]),
                obstacles: scene
                    .obstacles
                    .iter()
                    .filter_map(|o| o.at(t))
                    .map(|e| outline(&e))
                    .collect(),
            }
        })
        .collect();
    Ok(Panel {
        title: format!(
            "{}, {} (clearance {:.3} m)",
            scene.family.name(),
            demo.name,
            m.clearance
        ),
        preplanned: demo.path.iter().map(xy).collect(),
        executed: trajectory.positions.iter().map(xy).collect(),
        tracks,
        instants,
    })
}

/// The top-view silhouette of `e`.
fn outline(e: &Ellipsoid) -> Vec<Vector2<f64>> {
    (0..48)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / 48.0;
            let p = e.support(&Vector3::new(a.cos(), a.sin(), 0.0));
            Vector2::new(p.x, p.y)
        })
        .collect()
}
