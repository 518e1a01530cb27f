//! Where a scene's files come from: the host's [`FileResolver`] (the file
//! system, a confined folder tree, memory, or nothing at all).

use std::path::{Path, PathBuf};

/// Where imported files come from. A host can serve files from memory or
/// refuse file access entirely.
pub trait FileResolver {
    /// Returns the text of `path` (already joined to the importing file's directory).
    fn read(&self, path: &Path) -> Result<String, String>;
    /// Returns the bytes of a binary input (a mesh object's glTF/GLB file
    /// and its buffers). Refused unless the host opts in, so a host written
    /// for text imports only does not expose other files by accident.
    fn read_bytes(&self, _path: &Path) -> Result<Vec<u8>, String> {
        Err("this host does not serve binary files (mesh objects)".into())
    }
    /// Names of the files in `dir`, for "did you mean" on a missing file;
    /// empty when the host does not list directories.
    fn list_dir(&self, _dir: &Path) -> Vec<String> {
        Vec::new()
    }
}

/// Reads files from the file system.
pub struct FsResolver;

impl FileResolver for FsResolver {
    fn read(&self, path: &Path) -> Result<String, String> {
        crate::files::read_text(path)
    }
    fn read_bytes(&self, path: &Path) -> Result<Vec<u8>, String> {
        crate::files::read_bytes(path, crate::files::MAX_INPUT_BYTES)
    }
    fn list_dir(&self, dir: &Path) -> Vec<String> {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        std::fs::read_dir(dir)
            .map(|it| {
                it.filter_map(|e| e.ok()?.file_name().into_string().ok())
                    .collect()
            })
            .unwrap_or_default()
    }
}

/// Reads files from the file system, but only inside the given folders
/// (after following `..` and symbolic links): the CLI's resolver, rooted at
/// the scene's own folder plus `--allow-path` folders, and the one a host
/// embedding Shoal should give user-supplied scenes. A scene from elsewhere
/// cannot read `/etc/passwd`, `~/.ssh` or a symlink pointing out.
pub struct ConfinedResolver {
    roots: Vec<PathBuf>,
}

impl ConfinedResolver {
    /// Confines reads to `roots` (folders that do not exist are dropped).
    pub fn new(roots: impl IntoIterator<Item = PathBuf>) -> Self {
        ConfinedResolver {
            roots: roots
                .into_iter()
                .filter_map(|r| std::fs::canonicalize(r).ok())
                .collect(),
        }
    }

    /// The real path of `path`, when it lies inside a root.
    fn check(&self, path: &Path) -> Result<PathBuf, String> {
        let real = std::fs::canonicalize(path).map_err(|e| e.to_string())?;
        if self.roots.iter().any(|r| real.starts_with(r)) {
            return Ok(real);
        }
        let roots: Vec<String> = self.roots.iter().map(|r| r.display().to_string()).collect();
        let wider = real.parent().unwrap_or(&real).display().to_string();
        Err(format!(
            "{} lies outside the folders this scene may read ({}); to allow it, give --allow-path {wider}",
            real.display(),
            roots.join(", ")
        ))
    }
}

impl FileResolver for ConfinedResolver {
    fn read(&self, path: &Path) -> Result<String, String> {
        crate::files::read_text(&self.check(path)?)
    }
    fn read_bytes(&self, path: &Path) -> Result<Vec<u8>, String> {
        crate::files::read_bytes(&self.check(path)?, crate::files::MAX_INPUT_BYTES)
    }
    fn list_dir(&self, dir: &Path) -> Vec<String> {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        match self.check(dir) {
            Ok(real) => FsResolver.list_dir(&real),
            Err(_) => Vec::new(),
        }
    }
}

/// A resolver that refuses every file: for hosts that allow no file access.
pub struct NoFiles;

impl FileResolver for NoFiles {
    fn read(&self, _path: &Path) -> Result<String, String> {
        Err("this host does not allow file imports".into())
    }
    fn read_bytes(&self, _path: &Path) -> Result<Vec<u8>, String> {
        Err("this host does not allow file access".into())
    }
}
