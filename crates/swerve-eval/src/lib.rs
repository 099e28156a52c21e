//! # swerve-eval
//!
//! Offline evaluation: scenario generators, metrics, the paper's experiments (Sec. V), reports
//! and figures.

pub mod crowd;
pub mod demo;
pub mod depth_sequence;
pub mod error;
pub mod experiment;
pub mod plot;
pub mod progress;
pub mod report;
pub mod scenario;
pub mod truth;

pub use error::{Error, Result};
