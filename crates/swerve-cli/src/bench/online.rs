//! Speed figures of the online loop (`swerve::planner::OnlineAvoidance`), with the ratio of
//! each to a 1 kHz tick (1 ms):
//! - `online_redecide_3obs`: a re-decision for three obstacles mid-motion, one of them
//!   moving (the rest of the pre-planned motion, the prediction, routes, sections,
//!   parameters, composition and duration), its refinement left in progress;
//!   `_unrefined` with no refinement asked for, `_complete` with the whole refinement at once;
//! - `online_refine_slice_3obs`: one `refine(REFINE_STEPS)` call of that refinement (median
//!   and worst), and `online_refine_3obs_slices` the calls one refinement takes;
//! - `online_step_5obs`: one control tick under five obstacles' terms;
//! - `closed_loop_execute_2obs`: a whole simulated motion (2.5 s at 200 Hz with 30 Hz
//!   perception, an obstacle appearing and one crossing).

use std::hint::black_box;
use std::time::Instant;

use nalgebra::Vector3;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::geometry::moving::{MovingEllipsoid, ObstacleMotion};
use swerve::planner::{
    ClosedLoopOptions, OnlineAvoidance, PlanRequest, Planner, PlannerOptions, REFINE_STEPS, Tracked,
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
    // Alternate two obstacle sets farther apart than the tolerance, so that every update
    // re-decides.
    let mut shifted = tracks;
    shifted[0].ellipsoid.center.y += 0.01;
    let sets = [tracks, shifted];
    // The update alone: the chain's decisions installed, their refinement left in progress
    // (the default), or none at all (`_unrefined`); `_complete` refines all at once.
    for (name, refinement, complete) in [
        (
            "online_redecide_3obs",
            PlannerOptions::default().refinement,
            false,
        ),
        ("online_redecide_3obs_unrefined", 0, false),
        (
            "online_redecide_3obs_complete",
            PlannerOptions::default().refinement,
            true,
        ),
    ] {
        if !report.wants(name) {
            continue;
        }
        let mut online = mid_motion(planner(), &request, refinement)?;
        let mut flip = false;
        let ns = median_ns_per_call(20, 11, &mut || {
            flip = !flip;
            let changed = online.update_tracks(&sets[usize::from(flip)]);
            while complete && online.refining() {
                let _ = online.refine(usize::MAX);
            }
            changed
        });
        report.figure(name, ns / 1e3, "us");
        report.figure(&format!("{name}_per_1khz_tick"), ns / 1e6, "ratio");
    }
    // The refinement's slices: each call of `refine(REFINE_STEPS)` timed alone, over 41
    // re-decisions, and how many calls one re-decision's refinement takes.
    let name = "online_refine_slice_3obs";
    if report.wants(name) {
        let mut online = mid_motion(planner(), &request, PlannerOptions::default().refinement)?;
        let (mut slices, mut calls) = (Vec::new(), Vec::new());
        for k in 0..41 {
            online.update_tracks(&sets[k % 2])?;
            let mut n = 0;
            while online.refining() {
                let started = Instant::now();
                black_box(online.refine(REFINE_STEPS)?);
                slices.push(started.elapsed().as_nanos() as f64);
                n += 1;
            }
            calls.push(n as f64);
        }
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let worst = slices.iter().copied().fold(0.0, f64::max);
        report.figure(name, median(&mut slices) / 1e3, "us");
        report.figure(&format!("{name}_worst"), worst / 1e3, "us");
        report.figure(
            &format!("{name}_per_1khz_tick"),
            median(&mut slices) / 1e6,
            "ratio",
        );
        report.figure("online_refine_3obs_slices", median(&mut calls), "calls");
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

/// A motion 100 ticks in, with `refinement` rounds of refinement asked for.
fn mid_motion<'a>(
    mut planner: Planner<'a, RegressorChain>,
    request: &PlanRequest,
    refinement: usize,
) -> swerve::Result<OnlineAvoidance<'a, RegressorChain>> {
    planner.options.refinement = refinement;
    let mut online = OnlineAvoidance::new(planner, request.clone(), 8, 0.005)?;
    for _ in 0..100 {
        online.step(None)?;
    }
    Ok(online)
}
