//! The exact signed distance point -> ellipse: analytic cases, a refined brute force on 1,000
//! random ellipses (axis ratios up to 100:1), optimality and bound properties.

use nalgebra::Vector2;
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swerve::geometry::ellipse::Ellipse;

/// The boundary point at parameter `theta` and its outward unit normal.
fn boundary(e: &Ellipse, theta: f64) -> (Vector2<f64>, Vector2<f64>) {
    let (a, b) = (e.semi_axes.x, e.semi_axes.y);
    let local = Vector2::new(a * theta.cos(), b * theta.sin());
    let normal_local = Vector2::new(b * theta.cos(), a * theta.sin()).normalize();
    let point = e.from_local(&local);
    let normal = e.from_local(&normal_local) - e.center;
    (point, normal)
}

/// Brute force: the distance to 4,096 boundary samples, then every local minimum of the
/// sampled sequence refined by golden-section search between its neighbours; signed by F.
fn brute_force_signed_distance(e: &Ellipse, p: &Vector2<f64>) -> f64 {
    const SAMPLES: usize = 4096;
    let step = std::f64::consts::TAU / SAMPLES as f64;
    let d2 = |theta: f64| (boundary(e, theta).0 - p).norm_squared();
    let sampled: Vec<f64> = (0..SAMPLES).map(|i| d2(i as f64 * step)).collect();
    let mut best = f64::INFINITY;
    for i in 0..SAMPLES {
        let prev = sampled[(i + SAMPLES - 1) % SAMPLES];
        let next = sampled[(i + 1) % SAMPLES];
        if sampled[i] > prev || sampled[i] > next {
            continue;
        }
        let (mut lo, mut hi) = ((i as f64 - 1.0) * step, (i as f64 + 1.0) * step);
        let golden = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..80 {
            let m1 = hi - golden * (hi - lo);
            let m2 = lo + golden * (hi - lo);
            if d2(m1) < d2(m2) {
                hi = m2;
            } else {
                lo = m1;
            }
        }
        best = best.min(d2(0.5 * (lo + hi))).min(sampled[i]);
    }
    let distance = best.sqrt();
    if e.inside_outside(p) < 1.0 {
        -distance
    } else {
        distance
    }
}

fn random_ellipse(rng: &mut ChaCha8Rng) -> Ellipse {
    let major = rng.random_range(0.02..1.0);
    let ratio: f64 = 10f64.powf(rng.random_range(0.0..2.0));
    let (a, b) = if rng.random_bool(0.5) {
        (major, major / ratio)
    } else {
        (major / ratio, major)
    };
    Ellipse::new(
        Vector2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)),
        Vector2::new(a, b),
        rng.random_range(-4.0..4.0),
    )
    .unwrap()
}

/// Queries of every kind: far, near the boundary on both sides, deep inside, on the axes.
fn random_query(rng: &mut ChaCha8Rng, e: &Ellipse) -> Vector2<f64> {
    let (a, b) = (e.semi_axes.x, e.semi_axes.y);
    let local = match rng.random_range(0..5) {
        0 => Vector2::new(
            rng.random_range(-3.0..3.0) * a,
            rng.random_range(-3.0..3.0) * b,
        ),
        1 => Vector2::new(
            rng.random_range(-1.0..1.0) * a,
            rng.random_range(-1.0..1.0) * b,
        ),
        2 => {
            let theta: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let s = rng.random_range(0.9..1.1);
            Vector2::new(s * a * theta.cos(), s * b * theta.sin())
        }
        3 => Vector2::new(rng.random_range(-1.5..1.5) * a, 0.0),
        _ => Vector2::new(0.0, rng.random_range(-1.5..1.5) * b),
    };
    e.from_local(&local)
}

#[test]
fn analytic_offsets_along_the_normal() {
    // A boundary point moved by t along its normal is at signed distance t (outside: any t;
    // inside: |t| below the smallest radius of curvature b^2 / a).
    let mut worst = 0.0f64;
    for (a, b, angle) in [
        (0.3, 0.1, 0.4),
        (1.0, 0.01, -1.2),
        (0.05, 0.2, 2.0),
        (0.1, 0.1, 0.0),
    ] {
        let e = Ellipse::new(Vector2::new(0.2, -0.7), Vector2::new(a, b), angle).unwrap();
        let rho_min = a.min(b).powi(2) / a.max(b);
        for k in 0..200 {
            let theta = k as f64 * 0.0314159 + 0.001;
            let (x, n) = boundary(&e, theta);
            for t in [3.0, 0.5, 1e-3, 1e-9, -1e-9, -0.3 * rho_min, -0.9 * rho_min] {
                let p = x + t * n;
                let (closest, d) = e.closest_point_and_signed_distance(&p);
                worst = worst.max((d - t).abs()).max((closest - x).norm());
                assert!((d - e.signed_distance(&p)).abs() == 0.0);
            }
        }
    }
    eprintln!("ellipse analytic: max error {worst:.3e} m");
    assert!(worst <= 1e-9, "max error {worst:e}");
}

