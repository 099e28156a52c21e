//! Speed figures of the whole framework: `plan_5obs` (decisions and rollouts of the default
//! planner for five ellipsoids, refinement included), `plan_5obs_one_rollout` (the same
//! decisions and a single rollout, no refinement) and `plan_depth_frame_640x480` (the
//! perception of a synthetic 640 x 480 table-top frame, then the plan) and
//! `plan_curved_demo_3obs` (a 1,000-sample curved human demonstration, LASA's `Sshape`, with
//! three obstacles on its path, refinement included).

use nalgebra::Vector3;
use swerve::action::demonstration::{Demonstration, DemonstrationPlane};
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

    curved_demo(report, &chain)?;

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

/// `plan_curved_demo_3obs`: the LASA `Sshape` (1,000 samples, read from the repository's
/// `data/`) on the horizontal plane, three spheres on its path at 30, 50 and 70 % of its
/// samples.
fn curved_demo(report: &mut Report, chain: &RegressorChain) -> crate::CliResult {
    let path = "data/lasa/Sshape.csv";
    let planar = Demonstration::<2>::read_csv(path)
        .map_err(|e| format!("{e} (run `swerve bench` from the checkout's root)"))?;
    let plane = DemonstrationPlane::new(Vector3::new(0.5, 0.0, 0.3), Vector3::x(), Vector3::y())?;
    let demo = Demonstration::on_plane(&planar, &plane)?;
    let dmp = Dmp::learn(&demo, DmpParams::default())?;
    let points = demo.positions();
    let obstacles = [0.3, 0.5, 0.7]
        .iter()
        .map(|f| Ellipsoid::sphere(points[(f * points.len() as f64) as usize], 0.03))
        .collect::<swerve::Result<Vec<_>>>()?;
    let request = PlanRequest {
        start: points[0],
        goal: points[points.len() - 1],
        clearance: 0.05,
        obstacles,
        table: None,
        workspace: None,
    };
    let planner = Planner {
        dmp: &dmp,
        predictor: chain,
        options: PlannerOptions::default(),
    };
    report.time("plan_curved_demo_3obs", "ms", 5, 11, || {
        planner.plan(&request).map(|p| p.rollouts)
    });
    Ok(())
}
