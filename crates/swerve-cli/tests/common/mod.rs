//! What the command-line tests share: running the `swerve` binary.

// Each test binary uses a part of it.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::process::{Command, Output};

use serde_json::Value;

/// Runs the `swerve` binary with `args`.
pub fn swerve<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    Command::new(env!("CARGO_BIN_EXE_swerve"))
        .args(args)
        .output()
        .unwrap()
}

/// Runs the `swerve` binary with `args` and parses what it prints as JSON; a run that fails
/// panics with its standard error.
pub fn swerve_json<I, S>(args: I) -> Value
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let output = swerve(args);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).unwrap()
}
