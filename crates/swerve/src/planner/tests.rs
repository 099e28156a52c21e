//! Unit tests of the planner's pieces.

use super::*;
use crate::action::dmp::DmpParams;
use crate::error::ErrorKind;
use nalgebra::{Matrix3, Rotation3};

/// A hand-set parameter table: strong enough for clearances of ~0.1-0.2 m round
/// obstacles of ~0.1 m on a 1 m baseline.
struct Fixed;
impl ParameterPredictor for Fixed {
    fn predict(&self, _section: Section, _clearance: f64) -> Result<CouplingParameters> {
        Ok(CouplingParameters {
            alpha: 1000.0,
            psi: 1.0,
            kappa: 30.0,
        })
    }
}

fn sphere(c: [f64; 3], r: f64) -> Ellipsoid {
    Ellipsoid::sphere(Vector3::from(c), r).unwrap()
}

fn request(obstacles: Vec<Ellipsoid>) -> PlanRequest {
    PlanRequest {
        start: Vector3::zeros(),
        goal: Vector3::new(1.0, 0.0, 0.0),
        requested_clearance: 0.15,
        obstacles,
        table: None,
        workspace: None,
    }
}

#[test]
fn plan_avoids_an_obstacle_on_the_baseline() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let planner = Planner {
        dmp: &dmp,
        predictor: &Fixed,
        options: PlannerOptions {
            refinement: 0,
            ..Default::default()
        },
    };
    let plan = planner
        .plan(&request(vec![sphere([0.5, 0.0, 0.0], 0.1)]))
        .unwrap();
    assert_eq!(plan.preplanned_metrics.collisions, 1);
    assert_eq!(plan.metrics.collisions, 0);
    assert!(
        plan.metrics.min_clearance > 0.1,
        "{}",
        plan.metrics.min_clearance
    );
    assert!(
        plan.metrics.convergence < 0.03,
        "{}",
        plan.metrics.convergence
    );
    assert!(plan.time_scale > 1.0);
    let o = &plan.obstacles[0];
    assert!(o.engaged && !o.guided);
    let l = o.section.unwrap().lambda;
    let (l1, l2) = (l.x, l.y);
    assert!((l1 - 0.1).abs() < 1e-12 && (l2 - 0.1).abs() < 1e-12);
    // tau through the detour over the sphere's top, (0.5, 0, 0.1 + 0.15):
    // 2 sqrt(0.25 + 0.25^2); the movement is given tau T.
    assert!(
        (plan.time_scale - 2.0 * 0.3125f64.sqrt()).abs() < 1e-12,
        "{}",
        plan.time_scale
    );
    // The movement is given tau T, then runs on until it is at the goal and at rest.
    let steps = (plan.time_scale * dmp.duration() / dmp.params().dt).round() as usize;
    assert!(plan.modulated.len() > steps + 1);
    assert!(plan.metrics.arrived);
    let end = plan.modulated.final_position().unwrap();
    assert!((end - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-3);
    let arrival = plan.metrics.arrival_time.unwrap();
    assert!((arrival - plan.modulated.t[plan.modulated.len() - 1]).abs() < 1e-12);
    // Nothing around: it goes over (the tie-break of the cost rings).
    let highest = plan
        .modulated
        .positions
        .iter()
        .map(|p| p.z)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(highest > 0.2, "{highest}");
}

/// An obstacle ending 0.09 m before the goal, too close for `Delta = 0.15` to hold: the
/// paper's open-loop plan keeps the clearance and stops far from the goal; the refinement
/// lowers the request until the motion arrives, still collision-free.
#[test]
fn the_refinement_gives_up_clearance_rather_than_the_goal() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let chain = RegressorChain::embedded_default().unwrap();
    let e = Ellipsoid::new(
        Vector3::new(1.24, -0.13, 0.05),
        Vector3::new(0.174, 0.236, 0.174),
        Matrix3::identity(),
    )
    .unwrap();
    let request = PlanRequest {
        goal: Vector3::new(1.5, 0.0, 0.0),
        ..request(vec![e])
    };
    let plan = |options| {
        Planner {
            dmp: &dmp,
            predictor: &chain,
            options,
        }
        .plan(&request)
        .unwrap()
    };
    let paper = plan(PlannerOptions::paper());
    let refined = plan(PlannerOptions::default());
    assert!(paper.metrics.convergence > 0.1, "{:?}", paper.metrics);
    assert_eq!(refined.metrics.collisions, 0);
    assert!(
        refined.metrics.convergence <= 1.5 * Tuning::default().convergence_tolerance,
        "{:?}",
        refined.metrics
    );
    assert!(
        refined.metrics.min_clearance > 0.08 && refined.metrics.min_clearance < 0.15,
        "{:?}",
        refined.metrics
    );
    assert!(refined.obstacles[0].requested_clearance < 0.15);
}

