//! The ellipse in a plane: the P-plane section `lambda'` of Sec. IV-B and the obstacles of the
//! 2-D training sweep (Sec. V-A).

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// An ellipse with centre, semi-axes and the angle (rad) of its first axis from the plane's
/// first coordinate axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ellipse {
    /// Centre in the plane's coordinates.
    pub center: Vector2<f64>,
    /// Semi-axis lengths, positive.
    pub semi_axes: Vector2<f64>,
    /// Angle of the first semi-axis, radians, counter-clockwise.
    pub angle: f64,
}
