//! The start of the shape fits and their checks of the cloud (Sec. IV-B, which does not say
//! how eq. 11's minimisation starts): the PCA pose and extents, from which the ellipsoid fit
//! starts and which every fit's checks share, and the ellipsoid circumscribing the
//! principal-axes bounding box, a safe stand-in when a fit is ill-conditioned. The
//! superquadric fit starts from an oriented box instead (see [`super::fit_superquadric`]).

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use super::MIN_POINTS;
use crate::error::{Error, Result, ensure_finite};
use crate::geometry::ellipsoid::Ellipsoid;

/// Checks the cloud and returns the PCA initial pose and extents: centroid, covariance
/// eigenvectors (a proper rotation), semi-axes `sqrt(3 sigma_i^2)` (exact for points spread
/// uniformly over an ellipsoid's surface) floored at 1 % of the largest.
pub(super) fn pca_initialisation(
    points: &[Vector3<f64>],
) -> Result<(Vector3<f64>, Matrix3<f64>, Vector3<f64>)> {
    if points.len() < MIN_POINTS {
        return Err(Error::degenerate(
            "point cloud",
            format!(
                "{} points, a shape fit needs at least {MIN_POINTS}",
                points.len()
            ),
        ));
    }
    if let Some(i) = points.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        ensure_finite(&format!("point {i}"), points[i].as_slice())?;
    }
    let n = points.len() as f64;
    let centroid = points.iter().sum::<Vector3<f64>>() / n;
    let covariance = points
        .iter()
        .map(|p| (p - centroid) * (p - centroid).transpose())
        .sum::<Matrix3<f64>>()
        / n;
    let eigen = SymmetricEigen::new(covariance);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
    let values = order.map(|i| eigen.eigenvalues[i].max(0.0));
    let size = centroid.abs().max() + values[0].sqrt();
    if values[0].sqrt() <= 1e-12 * size {
        return Err(Error::degenerate(
            "point cloud",
            "all points coincide: no shape to fit",
        ));
    }
    if values[1].sqrt() <= 1e-9 * values[0].sqrt() {
        return Err(Error::degenerate(
            "point cloud",
            "the points are collinear: no shape to fit",
        ));
    }
    let mut rotation =
        Matrix3::from_columns(&order.map(|i| eigen.eigenvectors.column(i).into_owned()));
    if rotation.determinant() < 0.0 {
        rotation.set_column(2, &-rotation.column(2));
    }
    let largest = (3.0 * values[0]).sqrt();
    let axes = Vector3::from(values.map(|v| (3.0 * v).sqrt().max(0.01 * largest)));
    Ok((centroid, rotation, axes))
}

/// The ellipsoid circumscribing the principal-axes bounding box of `points`: centred on the
/// box, along the covariance's eigenvectors, with semi-axes `sqrt(3)` times the box's
/// half-extents (so it contains the box's corners, hence every point), each at least a
/// quarter of the largest (a partial view shows little of an object's depth).
///
/// A safe, if loose, stand-in for a fit that a partial view left ill-conditioned (two
/// perpendicular faces of a box are fitted as well by an ellipsoid far bigger than the box).
/// Errors as the fits do for too few, non-finite, coincident or collinear points.
pub fn bounding_ellipsoid(points: &[Vector3<f64>]) -> Result<Ellipsoid> {
    let (centroid, rotation, _) = pca_initialisation(points)?;
    let (lo, hi) = points.iter().fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| {
            let q = rotation.tr_mul(&(p - centroid));
            (lo.inf(&q), hi.sup(&q))
        },
    );
    let half = (hi - lo) / 2.0;
    let floor = 0.25 * half.max();
    let center = centroid + rotation * ((hi + lo) / 2.0);
    Ellipsoid::new(center, half.map(|h| 3f64.sqrt() * h.max(floor)), rotation)
}
