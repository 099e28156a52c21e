//! Speed figures of the action code: one DMP step with 1 and 10 obstacles (dead-zone-free
//! avoidance + heading guidance each), a whole 500-step rollout from start, goal and tau
//! (`rollout_500_1obs`, including the local frame and the forcing-term table), and the same
//! rollout of an already prepared movement (`rollout_500_1obs_prepared`).

use std::hint::black_box;

use nalgebra::Vector3;
use swerve::action::coupling::{Composition, DeadZoneFree, HeadingGuidance, ObstacleCoupling};
use swerve::action::dmp::{Dmp, DmpParams, LocalState};

use super::Report;

/// The pair of terms for an obstacle at `x` along a 1 m baseline, guided over it.
fn obstacle(x: f64, lateral: f64) -> swerve::Result<ObstacleCoupling> {
    let o = Vector3::new(x, lateral, 0.0);
    Ok(ObstacleCoupling {
        avoidance: DeadZoneFree::new(o, 40.0, 0.8, 20.0)?,
        guidance: Some(HeadingGuidance::new(o, Vector3::z(), 40.0, 20.0)?),
        reach: None,
    })
}

/// Measures and prints this area's figures.
pub fn run(report: &mut Report) -> crate::CliResult {
    let dmp = Dmp::straight_line(DmpParams::default())?;
    let (start, goal) = (Vector3::zeros(), Vector3::x());
    let movement = dmp.movement(&start, &goal, 1.0)?;
    let state = LocalState {
        y: Vector3::new(0.3, 0.01, 0.02),
        z: Vector3::new(0.7, 0.0, 0.05),
    };
    let one = obstacle(0.5, 0.02)?;
    let mut ten = Composition::with_capacity(10);
    for i in 0..10 {
        ten.push(obstacle(0.2 + 0.06 * i as f64, 0.01 * i as f64)?)?;
    }
    report.time("dmp_step_1obs", "ns", 10_000, 51, || {
        let mut s = black_box(state);
        dmp.step(&movement, &mut s, black_box(200), &one);
        s
    });
    report.time("dmp_step_10obs", "ns", 2_000, 51, || {
        let mut s = black_box(state);
        dmp.step(&movement, &mut s, black_box(200), &ten);
        s
    });
    let duration = 500.0 * dmp.params().dt;
    report.time("rollout_500_1obs_prepared", "us", 20, 51, || {
        dmp.rollout_movement(&movement, duration, &one)
    });
    report.time("rollout_500_1obs", "us", 20, 51, || {
        dmp.rollout_for(&start, &goal, 1.0, duration, &one)
    });
    Ok(())
}
