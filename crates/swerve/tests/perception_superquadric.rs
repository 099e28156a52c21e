//! The raw superquadric descriptor of each perceived object (Sec. IV-A, eq. 10-11 with free
//! exponents): partial views of boxes and cylinders with a known truth, the mOSD scans'
//! boxes and cylinders, and PCL's milk carton. The ellipsoid of the same points is the
//! baseline: a surface fit of a box's faces overshoots its ends.

use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swerve::geometry::bounding_box::trimmed_extents;
use swerve::geometry::superquadric::Superquadric;
use swerve::perception::synthetic::{
    Solid, SyntheticCamera, SyntheticScene, TableTop, render, tabletop_view,
};
use swerve::perception::{PerceptionOptions, PinholeIntrinsics, PointCloud, io, perceive};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/");

fn load(name: &str) -> PointCloud {
    io::read_path(format!("{DATA}{name}"), &PinholeIntrinsics::default())
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The extents along `axes` of `points` without 0.1 % flying pixels at either end.
fn extents(axes: &Matrix3<f64>, points: &[Vector3<f64>]) -> Vector3<f64> {
    trimmed_extents(points, axes, 0.001)
}

/// The largest difference between the full extents `2 h` along the columns of `truth` and the
/// extents `2 a` of the superquadric along its axes, each truth axis matched to the
/// superquadric axis most parallel to it.
fn extent_error(
    truth: &Matrix3<f64>,
    half: &Vector3<f64>,
    axes: &Matrix3<f64>,
    semi: &Vector3<f64>,
) -> f64 {
    (0..3)
        .map(|a| {
            let along = truth.column(a);
            let b = (0..3)
                .max_by(|&i, &j| {
                    axes.column(i)
                        .dot(&along)
                        .abs()
                        .total_cmp(&axes.column(j).dot(&along).abs())
                })
                .unwrap();
            (2.0 * semi[b] - 2.0 * half[a]).abs()
        })
        .fold(0.0, f64::max)
}

/// One object on the table seen by the Kinect-like camera of `tabletop_view` (noise
/// included): its superquadric, and the extent errors against the truth of the superquadric,
/// of the raw ellipsoid and of the superquadric without the volume floor.
fn seen(
    object: Solid,
    truth: &Matrix3<f64>,
    half: &Vector3<f64>,
    seed: u64,
) -> (Superquadric, f64, f64, f64) {
    let pose = tabletop_view().unwrap();
    let scene = SyntheticScene {
        table: Some(TableTop {
            center: Vector3::zeros(),
            half_extents: Vector2::new(0.6, 0.4),
            rotation: Matrix3::identity(),
        }),
        objects: vec![object],
    };
    let frame = render(&scene, &SyntheticCamera::kinect(pose, seed)).unwrap();
    let options = PerceptionOptions {
        camera_pose: Some(pose),
        ..PerceptionOptions::default()
    };
    let perception = perceive(&frame.cloud, &options).unwrap();
    assert_eq!(perception.obstacles.len(), 1, "seed {seed}");
    let mut plain = options.clone();
    if let Some(fit) = plain.superquadric.as_mut() {
        fit.volume_floor = 0.0;
    }
    let without = perceive(&frame.cloud, &plain).unwrap().obstacles[0]
        .superquadric
        .unwrap()
        .superquadric;
    let obstacle = &perception.obstacles[0];
    let s = obstacle
        .superquadric
        .expect("superquadrics are on by default")
        .superquadric;
    let e = obstacle.raw.ellipsoid;
    (
        s,
        extent_error(truth, half, &s.rotation, &s.semi_axes),
        extent_error(truth, half, &e.rotation, &e.semi_axes),
        extent_error(truth, half, &without.rotation, &without.semi_axes),
    )
}

/// Boxes of random sizes (3-12 cm half-extents) and headings: the superquadric's extents
/// are the box's within millimetres, its exponents box-like; the ellipsoid's are not.
#[test]
fn partial_views_of_boxes_give_the_box() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut errors, mut baseline, mut unfloored) = (Vec::new(), Vec::new(), Vec::new());
    for seed in 0..12 {
        let half = Vector3::from_fn(|_, _| rng.random_range(0.03..0.12));
        let rotation = *Rotation3::from_euler_angles(0.0, 0.0, rng.random_range(0.0..3.1)).matrix();
        let center = Vector3::new(
            rng.random_range(-0.15..0.15),
            rng.random_range(-0.1..0.1),
            half.z,
        );
        let object = Solid::Cuboid {
            center,
            half_extents: half,
            rotation,
        };
        let (s, error, ellipsoid, without) = seen(object, &rotation, &half, seed);
        assert!(s.eps1 < 0.4 && s.eps2 < 0.4, "seed {seed}: {s:?}");
        assert!((s.center - center).norm() < 0.02, "seed {seed}: {s:?}");
        errors.push(error);
        baseline.push(ellipsoid);
        unfloored.push(without);
    }
    let worst = errors.iter().copied().fold(0.0, f64::max);
    let worst_unfloored = unfloored.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "boxes: superquadric extents within {:.1} mm median, {:.1} mm at worst; without the \
         volume floor {:.1} / {:.1} mm; ellipsoid {:.1} mm median",
        median(errors.clone()) * 1e3,
        worst * 1e3,
        median(unfloored.clone()) * 1e3,
        worst_unfloored * 1e3,
        median(baseline.clone()) * 1e3
    );
    assert!(median(errors) < 0.005 && worst < 0.015);
    assert!(worst_unfloored > 0.02);
    assert!(median(baseline) > 0.03);
}

