//! Speed figures of the learn code.

use super::Report;

/// Measures and prints this area's figures.
pub fn run(_report: &mut Report) -> crate::CliResult {
    Ok(())
}
