//! The online loop (Sec. I): obstacles that appear, move and vanish while the robot moves,
//! perceived at a frame rate after a latency, decided for from the current state.

use nalgebra::Vector3;
use swerve::action::coupling::NoCoupling;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::geometry::moving::{MovingEllipsoid, ObstacleMotion};
use swerve::planner::{
    ClosedLoop, ClosedLoopOptions, PlanRequest, Planner, PlannerOptions, SimulatedSensor,
    moving_path_metrics, simulate,
};

fn request() -> PlanRequest {
    PlanRequest {
        start: Vector3::zeros(),
        goal: Vector3::new(1.0, 0.0, 0.0),
        requested_clearance: 0.05,
        obstacles: Vec::new(),
        table: None,
        workspace: None,
    }
}

fn run(dmp: &Dmp, obstacles: &[MovingEllipsoid], options: &ClosedLoopOptions) -> ClosedLoop {
    let chain = RegressorChain::embedded_default().unwrap();
    let planner = Planner {
        dmp,
        predictor: &chain,
        options: PlannerOptions::default(),
    };
    let mut sensor = SimulatedSensor::new(obstacles, 30.0).unwrap();
    simulate(planner, &request(), &mut sensor, 8, options).unwrap()
}

fn ball(c: [f64; 3], r: f64) -> Ellipsoid {
    Ellipsoid::sphere(Vector3::from(c), r).unwrap()
}

/// The obstacle-free rollout, for comparisons.
fn free(dmp: &Dmp) -> Vec<Vector3<f64>> {
    let r = request();
    dmp.rollout(&r.start, &r.goal, 1.0, &NoCoupling)
        .unwrap()
        .positions
}

fn appearing(at: f64) -> MovingEllipsoid {
    let mut o = MovingEllipsoid::fixed(ball([0.6, 0.0, 0.0], 0.06));
    o.appears_at = at;
    o
}

fn crossing(speed: f64) -> MovingEllipsoid {
    let mut o = MovingEllipsoid::fixed(ball([0.5, -0.25, 0.0], 0.06));
    o.motion = ObstacleMotion::Velocity(Vector3::new(0.0, speed, 0.0));
    o
}

/// The clearance to each obstacle where it was at each tick, and whether the motion arrived.
fn outcome(run: &ClosedLoop, obstacles: &[MovingEllipsoid]) -> (Vec<f64>, bool) {
    let (m, per) = moving_path_metrics(&run.executed, obstacles, &request().goal, 0.05);
    (per, m.arrived && m.overshoot < 0.005)
}

#[test]
fn an_obstacle_appearing_on_the_path_mid_motion_is_avoided_and_the_motion_arrives() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    // At 0.8 s the system is at about x = 0.2; the obstacle appears on the path at x = 0.6,
    // seen one frame later.
    let obstacles = [appearing(0.8)];
    let run = run(&dmp, &obstacles, &ClosedLoopOptions::default());
    let (per, arrived) = outcome(&run, &obstacles);
    assert!(per[0] >= 0.8 * 0.05, "clearance {}", per[0]);
    assert!(arrived, "did not arrive");
    // Until it appeared (and a frame's latency), the motion is the primitive's.
    let free = free(&dmp);
    let until = (0.8 / 0.005) as usize;
    let apart = (0..until)
        .map(|i| (run.executed.trajectory.positions[i] - free[i]).norm())
        .fold(0.0, f64::max);
    assert!(
        apart < 1e-9,
        "left the primitive {apart} m before the obstacle appeared"
    );
    // It was decided for once at the start (nothing) and once when it appeared.
    let (refined, responses): (Vec<_>, Vec<_>) = run.redecisions.iter().partition(|r| r.refined);
    assert_eq!(responses.len(), 2, "{:?}", run.redecisions);
    let t = responses[1].time;
    assert!(
        (0.8 + 1.0 / 30.0 - 0.005..0.8 + 2.0 / 30.0 + 0.005).contains(&t),
        "decided at {t}"
    );
    // Its refinement, in slices beside the ticks, installed better decisions soon after.
    assert!(
        refined.iter().all(|r| r.time > t && r.time < t + 0.05),
        "{refined:?}"
    );
    // The detour got more time: the motion is scaled beyond its nominal 2.5 s.
    assert!(
        run.executed.nominal as f64 * 0.005 > 2.5,
        "{}",
        run.executed.nominal
    );
}

