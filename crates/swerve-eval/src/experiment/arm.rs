//! The arm, not only the hand (beyond the paper, whose conclusion names the robot's links as
//! what is left): Table III's three scenes and the demo, executed by a Franka Emika Panda
//! (`crates/swerve-arm/panda/`), and 1,000 random table-top scenes.
//!
//! The Panda stands on the table [`BASE_DISTANCE`] from the reach's line, on the side away
//! from the objects' centroid, facing them, its hand pointing down as in its SRDF's `ready`
//! pose and held so. The dilation's end-effector box (Sec. IV-B) is the hand's collision
//! geometry ([`HandBox`]: 0.25 x 0.10 x 0.138 m) instead of a box set by hand, and the path is
//! planned for that box's centre, which the inverse kinematics tracks. The arm's own base
//! column is one more obstacle of the hand's path (left to itself, the planner routes the
//! hand through the robot's base). Each modulated path is followed tick by tick
//! ([`swerve_arm::follow`]), with and without the null-space avoidance of the links; a path
//! whose speed (up to ~1 m/s) exceeds a joint's velocity limit is slowed by the first factor
//! of `TIME_SCALES` that the joints allow (the geometric path unchanged), and the factor
//! reported.
//!
//! - **Table III and the demo**: each scene as [`super::tabletop`] builds it (one synthetic
//!   Kinect frame, the perception pipeline), the arm's start and goal being the box centre's.
//!   The avoidance pushes the links from the ellipsoids fitted to each object's own points
//!   (not the unified ellipsoids the plan avoids: those are dilated by the hand's box, which
//!   the links are not, and a link next to the hand lies deep inside them, so the push would
//!   saturate the joints instead of steering the elbow); the clearances are
//!   measured against the TRUE solids (their surfaces sampled every 5 mm, every 4th tick):
//!   the end-effector box (as in Table III) and every link's capsules. The table clearance
//!   leaves out the base column, which stands on the table.
//! - **Random scenes**: 1-4 upright ellipsoids standing on the table between a start and a
//!   goal 0.12 m above it, within the Panda's reach; planned with the objects dilated by the
//!   hand's box (the same dilation and fit as `swerve plan`), the avoidance and the clearances
//!   on the objects themselves (exact capsule-ellipsoid distances). Reported: the share of
//!   scenes whose links all keep at least `Delta / 2` from every object, with and without the
//!   null-space avoidance, and which links come closest.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use swerve::action::dmp::Dmp;
use swerve::action::trajectory::Trajectory;
use swerve::decision::cost_rings::TableConstraint;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::perception::dilation::EndEffectorBox;
use swerve::perception::pipeline::{PerceptionOptions, perceive};
use swerve::perception::synthetic::{Solid, SyntheticFrame};
use swerve::planner::{ParameterPredictor, Plan, PlanRequest, Planner, PlannerOptions};
use swerve::scene::dilate_ellipsoid;
use swerve_arm::clearance::Table;
use swerve_arm::follow::{ArmMotion, FollowOptions, follow};
use swerve_arm::hand::HandBox;
use swerve_arm::ik::{IkOptions, Unreachable};
use swerve_arm::kinematics::Kinematics;
use swerve_arm::model::{Capsule, JointVector, Robot};

use super::{Context, Experiment, Outcome};
use crate::demo::{TabletopTask, demo_task};
use crate::error::{Error, Result};
use crate::plot::arm::{ArmFigure, ArmPose};
use crate::report::{Table as Report, metres};
use crate::truth::{box_clearance, contains, surface_samples};

/// How far the base stands from the reach's line `y = 0` (m), on the table: on the side
/// away from the objects' centroid, facing them.
pub const BASE_DISTANCE: f64 = 0.42;
/// Random table-top scenes.
pub const RANDOM_SCENES: usize = 1000;
/// The requested clearance of the random scenes (m), as Table III's.
pub const CLEARANCE: f64 = 0.15;
/// The factors by which a path is slowed for the arm, tried in order until no joint meets
/// its velocity limit (the planner's paths reach ~1 m/s, more than the folded arm allows
/// near its base).
const TIME_SCALES: [f64; 4] = [1.0, 1.5, 2.0, 3.0];
/// The planner's options for the hand's path: the defaults without the clearance barrier
/// ([`PlannerOptions::barrier`]). With it, the barrier's turn sends the hand of the demo scene
/// over the arm's own base column (an obstacle of the hand's path here) instead of round
/// the front: the hand keeps its clearance but the arm cannot follow (0.6 m of tracking
/// error, 112 unreachable ticks). The barrier knows no route; until it does, the arm follows
/// the learned terms' path, which Table III's scenes and the demo keep clear.
fn hand_path_options() -> PlannerOptions {
    let mut options = PlannerOptions::default();
    options.barrier = None;
    options
}