#[test]
fn an_obstacle_the_path_already_clears_is_not_engaged() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let planner = Planner {
        dmp: &dmp,
        predictor: &Fixed,
        options: PlannerOptions::default(),
    };
    let plan = planner
        .plan(&request(vec![sphere([0.5, 0.4, 0.0], 0.1)]))
        .unwrap();
    assert!(!plan.obstacles[0].engaged);
    assert_eq!(plan.time_scale, 1.0);
    let pre = &plan.preplanned.positions;
    assert!(
        plan.modulated
            .positions
            .iter()
            .zip(pre)
            .all(|(a, b)| (a - b).norm() < 1e-12)
    );
    // The paper's method engages it anyway.
    let paper = Planner {
        dmp: &dmp,
        predictor: &Fixed,
        options: PlannerOptions::paper(),
    };
    assert!(
        paper
            .plan(&request(vec![sphere([0.5, 0.4, 0.0], 0.1)]))
            .unwrap()
            .obstacles[0]
            .engaged
    );
}

#[test]
fn turned_and_translated_scenes_give_turned_and_translated_plans() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let planner = Planner {
        dmp: &dmp,
        predictor: &Fixed,
        options: PlannerOptions::default(),
    };
    let base = request(vec![
        Ellipsoid::new(
            Vector3::new(0.4, 0.03, 0.02),
            Vector3::new(0.1, 0.07, 0.05),
            Rotation3::from_euler_angles(0.3, 0.2, 0.1).into_inner(),
        )
        .unwrap(),
    ]);
    let a = planner.plan(&base).unwrap();
    let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), 1.1).into_inner();
    let shift = Vector3::new(0.3, -0.7, 0.25);
    let map = |p: &Vector3<f64>| turn * p + shift;
    let moved = PlanRequest {
        start: map(&base.start),
        goal: map(&base.goal),
        obstacles: base
            .obstacles
            .iter()
            .map(|e| Ellipsoid {
                center: map(&e.center),
                rotation: turn * e.rotation,
                ..*e
            })
            .collect(),
        ..base.clone()
    };
    let b = planner.plan(&moved).unwrap();
    assert_eq!(a.modulated.len(), b.modulated.len());
    let worst = a
        .modulated
        .positions
        .iter()
        .zip(&b.modulated.positions)
        .map(|(p, q)| (map(p) - q).norm())
        .fold(0.0, f64::max);
    // (Round-off of the frames, through the stiff hold to the pre-planned path: nanometres.)
    assert!(worst < 1e-8, "worst deviation {worst}");
    assert!((a.metrics.min_clearance - b.metrics.min_clearance).abs() < 1e-8);
    // A start-goal line that is not horizontal.
    let tilted = PlanRequest {
        goal: Vector3::new(0.8, 0.2, 0.55),
        obstacles: vec![sphere([0.4, 0.1, 0.27], 0.08)],
        ..base.clone()
    };
    let c = planner.plan(&tilted).unwrap();
    assert_eq!(c.metrics.collisions, 0);
    assert!(c.metrics.convergence < 0.03);
    let _ = Matrix3::<f64>::identity();
}

