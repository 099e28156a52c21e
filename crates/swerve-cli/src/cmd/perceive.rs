//! `swerve perceive`.

use crate::CliResult;

/// Arguments of `swerve perceive`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `swerve perceive`.
pub fn run(_args: Args) -> CliResult {
    Err("`swerve perceive` is not available in this build".into())
}