/// Radius of the base column's ellipsoid (m): the first links' capsules are 9 cm round.
const COLUMN_RADIUS: f64 = 0.13;
/// Half the height of the base column's ellipsoid (m), from the table to the shoulder.
const COLUMN_HALF_HEIGHT: f64 = 0.22;
/// Spacing of the true solids' surface samples (m).
const SAMPLE_SPACING: f64 = 0.005;
/// Every how many ticks the true-solid clearance is measured.
const TRUTH_STRIDE: usize = 4;

/// The Panda standing on the table at `(0, side * BASE_DISTANCE, 0)` facing the line
/// `y = 0` (`side` is -1 or +1).
pub fn panda_on_table(side: f64) -> Result<Robot> {
    let base = Isometry3::from_parts(
        Translation3::new(0.0, side * BASE_DISTANCE, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -side * std::f64::consts::FRAC_PI_2),
    );
    Ok(swerve_arm::panda::panda()?.with_base(base))
}

/// The side of the base for objects centred at `centres`: away from their centroid's `y`
/// (-1 on a tie).
fn base_side(centres: impl Iterator<Item = Vector3<f64>>) -> usize {
    let (sum, n) = centres.fold((0.0, 0usize), |(s, n), c| (s + c.y, n + 1));
    usize::from(n > 0 && sum / (n as f64) < 0.0)
}

/// The arm's set-up: the robot, its `ready` pose, the held orientation and the hand's box.
pub(crate) struct Arm {
    pub(crate) robot: Robot,
    ready: JointVector,
    rotation: UnitQuaternion<f64>,
    hand: HandBox,
    /// The arm's own base column as an obstacle of the hand's path, dilated by the hand's
    /// box like every obstacle: an upright ellipsoid round the capsules of the base link and
    /// the first two links (up to the shoulder), so the planner keeps the hand off it.
    column: Ellipsoid,
}

impl Arm {
    /// The Panda on the table at `(0, side * BASE_DISTANCE, 0)`, set up as the module says.
    pub(crate) fn new(side: f64) -> Result<Self> {
        let robot = panda_on_table(side)?;
        let ready = robot.named_pose("ready")?;
        let mut k = Kinematics::new(&robot);
        k.update(&ready);
        let rotation = k.tcp().rotation;
        let hand = HandBox::of(&robot)?;
        let base = robot.base.translation.vector;
        let raw = Ellipsoid::axis_aligned(
            Vector3::new(base.x, base.y, base.z + COLUMN_HALF_HEIGHT),
            Vector3::new(COLUMN_RADIUS, COLUMN_RADIUS, COLUMN_HALF_HEIGHT + 0.05),
        )?;
        let column = dilate_ellipsoid(&raw, &hand.end_effector_box(&rotation))?;
        Ok(Self {
            robot,
            ready,
            rotation,
            hand,
            column,
        })
    }

    /// The hand's box as the world-aligned half-extents the table-top tasks take.
    pub(crate) fn half_extents(&self) -> Vector3<f64> {
        self.hand.world_half_extents(&self.rotation)
    }

    fn options(&self, avoidance: bool) -> FollowOptions {
        let ik = IkOptions::default().with_tool(self.hand.center);
        let mut o = FollowOptions::default().with_ik(if avoidance {
            ik
        } else {
            ik.without_avoidance()
        });
        o.orientation = Some(self.rotation);
        o
    }

