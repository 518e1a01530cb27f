//! `shoal._native`: the Rust side of the Python package (python/shoal).
//!
//! Why so thin: everything a notebook user touches (numpy arrays, xarray
//! datasets, diagnostics as objects) is built in Python from what this
//! module hands over: JSON text for structured data and little-endian f64
//! bytes for images. The Rust API it calls is the crate's own
//! (`shoal::compile_source`, `shoal::compile_file_allowing`,
//! `shoal::render`), so the package renders exactly what the CLI renders.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use shoal::RenderOptions;
use shoal::render::control::{Progress, ProgressSink};
use shoal::scene::ir;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

/// How often the waiting Python thread looks for Ctrl-C and reports progress.
const POLL: Duration = Duration::from_millis(100);

/// A compiled scene: its scene graph, and the folder its files came from.
#[pyclass(frozen, module = "shoal._native")]
struct Scene {
    ir: ir::Scene,
    files: Vec<(String, String)>,
}

/// The diagnostics of a compile as JSON text (a list of objects; see
/// `shoal::lang::diagnostics::to_json`).
fn diagnostics_json(c: &shoal::Compiled) -> String {
    let v: Vec<serde_json::Value> = c
        .diagnostics
        .iter()
        .map(|d| shoal::lang::diagnostics::to_json(d, &c.sources))
        .collect();
    serde_json::Value::Array(v).to_string()
}

fn finish(c: shoal::Compiled) -> (Option<Scene>, String) {
    let diags = diagnostics_json(&c);
    let scene = c.scene.map(|ir| Scene { ir, files: c.files });
    (scene, diags)
}

/// Compiles scene text. `name` labels diagnostics; imports and data files
/// are read inside `dir` (none when absent); `set` overrides params with
/// Shoal expressions. Returns (scene or None, diagnostics JSON).
#[pyfunction]
#[pyo3(signature = (text, name = "scene.shoal", dir = None, set = Vec::new(), allow = Vec::new()))]
fn compile_text(
    text: &str,
    name: &str,
    dir: Option<PathBuf>,
    set: Vec<(String, String)>,
    allow: Vec<PathBuf>,
) -> (Option<Scene>, String) {
    let c = match &dir {
        Some(d) => {
            let roots = std::iter::once(d.clone()).chain(allow);
            let resolver = shoal::ConfinedResolver::new(roots);
            shoal::compile_source(name, text, Some(d.clone()), &resolver, &set)
        }
        None => shoal::compile_source(name, text, None, &shoal::NoFiles, &set),
    };
    finish(c)
}

/// Compiles a scene file (its imports and data files read inside its
/// folder and `allow`). Returns (scene or None, diagnostics JSON).
#[pyfunction]
#[pyo3(signature = (path, set = Vec::new(), allow = Vec::new()))]
fn compile_path(
    path: PathBuf,
    set: Vec<(String, String)>,
    allow: Vec<PathBuf>,
) -> (Option<Scene>, String) {
    finish(shoal::compile_file_allowing(&path, &set, &allow))
}

/// Progress counted by the render's threads and read by the waiting one.
#[derive(Default)]
struct Counter {
    stage: Mutex<(String, u64)>,
    done: AtomicU64,
}

impl Progress for Counter {
    fn begin(&self, what: &str, total: u64) {
        if let Ok(mut s) = self.stage.lock() {
            *s = (what.to_string(), total);
        }
        self.done.store(0, Ordering::Relaxed);
    }
    fn advance(&self, n: u64) {
        self.done.fetch_add(n, Ordering::Relaxed);
    }
    fn end(&self) {}
}

fn quality(q: Option<&str>) -> PyResult<Option<ir::Quality>> {
    Ok(match q {
        None => None,
        Some("draft") => Some(ir::Quality::Draft),
        Some("standard") => Some(ir::Quality::Standard),
        Some("final") => Some(ir::Quality::Final),
        Some(other) => {
            return Err(PyValueError::new_err(format!(
                "quality must be \"draft\", \"standard\" or \"final\", not {other:?}"
            )));
        }
    })
}

/// What a render hands back: JSON (radiometer results, camera shapes, the
/// run's facts) and each camera's radiance as f64 bytes, [y][x][band].
type Rendered = (String, Vec<(String, Py<PyBytes>)>);

