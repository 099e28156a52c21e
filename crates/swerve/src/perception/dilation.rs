//! Dilation (Sec. IV-B, Fig. 5): the Minkowski sum of an obstacle's points with the
//! end-effector's approximating box, `P (+) B = { p + b : p in P, b in B }`, as a point set
//! whose fitted ellipsoid is the unified system-obstacle descriptor.
//!
//! Construction: the points of `P (+) B` on its outer boundary. For a convex `P` the boundary
//! point with outward normal `n` is `p(n) + b(n)`, the sum of the two support points, and the
//! support point `b(n)` of a box is the corner whose signs are those of `n` in the box's
//! frame. Each point `p` of the object is taken as the support point of its outward direction
//! `n ~ p - c` from the object's centroid `c` (exact for a sphere, the right corner near a
//! box's edges and vertices), and translated by the corner `b(n)`; along an axis the
//! direction is nearly tangent to (`|n_k| < 0.25 |n|`), both corners are taken, so the faces
//! of the sum are covered rather than split. The copies are de-duplicated on a voxel grid
//! (one centroid per voxel). The result is a surface, as the ellipsoid fit of eq. (11)
//! expects, not the filled sum.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, ensure_finite};
use crate::geometry::ensure_rotation;
use crate::perception::voxel::VoxelGrid;

/// The end-effector's approximating box: half-extents along its axes, and the axes (columns
/// of `rotation`) in the cloud's frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EndEffectorBox {
    /// Half-extents (m), each >= 0 (0 along an axis: no dilation along it).
    pub half_extents: Vector3<f64>,
    /// Columns are the box's axes in the cloud's frame (a proper rotation).
    pub rotation: Matrix3<f64>,
}

impl EndEffectorBox {
    /// A box aligned with the cloud's axes.
    pub fn axis_aligned(half_extents: Vector3<f64>) -> Self {
        Self {
            half_extents,
            rotation: Matrix3::identity(),
        }
    }

    /// Checks finite, non-negative half-extents and a proper rotation (to 1e-6).
    pub fn validate(&self) -> Result<()> {
        ensure_finite(
            "end-effector box half-extents",
            self.half_extents.as_slice(),
        )?;
        if self.half_extents.iter().any(|&h| h < 0.0) {
            return Err(Error::invalid(
                "end-effector box half-extents",
                format!("must be >= 0, got {:?}", self.half_extents.as_slice()),
            ));
        }
        ensure_rotation("end-effector box rotation", &self.rotation)?;
        Ok(())
    }

    /// The 8 corners relative to the box centre, in the cloud's frame.
    pub fn corners(&self) -> [Vector3<f64>; 8] {
        std::array::from_fn(|k| {
            let sign = |bit: usize| if k >> bit & 1 == 0 { -1.0 } else { 1.0 };
            self.rotation
                * Vector3::new(
                    sign(0) * self.half_extents.x,
                    sign(1) * self.half_extents.y,
                    sign(2) * self.half_extents.z,
                )
        })
    }

    /// The same box expressed in another frame whose rotation from this one is `r`.
    pub fn rotated(&self, r: &Matrix3<f64>) -> Self {
        Self {
            half_extents: self.half_extents,
            rotation: r * self.rotation,
        }
    }
}

/// Below this ratio of `|n_k| / |n|`, both corners along box axis `k` are taken.
const TANGENT_RATIO: f64 = 0.25;

