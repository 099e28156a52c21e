//! # swerve-arm
//!
//! The arm, not only the hand: a serial robot read from its URDF (the Franka Emika Panda in
//! `crates/swerve-arm/panda/`, packaged with the crate) executes the end-effector paths that `swerve` plans, and
//! its links keep clear of the obstacles. Beyond the paper, whose conclusion names the
//! robot's links as what is left: [`model`] (the robot), [`kinematics`] (forward kinematics,
//! Jacobians), [`ik`] (a per-tick inverse kinematics with null-space avoidance),
//! [`clearance`] (capsule to ellipsoid and to the table), [`follow`] (a whole path), [`hand`]
//! (the end-effector box of the dilation, Sec. IV-B, from the hand's geometry), [`panda`]
//! (the repository's Panda, built in) and [`scene`] (a scene's `robot` key made concrete).
//!
//! No threads, no panics on user input; the control tick ([`ik::Ik::tick`]) never allocates.

#![warn(missing_docs)]

pub mod clearance;
pub mod follow;
pub mod hand;
pub mod ik;
pub mod kinematics;
pub mod model;
pub mod panda;
pub mod scene;

pub use model::{JointVector, MAX_JOINTS, Robot};
