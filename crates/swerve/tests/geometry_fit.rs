//! Ellipsoid and superquadric fits (eq. 11) on synthetic clouds: semi-axes 0.12 / 0.08 /
//! 0.05 m, 20 random poses, 5,000 points; clean, 2 mm noise, partial views (the points whose
//! normal faces a camera) and 20 % uniform outliers. Metric: mean distance from the TRUE
//! surface (dense samples) to the FITTED one, median over the poses.

use nalgebra::{UnitQuaternion, Vector3, Vector4};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swerve::geometry::bounding_box::OrientedBox;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::geometry::fit::{
    FitCost, FitOptions, fit_ellipsoid, fit_superquadric, fit_superquadric_from,
};
use swerve::geometry::superquadric::Superquadric;

const SEMI_AXES: [f64; 3] = [0.12, 0.08, 0.05];
const POSES: u64 = 20;
const POINTS: usize = 5000;
const NOISE: f64 = 0.002;

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = rng.random_range(f64::EPSILON..1.0);
    let v: f64 = rng.random_range(0.0..std::f64::consts::TAU);
    (-2.0 * u.ln()).sqrt() * v.cos()
}

fn unit_vector(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::new(gaussian(rng), gaussian(rng), gaussian(rng)).normalize()
}

fn random_pose(rng: &mut ChaCha8Rng) -> Ellipsoid {
    let q = Vector4::new(gaussian(rng), gaussian(rng), gaussian(rng), gaussian(rng));
    let rotation = UnitQuaternion::from_quaternion(nalgebra::Quaternion::from(q));
    Ellipsoid::new(
        Vector3::new(
            rng.random_range(-0.5..0.5),
            rng.random_range(-0.5..0.5),
            rng.random_range(0.0..1.0),
        ),
        Vector3::from(SEMI_AXES),
        *rotation.to_rotation_matrix().matrix(),
    )
    .unwrap()
}

/// A surface point uniform in area (rejection on the area element) and its outward normal.
fn surface_sample(rng: &mut ChaCha8Rng, e: &Ellipsoid) -> (Vector3<f64>, Vector3<f64>) {
    let a = e.semi_axes;
    let max_density = a.map(|x| 1.0 / x).max();
    loop {
        let u = unit_vector(rng);
        let density = u.component_div(&a).norm();
        if rng.random_range(0.0..max_density) < density {
            let local = u.component_mul(&a);
            let normal = local.component_div(&a.component_mul(&a)).normalize();
            return (e.center + e.rotation * local, e.rotation * normal);
        }
    }
}

#[derive(Clone, Copy, PartialEq)]
enum View {
    Full,
    Partial,
}

/// The cloud: `POINTS` points, of which `outliers` uniform in the inliers' bounding box
/// enlarged by half its size on each side.
fn cloud(
    rng: &mut ChaCha8Rng,
    e: &Ellipsoid,
    view: View,
    noise: f64,
    outliers: f64,
) -> Vec<Vector3<f64>> {
    let camera = unit_vector(rng);
    let n_outliers = (outliers * POINTS as f64).round() as usize;
    let mut points = Vec::with_capacity(POINTS);
    while points.len() < POINTS - n_outliers {
        let (p, n) = surface_sample(rng, e);
        if view == View::Partial && n.dot(&camera) <= 0.0 {
            continue;
        }
        let jitter = Vector3::new(gaussian(rng), gaussian(rng), gaussian(rng)) * noise;
        points.push(p + jitter);
    }
    let lo = points
        .iter()
        .fold(Vector3::repeat(f64::INFINITY), |m, p| m.inf(p));
    let hi = points
        .iter()
        .fold(Vector3::repeat(f64::NEG_INFINITY), |m, p| m.sup(p));
    let (lo, hi) = (lo - 0.5 * (hi - lo), hi + 0.5 * (hi - lo));
    for _ in 0..n_outliers {
        points.push(Vector3::from_fn(|i, _| rng.random_range(lo[i]..hi[i])));
    }
    points
}

/// Mean |distance| from 20,000 samples of the true surface to the fitted surface.
fn surface_error(
    rng: &mut ChaCha8Rng,
    truth: &Ellipsoid,
    distance: impl Fn(&Vector3<f64>) -> f64,
) -> f64 {
    let n = 20_000;
    (0..n)
        .map(|_| distance(&surface_sample(rng, truth).0).abs())
        .sum::<f64>()
        / n as f64
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    0.5 * (v[(v.len() - 1) / 2] + v[v.len() / 2])
}

