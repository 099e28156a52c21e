//! Geometry (Sec. IV-A, IV-B): ellipsoids and superquadrics with a pose, their fit to point
//! clouds (eq. 11), exact distances, projections and the P-plane section descriptor.

pub mod bounding_box;
mod distance;
pub mod ellipse;
pub mod ellipsoid;
pub mod fit;
pub mod hull;
pub mod moving;
pub mod plane;
mod projection;
pub mod section;
pub mod superquadric;

use nalgebra::{Matrix3, Vector3};

use crate::error::{Error, Result, ensure_finite};

/// A right-handed orthonormal frame whose third axis is `z` normalised (the first two span
/// the plane across it, the first from the world's x, or y when `z` is nearly along x);
/// `None` for a zero or non-finite `z`.
pub fn frame_around(z: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let z = z
        .try_normalize(1e-12)
        .filter(|z| z.iter().all(|v| v.is_finite()))?;
    let seed = if z.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let x = (seed - z * z.dot(&seed)).normalize();
    Some(Matrix3::from_columns(&[x, z.cross(&x), z]))
}

/// The `i`-th of `n` points of the Fibonacci lattice on the unit sphere: evenly spread, in
/// bands of equal area from `z = 1` to `z = -1`.
pub fn fibonacci_direction(i: usize, n: usize) -> Vector3<f64> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = golden * i as f64;
    Vector3::new(r * phi.cos(), r * phi.sin(), z)
}

/// The length of the polyline through `path` (0 for fewer than two points).
pub fn polyline_length(path: &[Vector3<f64>]) -> f64 {
    path.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// The length of the polyline through `path` up to each of its points (0 at the first).
pub fn arc_lengths(path: &[Vector3<f64>]) -> Vec<f64> {
    let mut arc = Vec::with_capacity(path.len());
    let mut length = 0.0;
    for (n, p) in path.iter().enumerate() {
        if n > 0 {
            length += (p - path[n - 1]).norm();
        }
        arc.push(length);
    }
    arc
}

/// The distance from `p` to the segment from `a` to `b` (to `a` if they coincide).
#[inline]
pub fn distance_to_segment(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let d = b - a;
    let t = ((p - a).dot(&d) / d.norm_squared().max(1e-300)).clamp(0.0, 1.0);
    (a + d * t - p).norm()
}

/// The distance from `p` to the polyline through `path` (infinite for fewer than two points).
pub fn distance_to_polyline(p: &Vector3<f64>, path: &[Vector3<f64>]) -> f64 {
    path.windows(2)
        .map(|w| distance_to_segment(p, &w[0], &w[1]))
        .fold(f64::INFINITY, f64::min)
}

/// Checks that `r` is a proper rotation: finite, orthonormal columns (to 1e-6) and
/// determinant +1. `what` names the input in the error.
pub fn ensure_rotation(what: &str, r: &Matrix3<f64>) -> Result<()> {
    ensure_finite(what, r.as_slice())?;
    if (r.transpose() * r - Matrix3::identity()).abs().max() > 1e-6 || r.determinant() < 0.0 {
        return Err(Error::invalid(
            what,
            "must be a proper rotation (orthonormal columns, determinant +1)",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Across a segment, past its end, at a repeated point, and with no segment.
    #[test]
    fn length_of_and_distance_to_a_polyline() {
        let path = [
            Vector3::zeros(),
            Vector3::x(),
            Vector3::x(),
            Vector3::new(1.0, 1.0, 0.0),
        ];
        assert!((distance_to_polyline(&Vector3::new(0.5, -0.2, 0.0), &path) - 0.2).abs() < 1e-15);
        assert!((distance_to_polyline(&Vector3::new(-3.0, 4.0, 0.0), &path) - 5.0).abs() < 1e-15);
        assert!((distance_to_polyline(&Vector3::new(1.5, 0.5, 0.0), &path) - 0.5).abs() < 1e-15);
        assert!((polyline_length(&path) - 2.0).abs() < 1e-15);
        assert_eq!(polyline_length(&path[..1]), 0.0);
        assert_eq!(
            distance_to_polyline(&Vector3::zeros(), &path[..1]),
            f64::INFINITY
        );
    }
}
