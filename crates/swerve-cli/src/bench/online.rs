//! Speed figures of the online loop (`swerve::planner::OnlineAvoidance`): `online_redecide_3obs`
//! (a re-decision for three obstacles mid-motion, one of them moving: the rest of the
//! pre-planned motion, the prediction, routes, sections, parameters, composition and
//! duration, and the online refinement's check rollouts; `_unrefined` without them),
//! `online_step_5obs` (one control tick under five obstacles' terms) and
//! `closed_loop_execute_2obs` (a whole simulated motion: 2.5 s at 200 Hz with 30 Hz
//! perception, an obstacle appearing and one crossing), with the ratio of the re-decision to
//! a 1 kHz tick (1 ms).

use std::hint::black_box;

use nalgebra::Vector3;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::geometry::moving::{MovingEllipsoid, ObstacleMotion};
use swerve::planner::{
    ClosedLoopOptions, OnlineAvoidance, PlanRequest, Planner, PlannerOptions, Tracked,
};

use super::{Report, median_ns_per_call};

/// Measures and prints this area's figures.
pub fn run(report: &mut Report) -> crate::CliResult {
    let dmp = Dmp::straight_line(DmpParams::default())?;
    let chain = RegressorChain::embedded_default()?;
    let planner = || Planner {
        dmp: &dmp,
        predictor: &chain,
        options: PlannerOptions::default(),
    };
    let request = PlanRequest {
        start: Vector3::zeros(),
        goal: Vector3::new(1.0, 0.0, 0.0),
        requested_clearance: 0.05,
        obstacles: Vec::new(),
        table: None,
        workspace: None,
    };
    let ball = |x: f64, y: f64| Ellipsoid::sphere(Vector3::new(x, y, 0.0), 0.05);
    let tracks = [
        Tracked::still(ball(0.45, 0.02)?, 0.5),
        Tracked::still(ball(0.7, -0.03)?, 0.5),
        Tracked {
            ellipsoid: ball(0.85, -0.3)?,
            velocity: Vector3::new(0.0, 0.2, 0.0),
            seen_at: 0.5,
        },
    ];
    // With the online refinement (the default) and without it (the chain's prediction alone).
    for (name, refinement) in [
        ("online_redecide_3obs", PlannerOptions::default().refinement),
        ("online_redecide_3obs_unrefined", 0),
    ] {
        if !report.wants(name) {
            continue;
        }
        let mut p = planner();
        p.options.refinement = refinement;
        let mut online = OnlineAvoidance::new(p, request.clone(), 8, 0.005)?;
        for _ in 0..100 {
            online.step(None)?;
        }
        // Alternate two obstacle sets farther apart than the tolerance, so that every call
        // re-decides.
        let mut shifted = tracks;
        shifted[0].ellipsoid.center.y += 0.01;
        let mut flip = false;
        let ns = median_ns_per_call(20, 11, &mut || {
            flip = !flip;
            online.update_tracks(if flip { &tracks } else { &shifted })
        });
        report.figure(name, ns / 1e3, "us");
        report.figure(&format!("{name}_per_1khz_tick"), ns / 1e6, "ratio");
    }
    let five: Vec<Ellipsoid> = (0..5)
        .map(|i| ball(0.3 + 0.12 * i as f64, 0.03 * (i as f64 - 2.0)))
        .collect::<swerve::Result<_>>()?;
    let mut online = OnlineAvoidance::new(
        planner(),
        PlanRequest {
            obstacles: five,
            ..request.clone()
        },
        8,
        0.005,
    )?;
    report.time("online_step_5obs", "ns", 200, 11, || {
        black_box(online.step(None).map(|s| s.position))
    });
    let mut appearing = MovingEllipsoid::fixed(ball(0.6, 0.0)?);
    appearing.appears_at = 0.8;
    let mut crossing = MovingEllipsoid::fixed(ball(0.35, -0.3)?);
    crossing.motion = ObstacleMotion::Velocity(Vector3::new(0.0, 0.2, 0.0));
    let moving = [appearing, crossing];
    let p = planner();
    report.time("closed_loop_execute_2obs", "ms", 2, 11, || {
        p.execute(&request, &moving, 30.0, &ClosedLoopOptions::default())
            .map(|e| e.frames)
    });
    Ok(())
}
