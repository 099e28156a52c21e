//! The raw superquadric descriptor of each perceived object (Sec. IV-A, eq. 10-11 with free
//! exponents), through `experiment::perception`: partial views of boxes and cylinders with a
//! known truth, the mOSD scans' objects and PCL's milk carton. The ellipsoid of the same
//! points is the baseline: a surface fit of a box's faces overshoots its ends.

use nalgebra::Vector3;
use swerve::perception::{PerceptionOptions, perceive};
use swerve_eval::experiment::perception::{
    CARTON, ScanObject, SyntheticView, measure_scan, synthetic_views, whole_box_fits,
};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/");

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn worst(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

fn column(views: &[SyntheticView], i: usize) -> Vec<f64> {
    views.iter().map(|v| v.errors[i]).collect()
}

fn objects_of(file: &str, table: bool) -> Vec<ScanObject> {
    measure_scan(std::path::Path::new(DATA), file, table)
        .unwrap_or_else(|e| panic!("{file}: {e}"))
        .objects
}

/// Boxes of random sizes and headings: the superquadric's extents are the box's within
/// millimetres, its exponents box-like and its centre the box's; without the volume floor the
/// unseen faces recede by centimetres; the ellipsoid misses by a decimetre.
#[test]
fn partial_views_of_boxes_give_the_box() {
    let views = synthetic_views(false, 11, &PerceptionOptions::default()).unwrap();
    for v in &views {
        let s = v.superquadric.expect("superquadrics are on by default");
        assert!(s.eps1 < 0.4 && s.eps2 < 0.4, "{v:?}");
        let swerve::perception::synthetic::Solid::Cuboid { center, .. } = v.truth else {
            panic!("{v:?}")
        };
        assert!((s.center - center).norm() < 0.02, "{v:?}");
    }
    let (fit, unfloored, ellipsoid) = (column(&views, 0), column(&views, 1), column(&views, 2));
    eprintln!(
        "boxes: superquadric extents within {:.1} mm median, {:.1} mm at worst; without the \
         volume floor {:.1} / {:.1} mm; ellipsoid {:.1} mm median",
        median(fit.clone()) * 1e3,
        worst(&fit) * 1e3,
        median(unfloored.clone()) * 1e3,
        worst(&unfloored) * 1e3,
        median(ellipsoid.clone()) * 1e3
    );
    assert!(median(fit.clone()) < 0.005 && worst(&fit) < 0.015);
    assert!(worst(&unfloored) > 0.02);
    assert!(median(ellipsoid) > 0.03);
}

/// Upright cylinders: the superquadric's z axis is the cylinder's, its section round (eps2
/// near 1) and its ends flat (eps1 small).
#[test]
fn partial_views_of_cylinders_give_the_cylinder() {
    let views = synthetic_views(true, 12, &PerceptionOptions::default()).unwrap();
    for v in &views {
        let s = v.superquadric.expect("superquadrics are on by default");
        assert!(s.rotation.column(2).z.abs() > 0.95, "{v:?}");
        assert!(s.eps1 < 0.4 && (s.eps2 - 1.0).abs() < 0.25, "{v:?}");
    }
    let fit = column(&views, 0);
    eprintln!(
        "cylinders: superquadric extents within {:.1} mm median, {:.1} mm at worst",
        median(fit.clone()) * 1e3,
        worst(&fit) * 1e3
    );
    assert!(median(fit.clone()) < 0.005 && worst(&fit) < 0.015);
}

/// The mOSD scans (5 boxes, 9 cylinders and bowls): each object's superquadric spans its
/// points (trimmed of 0.1 % flying pixels at each end) within 1 cm along each of its axes for
/// the median object, 2.5 cm at worst (a bowl seen from above, its inside visible); the
/// ellipsoids miss by 13 cm for the median object, up to half a metre (a box's two faces
/// fit a far bigger ellipsoid as well).
#[test]
fn the_mosd_objects_get_their_extents() {
    let objects: Vec<ScanObject> = ["learn0", "learn13", "learn33", "learn38"]
        .iter()
        .flat_map(|name| objects_of(&format!("mosd/{name}.pcd"), true))
        .collect();
    assert_eq!(objects.len(), 14);
    let fit: Vec<f64> = objects.iter().map(ScanObject::superquadric_error).collect();
    let ellipsoid: Vec<f64> = objects.iter().map(ScanObject::ellipsoid_error).collect();
    for o in &objects {
        assert!(o.superquadric_error() < 0.025, "{o:?}");
    }
    eprintln!(
        "mOSD: superquadric extents within {:.1} mm of the visible ones (median), ellipsoid {:.1} mm",
        median(fit.clone()) * 1e3,
        median(ellipsoid.clone()) * 1e3
    );
    assert!(median(fit) < 0.01);
    assert!(median(ellipsoid) > 0.05);
}

/// PCL's milk carton (a gable-top carton, seen from its top end): the superquadric keeps the
/// carton's section within 1.5 cm and its length within 3 cm of the visible extents; the
/// ellipsoid's length is 9-14 cm too long. The gable makes the length the hard part: eq.
/// (11) is about as happy with a rounded end that passes the ridge by 2-3 cm as with a flat
/// end at it, and which one the fit takes changes with the points it samples (0.4 to 2.6 cm
/// over the visible length for 100 to 500 voxels).
#[test]
fn milk_carton_superquadric_keeps_the_cartons_extents() {
    let objects = objects_of("pcl/milk.pcd", false);
    assert_eq!(objects.len(), 1);
    let milk = &objects[0];
    eprintln!("milk: {milk:?}");
    let length = milk.superquadric_visible.imax();
    for a in 0..3 {
        let bound = if a == length { 0.03 } else { 0.015 };
        assert!(
            (milk.superquadric[a] - milk.superquadric_visible[a]).abs() < bound,
            "axis {a}: {milk:?}"
        );
    }
    let length = milk.ellipsoid_visible.imax();
    assert!(
        milk.ellipsoid[length] - milk.ellipsoid_visible[length] > 0.08,
        "{milk:?}"
    );
}

/// Nothing missing, nothing noisy: the whole surface of a box of the carton's size. The
/// superquadric is the box within 2 mm; both ellipsoids overshoot the length by 6 cm or more
/// (an ellipsoid that follows flat faces runs past them to reach the corners; the analytic
/// case is `an_ellipsoid_fitted_to_a_whole_cube_overshoots_its_extents_by_a_third`), so no
/// fitted ellipsoid can give the carton's extents within 1 cm.
#[test]
fn a_whole_carton_sized_box_is_a_superquadric_not_an_ellipsoid() {
    let size = Vector3::from(CARTON);
    let fits = whole_box_fits(&size, &PerceptionOptions::default()).unwrap();
    eprintln!("{fits:?}");
    assert_eq!(fits.len(), 3);
    for (name, extents, error) in &fits {
        if name.starts_with("ellipsoid") {
            assert!(*error > 0.06, "{name}: {extents:?}, {error}");
            // Longer than the box along every axis.
            let mut sorted = *extents;
            sorted.as_mut_slice().sort_by(f64::total_cmp);
            let mut target = size;
            target.as_mut_slice().sort_by(f64::total_cmp);
            assert!((sorted - target).min() > 0.02, "{name}: {extents:?}");
        } else {
            assert!(*error < 0.002, "{name}: {extents:?}, {error}");
        }
    }
}

/// Table III's scenes through the synthetic camera: a single box or bottle is completed by
/// its superquadric (`PerceivedObstacle::completed`); the pile of four touching bottles, one
/// cluster no superquadric fits within 1 cm, keeps its points alone.
#[test]
fn single_objects_are_completed_and_a_pile_is_not() {
    let tasks = swerve_eval::experiment::tabletop::tasks(2019);
    let seen = |name: &str| {
        let (_, _, task) = tasks.iter().find(|(n, _, _)| *n == name).unwrap();
        let frame = task.render().unwrap();
        let mut options = PerceptionOptions::default();
        options.camera_pose = Some(frame.camera_pose);
        perceive(&frame.cloud, &options).unwrap().obstacles
    };
    for o in seen("irregular").iter().chain(&seen("regular")) {
        let fit = o.superquadric.as_ref().unwrap();
        eprintln!(
            "{} points: superquadric residual {:.4} m, completed {}",
            o.points, fit.residual, o.completed
        );
        assert_eq!(o.completed, fit.residual <= 0.01, "{o:?}");
    }
    let regular = seen("regular");
    assert!(regular.len() == 1 && regular[0].completed);
    let irregular = seen("irregular");
    assert!(irregular.iter().any(|o| !o.completed), "{irregular:?}");
    assert!(irregular.iter().any(|o| o.completed), "{irregular:?}");
}
