//! Where a run writes, checked before any work. An output path that is an
//! existing file, or a folder this process cannot write, used to surface as
//! an internal error (exit 2) after the whole render; it is the user's to
//! fix, so it is an exit-1 error before a photon is traced. Nothing is
//! created here: a refused run leaves the disk as it was.

use std::fs::OpenOptions;
use std::path::{Path, PathBuf};

/// `dir` is a folder that can be written into, or can be created as one.
pub fn check_out_dir(dir: &Path) -> Result<(), String> {
    if dir.exists() {
        if !dir.is_dir() {
            return Err(format!("{} exists and is not a folder", dir.display()));
        }
        return probe(dir).map_err(|e| format!("cannot write into {}: {e}", dir.display()));
    }
    let anc = existing_ancestor(dir);
    if !anc.is_dir() {
        return Err(format!(
            "{} cannot be created: {} is not a folder",
            dir.display(),
            anc.display()
        ));
    }
    probe(&anc).map_err(|e| {
        format!(
            "{} cannot be created: cannot write into {}: {e}",
            dir.display(),
            anc.display()
        )
    })
}

/// `file` can be written: it is not a folder, and its folder is writable.
pub fn check_out_file(file: &Path) -> Result<(), String> {
    if file.is_dir() {
        return Err(format!("{} is a folder, not a file", file.display()));
    }
    check_out_dir(&crate::files::folder_of(file))
}

/// The nearest part of `path` that exists (`.` for a relative path none of
/// whose parts do).
fn existing_ancestor(path: &Path) -> PathBuf {
    path.ancestors()
        .skip(1)
        .find(|a| !a.as_os_str().is_empty() && a.exists())
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

/// Creates and removes a uniquely named empty file in `dir`: permissions,
/// read-only mounts and full quotas all show up here, as they would later.
fn probe(dir: &Path) -> std::io::Result<()> {
    let p = dir.join(format!(".shoal-write-check.{}", std::process::id()));
    OpenOptions::new().write(true).create_new(true).open(&p)?;
    std::fs::remove_file(&p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_in_the_way_are_found_and_nothing_is_created() {
        let t = tempfile::tempdir().unwrap();
        let file = t.path().join("report.json");
        std::fs::write(&file, "{}").unwrap();
        assert!(check_out_dir(&file).unwrap_err().contains("not a folder"));
        assert!(
            check_out_dir(&file.join("out"))
                .unwrap_err()
                .contains("is not a folder")
        );
        assert!(
            check_out_file(t.path())
                .unwrap_err()
                .contains("is a folder")
        );
        let fresh = t.path().join("a/b/c");
        check_out_dir(&fresh).unwrap();
        assert!(!t.path().join("a").exists());
        check_out_file(&t.path().join("map.bin")).unwrap();
        assert_eq!(std::fs::read_dir(t.path()).unwrap().count(), 1);
    }
}
