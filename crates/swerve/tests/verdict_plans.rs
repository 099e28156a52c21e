//! The verdict on real plans of the shipped chain: the cases a hostile reading found reported
//! as fine (a path through the table, a motion too fast to avoid, one that stops short) fail
//! it, for the reason that applies, and an ordinary plan passes.

use nalgebra::Vector3;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::cost_rings::{TableConstraint, Workspace};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::planner::{PlanRequest, Planner, PlannerOptions};
use swerve::verdict::{Failure, VerdictOptions, check_request, judge};

fn request(start: [f64; 3], goal: [f64; 3], obstacles: Vec<Ellipsoid>) -> PlanRequest {
    PlanRequest {
        start: Vector3::from(start),
        goal: Vector3::from(goal),
        requested_clearance: 0.1,
        obstacles,
        table: None,
        workspace: None,
    }
}

fn ball(x: f64, y: f64) -> Ellipsoid {
    Ellipsoid::sphere(Vector3::new(x, y, 0.0), 0.1).unwrap()
}

#[test]
fn an_ordinary_plan_passes() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let chain = RegressorChain::embedded_default().unwrap();
    let planner = Planner {
        dmp: &dmp,
        predictor: &chain,
        options: PlannerOptions::default(),
    };
    let r = request([0.0; 3], [1.0, 0.0, 0.0], vec![ball(0.5, 0.05)]);
    let plan = planner.plan(&r).unwrap();
    let v = judge(&plan, &r, &VerdictOptions::default());
    assert!(v.passed(), "{v:?}");
    assert!(v.safe && v.arrived && v.lowered.is_empty());
}

/// A goal 0.2 m below the table: the straight line from 0.3 m above crosses the surface at
/// three fifths of the way; every sample below it is counted (the planner had no obstacle to
/// report), and the request is refused before planning.
#[test]
fn a_path_through_the_table_is_counted_sample_by_sample() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let chain = RegressorChain::embedded_default().unwrap();
    let planner = Planner {
        dmp: &dmp,
        predictor: &chain,
        options: PlannerOptions::default(),
    };
    let mut r = request([0.0, 0.0, 0.3], [1.0, 0.0, -0.2], Vec::new());
    r.table = Some(TableConstraint::new(Vector3::z(), 0.0, 0.0).unwrap());
    let plan = planner.plan(&r).unwrap();
    assert_eq!(plan.metrics.collisions, 0);
    let below = plan
        .modulated
        .positions
        .iter()
        .filter(|p| p.z < 0.0)
        .count();
    assert!(below > plan.modulated.len() / 4, "{below}");
    let v = judge(&plan, &r, &VerdictOptions::default());
    assert!(!v.safe);
    match &v.failures[0] {
        Failure::Table { samples, of, depth } => {
            assert_eq!((*samples, *of), (below, plan.modulated.len()));
            let lowest = plan
                .modulated
                .positions
                .iter()
                .map(|p| p.z)
                .fold(f64::INFINITY, f64::min);
            assert!((depth + lowest).abs() < 1e-12, "{depth} vs {lowest}");
        }
        other => panic!("{other:?}"),
    }
    let e = check_request(&r).unwrap_err().to_string();
    assert!(e.starts_with("invalid goal"), "{e}");
    // The same path leaving a workspace that ends at z = 0.
    r.table = None;
    r.workspace = Some(Workspace::Box {
        min: Vector3::new(-1.0, -1.0, 0.0),
        max: Vector3::new(2.0, 1.0, 1.0),
    });
    let v = judge(&plan, &r, &VerdictOptions::default());
    assert!(
        matches!(v.failures[0], Failure::Workspace { samples, .. } if samples == below),
        "{v:?}"
    );
}

/// `dt = 1e-9`: the straight line takes half a microsecond. The coupling terms act in the
/// DMP's phase time (see `action::dmp`), so the motion avoids the obstacle as it does at the
/// default control period: the verdict finds no collision, and the clearance is the default
/// rate's within a millimetre.
#[test]
fn a_motion_at_any_rate_avoids_alike() {
    let chain = RegressorChain::embedded_default().unwrap();
    let r = request([0.0; 3], [1.0, 0.0, 0.0], vec![ball(0.5, 0.0)]);
    let plan_at = |dt: f64| {
        let dmp = Dmp::straight_line(DmpParams {
            dt,
            ..DmpParams::default()
        })
        .unwrap();
        Planner {
            dmp: &dmp,
            predictor: &chain,
            options: PlannerOptions::default(),
        }
        .plan(&r)
        .unwrap()
    };
    let fast = plan_at(1e-9);
    let v = judge(&fast, &r, &VerdictOptions::default());
    assert!(
        !v.failures
            .iter()
            .any(|f| matches!(f, Failure::Collision { .. })),
        "{v:?}"
    );
    let normal = plan_at(DmpParams::default().dt);
    let gap = (fast.metrics.min_clearance - normal.metrics.min_clearance).abs();
    assert!(gap < 1e-3, "{gap}");
}

/// 100 balls 0.1 mm apart (exact copies are coupled once; these are not copies): a term each,
/// the motion goes round them but is centimetres short at tau T (with the terms' whole
/// range; confined and held to the pre-planned path, it arrives).
#[test]
fn a_motion_that_stops_short_does_not_arrive() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let chain = RegressorChain::embedded_default().unwrap();
    let mut options = PlannerOptions::default();
    options.reach = None;
    options.hold = None;
    let planner = Planner {
        dmp: &dmp,
        predictor: &chain,
        options,
    };
    let balls = (0..100)
        .map(|k| ball(0.5 + 1e-4 * k as f64, 0.02))
        .collect();
    let r = request([0.0; 3], [1.0, 0.0, 0.0], balls);
    let plan = planner.plan(&r).unwrap();
    let v = judge(&plan, &r, &VerdictOptions::default());
    assert!(!v.arrived, "{v:?}");
    // Short at tau T, where the convergence is measured.
    let short = plan.metrics.convergence;
    assert!(short > 0.02);
    assert!(v.failures.iter().any(
        |f| matches!(f, Failure::NotArrived { convergence, .. } if (convergence - short).abs() < 1e-12)
    ));
}
