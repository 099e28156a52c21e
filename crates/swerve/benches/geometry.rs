//! Criterion benchmarks of the geometry code: exact distances (2-D and 3-D).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Rotation3, Vector2, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swerve::geometry::ellipse::Ellipse;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::geometry::fit::{FitOptions, fit_ellipsoid};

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

/// 5,000 points of one side of an ellipsoid (normals facing +z), 2 mm noise.
fn partial_view_cloud() -> Vec<Vector3<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let axes = Vector3::new(0.12, 0.08, 0.05);
    let rotation = *Rotation3::from_euler_angles(0.4, 0.3, -0.8).matrix();
    let mut points = Vec::with_capacity(5000);
    while points.len() < 5000 {
        let u = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if u.norm() > 1.0 || u.norm() < 1e-3 {
            continue;
        }
        let local = u.normalize().component_mul(&axes);
        let normal = rotation * local.component_div(&axes.component_mul(&axes));
        if normal.z <= 0.0 {
            continue;
        }
        let noise = Vector3::from_fn(|_, _| rng.random_range(-0.0035..0.0035));
        points.push(Vector3::new(0.5, 0.1, 0.3) + rotation * local + noise);
    }
    points
}

fn fits(c: &mut Criterion) {
    let points = partial_view_cloud();
    let options = FitOptions::default();
    c.bench_function("fit_ellipsoid_5k_partial_noisy", |b| {
        b.iter(|| fit_ellipsoid(black_box(&points), &options).unwrap())
    });
}

criterion_group!(benches, distances, fits);
criterion_main!(benches);
