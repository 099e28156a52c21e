//! Obstacle avoidance on the paper's illustrative scenarios: the dead zone of Fig. 3 and the
//! guided routes of Fig. 4(a), and their convergence in the integration step.
//!
//! All scenarios run on a 1 m baseline along world x, whose local frame is the world frame.

use nalgebra::Vector3;
use swerve::action::coupling::{
    CouplingTerm, DeadZoneFree, HeadingGuidance, Hoffmann, ObstacleCoupling,
};
use swerve::action::demonstration::Demonstration;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::action::trajectory::Trajectory;

const START: Vector3<f64> = Vector3::new(0.0, 0.0, 0.0);
const GOAL: Vector3<f64> = Vector3::new(1.0, 0.0, 0.0);
/// The dead-zone-free parameters used throughout (chosen, not learned).
const ALPHA: f64 = 20.0;
const PSI: f64 = 1.0;
const KAPPA: f64 = 5.0;
const GUIDE_ALPHA: f64 = 5.0;

/// The default DMP, integrated with step `dt` (the demonstration stays the default one).
fn dmp(dt: f64) -> Dmp {
    let defaults = DmpParams::default();
    let demo = Demonstration::minimum_jerk(&START, &GOAL, 499.0 * defaults.dt, 500).unwrap();
    Dmp::learn(&demo, DmpParams { dt, ..defaults }).unwrap()
}

fn rollout<C: CouplingTerm + ?Sized>(dmp: &Dmp, coupling: &C) -> Trajectory {
    dmp.rollout(&START, &GOAL, 1.0, coupling).unwrap()
}

/// The position where the path first reaches the obstacle's x.
fn passing(tr: &Trajectory, obstacle: &Vector3<f64>) -> Vector3<f64> {
    *tr.positions
        .iter()
        .find(|p| p.x >= obstacle.x)
        .expect("the path reaches the obstacle's x")
}

fn guided(obstacle: Vector3<f64>, heading: Vector3<f64>) -> ObstacleCoupling {
    ObstacleCoupling {
        avoidance: DeadZoneFree::new(obstacle, ALPHA, PSI, KAPPA).unwrap(),
        guidance: Some(HeadingGuidance::new(obstacle, heading, GUIDE_ALPHA, KAPPA).unwrap()),
        reach: None,
    }
}

#[test]
fn fig3_hoffmann_has_a_dead_zone_and_dead_zone_free_does_not() {
    let dmp = dmp(DmpParams::default().dt);
    let obstacle = Vector3::new(0.5, 0.0, 0.0);
    let hoffmann = rollout(&dmp, &Hoffmann::with_defaults(obstacle).unwrap());
    let h_clearance = hoffmann.min_distance_to(&obstacle);
    assert!(h_clearance < 0.01, "Hoffmann clearance {h_clearance} m");

    let dzf = DeadZoneFree::new(obstacle, ALPHA, PSI, KAPPA).unwrap();
    let tr = rollout(&dmp, &dzf);
    let clearance = tr.min_distance_to(&obstacle);
    assert!(clearance >= 0.1, "dead-zone-free clearance {clearance} m");
    // It went over (the documented tie-break for a heading straight at the obstacle).
    assert!(passing(&tr, &obstacle).z > 0.1);
    let convergence = (tr.final_position().unwrap() - GOAL).norm();
    assert!(convergence < 0.01, "convergence at tau T: {convergence} m");
    let settled = dmp
        .rollout_for(&START, &GOAL, 1.0, 2.0 * dmp.duration(), &dzf)
        .unwrap();
    let settled_error = (settled.final_position().unwrap() - GOAL).norm();
    assert!(settled_error < 1e-3, "after settling: {settled_error} m");
}

#[test]
fn fig3_hoffmann_does_react_off_the_line() {
    // Off the dead zone the baseline is a working avoidance: the figure's failure is the
    // dead zone, not a weak term.
    let dmp = dmp(DmpParams::default().dt);
    let obstacle = Vector3::new(0.5, 0.0, 0.05);
    let tr = rollout(&dmp, &Hoffmann::with_defaults(obstacle).unwrap());
    assert!(tr.min_distance_to(&obstacle) > 0.02);
    assert!(passing(&tr, &obstacle).z < 0.0);
}