#[pymethods]
impl Scene {
    /// The scene graph as JSON text.
    fn ir_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.ir).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }

    /// The effects plan (which passes run, and why) as JSON text.
    fn plan_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.ir.plan()).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }

    /// The files the compile read: (name, text).
    fn files(&self) -> Vec<(String, String)> {
        self.files.clone()
    }

    /// Renders the scene with the GIL released. `progress(stage, done,
    /// total)` is called from this thread every 0.1 s; Ctrl-C (or an
    /// exception from `progress`) stops the render and is raised here.
    #[pyo3(signature = (quality = None, photons = None, seed = None, threads = None, progress = None))]
    fn render(
        &self,
        py: Python<'_>,
        quality: Option<&str>,
        photons: Option<u64>,
        seed: Option<u64>,
        threads: Option<usize>,
        progress: Option<Py<PyAny>>,
    ) -> PyResult<Rendered> {
        if threads == Some(0) {
            return Err(PyValueError::new_err("threads must be at least 1"));
        }
        let cancel = Arc::new(AtomicBool::new(false));
        let counter = Arc::new(Counter::default());
        let opts = RenderOptions {
            photons,
            seed,
            quality: self::quality(quality)?,
            threads,
            cancel: Some(cancel.clone()),
            progress: Some(ProgressSink(counter.clone())),
            ..Default::default()
        };
        let scene = self.ir.clone();
        let done = Arc::new((Mutex::new(false), Condvar::new()));
        let signal = done.clone();
        let worker = std::thread::spawn(move || {
            let r = shoal::render(&scene, &opts);
            if let Ok(mut d) = signal.0.lock() {
                *d = true;
            }
            signal.1.notify_all();
            r
        });
        loop {
            if py.detach(|| wait_for(&done, POLL)) {
                break;
            }
            let mut failed = py.check_signals().err();
            if failed.is_none()
                && let Some(cb) = &progress
            {
                let (stage, total) = counter.stage.lock().map(|s| s.clone()).unwrap_or_default();
                let n = counter.done.load(Ordering::Relaxed);
                failed = cb.call1(py, (stage, n, total)).err();
            }
            if let Some(e) = failed {
                // Stop the render at its next check (a pass-1 chunk, a
                // camera row, a sensor) and wait for it, without the GIL.
                cancel.store(true, Ordering::Relaxed);
                let _ = py.detach(move || worker.join());
                return Err(e);
            }
        }
        let out = worker
            .join()
            .map_err(|_| PyRuntimeError::new_err("the render failed inside Shoal (a panic)"))?
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        pack(py, &self.ir, &out)
    }
}

/// Whether the render finished, waiting at most `timeout` for it.
fn wait_for(done: &(Mutex<bool>, Condvar), timeout: Duration) -> bool {
    let Ok(guard) = done.0.lock() else {
        return true;
    };
    match done
        .1
        .wait_timeout_while(guard, timeout, |finished| !*finished)
    {
        Ok((g, _)) => *g,
        Err(_) => true,
    }
}

fn pack(
    py: Python<'_>,
    scene: &ir::Scene,
    out: &shoal::render::RenderOutput,
) -> PyResult<Rendered> {
    let cameras: Vec<serde_json::Value> = out
        .cameras
        .iter()
        .map(|(name, img)| {
            serde_json::json!({
                "name": name,
                "width": img.width,
                "height": img.height,
                "bands": img.bands,
            })
        })
        .collect();
    let passes: Vec<serde_json::Value> = out
        .passes
        .iter()
        .map(|p| serde_json::to_value(p).unwrap_or_default())
        .collect();
    let meta = serde_json::json!({
        "wavelengths_nm": scene.bands.center_nm,
        "band_widths_nm": scene.bands.width_nm,
        "radiometers": out.radiometers,
        "cameras": cameras,
        "passes": passes,
        "seed": out.seed,
        "photons": out.photons,
        "photons_stored": out.photons_stored,
        "warnings": out.warnings,
    });
    let arrays = out
        .cameras
        .iter()
        .map(|(name, img)| {
            let bytes: Vec<u8> = img.data.iter().flat_map(|v| v.to_le_bytes()).collect();
            (name.clone(), PyBytes::new(py, &bytes).unbind())
        })
        .collect();
    Ok((meta.to_string(), arrays))
}

/// The version of the Shoal crate this module was built from.
#[pyfunction]
fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scene>()?;
    m.add_function(wrap_pyfunction!(compile_text, m)?)?;
    m.add_function(wrap_pyfunction!(compile_path, m)?)?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    Ok(())
}
