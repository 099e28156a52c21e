//! What a user needs to plan, in one import: `use swerve::prelude::*;`.
//!
//! The framework of Fig. 1 from the outside: a [`Dmp`] learned from a [`Demonstration`] (or
//! a straight line), the [`RegressorChain`] of the decision level
//! ([`RegressorChain::embedded_default`] is the shipped model; `RegressorChain::load`, with
//! the default feature `io`, reads a trained one), the obstacles as [`Ellipsoid`]s with an optional [`TableConstraint`] and
//! [`Workspace`], a [`Planner`] that turns a [`PlanRequest`] into a [`Plan`], the
//! [`Verdict`] on it ([`judge`]), and [`OnlineAvoidance`] for obstacles that appear or move.
//! Errors are [`Error`]s; [`ErrorKind`] is what a caller matches on.

pub use crate::action::demonstration::Demonstration;
pub use crate::action::dmp::{Dmp, DmpParams};
pub use crate::action::trajectory::Trajectory;
pub use crate::decision::Section;
pub use crate::decision::cost_rings::{TableConstraint, Workspace};
pub use crate::decision::regressor_chain::RegressorChain;
pub use crate::error::{Error, ErrorKind, Result};
pub use crate::geometry::ellipsoid::Ellipsoid;
pub use crate::planner::{
    ObstacleDecision, OnlineAvoidance, PathMetrics, Plan, PlanRequest, Planner, PlannerOptions,
};
pub use crate::verdict::{Verdict, VerdictOptions, judge};
