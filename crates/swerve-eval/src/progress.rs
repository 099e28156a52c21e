//! Progress reporting of the long experiments, kept out of the library's dependencies on a
//! terminal: the command line shows bars, tests pass [`Silent`].

/// Receives the progress of an experiment's stages. Called from worker threads.
pub trait Progress: Sync {
    /// A stage of `total` work units begins.
    fn stage(&self, name: &str, total: u64);
    /// `n` more units of the current stage are done.
    fn advance(&self, n: u64);
    /// The current stage is over.
    fn finish(&self);
}

/// Reports nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {
    fn stage(&self, _name: &str, _total: u64) {}
    fn advance(&self, _n: u64) {}
    fn finish(&self) {}
}
