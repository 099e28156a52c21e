//! The exact signed distance point -> ellipsoid: analytic normal offsets (<= 1e-9 m), a refined
//! brute force on 1,000 random ellipsoids with axis ratios up to 100:1 (<= 1e-6 m), the axes,
//! principal planes and centre, and optimality as a property.

use nalgebra::{Rotation3, UnitQuaternion, Vector3, Vector4};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swerve::geometry::ellipsoid::Ellipsoid;

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = rng.random_range(f64::EPSILON..1.0);
    let v: f64 = rng.random_range(0.0..std::f64::consts::TAU);
    (-2.0 * u.ln()).sqrt() * v.cos()
}

/// The surface point at spherical parameters `(theta, phi)` (polar, azimuth).
fn surface(e: &Ellipsoid, theta: f64, phi: f64) -> Vector3<f64> {
    let u = Vector3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    );
    e.center + e.rotation * u.component_mul(&e.semi_axes)
}

/// Outward unit normal at a surface point.
fn normal(e: &Ellipsoid, x: &Vector3<f64>) -> Vector3<f64> {
    let q = e.to_local(x);
    (e.rotation * q.component_div(&e.semi_axes.component_mul(&e.semi_axes))).normalize()
}

/// Brute force: a 200 x 400 grid of spherical parameters, then a shrinking pattern search
/// around each of the three best samples; signed by the inside-outside function.
fn brute_force_signed_distance(e: &Ellipsoid, p: &Vector3<f64>) -> f64 {
    let (nt, np) = (200, 400);
    let d2 = |t: f64, f: f64| (surface(e, t, f) - p).norm_squared();
    let mut samples: Vec<(f64, f64, f64)> = Vec::with_capacity(nt * np);
    for i in 0..=nt {
        let theta = std::f64::consts::PI * i as f64 / nt as f64;
        for j in 0..np {
            let phi = std::f64::consts::TAU * j as f64 / np as f64;
            samples.push((d2(theta, phi), theta, phi));
        }
    }
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut best = f64::INFINITY;
    for &(mut value, mut theta, mut phi) in samples.iter().take(3) {
        let mut h = std::f64::consts::PI / nt as f64;
        while h > 1e-13 {
            let mut moved = false;
            for (dt, dp) in [
                (1.0, 0.0),
                (-1.0, 0.0),
                (0.0, 1.0),
                (0.0, -1.0),
                (1.0, 1.0),
                (1.0, -1.0),
                (-1.0, 1.0),
                (-1.0, -1.0),
            ] {
                let candidate = d2(theta + dt * h, phi + dp * h);
                if candidate < value {
                    value = candidate;
                    theta += dt * h;
                    phi += dp * h;
                    moved = true;
                }
            }
            if !moved {
                h *= 0.5;
            }
        }
        best = best.min(value);
    }
    let distance = best.sqrt();
    if e.inside_outside(p) < 1.0 {
        -distance
    } else {
        distance
    }
}

fn random_rotation(rng: &mut ChaCha8Rng) -> Rotation3<f64> {
    let q = Vector4::new(gaussian(rng), gaussian(rng), gaussian(rng), gaussian(rng));
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::from(q)).to_rotation_matrix()
}

fn random_ellipsoid(rng: &mut ChaCha8Rng) -> Ellipsoid {
    let major = rng.random_range(0.02..1.0);
    let mut axes = [
        major,
        major / 10f64.powf(rng.random_range(0.0..2.0)),
        major / 10f64.powf(rng.random_range(0.0..2.0)),
    ];
    // Any order of lengths along the axes.
    let k = rng.random_range(0..3);
    axes.swap(0, k);
    Ellipsoid::new(
        Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        ),
        Vector3::from(axes),
        *random_rotation(rng).matrix(),
    )
    .unwrap()
}

fn random_query(rng: &mut ChaCha8Rng, e: &Ellipsoid) -> Vector3<f64> {
    let a = e.semi_axes;
    let box_point = |rng: &mut ChaCha8Rng, scale: f64| {
        Vector3::new(
            rng.random_range(-scale..scale) * a.x,
            rng.random_range(-scale..scale) * a.y,
            rng.random_range(-scale..scale) * a.z,
        )
    };
    let local = match rng.random_range(0..6) {
        0 => box_point(rng, 3.0),
        1 => box_point(rng, 1.0),
        2 => {
            let u = Vector3::new(gaussian(rng), gaussian(rng), gaussian(rng)).normalize();
            u.component_mul(&a) * rng.random_range(0.9..1.1)
        }
        3 => {
            // On a principal plane.
            let mut q = box_point(rng, 1.5);
            q[rng.random_range(0..3)] = 0.0;
            q
        }
        4 => {
            // On an axis.
            let mut q = Vector3::zeros();
            let i = rng.random_range(0..3);
            q[i] = rng.random_range(-1.5..1.5) * a[i];
            q
        }
        _ => box_point(rng, 0.05),
    };
    e.center + e.rotation * local
}

