//! The planner with the shipped regressor chain on the scenes of the issue: several obstacles
//! in a row (Fig. 4b, Fig. 8b).

use nalgebra::Vector3;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::planner::{Plan, PlanRequest, Planner, PlannerOptions};
use swerve::scene::{Scene, SceneWorld};

fn request(obstacles: Vec<Ellipsoid>, goal: Vector3<f64>, clearance: f64) -> PlanRequest {
    PlanRequest {
        start: Vector3::zeros(),
        goal,
        requested_clearance: clearance,
        obstacles,
        table: None,
        workspace: None,
    }
}

#[test]
fn three_obstacles_in_a_row_all_keep_the_clearance() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let chain = RegressorChain::embedded_default().unwrap();
    let planner = Planner {
        dmp: &dmp,
        predictor: &chain,
        options: PlannerOptions::default(),
    };
    for (goal, row, clearance) in [
        (
            1.5,
            [(0.4, 0.0, 0.0), (0.75, 0.03, 0.0), (1.1, -0.02, 0.02)],
            0.1,
        ),
        (
            2.0,
            [(0.5, 0.0, 0.0), (1.0, 0.0, 0.03), (1.5, 0.02, 0.0)],
            0.15,
        ),
    ] {
        let obstacles = row
            .iter()
            .map(|&(x, y, z)| {
                Ellipsoid::axis_aligned(Vector3::new(x, y, z), Vector3::new(0.06, 0.08, 0.07))
                    .unwrap()
            })
            .collect();
        let plan = planner
            .plan(&request(obstacles, Vector3::new(goal, 0.0, 0.0), clearance))
            .unwrap();
        assert_eq!(plan.preplanned_metrics.collisions, 3);
        for (i, o) in plan.obstacles.iter().enumerate() {
            eprintln!("goal {goal}: obstacle {i} clearance {:.3}", o.min_clearance);
            assert!(
                o.min_clearance >= 0.9 * clearance,
                "obstacle {i}: {:.3} < 0.9 x {clearance}",
                o.min_clearance
            );
        }
        assert!(
            plan.metrics.convergence < 0.03,
            "convergence {}",
            plan.metrics.convergence
        );
    }
}

