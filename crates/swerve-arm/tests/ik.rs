//! The inverse kinematics on the Panda: tracking a circle, the limits on paths that push
//! them, unreachable targets reported, and the null space pushing a link clear.

use nalgebra::{Matrix3, Vector3};
use swerve::action::trajectory::Trajectory;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve_arm::clearance::Table;
use swerve_arm::follow::{ArmMotion, FollowOptions, follow};
use swerve_arm::ik::{IkOptions, Unreachable};
use swerve_arm::model::Robot;

const URDF: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/panda/urdf/panda_collision.urdf"
);
const SRDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/panda/srdf/panda.srdf");

fn panda() -> Robot {
    Robot::from_urdf_file(URDF, "panda_hand_tcp")
        .unwrap()
        .with_srdf_file(SRDF)
        .unwrap()
}

/// Samples `f(t)` every `dt` over `duration`.
fn path(duration: f64, dt: f64, f: impl Fn(f64) -> Vector3<f64>) -> Trajectory {
    let n = (duration / dt).round() as usize;
    let mut tr = Trajectory::with_capacity(n + 1);
    for k in 0..=n {
        let t = k as f64 * dt;
        tr.push(t, f(t), Vector3::zeros());
    }
    tr
}

fn assert_limits(robot: &Robot, m: &ArmMotion) {
    for (k, (q, qdot)) in m.q.iter().zip(&m.qdot).enumerate() {
        for (i, j) in robot.joints.iter().enumerate() {
            assert!(
                q[i] >= j.lower && q[i] <= j.upper,
                "sample {k}: joint {i} at {}",
                q[i]
            );
            assert!(
                qdot[i].abs() <= j.velocity * (1.0 + 1e-12),
                "sample {k}: joint {i} at {} rad/s",
                qdot[i]
            );
        }
    }
}

#[test]
fn a_circle_is_tracked_within_a_millimetre_and_a_degree() {
    let robot = panda();
    let ready = robot.named_pose("ready").unwrap();
    // A 0.15 m circle in a vertical plane in front of the robot, once in 3 s, at 1 kHz.
    let centre = Vector3::new(0.45, 0.0, 0.4);
    let circle = path(3.0, 0.001, |t| {
        let a = std::f64::consts::TAU * t / 3.0;
        centre + Vector3::new(0.0, 0.15 * a.sin(), 0.15 * a.cos())
    });
    let m = follow(
        &robot,
        &circle,
        &ready,
        &[],
        None,
        &FollowOptions::default(),
    )
    .unwrap();
    eprintln!(
        "circle: {:.3} mm, {:.4} deg, margin {:.3} rad, velocity {:.2}",
        m.max_position_error() * 1e3,
        m.max_orientation_error().to_degrees(),
        m.min_limit_margin(),
        m.max_velocity_ratio()
    );
    assert!(
        m.unreachable.is_empty(),
        "{:?}",
        &m.unreachable[..m.unreachable.len().min(5)]
    );
    assert!(m.max_position_error() < 1e-3);
    assert!(m.max_orientation_error() < 1f64.to_radians());
    assert_limits(&robot, &m);
    // And the TCP itself went round the circle.
    for (p, target) in m.tool.iter().zip(&circle.positions) {
        assert!((p - target).norm() < 1e-3);
    }
}

#[test]
fn a_path_round_the_base_holds_the_position_limits_and_says_so() {
    let robot = panda();
    let ready = robot.named_pose("ready").unwrap();
    // Round the base at 0.5 m, 330 degrees, the hand's orientation held: joint 7 must turn
    // back what joint 1 turns, and both run out of range.
    let round = path(8.0, 0.005, |t| {
        let a = 330f64.to_radians() * t / 8.0;
        Vector3::new(0.5 * a.cos(), 0.5 * a.sin(), 0.4)
    });
    let m = follow(&robot, &round, &ready, &[], None, &FollowOptions::default()).unwrap();
    assert_limits(&robot, &m);
    assert!(m.min_limit_margin() >= 0.0);
    assert!(
        !m.unreachable.is_empty(),
        "the path cannot be followed to its end"
    );
    assert!(
        m.unreachable
            .iter()
            .any(|(_, u)| matches!(u, Unreachable::PositionLimit { .. })),
        "{:?}",
        &m.unreachable[..5]
    );
    // Every sample beyond the tolerance is among those reported.
    for (k, e) in m.position_error.iter().enumerate() {
        if *e > 1e-3 {
            assert!(
                m.unreachable.iter().any(|(s, _)| *s == k),
                "sample {k}: {e} m not reported"
            );
        }
    }
}

