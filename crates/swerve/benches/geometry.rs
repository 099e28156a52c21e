//! Criterion benchmarks of the geometry code: exact distances (2-D and 3-D).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Rotation3, Vector2, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swerve::geometry::ellipse::Ellipse;
use swerve::geometry::ellipsoid::Ellipsoid;

/// 1,024 queries around a unit-sized shape: inside, near and far.
fn queries<const N: usize>(seed: u64) -> Vec<[f64; N]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..1024)
        .map(|_| std::array::from_fn(|_| rng.random_range(-0.6..0.6)))
        .collect()
}

fn distances(c: &mut Criterion) {
    let ellipse = Ellipse::new(Vector2::new(0.5, 0.0), Vector2::new(0.2, 0.08), 0.0).unwrap();
    let points: Vec<Vector2<f64>> = queries::<2>(1).iter().map(|q| Vector2::from(*q)).collect();
    c.bench_function("ellipse_signed_distance", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) & 1023;
            ellipse.signed_distance(black_box(&points[i]))
        })
    });
    c.bench_function("ellipse_lower_bound_distance", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) & 1023;
            ellipse.lower_bound_distance(black_box(&points[i]))
        })
    });
    let ellipsoid = Ellipsoid::new(
        Vector3::new(0.1, -0.05, 0.2),
        Vector3::new(0.12, 0.08, 0.05),
        *Rotation3::from_euler_angles(0.3, -0.7, 1.1).matrix(),
    )
    .unwrap();
    let points: Vec<Vector3<f64>> = queries::<3>(2).iter().map(|q| Vector3::from(*q)).collect();
    c.bench_function("ellipsoid_signed_distance", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) & 1023;
            ellipsoid.signed_distance(black_box(&points[i]))
        })
    });
}

criterion_group!(benches, distances);
criterion_main!(benches);