#[test]
fn online_avoidance_reacts_to_an_obstacle_that_moves_into_the_path() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let planner = Planner {
        dmp: &dmp,
        predictor: &Fixed,
        options: PlannerOptions::default(),
    };
    // At first the obstacle is well off the path: nothing to avoid.
    let off = sphere([0.6, 0.6, 0.0], 0.1);
    let on = sphere([0.6, 0.02, 0.0], 0.1);
    let mut online = OnlineAvoidance::new(planner, request(vec![off]), 4, 0.005).unwrap();
    assert_eq!(online.coupling().len(), 0);
    let mut positions = Vec::new();
    let mut redecisions = 0;
    loop {
        let t = online.controller().time();
        // It slides into the path between t = 0.3 s and 0.5 s; perception reports it
        // every tick, with sub-tolerance jitter once it stopped.
        let s = ((t - 0.3) / 0.2).clamp(0.0, 1.0);
        let jitter = 0.001 * (t * 40.0).sin();
        let e = Ellipsoid {
            center: off.center + (on.center - off.center) * s + Vector3::new(0.0, jitter, 0.0),
            ..off
        };
        if online.update_obstacles(&[e]).unwrap() {
            redecisions += 1;
        }
        let state = online.step(None).unwrap();
        positions.push(state.position);
        if state.done {
            break;
        }
    }
    // Re-decided while it moved, not on every tick.
    assert!(
        redecisions > 0 && redecisions < 60,
        "{redecisions} re-decisions"
    );
    assert_eq!(online.decisions(), redecisions + 1);
    let clearance = positions
        .iter()
        .map(|p| on.signed_distance(p))
        .fold(f64::INFINITY, f64::min);
    assert!(clearance > 0.1, "clearance {clearance}");
    assert!((positions.last().unwrap() - Vector3::new(1.0, 0.0, 0.0)).norm() < 0.05);
    // Capacity is a hard limit, so that no tick allocates.
    assert!(online.update_obstacles(&[on; 5]).is_err());
}

#[test]
fn fig6b_cost_rings_keep_the_route_off_the_table() {
    // An obstacle resting just above the line, the table 6 cm below it: reacting alone,
    // the term turns away from the centre, i.e. down, into the table.
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let obstacle =
        Ellipsoid::axis_aligned(Vector3::new(0.5, 0.0, 0.04), Vector3::new(0.1, 0.12, 0.08))
            .unwrap();
    let table_top = -0.06;
    let mut r = request(vec![obstacle]);
    let lowest = |plan: &Plan| {
        plan.modulated
            .positions
            .iter()
            .map(|p| p.z)
            .fold(f64::INFINITY, f64::min)
    };
    let reactive = Planner {
        dmp: &dmp,
        predictor: &Fixed,
        options: PlannerOptions {
            refinement: 0,
            equivalent_section: false,
            ..Default::default()
        },
    };
    let unguided = reactive.plan(&r).unwrap();
    assert!(
        lowest(&unguided) < table_top,
        "the reactive route should dive: lowest z {}",
        lowest(&unguided)
    );
    r.table = Some(TableConstraint::new(Vector3::z(), -table_top, 0.0).unwrap());
    for options in [
        PlannerOptions::default(),
        PlannerOptions {
            refinement: 0,
            ..Default::default()
        },
    ] {
        let planner = Planner {
            dmp: &dmp,
            predictor: &Fixed,
            options,
        };
        let routed = planner.plan(&r).unwrap();
        let route = routed.obstacles[0].route.as_ref().unwrap();
        assert!(route.detour.z >= table_top, "over or round, never under");
        assert!(
            lowest(&routed) >= table_top,
            "lowest z {} route {:?} {:?}",
            lowest(&routed),
            route.direction,
            routed.obstacles[0]
        );
        assert_eq!(routed.metrics.collisions, 0);
    }
}

#[test]
fn the_bounded_minimum_distance_is_the_brute_force_one() {
    let e = Ellipsoid::new(
        Vector3::new(0.4, 0.1, -0.05),
        Vector3::new(0.12, 0.05, 0.2),
        Rotation3::from_euler_angles(0.4, -0.3, 1.2).into_inner(),
    )
    .unwrap();
    let points: Vec<Vector3<f64>> = (0..2000)
        .map(|i| {
            let t = i as f64 / 2000.0;
            Vector3::new(t, 0.3 * (7.0 * t).sin(), 0.25 * (11.0 * t).cos())
        })
        .collect();
    let brute = points
        .iter()
        .map(|p| e.signed_distance(p))
        .fold(f64::INFINITY, f64::min);
    assert_eq!(min_signed_distance(&points, &e), brute);
    assert_eq!(min_signed_distance(&[], &e), f64::INFINITY);
}

