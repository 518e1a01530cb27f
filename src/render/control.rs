//! What a caller hands a render besides the scene and its settings: a flag
//! that stops it and a sink for progress. Neither changes a result: the
//! work is the same chunks in the same order whether anyone watches.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Where a render reports how far it has got (the CLI draws progress bars
/// from it). Stages follow one another; `advance` is called from worker
/// threads, so implementations count atomically.
pub trait Progress: Send + Sync {
    /// A stage begins: `what` (e.g. "pass 1", "camera aerial"), with
    /// `total` units of work (photons, rows), 0 when it has no count.
    fn begin(&self, what: &str, total: u64);
    /// `n` more units of the current stage are done.
    fn advance(&self, n: u64);
    /// The current stage is over.
    fn end(&self);
}

/// A progress sink in [`crate::render::RenderOptions`] (shared, so options
/// stay cheap to clone).
#[derive(Clone)]
pub struct ProgressSink(pub Arc<dyn Progress>);

impl std::fmt::Debug for ProgressSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ProgressSink")
    }
}

/// The stop flag and progress sink, borrowed for the length of a render.
#[derive(Clone, Copy, Default)]
pub struct Control<'a> {
    pub cancel: Option<&'a AtomicBool>,
    pub progress: Option<&'a dyn Progress>,
}

impl Control<'_> {
    /// Whether the caller asked the render to stop.
    pub fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }

    /// See [`Progress::begin`].
    pub fn begin(&self, what: &str, total: u64) {
        if let Some(p) = self.progress {
            p.begin(what, total);
        }
    }

    /// See [`Progress::advance`].
    pub fn advance(&self, n: u64) {
        if let Some(p) = self.progress {
            p.advance(n);
        }
    }

    /// See [`Progress::end`].
    pub fn end(&self) {
        if let Some(p) = self.progress {
            p.end();
        }
    }

    /// Runs `f` as the stage `what` of `total` units.
    pub fn stage<T>(&self, what: &str, total: u64, f: impl FnOnce() -> T) -> T {
        self.begin(what, total);
        let r = f();
        self.end();
        r
    }
}
