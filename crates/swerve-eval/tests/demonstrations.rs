//! The LASA experiment's scenes that once did not arrive: the shapes whose rollouts crept
//! round the goal under eq (8)'s term (see `swerve::action::coupling::GoalRelease`).

use std::path::PathBuf;

use swerve::action::dmp::DmpParams;
use swerve::decision::regressor_chain::RegressorChain;
use swerve::planner::{Planner, PlannerOptions};
use swerve_eval::experiment::demonstrations::{Scene, measure_plan, placed_shapes, scenes};

/// The shapes of the three LASA scenes (of 1,075) that did not arrive within `3 tau T`
/// before the goal release.
const SHAPES: [&str; 3] = ["Multi_Models_2", "RShape", "Spoon"];

fn lasa() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/lasa"))
}

/// Per scene of [`SHAPES`]: (arrived, clearance over Delta, collided) with `options`.
fn outcomes(options: &PlannerOptions) -> Vec<(bool, f64, bool)> {
    let chain = RegressorChain::embedded_default().unwrap();
    let shapes = placed_shapes(&lasa(), DmpParams::default()).unwrap();
    let all = scenes(&shapes, 2019).unwrap();
    let picked: Vec<&Scene> = all
        .iter()
        .filter(|s| SHAPES.contains(&shapes[s.shape].name.as_str()))
        .collect();
    assert_eq!(picked.len(), 3 * 36 - 1, "the experiment's draws changed");
    picked
        .iter()
        .map(|s| {
            let shape = &shapes[s.shape];
            let plan = Planner {
                dmp: &shape.dmp,
                predictor: &chain,
                options: *options,
            }
            .plan(&s.request)
            .unwrap();
            let m = measure_plan(&plan, s, shape.dmp.duration());
            (
                m.arrived,
                m.clearance / s.request.requested_clearance,
                m.collided,
            )
        })
        .collect()
}

#[test]
fn with_the_goal_release_every_scene_arrives_and_keeps_its_clearance() {
    let on = outcomes(&PlannerOptions::default());
    assert!(on.iter().all(|o| o.0), "{on:?}");
    assert!(on.iter().all(|o| !o.2 && o.1 >= 0.8), "{on:?}");
    let mut off = PlannerOptions::default();
    off.goal_release = false;
    // Rejoined, a motion ends as the pre-planned one does and arrives with or without the
    // release: the rollout's own end is what the release is for.
    off.rejoin = false;
    let off = outcomes(&off);
    let missed = off.iter().filter(|o| !o.0).count();
    assert!(
        missed >= 1,
        "without the release every scene arrives: {off:?}"
    );
}
