//! The DMP's local frame (Sec. II-A).
//!
//! The unit vectors are defined from the start `s` and the goal `g`:
//! - `x = (g - s) / |g - s|` points from the start towards the goal;
//! - `z = normalise(up - (up . x) x)` with `up` = world `+z`: upwards and orthogonal to `x`;
//! - `y = z x x`, completing a right-handed frame.
//!
//! Degenerate cases, both deterministic:
//! - `|g - s| < 1e-9`: there is no direction to move in, [`LocalFrame::new`] returns
//!   [`Error::DegenerateBaseline`];
//! - a vertical baseline (`|up - (up . x) x| < 1e-9`): "up and orthogonal to x" does not
//!   exist, so world `+y` is used as the reference instead of world `+z`.
//!
//! The frame's origin is the start, so in local coordinates the start is `0` and the goal is
//! `(|g - s|, 0, 0)`.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, ensure_finite};

/// Below this start-goal distance (m) there is no local frame.
pub const MIN_BASELINE: f64 = 1e-9;

/// Below this norm of `up - (up . x) x` the baseline counts as vertical and world `+y` becomes
/// the reference for the local `z` axis.
pub const VERTICAL_TOLERANCE: f64 = 1e-9;

/// A right-handed orthonormal frame attached to a start and a goal (Sec. II-A).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LocalFrame {
    origin: Vector3<f64>,
    rotation: Matrix3<f64>,
}

impl LocalFrame {
    /// The local frame of the baseline `start -> goal`; see the module docs for the axes.
    ///
    /// Errors: a non-finite coordinate ([`Error::InvalidInput`]), `start == goal`
    /// ([`Error::DegenerateBaseline`]).
    pub fn new(start: &Vector3<f64>, goal: &Vector3<f64>) -> Result<Self> {
        ensure_finite("start", start.as_slice())?;
        ensure_finite("goal", goal.as_slice())?;
        let baseline = goal - start;
        let length = baseline.norm();
        if length < MIN_BASELINE {
            return Err(Error::degenerate_baseline(
                "start-goal baseline",
                format!(
                    "start {:?} and goal {:?} are {length:e} m apart (< {MIN_BASELINE:e} m): \
                     no direction to move in",
                    start.as_slice(),
                    goal.as_slice()
                ),
            ));
        }
        let x = baseline / length;
        let orthogonal_part = |reference: Vector3<f64>| reference - x * reference.dot(&x);
        let mut z = orthogonal_part(Vector3::z());
        if z.norm() < VERTICAL_TOLERANCE {
            z = orthogonal_part(Vector3::y());
        }
        let z = z.normalize();
        let y = z.cross(&x);
        Ok(Self {
            origin: *start,
            rotation: Matrix3::from_columns(&[x, y, z]),
        })
    }

    /// The origin (the start) in world coordinates.
    pub fn origin(&self) -> &Vector3<f64> {
        &self.origin
    }

    /// The rotation whose columns are the local `x`, `y`, `z` axes in world coordinates.
    pub fn rotation(&self) -> &Matrix3<f64> {
        &self.rotation
    }

    /// A world point in local coordinates: `R^T (p - origin)`.
    pub fn to_local_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.tr_mul(&(p - self.origin))
    }

    /// A local point in world coordinates: `origin + R p`.
    pub fn to_world_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.origin + self.rotation * p
    }

    /// A world vector (velocity, direction) in local coordinates: `R^T v`.
    pub fn to_local_vector(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.tr_mul(v)
    }

    /// A local vector in world coordinates: `R v`.
    pub fn to_world_vector(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_close(a: &Vector3<f64>, b: &Vector3<f64>) {
        assert!((a - b).norm() < 1e-12, "{a:?} != {b:?}");
    }

    #[test]
    fn horizontal_baseline_along_world_x_gives_the_identity() {
        let f = LocalFrame::new(&Vector3::zeros(), &Vector3::new(2.0, 0.0, 0.0)).unwrap();
        assert!((f.rotation() - Matrix3::identity()).norm() < 1e-15);
    }

    #[test]
    fn sloped_baseline_keeps_z_up_and_orthogonal() {
        let s = Vector3::new(0.3, -0.2, 0.1);
        let g = Vector3::new(1.0, 0.5, 0.9);
        let f = LocalFrame::new(&s, &g).unwrap();
        let r = f.rotation();
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-12);
        assert!((r.determinant() - 1.0).abs() < 1e-12);
        assert_close(&r.column(0).into_owned(), &(g - s).normalize());
        // z has a positive world-up component and no component along x.
        assert!(r[(2, 2)] > 0.0);
        assert_close(&f.to_local_point(&s), &Vector3::zeros());
        assert_close(
            &f.to_local_point(&g),
            &Vector3::new((g - s).norm(), 0.0, 0.0),
        );
    }

    #[test]
    fn round_trips_points_and_vectors() {
        let f =
            LocalFrame::new(&Vector3::new(1.0, 2.0, 3.0), &Vector3::new(-1.0, 0.5, 3.7)).unwrap();
        let p = Vector3::new(0.4, -0.9, 2.2);
        assert_close(&f.to_world_point(&f.to_local_point(&p)), &p);
        assert_close(&f.to_world_vector(&f.to_local_vector(&p)), &p);
        assert_close(
            &(f.to_local_vector(&p).norm() * Vector3::x()),
            &(p.norm() * Vector3::x()),
        );
    }

    #[test]
    fn vertical_baseline_uses_world_y_as_reference() {
        let f = LocalFrame::new(&Vector3::zeros(), &Vector3::new(0.0, 0.0, 1.5)).unwrap();
        let r = f.rotation();
        assert_close(&r.column(0).into_owned(), &Vector3::z());
        assert_close(&r.column(2).into_owned(), &Vector3::y());
        // y = z x x = world y x world z = world x.
        assert_close(&r.column(1).into_owned(), &Vector3::x());
        let down = LocalFrame::new(&Vector3::zeros(), &Vector3::new(0.0, 0.0, -1.0)).unwrap();
        assert_close(&down.rotation().column(1).into_owned(), &-Vector3::x());
        assert!((down.rotation().determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn start_equal_to_goal_is_degenerate() {
        let p = Vector3::new(0.1, 0.2, 0.3);
        let err = LocalFrame::new(&p, &p).unwrap_err();
        assert_eq!(
            err.kind(),
            crate::error::ErrorKind::DegenerateBaseline,
            "{err}"
        );
    }

    #[test]
    fn nan_is_rejected() {
        let err = LocalFrame::new(&Vector3::new(f64::NAN, 0.0, 0.0), &Vector3::x()).unwrap_err();
        assert!(matches!(err, Error::InvalidInput { .. }), "{err}");
        assert!(
            LocalFrame::new(&Vector3::zeros(), &Vector3::new(1.0, f64::INFINITY, 0.0)).is_err()
        );
    }
}
