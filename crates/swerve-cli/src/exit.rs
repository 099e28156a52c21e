//! How the `swerve` binary ends: its exit statuses, and a closed standard output.
//!
//! | status | meaning |
//! |---|---|
//! | 0 | success; for `swerve plan`, every plan is safe and arrives (or `--allow-unsafe`) |
//! | 1 | an error: bad input, a file that cannot be read or written, a plan that cannot be made |
//! | 2 | a usage error (unknown flag, bad value), from the argument parser |
//! | 3 | `swerve plan`: a plan was made, but it collides, goes below the table, leaves the workspace, falls below the requested clearance or does not arrive (the reasons are on standard error and in `--json`) |
//!
//! A reader that closes the pipe early (`swerve plan --json | head -c 10`) ends the run
//! quietly with status 0, as ripgrep does: what it did not read was not wanted.

use std::io::Write;

use crate::CliResult;

/// The status of a plan that was made but fails its verdict.
pub const PLAN_FAILED: i32 = 3;

/// An error that ends the run with a given status.
#[derive(Debug)]
pub struct ExitStatus {
    /// The process's exit status.
    pub code: i32,
    /// What to print after `error: `.
    pub message: String,
}

impl std::fmt::Display for ExitStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for ExitStatus {}

/// Writes `text` to standard output at once (one scene's report is never split by another's).
/// A closed pipe comes back as an error that [`is_broken_pipe`] recognises.
pub fn emit(text: &str) -> CliResult {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()?;
    Ok(())
}

/// Writes the formatted `args` and a newline to standard output at once; what
/// [`outln!`](crate::outln) expands to. A closed pipe comes back as an error that
/// [`is_broken_pipe`] recognises, where `println!` would panic.
pub fn emit_line(args: std::fmt::Arguments<'_>) -> CliResult {
    let mut out = std::io::stdout().lock();
    out.write_fmt(args)?;
    out.write_all(b"\n")?;
    out.flush()?;
    Ok(())
}

/// `println!` that returns an error instead of panicking when standard output is closed:
/// `outln!("{x}")?` ([`emit_line`]).
#[macro_export]
macro_rules! outln {
    () => {
        $crate::exit::emit("\n")
    };
    ($($arg:tt)*) => {
        $crate::exit::emit_line(format_args!($($arg)*))
    };
}

/// Whether `e` (or what caused it) is a write to a closed pipe.
pub fn is_broken_pipe(e: &(dyn std::error::Error + 'static)) -> bool {
    let mut cause = Some(e);
    while let Some(c) = cause {
        if c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
        {
            return true;
        }
        cause = c.source();
    }
    false
}

/// The status a failed run ends with.
pub fn status_of(e: &(dyn std::error::Error + 'static)) -> i32 {
    e.downcast_ref::<ExitStatus>().map_or(1, |s| s.code)
}
