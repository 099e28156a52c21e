//! The Franka Emika Panda of `crates/swerve-arm/panda/` (franka_description via
//! example-robot-data, Apache 2.0): its primitive collision URDF and its SRDF, built into the
//! crate so that benches, experiments and the command line need no path.

use crate::model::Robot;

/// The primitive collision model (cylinders and spheres).
pub const URDF: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/panda/urdf/panda_collision.urdf"
));

/// The SRDF (named poses).
pub const SRDF: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/panda/srdf/panda.srdf"
));

/// The TCP link: between the fingertips.
pub const TCP_LINK: &str = "panda_hand_tcp";

/// The Panda with its base at the world's origin, TCP [`TCP_LINK`], named poses read.
pub fn panda() -> swerve::Result<Robot> {
    Robot::from_urdf_str(URDF, "panda_collision.urdf", None, TCP_LINK)?
        .with_srdf_str(SRDF, "panda.srdf")
}
