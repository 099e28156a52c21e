//! The README's library example: plan past one ellipsoid with the shipped regressor chain.
//!
//! `cargo run --release -p swerve --example plan`

use nalgebra::Vector3;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::planner::{PlanRequest, Planner, PlannerOptions};

fn main() -> Result<(), swerve::Error> {
    let dmp = Dmp::straight_line(DmpParams::default())?;
    let chain = RegressorChain::embedded_default()?;
    let request = PlanRequest {
        start: Vector3::zeros(),
        goal: Vector3::new(1.0, 0.0, 0.0),
        clearance: 0.15,
        obstacles: vec![Ellipsoid::axis_aligned(
            Vector3::new(0.5, 0.05, 0.0),
            Vector3::new(0.1, 0.08, 0.06),
        )?],
        table: None,
        workspace: None,
    };
    let plan = Planner {
        dmp: &dmp,
        predictor: &chain,
        options: PlannerOptions::default(),
    }
    .plan(&request)?;
    println!(
        "clearance {:.3} m, convergence {:.1} mm",
        plan.metrics.clearance,
        plan.metrics.convergence * 1e3
    );
    Ok(())
}