/// Median over the poses of the ellipsoid fit's surface error, metres.
fn ellipsoid_case(seed: u64, view: View, noise: f64, outliers: f64, options: &FitOptions) -> f64 {
    let errors = (0..POSES)
        .map(|k| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed * 1000 + k);
            let truth = random_pose(&mut rng);
            let points = cloud(&mut rng, &truth, view, noise, outliers);
            let fit = fit_ellipsoid(&points, options).unwrap();
            assert!(fit.inliers <= points.len());
            surface_error(&mut rng, &truth, |p| fit.ellipsoid.signed_distance(p))
        })
        .collect();
    median(errors)
}

#[test]
fn ellipsoid_clean_full_view() {
    let e = ellipsoid_case(1, View::Full, 0.0, 0.0, &FitOptions::default());
    eprintln!("fit_ellipsoid clean: {:.5} mm", e * 1e3);
    assert!(e <= 1e-5, "{e}");
}

#[test]
fn ellipsoid_noise_full_view() {
    let e = ellipsoid_case(2, View::Full, NOISE, 0.0, &FitOptions::default());
    eprintln!("fit_ellipsoid 2 mm noise: {:.4} mm", e * 1e3);
    assert!(e <= 0.2e-3, "{e}");
}

#[test]
fn ellipsoid_noise_partial_view() {
    let e = ellipsoid_case(3, View::Partial, NOISE, 0.0, &FitOptions::default());
    eprintln!("fit_ellipsoid partial view + 2 mm noise: {:.4} mm", e * 1e3);
    assert!(e <= 1.5e-3, "{e}");
}

#[test]
fn ellipsoid_outliers_full_view() {
    let e = ellipsoid_case(4, View::Full, NOISE, 0.2, &FitOptions::default());
    eprintln!(
        "fit_ellipsoid 20 % outliers + 2 mm noise: {:.4} mm",
        e * 1e3
    );
    assert!(e <= 0.5e-3, "{e}");
}

#[test]
fn ellipsoid_outliers_partial_view() {
    let e = ellipsoid_case(5, View::Partial, NOISE, 0.2, &FitOptions::default());
    eprintln!(
        "fit_ellipsoid partial view + 20 % outliers + 2 mm noise: {:.4} mm",
        e * 1e3
    );
    assert!(e <= 2e-3, "{e}");
}

#[test]
fn eq11_cost_fits_clean_and_partial_views() {
    let mut options = FitOptions::default();
    options.cost = FitCost::SolinaBajcsy;
    options.robust = false;
    let clean = ellipsoid_case(6, View::Full, 0.0, 0.0, &options);
    let partial = ellipsoid_case(7, View::Partial, NOISE, 0.0, &options);
    let radial = ellipsoid_case(7, View::Partial, NOISE, 0.0, &FitOptions::default());
    eprintln!(
        "fit_ellipsoid eq. (11) cost: clean {:.5} mm, partial + noise {:.4} mm (radial {:.4} mm)",
        clean * 1e3,
        partial * 1e3,
        radial * 1e3
    );
    assert!(clean <= 1e-5, "{clean}");
    assert!(partial <= 1.5e-3, "{partial}");
}

#[test]
fn superquadric_recovers_a_box_like_shape() {
    let mut errors = Vec::new();
    let mut exponents = Vec::new();
    for k in 0..5 {
        let mut rng = ChaCha8Rng::seed_from_u64(100 + k);
        let pose = random_pose(&mut rng);
        let truth =
            Superquadric::new(pose.center, pose.semi_axes, 0.4, 0.6, pose.rotation).unwrap();
        // Points on the true surface: rays from the centre scaled onto F = 1, plus noise.
        let points: Vec<Vector3<f64>> = (0..POINTS)
            .map(|_| {
                let u = unit_vector(&mut rng).component_mul(&truth.semi_axes);
                let f = truth.inside_outside_local(&u);
                let local = u / f.powf(0.5 * truth.eps1);
                truth.center
                    + truth.rotation * local
                    + Vector3::new(gaussian(&mut rng), gaussian(&mut rng), gaussian(&mut rng))
                        * 5e-4
            })
            .collect();
        let fit = fit_superquadric(&points, &FitOptions::default()).unwrap();
        let s = fit.superquadric;
        exponents.push((s.eps1, s.eps2));
        let probe: f64 = (0..2000)
            .map(|_| {
                let u = unit_vector(&mut rng).component_mul(&truth.semi_axes);
                let local = u / truth.inside_outside_local(&u).powf(0.5 * truth.eps1);
                s.radial_distance(&(truth.center + truth.rotation * local))
                    .abs()
            })
            .sum::<f64>()
            / 2000.0;
        errors.push(probe);
        assert!(
            (s.eps1 - 0.4).abs() < 0.05 && (s.eps2 - 0.6).abs() < 0.05,
            "{exponents:?}"
        );
        assert!(fit.residual < 1e-3);
    }
    eprintln!(
        "fit_superquadric (eps 0.4 / 0.6, 0.5 mm noise): median surface error {:.4} mm, exponents {exponents:?}",
        median(errors.clone()) * 1e3
    );
    assert!(median(errors) < 2e-4);
}

