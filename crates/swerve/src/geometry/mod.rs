//! Geometry (Sec. IV-A, IV-B): ellipsoids and superquadrics with a pose, their fit to point
//! clouds (eq. 11), exact distances, projections and the P-plane section descriptor.

pub mod bounding_box;
mod distance;
pub mod ellipse;
pub mod ellipsoid;
pub mod fit;
pub mod hull;
pub mod plane;
mod projection;
pub mod section;
pub mod superquadric;

use nalgebra::Matrix3;

use crate::error::{Error, Result, ensure_finite};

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
