//! Speed figures of the whole framework: `plan_5obs` (decisions and rollouts of the default
//! planner for five ellipsoids, refinement included), `plan_5obs_one_rollout` (the same
//! decisions and a single rollout, no refinement; `_without_rejoin`, the same without
//! `PlannerOptions::rejoin`, its baseline in the same run) and `plan_depth_frame_640x480` (the
//! perception of a synthetic 640 x 480 table-top frame, then the plan) and
//! `plan_curved_demo_3obs` (a 1,000-sample curved human demonstration, LASA's `Sshape`, with
//! three obstacles on its path, refinement included); and the cost in the number of
//! obstacles: `plan_1000_obstacles` (1,000 random spheres in a 3 x 2 x 2 m box,
//! [`swerve_eval::crowd::random_spheres`], seed 1) and `plan_100_far_obstacles` (the scene of
//! `plan_5obs` with 100 spheres at least 1 m from its path), with
//! `plan_100_far_obstacles_ratio`, its median over `plan_5obs`'s measured in the same run
//! (interleaved batches, so that a neighbour's load falls on both).

use nalgebra::Vector3;
use swerve::action::demonstration::{Demonstration, DemonstrationPlane};
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::planner::{PlanRequest, Planner, PlannerOptions};

use super::{Report, median_ns_per_call};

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
        requested_clearance: 0.1,
        obstacles,
        table: None,
        workspace: None,
    };
    report.time("plan_5obs", "ms", 5, 11, || {
        planner.plan(&five).map(|p| p.rollouts)
    });
    let open_loop = Planner::new(&dmp, &chain).refinement(0);
    report.time("plan_5obs_one_rollout", "ms", 5, 11, || {
        open_loop.plan(&five).map(|p| p.rollouts)
    });

    let mut without = PlannerOptions::default();
    without.rejoin = false;
    let unjoined = Planner::new(&dmp, &chain).options(without).refinement(0);
    report.time("plan_5obs_one_rollout_without_rejoin", "ms", 5, 11, || {
        unjoined.plan(&five).map(|p| p.rollouts)
    });
    curved_demo(report, &chain)?;
    crowds(report, &planner, &five)?;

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
        requested_clearance: 0.05,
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

/// `plan_1000_obstacles`, and `plan_100_far_obstacles` with its ratio to `plan_5obs`.
fn crowds(
    report: &mut Report,
    planner: &Planner<RegressorChain>,
    five: &PlanRequest,
) -> crate::CliResult {
    let crowd = swerve_eval::crowd::random_spheres(1000, 1)?;
    report.time("plan_1000_obstacles", "ms", 2, 11, || {
        planner.plan(&crowd).map(|p| p.rollouts)
    });
    if !report.wants("plan_100_far_obstacles") {
        return Ok(());
    }
    let far = swerve_eval::crowd::with_far_spheres(five, 100, 1)?;
    let (mut near_ns, mut far_ns) = (Vec::new(), Vec::new());
    for _ in 0..11 {
        near_ns.push(median_ns_per_call(5, 1, &mut || {
            planner.plan(five).map(|p| p.rollouts)
        }));
        far_ns.push(median_ns_per_call(5, 1, &mut || {
            planner.plan(&far).map(|p| p.rollouts)
        }));
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (near, far) = (median(&mut near_ns), median(&mut far_ns));
    report.figure("plan_100_far_obstacles", far / 1e6, "ms");
    report.figure("plan_100_far_obstacles_5obs", near / 1e6, "ms");
    report.figure("plan_100_far_obstacles_ratio", far / near, "x");
    Ok(())
}
