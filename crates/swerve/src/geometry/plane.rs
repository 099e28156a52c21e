//! A plane with an orthonormal 2-D basis: where the P-plane section (Sec. IV-B) and the
//! orthographic projections of the cost rings (Sec. IV-D) live.

use nalgebra::{Matrix3x2, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, ensure_finite};

/// The plane `{ origin + s u + t v }` with orthonormal `u`, `v`; plane coordinates `(s, t)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlaneFrame {
    /// The point with plane coordinates `(0, 0)`.
    pub origin: Vector3<f64>,
    /// First basis vector, unit.
    pub u: Vector3<f64>,
    /// Second basis vector, unit and orthogonal to `u`.
    pub v: Vector3<f64>,
}

impl PlaneFrame {
    /// A validated frame: finite, `u` and `v` unit and orthogonal to 1e-9.
    pub fn new(origin: Vector3<f64>, u: Vector3<f64>, v: Vector3<f64>) -> Result<Self> {
        ensure_finite("plane origin", origin.as_slice())?;
        ensure_finite("plane basis u", u.as_slice())?;
        ensure_finite("plane basis v", v.as_slice())?;
        let error = (u.norm() - 1.0)
            .abs()
            .max((v.norm() - 1.0).abs())
            .max(u.dot(&v).abs());
        if error > 1e-9 {
            return Err(Error::invalid(
                "plane basis",
                format!("u and v must be orthonormal (error {error:e})"),
            ));
        }
        Ok(Self { origin, u, v })
    }

    /// The unit normal `u x v`.
    pub fn normal(&self) -> Vector3<f64> {
        self.u.cross(&self.v)
    }

    /// The basis as the columns of a 3x2 matrix `B = [u v]`.
    pub fn basis(&self) -> Matrix3x2<f64> {
        Matrix3x2::from_columns(&[self.u, self.v])
    }

    /// Plane coordinates of the orthographic projection of `p` (along the normal).
    #[inline]
    pub fn to_plane(&self, p: &Vector3<f64>) -> Vector2<f64> {
        let d = p - self.origin;
        Vector2::new(d.dot(&self.u), d.dot(&self.v))
    }

    /// The point of the plane with coordinates `q`.
    #[inline]
    pub fn to_space(&self, q: &Vector2<f64>) -> Vector3<f64> {
        self.origin + self.u * q.x + self.v * q.y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_validation() {
        let f = PlaneFrame::new(Vector3::new(1.0, 2.0, 3.0), Vector3::y(), Vector3::z()).unwrap();
        let q = Vector2::new(0.3, -0.2);
        assert!((f.to_plane(&f.to_space(&q)) - q).norm() < 1e-15);
        assert_eq!(
            f.to_plane(&Vector3::new(7.0, 2.5, 3.0)),
            Vector2::new(0.5, 0.0)
        );
        assert_eq!(f.normal(), Vector3::x());
        assert!(PlaneFrame::new(Vector3::zeros(), Vector3::x(), Vector3::x()).is_err());
        assert!(PlaneFrame::new(Vector3::zeros(), Vector3::x() * 2.0, Vector3::y()).is_err());
        assert!(
            PlaneFrame::new(Vector3::new(f64::NAN, 0.0, 0.0), Vector3::x(), Vector3::y()).is_err()
        );
    }
}
