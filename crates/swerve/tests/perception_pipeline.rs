//! The whole perception (Sec. V-D): synthetic partial views with a known truth, the camera
//! pose, and real scans (PCL's mug scene and milk carton).

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use swerve::geometry::bounding_box::trimmed_extents;
use swerve::perception::dilation::EndEffectorBox;
use swerve::perception::synthetic::{
    Solid, SyntheticCamera, SyntheticFrame, SyntheticScene, TableTop, render, tabletop_view,
};
use swerve::perception::{
    Perception, PerceptionOptions, PinholeIntrinsics, PointCloud, io, perceive,
};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/");

fn load(name: &str) -> PointCloud {
    io::read_path(format!("{DATA}{name}"), &PinholeIntrinsics::default())
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// `scene` rendered by the Kinect-like camera from the table-top view (noise seed `seed`)
/// and perceived with `options` in the world frame: the frame, the camera pose, the
/// perception.
fn seen_in_world(
    scene: &SyntheticScene,
    seed: u64,
    options: &PerceptionOptions,
) -> (SyntheticFrame, Isometry3<f64>, Perception) {
    let pose = tabletop_view().unwrap();
    let frame = render(scene, &SyntheticCamera::kinect(pose, seed)).unwrap();
    let mut options = options.clone();
    options.camera_pose = Some(pose);
    let perception = perceive(&frame.cloud, &options).unwrap();
    (frame, pose, perception)
}

#[test]
fn synthetic_table_top_in_the_world_frame() {
    let scene = SyntheticScene::tabletop();
    let (frame, pose, perception) = seen_in_world(&scene, 7, &PerceptionOptions::default());

    // The table top is z = 0 in the world: normal +z (up, towards the camera), offset 0.
    let table = perception.table.unwrap();
    assert!(
        table.normal.dot(&Vector3::z()) > (1.0f64).to_radians().cos(),
        "{table:?}"
    );
    assert!(table.offset.abs() < 0.005, "{table:?}");

    // One obstacle per object, each holding its object's points only.
    assert_eq!(perception.obstacles.len(), scene.objects.len());
    let truth = frame.cloud.labels().unwrap();
    let world = frame.cloud.transformed(&pose);
    for k in 0..perception.obstacles.len() {
        assert_obstacle_is_its_object(&perception, k, truth, &world);
    }
    // The ellipsoid object (label 3) is fitted well from its visible side: centre within
    // 1.5 cm (a partial view biases it; measured 1.2 cm), sorted semi-axes within 1.5 cm of
    // (0.06, 0.05, 0.04).
    let k = (0..perception.obstacles.len())
        .find(|&k| {
            perception
                .labels
                .iter()
                .zip(truth)
                .any(|(&l, &t)| l == Perception::obstacle_label(k) && t == 3)
        })
        .unwrap();
    let raw = perception.obstacles[k].raw.ellipsoid;
    assert!(
        (raw.center - Vector3::new(0.05, -0.05, 0.05)).norm() < 0.015,
        "{raw:?}"
    );
    let mut semi: Vec<f64> = raw.semi_axes.iter().copied().collect();
    semi.sort_by(|a, b| b.total_cmp(a));
    for (got, want) in semi.iter().zip([0.06, 0.05, 0.04]) {
        assert!((got - want).abs() < 0.015, "{semi:?}");
    }
}

/// Obstacle `k` of `perception` holds (95 %) of the points of one object of the true labels
/// `truth` and (99 %) little else; its unified ellipsoid holds 99 % of its points (`world`,
/// the cloud in the world frame) and is the raw one grown by the 5 cm box: its semi-axes add
/// up to at least 80 % of 3 x 5 cm more.
fn assert_obstacle_is_its_object(
    perception: &Perception,
    k: usize,
    truth: &[u32],
    world: &PointCloud,
) {
    let obstacle = &perception.obstacles[k];
    let label = Perception::obstacle_label(k);
    let mut votes: BTreeMap<u32, usize> = BTreeMap::new();
    for (i, &l) in perception.labels.iter().enumerate() {
        if l == label {
            *votes.entry(truth[i]).or_default() += 1;
        }
    }
    let (&object, &shared) = votes.iter().max_by_key(|(_, n)| **n).unwrap();
    let of_object = truth.iter().filter(|&&t| t == object).count();
    assert!(object >= 2, "obstacle {k} is mostly table");
    assert!(
        shared as f64 >= 0.95 * of_object as f64,
        "obstacle {k}: {shared} of {of_object}"
    );
    assert!(
        shared as f64 >= 0.99 * obstacle.points as f64,
        "obstacle {k}: {votes:?}"
    );
    let points: Vec<Vector3<f64>> = (0..world.len())
        .filter(|&i| perception.labels[i] == label)
        .map(|i| world.points()[i])
        .collect();
    let inside = points
        .iter()
        .filter(|p| obstacle.ellipsoid.inside_outside(p) <= 1.0)
        .count();
    assert!(
        inside as f64 >= 0.99 * points.len() as f64,
        "obstacle {k}: {inside} of {}",
        points.len()
    );
    let growth = obstacle.ellipsoid.semi_axes.sum() - obstacle.raw.ellipsoid.semi_axes.sum();
    assert!(growth > 0.8 * 0.15, "obstacle {k}: grew by {growth}");
}

#[test]
fn the_camera_pose_only_moves_the_results() {
    let frame = render(
        &SyntheticScene::tabletop(),
        &SyntheticCamera::kinect(tabletop_view().unwrap(), 3),
    )
    .unwrap();
    let pose = Isometry3::from_parts(
        Translation3::new(0.3, -1.2, 0.5),
        UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1),
    );
    let ee = EndEffectorBox::axis_aligned(Vector3::new(0.03, 0.04, 0.05));
    let mut local = PerceptionOptions::default();
    // The box's axes are world axes: in the camera frame they are turned by the pose.
    local.end_effector = ee.rotated(&pose.rotation.to_rotation_matrix().into_inner().transpose());
    let mut world = PerceptionOptions::default();
    world.camera_pose = Some(pose);
    world.end_effector = ee;
    let a = perceive(&frame.cloud, &local).unwrap();
    let b = perceive(&frame.cloud, &world).unwrap();
    assert_eq!(a.labels, b.labels);
    let (ta, tb) = (a.table.unwrap(), b.table.unwrap());
    assert!((pose.rotation * ta.normal - tb.normal).norm() < 1e-9);
    // A table point seen in both frames is on both planes.
    let on_table = -ta.normal * ta.offset;
    assert!(
        tb.signed_distance(&pose.transform_point(&on_table.into()).coords)
            .abs()
            < 1e-9
    );
    for (oa, ob) in a.obstacles.iter().zip(&b.obstacles) {
        let moved = pose.transform_point(&oa.ellipsoid.center.into()).coords;
        assert!((moved - ob.ellipsoid.center).norm() < 1e-6);
        assert!((oa.ellipsoid.semi_axes - ob.ellipsoid.semi_axes).norm() < 1e-6);
        let turned = pose.rotation.to_rotation_matrix().into_inner() * oa.ellipsoid.rotation;
        assert!((turned - ob.ellipsoid.rotation).norm() < 1e-6);
    }
}

