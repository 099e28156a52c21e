//! Away from its obstacles a modulated LASA motion is the demonstrated one: the obstacles'
//! terms confined to `2 Delta` of them and the hold to the pre-planned path
//! (`swerve::action::coupling::{Reach, PathHold}`) bring the stray from the obstacle-free
//! rollout down without giving up clearance or arrival.

use std::path::PathBuf;

use swerve::action::dmp::DmpParams;
use swerve::decision::regressor_chain::RegressorChain;
use swerve::planner::{HOLD_FACTOR, Planner, PlannerOptions, ReachBand};
use swerve_eval::experiment::demonstrations::{
    Layout, Measured, PlacedShape, Scene, measure_plan, placed_shapes, scenes,
};

/// Curved shapes whose obstacles sit on the arc.
const SHAPES: [&str; 3] = ["BendedLine", "NShape", "Leaf_2"];

/// The demonstrations experiment's shapes and scenes, and the chain.
fn lasa() -> (Vec<PlacedShape>, Vec<Scene>, RegressorChain) {
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/lasa"));
    let shapes = placed_shapes(&dir, DmpParams::default()).unwrap();
    let all = scenes(&shapes, 2019).unwrap();
    (shapes, all, RegressorChain::embedded_default().unwrap())
}

/// `s` planned with `options` and measured as the experiment measures it.
fn planned(
    shapes: &[PlacedShape],
    chain: &RegressorChain,
    s: &Scene,
    options: &PlannerOptions,
) -> Measured {
    let shape = &shapes[s.shape];
    let plan = Planner::new(&shape.dmp, chain)
        .options(*options)
        .plan(&s.request)
        .unwrap();
    measure_plan(&plan, s, shape.dmp.duration())
}

