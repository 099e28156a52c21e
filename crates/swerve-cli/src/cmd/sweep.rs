//! `swerve sweep`.

use crate::CliResult;

/// Arguments of `swerve sweep`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `swerve sweep`.
pub fn run(_args: Args) -> CliResult {
    Err("`swerve sweep` is not available in this build".into())
}
