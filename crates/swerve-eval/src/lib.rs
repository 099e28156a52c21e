//! # swerve-eval
//!
//! Offline evaluation: scenario generators, metrics, the paper's experiments (Sec. V), reports
//! and figures.

pub mod plot;
