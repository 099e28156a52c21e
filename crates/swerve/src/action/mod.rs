//! Action level (Sec. II-A, III): Dynamic Movement Primitives, their local frame, the coupling
//! terms for dead-zone-free and guided obstacle avoidance, and the step-wise controller.
//!
//! - [`frame`]: the local frame of a start and a goal (Sec. II-A).
//! - [`demonstration`]: demonstrated motions and their CSV files.
//! - [`braking`]: a demonstration's end re-timed to come to rest.
//! - [`forcing`]: the RBF forcing term (eqs 3-4) and its locally weighted regression.
//! - [`dmp`]: the DMP (eqs 1-5), its one integration step and whole rollouts.
//! - [`coupling`]: the coupling terms (eqs 6-9) and their composition (Sec. III-C).
//! - [`time_scaling`]: `tau` from the detour length (Sec. IV-E).
//! - [`trajectory`]: rolled-out trajectories and their CSV files.
//! - [`controller`]: the DMP stepped one control tick at a time.

pub mod braking;
pub mod controller;
pub mod coupling;
pub mod demonstration;
pub mod dmp;
pub mod forcing;
pub mod frame;
pub mod time_scaling;
pub mod trajectory;