#[test]
fn analytic_offsets_along_the_normal() {
    let mut worst = 0.0f64;
    for axes in [
        [0.3, 0.2, 0.1],
        [1.0, 0.5, 0.01],
        [0.01, 1.0, 0.3],
        [0.2, 0.2, 0.2],
        [0.5, 0.05, 0.05],
    ] {
        let e = Ellipsoid::new(
            Vector3::new(0.1, -0.3, 0.5),
            Vector3::from(axes),
            *Rotation3::from_euler_angles(0.4, -1.1, 2.0).matrix(),
        )
        .unwrap();
        let a = e.semi_axes;
        let rho_min = a.min().powi(2) / a.max();
        for i in 1..40 {
            for j in 0..40 {
                let x = surface(&e, std::f64::consts::PI * i as f64 / 40.0, 0.157 * j as f64);
                let n = normal(&e, &x);
                for t in [2.0, 0.1, 1e-6, -1e-9, -0.5 * rho_min, -0.9 * rho_min] {
                    let p = x + t * n;
                    let (closest, d) = e.closest_point_and_signed_distance(&p);
                    worst = worst.max((d - t).abs()).max((closest - x).norm());
                }
            }
        }
    }
    eprintln!("ellipsoid analytic: max error {worst:.3e} m");
    assert!(worst <= 1e-9, "{worst:e}");
}

#[test]
fn axes_planes_and_centre() {
    let e =
        Ellipsoid::axis_aligned(Vector3::new(1.0, 2.0, 3.0), Vector3::new(0.4, 0.2, 0.1)).unwrap();
    let at = |x: f64, y: f64, z: f64| e.signed_distance(&(e.center + Vector3::new(x, y, z)));
    assert!((at(0.0, 0.0, 0.0) + 0.1).abs() < 1e-15);
    assert!((at(0.0, 0.0, 0.5) - 0.4).abs() < 1e-15);
    assert!((at(0.0, 0.5, 0.0) - 0.3).abs() < 1e-15);
    assert!((at(-0.9, 0.0, 0.0) - 0.5).abs() < 1e-15);
    assert!((at(0.0, 0.0, -0.04) + 0.06).abs() < 1e-15);
    // In the plane of the two longest axes, inside: the closest point leaves the plane when
    // within the evolute, d = c sqrt(1 - x^2/(a^2 - c^2) - y^2/(b^2 - c^2)).
    for (x, y) in [(0.1f64, 0.05f64), (0.2, 0.0), (0.0, 0.1), (0.3, 0.02)] {
        let expected = -0.1 * (1.0 - x * x / (0.16 - 0.01) - y * y / (0.04 - 0.01)).sqrt();
        assert!((at(x, y, 0.0) - expected).abs() < 1e-14, "{x} {y}");
    }
    // Continuity across the principal plane.
    assert!((at(0.2, 0.05, 1e-13) - at(0.2, 0.05, 0.0)).abs() < 1e-10);
}

#[test]
fn matches_refined_brute_force_on_1000_random_ellipsoids() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let mut worst = 0.0f64;
    for _ in 0..1000 {
        let e = random_ellipsoid(&mut rng);
        let p = random_query(&mut rng, &e);
        let d = e.signed_distance(&p);
        let reference = brute_force_signed_distance(&e, &p);
        let error = (d - reference).abs();
        assert!(
            error <= 1e-6,
            "{e:?} p = {p:?}: {d} vs brute force {reference}"
        );
        worst = worst.max(error);
    }
    eprintln!("ellipsoid vs refined brute force, 1000 ellipsoids: max error {worst:.3e} m");
}

#[test]
fn non_finite_queries_do_not_panic() {
    let e = Ellipsoid::axis_aligned(Vector3::zeros(), Vector3::new(0.3, 0.2, 0.1)).unwrap();
    assert!(
        e.signed_distance(&Vector3::new(f64::NAN, 0.0, 0.0))
            .is_nan()
    );
    let _ = e.signed_distance(&Vector3::new(f64::INFINITY, 0.0, 1.0));
    let huge = e.signed_distance(&Vector3::new(0.0, 0.0, 1e300));
    assert!((huge / 1e300 - 1.0).abs() < 1e-12);
}

proptest! {
    #![proptest_config(ProptestConfig {
        rng_seed: proptest::test_runner::RngSeed::Fixed(2019),
        ..ProptestConfig::default()
    })]
    /// The closest point is on the surface, `p - x` is along the normal at `x`, and the sign
    /// is the side.
    #[test]
    fn closest_point_is_optimal(
        a in 0.01..1.0f64, r1 in 1.0..100.0f64, r2 in 1.0..100.0f64,
        rx in -3.0..3.0f64, ry in -3.0..3.0f64, rz in -3.0..3.0f64,
        u in -3.0..3.0f64, v in -3.0..3.0f64, w in -3.0..3.0f64,
    ) {
        let e = Ellipsoid::new(
            Vector3::new(0.1, 0.2, -0.3),
            Vector3::new(a / r1, a, a / r2),
            *Rotation3::from_euler_angles(rx, ry, rz).matrix(),
        ).unwrap();
        let p = e.center + e.rotation * Vector3::new(u, v, w).component_mul(&e.semi_axes);
        let (x, d) = e.closest_point_and_signed_distance(&p);
        prop_assert!((e.inside_outside(&x) - 1.0).abs() < 1e-11);
        prop_assert!(((x - p).norm() - d.abs()).abs() < 1e-12);
        let r = p - x;
        prop_assert!(r.cross(&normal(&e, &x)).norm() <= 1e-10 * (1.0 + r.norm()));
        prop_assert_eq!(d < 0.0, e.inside_outside(&p) < 1.0);
    }
}
