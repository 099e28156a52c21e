//! The end-effector's approximating box of the dilation (Sec. IV-B, Fig. 5) from the hand's
//! collision geometry, instead of a box set by hand: the bounding box, in the TCP frame, of
//! the capsules of the hand's links ([`Robot::hand`]: for the Panda the hand and its fingers).
//!
//! The box is not centred on the TCP (the hand's body lies behind the fingertips), and the
//! dilation's box is centred on the point that follows the path
//! ([`swerve::perception::dilation::EndEffectorBox`] has no offset). So the point the path is
//! planned for is the box's centre, [`HandBox::center`] in the TCP frame, and the inverse
//! kinematics tracks that point ([`crate::ik::IkOptions::tool`]) with the hand's orientation
//! held. For the Panda, the box is 0.10 x 0.25 x 0.138 m and its centre 5.4 cm behind the TCP.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use swerve::perception::dilation::EndEffectorBox;
use swerve::{Error, Result};

use crate::model::Robot;

/// The hand's bounding box in the TCP frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandBox {
    /// The box's centre in the TCP frame (m).
    pub center: Vector3<f64>,
    /// Half the edge lengths along the TCP frame's axes (m).
    pub half_extents: Vector3<f64>,
}

impl HandBox {
    /// The bounding box of the hand's capsules (a capsule's extent along an axis is its
    /// segment's plus its radius).
    pub fn of(robot: &Robot) -> Result<Self> {
        let tcp_in_frame = robot.tcp;
        let to_tcp = tcp_in_frame.inverse();
        let last = robot.dof();
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for &l in &robot.hand {
            let link = &robot.links[l];
            if link.frame != last {
                continue;
            }
            for c in &link.capsules {
                let c = c.transformed(&(to_tcp * link.offset));
                for end in [c.a, c.b] {
                    lo = lo.inf(&end.add_scalar(-c.radius));
                    hi = hi.sup(&end.add_scalar(c.radius));
                }
            }
        }
        if !lo.iter().all(|v| v.is_finite()) {
            return Err(Error::degenerate(
                format!("the hand of `{}`", robot.name),
                format!(
                    "no collision capsule on the link `{}` hangs from, nor below it",
                    robot.tcp_link
                ),
            ));
        }
        Ok(Self {
            center: (lo + hi) / 2.0,
            half_extents: (hi - lo) / 2.0,
        })
    }

    /// The dilation's box with the hand turned by `tcp_rotation` (the world's TCP orientation).
    pub fn end_effector_box(&self, tcp_rotation: &UnitQuaternion<f64>) -> EndEffectorBox {
        EndEffectorBox {
            half_extents: self.half_extents,
            rotation: tcp_rotation.to_rotation_matrix().into_inner(),
        }
    }

    /// The half-extents of the world-aligned box that holds the hand's box turned by
    /// `tcp_rotation` (equal to the hand's own when the TCP's axes are the world's, up to
    /// order and sign).
    pub fn world_half_extents(&self, tcp_rotation: &UnitQuaternion<f64>) -> Vector3<f64> {
        let r: Matrix3<f64> = tcp_rotation.to_rotation_matrix().into_inner();
        r.abs() * self.half_extents
    }
}
