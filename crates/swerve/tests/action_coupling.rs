//! Invariants of every coupling term over random states, velocities, obstacles and
//! parameters (Sec. III-D): the force is orthogonal to the velocity, finite, and zero at zero
//! velocity; a composition of N terms keeps both properties.

use nalgebra::Vector3;
use proptest::prelude::*;
use swerve::action::coupling::{
    Composition, CouplingTerm, DeadZoneFree, HeadingGuidance, Hoffmann, ObstacleCoupling,
};

fn vector(range: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// Velocities with magnitudes over many orders, including exactly-degenerate directions.
fn velocity() -> impl Strategy<Value = Vector3<f64>> {
    prop_oneof![
        (vector(1.0), -6.0..1.0f64).prop_map(|(v, e)| v * 10f64.powf(e)),
        (-3.0..3.0f64).prop_map(|s| Vector3::new(s, 0.0, 0.0)),
        (-3.0..3.0f64).prop_map(|s| Vector3::new(0.0, 0.0, s)),
    ]
}

fn dead_zone_free() -> impl Strategy<Value = DeadZoneFree> {
    (vector(2.0), 0.0..500.0f64, 0.01..3.0f64, 0.0..100.0f64)
        .prop_map(|(o, a, p, k)| DeadZoneFree::new(o, a, p, k).unwrap())
}

fn guidance() -> impl Strategy<Value = HeadingGuidance> {
    (vector(2.0), vector(1.0), 0.0..500.0f64, 0.0..100.0f64)
        .prop_filter("non-zero heading", |(_, h, _, _)| h.norm() > 1e-6)
        .prop_map(|(o, h, a, k)| HeadingGuidance::new(o, h, a, k).unwrap())
}

fn hoffmann() -> impl Strategy<Value = Hoffmann> {
    (vector(2.0), 0.0..5000.0f64, 0.0..20.0f64)
        .prop_map(|(o, g, b)| Hoffmann::new(o, g, b).unwrap())
}

fn pair() -> impl Strategy<Value = ObstacleCoupling> {
    (dead_zone_free(), proptest::option::of(guidance())).prop_map(|(avoidance, guidance)| {
        ObstacleCoupling {
            avoidance,
            guidance,
            reach: None,
        }
    })
}

/// The three invariants of Sec. III-D for one term at one state.
fn check(
    term: &impl CouplingTerm,
    y: &Vector3<f64>,
    ydot: &Vector3<f64>,
) -> Result<(), TestCaseError> {
    let c = term.acceleration(y, ydot);
    prop_assert!(c.iter().all(|v| v.is_finite()), "non-finite {c:?}");
    // |C . ydot| <= 1e-9 |C| |ydot|, on C scaled by its largest component so that a tiny
    // (subnormal) force is judged by its direction rather than lost to underflow.
    let scale = c.amax();
    if scale > 0.0 {
        let c = c / scale;
        prop_assert!(
            c.dot(ydot).abs() <= 1e-9 * c.norm() * ydot.norm(),
            "C / {scale:e} . ydot = {:e} for |C / scale| = {:e}, |ydot| = {:e}",
            c.dot(ydot),
            c.norm(),
            ydot.norm()
        );
    }
    prop_assert_eq!(term.acceleration(y, &Vector3::zeros()), Vector3::zeros());
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]

    #[test]
    fn hoffmann_is_orthogonal_finite_and_zero_at_rest(t in hoffmann(), y in vector(2.0), v in velocity()) {
        check(&t, &y, &v)?;
    }

    #[test]
    fn dead_zone_free_is_orthogonal_finite_and_zero_at_rest(t in dead_zone_free(), y in vector(2.0), v in velocity()) {
        check(&t, &y, &v)?;
        // Also on the obstacle itself and heading straight at it.
        check(&t, t.obstacle(), &v)?;
        check(&t, &(t.obstacle() - v * 0.3), &v)?;
    }

    #[test]
    fn heading_guidance_is_orthogonal_finite_and_zero_at_rest(t in guidance(), y in vector(2.0), v in velocity()) {
        check(&t, &y, &v)?;
        // Exactly along and against the desired heading.
        let d = *t.desired_heading();
        check(&t, &y, &(d * v.norm()))?;
        check(&t, &y, &(-d * v.norm()))?;
    }

    #[test]
    fn compositions_keep_the_invariants(pairs in proptest::collection::vec(pair(), 0..12), y in vector(2.0), v in velocity()) {
        let mut c = Composition::with_capacity(pairs.len());
        c.replace(pairs.iter().copied()).unwrap();
        check(&c, &y, &v)?;
        // The composition is the sum of its terms.
        let sum = pairs.iter().fold(Vector3::zeros(), |s, p| s + p.acceleration(&y, &v));
        let total = c.acceleration(&y, &v);
        prop_assert!((total - sum).norm() <= 1e-12 * (1.0 + sum.norm()));
    }
}
