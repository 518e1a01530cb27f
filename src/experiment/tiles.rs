//! Camera tiles (placeholder; filled in below).
use std::path::{Path, PathBuf};

/// Name of the tile description in a tile folder.
pub const TILE_META: &str = "tile.json";

/// True when `dir` holds a camera tile.
pub fn is_tile_dir(dir: &Path) -> bool {
    dir.join(TILE_META).is_file()
}

/// Stitches tiles into whole images in `out`.
pub fn merge_tiles(_dirs: &[PathBuf], _out: &Path) -> Result<String, String> {
    Err("tile merging is not implemented yet".into())
}
