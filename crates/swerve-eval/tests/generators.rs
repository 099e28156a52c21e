//! The scenario generators of Sec. V-C: every sample obeys the protocol, a seed gives the
//! same scenarios, another seed other ones.

use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use swerve_eval::scenario::{
    LATERAL_RANGE, MULTI_OBSTACLES, REQUIRED_CLEARANCE, SEMI_AXIS_RANGE, Scenario, Variant,
    X_MARGIN, max_lambda1, scenario, straight_path_clearance,
};

const BASELINES: [f64; 4] = [0.5, 1.0, 1.5, 2.0];

/// Every constraint of Sec. V-C on one scenario.
fn check(s: &Scenario, variant: Variant, baseline: f64) {
    assert_eq!(s.start, Vector3::zeros());
    assert_eq!(s.goal, Vector3::new(baseline, 0.0, 0.0));
    match variant {
        Variant::Multi => assert!(
            (MULTI_OBSTACLES.0..=MULTI_OBSTACLES.1).contains(&s.obstacles.len()),
            "{} obstacles",
            s.obstacles.len()
        ),
        _ => assert_eq!(s.obstacles.len(), 1),
    }
    let (lo, hi) = SEMI_AXIS_RANGE;
    for e in &s.obstacles {
        assert!(e.semi_axes.iter().all(|&a| (lo..=hi).contains(&a)), "{e:?}");
        let half_x = e.half_width(&Vector3::x());
        if variant == Variant::Rotated {
            assert!(half_x <= max_lambda1(baseline) + 1e-12, "{e:?}");
        } else {
            assert_eq!(e.rotation, Matrix3::identity());
            assert!(e.semi_axes.x <= max_lambda1(baseline), "{e:?}");
            assert!((half_x - e.semi_axes.x).abs() < 1e-12);
        }
        assert!(e.center.x - half_x >= X_MARGIN - 1e-12, "{e:?}");
        assert!(e.center.x + half_x <= baseline - X_MARGIN + 1e-12, "{e:?}");
        for c in [e.center.y, e.center.z] {
            assert!((LATERAL_RANGE.0..=LATERAL_RANGE.1).contains(&c), "{e:?}");
        }
        assert!(e.signed_distance(&s.start) > 0.0 && e.signed_distance(&s.goal) > 0.0);
    }
    // Every scenario needs the action level: the straight path comes within Delta of one.
    assert!(
        s.obstacles
            .iter()
            .any(|e| straight_path_clearance(&s.start, &s.goal, e) < REQUIRED_CLEARANCE)
    );
}

#[test]
fn the_paper_limits_lambda1_to_20_cm_on_the_half_metre_baseline() {
    assert!((max_lambda1(0.5) - 0.20).abs() < 1e-12);
    for b in [1.0, 1.5, 2.0] {
        assert_eq!(max_lambda1(b), 0.25);
    }
    assert!(scenario(Variant::Paper, 0.1, 1, 0).is_err());
    assert!(scenario(Variant::Paper, f64::NAN, 1, 0).is_err());
}

#[test]
fn every_sample_of_every_variant_keeps_the_protocol() {
    for variant in [Variant::Paper, Variant::Rotated, Variant::Multi] {
        for b in BASELINES {
            for i in 0..300 {
                check(&scenario(variant, b, 2019, i).unwrap(), variant, b);
            }
        }
    }
}

#[test]
fn the_samples_cover_the_ranges() {
    // Uniform sampling (less the draws that need no modulation): over 2,000 draws each range
    // is nearly covered at both ends.
    let all: Vec<_> = (0..2000)
        .map(|i| scenario(Variant::Paper, 1.0, 5, i).unwrap().obstacles[0])
        .collect();
    let span = |f: &dyn Fn(&swerve::geometry::ellipsoid::Ellipsoid) -> f64| {
        let v: Vec<f64> = all.iter().map(f).collect();
        (
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    };
    let (lo, hi) = span(&|e| e.semi_axes.y);
    assert!(lo < 0.03 && hi > 0.245, "{lo} {hi}");
    let (lo, hi) = span(&|e| e.center.z);
    assert!(lo < -0.35 && hi > 0.35, "{lo} {hi}");
    let mean_y = all.iter().map(|e| e.center.y).sum::<f64>() / all.len() as f64;
    assert!(mean_y.abs() < 0.03, "{mean_y}");
}

#[test]
fn a_seed_gives_the_same_scenarios_and_another_seed_others() {
    for variant in [Variant::Paper, Variant::Rotated, Variant::Multi] {
        let a: Vec<_> = (0..50)
            .map(|i| scenario(variant, 1.0, 7, i).unwrap())
            .collect();
        // In reverse order: each scenario depends on its index only.
        let mut b: Vec<_> = (0..50)
            .rev()
            .map(|i| scenario(variant, 1.0, 7, i).unwrap())
            .collect();
        b.reverse();
        assert_eq!(a, b);
        let c: Vec<_> = (0..50)
            .map(|i| scenario(variant, 1.0, 8, i).unwrap())
            .collect();
        assert!(a.iter().zip(&c).all(|(x, y)| x.obstacles != y.obstacles));
        // Different indices, different scenarios.
        assert!(a.windows(2).all(|w| w[0].obstacles != w[1].obstacles));
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        rng_seed: proptest::test_runner::RngSeed::Fixed(2019),
        ..ProptestConfig::default()
    })]
    #[test]
    fn any_seed_and_index_keep_the_protocol(seed in any::<u64>(), index in any::<u64>(), b in 0usize..4) {
        for variant in [Variant::Paper, Variant::Rotated, Variant::Multi] {
            check(&scenario(variant, BASELINES[b], seed, index).unwrap(), variant, BASELINES[b]);
        }
    }
}
