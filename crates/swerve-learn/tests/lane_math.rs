//! The crate's own `exp` and `atan` (lane functions) against the standard library's, and the
//! lanes against the scalar path.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swerve_learn::lane::{F64s, Lane, atan, exp};

/// Distance in units in the last place between two finite (or equal) values; 0 for two NaNs.
fn ulps(a: f64, b: f64) -> u64 {
    if a.is_nan() && b.is_nan() || a == b {
        return 0;
    }
    let ordered = |x: f64| {
        let bits = x.to_bits() as i64;
        if bits < 0 { i64::MIN - bits } else { bits }
    };
    ordered(a).abs_diff(ordered(b))
}

/// The largest ulp distance to `reference` over `xs`, and the worst argument.
fn worst(
    xs: impl Iterator<Item = f64>,
    f: impl Fn(f64) -> f64,
    reference: impl Fn(f64) -> f64,
) -> (u64, f64) {
    xs.map(|x| (ulps(f(x), reference(x)), x))
        .max_by_key(|&(u, _)| u)
        .unwrap()
}

fn uniform(seed: u64, lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(move |_| rng.random_range(lo..hi))
}

/// Values spread over every binade between `2^lo` and `2^hi`, both signs.
fn log_uniform(seed: u64, lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(move |_| {
        let m = rng.random_range(lo..hi).exp2();
        if rng.random_bool(0.5) { m } else { -m }
    })
}

#[test]
fn exp_is_within_one_ulp_of_std() {
    for (seed, lo, hi) in [
        (1, -745.2, 709.8),
        (2, -1.0, 1.0),
        (3, -0.35, 0.35),
        (4, -50.0, 0.0),
        (5, -745.2, -708.0),
        (6, 700.0, 709.8),
    ] {
        let (u, x) = worst(uniform(seed, lo, hi, 400_000), exp::<f64>, f64::exp);
        assert!(
            u <= 1,
            "exp({x:e}): {u} ulp ({:e} vs {:e})",
            exp(x),
            x.exp()
        );
    }
    let (u, x) = worst(log_uniform(7, -1074.0, 9.47, 400_000), exp::<f64>, f64::exp);
    assert!(
        u <= 1,
        "exp({x:e}): {u} ulp ({:e} vs {:e})",
        exp(x),
        x.exp()
    );
}

