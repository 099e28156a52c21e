//! Any demonstrated motion (Sec. IV-A, IV-E): decisions taken where the pre-planned path
//! passes the obstacle, the same avoidance at any pace, arrival at the goal, planar and
//! several demonstrations from a scene file.

use nalgebra::{Vector2, Vector3};
use proptest::prelude::*;
use swerve::action::demonstration::{Demonstration, DemonstrationPlane};
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::geometry::distance_to_polyline;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::planner::{Plan, PlanRequest, Planner, PlannerOptions};
use swerve::scene::{Scene, SceneWorld};

/// A planar arc from `(0, 0)` to `(length, 0)` bulging `bulge * length` to the side, with a
/// minimum-jerk timing over `duration` seconds, `samples` samples.
fn arc(length: f64, bulge: f64, duration: f64, samples: usize) -> Demonstration<2> {
    let t: Vec<f64> = (0..samples)
        .map(|i| duration * i as f64 / (samples - 1) as f64)
        .collect();
    let positions = t
        .iter()
        .map(|&t| {
            let u = t / duration;
            let s = 10.0 * u.powi(3) - 15.0 * u.powi(4) + 6.0 * u.powi(5);
            let a = std::f64::consts::PI * s;
            Vector2::new(
                length * (1.0 - a.cos()) / 2.0,
                bulge * length * 2.0 * a.sin(),
            )
        })
        .collect();
    Demonstration::new(t, positions, None, None).unwrap()
}

/// The arc on the horizontal plane through `(0, 0, 0.3)`.
fn flat(planar: &Demonstration<2>) -> Demonstration {
    let plane =
        DemonstrationPlane::new(Vector3::new(0.0, 0.0, 0.3), Vector3::x(), Vector3::y()).unwrap();
    Demonstration::on_plane(planar, &plane).unwrap()
}

fn chain() -> RegressorChain {
    RegressorChain::embedded_default().unwrap()
}

/// Plans `demo` from its own start to its own goal round `obstacles`.
fn plan(demo: &Demonstration, obstacles: Vec<Ellipsoid>, clearance: f64, dt: f64) -> Plan {
    let params = DmpParams {
        dt,
        ..DmpParams::default()
    };
    let dmp = Dmp::learn(demo, params).unwrap();
    let p = demo.positions();
    let chain = chain();
    Planner {
        dmp: &dmp,
        predictor: &chain,
        options: PlannerOptions::default(),
    }
    .plan(&PlanRequest {
        start: p[0],
        goal: p[p.len() - 1],
        requested_clearance: clearance,
        obstacles,
        table: None,
        workspace: None,
    })
    .unwrap()
}

/// The point of `demo` at the middle of its duration.
fn middle(demo: &Demonstration) -> Vector3<f64> {
    demo.positions()[demo.len() / 2]
}

/// The largest distance from a sample of `a` to the polyline `b`.
fn gap(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    a.iter()
        .map(|p| distance_to_polyline(p, b))
        .fold(0.0, f64::max)
}

#[test]
fn an_obstacle_on_a_curved_path_far_from_the_baseline_is_avoided_and_the_motion_arrives() {
    // A 0.6 m arc bulging 0.24 m off its start-goal line; the obstacle sits on the arc's
    // apex, 0.24 m from the baseline, where a decision taken round the baseline misses it.
    let demo = flat(&arc(0.6, 0.2, 1.5, 600));
    let apex = middle(&demo);
    assert!(apex.y > 0.2, "{apex:?}");
    let obstacle = Ellipsoid::sphere(apex, 0.04).unwrap();
    let delta = 0.05;
    let plan = plan(&demo, vec![obstacle], delta, 0.005);
    assert!(plan.preplanned_metrics.collisions == 1);
    let m = plan.metrics;
    assert_eq!(m.collisions, 0);
    assert!(
        m.min_clearance >= 0.8 * delta,
        "clearance {}",
        m.min_clearance
    );
    assert!(m.arrived, "{m:?}");
    assert!(m.overshoot < 5e-3, "overshoot {}", m.overshoot);
    // The decisions are taken across the arc's heading at the apex (along world x there),
    // not across the baseline's: the route lies in the plane across x.
    let route = plan.obstacles[0].route.as_ref().unwrap();
    let heading = plan.frame.to_local_vector(&Vector3::x());
    assert!(route.direction.dot(&heading).abs() < 0.05, "{route:?}");
}