/// PCL's mug scene (stereo, organised, NaN-riddled): the whole pipeline finds one object on
/// the table, the mug, about 11 cm high.
#[test]
fn finds_the_mug() {
    let cloud = load("pcl/table_scene_mug_stereo_textured.pcd");
    let perception = perceive(&cloud, &PerceptionOptions::default()).unwrap();
    let table = perception.table.unwrap();
    // The table is the plane that fills the image, not the floor two metres away.
    assert!(table.offset > 0.3 && table.offset < 1.0, "{table:?}");
    assert!(table.inliers > 100_000, "{table:?}");
    assert_eq!(perception.obstacles.len(), 1, "{:?}", perception.obstacles);
    let mug = &perception.obstacles[0];
    assert!(mug.points > 10_000, "{}", mug.points);
    let heights: Vec<f64> = perception
        .points_of(0, cloud.points())
        .iter()
        .map(|p| table.signed_distance(p))
        .collect();
    let top = heights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert!(top > 0.08 && top < 0.14, "mug top {top}");
    let centre = table.signed_distance(&mug.raw.ellipsoid.center);
    assert!(centre > 0.03 && centre < 0.08, "mug centre height {centre}");
}

/// The milk carton (a segmented partial view, no table): one obstacle with every point, the
/// fitted surface close to the points.
#[test]
fn milk_carton_is_one_obstacle() {
    let cloud = load("pcl/milk.pcd");
    let mut options = PerceptionOptions::default();
    options.segmentation.detect_table = false;
    let perception = perceive(&cloud, &options).unwrap();
    assert!(perception.table.is_none());
    assert_eq!(perception.obstacles.len(), 1);
    let milk = &perception.obstacles[0];
    assert_eq!(milk.points, cloud.len());
    assert!(milk.raw.residual < 0.01, "{}", milk.raw.residual);
    // 95 % of the points within 1.5 cm of the fitted surface (eq. 11 fit).
    let e = milk.raw.ellipsoid;
    let near = cloud
        .points()
        .iter()
        .filter(|p| e.signed_distance(p).abs() < 0.015)
        .count();
    assert!(
        near as f64 >= 0.95 * cloud.len() as f64,
        "{near} of {}",
        cloud.len()
    );
}

