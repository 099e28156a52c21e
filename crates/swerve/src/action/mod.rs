//! Action level (Sec. II-A, III): Dynamic Movement Primitives, their local frame, the coupling
//! terms for dead-zone-free and guided obstacle avoidance, and the step-wise controller.

pub mod controller;
pub mod coupling;
pub mod dmp;
pub mod frame;
pub mod time_scaling;
pub mod trajectory;
