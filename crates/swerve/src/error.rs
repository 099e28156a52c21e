//! The one error type of the runtime library.
//!
//! Every fallible function returns [`Result`]; the message names what was wrong and where, so a
//! user can act on it without reading the source. A message never echoes more than a short
//! excerpt of the input ([`excerpt`]): a 200 kB line or a 200 MB path is cut to its two ends.
//! A caller that handles some failures itself matches on [`Error::kind`] (an [`ErrorKind`]),
//! never on the message.

use std::borrow::Cow;
use std::path::PathBuf;

/// Result alias used throughout the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// What went wrong, with enough context to fix it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A value given by the user is out of its domain (NaN, negative size, wrong length, ...).
    #[error("invalid {}: {}", excerpt(.what, MAX_WHAT), excerpt(.why, MAX_WHY))]
    InvalidInput {
        /// The name of the offending input, e.g. `"clearance"` or `"obstacles[2].semi_axes"`.
        what: String,
        /// Why it was rejected.
        why: String,
    },
    /// The input is valid but geometrically degenerate for the requested operation
    /// (start = goal, an empty or flat cloud, an obstacle enclosing the start, ...).
    #[error("degenerate {}: {}", excerpt(.what, MAX_WHAT), excerpt(.why, MAX_WHY))]
    Degenerate {
        /// What is degenerate.
        what: String,
        /// Why it cannot be handled.
        why: String,
    },
    /// An I/O error, with the path it happened on.
    #[error("{}: {source}", excerpt(&.path.display().to_string(), MAX_WHAT))]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A file (or byte stream) does not follow its format.
    #[error("{format} {}: {}", excerpt(.origin, MAX_WHAT), excerpt(.why, MAX_WHY))]
    Format {
        /// The format, e.g. `"PCD"`, `"PLY"`, `"model file"`, `"scene"`.
        format: &'static str,
        /// Where: a path, a line, a byte offset, a key.
        origin: String,
        /// What was wrong.
        why: String,
    },
    /// An iterative method did not reach its tolerance.
    #[error("{} did not converge: {}", excerpt(.what, MAX_WHAT), excerpt(.why, MAX_WHY))]
    NoConvergence {
        /// The method.
        what: String,
        /// Details (iterations, residual).
        why: String,
    },
    /// An obstacle's unified ellipsoid encloses the start: the end-effector is already in
    /// collision, there is nothing to avoid.
    #[error(
        "degenerate obstacle {obstacle}: its unified ellipsoid encloses the start: the \
         end-effector is already in collision"
    )]
    StartInObstacle {
        /// The obstacle's index in the request.
        obstacle: usize,
    },
    /// An obstacle's unified ellipsoid encloses the goal: no motion can arrive clear of it.
    #[error("degenerate obstacle {obstacle}: its unified ellipsoid encloses the goal")]
    GoalInObstacle {
        /// The obstacle's index in the request.
        obstacle: usize,
    },
    /// Start and goal coincide (closer than [`crate::action::frame::MIN_BASELINE`]): there is
    /// no baseline, hence no local frame and no motion to modulate.
    #[error("degenerate {}: {}", excerpt(.what, MAX_WHAT), excerpt(.why, MAX_WHY))]
    DegenerateBaseline {
        /// Where: `"start-goal baseline"`, `"start and goal"`, a demonstration.
        what: String,
        /// The positions and their distance.
        why: String,
    },
    /// Perception found no object where one was expected (a scene's cloud obstacle).
    #[error("degenerate {}: {}", excerpt(.what, MAX_WHAT), excerpt(.why, MAX_WHY))]
    NoObject {
        /// The input, e.g. `"obstacles[2]"`.
        what: String,
        /// Where perception looked.
        why: String,
    },
}

/// What kind of failure an [`Error`] is, for a caller that handles some itself:
/// `if e.kind() == ErrorKind::StartInObstacle { ... }`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// [`Error::InvalidInput`]: a value out of its domain.
    InvalidInput,
    /// [`Error::Degenerate`]: valid input that is geometrically degenerate for the operation
    /// (other than the kinds below).
    Degenerate,
    /// [`Error::StartInObstacle`].
    StartInObstacle,
    /// [`Error::GoalInObstacle`].
    GoalInObstacle,
    /// [`Error::DegenerateBaseline`]: start = goal.
    DegenerateBaseline,
    /// [`Error::NoObject`]: perception found no object.
    NoObject,
    /// [`Error::Io`].
    Io,
    /// [`Error::Format`]: a file or byte stream that does not follow its format.
    Format,
    /// [`Error::NoConvergence`].
    NoConvergence,
}