/// Upright cylinders (radius 3-8 cm, half-height 3-12 cm): the superquadric's z axis is the
/// cylinder's, its section round (eps2 near 1) and its ends flat (eps1 small).
#[test]
fn partial_views_of_cylinders_give_the_cylinder() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let mut errors = Vec::new();
    for seed in 0..12 {
        let radius = rng.random_range(0.03..0.08);
        let half_height = rng.random_range(0.03..0.12);
        let rotation = *Rotation3::from_euler_angles(0.0, 0.0, rng.random_range(0.0..3.1)).matrix();
        let center = Vector3::new(
            rng.random_range(-0.15..0.15),
            rng.random_range(-0.1..0.1),
            half_height,
        );
        let object = Solid::Cylinder {
            center,
            radius,
            half_height,
            rotation,
        };
        let half = Vector3::new(radius, radius, half_height);
        let (s, error, _, _) = seen(object, &rotation, &half, 100 + seed);
        assert!(s.rotation.column(2).z.abs() > 0.95, "seed {seed}: {s:?}");
        assert!(
            s.eps1 < 0.4 && (s.eps2 - 1.0).abs() < 0.25,
            "seed {seed}: {s:?}"
        );
        errors.push(error);
    }
    let worst = errors.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "cylinders: superquadric extents within {:.1} mm median, {:.1} mm at worst",
        median(errors.clone()) * 1e3,
        worst * 1e3
    );
    assert!(median(errors) < 0.005 && worst < 0.015);
}

/// The mOSD scans (5 boxes, 9 cylinders and bowls): each object's superquadric spans the
/// object's points (trimmed of 0.1 % flying pixels at each end) within 1 cm along each of its
/// axes for the median object, 2.5 cm at worst (a bowl seen from above, its inside visible);
/// the fitted ellipsoids miss by 14 cm for the median object, up to half a metre (a box's
/// two faces fit a far bigger ellipsoid as well).
#[test]
fn the_mosd_objects_get_their_extents() {
    let (mut errors, mut baseline) = (Vec::new(), Vec::new());
    for name in ["learn0", "learn13", "learn33", "learn38"] {
        let cloud = load(&format!("mosd/{name}.pcd"));
        let perception = perceive(&cloud, &PerceptionOptions::default()).unwrap();
        for (k, o) in perception.obstacles.iter().enumerate() {
            let own: Vec<Vector3<f64>> = cloud
                .points()
                .iter()
                .zip(&perception.labels)
                .filter(|(_, l)| **l == 2 + k as u32)
                .map(|(p, _)| *p)
                .collect();
            let s = o.superquadric.unwrap().superquadric;
            let visible = extents(&s.rotation, &own);
            let error = (2.0 * s.semi_axes - visible).abs().max();
            eprintln!(
                "{name} object {k}: superquadric 2a {:.3?} vs {:.3?} (eps {:.2} {:.2})",
                (2.0 * s.semi_axes).as_slice(),
                visible.as_slice(),
                s.eps1,
                s.eps2
            );
            assert!(
                error < 0.025,
                "{name} object {k}: 2a {:?} vs visible {visible:?}",
                2.0 * s.semi_axes
            );
            errors.push(error);
            let e = o.raw.ellipsoid;
            let visible = extents(&e.rotation, &own);
            baseline.push((2.0 * e.semi_axes - visible).abs().max());
        }
    }
    assert_eq!(errors.len(), 14);
    eprintln!(
        "mOSD: superquadric extents within {:.1} mm of the visible ones (median), ellipsoid {:.1} mm",
        median(errors.clone()) * 1e3,
        median(baseline.clone()) * 1e3
    );
    assert!(median(errors) < 0.01);
    assert!(median(baseline) > 0.05);
}

/// PCL's milk carton (a gable-top carton lying on its side, seen from its top end): the
/// superquadric keeps the carton's section within 1.5 cm and its length within 3 cm of the
/// visible extents (trimmed of 0.1 % flying pixels at each end); the ellipsoid's length is
/// 9-14 cm too long. The gable makes the length the hard part: eq. (11) is about as happy
/// with a rounded end that passes the ridge by 2-3 cm as with a flat end at it, and which one
/// the fit takes changes with the points it samples (0.4 to 2.6 cm over the visible length
/// for 100 to 500 voxels).
#[test]
fn milk_carton_superquadric_keeps_the_cartons_extents() {
    let cloud = load("pcl/milk.pcd");
    let mut options = PerceptionOptions::default();
    options.segmentation.detect_table = false;
    let perception = perceive(&cloud, &options).unwrap();
    let s = perception.obstacles[0].superquadric.unwrap().superquadric;
    let visible = extents(&s.rotation, cloud.points());
    let length = visible.imax();
    eprintln!(
        "milk: superquadric 2a {:.3?} (eps {:.2} {:.2}) vs visible {:.3?}",
        (2.0 * s.semi_axes).as_slice(),
        s.eps1,
        s.eps2,
        visible.as_slice()
    );
    for a in 0..3 {
        let bound = if a == length { 0.03 } else { 0.015 };
        assert!(
            (2.0 * s.semi_axes[a] - visible[a]).abs() < bound,
            "axis {a}: {s:?} vs {visible:?}"
        );
    }
    let e = perception.obstacles[0].raw.ellipsoid;
    let visible = extents(&e.rotation, cloud.points());
    let length = visible.imax();
    assert!(
        2.0 * e.semi_axes[length] - visible[length] > 0.08,
        "{e:?} vs {visible:?}"
    );
}
