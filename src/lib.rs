//! Shoal: spectral photon-map simulation of light in coastal waters.
//!
//! The embedding API, in three steps, each its own call:
//!
//! 1. **compile** scene text ([`compile_source`], with a host-supplied
//!    [`FileResolver`] and parameter overrides) or a file ([`compile_file`])
//!    into a [`Scene`] plus structured [`Diagnostic`]s ([`Compiled`]);
//!    [`Scene::plan`] says which passes a render will run, and why;
//! 2. **render** it in memory ([`render`]), with the call's own
//!    [`RenderOptions`]: photons, seed, quality, `threads` (its own pool;
//!    results are bit-identical at any count), a cancel flag and a
//!    [`Progress`] sink; the [`RenderOutput`] holds radiometer tables
//!    ([`RadiometerResult`]) and camera cubes ([`CameraImage`]); a failure
//!    is a [`RenderError`];
//! 3. **write** the files the CLI writes ([`write_all`]), atomically.
//!
//! ```no_run
//! let c = shoal::compile_file(std::path::Path::new("lang_examples/clear_ocean.shoal"), &[]);
//! let scene = c.scene.as_ref().expect("no errors");
//! let opts = shoal::RenderOptions { photons: Some(100_000), threads: Some(2), ..Default::default() };
//! let out = shoal::render(scene, &opts).unwrap();
//! let ed = &out.radiometers[0].quantities["Ed"]; // [depth][band], W m⁻² nm⁻¹
//! shoal::write_all(scene, &c.files, &out, std::path::Path::new("out/clear")).unwrap();
//! ```
//!
//! `examples/embed.rs` does all three with a scene held in memory. The
//! modules below the surface (the renderer's rooms, the optics library,
//! the language's evaluator) are public for the project's own tests and
//! tools but hidden from these docs: their shape may change.
// `!(x >= 0.0)` is used on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Per-band loops index several parallel arrays (values, widths, errors): an
// index loop reads clearer than zipped iterators there.
#![allow(clippy::needless_range_loop)]

#[doc(hidden)]
pub mod assets;
#[doc(hidden)]
pub mod bench;
#[doc(hidden)]
pub mod experiment;
#[doc(hidden)]
pub mod files;
#[doc(hidden)]
pub mod hash;
#[doc(hidden)]
pub mod lang;
#[doc(hidden)]
pub mod lsp;
#[doc(hidden)]
pub mod optics;
#[doc(hidden)]
pub mod output;
#[doc(hidden)]
pub mod render;
#[doc(hidden)]
pub mod scene;
#[doc(hidden)]
pub mod watch;

pub use lang::diagnostics::{Label, Severity};
pub use render::control::{Progress, ProgressSink};
pub use render::sensors::camera::CameraImage;
pub use render::sensors::radiometer::RadiometerResult;
pub use render::{RenderOptions, RenderOutput};
pub use scene::ir::Scene;
pub use scene::plan::Plan;

/// Why a render returned no results.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RenderError {
    /// The options' cancel flag was set; nothing partial is returned.
    #[error("render cancelled")]
    Cancelled,
    /// The render could not be done (an unreadable mesh, a thread pool that
    /// would not start, …); the message says why.
    #[error("{0}")]
    Failed(String),
}

/// Renders a compiled scene in memory: pass 1 and every sensor, as the
/// scene's plan says.
pub fn render(scene: &Scene, options: &RenderOptions) -> Result<RenderOutput, RenderError> {
    render::render(scene, options).map_err(|e| {
        if e == render::CANCELLED {
            RenderError::Cancelled
        } else {
            RenderError::Failed(e)
        }
    })
}

/// Writes a render's outputs into the folder `out` (what `shoal render`
/// writes: radiometer JSON, CSV and NetCDF, camera EXR, ENVI, NetCDF and
/// PNG, report.json), each file atomically; `files` are the compile's
/// [`Compiled::files`] (hashed into the report's provenance).
pub fn write_all(
    scene: &Scene,
    files: &[(String, String)],
    output: &RenderOutput,
    out: &std::path::Path,
) -> Result<(), String> {
    output::write::write_all(scene, files, output, out, output.wall_s)
}

pub use lang::diagnostics::Diagnostic;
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