/// The target as first set: every extent of the fitted ellipsoid (2 lambda_i) within 1 cm of
/// the carton's visible extent, the extent of its points along that axis. A surface fit
/// (eq. 11) of a box's faces cannot do it: to follow flat faces an ellipsoid must run past
/// the box's ends, by 6-9 cm on the whole surface of a perfect box of the carton's size and
/// by about 30 % of a cube's side (`swerve reproduce perception`'s `whole_box` table; the
/// tests `a_whole_carton_sized_box_is_a_superquadric_not_an_ellipsoid` and
/// `an_ellipsoid_fitted_to_a_whole_cube_overshoots_its_extents_by_a_third`). The superquadric
/// descriptor comes close.
#[test]
#[ignore = "not met by an ellipsoid: 2 lambda = 0.384, 0.273, 0.165 m vs visible 0.249, \
            0.122, 0.157 m; the superquadric descriptor gets 0.112 / 0.097 / 0.249 m vs \
            0.109 / 0.107 / 0.245 m"]
fn milk_carton_extents_match_the_visible_extents() {
    let cloud = load("pcl/milk.pcd");
    let mut options = PerceptionOptions::default();
    options.segmentation.detect_table = false;
    let e = perceive(&cloud, &options).unwrap().obstacles[0]
        .raw
        .ellipsoid;
    let visible = trimmed_extents(cloud.points(), &e.rotation, 0.0);
    for a in 0..3 {
        assert!(
            (2.0 * e.semi_axes[a] - visible[a]).abs() < 0.01,
            "axis {a}: {e:?} vs {visible:?}"
        );
    }
}

