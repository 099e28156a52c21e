//! Speed figures of the perception code.

use super::Report;

/// Measures and prints this area's figures.
pub fn run(_report: &mut Report) -> crate::CliResult {
    Ok(())
}