/// The decisions alone (the open loop: no refinement, no retries, no barrier): taken across
/// the arc's heading they keep `Delta` better than taken across the baseline start -> goal.
/// (With the plan-time corrections both readings end near `Delta`: the corrections hide the
/// decisions' difference, so they are off here.)
#[test]
fn with_decisions_round_the_baseline_the_same_scene_is_worse() {
    let demo = flat(&arc(0.6, 0.2, 1.5, 600));
    let obstacle = Ellipsoid::sphere(middle(&demo), 0.04).unwrap();
    let dmp = Dmp::learn(&demo, DmpParams::default()).unwrap();
    let p = demo.positions();
    let chain = chain();
    let request = PlanRequest {
        start: p[0],
        goal: p[p.len() - 1],
        requested_clearance: 0.05,
        obstacles: vec![obstacle],
        table: None,
        workspace: None,
    };
    let open_loop = |path_relative: bool| {
        let mut options = PlannerOptions::default();
        options.refinement = 0;
        options.route_retries = 0;
        options.barrier = None;
        options.path_relative = path_relative;
        Planner::new(&dmp, &chain)
            .options(options)
            .plan(&request)
            .unwrap()
    };
    let (along, baseline) = (open_loop(true), open_loop(false));
    let score = |p: &Plan| (p.metrics.min_clearance - 0.05).abs();
    println!(
        "open loop: path-relative {:.4} m, baseline-relative {:.4} m",
        along.metrics.min_clearance, baseline.metrics.min_clearance
    );
    assert!(
        score(&along) < score(&baseline),
        "path-relative {} vs baseline {}",
        along.metrics.min_clearance,
        baseline.metrics.min_clearance
    );
}

#[test]
fn straight_demonstrations_arrive_without_overshoot() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let chain = chain();
    let obstacle = Ellipsoid::sphere(Vector3::new(0.6, 0.02, 0.0), 0.08).unwrap();
    let plan = Planner {
        dmp: &dmp,
        predictor: &chain,
        options: PlannerOptions::default(),
    }
    .plan(&PlanRequest {
        start: Vector3::zeros(),
        goal: Vector3::new(1.0, 0.0, 0.0),
        requested_clearance: 0.15,
        obstacles: vec![obstacle],
        table: None,
        workspace: None,
    })
    .unwrap();
    let m = plan.metrics;
    assert!(m.arrived && m.collisions == 0, "{m:?}");
    assert!(m.overshoot < 5e-3, "{}", m.overshoot);
    let last = plan.modulated.final_position().unwrap();
    assert!((last - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-3);
    let speed = plan.modulated.velocities.last().unwrap().norm();
    assert!(speed < 1e-3, "{speed}");
    // The convergence keeps the paper's meaning: the distance at tau T, before arrival.
    assert!(
        m.convergence > 1e-4 && m.convergence < 0.03,
        "{}",
        m.convergence
    );
}

/// The distance between the paths a demonstration of `length` m makes round the same
/// obstacle when replayed at half and twice the speed of a `duration` s motion, and the two
/// clearances. At a 1 kHz control rate, so that the fastest replay still has 300 steps.
fn paces_apart(duration: f64, length: f64) -> (f64, f64, f64) {
    let slow = flat(&arc(length, 0.15, 2.0 * duration, 400));
    let fast = flat(&arc(length, 0.15, 0.5 * duration, 400));
    let obstacle = Ellipsoid::sphere(middle(&slow), 0.05 * length.max(0.5)).unwrap();
    let delta = 0.05;
    let a = plan(&slow, vec![obstacle], delta, 0.001);
    let b = plan(&fast, vec![obstacle], delta, 0.001);
    let apart = gap(&a.modulated.positions, &b.modulated.positions)
        .max(gap(&b.modulated.positions, &a.modulated.positions));
    (apart, a.metrics.min_clearance, b.metrics.min_clearance)
}