#[test]
fn rejects_degenerate_clouds() {
    let options = FitOptions::default();
    let few: Vec<Vector3<f64>> = (0..8)
        .map(|i| Vector3::new(i as f64, 0.0, (i * i) as f64))
        .collect();
    assert!(fit_ellipsoid(&few, &options).is_err());
    let same = vec![Vector3::new(0.1, 0.2, 0.3); 50];
    assert!(fit_ellipsoid(&same, &options).is_err());
    let line: Vec<Vector3<f64>> = (0..50)
        .map(|i| Vector3::new(1.0, 2.0, 3.0) * i as f64)
        .collect();
    assert!(fit_ellipsoid(&line, &options).is_err());
    let mut nan: Vec<Vector3<f64>> = (0..50)
        .map(|i| Vector3::new((i as f64).cos(), (i as f64).sin(), (i % 7) as f64))
        .collect();
    nan[17].y = f64::NAN;
    assert!(fit_ellipsoid(&nan, &options).is_err());
    assert!(fit_superquadric(&nan, &options).is_err());
    let mut bad = options;
    bad.inlier_threshold = f64::NAN;
    let sphere: Vec<Vector3<f64>> = {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        (0..100).map(|_| unit_vector(&mut rng)).collect()
    };
    assert!(fit_ellipsoid(&sphere, &bad).is_err());
    let fit = fit_ellipsoid(&sphere, &options).unwrap();
    assert!(
        (fit.ellipsoid.semi_axes - Vector3::repeat(1.0)).abs().max() < 1e-9,
        "{:?}",
        fit.ellipsoid.semi_axes
    );
    assert_eq!(fit.inliers, 100);
    assert!(fit.ellipsoid.rotation.determinant() > 0.0);
}

#[test]
fn planar_and_tiny_clouds_give_a_valid_result_or_an_error() {
    let options = FitOptions::default();
    // A flat disc of points (a table top): no panic, and a valid ellipsoid if any.
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let disc: Vec<Vector3<f64>> = (0..500)
        .map(|_| {
            Vector3::new(
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.1..0.1),
                0.7,
            )
        })
        .collect();
    if let Ok(fit) = fit_ellipsoid(&disc, &options) {
        assert!(
            fit.ellipsoid
                .semi_axes
                .iter()
                .all(|a| a.is_finite() && *a > 0.0)
        );
        assert!(fit.residual.is_finite());
    }
    if let Ok(fit) = fit_superquadric(&disc, &options) {
        assert!(
            fit.superquadric
                .semi_axes
                .iter()
                .all(|a| a.is_finite() && *a > 0.0)
        );
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: 64,
        rng_seed: proptest::test_runner::RngSeed::Fixed(2019),
        ..proptest::prelude::ProptestConfig::default()
    })]
    /// Arbitrary small clouds: a valid fit or an error, never a panic or a non-finite shape.
    #[test]
    fn arbitrary_small_clouds_never_panic(
        coords in proptest::collection::vec(-1.0..1.0f64, 27..90),
        robust in proptest::prelude::any::<bool>(),
    ) {
        let points: Vec<Vector3<f64>> = coords.chunks_exact(3).map(|c| Vector3::new(c[0], c[1], c[2])).collect();
        let mut options = FitOptions::default();
        options.robust = robust;
        if let Ok(fit) = fit_ellipsoid(&points, &options) {
            proptest::prop_assert!(fit.ellipsoid.semi_axes.iter().all(|a| a.is_finite() && *a > 0.0));
            proptest::prop_assert!(fit.residual.is_finite() && fit.inliers <= points.len());
        }
    }
}

