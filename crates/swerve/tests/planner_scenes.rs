//! The planner with the shipped regressor chain on the scenes of the issue: several obstacles
//! in a row (Fig. 4b, Fig. 8b).

use nalgebra::Vector3;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::planner::{PlanRequest, Planner, PlannerOptions};

fn request(obstacles: Vec<Ellipsoid>, goal: Vector3<f64>, clearance: f64) -> PlanRequest {
    PlanRequest {
        start: Vector3::zeros(),
        goal,
        clearance,
        obstacles,
        table: None,
        workspace: None,
    }
}

#[test]
fn three_obstacles_in_a_row_all_keep_the_clearance() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let chain = RegressorChain::embedded_default().unwrap();
    let planner = Planner {
        dmp: &dmp,
        predictor: &chain,
        options: PlannerOptions::default(),
    };
    for (goal, row, clearance) in [
        (
            1.5,
            [(0.4, 0.0, 0.0), (0.75, 0.03, 0.0), (1.1, -0.02, 0.02)],
            0.1,
        ),
        (
            2.0,
            [(0.5, 0.0, 0.0), (1.0, 0.0, 0.03), (1.5, 0.02, 0.0)],
            0.15,
        ),
    ] {
        let obstacles = row
            .iter()
            .map(|&(x, y, z)| {
                Ellipsoid::axis_aligned(Vector3::new(x, y, z), Vector3::new(0.06, 0.08, 0.07))
                    .unwrap()
            })
            .collect();
        let plan = planner
            .plan(&request(obstacles, Vector3::new(goal, 0.0, 0.0), clearance))
            .unwrap();
        assert_eq!(plan.preplanned_metrics.collisions, 3);
        for (i, o) in plan.obstacles.iter().enumerate() {
            eprintln!("goal {goal}: obstacle {i} clearance {:.3}", o.clearance);
            assert!(
                o.clearance >= 0.9 * clearance,
                "obstacle {i}: {:.3} < 0.9 x {clearance}",
                o.clearance
            );
        }
        assert!(
            plan.metrics.convergence < 0.03,
            "convergence {}",
            plan.metrics.convergence
        );
    }
}