#[test]
fn a_fast_path_holds_the_velocity_limits_and_says_so() {
    let robot = panda();
    let ready = robot.named_pose("ready").unwrap();
    // 0.4 m there and back in 0.4 s: 2 m/s at the peak, faster than the wrist allows.
    let fast = path(0.4, 0.001, |t| {
        Vector3::new(0.45, 0.2 * (std::f64::consts::TAU * t / 0.4).sin(), 0.4)
    });
    let m = follow(&robot, &fast, &ready, &[], None, &FollowOptions::default()).unwrap();
    assert_limits(&robot, &m);
    assert!(
        (m.max_velocity_ratio() - 1.0).abs() < 1e-9,
        "{}",
        m.max_velocity_ratio()
    );
    assert!(
        m.unreachable
            .iter()
            .any(|(_, u)| matches!(u, Unreachable::VelocityLimit { .. }))
    );
}

#[test]
fn a_target_out_of_reach_is_reported_as_such() {
    let robot = panda();
    let ready = robot.named_pose("ready").unwrap();
    let away = path(3.0, 0.005, |t| Vector3::new(0.45 + 0.4 * t, 0.0, 0.4));
    let m = follow(&robot, &away, &ready, &[], None, &FollowOptions::default()).unwrap();
    assert_limits(&robot, &m);
    let (first, _) = m.unreachable[0];
    // Reachable for a while, then not, and said so.
    assert!(first > 20, "{first}");
    assert!(
        m.unreachable
            .iter()
            .any(|(_, u)| matches!(u, Unreachable::OutOfReach { .. }))
    );
    assert!(m.max_position_error() > 0.2);
}

/// The hand holds still at the ready pose; an obstacle stands beside the elbow.
fn elbow_test(avoidance: bool) -> (ArmMotion, Vec<Ellipsoid>) {
    let robot = panda();
    let ready = robot.named_pose("ready").unwrap();
    let mut k = swerve_arm::kinematics::Kinematics::new(&robot);
    k.update(&ready);
    let hand = k.tcp().translation.vector;
    let elbow = k.frames()[4].translation.vector;
    // A ball 8 cm across whose surface is 5 cm from the elbow's capsule axis (the capsule's
    // radius is 9 cm: they overlap by 4 cm), on the elbow's +y side.
    let ball = Ellipsoid::new(
        elbow + Vector3::new(0.0, 0.09, 0.0),
        Vector3::repeat(0.04),
        Matrix3::identity(),
    )
    .unwrap();
    let still = path(2.0, 0.002, |_| hand);
    let mut options = FollowOptions::default();
    if !avoidance {
        options.ik = IkOptions::default().without_avoidance();
    }
    let obstacles = vec![ball];
    let m = follow(
        &robot,
        &still,
        &ready,
        &obstacles,
        Some(&Table::level(0.0)),
        &options,
    )
    .unwrap();
    (m, obstacles)
}

#[test]
fn the_null_space_pushes_a_link_clear_of_an_obstacle() {
    let (without, _) = elbow_test(false);
    let (with, _) = elbow_test(true);
    let link4 = without
        .links
        .iter()
        .position(|l| l == "panda_link4")
        .unwrap();
    let first = without.link_clearance[0][link4];
    let last_without = without.link_clearance.last().unwrap()[link4];
    let last_with = with.link_clearance.last().unwrap()[link4];
    eprintln!(
        "elbow: at start {first:.3} m, without {last_without:.3} m, with {last_with:.3} m; min arm {:.3}",
        with.link_clearance
            .last()
            .unwrap()
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    );
    assert!(first < 0.0, "the elbow starts in the obstacle");
    assert!(
        (last_without - first).abs() < 0.02,
        "without avoidance the elbow stays"
    );
    assert!(last_with > 0.05, "pushed clear: {last_with}");
    // The hand did not move.
    assert!(with.max_position_error() < 1e-3 && with.max_orientation_error() < 1f64.to_radians());
    assert!(with.unreachable.is_empty());
}