#[test]
fn exp_edge_cases() {
    let cases = [
        0.0,
        -0.0,
        f64::MIN_POSITIVE,
        -f64::MIN_POSITIVE,
        5e-324,
        1e-300,
        -1e-300,
        1e-17,
        0.5 * std::f64::consts::LN_2,
        -0.5 * std::f64::consts::LN_2,
        1.5 * std::f64::consts::LN_2,
        709.782712893384,
        709.7827128933841,
        710.0,
        -708.3964185322641,
        -708.4,
        -720.0,
        -744.44,
        -745.1332191019411,
        -745.1332191019412,
        -745.2,
        -1e4,
        1e4,
        -1e300,
        1e300,
        f64::MAX,
        f64::MIN,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for x in cases {
        assert!(
            ulps(exp(x), x.exp()) <= 1,
            "exp({x:e}) = {:e}, std {:e}",
            exp(x),
            x.exp()
        );
    }
    assert_eq!(exp(0.0f64), 1.0);
    assert_eq!(exp(-0.0f64), 1.0);
    assert_eq!(exp(f64::NEG_INFINITY), 0.0);
    assert_eq!(exp(-1e4f64), 0.0);
    assert_eq!(exp(f64::INFINITY), f64::INFINITY);
    assert_eq!(exp(1e4f64), f64::INFINITY);
    assert!(exp(f64::NAN).is_nan());
    assert!(exp(-f64::NAN).is_nan());
    // the subnormal range, rounded once
    let mut x = -708.0;
    while x > -745.2 {
        assert!(
            ulps(exp(x), x.exp()) <= 1,
            "exp({x:e}) = {:e}, std {:e}",
            exp(x),
            x.exp()
        );
        x -= 1e-3;
    }
}

#[test]
fn atan_is_within_one_ulp_of_std() {
    for (seed, lo, hi) in [
        (1, -1.0, 1.0),
        (2, 0.0, 0.45),
        (3, 0.4, 2.5),
        (4, -100.0, 100.0),
    ] {
        let (u, x) = worst(uniform(seed, lo, hi, 400_000), atan::<f64>, f64::atan);
        assert!(
            u <= 1,
            "atan({x:e}): {u} ulp ({:e} vs {:e})",
            atan(x),
            x.atan()
        );
    }
    let (u, x) = worst(
        log_uniform(5, -1074.0, 1024.0, 400_000),
        atan::<f64>,
        f64::atan,
    );
    assert!(
        u <= 1,
        "atan({x:e}): {u} ulp ({:e} vs {:e})",
        atan(x),
        x.atan()
    );
    // every break point of the reduction and its neighbours
    for b in [0.4375, 0.6875, 1.1875, 2.4375, 1.0, 0.5, 1.5] {
        let mut x: f64 = b;
        for _ in 0..4 {
            x = f64::from_bits(x.to_bits() - 1);
        }
        for _ in 0..9 {
            for v in [x, -x] {
                assert!(ulps(atan(v), v.atan()) <= 1, "atan({v:e})");
            }
            x = f64::from_bits(x.to_bits() + 1);
        }
    }
}

#[test]
fn atan_edge_cases() {
    for x in [
        0.0,
        -0.0,
        5e-324,
        -5e-324,
        f64::MIN_POSITIVE,
        1e-10,
        2f64.powi(66),
        -2f64.powi(66),
        1e300,
        f64::MAX,
        f64::MIN,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ] {
        assert!(
            ulps(atan(x), x.atan()) <= 1,
            "atan({x:e}) = {:e}, std {:e}",
            atan(x),
            x.atan()
        );
    }
    assert_eq!(atan(0.0f64).to_bits(), 0.0f64.to_bits());
    assert_eq!(atan(-0.0f64).to_bits(), (-0.0f64).to_bits());
    assert_eq!(atan(5e-324f64), 5e-324);
    assert_eq!(atan(f64::INFINITY), std::f64::consts::FRAC_PI_2);
    assert_eq!(atan(f64::NEG_INFINITY), -std::f64::consts::FRAC_PI_2);
    assert_eq!(atan(1.0f64), std::f64::consts::FRAC_PI_4);
    assert!(atan(f64::NAN).is_nan());
}

/// Element `i` of a lane computation is the scalar computation on element `i`'s input.
fn lanes_match_scalar<const N: usize>(f: impl Fn(F64s<N>) -> F64s<N>, g: impl Fn(f64) -> f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let specials = [
        0.0,
        -0.0,
        f64::NAN,
        f64::INFINITY,
        -1e4,
        1e-310,
        -746.0,
        709.9,
    ];
    for round in 0..20_000 {
        let x = F64s::<N>::from_fn(|i| {
            if round % 7 == 0 {
                specials[(round + i) % specials.len()]
            } else {
                rng.random_range(-800.0..800.0) * (rng.random_range(-8.0..0.0f64)).exp2()
            }
        });
        let y = f(x);
        for i in 0..N {
            assert_eq!(
                y.get(i).to_bits(),
                g(x.get(i)).to_bits(),
                "at {:e}",
                x.get(i)
            );
        }
    }
}

#[test]
fn lanes_compute_the_scalar_bits() {
    lanes_match_scalar::<4>(exp, exp);
    lanes_match_scalar::<4>(atan, atan);
    lanes_match_scalar::<8>(exp, exp);
    lanes_match_scalar::<8>(atan, atan);
    let x = F64s::<4>::from_fn(|i| i as f64 - 1.5);
    assert_eq!(x.abs().get(0), 1.5);
    assert_eq!(x.sqrt().get(3), 1.5f64.sqrt());
}
