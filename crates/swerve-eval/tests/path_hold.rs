//! Away from its obstacles a modulated LASA motion is the demonstrated one: the obstacles'
//! terms confined to `2 Delta` of them and the hold to the pre-planned path
//! (`swerve::action::coupling::{Reach, PathHold}`) bring the stray from the obstacle-free
//! rollout down without giving up clearance or arrival.

use std::path::PathBuf;

use swerve::action::dmp::DmpParams;
use swerve::decision::regressor_chain::RegressorChain;
use swerve::planner::{HOLD_FACTOR, Planner, PlannerOptions, ReachBand};
use swerve_eval::experiment::demonstrations::{Layout, Scene, measure_plan, placed_shapes, scenes};

/// Curved shapes whose obstacles sit on the arc.
const SHAPES: [&str; 3] = ["BendedLine", "NShape", "Leaf_2"];

/// Per on-path scene of [`SHAPES`]: (stray in m, clearance over Delta, arrived, collided).
fn outcomes(options: &PlannerOptions) -> Vec<(f64, f64, bool, bool)> {
    let lasa = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/lasa"));
    let chain = RegressorChain::embedded_default().unwrap();
    let shapes = placed_shapes(&lasa, DmpParams::default()).unwrap();
    let all = scenes(&shapes, 2019).unwrap();
    let picked: Vec<&Scene> = all
        .iter()
        .filter(|s| SHAPES.contains(&shapes[s.shape].name.as_str()) && s.layout == Layout::OnPath)
        .collect();
    assert!(picked.len() >= 30, "{} scenes", picked.len());
    picked
        .iter()
        .map(|s| {
            let shape = &shapes[s.shape];
            let plan = Planner::new(&shape.dmp, &chain)
                .options(*options)
                .plan(&s.request)
                .unwrap();
            let m = measure_plan(&plan, s, shape.dmp.duration());
            (
                m.stray,
                m.clearance / s.request.requested_clearance,
                m.arrived,
                m.collided,
            )
        })
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn the_held_motion_strays_less_and_keeps_its_clearance() {
    let held = PlannerOptions::default();
    assert_eq!(held.reach, Some(ReachBand::default()));
    assert_eq!(held.hold, Some(HOLD_FACTOR));
    let held = outcomes(&held);
    let mut free = PlannerOptions::default();
    free.reach = None;
    free.hold = None;
    let free = outcomes(&free);
    assert!(held.iter().all(|o| o.2 && !o.3 && o.1 >= 0.8), "{held:?}");
    let (h, f) = (
        median(held.iter().map(|o| o.0).collect()),
        median(free.iter().map(|o| o.0).collect()),
    );
    // Measured: 2.0 cm held, 6.3 cm not.
    assert!(h < 0.4 * f && h < 0.025, "median stray {h} held, {f} not");
}