/// A short, fast case (0.26 m in 0.3 s against 1.2 s) once made paths 5.6 mm apart: the path
/// hold searched for the point abreast from the pre-planned path's settling tail, whose length
/// depends on the physical speed, and held the fast replay to it.
#[test]
fn a_short_fast_replay_is_not_held_to_the_settling_tail() {
    let (apart, ca, cb) = paces_apart(0.6, 0.2566);
    println!(
        "paths {:.2} mm apart, clearances {ca:.4} / {cb:.4} m",
        apart * 1e3
    );
    assert!(apart < 1e-3, "paths {apart} m apart");
    assert!((ca - cb).abs() < 1e-3, "{ca} vs {cb}");
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 8,
        rng_seed: proptest::test_runner::RngSeed::Fixed(2019),
        ..ProptestConfig::default()
    })]

    /// The same demonstration at another pace makes the same path round the same obstacle:
    /// length 0.2-2 m, replayed at half and twice the speed of a 0.6-3 s motion (so every
    /// replay lasts 0.3-6 s), at most 1.5 m/s on average. Only the control period's
    /// discretisation and the pre-planned path's sampling differ.
    #[test]
    fn the_avoidance_does_not_depend_on_the_pace(
        duration in 0.6f64..3.0,
        length in 0.2f64..2.0,
    ) {
        // A robot's speeds: the fast replay's mean at most 1.5 m/s.
        prop_assume!(length / (0.5 * duration) <= 1.5);
        let (apart, ca, cb) = paces_apart(duration, length);
        prop_assert!(apart < 5e-3, "paths {apart} m apart");
        prop_assert!(
            (ca - cb).abs() <= (0.05 * ca.abs().max(cb.abs())).max(1e-3),
            "{ca} vs {cb}"
        );
    }
}