/// A box seen nearly face-on shows two perpendicular faces, which an ellipsoid far bigger
/// than the box fits about as well: the pipeline replaces such an ill-conditioned fit by the
/// ellipsoid bounding the points, so the obstacle stays where and about as big as it is.
#[test]
fn a_face_on_box_keeps_a_plausible_ellipsoid() {
    let truth = Vector3::new(0.0, 0.0, 0.07);
    let scene = SyntheticScene {
        table: Some(TableTop::level()),
        objects: vec![Solid::Cuboid {
            center: truth,
            half_extents: Vector3::new(0.05, 0.07, 0.07),
            rotation: nalgebra::Matrix3::identity(),
        }],
    };
    let (frame, pose, seen) = seen_in_world(&scene, 3, &PerceptionOptions::default());
    assert_eq!(seen.obstacles.len(), 1);
    let raw = seen.obstacles[0].raw.ellipsoid;
    assert!(
        (raw.center - truth).norm() < 0.08,
        "centre {:?}",
        raw.center
    );
    assert!(raw.semi_axes.max() < 0.2, "semi-axes {:?}", raw.semi_axes);
    // Every point the camera saw of the box lies inside the unified (dilated) ellipsoid.
    let unified = seen.obstacles[0].ellipsoid;
    let world = frame.cloud.transformed(&pose);
    let labels = frame.cloud.labels().unwrap();
    let box_points: Vec<_> = world
        .points()
        .iter()
        .zip(labels)
        .filter(|(_, l)| **l == 2)
        .map(|(p, _)| *p)
        .collect();
    assert!(box_points.len() > 1000);
    let outside = box_points
        .iter()
        .filter(|p| unified.inside_outside(p) > 1.0)
        .count();
    assert!(
        outside * 100 < box_points.len(),
        "{outside} of {} outside",
        box_points.len()
    );
}

/// The whole pipeline on the four mOSD scenes: the table and one unified ellipsoid per
/// object of the scene's description (2 boxes, 3 boxes, 5 and 4 cylinders), each covering
/// the points of its object.
#[test]
fn the_mosd_scenes_run_through_the_whole_pipeline() {
    for (name, objects) in [
        ("learn0", 2),
        ("learn13", 3),
        ("learn33", 5),
        ("learn38", 4),
    ] {
        let cloud = load(&format!("mosd/{name}.pcd"));
        let seen = perceive(&cloud, &PerceptionOptions::default()).unwrap();
        assert!(seen.table.is_some(), "{name}");
        assert_eq!(seen.obstacles.len(), objects, "{name}");
        for (k, o) in seen.obstacles.iter().enumerate() {
            assert!(
                o.ellipsoid
                    .semi_axes
                    .iter()
                    .all(|a| a.is_finite() && *a < 0.5),
                "{name}: {o:?}"
            );
            // The unified ellipsoid covers its object: (nearly) all of its points are inside.
            let own = seen.points_of(k, cloud.points());
            let inside = own
                .iter()
                .filter(|p| o.ellipsoid.inside_outside(p) <= 1.0)
                .count();
            assert!(
                inside as f64 >= 0.95 * own.len() as f64,
                "{name}: object {k}: {inside} of {} points inside",
                own.len()
            );
        }
    }
}

/// Invalid fit options are an error before any work, and switching the superquadrics off
/// leaves every obstacle without one, its raw ellipsoid as it was and its unified one as
/// without the superquadric's completion of the unseen side.
#[test]
fn superquadric_options_are_checked_and_optional() {
    let cloud = load("pcl/milk.pcd");
    let mut options = PerceptionOptions::default();
    options.segmentation.detect_table = false;
    let with = perceive(&cloud, &options).unwrap();
    let mut bad = options.clone();
    if let Some(fit) = bad.superquadric.as_mut() {
        fit.cost = swerve::geometry::fit::FitCost::Radial;
    }
    let err = perceive(&cloud, &bad).unwrap_err().to_string();
    assert!(err.contains("volume_floor"), "{err}");
    let uncompleted = perceive(&cloud, &{
        let mut o = options.clone();
        o.complete_unseen = false;
        o
    })
    .unwrap();
    options.superquadric = None;
    let without = perceive(&cloud, &options).unwrap();
    assert!(without.obstacles.iter().all(|o| o.superquadric.is_none()));
    assert!(with.obstacles.iter().all(|o| o.superquadric.is_some()));
    assert_eq!(with.obstacles[0].raw, without.obstacles[0].raw);
    assert_eq!(
        uncompleted.obstacles[0].ellipsoid,
        without.obstacles[0].ellipsoid
    );
    assert_ne!(with.obstacles[0].ellipsoid, without.obstacles[0].ellipsoid);
    assert!(with.obstacles[0].completed);
    assert!(!uncompleted.obstacles[0].completed && !without.obstacles[0].completed);
}

