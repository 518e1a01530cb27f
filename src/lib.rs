//! Shoal: spectral photon-map simulation of light in coastal waters.
//!
//! The embedding API: compile a scene from text with a host-supplied file
//! resolver and parameter overrides, get the scene graph and structured
//! diagnostics back.
// `!(x >= 0.0)` is used on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Per-band loops index several parallel arrays (values, widths, errors): an
// index loop reads clearer than zipped iterators there.
#![allow(clippy::needless_range_loop)]

pub mod assets;
pub mod bench;
pub mod experiment;
pub mod files;
pub mod hash;
pub mod lang;
pub mod lsp;
pub mod optics;
pub mod output;
pub mod render;
pub mod scene;
pub mod watch;

use lang::diagnostics::Diagnostic;
pub use lang::eval::{ConfinedResolver, FileResolver, FsResolver, NoFiles};
use lang::span::SourceMap;
use std::path::{Path, PathBuf};

/// The result of compiling a scene.
pub struct Compiled {
    /// The scene graph, when there were no errors.
    pub scene: Option<scene::ir::Scene>,
    /// Errors and warnings, in the order found.
    pub diagnostics: Vec<Diagnostic>,
    /// The source texts the diagnostics point into.
    pub sources: SourceMap,
    /// Every file read (main file and imports): (name, text), for hashes and watching.
    pub files: Vec<(String, String)>,
}

impl Compiled {
    /// True when compilation reported an error.
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
    /// All diagnostics rendered as plain text.
    pub fn render_diagnostics(&self) -> String {
        lang::diagnostics::render_plain(&self.diagnostics, &self.sources)
    }
}

/// Compiles scene text. `name` labels diagnostics; `dir` is where relative
/// imports are looked up (through `resolver`); `overrides` are `(param, expression)`.
pub fn compile_source(
    name: &str,
    text: &str,
    dir: Option<PathBuf>,
    resolver: &dyn FileResolver,
    overrides: &[(String, String)],
) -> Compiled {
    let mut ev = lang::eval::Evaluator::new(resolver);
    ev.set_overrides(overrides);
    let scene = match ev.load_main(name, text, dir) {
        Some(main) => {
            ev.check_override_names(main);
            let s = lang::lower::lower(&mut ev, main);
            ev.blame_overrides(main);
            if ev.diags.has_errors() { None } else { s }
        }
        None => None,
    };
    Compiled {
        scene,
        diagnostics: ev.diags.finish(),
        sources: ev.sources,
        files: ev.files_read,
    }
}

/// Compiles a scene file from disk. The files it names (imports, grids,
/// meshes and their buffers) must lie in the scene's own folder tree.
pub fn compile_file(path: &Path, overrides: &[(String, String)]) -> Compiled {
    compile_file_allowing(path, overrides, &[])
}

/// [`compile_file`], also letting the scene read inside the folders `allow`
/// (the CLI's `--allow-path`).
pub fn compile_file_allowing(
    path: &Path,
    overrides: &[(String, String)],
    allow: &[PathBuf],
) -> Compiled {
    let home = files::folder_of(path);
    let resolver = ConfinedResolver::new(std::iter::once(home).chain(allow.iter().cloned()));
    match files::read_text(path) {
        Ok(text) => compile_source(
            &path.to_string_lossy(),
            &text,
            path.parent().map(Path::to_path_buf),
            &resolver,
            overrides,
        ),
        Err(e) => {
            let mut sources = SourceMap::default();
            let f = sources.add(path.to_string_lossy(), "");
            let d = Diagnostic::error(
                "shoal::io::read",
                format!("cannot read {}: {e}", path.display()),
                lang::span::Span::new(f, 0, 0),
                "this file",
            );
            Compiled {
                scene: None,
                diagnostics: vec![d],
                sources,
                files: Vec::new(),
            }
        }
    }
}
