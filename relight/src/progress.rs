//! Progress reporting for long work, without printing: the caller draws the bar.

/// Receives progress of a long operation (lightmap construction).
///
/// The library never prints; a command line implements this trait over an `indicatif` bar, a test ignores it
/// ([`NoProgress`]). Calls come from one thread at a time, in order: `start` once, `advance` any number of
/// times, `finish` once on success.
pub trait Progress: Send {
    /// The work starts; `total` units (covered pixels for lightmap construction) will follow.
    fn start(&mut self, total: u64) {
        let _ = total;
    }

    /// `done` more units are complete (an increment, not a running total).
    fn advance(&mut self, done: u64) {
        let _ = done;
    }

    /// The work completed successfully.
    fn finish(&mut self) {}
}

/// A [`Progress`] that ignores everything.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoProgress;

impl Progress for NoProgress {}

/// A [`Progress`] that counts what it was told (for tests and simple logs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CountingProgress {
    /// The `total` given to `start`.
    pub total: u64,
    /// The sum of all `advance` increments.
    pub done: u64,
    /// How many times `advance` was called.
    pub calls: u64,
    /// Whether `finish` was called.
    pub finished: bool,
}

impl Progress for CountingProgress {
    fn start(&mut self, total: u64) {
        self.total = total;
    }

    fn advance(&mut self, done: u64) {
        self.done += done;
        self.calls += 1;
    }

    fn finish(&mut self) {
        self.finished = true;
    }
}