    /// Follows `path`, slowed by the first of [`TIME_SCALES`] at which no joint hits its
    /// velocity limit (the geometric path unchanged, its time stamps stretched); returns the
    /// motion and the factor.
    fn follow(
        &self,
        path: &Trajectory,
        obstacles: &[Ellipsoid],
        table: &Table,
        avoidance: bool,
    ) -> Result<(ArmMotion, f64)> {
        let mut last = None;
        for &scale in &TIME_SCALES {
            let slowed = Trajectory {
                t: path.t.iter().map(|t| t * scale).collect(),
                positions: path.positions.clone(),
                velocities: path.velocities.iter().map(|v| v / scale).collect(),
            };
            let m = follow(
                &self.robot,
                &slowed,
                &self.ready,
                obstacles,
                Some(table),
                &self.options(avoidance),
            )?;
            let too_fast = m
                .unreachable
                .iter()
                .any(|(_, u)| matches!(u, Unreachable::VelocityLimit { .. }));
            last = Some((m, scale));
            if !too_fast {
                break;
            }
        }
        last.ok_or_else(|| Error::Experiment("no time scale to try".into()))
    }

    /// The capsules at joint values `q`, in the world.
    pub(crate) fn pose(&self, q: &JointVector) -> ArmPose {
        let mut k = Kinematics::new(&self.robot);
        k.update(q);
        ArmPose {
            capsules: k.capsules().iter().map(|c| (c.a, c.b, c.radius)).collect(),
            skeleton: k.skeleton().column_iter().map(|c| c.into_owned()).collect(),
        }
    }
}

/// The arm's measures along one executed path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmSummary {
    /// Largest tracking error (m).
    pub position_error: f64,
    /// Largest orientation error (rad).
    pub orientation_error: f64,
    /// Smallest joint-limit margin (rad).
    pub limit_margin: f64,
    /// Largest joint velocity over its limit.
    pub velocity_ratio: f64,
    /// Ticks reported unreachable.
    pub unreachable: usize,
    /// Smallest link clearance to the obstacles (m).
    pub link_clearance: f64,
    /// Smallest link clearance to the table (m; the base column left out).
    pub table_clearance: f64,
    /// The link that came closest to an obstacle.
    pub closest_link: usize,
    /// The factor the path was slowed by.
    pub time_scale: f64,
}

fn summarise(m: &ArmMotion, time_scale: f64, link_clearance: &[f64]) -> ArmSummary {
    let (closest_link, clearance) =
        link_clearance
            .iter()
            .copied()
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |b, (i, c)| if c < b.1 { (i, c) } else { b },
            );
    ArmSummary {
        position_error: m.max_position_error(),
        orientation_error: m.max_orientation_error(),
        limit_margin: m.min_limit_margin(),
        velocity_ratio: m.max_velocity_ratio(),
        unreachable: m.unreachable.len(),
        link_clearance: clearance,
        table_clearance: m.min_table_clearance(),
        closest_link,
        time_scale,
    }
}

fn solid_center(s: &Solid) -> Vector3<f64> {
    match *s {
        Solid::Cuboid { center, .. } | Solid::Cylinder { center, .. } => center,
        Solid::Ellipsoid(e) => e.center,
    }
}

/// A true solid as the clearance measures it: its surface samples and its bounding sphere.
struct TrueSolid {
    solid: Solid,
    samples: Vec<Vector3<f64>>,
    center: Vector3<f64>,
    radius: f64,
}

impl TrueSolid {
    fn new(solid: &Solid) -> Self {
        let samples = surface_samples(solid, SAMPLE_SPACING);
        let center = samples.iter().sum::<Vector3<f64>>() / samples.len().max(1) as f64;
        let radius = samples
            .iter()
            .map(|p| (p - center).norm())
            .fold(0.0, f64::max);
        Self {
            solid: *solid,
            samples,
            center,
            radius,
        }
    }

    /// The capsule's distance to the solid's surface samples, negative when a point of its
    /// axis lies inside the solid; `None` when the bounding sphere shows it beyond `beyond`.
    fn distance(&self, c: &Capsule, beyond: f64) -> Option<f64> {
        if c.axis_distance(&self.center) - self.radius - c.radius > beyond {
            return None;
        }
        let d = self
            .samples
            .iter()
            .map(|p| c.axis_distance(p) - c.radius)
            .fold(f64::INFINITY, f64::min);
        let inside =
            (0..=8).any(|i| contains(&self.solid, &(c.a + (c.b - c.a) * (i as f64 / 8.0))));
        Some(if inside { -d.abs() - c.radius } else { d })
    }
}

