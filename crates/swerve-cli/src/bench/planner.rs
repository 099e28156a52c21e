//! Speed figures of the whole framework: `plan_5obs` (decisions and rollouts of the default
//! planner for five ellipsoids, refinement included), `plan_5obs_one_rollout` (the same
//! decisions and a single rollout, no refinement) and `plan_depth_frame_640x480` (the
//! perception of a synthetic 640 x 480 table-top frame, then the plan).

use nalgebra::Vector3;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::planner::{PlanRequest, Planner, PlannerOptions};

use super::Report;

/// Measures and prints this area's figures.
pub fn run(report: &mut Report) -> crate::CliResult {
    let dmp = Dmp::straight_line(DmpParams::default())?;
    let chain = RegressorChain::embedded_default()?;
    let planner = Planner {
        dmp: &dmp,
        predictor: &chain,
        options: PlannerOptions::default(),
    };
    let obstacles = (0..5)
        .map(|i| {
            let x = 0.25 + 0.25 * i as f64;
            Ellipsoid::axis_aligned(
                Vector3::new(x, 0.02 * (i as f64 - 2.0), 0.01 * i as f64),
                Vector3::new(0.05, 0.06, 0.05),
            )
        })
        .collect::<swerve::Result<Vec<_>>>()?;
    let five = PlanRequest {
        start: Vector3::zeros(),
        goal: Vector3::new(1.5, 0.0, 0.0),
        clearance: 0.1,
        obstacles,
        table: None,
        workspace: None,
    };
    report.time("plan_5obs", "ms", 5, 11, || {
        planner.plan(&five).map(|p| p.rollouts)
    });
    let open_loop = Planner {
        dmp: &dmp,
        predictor: &chain,
        options: PlannerOptions {
            refinement: 0,
            ..PlannerOptions::default()
        },
    };
    report.time("plan_5obs_one_rollout", "ms", 5, 11, || {
        open_loop.plan(&five).map(|p| p.rollouts)
    });

    let task = swerve_eval::demo::demo_task();
    let frame = task.render()?;
    report.time(
        "plan_depth_frame_640x480",
        "ms",
        2,
        11,
        || -> swerve_eval::Result<usize> { Ok(planner.plan(&task.perceive(&frame)?)?.rollouts) },
    );
    Ok(())
}
