//! Speed figures of the geometry code: the ellipsoid fit (eq. 11) to a noisy partial view,
//! the superquadric fit the perception runs on each object, and the exact point-ellipsoid
//! and point-ellipse distances.

use std::hint::black_box;

use nalgebra::{Rotation3, Vector2, Vector3};
use swerve::geometry::ellipse::Ellipse;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::geometry::fit::{FitCost, FitOptions, fit_ellipsoid, fit_superquadric};
use swerve::perception::PerceptionOptions;

use super::Report;

/// The `k`-th term of the additive recurrence `k * alpha mod 1` (a deterministic,
/// well-spread sequence in `[0, 1)`), centred to `[-0.5, 0.5)`.
fn spread(k: usize, alpha: f64) -> f64 {
    (k as f64 * alpha).fract() - 0.5
}

/// 5,000 points of the side of the ellipsoid (semi-axes 0.12 / 0.08 / 0.05 m) that
/// faces a camera on +z, as a depth camera sees it, with uniform noise of 2 mm standard
/// deviation on each coordinate: a Fibonacci lattice over the sphere mapped onto the
/// ellipsoid, keeping the points whose normal faces the camera.
fn partial_view(ellipsoid: &Ellipsoid) -> Vec<Vector3<f64>> {
    let golden = (5f64.sqrt() - 1.0) / 2.0;
    let noise = 0.002 * 12f64.sqrt();
    let lattice = 10_200;
    (0..lattice)
        .filter_map(|k| {
            let z = 1.0 - (2.0 * k as f64 + 1.0) / lattice as f64;
            let r = (1.0 - z * z).sqrt();
            let phi = std::f64::consts::TAU * golden * k as f64;
            let local =
                Vector3::new(r * phi.cos(), r * phi.sin(), z).component_mul(&ellipsoid.semi_axes);
            let normal = ellipsoid.rotation
                * local.component_div(&ellipsoid.semi_axes.component_mul(&ellipsoid.semi_axes));
            (normal.z > 0.0).then(|| {
                let jitter = Vector3::new(
                    spread(k, 0.754_877_666),
                    spread(k, 0.569_840_291),
                    spread(k, 0.412_299_23),
                ) * noise;
                ellipsoid.center + ellipsoid.rotation * local + jitter
            })
        })
        .take(5000)
        .collect()
}

/// Measures and prints this area's figures.
pub fn run(report: &mut Report) -> crate::CliResult {
    let ellipsoid = Ellipsoid::new(
        Vector3::new(0.5, 0.1, 0.3),
        Vector3::new(0.12, 0.08, 0.05),
        *Rotation3::from_euler_angles(0.4, 0.3, -0.8).matrix(),
    )?;
    if report.wants("fit_ellipsoid_5k") {
        let points = partial_view(&ellipsoid);
        if points.len() != 5000 {
            return Err(format!("the partial view has {} points, not 5000", points.len()).into());
        }
        let options = FitOptions::default();
        // Fail loudly rather than time a failing fit.
        fit_ellipsoid(&points, &options)?;
        report.time("fit_ellipsoid_5k", "ms", 5, 11, || {
            fit_ellipsoid(black_box(&points), &options).map(|fit| fit.residual)
        });
    }
    if report.wants("fit_superquadric_150") {
        // What the perception fits per object: 150 points, its superquadric options.
        let all = partial_view(&ellipsoid);
        let points: Vec<Vector3<f64>> = all
            .iter()
            .step_by(all.len() / 150)
            .take(150)
            .copied()
            .collect();
        let options = PerceptionOptions::default().superquadric.unwrap_or({
            let mut o = FitOptions::default();
            o.cost = FitCost::SolinaBajcsy;
            o.robust = false;
            o.volume_floor = 3e-3;
            o
        });
        fit_superquadric(&points, &options)?;
        report.time("fit_superquadric_150", "ms", 5, 11, || {
            fit_superquadric(black_box(&points), &options).map(|fit| fit.residual)
        });
    }
    // Queries inside, near and far, in a box three times the ellipsoid's size.
    let queries: Vec<Vector3<f64>> = (0..1024)
        .map(|k| {
            ellipsoid.center
                + Vector3::new(
                    spread(k, 0.754_877_666),
                    spread(k, 0.569_840_291),
                    spread(k, 0.412_299_23),
                ) * 0.72
        })
        .collect();
    let mut k = 0;
    report.time("distance_point_ellipsoid", "ns", 100_000, 11, || {
        k = (k + 1) & 1023;
        ellipsoid.signed_distance(black_box(&queries[k]))
    });
    let ellipse = Ellipse::new(Vector2::new(0.5, 0.0), Vector2::new(0.2, 0.08), 0.0)?;
    let planar: Vec<Vector2<f64>> = queries.iter().map(|q| q.xy()).collect();
    report.time("distance_point_ellipse", "ns", 100_000, 11, || {
        k = (k + 1) & 1023;
        ellipse.signed_distance(black_box(&planar[k]))
    });
    Ok(())
}