#[test]
fn on_the_axes_and_at_the_centre() {
    let (a, b) = (0.4, 0.1);
    let e = Ellipse::new(Vector2::new(1.0, 2.0), Vector2::new(a, b), 0.0).unwrap();
    let at = |x: f64, y: f64| e.signed_distance(&(e.center + Vector2::new(x, y)));
    // Centre: the ends of the minor axis.
    assert!((at(0.0, 0.0) + b).abs() < 1e-15);
    let c = e.closest_point(&e.center) - e.center;
    assert!((c.x.abs() + (c.y.abs() - b).abs()) < 1e-15);
    // Minor axis, inside and outside.
    assert!((at(0.0, 0.03) + 0.07).abs() < 1e-15);
    assert!((at(0.0, -0.5) - 0.4).abs() < 1e-15);
    // Major axis, outside and beyond the evolute's cusp (a^2 - b^2) / a = 0.375.
    assert!((at(0.9, 0.0) - 0.5).abs() < 1e-15);
    assert!((at(-0.38, 0.0) + 0.02).abs() < 1e-15);
    // Major axis inside the cusp: d = b sqrt(1 - y^2 / (a^2 - b^2)).
    for y in [0.0, 0.1, 0.2, 0.3, 0.37] {
        let expected = -b * (1.0 - y * y / (a * a - b * b)).sqrt();
        assert!((at(y, 0.0) - expected).abs() < 1e-14, "y = {y}");
        assert!((at(-y, 0.0) - expected).abs() < 1e-14, "y = {y}");
    }
    // Just off the axis the answer is continuous.
    assert!((at(0.2, 1e-12) - at(0.2, 0.0)).abs() < 1e-10);
    assert!((at(0.38, 1e-300) - at(0.38, 0.0)).abs() < 1e-15);
    // Circle.
    let circle = Ellipse::new(Vector2::zeros(), Vector2::repeat(0.5), 0.3).unwrap();
    assert!((circle.signed_distance(&Vector2::new(0.3, 0.4)) - 0.0).abs() < 1e-15);
    assert!((circle.signed_distance(&Vector2::new(3.0, 4.0)) - 4.5).abs() < 1e-15);
    assert!((circle.signed_distance(&Vector2::zeros()) + 0.5).abs() < 1e-15);
}

#[test]
fn matches_refined_brute_force_on_1000_random_ellipses() {
    let mut rng = ChaCha8Rng::seed_from_u64(20190301);
    let mut worst = 0.0f64;
    for _ in 0..1000 {
        let e = random_ellipse(&mut rng);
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
    eprintln!("ellipse vs refined brute force, 1000 ellipses: max error {worst:.3e} m");
}

#[test]
fn flat_ellipse_100_to_1() {
    let e = Ellipse::new(Vector2::zeros(), Vector2::new(1.0, 0.01), 0.0).unwrap();
    // Above the middle of the long side: the distance is to the flat side.
    assert!((e.signed_distance(&Vector2::new(0.0, 0.02)) - 0.01).abs() < 1e-15);
    // Inside near the tip, off-axis.
    let p = Vector2::new(0.9999, 1e-6);
    let reference = brute_force_signed_distance(&e, &p);
    assert!((e.signed_distance(&p) - reference).abs() < 1e-9);
}

#[test]
fn swapped_axes_are_the_same_ellipse() {
    let a = Ellipse::new(Vector2::new(0.1, 0.2), Vector2::new(0.3, 0.05), 0.25).unwrap();
    let b = Ellipse::new(
        a.center,
        Vector2::new(0.05, 0.3),
        0.25 + std::f64::consts::FRAC_PI_2,
    )
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..1000 {
        let p = random_query(&mut rng, &a);
        assert!((a.signed_distance(&p) - b.signed_distance(&p)).abs() < 1e-12);
    }
}

#[test]
fn non_finite_queries_do_not_panic() {
    let e = Ellipse::new(Vector2::zeros(), Vector2::new(0.3, 0.1), 0.2).unwrap();
    assert!(e.signed_distance(&Vector2::new(f64::NAN, 0.0)).is_nan());
    // Infinite input: any value, but no panic and no endless loop.
    let _ = e.signed_distance(&Vector2::new(f64::INFINITY, 1.0));
    let huge = e.signed_distance(&Vector2::new(1e200, 1e200));
    assert!((huge / (2f64.sqrt() * 1e200) - 1.0).abs() < 1e-12);
}

proptest! {
    #![proptest_config(ProptestConfig {
        rng_seed: proptest::test_runner::RngSeed::Fixed(2019),
        ..ProptestConfig::default()
    })]
    /// The closest point is on the boundary, `p - x` is along the normal at `x`, the sign is
    /// the side, and the cheap bounds bracket the exact value.
    #[test]
    fn closest_point_is_optimal_and_bounds_hold(
        cx in -1.0..1.0f64, cy in -1.0..1.0f64,
        a in 0.01..1.0f64, ratio in 1.0..100.0f64, swap in any::<bool>(),
        angle in -4.0..4.0f64,
        u in -3.0..3.0f64, v in -3.0..3.0f64,
    ) {
        let (sa, sb) = if swap { (a / ratio, a) } else { (a, a / ratio) };
        let e = Ellipse::new(Vector2::new(cx, cy), Vector2::new(sa, sb), angle).unwrap();
        let p = e.from_local(&Vector2::new(u * sa, v * sb));
        let (x, d) = e.closest_point_and_signed_distance(&p);
        prop_assert!((e.inside_outside(&x) - 1.0).abs() < 1e-12);
        prop_assert!(((x - p).norm() - d.abs()).abs() < 1e-12);
        let q = e.to_local(&x);
        let normal = Vector2::new(q.x / (sa * sa), q.y / (sb * sb)).normalize();
        let normal = e.from_local(&normal) - e.center;
        let r = p - x;
        prop_assert!((r.x * normal.y - r.y * normal.x).abs() <= 1e-11 * (1.0 + r.norm()));
        prop_assert_eq!(d < 0.0, e.inside_outside(&p) < 1.0);
        let (lower, upper) = e.signed_distance_bounds(&p);
        prop_assert!(lower <= d + 1e-12 && d <= upper + 1e-12, "{} {} {}", lower, d, upper);
        prop_assert_eq!(e.lower_bound_distance(&p), lower);
    }
}
