//! `swerve plan --joints`: the modulated path executed by the scene's robot (the `robot` key),
//! its joint trajectory written and its links' clearances printed.
//!
//! With a robot and no `end_effector` key, the dilation's box is the hand's collision
//! geometry ([`HandBox`]) turned as the hand is at the initial configuration, and the path's
//! start, goal and samples are that box's centre (which the inverse kinematics tracks, the
//! hand's orientation held); with an `end_effector` key, the path is the TCP's. The links
//! keep from the obstacles themselves when they are all ellipsoids, else from the unified
//! ellipsoids the plan used.

use std::path::Path;

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::planner::Plan;
use swerve::scene::{EndEffector, ObstacleSpec, Scene};
use swerve_arm::clearance::Table;
use swerve_arm::follow::{ArmMotion, FollowOptions, follow};
use swerve_arm::hand::HandBox;
use swerve_arm::ik::IkOptions;
use swerve_arm::kinematics::Kinematics;
use swerve_arm::model::{JointVector, Robot};

use swerve::geometry::moving::MovingEllipsoid;
use swerve_eval::plot::arm::ArmPose;
use swerve_eval::plot::scene::{FigureOptions, SceneFigure};

use crate::CliResult;

/// The scene's robot, ready to follow a plan.
pub struct Arm {
    robot: Robot,
    initial: JointVector,
    rotation: UnitQuaternion<f64>,
    /// The tracked point in the TCP frame.
    tool: Vector3<f64>,
}

/// Reads the scene's robot; without an `end_effector` key, sets it to the hand's box.
pub fn prepare(scene: &mut Scene) -> CliResult<Arm> {
    let Some((robot, initial)) = swerve_arm::scene::robot_of(scene)? else {
        return Err("--joints needs a `robot` key in the scene".into());
    };
    let mut k = Kinematics::new(&robot);
    k.update(&initial);
    let rotation = k.tcp().rotation;
    let tool = if scene.end_effector.is_none() {
        let hand = HandBox::of(&robot)?;
        let size = hand.world_half_extents(&rotation) * 2.0;
        scene.end_effector = Some(EndEffector {
            size: [size.x, size.y, size.z],
        });
        hand.center
    } else {
        Vector3::zeros()
    };
    Ok(Arm {
        robot,
        initial,
        rotation,
        tool,
    })
}

/// The scene's obstacles themselves, when every one is an ellipsoid (no cloud, no depth
/// frame); otherwise `None`, and the links keep from the unified ellipsoids, which hold the
/// hand's box too (conservative).
fn own_ellipsoids(scene: &Scene) -> CliResult<Option<Vec<Ellipsoid>>> {
    if scene.depth.is_some() {
        return Ok(None);
    }
    let mut own = Vec::new();
    for (i, o) in scene.obstacles.iter().enumerate() {
        let ObstacleSpec::Ellipsoid {
            center,
            semi_axes,
            rotation,
            ..
        } = o
        else {
            return Ok(None);
        };
        let r = match rotation {
            Some(r) => r.matrix(&format!("obstacles[{i}].rotation"))?,
            None => Matrix3::identity(),
        };
        own.push(Ellipsoid::new(
            Vector3::from(*center),
            Vector3::from(*semi_axes),
            r,
        )?);
    }
    Ok(Some(own))
}

/// Follows the plan's modulated path with the arm and writes `t,q1..qn,x,y,z` to `out`.
pub fn execute(arm: &Arm, plan: &Plan, scene: &Scene, out: &Path) -> CliResult<ArmMotion> {
    let table = scene
        .table
        .map(|t| Table::new(Vector3::from(t.normal), t.offset))
        .transpose()?;
    let obstacles = match own_ellipsoids(scene)? {
        Some(own) => own,
        None => plan.obstacles.iter().map(|o| o.ellipsoid).collect(),
    };
    let mut options = FollowOptions::default().with_ik(IkOptions::default().with_tool(arm.tool));
    options.orientation = Some(arm.rotation);
    let motion = follow(
        &arm.robot,
        &plan.modulated,
        &arm.initial,
        &obstacles,
        table.as_ref(),
        &options,
    )?;
    motion.write_csv(out, arm.robot.dof())?;
    Ok(motion)
}

/// Prints the arm's tracking, limits and per-link clearances.
pub fn print(arm: &Arm, motion: &ArmMotion, out: &Path) -> CliResult {
    crate::outln!(
        "arm `{}`: tracking error {:.3} mm, {:.3} degrees; joint-limit margin {:.3}; joint speed {:.2} of its limit; {} unreachable tick(s)",
        arm.robot.name,
        motion.max_position_error() * 1e3,
        motion.max_orientation_error().to_degrees(),
        motion.min_limit_margin(),
        motion.max_velocity_ratio(),
        motion.unreachable.len()
    )?;
    if let Some((k, why)) = motion.unreachable.first() {
        crate::outln!(
            "  first unreachable tick {k} (t = {:.3} s): {why}",
            motion.t[*k]
        )?;
    }
    crate::outln!("  link                  clearance to obstacles [m]  to the table [m]")?;
    for ((name, o), t) in motion
        .links
        .iter()
        .zip(motion.min_link_clearance())
        .zip(motion.min_link_table_clearance())
    {
        let table = if t.is_finite() {
            format!("{t:.3}")
        } else {
            "-".into()
        };
        crate::outln!("  {name:<20}  {o:>26.3}  {table:>16}")?;
    }
    crate::outln!("joints: {}", out.display())
}

/// The figure's path beside `plot`: `<stem>_arm.<ext>`.
pub fn figure_path(plot: &Path) -> std::path::PathBuf {
    let stem = plot
        .file_stem()
        .map_or_else(|| "plan".into(), |s| s.to_string_lossy().into_owned());
    let ext = plot
        .extension()
        .map_or_else(|| "png".into(), |e| e.to_string_lossy().into_owned());
    plot.with_file_name(format!("{stem}_arm.{ext}"))
}

/// Draws the arm at five instants over the plan (top, side and 3-D views), in the frame and
/// from the viewpoint `options` chooses; with `moving`, the obstacles' tracks and instants
/// as the plan's figure draws them.
pub fn draw(
    arm: &Arm,
    motion: &ArmMotion,
    plan: &Plan,
    moving: Option<&[MovingEllipsoid]>,
    options: FigureOptions,
    path: &Path,
) -> CliResult {
    let mut k = Kinematics::new(&arm.robot);
    let n = motion.q.len();
    let poses: Vec<ArmPose> = (0..5)
        .map(|i| {
            k.update(&motion.q[(i * n.saturating_sub(1)) / 4]);
            ArmPose {
                capsules: k.capsules().iter().map(|c| (c.a, c.b, c.radius)).collect(),
                skeleton: k.skeleton().column_iter().map(|c| c.into_owned()).collect(),
            }
        })
        .collect();
    let title = format!("`{}` at five instants", arm.robot.name);
    let mut figure = SceneFigure::from_plan(plan, &title, options).with_arm(plan, &poses);
    figure.title = title;
    if let Some(moving) = moving {
        figure = figure.with_motion(plan, moving);
    }
    figure.draw(path)?;
    Ok(())
}