#[test]
fn an_obstacle_crossing_the_path_at_0_2_m_s_is_avoided_where_it_will_be() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let obstacles = [crossing(0.2)];
    let predicted = run(&dmp, &obstacles, &ClosedLoopOptions::default());
    let (per, arrived) = outcome(&predicted, &obstacles);
    assert!(per[0] >= 0.8 * 0.05, "clearance {}", per[0]);
    assert!(arrived);
    // Decided for where it was seen (no prediction), the same loop passes it closer.
    let mut seen = ClosedLoopOptions::default();
    seen.predict = false;
    let (per_seen, _) = outcome(&run(&dmp, &obstacles, &seen), &obstacles);
    assert!(per_seen[0] < per[0] - 0.01, "{} vs {}", per_seen[0], per[0]);
    // The decisions were taken for a volume ahead of where it was seen, along its motion.
    let d = predicted
        .redecisions
        .iter()
        .find(|r| r.time > 0.1 && !r.decisions.is_empty())
        .unwrap()
        .decisions[0];
    assert!(
        d.decided_for.semi_axes.max() > 0.06 + 1e-3,
        "{:?}",
        d.decided_for
    );
}

#[test]
fn an_obstacle_that_vanishes_releases_its_modulation() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let mut o = appearing(0.0);
    o.vanishes_at = 0.6;
    let obstacles = [o];
    let run = run(&dmp, &obstacles, &ClosedLoopOptions::default());
    assert_eq!(run.redecisions.len(), 2);
    assert!(run.redecisions[0].decisions.len() == 1 && run.redecisions[1].decisions.is_empty());
    // Released, the attractor brings the motion back to the primitive's goal, at rest.
    let (_, arrived) = outcome(&run, &obstacles);
    assert!(arrived);
    // It left the path while the obstacle was there ...
    let free = free(&dmp);
    let off = run.executed.trajectory.positions[..120]
        .iter()
        .zip(&free)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(off > 0.005, "never modulated ({off} m)");
}

#[test]
fn a_head_on_obstacle_and_waypoints() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let mut head_on = MovingEllipsoid::fixed(ball([1.3, 0.0, 0.0], 0.06));
    head_on.motion = ObstacleMotion::Velocity(Vector3::new(-0.15, 0.0, 0.0));
    let mut waypoints = MovingEllipsoid::fixed(ball([0.0, 0.0, 0.0], 0.05));
    waypoints.motion = ObstacleMotion::Waypoints(vec![
        (0.0, Vector3::new(0.4, 0.3, 0.0)),
        (1.5, Vector3::new(0.4, -0.05, 0.0)),
    ]);
    for obstacles in [[head_on.clone()], [waypoints]] {
        let run = run(&dmp, &obstacles, &ClosedLoopOptions::default());
        let (per, arrived) = outcome(&run, &obstacles);
        assert!(
            per[0] > 0.0 && arrived,
            "clearance {} arrived {arrived}",
            per[0]
        );
    }
}

#[test]
fn the_loop_is_deterministic_and_its_velocity_never_jumps() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let obstacles = [appearing(0.8), crossing(0.15)];
    let a = run(&dmp, &obstacles, &ClosedLoopOptions::default());
    let b = run(&dmp, &obstacles, &ClosedLoopOptions::default());
    assert_eq!(
        a.executed.trajectory.positions,
        b.executed.trajectory.positions
    );
    // A re-decision changes the terms, hence the acceleration, never the velocity: the
    // largest change of velocity per tick stays that of a bounded acceleration.
    let v = &a.executed.trajectory.velocities;
    let jump = v
        .windows(2)
        .map(|w| (w[1] - w[0]).norm())
        .fold(0.0, f64::max);
    assert!(jump < 0.05, "velocity changed by {jump} m/s in one tick");
}