impl Error {
    /// What kind of failure this is.
    pub fn kind(&self) -> ErrorKind {
        match self {
            Error::InvalidInput { .. } => ErrorKind::InvalidInput,
            Error::Degenerate { .. } => ErrorKind::Degenerate,
            Error::StartInObstacle { .. } => ErrorKind::StartInObstacle,
            Error::GoalInObstacle { .. } => ErrorKind::GoalInObstacle,
            Error::DegenerateBaseline { .. } => ErrorKind::DegenerateBaseline,
            Error::NoObject { .. } => ErrorKind::NoObject,
            Error::Io { .. } => ErrorKind::Io,
            Error::Format { .. } => ErrorKind::Format,
            Error::NoConvergence { .. } => ErrorKind::NoConvergence,
        }
    }

    /// Shorthand for [`Error::DegenerateBaseline`].
    pub fn degenerate_baseline(what: impl Into<String>, why: impl Into<String>) -> Self {
        Error::DegenerateBaseline {
            what: what.into(),
            why: why.into(),
        }
    }

    /// Shorthand for [`Error::NoObject`].
    pub fn no_object(what: impl Into<String>, why: impl Into<String>) -> Self {
        Error::NoObject {
            what: what.into(),
            why: why.into(),
        }
    }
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

impl Error {
    /// The error with the file it came from in front of what it names (a reader of bytes does
    /// not know the file; its caller adds it). I/O errors already name their path.
    pub fn in_file(self, path: &std::path::Path) -> Self {
        let file = path.display();
        match self {
            Error::InvalidInput { what, why } => Error::InvalidInput {
                what: format!("{file}: {what}"),
                why,
            },
            Error::Degenerate { what, why } => Error::Degenerate {
                what: format!("{file}: {what}"),
                why,
            },
            Error::Format {
                format,
                origin,
                why,
            } => Error::Format {
                format,
                origin: format!("{file} ({origin})"),
                why,
            },
            Error::NoConvergence { what, why } => Error::NoConvergence {
                what: format!("{file}: {what}"),
                why,
            },
            Error::DegenerateBaseline { what, why } => Error::DegenerateBaseline {
                what: format!("{file}: {what}"),
                why,
            },
            Error::NoObject { what, why } => Error::NoObject {
                what: format!("{file}: {what}"),
                why,
            },
            other => other,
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

/// The longest name of an input (a key, a path, an origin) a message shows whole.
const MAX_WHAT: usize = 200;

/// The longest explanation a message shows whole.
const MAX_WHY: usize = 400;

/// `text` if it has at most `max` characters, else its first and last `max / 2` characters
/// around a note of how much was left out: what error messages show of an input.
pub fn excerpt(text: &str, max: usize) -> Cow<'_, str> {
    if text.chars().count() <= max {
        return Cow::Borrowed(text);
    }
    let half = max / 2;
    let head_end = text.char_indices().nth(half).map_or(text.len(), |(i, _)| i);
    let tail_start = text
        .char_indices()
        .rev()
        .nth(half.saturating_sub(1))
        .map_or(0, |(i, _)| i)
        .max(head_end);
    Cow::Owned(format!(
        "{} [... {} bytes left out ...] {}",
        &text[..head_end],
        tail_start - head_end,
        &text[tail_start..]
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn excerpts_keep_both_ends_and_say_what_was_cut() {
        assert_eq!(excerpt("short", 10), "short");
        let long = format!("head{}tail", "x".repeat(1000));
        let e = excerpt(&long, 20);
        assert!(
            e.starts_with("headxxxxxx") && e.ends_with("xxxxxxtail"),
            "{e}"
        );
        assert!(e.contains("988 bytes left out"), "{e}");
        let accents = "é".repeat(50);
        assert!(excerpt(&accents, 10).contains("80 bytes left out"));
        let err = Error::format("scene", "x.json", format!("line `{}`", "y".repeat(200_000)));
        assert!(err.to_string().len() < 600, "{}", err.to_string().len());
        let err = Error::io("p".repeat(1 << 20), std::io::Error::other("no"));
        assert!(err.to_string().len() < 400);
    }
}
