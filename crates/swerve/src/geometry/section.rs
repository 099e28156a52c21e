//! The P-plane section descriptor `lambda'` (Sec. IV-A, IV-B; docs/design.md §3): the plane
//! through the obstacle's centre spanned by `o - x` and the heading `xdot` cuts the unified
//! system-obstacle ellipsoid in an ellipse, the 2-D obstacle the regressor chain was trained
//! on (Sec. V-A).

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use super::ellipse::Ellipse;
use super::ellipsoid::Ellipsoid;
use super::plane::PlaneFrame;
use crate::error::{Error, Result, ensure_finite};

/// Headings (m/s) at most this long count as zero: the fallback heading is used.
pub const REST_SPEED: f64 = 1e-9;

/// `o - x` within this angle (rad, as a sine) of the heading counts as parallel to it: the
/// plane is then spanned by the heading and the reference up.
pub const PARALLEL_SINE: f64 = 1e-9;

/// Which vectors span the section plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SectionPlane {
    /// The paper's P-plane: `o - x` and the heading.
    Relative,
    /// `o - x` parallel to the heading (the system heads at the centre, or sits on it): the
    /// heading and the caller's reference up.
    ReferenceUp,
}

/// The section of an ellipsoid by the P-plane, and the descriptor `lambda'` of Sec. IV-B.
///
/// The plane's basis: `u` = the heading direction; `v` = the unit vector in the plane,
/// orthogonal to `u`, pointing from the section centre towards the side of the heading line
/// the system is on (the component of `x - o` orthogonal to the heading). That is the side
/// the avoidance term (eq. 8) turns the system to: it rotates `xdot` away from `o - x`. In
/// the [`SectionPlane::ReferenceUp`] case the system has no side and `v` is the reference
/// up made orthogonal to the heading, which is the deterministic turn of the avoidance term
/// when `xdot` is parallel to `o - x` ("go over"). The system thus lies at `v >= 0` in
/// plane coordinates and passes the obstacle on that side, past [`PPlaneSection::extreme_point`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct PPlaneSection {
    /// The plane, with origin at the ellipsoid's centre, `u` the heading, `v` as above.
    pub frame: PlaneFrame,
    /// The section ellipse in the plane's coordinates (centred at the origin).
    pub ellipse: Ellipse,
    /// `lambda' = (lambda'_1, lambda'_2)`: the section's half-extent along the motion
    /// direction `u` and perpendicular to it (along `v`). For a section aligned with `u` these
    /// are its semi-axes; for a rotated one its bounding half-extents (conservative).
    pub lambda: Vector2<f64>,
    /// The section's point farthest along `v`, in 3-D: the top of the obstacle as the system
    /// passes it, for the time scaling of Sec. IV-E.
    pub extreme_point: Vector3<f64>,
    /// Which vectors span the plane.
    pub plane: SectionPlane,
}

impl PPlaneSection {
    /// The P-plane section of `ellipsoid` for a system at `position` moving with `velocity`.
    ///
    /// `fallback_heading` is used when `|velocity| <= REST_SPEED` (at rest: the planner passes
    /// the direction to the goal); `up` spans the plane with the heading when `o - x` is
    /// parallel to it (to [`PARALLEL_SINE`]) or zero (the planner passes the local frame's
    /// +z). Exact: the ellipsoid's quadric `(p - c)^T M (p - c)` restricted to the plane's
    /// basis `B` is the 2x2 form `B^T M B` of the section; `lambda'_i = sqrt(((B^T M B)^-1)_ii)`.
    ///
    /// Errors: a non-finite input; a zero fallback heading when it is needed; an up parallel
    /// to the heading when it is needed.
    pub fn new(
        ellipsoid: &Ellipsoid,
        position: &Vector3<f64>,
        velocity: &Vector3<f64>,
        fallback_heading: &Vector3<f64>,
        up: &Vector3<f64>,
    ) -> Result<Self> {
        ensure_finite("P-plane position", position.as_slice())?;
        ensure_finite("P-plane velocity", velocity.as_slice())?;
        ensure_finite("P-plane fallback heading", fallback_heading.as_slice())?;
        ensure_finite("P-plane reference up", up.as_slice())?;
        ensure_finite("ellipsoid centre", ellipsoid.center.as_slice())?;
        let heading = if velocity.norm() > REST_SPEED {
            velocity
        } else {
            fallback_heading
        };
        let heading_norm = heading.norm();
        if heading_norm <= 0.0 {
            return Err(Error::degenerate(
                "P-plane heading",
                "the velocity is zero and so is the fallback heading",
            ));
        }
        let u = heading / heading_norm;
        let to_system = position - ellipsoid.center;
        let side = to_system - u * to_system.dot(&u);
        let (v, plane) = if side.norm() > PARALLEL_SINE * to_system.norm() && side.norm() > 0.0 {
            (side.normalize(), SectionPlane::Relative)
        } else {
            let lifted = up - u * up.dot(&u);
            if lifted.norm() <= PARALLEL_SINE * up.norm() || up.norm() == 0.0 {
                return Err(Error::degenerate(
                    "P-plane",
                    "o - x is parallel to the heading and the reference up is parallel to it too",
                ));
            }
            (lifted.normalize(), SectionPlane::ReferenceUp)
        };
        let frame = PlaneFrame {
            origin: ellipsoid.center,
            u,
            v,
        };
        // Restrict the quadric: (B^T R) diag(1 / lambda^2) (R^T B).
        let local = ellipsoid.rotation.tr_mul(&frame.basis());
        let scaled = Matrix3::from_diagonal(&ellipsoid.semi_axes.map(|a| 1.0 / a)) * local;
        let form: Matrix2<f64> = scaled.transpose() * scaled;
        let ellipse = Ellipse::from_shape_matrix(Vector2::zeros(), &form)?;
        let inverse = form.try_inverse().ok_or_else(|| {
            Error::degenerate("P-plane section", "the restricted quadric is singular")
        })?;
        let lambda = Vector2::new(inverse[(0, 0)].sqrt(), inverse[(1, 1)].sqrt());
        // The maximiser of v.y on y^T A y = 1 is A^-1 e_v / sqrt((A^-1)_vv).
        let extreme = inverse.column(1) / lambda.y;
        Ok(Self {
            frame,
            ellipse,
            lambda,
            extreme_point: frame.to_space(&extreme.into_owned()),
            plane,
        })
    }
}
