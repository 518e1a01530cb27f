//! Atomic file replacement.
//!
//! Why: outputs are overwritten on every re-render (`shoal watch`), and a
//! reader (an image viewer, a notebook polling the file) must see either the
//! old complete file or the new complete file, never a torn one; an error
//! while writing must leave the old file untouched. The classic recipe:
//! write a temporary file in the *same directory* (so the rename cannot
//! cross file systems), flush and `fsync` it, `rename` it over the target
//! (atomic on POSIX and, for files, on Windows via `MoveFileEx`), then
//! `fsync` the directory so the rename itself survives a power cut (unix).

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `path` atomically with the bytes `write` produces. If `write` or
/// any step fails, the temporary file is removed and an existing `path` is
/// left as it was.
pub fn write_atomic<F>(path: &Path, write: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    replace_with_temp(path, |_, file| {
        let mut w = BufWriter::new(file);
        write(&mut w)?;
        w.into_inner().map_err(|e| e.into_error())?.sync_all()
    })
}

/// [`write_atomic`] for a writer that wants a path of its own (a library
/// that opens the file itself): `write` fills the temporary file at the path
/// it is given, which then replaces `path`.
pub fn write_atomic_via<F>(path: &Path, write: F) -> io::Result<()>
where
    F: FnOnce(&Path) -> io::Result<()>,
{
    replace_with_temp(path, |tmp, file| {
        drop(file);
        write(tmp)?;
        File::open(tmp)?.sync_all()
    })
}

/// Creates a temporary file beside `path`, lets `fill` write and sync it
/// (given its path and the open file), then renames it over `path`; on any
/// failure the temporary file is removed and `path` is left as it was.
fn replace_with_temp<F>(path: &Path, fill: F) -> io::Result<()>
where
    F: FnOnce(&Path, File) -> io::Result<()>,
{
    let (dir, tmp, file) = temp_beside(path)?;
    let result = (|| {
        fill(&tmp, file)?;
        fs::rename(&tmp, path)?;
        sync_dir(&dir);
        Ok(())
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// [`write_atomic`] for a byte slice already in memory.
pub fn write_atomic_bytes(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// The folder of `path` and a new temporary file in it (see [`create_temp`]).
fn temp_beside(path: &Path) -> io::Result<(PathBuf, PathBuf, File)> {
    let dir = crate::files::folder_of(path);
    let name = path.file_name().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("not a file path: {}", path.display()),
        )
    })?;
    let (tmp, file) = create_temp(&dir, &name.to_string_lossy())?;
    Ok((dir, tmp, file))
}

fn create_temp(dir: &Path, name: &str) -> io::Result<(PathBuf, File)> {
    let pid = std::process::id();
    for _ in 0..100 {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{name}.{pid}.{n}.tmp"));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    Err(io::Error::new(
        io::ErrorKind::AlreadyExists,
        "could not create a unique temporary file",
    ))
}

/// Removes the temporary files in `dir` left by writers that were killed
/// (`.NAME.PID.N.tmp` whose process is gone; where that cannot be told, those
/// older than a day). A live writer's temporaries are left alone.
pub fn clean_stale_temporaries(dir: &Path) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    let me = std::process::id();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = temp_writer(&name) else {
            continue;
        };
        if pid != me && !alive(pid, &e) {
            let _ = fs::remove_file(e.path());
        }
    }
}

/// The writer's process id, when `name` is one of our temporary names.
fn temp_writer(name: &str) -> Option<u32> {
    let inner = name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let mut parts = inner.rsplitn(3, '.');
    parts.next()?.parse::<u64>().ok()?;
    let pid = parts.next()?.parse().ok()?;
    parts.next().filter(|n| !n.is_empty())?;
    Some(pid)
}

fn alive(pid: u32, entry: &fs::DirEntry) -> bool {
    let proc = Path::new("/proc");
    if proc.join("self").exists() {
        return proc.join(pid.to_string()).exists();
    }
    let age = entry
        .metadata()
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok());
    age.is_none_or(|a| a.as_secs() < 24 * 3600)
}

#[cfg(unix)]
fn sync_dir(dir: &Path) {
    // Best effort: some file systems refuse fsync on directories.
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

#[cfg(not(unix))]
fn sync_dir(_dir: &Path) {}

#[cfg(test)]
mod tests {
    use super::*;

    fn leftovers(dir: &Path) -> Vec<String> {
        fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".tmp"))
            .collect()
    }

    #[test]
    fn stale_temporaries_of_dead_writers_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        // No process has pid 4 000 000 000 (above Linux's pid_max).
        let dead = dir.path().join(".view.exr.4000000000.7.tmp");
        let mine = dir
            .path()
            .join(format!(".view.exr.{}.0.tmp", std::process::id()));
        let other = dir.path().join(".notes.tmp");
        for p in [&dead, &mine, &other] {
            fs::write(p, b"x").unwrap();
        }
        clean_stale_temporaries(dir.path());
        assert!(!dead.exists());
        assert!(mine.exists() && other.exists());
        assert_eq!(temp_writer(".a.b.c.12.3.tmp"), Some(12));
        assert_eq!(temp_writer(".12.3.tmp"), None);
    }

    #[test]
    fn writes_and_replaces() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.txt");
        write_atomic_bytes(&p, b"first").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"first");
        write_atomic_bytes(&p, b"second, longer").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"second, longer");
        assert!(leftovers(dir.path()).is_empty());
    }

    #[test]
    fn error_leaves_old_file_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("keep.bin");
        write_atomic_bytes(&p, b"good old content").unwrap();
        let err = write_atomic(&p, |w| {
            w.write_all(b"partial new cont")?;
            Err(io::Error::other("render cancelled"))
        });
        assert!(err.is_err());
        assert_eq!(fs::read(&p).unwrap(), b"good old content");
        assert!(leftovers(dir.path()).is_empty(), "temp file left behind");
    }

    #[test]
    fn missing_directory_is_an_error_not_a_panic() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("no/such/dir/file.txt");
        assert!(write_atomic_bytes(&p, b"x").is_err());
        assert!(write_atomic_bytes(Path::new("/"), b"x").is_err());
    }
}
