//! One module per subcommand: its clap arguments and its `run`.

pub mod batch;
pub mod common;
pub mod demo;
pub mod joints;
pub mod perceive;
pub mod plan;
pub mod reproduce;
pub mod rollout;
pub mod sweep;
pub mod train;