/// A scene file with a depth frame: a synthetic table-top view written as a 16-bit PNG in
/// millimetres, perceived through the scene's intrinsics and camera pose, then planned.
#[test]
fn a_depth_frame_scene_is_perceived_and_planned() {
    use swerve::perception::synthetic::{SyntheticCamera, SyntheticScene, render, tabletop_view};
    use swerve::scene::Scene;
    use swerve::scene::SceneWorld;

    let pose = tabletop_view().unwrap();
    let camera = SyntheticCamera::kinect(pose, 11);
    let frame = render(&SyntheticScene::tabletop(), &camera).unwrap();
    let k = camera.intrinsics;
    let depth: Vec<u8> = frame
        .cloud
        .points()
        .iter()
        .flat_map(|p| {
            let mm = if p.z.is_finite() {
                (p.z * 1000.0).round() as u16
            } else {
                0
            };
            mm.to_be_bytes()
        })
        .collect();
    let dir = std::env::temp_dir().join(format!("swerve-depth-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = std::fs::File::create(dir.join("frame.png")).unwrap();
    let mut encoder = png::Encoder::new(
        std::io::BufWriter::new(file),
        k.width as u32,
        k.height as u32,
    );
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::Sixteen);
    encoder
        .write_header()
        .unwrap()
        .write_image_data(&depth)
        .unwrap();

    let q = pose.rotation;
    let t = pose.translation.vector;
    let scene = format!(
        r#"{{"start": [-0.35, -0.15, 0.2], "goal": [0.4, 0.15, 0.2], "clearance": 0.08,
            "end_effector": {{"size": [0.06, 0.06, 0.08]}},
            "depth": {{"path": "frame.png",
                      "intrinsics": {{"width": {}, "height": {}, "fx": {}, "fy": {}, "cx": {}, "cy": {}}},
                      "camera_pose": {{"position": [{}, {}, {}], "rotation": {{"w": {}, "x": {}, "y": {}, "z": {}}}}}}}}}"#,
        k.width, k.height, k.fx, k.fy, k.cx, k.cy, t.x, t.y, t.z, q.w, q.i, q.j, q.k
    );
    std::fs::write(dir.join("scene.json"), scene).unwrap();
    let world = SceneWorld::from_scene(&Scene::from_path(dir.join("scene.json")).unwrap()).unwrap();
    // The three objects of the table-top scene, and the table (its top at z = 0, normal up).
    assert_eq!(world.request.obstacles.len(), 3);
    let table = world.request.table.unwrap();
    assert!(table.normal.z > 0.999, "{:?}", table.normal);
    assert!(table.height(&Vector3::zeros()).abs() < 0.005);
    let chain = RegressorChain::embedded_default().unwrap();
    let planner = Planner {
        dmp: &world.dmp,
        predictor: &chain,
        options: PlannerOptions::default(),
    };
    let plan = planner.plan(&world.request).unwrap();
    assert_eq!(plan.metrics.collisions, 0);
    assert!(
        plan.modulated
            .positions
            .iter()
            .all(|p| table.height(p) > 0.0)
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The plans of the scene file `tests/data/{file}` with the shipped chain and no clearance
/// barrier (so that the route retries are what is tested): one route per obstacle (no route
/// retries), and the default planner's (two retries, then the joint route).
fn with_and_without_route_retries(file: &str) -> (Plan, Plan) {
    plans(file, |route_retries| {
        let mut o = PlannerOptions::default();
        o.route_retries = route_retries;
        o.barrier = None;
        // The routes alone: rejoined, the zigzag's end would be the pre-planned motion's
        // (convergence 1 mm, `planner::rejoin`).
        o.rejoin = false;
        o
    })
}

/// The plans of the scene file `tests/data/{file}` with the shipped chain and the options
/// `options(0)` and `options(2)` (no route retries; the default two).
fn plans(file: &str, options: impl Fn(usize) -> PlannerOptions) -> (Plan, Plan) {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let chain = RegressorChain::embedded_default().unwrap();
    let path = format!("{}/tests/data/{file}", env!("CARGO_MANIFEST_DIR"));
    let request = SceneWorld::from_scene(&Scene::from_path(path).unwrap())
        .unwrap()
        .request;
    let plan = |route_retries| {
        Planner::new(&dmp, &chain)
            .options(options(route_retries))
            .plan(&request)
            .unwrap()
    };
    assert_eq!(PlannerOptions::default().route_retries, 2);
    (plan(0), plan(2))
}

/// Four obstacles crowding a 1 m baseline (`tests/data/crowded_baseline.json`: scenario 606
/// of the multi-obstacle Table II, rounded to 0.1 mm): the cost rings send the path round the first box at a side that
/// leads into its neighbours, and no correction of the requested clearances gets it out.
/// With route retries the colliding obstacle is passed round another side of its ring and
/// the plan is collision-free, at least 2.5 cm from every obstacle; the paper's one route per
/// obstacle collides.
#[test]
fn a_route_that_collides_is_retried_round_another_side() {
    let (once, retried) = with_and_without_route_retries("crowded_baseline.json");
    assert_eq!(once.obstacles.len(), 4);
    eprintln!(
        "one route: clearance {:.3}, {} rollouts; retried: clearance {:.3}, {} rollouts",
        once.metrics.min_clearance, once.rollouts, retried.metrics.min_clearance, retried.rollouts
    );
    assert!(once.metrics.collisions > 0, "{:?}", once.metrics);
    assert_eq!(retried.metrics.collisions, 0, "{:?}", retried.metrics);
    assert!(
        retried.metrics.min_clearance >= 0.025,
        "{:?}",
        retried.metrics
    );
    assert!(retried.metrics.convergence <= 0.02, "{:?}", retried.metrics);
    assert!(retried.rollouts > once.rollouts);
    // The obstacle the first plan entered goes round a side at least 90 degrees away.
    let entered = once
        .obstacles
        .iter()
        .position(|o| o.min_clearance <= 0.0)
        .unwrap();
    let (a, b) = (
        once.obstacles[entered].route.as_ref().unwrap().omega,
        retried.obstacles[entered].route.as_ref().unwrap().omega,
    );
    let turn = swerve::decision::cost_rings::angular_distance(a, b);
    assert!(turn >= std::f64::consts::FRAC_PI_2 - 1e-9, "{a} -> {b}");
}

/// Five obstacles along a 1.5 m baseline (`tests/data/zigzag_baseline.json`: scenario 552 of
/// the multi-obstacle Table II, rounded to 0.1 mm). One ring at a time, the four engaged
/// obstacles get sides far apart (250, 45, 90 and 290 degrees): the path zigzags wide and
/// ends 17.6 cm past the goal, collision-free, and no correction of the clearances brings it
/// back. The joint route (the one side cheapest for all of them together) arrives within
/// 2 cm, collision-free; without route retries the plan stays the zigzag.
#[test]
fn crowded_obstacles_that_zigzag_the_path_share_one_joint_side() {
    let (once, joint) = with_and_without_route_retries("zigzag_baseline.json");
    let sides = |p: &Plan| -> Vec<f64> {
        p.obstacles
            .iter()
            .filter_map(|o| o.route.as_ref().map(|r| r.omega.to_degrees().round()))
            .collect()
    };
    eprintln!(
        "one ring at a time: sides {:?}, convergence {:.4}; joint: sides {:?}, convergence {:.4}, clearance {:.3}",
        sides(&once),
        once.metrics.convergence,
        sides(&joint),
        joint.metrics.convergence,
        joint.metrics.min_clearance
    );
    assert_eq!(once.metrics.collisions, 0);
    assert!(once.metrics.convergence > 0.1, "{:?}", once.metrics);
    assert_eq!(joint.metrics.collisions, 0, "{:?}", joint.metrics);
    assert!(joint.metrics.convergence <= 0.02, "{:?}", joint.metrics);
    let joint_sides = sides(&joint);
    assert!(joint_sides.len() > 1 && joint_sides.iter().all(|&s| s == joint_sides[0]));
}

/// The same two scenes with the clearance barrier (the default) and no route retries: the
/// barrier alone keeps the plan collision-free and arriving (the routes of one ring at a time
/// led the learned terms into an obstacle, or zigzagged), every obstacle at least 0.9 of its
/// guard's level away: 0.95 Delta, or 0.9 times the room it leaves at the start or the goal.
#[test]
fn the_barrier_keeps_crowded_scenes_clear_without_retries() {
    for file in ["crowded_baseline.json", "zigzag_baseline.json"] {
        let (once, _) = plans(file, |route_retries| {
            let mut o = PlannerOptions::default();
            o.route_retries = route_retries;
            o
        });
        let delta = once.requested_clearance;
        let start = once.modulated.positions[0];
        let goal = *once.preplanned.positions.last().unwrap();
        assert_eq!(once.metrics.collisions, 0, "{file}: {:?}", once.metrics);
        assert!(once.metrics.arrived, "{file}: {:?}", once.metrics);
        for (i, o) in once.obstacles.iter().enumerate() {
            let e = &o.ellipsoid;
            let room = e.signed_distance(&start).min(e.signed_distance(&goal));
            let level = (0.95 * delta).min(0.9 * room);
            eprintln!(
                "{file}: obstacle {i}: clearance {:.3}, level {level:.3}",
                o.min_clearance
            );
            assert!(
                o.min_clearance >= 0.9 * level,
                "{file}: obstacle {i}: {}",
                o.min_clearance
            );
        }
    }
}