#[test]
fn fig4a_heading_guidance_chooses_the_route() {
    let dmp = dmp(DmpParams::default().dt);
    // Slightly above the line: unguided avoidance goes under it.
    let obstacle = Vector3::new(0.5, 0.0, 0.02);
    let unguided = rollout(
        &dmp,
        &DeadZoneFree::new(obstacle, ALPHA, PSI, KAPPA).unwrap(),
    );
    assert!(passing(&unguided, &obstacle).z < -0.05);

    let over = rollout(&dmp, &guided(obstacle, Vector3::z()));
    let at = passing(&over, &obstacle);
    assert!(at.z > 0.1 && at.y.abs() < 1e-9, "guided up: {at:?}");

    for side in [1.0, -1.0] {
        let tr = rollout(&dmp, &guided(obstacle, Vector3::y() * side));
        let at = passing(&tr, &obstacle);
        assert!(at.y * side > 0.1, "guided to y = {side}: {at:?}");
        assert!(tr.min_distance_to(&obstacle) > 0.1);
    }
    for tr in [over, unguided] {
        assert!(tr.min_distance_to(&obstacle) > 0.1);
        let settled = (tr.final_position().unwrap() - GOAL).norm();
        assert!(settled < 0.02, "convergence {settled} m");
    }
}

#[test]
fn halving_dt_moves_the_clearances_by_less_than_half_a_millimetre() {
    let (coarse, fine) = (dmp(0.005), dmp(0.0025));
    let on_line = Vector3::new(0.5, 0.0, 0.0);
    let above = Vector3::new(0.5, 0.0, 0.02);
    let cases: Vec<(Box<dyn CouplingTerm>, Vector3<f64>)> = vec![
        (Box::new(Hoffmann::with_defaults(on_line).unwrap()), on_line),
        (
            Box::new(DeadZoneFree::new(on_line, ALPHA, PSI, KAPPA).unwrap()),
            on_line,
        ),
        (
            Box::new(DeadZoneFree::new(above, ALPHA, PSI, KAPPA).unwrap()),
            above,
        ),
        (Box::new(guided(above, Vector3::z())), above),
        (Box::new(guided(above, Vector3::y())), above),
        (Box::new(guided(above, -Vector3::y())), above),
    ];
    for (i, (term, obstacle)) in cases.iter().enumerate() {
        let a = rollout(&coarse, term.as_ref()).min_distance_to(obstacle);
        let b = rollout(&fine, term.as_ref()).min_distance_to(obstacle);
        assert!((a - b).abs() < 5e-4, "case {i}: {a} m at dt, {b} m at dt/2");
    }
}

#[test]
fn the_dmp_tau_changes_the_time_unit_and_more_duration_improves_convergence() {
    // A wide detour (Sec. IV-E): without scaling the rollout ends far from the goal.
    let dmp = dmp(DmpParams::default().dt);
    let obstacle = Vector3::new(0.5, 0.0, 0.0);
    let (alpha, psi, kappa) = (40.0, 2.0, 5.0);
    let wide = DeadZoneFree::new(obstacle, alpha, psi, kappa).unwrap();
    let unscaled = rollout(&dmp, &wide);
    let unscaled_error = (unscaled.final_position().unwrap() - GOAL).norm();
    assert!(unscaled_error > 0.05, "{unscaled_error}");
    // The extreme point of the detour, as the decision level would estimate it.
    let top = passing(&unscaled, &obstacle);
    let tau = swerve::action::time_scaling::time_scaling(&START, &GOAL, &[top]).unwrap();
    assert!(tau > 1.1, "tau = {tau}");
    // The DMP's tau divides every time derivative and the coupling sees the phase-time
    // velocity: in phase time t / tau the motion is the unscaled one, the same path
    // traversed slower, ending as far from the goal (to the integration error).
    let slower = dmp.rollout(&START, &GOAL, tau, &wide).unwrap();
    let gap = (slower.final_position().unwrap() - unscaled.final_position().unwrap()).norm();
    assert!(gap < 2e-3, "{gap} m");
    let detour_gap =
        (slower.min_distance_to(&obstacle) - unscaled.min_distance_to(&obstacle)).abs();
    assert!(detour_gap < 1e-3, "{detour_gap} m");
    // Sec. IV-E as swerve applies it: the primitive at its own pace, given tau T.
    let scaled = dmp.rollout_time_scaled(&START, &GOAL, tau, &wide).unwrap();
    let scaled_error = (scaled.final_position().unwrap() - GOAL).norm();
    assert!(
        scaled_error < 0.9 * unscaled_error,
        "{scaled_error} m with tau = {tau} vs {unscaled_error} m"
    );
}
