//! The one error type of the runtime library.
//!
//! Every fallible function returns [`Result`]; the message names what was wrong and where, so a
//! user can act on it without reading the source.

use std::path::PathBuf;

/// Result alias used throughout the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// What went wrong, with enough context to fix it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A value given by the user is out of its domain (NaN, negative size, wrong length, ...).
    #[error("invalid {what}: {why}")]
    InvalidInput {
        /// The name of the offending input, e.g. `"clearance"` or `"obstacles[2].semi_axes"`.
        what: String,
        /// Why it was rejected.
        why: String,
    },
    /// The input is valid but geometrically degenerate for the requested operation
    /// (start = goal, an empty or flat cloud, an obstacle enclosing the start, ...).
    #[error("degenerate {what}: {why}")]
    Degenerate {
        /// What is degenerate.
        what: String,
        /// Why it cannot be handled.
        why: String,
    },
    /// An I/O error, with the path it happened on.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A file (or byte stream) does not follow its format.
    #[error("{format} {origin}: {why}")]
    Format {
        /// The format, e.g. `"PCD"`, `"PLY"`, `"model file"`, `"scene"`.
        format: &'static str,
        /// Where: a path, a line, a byte offset, a key.
        origin: String,
        /// What was wrong.
        why: String,
    },
    /// An iterative method did not reach its tolerance.
    #[error("{what} did not converge: {why}")]
    NoConvergence {
        /// The method.
        what: String,
        /// Details (iterations, residual).
        why: String,
    },
}

impl Error {
    /// Shorthand for [`Error::InvalidInput`].
    pub fn invalid(what: impl Into<String>, why: impl Into<String>) -> Self {
        Error::InvalidInput {
            what: what.into(),
            why: why.into(),
        }
    }

    /// Shorthand for [`Error::Degenerate`].
    pub fn degenerate(what: impl Into<String>, why: impl Into<String>) -> Self {
        Error::Degenerate {
            what: what.into(),
            why: why.into(),
        }
    }

    /// Shorthand for [`Error::Format`].
    pub fn format(format: &'static str, origin: impl Into<String>, why: impl Into<String>) -> Self {
        Error::Format {
            format,
            origin: origin.into(),
            why: why.into(),
        }
    }

    /// Shorthand for [`Error::Io`].
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

/// Checks that every component of a slice is finite, naming the input if not.
pub fn ensure_finite(what: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::invalid(
            what,
            format!("component {i} is {} (must be finite)", values[i]),
        )),
    }
}
