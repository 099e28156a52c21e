//! `swerve rollout`.

use crate::CliResult;

/// Arguments of `swerve rollout`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `swerve rollout`.
pub fn run(_args: Args) -> CliResult {
    Err("`swerve rollout` is not available in this build".into())
}
