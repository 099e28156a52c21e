//! One module per subcommand: its clap arguments and its `run`.

pub mod perceive;
pub mod reproduce;
pub mod rollout;
pub mod sweep;
pub mod train;
