//! Orthographic projection of an ellipsoid onto a plane: the obstacle's image in the local YZ
//! plane that the cost rings of Sec. IV-D (eq. 12) walk around.

use nalgebra::Matrix3;

use super::ellipse::Ellipse;
use super::ellipsoid::Ellipsoid;
use super::plane::PlaneFrame;
use crate::error::Result;

impl Ellipsoid {
    /// The orthographic projection (along the plane's normal) of the ellipsoid onto `plane`,
    /// as an ellipse in the plane's coordinates. Exact: the ellipsoid is
    /// `{ c + L u : |u| <= 1 }` with `S = L L^T = R diag(lambda^2) R^T`, so its image is
    /// `{ B^T c' + B^T L u }` (`B = [u v]`, `c'` the centre relative to the plane's origin),
    /// the ellipse whose support form is the 2x2 matrix `B^T S B`. Its support in a plane
    /// direction `m` is the ellipsoid's support in direction `B m`, projected.
    pub fn orthographic_projection(&self, plane: &PlaneFrame) -> Result<Ellipse> {
        let b = plane.basis();
        let local = self.rotation.tr_mul(&b); // R^T B, 3x2
        let scaled = Matrix3::from_diagonal(&self.semi_axes) * local; // diag(lambda) R^T B
        Ellipse::from_support_matrix(plane.to_plane(&self.center), &(scaled.transpose() * scaled))
    }
}
