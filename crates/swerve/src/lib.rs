//! # swerve
//!
//! Reactive obstacle avoidance for robots that follow Dynamic Movement Primitives (DMPs), after
//! Pairet et al., "Learning Generalisable Coupling Terms for Obstacle Avoidance via
//! Low-dimensional Geometric Descriptors" (RA-L 2019).
//!
//! The crate mirrors the paper's hierarchy (Fig. 1): data flows one way,
//! [`perception`] -> [`decision`] -> [`action`], with [`geometry`] underneath the first two and
//! [`planner`] joining them for a whole [`scene`]; the [`verdict`] says whether a plan is safe
//! and arrives.
//!
//! This is the runtime library a robot's control loop links: it depends on nalgebra, serde and
//! a k-d tree only, never spawns threads, never panics on user input and never allocates in
//! [`action::controller::Controller::step`].
//!
//! The default feature `io` adds the file formats (point clouds, depth frames,
//! demonstrations, model and trajectory files: `io`, `perception::io`) and the scene file
//! (`scene`); without it (`default-features = false`) the crate is the core alone, with no
//! file access and without toml and png.
//!
//! ## A plan in eight lines
//!
//! [`prelude`] has what a user needs; the README's example (`examples/plan.rs`) plans past
//! one ellipsoid with the shipped model:
//!
//! ```
#![doc = include_str!("../examples/plan.rs")]
//! ```

pub mod action;
pub mod decision;
pub mod error;
pub mod geometry;
#[cfg(feature = "io")]
pub mod io;
pub mod perception;
pub mod planner;
pub mod prelude;
#[cfg(feature = "io")]
pub mod scene;
pub mod verdict;

pub use error::{Error, ErrorKind, Result};
pub use verdict::{Verdict, VerdictOptions};