/// The five cases with a cost other than the default: (clean, noise, partial, outliers,
/// partial + outliers) in metres.
fn all_cases(options: &FitOptions) -> [f64; 5] {
    [
        ellipsoid_case(11, View::Full, 0.0, 0.0, options),
        ellipsoid_case(12, View::Full, NOISE, 0.0, options),
        ellipsoid_case(13, View::Partial, NOISE, 0.0, options),
        ellipsoid_case(14, View::Full, NOISE, 0.2, options),
        ellipsoid_case(15, View::Partial, NOISE, 0.2, options),
    ]
}

#[test]
fn geometric_cost_meets_the_targets_and_wins_on_partial_views() {
    let mut options = FitOptions::default();
    options.cost = FitCost::Geometric;
    let e = all_cases(&options);
    eprintln!(
        "fit_ellipsoid geometric cost: clean {:.5} / noise {:.4} / partial {:.4} / outliers {:.4} / partial + outliers {:.4} mm",
        e[0] * 1e3,
        e[1] * 1e3,
        e[2] * 1e3,
        e[3] * 1e3,
        e[4] * 1e3
    );
    assert!(
        e[0] <= 1e-5 && e[1] <= 0.2e-3 && e[3] <= 0.5e-3 && e[4] <= 2e-3,
        "{e:?}"
    );
    assert!(e[2] <= 0.5e-3, "partial view {}", e[2]);
    let radial = ellipsoid_case(13, View::Partial, NOISE, 0.0, &FitOptions::default());
    assert!(e[2] < radial);
    // The superquadric has no exact distance: refused, not silently replaced.
    let points: Vec<Vector3<f64>> = {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        (0..100).map(|_| unit_vector(&mut rng)).collect()
    };
    assert!(fit_superquadric(&points, &options).is_err());
}

#[test]
fn eq11_cost_with_the_robust_loss_meets_the_targets() {
    let mut options = FitOptions::default();
    options.cost = FitCost::SolinaBajcsy;
    let e = all_cases(&options);
    eprintln!(
        "fit_ellipsoid eq. (11) robust: clean {:.5} / noise {:.4} / partial {:.4} / outliers {:.4} / partial + outliers {:.4} mm",
        e[0] * 1e3,
        e[1] * 1e3,
        e[2] * 1e3,
        e[3] * 1e3,
        e[4] * 1e3
    );
    assert!(e[0] <= 1e-5 && e[1] <= 0.2e-3 && e[2] <= 1.5e-3, "{e:?}");
    assert!(e[3] <= 0.5e-3 && e[4] <= 2e-3, "{e:?}");
}

/// Three faces of a box (what a camera sees of it), 1 mm noise: with the volume floor the
/// unseen faces come to the points (without it, on the camera's views of
/// `swerve-eval/tests/perception.rs`, they recede by centimetres).
#[test]
fn a_superquadric_with_the_volume_floor_recovers_a_box_from_three_faces() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let rotation = *UnitQuaternion::from_euler_angles(0.4, -0.3, 0.8)
        .to_rotation_matrix()
        .matrix();
    let center = Vector3::new(0.1, -0.2, 0.8);
    let half = Vector3::new(0.12, 0.055, 0.05);
    let mut points = Vec::new();
    for _ in 0..POINTS / 3 {
        let (s, t) = (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        for q in [
            Vector3::new(-half.x, s * half.y, t * half.z),
            Vector3::new(s * half.x, -half.y, t * half.z),
            Vector3::new(s * half.x, t * half.y, -half.z),
        ] {
            let noise = Vector3::new(gaussian(&mut rng), gaussian(&mut rng), gaussian(&mut rng));
            points.push(center + rotation * q + noise * 1e-3);
        }
    }
    // The largest error of the extents, each true axis matched to the most parallel one.
    let error = |s: &Superquadric| {
        (0..3)
            .map(|a| {
                let axis = rotation.column(a);
                let b = (0..3)
                    .max_by(|&i, &j| {
                        let d = |k: usize| s.rotation.column(k).dot(&axis).abs();
                        d(i).total_cmp(&d(j))
                    })
                    .unwrap();
                (s.semi_axes[b] - half[a]).abs()
            })
            .fold(0.0, f64::max)
    };
    let mut plain = FitOptions::default();
    plain.cost = FitCost::SolinaBajcsy;
    plain.robust = false;
    let mut floored = plain;
    floored.volume_floor = 3e-3;
    let without = fit_superquadric(&points, &plain).unwrap().superquadric;
    let with = fit_superquadric(&points, &floored).unwrap().superquadric;
    eprintln!(
        "three faces of a box: semi-axes within {:.1} mm without the floor, {:.1} mm with it",
        error(&without) * 1e3,
        error(&with) * 1e3
    );
    assert!(error(&without) < 0.005, "{without:?}");
    assert!(error(&with) < 0.0015, "{with:?}");
    assert!(with.eps1 < 0.3 && with.eps2 < 0.3, "{with:?}");
    // The floor is eq. (11)'s and nothing else's, and must be a finite non-negative number.
    for bad in [
        {
            let mut o = floored;
            o.cost = FitCost::Radial;
            o
        },
        {
            let mut o = floored;
            o.volume_floor = -1e-3;
            o
        },
        {
            let mut o = floored;
            o.volume_floor = f64::NAN;
            o
        },
    ] {
        assert!(fit_superquadric(&points, &bad).is_err(), "{bad:?}");
    }
}