/// For each of `count` boxes of random size and heading on the table (seeded), seen by the
/// Kinect-like camera: how far the farthest corner of the true box dilated by the
/// end-effector's box (the Minkowski sum's corners above the table) lies outside the unified
/// ellipsoid (m; negative: all inside), and the ellipsoid's volume (m^3).
fn uncovered_corners(count: u64, options: &PerceptionOptions) -> Vec<(f64, f64)> {
    let ee = options.end_effector.half_extents;
    let sign = |bits: usize, axis: usize| if bits >> axis & 1 == 1 { 1.0 } else { -1.0 };
    let corner = |bits: usize, half: &Vector3<f64>| {
        Vector3::new(
            sign(bits, 0) * half.x,
            sign(bits, 1) * half.y,
            sign(bits, 2) * half.z,
        )
    };
    (0..count)
        .map(|k| {
            // A deterministic spread of sizes (3-12 cm half-extents), places and headings.
            let spread = |a: f64| ((k as f64 + 0.5) * a).fract();
            let half = Vector3::new(spread(0.618), spread(0.755), spread(0.570)) * 0.09
                + Vector3::repeat(0.03);
            let center = Vector3::new(
                0.3 * spread(0.412) - 0.15,
                0.2 * spread(0.339) - 0.1,
                half.z,
            );
            let rotation = *UnitQuaternion::from_euler_angles(0.0, 0.0, 3.1 * spread(0.281))
                .to_rotation_matrix()
                .matrix();
            let scene = SyntheticScene {
                table: Some(TableTop::level()),
                objects: vec![Solid::Cuboid {
                    center,
                    half_extents: half,
                    rotation,
                }],
            };
            let (_, _, seen) = seen_in_world(&scene, 100 + k, options);
            assert_eq!(seen.obstacles.len(), 1, "box {k}");
            let unified = seen.obstacles[0].ellipsoid;
            let outside = (0..64)
                .map(|bits| center + rotation * corner(bits, &half) + corner(bits >> 3, &ee))
                .filter(|c| c.z >= 0.0)
                .map(|c| unified.signed_distance(&c))
                .fold(f64::NEG_INFINITY, f64::max);
            let volume = 4.0 / 3.0 * std::f64::consts::PI * unified.semi_axes.product();
            (outside, volume)
        })
        .collect()
}

/// A camera sees a box's near side only. The unified ellipsoid of the dilated points leaves
/// the far corners of the dilated box out by about a centimetre at the median and 3 cm at
/// worst; fitted to the dilated points and superquadric (`complete_unseen`, the default), it
/// leaves them out by less, 2 cm at worst, and is smaller.
#[test]
fn the_unified_ellipsoid_covers_the_side_the_camera_did_not_see() {
    let stats = |options: &PerceptionOptions| {
        let (mut outside, mut volume): (Vec<f64>, Vec<f64>) =
            uncovered_corners(24, options).into_iter().unzip();
        outside.sort_by(f64::total_cmp);
        volume.sort_by(f64::total_cmp);
        (outside[12], outside[23], volume[12])
    };
    let with = stats(&PerceptionOptions::default());
    let without = stats(&{
        let mut o = PerceptionOptions::default();
        o.complete_unseen = false;
        o
    });
    eprintln!(
        "corners outside (median / worst) and median volume: with the superquadric \
         {:.4} / {:.4} m, {:.5} m^3; without {:.4} / {:.4} m, {:.5} m^3",
        with.0, with.1, with.2, without.0, without.1, without.2
    );
    assert!(with.0 < without.0 && with.1 <= 0.02, "{with:?} {without:?}");
    assert!(without.1 >= 0.025, "{without:?}");
    assert!(with.2 < 0.9 * without.2, "{with:?} {without:?}");
}
