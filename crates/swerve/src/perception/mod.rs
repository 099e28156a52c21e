//! Perception (Sec. V-D): point clouds from a depth camera, the table plane, object clusters,
//! dilation by the end-effector's geometry and the unified system-obstacle ellipsoids.
//!
//! The pipeline ([`pipeline::perceive`]) is: voxel-grid down-sampling ([`voxel`]) -> RANSAC
//! plane of the table with a least-squares refinement ([`plane`]) -> Euclidean clustering of
//! what lies above it with a k-d tree ([`cluster`]), all in [`segmentation`] -> per cluster: Minkowski-sum dilation
//! with the end-effector's box ([`dilation`], Sec. IV-B, Fig. 5) and the ellipsoid fit
//! (eq. 11, [`crate::geometry::fit`]). Clouds come from files ([`io`]) or from the
//! [`synthetic`] depth camera, which renders partial views with a known ground truth.
//!
//! Online, a [`stream`] of depth frames is perceived frame by frame and its obstacles matched
//! across frames ([`track`]), so each keeps an id and gets a velocity while it moves.

pub mod camera;
pub mod cloud;
pub mod cluster;
pub mod dilation;
#[cfg(feature = "io")]
pub mod io;
pub mod pipeline;
pub mod plane;
pub mod rng;
pub mod segmentation;
#[cfg(feature = "io")]
pub mod stream;
pub mod synthetic;
pub mod track;
pub mod voxel;

pub use camera::PinholeIntrinsics;
pub use cloud::PointCloud;
pub use pipeline::{PerceivedObstacle, Perception, PerceptionOptions, perceive, perceive_points};
pub use plane::TablePlane;
#[cfg(feature = "io")]
pub use stream::{DepthStream, StreamFrame, TrackedObstacle};
pub use track::{Track, TrackUpdate, Tracker, TrackerOptions};