/// A start box that is no box (no size, a reflection, NaN) is an error, not a fit.
#[test]
fn a_bad_start_box_is_an_error() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let points: Vec<Vector3<f64>> = (0..200)
        .map(|_| unit_vector(&mut rng).component_mul(&Vector3::new(0.1, 0.07, 0.05)))
        .collect();
    let good = OrientedBox {
        center: Vector3::zeros(),
        half_extents: Vector3::new(0.1, 0.07, 0.05),
        rotation: nalgebra::Matrix3::identity(),
    };
    let options = FitOptions::default();
    assert!(fit_superquadric_from(&points, &good, &options).is_ok());
    for bad in [
        OrientedBox {
            half_extents: Vector3::zeros(),
            ..good
        },
        OrientedBox {
            rotation: nalgebra::Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0)),
            ..good
        },
        OrientedBox {
            center: Vector3::new(f64::NAN, 0.0, 0.0),
            ..good
        },
    ] {
        assert!(
            fit_superquadric_from(&points, &bad, &options).is_err(),
            "{bad:?}"
        );
    }
}

/// Why no fitted ellipsoid matches a box's extents, even on perfect data. On the whole
/// surface of a cube of half-side `a`, sampled evenly, both costs fit a sphere (the cube's
/// symmetry), and its radius is fixed by the faces' radial profile `|p| = a sqrt(1 + u^2 + v^2)`,
/// `u, v` uniform in `[-1, 1]`:
/// - the radial distance `|p| - r` gives `r = E|p| = 1.2808 a`;
/// - eq. (11), `r^(3/2) (|p|^2 / r^2 - 1)`, gives `r^2 = t a^2` with
///   `1.5 t^2 - (5/3) t - 133/90 = 0` (`E|p|^2 = 5/3 a^2`, `E|p|^4 = 133/45 a^4`), so
///   `r = 1.3012 a`.
///
/// The extents overshoot by 28-30 %, e.g. 3 cm on a 10.7 cm milk carton: an ellipsoid that
/// follows a box's faces runs past them at its poles to reach the corners.
#[test]
fn an_ellipsoid_fitted_to_a_whole_cube_overshoots_its_extents_by_a_third() {
    let a = 0.05;
    let center = Vector3::new(0.2, -0.1, 0.7);
    let rotation = *UnitQuaternion::from_euler_angles(0.3, 0.5, -0.2)
        .to_rotation_matrix()
        .matrix();
    let grid = 40;
    let mut points = Vec::new();
    for i in 0..grid {
        for j in 0..grid {
            let u = a * (-1.0 + (2 * i + 1) as f64 / grid as f64);
            let v = a * (-1.0 + (2 * j + 1) as f64 / grid as f64);
            for side in [-a, a] {
                for q in [
                    Vector3::new(side, u, v),
                    Vector3::new(u, side, v),
                    Vector3::new(u, v, side),
                ] {
                    points.push(center + rotation * q);
                }
            }
        }
    }
    for (cost, ratio) in [(FitCost::Radial, 1.2808), (FitCost::SolinaBajcsy, 1.3012)] {
        let mut options = FitOptions::default();
        options.cost = cost;
        options.robust = false;
        let fit = fit_ellipsoid(&points, &options).unwrap().ellipsoid;
        assert!((fit.center - center).norm() < 1e-6, "{cost:?}: {fit:?}");
        for axis in fit.semi_axes.iter() {
            // The midpoint grid's moments are within 0.02 % of the continuous ones.
            assert!((axis / a - ratio).abs() < 1e-3, "{cost:?}: {fit:?}");
        }
    }
}