/// Per link, the smallest distance of its capsules to the true solids along the motion
/// (every [`TRUTH_STRIDE`]-th tick and the last).
fn truth_clearance(arm: &Arm, m: &ArmMotion, solids: &[TrueSolid]) -> Vec<f64> {
    let mut k = Kinematics::new(&arm.robot);
    let mut out = vec![f64::INFINITY; arm.robot.links.len()];
    for q in m.q.iter().step_by(TRUTH_STRIDE).chain(m.q.last()) {
        k.update(q);
        for (c, capsule) in k.capsules().iter().enumerate() {
            let l = k.capsule_link(c);
            for s in solids {
                if let Some(d) = s.distance(capsule, out[l]) {
                    out[l] = out[l].min(d);
                }
            }
        }
    }
    out
}

/// The objects' own ellipsoids as the camera saw them (the fits to their points, not
/// dilated), in the order of the request's obstacles: what the links keep clear of.
fn seen_objects(task: &TabletopTask, frame: &SyntheticFrame) -> Result<Vec<Ellipsoid>> {
    let mut options = PerceptionOptions::default();
    options.camera_pose = Some(frame.camera_pose);
    options.end_effector = EndEffectorBox::axis_aligned(task.end_effector);
    Ok(perceive(&frame.cloud, &options)?
        .obstacles
        .iter()
        .map(|o| o.raw.ellipsoid)
        .collect())
}

/// One Table III scene (or the demo) executed by the arm, with and without avoidance.
pub(crate) struct SceneRun {
    name: String,
    /// Which of the two bases (index into the arms: -y, +y).
    pub(crate) side: usize,
    /// The end-effector box's clearance to the true solids along the modulated path (m).
    pub(crate) box_clearance: f64,
    /// The box bottom's height above the table along the modulated path (m).
    box_table_clearance: f64,
    /// The objects' own perceived ellipsoids (undilated): what the links keep clear of.
    plan_obstacles: Vec<Ellipsoid>,
    path: Trajectory,
    /// The plan for the hand's box (the base column its last obstacle).
    pub(crate) plan: Plan,
    /// Points the camera saw.
    pub(crate) points: usize,
    /// Without and with the null-space avoidance.
    pub(crate) runs: [(ArmMotion, ArmSummary); 2],
}

/// Plans `task` for the hand's box of the arm on the side away from the objects, follows the
/// modulated path with and without the null-space avoidance and measures both.
pub(crate) fn run_scene<P: ParameterPredictor + ?Sized>(
    dmp: &Dmp,
    predictor: &P,
    arms: &[Arm; 2],
    name: &str,
    task: &TabletopTask,
) -> Result<SceneRun> {
    let side = base_side(task.scene.objects.iter().map(solid_center));
    let arm = &arms[side];
    let task = TabletopTask {
        end_effector: arm.half_extents(),
        ..task.clone()
    };
    let (plan, points, objects) = (|| -> Result<_> {
        let frame = task.render()?;
        let objects = seen_objects(&task, &frame)?;
        let mut request = task.perceive(&frame)?;
        request.obstacles.push(arm.column);
        let plan = Planner {
            dmp,
            predictor,
            options: hand_path_options(),
        }
        .plan(&request)?;
        Ok((
            plan,
            frame
                .cloud
                .points()
                .iter()
                .filter(|p| p.x.is_finite())
                .count(),
            objects,
        ))
    })()
    .map_err(|e| Error::Experiment(format!("arm, scene {name}: {e}")))?;
    let solids: Vec<TrueSolid> = task.scene.objects.iter().map(TrueSolid::new).collect();
    let table = Table::level(task.scene.table.map_or(0.0, |t| t.center.z));
    // The links keep clear of the objects' own ellipsoids: the plan's (the column, last, is
    // the arm's own) are dilated by the hand's box, which a link is always inside of when the
    // hand passes close, so the avoidance would push at full strength all the way.
    let obstacles = objects;
    let path = plan.modulated.clone();
    let half = task.end_effector;
    let box_clearance = solids
        .iter()
        .map(|s| box_clearance(&path.positions, &s.solid, &half))
        .fold(f64::INFINITY, f64::min);
    let box_table_clearance = path
        .positions
        .iter()
        .map(|p| table.height(p) - half.z)
        .fold(f64::INFINITY, f64::min);
    let run = |avoidance| -> Result<(ArmMotion, ArmSummary)> {
        let (m, scale) = arm
            .follow(&path, &obstacles, &table, avoidance)
            .map_err(|e| Error::Experiment(format!("arm, scene {name}: {e}")))?;
        let truth = truth_clearance(arm, &m, &solids);
        let summary = summarise(&m, scale, &truth);
        Ok((m, summary))
    };
    Ok(SceneRun {
        name: name.to_string(),
        side,
        box_clearance,
        box_table_clearance,
        plan_obstacles: obstacles.clone(),
        runs: [run(false)?, run(true)?],
        path,
        plan,
        points,
    })
}