#[test]
fn scene_time_keys_become_moving_obstacles_and_bad_ones_name_the_key() {
    use swerve::scene::{Scene, SceneWorld};
    let scene = |obstacle: &str, extra: &str| {
        Scene::parse_json(
            &format!(
                r#"{{"start": [0,0,0], "goal": [1,0,0], "clearance": 0.05{extra},
                "obstacles": [{{"type": "ellipsoid", "center": [0.5,0,0], "semi_axes": [0.05,0.05,0.05]{obstacle}}}]}}"#
            ),
            "s.json",
        )
    };
    let world = SceneWorld::from_scene(
        &scene(
            r#", "appears_at": 1.0, "vanishes_at": 2.0, "velocity": [0, 0.1, 0]"#,
            r#", "perception": {"rate": 15}"#,
        )
        .unwrap(),
    )
    .unwrap();
    let moving = world.moving.as_ref().unwrap();
    assert_eq!(moving[0].appears_at, 1.0);
    assert!((moving[0].at(1.5).unwrap().center - Vector3::new(0.5, 0.15, 0.0)).norm() < 1e-12);
    // Not there at t = 0: the one-shot request has no obstacle.
    assert!(world.request.obstacles.is_empty());
    assert_eq!(
        (world.sensing.rate(), world.sensing.latency()),
        (15.0, 1.0 / 15.0)
    );
    // A scene without time keys is static.
    assert!(
        SceneWorld::from_scene(&scene("", "").unwrap())
            .unwrap()
            .moving
            .is_none()
    );
    for (keys, extra, named) in [
        (r#", "appears_at": -1"#, "", "obstacles[0].appears_at"),
        (
            r#", "appears_at": 2, "vanishes_at": 1"#,
            "",
            "obstacles[0].vanishes_at",
        ),
        (
            r#", "waypoints": [[0, 0,0,0], [0, 1,0,0]]"#,
            "",
            "obstacles[0].waypoints[1]",
        ),
        (
            r#", "velocity": [0, 1, 0], "waypoints": [[0, 0,0,0]]"#,
            "",
            "obstacles[0].velocity",
        ),
        ("", r#", "perception": {"rate": 0}"#, "perception.rate"),
        (
            "",
            r#", "perception": {"latency": -0.1}"#,
            "perception.latency",
        ),
    ] {
        let e = scene(keys, extra).unwrap_err().to_string();
        assert!(e.contains(named), "{keys} {extra}: {e}");
    }
    // A velocity that is not three numbers: the obstacle, the line and what was expected.
    let e = scene(r#", "velocity": [0, 1]"#, "")
        .unwrap_err()
        .to_string();
    assert!(e.contains("obstacles[0]") && e.contains("length 3"), "{e}");
    // NaN cannot be written in JSON; TOML can.
    let toml = "start = [0, 0, 0]\ngoal = [1, 0, 0]\n[[obstacles]]\ntype = \"ellipsoid\"\ncenter = [0.5, 0, 0]\nsemi_axes = [0.05, 0.05, 0.05]\nvelocity = [nan, 0, 0]\n";
    let e = Scene::parse_toml(toml, "s.toml").unwrap_err().to_string();
    assert!(e.contains("obstacles[0].velocity"), "{e}");
}

#[test]
fn a_depth_stream_scene_is_perceived_tracked_and_avoided() {
    use swerve::scene::{Scene, SceneWorld};
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/moving_bottle/scene.json"
    );
    let world = SceneWorld::from_scene(&Scene::from_path(path).unwrap()).unwrap();
    let frames = world.stream.clone().unwrap();
    assert_eq!(frames.len(), 20);
    // The bottle and the ball, each with its identity in every frame.
    assert!(frames.iter().all(|f| f.obstacles.len() == 2));
    let truth = world.moving.clone().unwrap();
    assert_eq!(truth.len(), 2);
    let bottle = truth.iter().position(|m| m.moves()).unwrap();
    let travel = truth[bottle].center_at(1.9) - truth[bottle].center_at(0.0);
    assert!(
        (travel.x - 0.38).abs() < 0.03,
        "the bottle moved {travel:?}"
    );
    let chain = RegressorChain::embedded_default().unwrap();
    let planner = Planner {
        dmp: &world.dmp,
        predictor: &chain,
        options: PlannerOptions::default(),
    };
    let mut options = ClosedLoopOptions::default();
    options.latency = world.sensing.latency();
    let run = planner
        .execute_sensed(&world.request, &mut frames.into_iter(), &truth, &options)
        .unwrap();
    // The pre-planned path runs into the bottle where it is then; the loop keeps clear of it
    // and arrives.
    assert!(run.plan.obstacles[bottle].preplanned_min_clearance < 0.0);
    let kept = run.plan.obstacles[bottle].min_clearance;
    assert!(kept >= 0.75 * 0.04, "clearance {kept}");
    assert!(run.plan.metrics.arrived && run.plan.metrics.collisions == 0);
    assert!(
        run.redecisions
            .iter()
            .flat_map(|r| &r.decisions)
            .all(|d| d.obstacle == bottle)
    );
}