/// The boxes of [`PathBounds`] give the brute-force minimum exactly, for obstacles near and
/// far from a wavy path (with a partial last run), and a capped clearance is exact up to
/// the cap and a true lower bound above it.
#[test]
fn path_bounds_give_the_brute_force_minimum() {
    let points: Vec<Vector3<f64>> = (0..1003)
        .map(|i| {
            let t = i as f64 / 1003.0;
            Vector3::new(t, 0.3 * (7.0 * t).sin(), 0.25 * (11.0 * t).cos())
        })
        .collect();
    let bounds = PathBounds::new(&points);
    for k in 0..200 {
        let f = k as f64;
        let e = Ellipsoid::new(
            Vector3::new(
                1.6 * (0.37 * f).sin(),
                1.2 * (0.91 * f).cos(),
                (1.3 * f).sin(),
            ),
            Vector3::new(
                0.02 + 0.1 * (0.5 + 0.5 * (2.1 * f).sin()),
                0.03 + 0.05 * (0.5 + 0.5 * (1.7 * f).cos()),
                0.04,
            ),
            Rotation3::from_euler_angles(0.3 * f, -0.2 * f, 0.7 * f).into_inner(),
        )
        .unwrap();
        let brute = points
            .iter()
            .map(|p| e.signed_distance(p))
            .fold(f64::INFINITY, f64::min);
        assert_eq!(bounds.min_signed_distance(&e), brute, "ellipsoid {k}");
        let capped = bounds.clearance(&e, 0.2);
        if brute <= 0.2 {
            assert_eq!(capped, brute, "ellipsoid {k}");
        } else {
            assert!(capped > 0.2 && capped <= brute + 1e-12, "ellipsoid {k}");
        }
    }
    assert_eq!(
        PathBounds::new(&[])
            .min_signed_distance(&Ellipsoid::sphere(Vector3::zeros(), 0.1).unwrap()),
        f64::INFINITY
    );
}

/// A budget of rollouts too small for the search stops it with the best rollout made, and
/// the plan says so; the verdict fails it however the motion looks.
#[test]
fn a_spent_budget_is_said_and_fails_the_verdict() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let mut options = PlannerOptions::default();
    let request = PlanRequest {
        start: Vector3::zeros(),
        goal: Vector3::x(),
        requested_clearance: 0.1,
        obstacles: vec![Ellipsoid::sphere(Vector3::new(0.5, 0.02, 0.0), 0.1).unwrap()],
        table: None,
        workspace: None,
    };
    let full = Planner {
        dmp: &dmp,
        predictor: &Fixed,
        options,
    }
    .plan(&request)
    .unwrap();
    assert!(
        !full.budget_exhausted && full.rollouts > 1,
        "{}",
        full.rollouts
    );
    options.tuning.max_rollouts = 1;
    let planner = Planner {
        dmp: &dmp,
        predictor: &Fixed,
        options,
    };
    let plan = planner.plan(&request).unwrap();
    assert_eq!(plan.rollouts, 1);
    assert!(plan.budget_exhausted);
    let verdict = crate::verdict::judge(&plan, &request, &Default::default());
    assert!(!verdict.passed());
    assert!(
        verdict
            .failures
            .iter()
            .any(|f| matches!(f, crate::verdict::Failure::BudgetExhausted { rollouts: 1 }))
    );
    options.tuning.max_rollouts = 0;
    let none = Planner {
        dmp: &dmp,
        predictor: &Fixed,
        options,
    };
    assert!(none.plan(&request).is_err());
}

#[test]
fn bad_requests_are_errors() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let planner = Planner {
        dmp: &dmp,
        predictor: &Fixed,
        options: PlannerOptions::default(),
    };
    let kind = |r: &PlanRequest| planner.plan(r).unwrap_err().kind();
    let mut r = request(vec![
        sphere([0.5, 0.0, 0.0], 0.1),
        sphere([0.0, 0.0, 0.0], 0.1),
    ]);
    let e = planner.plan(&r).unwrap_err();
    assert!(matches!(e, Error::StartInObstacle { obstacle: 1 }), "{e}");
    r.obstacles = vec![sphere([1.0, 0.0, 0.0], 0.1)];
    assert_eq!(kind(&r), ErrorKind::GoalInObstacle);
    r.obstacles.clear();
    r.goal = r.start;
    assert_eq!(kind(&r), ErrorKind::DegenerateBaseline);
    let mut r = request(vec![]);
    r.requested_clearance = f64::NAN;
    assert_eq!(kind(&r), ErrorKind::InvalidInput);
    r.requested_clearance = 0.1;
    r.start.x = f64::INFINITY;
    assert_eq!(kind(&r), ErrorKind::InvalidInput);
}
