//! The online refinement, anytime (`swerve::planner::anytime` in the docs of
//! `OnlineAvoidance::refine`): a re-decision mid-motion installs the chain's decisions at
//! once and refines them a bounded slice at a time, between control ticks.
//!
//! Measured here (the embedded chain, a 1 m straight motion, `Delta` = 0.03 m, a ball of
//! 2 cm appearing 1 cm off the path 0.3 s into the motion): the chain alone passes it at
//! 0.0515 m, 72 % farther than asked; refined all at once, at 0.0323 m; refined in slices of
//! `REFINE_STEPS` steps, one per tick (6 calls), at 0.0323 m too.

use nalgebra::Vector3;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::planner::{OnlineAvoidance, PlanRequest, Planner, PlannerOptions, REFINE_STEPS};

const DELTA: f64 = 0.03;

fn request() -> PlanRequest {
    PlanRequest {
        start: Vector3::zeros(),
        goal: Vector3::new(1.0, 0.0, 0.0),
        requested_clearance: DELTA,
        obstacles: Vec::new(),
        table: None,
        workspace: None,
    }
}

fn ball() -> Ellipsoid {
    Ellipsoid::sphere(Vector3::new(0.55, 0.01, 0.0), 0.02).unwrap()
}

/// How the refinement is run after the obstacle is reported.
#[derive(Clone, Copy, Debug)]
enum Refining {
    /// No refinement asked for: the chain's decisions alone.
    None,
    /// All of it at once, in the tick the obstacle is reported.
    AtOnce,
    /// `n` integration steps per tick.
    Sliced(usize),
}

/// The executed motion's smallest clearance to the ball, whether it arrived, the calls the
/// refinement took and the refinements installed.
fn run(dmp: &Dmp, chain: &RegressorChain, refining: Refining) -> (f64, bool, usize, usize) {
    let mut options = PlannerOptions::default();
    if let Refining::None = refining {
        options.refinement = 0;
    }
    let planner = Planner {
        dmp,
        predictor: chain,
        options,
    };
    let mut online = OnlineAvoidance::new(planner, request(), 2, 0.005).unwrap();
    let (mut clearance, mut calls) = (f64::INFINITY, 0);
    loop {
        let t = online.controller().time();
        if t >= 0.3 {
            online.update_obstacles(&[ball()]).unwrap();
        }
        let state = online.step(None).unwrap();
        match refining {
            Refining::None => assert!(!online.refining()),
            Refining::AtOnce => {
                while online.refining() {
                    online.refine(usize::MAX).unwrap();
                }
            }
            Refining::Sliced(n) => {
                if online.refining() {
                    online.refine(n).unwrap();
                    calls += 1;
                }
            }
        }
        if t >= 0.3 {
            clearance = clearance.min(ball().signed_distance(&state.position));
        }
        if state.done {
            let arrived = (state.position - request().goal).norm() < 1e-3;
            return (clearance, arrived, calls, online.refinements());
        }
    }
}

#[test]
fn a_refinement_in_slices_keeps_the_clearance_of_one_at_once() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let chain = RegressorChain::embedded_default().unwrap();
    let (none, arrived_none, _, _) = run(&dmp, &chain, Refining::None);
    let (once, arrived_once, _, _) = run(&dmp, &chain, Refining::AtOnce);
    let (sliced, arrived, calls, refinements) = run(&dmp, &chain, Refining::Sliced(REFINE_STEPS));
    eprintln!(
        "clearance: chain alone {none:.4}, refined at once {once:.4}, in slices {sliced:.4} \
         ({calls} calls, {refinements} installed)"
    );
    assert!(arrived_none && arrived_once && arrived);
    // The chain alone overshoots the request; the refinement brings it near.
    assert!(none > 1.3 * DELTA, "{none}");
    assert!((once - DELTA).abs() < 0.1 * DELTA, "{once}");
    // In slices: several calls, better decisions installed, the same clearance.
    assert!(
        calls > 1 && refinements >= 1,
        "{calls} calls, {refinements}"
    );
    assert!((sliced - once).abs() <= 1e-3, "{sliced} vs {once}");
}

/// Sliced without ticks in between, the refinement decides what it decides at once: the
/// slices' boundaries change nothing.
#[test]
fn slice_boundaries_change_nothing() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let chain = RegressorChain::embedded_default().unwrap();
    let refined = |slice: usize| {
        let planner = Planner {
            dmp: &dmp,
            predictor: &chain,
            options: PlannerOptions::default(),
        };
        let mut online = OnlineAvoidance::new(planner, request(), 2, 0.005).unwrap();
        for _ in 0..60 {
            online.step(None).unwrap();
        }
        assert!(online.update_obstacles(&[ball()]).unwrap());
        let mut calls = 0;
        while online.refining() {
            online.refine(slice).unwrap();
            calls += 1;
        }
        (
            online.coupling().clone(),
            online.duration(),
            online.refinements(),
            calls,
        )
    };
    let whole = refined(usize::MAX);
    for slice in [1, 7, REFINE_STEPS] {
        let sliced = refined(slice);
        assert_eq!(sliced.0, whole.0, "slice {slice}");
        assert_eq!((sliced.1, sliced.2), (whole.1, whole.2), "slice {slice}");
        assert!(sliced.3 > whole.3, "slice {slice}: {} calls", sliced.3);
    }
    assert!(whole.2 >= 1, "no better decisions found");
}