/// One random scene's result: per avoidance setting, the smallest link clearance to the
/// objects and to the table, and whether the path was tracked.
#[derive(Debug, Clone, Copy)]
struct RandomRun {
    links: [f64; 2],
    table: [f64; 2],
    tracked: [bool; 2],
    slowed: [bool; 2],
    /// The link that came closest to an object, per avoidance setting.
    closest: [usize; 2],
    box_clearance: f64,
}

/// A random table-top scene: start, goal and 1-4 standing ellipsoids between them.
fn random_scene(seed: u64, index: u64) -> Result<(Vector3<f64>, Vector3<f64>, Vec<Ellipsoid>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    for _ in 0..1000 {
        let start = Vector3::new(
            rng.random_range(-0.45..-0.3),
            rng.random_range(-0.05..0.1),
            0.12,
        );
        let goal = Vector3::new(
            rng.random_range(0.3..0.45),
            rng.random_range(-0.05..0.1),
            0.12,
        );
        let count = rng.random_range(1..=4usize);
        let mut objects: Vec<Ellipsoid> = Vec::with_capacity(count);
        for _ in 0..count {
            let axes = Vector3::new(
                rng.random_range(0.025..0.07),
                rng.random_range(0.025..0.07),
                rng.random_range(0.04..0.12),
            );
            let u: f64 = rng.random_range(0.3..0.7);
            let along = start + (goal - start) * u;
            let center = Vector3::new(along.x, along.y + rng.random_range(-0.08..0.08), axes.z);
            let e = Ellipsoid::axis_aligned(center, axes)?;
            let apart = objects.iter().all(|o| {
                (o.center.xy() - center.xy()).norm()
                    > o.semi_axes.xy().max() + axes.xy().max() + 0.02
            });
            let clear_ends = e.signed_distance(&start) > 0.2 && e.signed_distance(&goal) > 0.2;
            if apart && clear_ends {
                objects.push(e);
            }
        }
        if objects.len() == count {
            return Ok((start, goal, objects));
        }
    }
    Err(Error::Experiment(format!(
        "random arm scene {index}: no layout after 1,000 draws"
    )))
}

fn run_random(ctx: &Context, arms: &[Arm; 2], index: u64) -> Result<RandomRun> {
    let (start, goal, objects) = random_scene(ctx.seed, index)?;
    let arm = &arms[base_side(objects.iter().map(|e| e.center))];
    let dilation = arm.hand.end_effector_box(&arm.rotation);
    let mut unified = objects
        .iter()
        .map(|e| dilate_ellipsoid(e, &dilation))
        .collect::<swerve::Result<Vec<_>>>()?;
    unified.push(arm.column);
    let half = arm.half_extents();
    let request = PlanRequest {
        start,
        goal,
        requested_clearance: CLEARANCE,
        obstacles: unified,
        table: Some(TableConstraint::new(Vector3::z(), 0.0, half.z)?),
        workspace: None,
    };
    let plan = Planner {
        dmp: &ctx.dmp,
        predictor: ctx.section_clearance,
        options: hand_path_options(),
    }
    .plan(&request)?;
    let table = Table::level(0.0);
    let mut out = RandomRun {
        links: [f64::INFINITY; 2],
        table: [f64::INFINITY; 2],
        tracked: [false; 2],
        slowed: [false; 2],
        closest: [0; 2],
        box_clearance: plan.metrics.min_clearance,
    };
    for (k, avoidance) in [false, true].into_iter().enumerate() {
        let (m, scale) = arm.follow(&plan.modulated, &objects, &table, avoidance)?;
        out.slowed[k] = scale > 1.0;
        out.closest[k] = m
            .min_link_clearance()
            .iter()
            .copied()
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |b, (i, c)| if c < b.1 { (i, c) } else { b },
            )
            .0;
        out.links[k] = m.min_clearance();
        out.table[k] = m.min_table_clearance();
        out.tracked[k] = m.unreachable.is_empty();
    }
    Ok(out)
}

