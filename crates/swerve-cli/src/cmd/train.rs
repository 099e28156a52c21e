//! `swerve train`.

use crate::CliResult;

/// Arguments of `swerve train`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `swerve train`.
pub fn run(_args: Args) -> CliResult {
    Err("`swerve train` is not available in this build".into())
}
