//! The planner's cost in the number of obstacles (issue 13): a crowd of 1,000 random spheres
//! is planned within a generous time (the tight figure is `swerve bench`'s
//! `plan_1000_obstacles`), the obstacles the rollouts culled are really far from the motion,
//! and obstacles far from the path change nothing in the plan.

use std::time::Instant;

use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::planner::{Plan, PlanRequest, Planner, PlannerOptions, min_signed_distance};
use swerve::verdict::{VerdictOptions, judge};
use swerve_eval::crowd::{random_spheres, with_far_spheres};

fn plan(request: &PlanRequest) -> Plan {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let chain = RegressorChain::embedded_default().unwrap();
    let planner = Planner {
        dmp: &dmp,
        predictor: &chain,
        options: PlannerOptions::default(),
    };
    planner.plan(request).unwrap()
}

#[test]
fn a_thousand_spheres_plan_in_seconds_and_the_culled_ones_are_far() {
    let request = random_spheres(1000, 1).unwrap();
    let started = Instant::now();
    let plan = plan(&request);
    let seconds = started.elapsed().as_secs_f64();
    let verdict = judge(&plan, &request, &VerdictOptions::default());
    eprintln!(
        "1000 spheres: {seconds:.3} s, {} rollouts, {} engaged, clearance {:.4} m, convergence {:.4} m, {:?}",
        plan.rollouts,
        plan.obstacles.iter().filter(|o| o.engaged).count(),
        plan.metrics.min_clearance,
        plan.metrics.convergence,
        verdict.failures
    );
    assert!(seconds < 10.0, "{seconds} s");
    let path = &plan.modulated.positions;
    for (i, (o, e)) in plan.obstacles.iter().zip(&request.obstacles).enumerate() {
        // The plan's clearances are exact, whatever the rollouts culled.
        assert_eq!(
            o.min_clearance,
            min_signed_distance(path, e),
            "obstacle {i}"
        );
        // An obstacle the plan did not engage is no nearer than `Delta`.
        if !o.engaged {
            assert!(
                o.min_clearance >= request.requested_clearance,
                "obstacle {i}: {}",
                o.min_clearance
            );
        }
    }
}

#[test]
fn far_spheres_change_nothing() {
    let request = random_spheres(20, 7).unwrap();
    let far = with_far_spheres(&request, 100, 8).unwrap();
    let near = plan(&request);
    let with_far = plan(&far);
    assert_eq!(near.modulated.positions, with_far.modulated.positions);
    assert_eq!(near.rollouts, with_far.rollouts);
    for o in &with_far.obstacles[request.obstacles.len()..] {
        assert!(!o.engaged && o.min_clearance > 0.9, "{}", o.min_clearance);
    }
}

/// 100 copies of one ellipsoid are avoided as the ellipsoid alone is: one coupling term,
/// not a hundred that stop the motion short of the goal.
#[test]
fn copies_of_an_obstacle_are_avoided_as_one() {
    let ball =
        swerve::geometry::ellipsoid::Ellipsoid::sphere(nalgebra::Vector3::new(0.5, 0.02, 0.0), 0.1)
            .unwrap();
    let one = PlanRequest {
        start: nalgebra::Vector3::zeros(),
        goal: nalgebra::Vector3::x(),
        requested_clearance: 0.1,
        obstacles: vec![ball],
        table: None,
        workspace: None,
    };
    let copies = PlanRequest {
        obstacles: vec![ball; 100],
        ..one.clone()
    };
    let (single, many) = (plan(&one), plan(&copies));
    // The same path, to rounding (the rejoined stretches sum their terms in another order:
    // 1e-31 m apart).
    let (a, b) = (&single.modulated.positions, &many.modulated.positions);
    assert_eq!(a.len(), b.len());
    let apart = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).norm())
        .fold(0.0, f64::max);
    assert!(apart < 1e-12, "{apart}");
    assert_eq!(many.obstacles.iter().filter(|o| o.engaged).count(), 1);
    assert!(judge(&many, &copies, &VerdictOptions::default()).passed());
}