/// Per on-path scene of [`SHAPES`]: (stray in m, clearance over Delta, arrived, collided).
fn outcomes(options: &PlannerOptions) -> Vec<(f64, f64, bool, bool)> {
    let (shapes, all, chain) = lasa();
    let picked: Vec<&Scene> = all
        .iter()
        .filter(|s| SHAPES.contains(&shapes[s.shape].name.as_str()) && s.layout == Layout::OnPath)
        .collect();
    assert!(picked.len() >= 30, "{} scenes", picked.len());
    picked
        .iter()
        .map(|s| {
            let m = planned(&shapes, &chain, s, options);
            (
                m.stray.distance,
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
    // The hold alone: rejoined (`planner::rejoin`), both paths are the pre-planned one's
    // away from the obstacles.
    let mut held = PlannerOptions::default();
    assert_eq!(held.reach, Some(ReachBand::default()));
    assert_eq!(held.hold, Some(HOLD_FACTOR));
    held.rejoin = false;
    let held = outcomes(&held);
    let mut free = PlannerOptions::default();
    free.reach = None;
    free.hold = None;
    free.rejoin = false;
    let free = outcomes(&free);
    assert!(held.iter().all(|o| o.2 && !o.3 && o.1 >= 0.8), "{held:?}");
    let (h, f) = (
        median(held.iter().map(|o| o.0).collect()),
        median(free.iter().map(|o| o.0).collect()),
    );
    eprintln!("median stray {h:.4} m held, {f:.4} m not");
    // Measured: 2.0 cm held, 6.1 cm not.
    assert!(h < 0.4 * f && h < 0.025, "median stray {h} held, {f} not");
}

/// Rejoined (`planner::rejoin`, the default), away from the obstacles the path is the
/// pre-planned one's: the held paths of the same scenes stray a median 2 cm.
#[test]
fn the_rejoined_motion_is_the_demonstrated_one_away_from_the_obstacles() {
    let rejoined = outcomes(&PlannerOptions::default());
    assert!(
        rejoined.iter().all(|o| o.2 && !o.3 && o.1 >= 0.8),
        "{rejoined:?}"
    );
    let strays: Vec<f64> = rejoined.iter().map(|o| o.0).collect();
    let within = strays.iter().filter(|&&d| d <= 5e-3).count();
    let m = median(strays.clone());
    eprintln!(
        "rejoined: median stray {m:.5} m, {within} of {} within 5 mm",
        strays.len()
    );
    assert!(m < 1e-3, "median stray {m}");
    // Measured: a median of 0.4 mm, 32 of 36 within 5 mm.
    assert!(
        within * 10 >= strays.len() * 8,
        "{within} of {}",
        strays.len()
    );
}

/// Between two obstacles the rollout's own time is all a splice has, and a motion that bulges
/// out between two close obstacles has nothing to replay: with the replay's pace fitted to the
/// rollout's, the back searches and the bridges (`planner::rejoin`), the two-obstacle scenes
/// of three shapes whose paths pass both obstacles close together.
#[test]
fn between_two_obstacles_the_rejoined_motion_is_the_demonstrated_one() {
    let (shapes, all, chain) = lasa();
    let picked: Vec<&Scene> = all
        .iter()
        .filter(|s| {
            ["CShape", "GShape", "JShape_2"].contains(&shapes[s.shape].name.as_str())
                && s.layout == Layout::Two
        })
        .collect();
    assert!(picked.len() >= 30, "{} scenes", picked.len());
    let measured: Vec<Measured> = picked
        .iter()
        .map(|s| planned(&shapes, &chain, s, &PlannerOptions::default()))
        .collect();
    assert!(measured.iter().all(|m| m.arrived && !m.collided));
    let within = measured.iter().filter(|m| m.stray.distance <= 5e-3).count();
    eprintln!("{within} of {} within 5 mm", measured.len());
    // Measured: 29 of 36 (21 before the paces, back searches and bridges).
    assert!(within >= 27, "{within} of {}", measured.len());
}

/// Why the 5 mm stray at `2 Delta` is out of reach for a smooth avoidance of an
/// obstacle centred on the path (the README's number): a path that leaves the straight free
/// path where it is `2 Delta` from a ball of radius `a` and turns on a circle of radius `rho`
/// keeps `Delta` only if `rho <= Delta (2a + 3 Delta) / (2 (a + Delta))`, about `Delta`.
#[test]
fn the_stray_target_needs_turns_of_radius_about_delta() {
    let (a, delta) = (0.08f64, 0.03f64);
    let bound = delta * (2.0 * a + 3.0 * delta) / (2.0 * (a + delta));
    // The closest the arc of radius rho (from x0 = -(a + 2 Delta), heading +x, turning away
    // from the ball at the origin) comes to the ball's surface, sampled over a half turn.
    let closest = |rho: f64| {
        let x0 = -(a + 2.0 * delta);
        (0..=20_000)
            .map(|k| {
                let phi = std::f64::consts::PI * k as f64 / 20_000.0;
                let (x, y) = (x0 + rho * phi.sin(), rho * (1.0 - phi.cos()));
                x.hypot(y) - a
            })
            .fold(f64::INFINITY, f64::min)
    };
    assert!((closest(bound) - delta).abs() < 1e-6, "{}", closest(bound));
    assert!(closest(1.1 * bound) < delta - 1e-3);
    // 3.4 cm for a = 8 cm at Delta = 3 cm: about 10 m/s^2 across the path at 0.6 m/s.
    assert!((bound - 0.0341).abs() < 1e-4, "{bound}");
    assert!((0.6f64.powi(2) / bound - 10.56).abs() < 0.05);
}

/// The largest overshoot past the goal over every scene of the shapes `names` planned with
/// `options`, each of which must arrive without collision.
fn worst_overshoot(names: &[&str], options: &PlannerOptions) -> f64 {
    let (shapes, all, chain) = lasa();
    let picked: Vec<&Scene> = all
        .iter()
        .filter(|s| names.contains(&shapes[s.shape].name.as_str()))
        .collect();
    assert!(picked.len() >= 30 * names.len(), "{} scenes", picked.len());
    picked
        .iter()
        .map(|s| {
            let m = planned(&shapes, &chain, s, options);
            assert!(m.arrived && !m.collided);
            m.overshoot
        })
        .fold(0.0, f64::max)
}

/// A motion that cut a bend runs ahead of its phase; held back along the path, it reaches the
/// goal in step with the demonstration. The Zshape's pre-planned path comes within 5 mm of
/// the goal, leaves it by 12 mm and comes back; met early and from another direction, that
/// hook was an overshoot of 6-19 mm in the Zshape scenes of `swerve reproduce
/// demonstrations` before the hold held back (every one is within 5 mm now).
#[test]
fn a_motion_ahead_of_its_time_meets_the_goal_in_step() {
    let worst = worst_overshoot(&["Zshape"], &PlannerOptions::default());
    eprintln!("Zshape: overshoot past the goal at most {worst:.4} m");
    assert!(worst <= 5e-3, "{worst}");
}

/// Angle's and Multi_Models_2's demonstrations reach the goal, leave it by 3-5 cm and come
/// back. Held at that first pass (the hold faded by the length along the path alone), a motion
/// skipped the excursion and settled from another direction: 5.8 and 5.5 mm past the goal
/// beyond the pre-planned path's. Released where the path passes its end point: within 5 mm.
#[test]
fn a_demonstration_that_leaves_its_goal_and_comes_back_is_released_there() {
    let worst = worst_overshoot(&["Angle", "Multi_Models_2"], &PlannerOptions::default());
    eprintln!("Angle, Multi_Models_2: overshoot past the goal at most {worst:.4} m");
    assert!(worst <= 5e-3, "{worst}");
}

/// LShape's motions that cut the L's corner round two obstacles reach the goal ahead of
/// their phase, the forcing term still driving them at the pre-planned speed: without the
/// goal plane (`swerve::action::coupling::GoalPlane`) they run past it by more than 5 mm
/// (12 mm at `Delta` = 0.10 m); rolled out again under a plane across their own approach, by
/// at most 5 mm.
#[test]
fn the_goal_plane_stops_a_motion_that_arrives_early() {
    let mut without = PlannerOptions::default();
    without.goal_plane = false;
    let (off, on) = (
        worst_overshoot(&["LShape"], &without),
        worst_overshoot(&["LShape"], &PlannerOptions::default()),
    );
    eprintln!(
        "LShape: overshoot past the goal at most {off:.4} m without the plane, {on:.4} m with it"
    );
    assert!(off > 8e-3, "{off}");
    assert!(on <= 5e-3, "{on}");
}