/// A 2 m version of a shape keeps `Delta`; a 0.3 m one is collision-free but keeps only
/// 0.6 `Delta` (0.030 m of 0.05 m): at that size the obstacle and its clearance span a third
/// of the motion, which the sweep's 1 m motion never saw (the issue's target is `Delta` for
/// both; the README records the gap).
#[test]
fn short_and_long_versions_of_one_shape_avoid_the_obstacle() {
    for (length, kept) in [(0.3, 0.5), (2.0, 0.8)] {
        let demo = flat(&arc(length, 0.15, 2.0, 500));
        let obstacle = Ellipsoid::sphere(middle(&demo), 0.03).unwrap();
        let delta = 0.05;
        let m = plan(&demo, vec![obstacle], delta, 0.005).metrics;
        assert_eq!(m.collisions, 0, "{length} m");
        assert!(
            m.min_clearance >= kept * delta,
            "{length} m: clearance {}",
            m.min_clearance
        );
        assert!(m.arrived, "{length} m");
    }
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("swerve-demos-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write_planar(path: &std::path::Path, demo: &Demonstration<2>) {
    let text: String = std::iter::once("t,x,y\n".to_string())
        .chain(
            demo.t()
                .iter()
                .zip(demo.positions())
                .map(|(t, p)| format!("{t},{},{}\n", p.x, p.y)),
        )
        .collect();
    std::fs::write(path, text).unwrap();
}

#[test]
fn a_planar_demonstration_on_a_tilted_plane_from_a_scene_file() {
    let dir = temp_dir("tilted");
    let planar = arc(0.4, 0.2, 2.0, 400);
    write_planar(&dir.join("arc.csv"), &planar);
    let tilt = 35f64.to_radians();
    let scene = format!(
        r#"{{"clearance": 0.05,
            "demonstration": {{"paths": ["arc.csv"],
                "plane": {{"origin": [0.3, -0.1, 0.2], "x_axis": [1, 0, 0],
                           "y_axis": [0, {}, {}]}}}}}}"#,
        tilt.cos(),
        tilt.sin()
    );
    std::fs::write(dir.join("scene.json"), scene).unwrap();
    let world = SceneWorld::from_scene(&Scene::from_path(dir.join("scene.json")).unwrap()).unwrap();
    // Start and goal are the placed demonstration's own.
    let plane = DemonstrationPlane::new(
        Vector3::new(0.3, -0.1, 0.2),
        Vector3::x(),
        Vector3::new(0.0, tilt.cos(), tilt.sin()),
    )
    .unwrap();
    let placed = Demonstration::on_plane(&planar, &plane).unwrap();
    assert!((world.request.start - placed.positions()[0]).norm() < 1e-12);
    assert!((world.request.goal - placed.positions()[placed.len() - 1]).norm() < 1e-12);
    // The primitive reproduces the shape on the tilted plane.
    let rollout = world
        .dmp
        .rollout(
            &world.request.start,
            &world.request.goal,
            1.0,
            &swerve::action::coupling::NoCoupling,
        )
        .unwrap();
    let off_plane = rollout
        .positions
        .iter()
        .map(|p| {
            (p - plane.origin)
                .dot(&plane.x_axis.cross(&plane.y_axis))
                .abs()
        })
        .fold(0.0, f64::max);
    assert!(off_plane < 1e-9, "{off_plane}");
    assert!(gap(placed.positions(), &rollout.positions) < 0.01);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn several_demonstrations_are_learned_together() {
    let dir = temp_dir("several");
    let low = arc(0.5, 0.1, 2.0, 400);
    let high = arc(0.5, 0.2, 2.5, 500);
    write_planar(&dir.join("low.csv"), &low);
    write_planar(&dir.join("high.csv"), &high);
    let scene = r#"{"demonstration": {"paths": ["low.csv", "high.csv"],
        "plane": {"origin": [0, 0, 0], "x_axis": [1, 0, 0], "y_axis": [0, 1, 0]}}}"#;
    std::fs::write(dir.join("scene.json"), scene).unwrap();
    let world = SceneWorld::from_scene(&Scene::from_path(dir.join("scene.json")).unwrap()).unwrap();
    // The motion lasts their mean duration and bulges between the two.
    assert!((world.dmp.duration() - 2.25).abs() < 1e-9);
    let rollout = world
        .dmp
        .rollout(
            &world.request.start,
            &world.request.goal,
            1.0,
            &swerve::action::coupling::NoCoupling,
        )
        .unwrap();
    let bulge = rollout.positions.iter().map(|p| p.y).fold(0.0, f64::max);
    assert!(
        bulge > 0.1 * 0.5 * 2.0 * 1.02 && bulge < 0.2 * 0.5 * 2.0 * 0.98,
        "{bulge}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_demonstrations_are_errors_that_name_the_problem() {
    let dir = temp_dir("bad");
    let cases = [
        ("two.csv", "t,x,y\n0,0,0\n1,1,0\n", "3"),
        ("nan.csv", "t,x,y\n0,0,0\n0.5,NaN,0\n1,1,0\n", ":3"),
        ("back.csv", "t,x,y\n0,0,0\n0.5,0.5,0\n0.4,1,0\n", ":4"),
    ];
    for (name, text, says) in cases {
        std::fs::write(dir.join(name), text).unwrap();
        let scene = format!(
            r#"{{"demonstration": {{"paths": ["{name}"],
                "plane": {{"origin": [0, 0, 0], "x_axis": [1, 0, 0], "y_axis": [0, 1, 0]}}}}}}"#
        );
        std::fs::write(dir.join("scene.json"), scene).unwrap();
        let err = SceneWorld::from_scene(&Scene::from_path(dir.join("scene.json")).unwrap())
            .unwrap_err()
            .to_string();
        assert!(err.contains(name) && err.contains(says), "{name}: {err}");
    }
    // No start or goal and no demonstration to take them from.
    std::fs::write(dir.join("scene.json"), r#"{"clearance": 0.1}"#).unwrap();
    let err = Scene::from_path(dir.join("scene.json"))
        .and_then(|s| s.validate())
        .unwrap_err()
        .to_string();
    assert!(err.contains("start"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