/// The arm at five instants along a run.
fn figure(arm: &Arm, run: &SceneRun, motion: &ArmMotion, title: &str) -> ArmFigure {
    let n = motion.q.len();
    ArmFigure {
        title: title.to_string(),
        poses: (0..5)
            .map(|i| arm.pose(&motion.q[(i * (n - 1)) / 4]))
            .collect(),
        path: run.path.positions.clone(),
        ellipsoids: run.plan_obstacles.clone(),
        table_z: Some(0.0),
    }
}

fn degrees(rad: f64) -> String {
    format!("{:.3}", rad.to_degrees())
}

/// The experiment measured: the two bases, Table III's scenes and the demo, the random scenes.
pub(crate) struct Measured {
    /// The Panda at `-y` and at `+y`.
    arms: [Arm; 2],
    /// Table III's scenes, then the demo.
    scenes: Vec<SceneRun>,
    /// [`RANDOM_SCENES`] random scenes.
    random: Vec<RandomRun>,
}

/// Table III's scenes, the demo and the random scenes, each executed by the arm with and
/// without the null-space avoidance.
pub(crate) fn measure(ctx: &Context) -> Result<Measured> {
    let arms = [Arm::new(-1.0)?, Arm::new(1.0)?];
    let mut tasks: Vec<(String, TabletopTask)> = super::tabletop::tasks(ctx.seed)
        .into_iter()
        .map(|(name, _, task)| (name.to_string(), task))
        .collect();
    tasks.push(("demo".into(), demo_task()));
    ctx.progress.stage("arm scenes", tasks.len() as u64);
    let scenes = tasks
        .par_iter()
        .map(|(name, task)| {
            let r = run_scene(&ctx.dmp, ctx.section_clearance, &arms, name, task);
            ctx.progress.advance(1);
            r
        })
        .collect::<Result<Vec<_>>>()?;
    ctx.progress.finish();
    ctx.progress
        .stage("arm random scenes", RANDOM_SCENES as u64);
    let random = (0..RANDOM_SCENES as u64)
        .into_par_iter()
        .map(|i| {
            let r = run_random(ctx, &arms, i);
            ctx.progress.advance(1);
            r
        })
        .collect::<Result<Vec<_>>>()?;
    ctx.progress.finish();
    Ok(Measured {
        arms,
        scenes,
        random,
    })
}

/// Runs the experiment: `measure`, then `report`.
pub fn run(ctx: &Context) -> Result<Outcome> {
    report(ctx, &measure(ctx)?)
}

/// The tables, figures, checks and notes of `m`.
pub(crate) fn report(ctx: &Context, m: &Measured) -> Result<Outcome> {
    let mut out = Outcome::new(Experiment::Arm);
    let arm = &m.arms[0];
    let mut t = scenes_table(arm);
    for r in &m.scenes {
        push_scene_rows(&mut t, &m.arms, r);
        check_scene(&mut out, r);
        figure(
            &m.arms[r.side],
            r,
            &r.runs[1].0,
            &format!(
                "{}: the Panda at five instants, null-space avoidance on",
                r.name
            ),
        )
        .draw(&out.figure(ctx, &format!("arm_{}.png", r.name)))?;
    }
    out.table(ctx, "arm_scenes", t)?;
    let (t, shares) = random_table(arm, &m.random);
    out.table(ctx, "arm_random", t)?;
    out.check(
        "random scenes: with the null-space avoidance at least as many scenes' links keep >= Delta/2 from the objects as without",
        format!("{:.1} % with, {:.1} % without", shares[1], shares[0]),
        shares[1] >= shares[0],
    );
    let boxes: Vec<f64> = m.random.iter().map(|r| r.box_clearance).collect();
    out.notes.push(format!(
        "The Panda's base on the table {BASE_DISTANCE} m from the reach's line y = 0, on the side away from the objects' centroid, facing them; the hand held pointing down as in `ready`. The arm's own base column (an upright ellipsoid round its first links, dilated by the hand's box) is one more obstacle of the hand's path. The path is planned for the centre of the hand's box ({} m, from the hand's and fingers' capsules), 5.4 cm behind the TCP. The random scenes' modulated paths keep a median {} m between the box and the dilated objects.",
        fmt_box(arm),
        metres(super::median(&boxes))
    ));
    out.notes.push(
        "With the hand's pose held, the Panda's null space is one-dimensional (the elbow's swivel about the shoulder-wrist line): it moves the elbow and the upper arm most, and the wrist (link 6, turned about the hand's axis by joint 7) a few millimetres: in the demo that takes the wrist from 0.9 mm inside the bottle to 5.5 mm clear. The links that come within Delta/2 of an object are mostly the hand, the wrist (links 6-7, wider than the hand: 8 and 7 cm radii) and the forearm's lower end, which the dilation's box (the hand and fingers only) does not cover; so the avoidance changes the shares little.".into(),
    );
    Ok(out)
}

