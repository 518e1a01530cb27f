//! Watching the scene's files: the parent directory of each is watched
//! (editors save by writing a new file and renaming it over the old one,
//! which a watch on the file itself would lose), and events are filtered
//! down to the files of interest.

use notify_debouncer_full::notify::RecursiveMode;
use notify_debouncer_full::{DebounceEventResult, Debouncer, RecommendedCache, new_debouncer};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Events are gathered for this long after the last one before they are reported.
pub const DEBOUNCE: Duration = Duration::from_millis(100);

/// The files watched and the debouncer watching their directories.
pub struct FileWatcher {
    debouncer: Debouncer<notify_debouncer_full::notify::RecommendedWatcher, RecommendedCache>,
    dirs: BTreeSet<PathBuf>,
    files: BTreeSet<PathBuf>,
    /// The same set, read by the event filter on the debouncer's thread.
    shared: Arc<Mutex<BTreeSet<PathBuf>>>,
}

/// A file's absolute path with its directory resolved (the form events carry).
pub fn normalise(p: &Path) -> Option<PathBuf> {
    let name = p.file_name()?;
    Some(crate::files::folder_of(p).canonicalize().ok()?.join(name))
}

impl FileWatcher {
    /// A watcher calling `on_change` with the watched files an event touched
    /// (from the debouncer's thread).
    pub fn new(
        mut on_change: impl FnMut(Result<Vec<PathBuf>, String>) + Send + 'static,
    ) -> Result<FileWatcher, String> {
        // The filter needs the current file set, which changes: share it.
        let shared: Arc<Mutex<BTreeSet<PathBuf>>> = Default::default();
        let filter = shared.clone();
        let debouncer = new_debouncer(DEBOUNCE, None, move |r: DebounceEventResult| match r {
            Ok(events) => {
                let watched = filter.lock().map(|f| f.clone()).unwrap_or_default();
                let mut hit: Vec<PathBuf> = events
                    .iter()
                    .filter(|e| !e.kind.is_access())
                    .flat_map(|e| e.paths.iter())
                    .filter(|p| watched.contains(*p))
                    .cloned()
                    .collect();
                hit.sort();
                hit.dedup();
                if !hit.is_empty() {
                    on_change(Ok(hit));
                }
            }
            Err(errs) => on_change(Err(errs
                .iter()
                .map(|e| e.to_string())
                .collect::<Vec<_>>()
                .join("; "))),
        })
        .map_err(|e| format!("cannot start the file watcher: {e}"))?;
        Ok(FileWatcher {
            debouncer,
            dirs: BTreeSet::new(),
            files: BTreeSet::new(),
            shared,
        })
    }

    /// Watches exactly `paths` whose directory exists (a file that does not
    /// exist yet is watched for its creation; directories are skipped).
    /// Returns the files now watched.
    pub fn set_files<'a>(
        &mut self,
        paths: impl IntoIterator<Item = &'a Path>,
    ) -> Result<&BTreeSet<PathBuf>, String> {
        let files: BTreeSet<PathBuf> = paths
            .into_iter()
            .filter(|p| !p.is_dir())
            .filter_map(normalise)
            .collect();
        let dirs: BTreeSet<PathBuf> = files
            .iter()
            .filter_map(|f| f.parent().map(Path::to_path_buf))
            .collect();
        for d in self.dirs.difference(&dirs) {
            let _ = self.debouncer.unwatch(d);
        }
        for d in dirs.difference(&self.dirs) {
            self.debouncer
                .watch(d, RecursiveMode::NonRecursive)
                .map_err(|e| format!("cannot watch {}: {e}", d.display()))?;
        }
        self.dirs = dirs;
        self.files = files.clone();
        if let Ok(mut f) = self.shared.lock() {
            *f = files;
        }
        Ok(&self.files)
    }
}
