//! Reading the files a scene or a command names: regular files only, up to a
//! size limit. A named pipe would block forever, `/dev/zero` would grow
//! without end, a directory is a mistake: each is refused with a plain reason
//! before a byte is read. Every reader of user-named files goes through here.

use std::fs::File;
use std::io::Read;
use std::path::Path;

/// The largest scene input read (a scene file, an import, a bathymetry grid,
/// a mesh and its buffers, a manifest): 1 GiB.
pub const MAX_INPUT_BYTES: u64 = 1 << 30;

/// The folder `path` lies in: its parent, or `.` for a bare file name
/// (whose parent is the empty path, which no file call accepts).
pub fn folder_of(path: &Path) -> std::path::PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    }
}

/// The bytes of the regular file at `path`, at most `limit` of them.
pub fn read_bytes(path: &Path, limit: u64) -> Result<Vec<u8>, String> {
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    check(&meta, limit)?;
    let file = File::open(path).map_err(|e| e.to_string())?;
    // The path may name something else by now: check what was opened, and
    // never read past the limit whatever the size said.
    let meta = file.metadata().map_err(|e| e.to_string())?;
    check(&meta, limit)?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > limit {
        return Err(too_large(limit));
    }
    Ok(bytes)
}

/// The text of the regular file at `path` (UTF-8), at most
/// [`MAX_INPUT_BYTES`].
pub fn read_text(path: &Path) -> Result<String, String> {
    let bytes = read_bytes(path, MAX_INPUT_BYTES)?;
    String::from_utf8(bytes).map_err(|e| {
        format!(
            "not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        )
    })
}

fn check(meta: &std::fs::Metadata, limit: u64) -> Result<(), String> {
    if !meta.is_file() {
        return Err(format!("not a regular file ({})", kind(meta)));
    }
    if meta.len() > limit {
        return Err(too_large(limit));
    }
    Ok(())
}

fn too_large(limit: u64) -> String {
    format!("larger than the {} MiB an input may be", limit >> 20)
}

fn kind(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a named pipe";
        }
        if t.is_char_device() || t.is_block_device() {
            return "a device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "not a plain file"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_directories_and_oversized_files_are_refused() {
        let e = read_bytes(Path::new("/dev/zero"), MAX_INPUT_BYTES).unwrap_err();
        assert!(e.contains("a device"), "{e}");
        let e = read_text(Path::new("/")).unwrap_err();
        assert!(e.contains("a directory"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("big.asc");
        std::fs::write(&p, vec![b'1'; 2000]).unwrap();
        assert!(read_bytes(&p, 1000).unwrap_err().contains("larger than"));
        assert_eq!(read_bytes(&p, 2000).unwrap().len(), 2000);
        std::fs::write(&p, [0xff, 0xfe]).unwrap();
        assert!(read_text(&p).unwrap_err().contains("UTF-8"));
    }
}
