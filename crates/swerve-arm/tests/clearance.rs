//! The capsule distances against dense sampling and analytic cases.

use nalgebra::{Matrix3, Rotation3, Vector3};
use proptest::prelude::*;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve_arm::clearance::{Table, bounding_distance, capsule_ellipsoid, capsule_table};

/// The capsule's distance by 20,001 points along its axis.
fn sampled(a: &Vector3<f64>, b: &Vector3<f64>, r: f64, e: &Ellipsoid) -> f64 {
    (0..=20_000)
        .map(|i| e.signed_distance(&(a + (b - a) * (i as f64 / 20_000.0))) - r)
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_capsule_beside_a_sphere() {
    let e = Ellipsoid::sphere(Vector3::zeros(), 0.1).unwrap();
    let (a, b) = (Vector3::new(-1.0, 0.3, 0.0), Vector3::new(1.0, 0.3, 0.0));
    let p = capsule_ellipsoid(&a, &b, 0.05, &e, 1e-6, f64::NAN);
    assert!((p.distance - 0.15).abs() < 1e-6, "{p:?}");
    assert!(p.lower_bound <= 0.15 + 1e-12 && p.lower_bound > 0.15 - 1e-6);
    assert!((p.point - Vector3::new(0.0, 0.3, 0.0)).norm() < 1e-3);
    assert!((p.normal - Vector3::y()).norm() < 1e-3);
    // Through it: the capsule's axis passes the centre, deepest at -0.1 - 0.05.
    let through = capsule_ellipsoid(
        &Vector3::new(-1.0, 0.0, 0.0),
        &Vector3::new(1.0, 0.0, 0.0),
        0.05,
        &e,
        1e-6,
        f64::NAN,
    );
    assert!((through.distance + 0.15).abs() < 1e-6, "{through:?}");
    // A sphere (zero-length capsule) and a closest end.
    let ball = capsule_ellipsoid(
        &Vector3::new(0.0, 0.0, 0.5),
        &Vector3::new(0.0, 0.0, 0.5),
        0.1,
        &e,
        1e-6,
        f64::NAN,
    );
    assert!((ball.distance - 0.3).abs() < 1e-12);
    let end = capsule_ellipsoid(
        &Vector3::new(0.0, 0.0, 0.5),
        &Vector3::new(0.0, 0.0, 0.9),
        0.1,
        &e,
        1e-6,
        f64::NAN,
    );
    assert!((end.distance - 0.3).abs() < 1e-12 && end.s == 0.0);
    assert!(bounding_distance(&a, &b, 0.05, &e) <= p.lower_bound);
}

#[test]
fn a_capsule_and_the_table() {
    let t = Table::new(Vector3::new(0.0, 0.0, 2.0), -0.1).unwrap();
    let p = capsule_table(
        &Vector3::new(0.0, 0.0, 0.5),
        &Vector3::new(1.0, 0.0, 0.2),
        0.05,
        &t,
    );
    // The normal is normalised, the offset kept: the plane z = 0.1.
    assert!((p.distance - (0.2 - 0.1 - 0.05)).abs() < 1e-12, "{p:?}");
    assert_eq!(p.s, 1.0);
    assert!(Table::new(Vector3::zeros(), 0.0).is_err());
}

fn ellipsoid(center: [f64; 3], axes: [f64; 3], angles: [f64; 3]) -> Ellipsoid {
    let r: Matrix3<f64> =
        Rotation3::from_euler_angles(angles[0], angles[1], angles[2]).into_inner();
    Ellipsoid::new(Vector3::from(center), Vector3::from(axes), r).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, rng_seed: proptest::test_runner::RngSeed::Fixed(15), ..ProptestConfig::default() })]

    /// The distance found is within the tolerance above the true minimum, the bound below
    /// it; both checked against 20,001 samples (their spacing, at most 0.1 mm here, bounds
    /// how far the sampled minimum lies above the true one).
    #[test]
    fn capsule_ellipsoid_matches_dense_sampling(
        center in proptest::array::uniform3(-0.3f64..0.3),
        axes in proptest::array::uniform3(0.02f64..0.3),
        angles in proptest::array::uniform3(-3.0f64..3.0),
        a in proptest::array::uniform3(-0.6f64..0.6),
        b in proptest::array::uniform3(-0.6f64..0.6),
        radius in 0.0f64..0.1,
        hint in prop_oneof![Just(f64::NAN), Just(0.0), Just(1.0), 0.0f64..1.0],
    ) {
        let e = ellipsoid(center, axes, angles);
        let (a, b) = (Vector3::from(a), Vector3::from(b));
        let tolerance = 1e-5;
        let p = capsule_ellipsoid(&a, &b, radius, &e, tolerance, hint);
        let s = sampled(&a, &b, radius, &e);
        let spacing = (b - a).norm() / 20_000.0;
        prop_assert!(p.lower_bound <= s + 1e-12, "bound {} above the samples' {}", p.lower_bound, s);
        prop_assert!(p.distance <= s + tolerance + 1e-12, "{} vs {}", p.distance, s);
        prop_assert!(p.distance >= s - spacing - 1e-12, "{} below the samples' {} by more than their spacing", p.distance, s);
        prop_assert!(p.distance - p.lower_bound <= tolerance + 1e-12);
        // The point is on the axis at s, the distance attained there.
        prop_assert!((p.point - (a + (b - a) * p.s)).norm() < 1e-12);
        prop_assert!((e.signed_distance(&p.point) - radius - p.distance).abs() < 1e-12);
        prop_assert!(bounding_distance(&a, &b, radius, &e) <= p.lower_bound + 1e-12);
    }
}
