//! Speed figures of the arm: `arm_ik_tick_5obs` (one inverse-kinematics tick of the Panda, 7
//! joints, with the distances of its 13 capsules to 5 obstacles and the table, the
//! null-space avoidance on; the obstacles stand 5-11 cm from the hand, the forearm, the
//! elbow and the base, so about 21 of the 65 pairs pass the bounding test and are computed
//! exactly, about 20 of them within the push's influence, over the circle the hand follows),
//! `arm_fk` (forward kinematics: 8 frames, 13 capsules) and `arm_capsule_ellipsoid` (one
//! exact capsule-ellipsoid distance, no warm start).

use nalgebra::Vector3;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve_arm::clearance::{Table, capsule_ellipsoid};
use swerve_arm::ik::{Ik, IkOptions, Target};
use swerve_arm::kinematics::Kinematics;
use swerve_arm::panda::panda;

use super::Report;

/// Measures and prints this area's figures.
pub fn run(report: &mut Report) -> crate::CliResult {
    let robot = panda()?;
    let ready = robot.named_pose("ready")?;
    let mut ik = Ik::new(&robot, IkOptions::default())?;
    ik.update(&ready);
    let start = ik.tool_position();
    let rotation = ik.kinematics().tcp().rotation;
    let obstacles = [
        ([0.45, 0.12, 0.45], [0.05, 0.06, 0.1]),
        ([0.3, -0.25, 0.5], [0.06, 0.06, 0.1]),
        ([0.05, 0.24, 0.7], [0.05, 0.05, 0.05]),
        ([-0.15, -0.26, 0.62], [0.06, 0.06, 0.06]),
        ([0.3, 0.0, 0.25], [0.1, 0.1, 0.08]),
    ]
    .into_iter()
    .map(|(c, a)| Ellipsoid::axis_aligned(Vector3::from(c), Vector3::from(a)))
    .collect::<swerve::Result<Vec<_>>>()?;
    let table = Table::level(0.0);
    // A slow circle round the start, one tick of 1 ms per call.
    let mut q = ready;
    let mut k = 0usize;
    report.time("arm_ik_tick_5obs", "us", 2000, 11, || {
        let a = 1e-3 * k as f64;
        k += 1;
        let target = Target {
            position: start + Vector3::new(0.0, 0.05 * a.sin(), 0.05 * (a.cos() - 1.0)),
            rotation,
        };
        ik.tick(&mut q, &target, &obstacles, Some(&table), 1e-3)
            .position_error
    });
    let mut kinematics = Kinematics::new(&robot);
    report.time("arm_fk", "ns", 10_000, 11, || {
        kinematics.update(&ready);
        kinematics.tcp().translation.x
    });
    kinematics.update(&ready);
    let forearm = kinematics.capsules()[4];
    report.time("arm_capsule_ellipsoid", "ns", 10_000, 11, || {
        capsule_ellipsoid(
            &forearm.a,
            &forearm.b,
            forearm.radius,
            &obstacles[2],
            1e-4,
            f64::NAN,
        )
        .distance
    });
    Ok(())
}
