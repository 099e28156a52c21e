//! Ground truth of the table-top scenes: the exact signed distance from a reference point of
//! the end-effector to a solid dilated by the end-effector's box (their Minkowski sum, the
//! "unified system-obstacle" shape of Sec. IV-B), for axis-aligned boxes and upright
//! cylinders with an axis-aligned end-effector box.
//!
//! - Box (half-extents `h`) (+) box (`e`): the box of half-extents `h + e`; the distance is
//!   the classic box distance `|max(|q| - h', 0)| + min(max_i(|q_i| - h'_i), 0)`.
//! - Upright cylinder (radius `r`, half-height `c`) (+) box (`e`): a prism whose horizontal
//!   section is the disc (+) the rectangle `(e_x, e_y)`, i.e. the rectangle rounded by `r`
//!   (distance: the rectangle's distance minus `r`), of half-height `c + e_z`; the distance
//!   of the extrusion of a 2-D distance `d2` by a slab `dz = |q_z| - (c + e_z)` is
//!   `min(max(d2, dz), 0) + |(max(d2, 0), max(dz, 0))|`.
//!
//! Both are exact, negative inside.

use nalgebra::{Matrix3, Vector2, Vector3};
use swerve::perception::synthetic::Solid;

use crate::error::{Error, Result};

/// A solid dilated by an axis-aligned end-effector box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DilatedSolid {
    /// A box, half-extents already dilated.
    Box {
        /// Centre.
        center: Vector3<f64>,
        /// Half-extents of the dilated box.
        half_extents: Vector3<f64>,
    },
    /// An upright cylinder dilated by a box.
    Cylinder {
        /// Centre.
        center: Vector3<f64>,
        /// Radius of the cylinder.
        radius: f64,
        /// Half-extents of the end-effector's box in the horizontal plane.
        rounded: Vector2<f64>,
        /// Half-height of the dilated prism.
        half_height: f64,
    },
}

/// The signed distance to the box of half-extents `h` centred at the origin.
fn box_distance(q: &Vector3<f64>, h: &Vector3<f64>) -> f64 {
    let d = q.abs() - h;
    d.map(|v| v.max(0.0)).norm() + d.max().min(0.0)
}

/// The signed distance to the rectangle of half-extents `h` centred at the origin.
fn rect_distance(q: &Vector2<f64>, h: &Vector2<f64>) -> f64 {
    let d = q.abs() - h;
    d.map(|v| v.max(0.0)).norm() + d.max().min(0.0)
}

impl DilatedSolid {
    /// `solid` dilated by the box of half-extents `ee` (world axes). Errors for a rotated
    /// solid, an ellipsoid (no closed form), or a negative or non-finite `ee`.
    pub fn new(solid: Solid, ee: Vector3<f64>) -> Result<Self> {
        if !ee.iter().all(|v| v.is_finite() && *v >= 0.0) {
            return Err(Error::Experiment(format!(
                "end-effector half-extents must be finite and >= 0, got {ee:?}"
            )));
        }
        let aligned = |r: &Matrix3<f64>| (r - Matrix3::identity()).abs().max() < 1e-12;
        match solid {
            Solid::Cuboid {
                center,
                half_extents,
                rotation,
            } if aligned(&rotation) => Ok(Self::Box {
                center,
                half_extents: half_extents + ee,
            }),
            Solid::Cylinder {
                center,
                radius,
                half_height,
                rotation,
            } if aligned(&rotation) => Ok(Self::Cylinder {
                center,
                radius,
                rounded: Vector2::new(ee.x, ee.y),
                half_height: half_height + ee.z,
            }),
            _ => Err(Error::Experiment(
                "ground truth is exact only for axis-aligned boxes and upright cylinders".into(),
            )),
        }
    }

    /// The exact signed distance of `p` to the dilated solid (negative inside).
    pub fn signed_distance(&self, p: &Vector3<f64>) -> f64 {
        match *self {
            Self::Box {
                center,
                half_extents,
            } => box_distance(&(p - center), &half_extents),
            Self::Cylinder {
                center,
                radius,
                rounded,
                half_height,
            } => {
                let q = p - center;
                let d2 = rect_distance(&Vector2::new(q.x, q.y), &rounded) - radius;
                let dz = q.z.abs() - half_height;
                d2.max(dz).min(0.0) + Vector2::new(d2.max(0.0), dz.max(0.0)).norm()
            }
        }
    }
}
