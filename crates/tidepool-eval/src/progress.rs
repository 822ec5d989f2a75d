//! Progress reporting as an observer: library code announces work, the binary draws bars.

/// Receives progress events from long jobs; must be callable from worker threads.
pub trait Observer: Sync {
    /// A phase named `phase` with `total` units of work begins.
    fn phase(&self, phase: &str, total: usize);
    /// One unit of the current phase is done.
    fn tick(&self);
}

/// An observer that ignores everything (tests, library use).
pub struct Silent;

impl Observer for Silent {
    fn phase(&self, _phase: &str, _total: usize) {}
    fn tick(&self) {}
}
