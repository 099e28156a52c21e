//! The README's library example, also the crate's first doctest: plan past one ellipsoid
//! with the shipped regressor chain.
//!
//! `cargo run --release -p swerve --example plan`

use nalgebra::Vector3;
use swerve::prelude::*;

fn main() -> Result<()> {
    let dmp = Dmp::straight_line(DmpParams::default())?;
    let chain = RegressorChain::embedded_default()?;
    let ball = Ellipsoid::axis_aligned([0.5, 0.05, 0.0].into(), [0.1, 0.08, 0.06].into())?;
    let request = PlanRequest::new(Vector3::zeros(), Vector3::x(), 0.15).obstacles(vec![ball]);
    let plan = Planner::new(&dmp, &chain).plan(&request)?;
    let (clearance, miss) = (plan.metrics.min_clearance, plan.metrics.convergence * 1e3);
    println!("clearance {clearance:.3} m, convergence {miss:.1} mm");
    Ok(())
}