/// The empty table of Table III's scenes and the demo.
fn scenes_table(arm: &Arm) -> Report {
    Report::new(
        format!(
            "The Panda executes Table III's modulated paths (and the demo's): clearances to the true solids, tracking, limits; hand box {} m",
            fmt_box(arm)
        ),
        &[
            "scene",
            "base at y [m]",
            "null-space avoidance",
            "box clearance [m]",
            "whole-arm clearance [m]",
            "closest link",
            "box above table [m]",
            "links above table [m]",
            "tracking error [mm]",
            "orientation error [deg]",
            "joint-limit margin [rad]",
            "joint speed / limit",
            "path slowed by",
            "unreachable ticks",
        ],
    )
}

/// The rows of one scene, without and with the avoidance.
fn push_scene_rows(t: &mut Report, arms: &[Arm; 2], r: &SceneRun) {
    let arm = &arms[0];
    for ((_, s), label) in r.runs.iter().zip(["off", "on"]) {
        t.push(vec![
            r.name.clone(),
            format!("{:+.2}", arms[r.side].robot.base.translation.y),
            label.into(),
            metres(r.box_clearance),
            metres(s.link_clearance),
            arm.robot.links[s.closest_link].name.clone(),
            metres(r.box_table_clearance),
            metres(s.table_clearance),
            format!("{:.3}", s.position_error * 1e3),
            degrees(s.orientation_error),
            format!("{:.3}", s.limit_margin),
            format!("{:.2}", s.velocity_ratio),
            format!("{:.1}", s.time_scale),
            s.unreachable.to_string(),
        ]);
    }
}

/// The checks of one scene, with the avoidance on.
fn check_scene(out: &mut Outcome, r: &SceneRun) {
    let s = &r.runs[1].1;
    out.check(
        format!("{}: tracked within 1 mm and 1 degree", r.name),
        format!(
            "{:.3} mm, {} degrees, {} unreachable ticks",
            s.position_error * 1e3,
            degrees(s.orientation_error),
            s.unreachable
        ),
        s.position_error <= 1e-3 && s.orientation_error <= 1f64.to_radians(),
    );
    out.check(
        format!(
            "{}: joint position and velocity limits never exceeded",
            r.name
        ),
        format!(
            "margin {:.3} rad, speed {:.2} of the limit",
            s.limit_margin, s.velocity_ratio
        ),
        s.limit_margin >= 0.0 && s.velocity_ratio <= 1.0 + 1e-9,
    );
    out.check(
        format!("{}: no link enters an object or the table", r.name),
        format!(
            "links {} m from the true solids, {} m above the table",
            metres(s.link_clearance),
            metres(s.table_clearance)
        ),
        s.link_clearance > 0.0 && s.table_clearance > 0.0,
    );
}