/// The outer boundary of the dilated point set `P (+) B` of `points` (finite) by `ee`,
/// de-duplicated on voxels of side `voxel_size` (see the module documentation).
pub fn dilate(
    points: &[Vector3<f64>],
    ee: &EndEffectorBox,
    voxel_size: f64,
) -> Result<Vec<Vector3<f64>>> {
    ee.validate()?;
    if points.iter().any(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(Error::invalid(
            "dilated points",
            "contain non-finite coordinates",
        ));
    }
    if points.is_empty() {
        return Ok(Vec::new());
    }
    let centroid = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let mut copies = Vec::with_capacity(points.len() * 2);
    for p in points {
        let n = ee.rotation.tr_mul(&(p - centroid));
        let tangent = TANGENT_RATIO * n.norm();
        // Per axis: the corner signs to take (one, or both when the axis is tangent).
        let signs: [&[f64]; 3] = std::array::from_fn(|k| {
            if n[k].abs() <= tangent {
                &[-1.0, 1.0][..]
            } else if n[k] > 0.0 {
                &[1.0][..]
            } else {
                &[-1.0][..]
            }
        });
        for &sx in signs[0] {
            for &sy in signs[1] {
                for &sz in signs[2] {
                    let corner = Vector3::new(sx, sy, sz).component_mul(&ee.half_extents);
                    copies.push(p + ee.rotation * corner);
                }
            }
        }
    }
    Ok(VoxelGrid::new(&copies, voxel_size)?.centroids)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sphere_grows_by_the_box_support() {
        // Points on a sphere of radius 0.1: the dilated surface point in direction n lies at
        // 0.1 n + b(n), so its distance from the centre along n is 0.1 + h_B(n).
        let mut pts = Vec::new();
        for i in 0..40 {
            for j in 0..20 {
                let (t, f) = (
                    i as f64 / 40.0 * std::f64::consts::TAU,
                    (j as f64 + 0.5) / 20.0 * std::f64::consts::PI,
                );
                pts.push(Vector3::new(f.sin() * t.cos(), f.sin() * t.sin(), f.cos()) * 0.1);
            }
        }
        let ee = EndEffectorBox::axis_aligned(Vector3::new(0.02, 0.03, 0.04));
        let d = dilate(&pts, &ee, 0.001).unwrap();
        let (lo, hi) = d.iter().fold(
            (
                Vector3::repeat(f64::INFINITY),
                Vector3::repeat(f64::NEG_INFINITY),
            ),
            |(lo, hi), p| (lo.inf(p), hi.sup(p)),
        );
        // The extents grow by the half-extents (the sphere's samples reach 0.1 within 1.3 %).
        for k in 0..3 {
            let h = ee.half_extents[k];
            assert!((hi[k] - (0.1 + h)).abs() < 2e-3, "axis {k}: {}", hi[k]);
            assert!((lo[k] + (0.1 + h)).abs() < 2e-3, "axis {k}: {}", lo[k]);
        }
        // Every dilated point is outside the sphere and inside the sum's bounding box.
        for p in &d {
            assert!(p.norm() > 0.1);
            assert!(
                p.abs()
                    .iter()
                    .zip(ee.half_extents.iter())
                    .all(|(c, h)| *c <= 0.1 + h + 1e-9)
            );
        }
    }

    #[test]
    fn dilated_extent_grows_by_the_box() {
        // A 10 x 10 grid of points 1 cm apart on z = 0, dilated by a (2, 3, 4) cm box.
        let pts: Vec<_> = (0..100)
            .map(|k| Vector3::new((k % 10) as f64 * 0.01, (k / 10) as f64 * 0.01, 0.0))
            .collect();
        let ee = EndEffectorBox::axis_aligned(Vector3::new(0.02, 0.03, 0.04));
        let d = dilate(&pts, &ee, 0.002).unwrap();
        let (lo, hi) = d.iter().fold(
            (
                Vector3::repeat(f64::INFINITY),
                Vector3::repeat(f64::NEG_INFINITY),
            ),
            |(lo, hi), p| (lo.inf(p), hi.sup(p)),
        );
        // Voxel centroids of exact copies sit on the copies themselves.
        assert!(
            (lo - Vector3::new(-0.02, -0.03, -0.04)).norm() < 1e-12,
            "{lo:?}"
        );
        assert!(
            (hi - Vector3::new(0.11, 0.12, 0.04)).norm() < 1e-12,
            "{hi:?}"
        );
        // Overlapping copies are merged: fewer than 8 x 100 points remain.
        assert!(d.len() < 800 && d.len() > 100, "{}", d.len());

        // A rotated box: 90 degrees about z swaps the x and y half-extents.
        let r = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let turned = EndEffectorBox { rotation: r, ..ee };
        let d = dilate(&pts[..1], &turned, 0.001).unwrap();
        let max_x = d.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max);
        assert!((max_x - 0.03).abs() < 1e-12);

        let zero = EndEffectorBox::axis_aligned(Vector3::zeros());
        assert_eq!(dilate(&pts, &zero, 0.001).unwrap().len(), 100);
        let negative = EndEffectorBox::axis_aligned(Vector3::new(-0.1, 0.0, 0.0));
        assert!(dilate(&pts, &negative, 0.001).is_err());
        assert!(dilate(&[Vector3::repeat(f64::NAN)], &zero, 0.001).is_err());
    }
}
