//! Errors of the offline evaluation.

/// What went wrong in an experiment, a report or a figure.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// From the runtime library.
    #[error(transparent)]
    Swerve(#[from] swerve::Error),
    /// Writing a report or a figure.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// Drawing a figure.
    #[error("figure {path}: {why}")]
    Plot {
        /// The file.
        path: String,
        /// The cause.
        why: String,
    },
    /// An experiment could not run.
    #[error("{0}")]
    Experiment(String),
}

/// Result alias of the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