/// The table of the random scenes, and the share (%) of scenes whose links keep `Delta / 2`,
/// without and with the avoidance.
fn random_table(arm: &Arm, random: &[RandomRun]) -> (Report, [f64; 2]) {
    let mut t = Report::new(
        format!(
            "{RANDOM_SCENES} random table-top scenes (1-4 objects, Delta = {CLEARANCE} m): the links against the objects"
        ),
        &[
            "null-space avoidance",
            "links keep >= Delta/2 [%]",
            "a link enters an object [%]",
            "a link touches the table [%]",
            "median smallest link clearance [m]",
            "tracked at every tick [%]",
            "path slowed [%]",
            "below Delta/2: closest link the hand or a finger / the wrist (links 6-7) / another [%]",
        ],
    );
    let share = |f: &dyn Fn(&RandomRun) -> bool| {
        100.0 * random.iter().filter(|r| f(r)).count() as f64 / random.len() as f64
    };
    let hand = |l: usize| arm.robot.hand.contains(&l);
    let wrist = |l: usize| {
        let f = arm.robot.links[l].frame;
        !hand(l) && f >= arm.robot.dof() - 1
    };
    let mut shares = [0.0; 2];
    for (k, label) in ["off", "on"].into_iter().enumerate() {
        shares[k] = share(&|r| r.links[k] >= 0.5 * CLEARANCE);
        let clearances: Vec<f64> = random.iter().map(|r| r.links[k]).collect();
        let below = |group: &dyn Fn(usize) -> bool| {
            share(&|r| r.links[k] < 0.5 * CLEARANCE && group(r.closest[k]))
        };
        t.push(vec![
            label.into(),
            format!("{:.1}", shares[k]),
            format!("{:.1}", share(&|r| r.links[k] <= 0.0)),
            format!("{:.1}", share(&|r| r.table[k] <= 0.0)),
            metres(super::median(&clearances)),
            format!("{:.1}", share(&|r| r.tracked[k])),
            format!("{:.1}", share(&|r| r.slowed[k])),
            format!(
                "{:.1} / {:.1} / {:.1}",
                below(&hand),
                below(&wrist),
                below(&|l| !hand(l) && !wrist(l))
            ),
        ]);
    }
    (t, shares)
}

fn fmt_box(arm: &Arm) -> String {
    let e = arm.half_extents() * 2.0;
    format!("{:.3} x {:.3} x {:.3}", e.x, e.y, e.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_scenes_are_seeded_and_clear_of_their_ends() {
        let (s1, g1, o1) = random_scene(2019, 7).unwrap();
        let (s2, g2, o2) = random_scene(2019, 7).unwrap();
        assert_eq!((s1, g1), (s2, g2));
        assert_eq!(o1, o2);
        assert!((1..=4).contains(&o1.len()));
        for e in &o1 {
            // Standing on the table, 0.2 m from start and goal.
            assert!((e.center.z - e.semi_axes.z).abs() < 1e-12);
            assert!(e.signed_distance(&s1) > 0.2 && e.signed_distance(&g1) > 0.2);
        }
        assert_ne!(random_scene(2019, 8).unwrap().2, o1);
    }

    /// The demo's bottle (a cylinder 26 cm tall) passes 3.4 cm from the hand's box, and the
    /// wrist (link 6, 8 cm round, beside and above the box) grazes it: 0.9 mm deep without
    /// the null-space avoidance. With it, pushing from the objects' own ellipsoids, every link
    /// keeps clear of every true solid, the path tracked to 0.1 mm at its own speed.
    #[test]
    fn the_demo_links_keep_clear_of_the_solids_with_the_avoidance() {
        use swerve::action::dmp::DmpParams;
        use swerve::decision::regressor_chain::RegressorChain;
        let chain = RegressorChain::embedded_default().unwrap();
        let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
        let arms = [Arm::new(-1.0).unwrap(), Arm::new(1.0).unwrap()];
        let r = run_scene(&dmp, &chain, &arms, "demo", &demo_task()).unwrap();
        let [(_, off), (_, on)] = &r.runs;
        let link6 = arms[r.side].robot.link_index("panda_link6").unwrap();
        assert_eq!(off.closest_link, link6);
        assert!(off.link_clearance < 0.0, "{off:?}");
        assert!(on.link_clearance > 0.003, "{on:?}");
        assert!(on.table_clearance > 0.0, "{on:?}");
        assert!(on.position_error < 1e-4 && on.unreachable == 0, "{on:?}");
        assert_eq!(on.time_scale, 1.0);
        assert!(on.velocity_ratio < 1.0, "{on:?}");
    }

    #[test]
    fn the_base_stands_away_from_the_objects() {
        let at = |y: f64| Vector3::new(0.0, y, 0.0);
        assert_eq!(base_side([at(0.1), at(-0.05)].into_iter()), 0);
        assert_eq!(base_side([at(-0.1), at(0.05)].into_iter()), 1);
        let arm = Arm::new(1.0).unwrap();
        assert!((arm.robot.base.translation.y - BASE_DISTANCE).abs() < 1e-12);
        // Facing -y: the ready pose's hand is on the scene's side of the base.
        let mut k = Kinematics::new(&arm.robot);
        k.update(&arm.ready);
        assert!(k.tcp().translation.y < BASE_DISTANCE - 0.25);
        // The hand points down.
        assert!((arm.rotation * Vector3::z() + Vector3::z()).norm() < 1e-4);
    }
}
