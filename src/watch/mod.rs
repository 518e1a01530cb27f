//! `shoal watch FILE`: re-compile on save and re-render only what changed.
//!
//! - [`keys`] classifies an edit by hashing the parts of the scene graph:
//!   light inputs (bands, sun, sky, surface, medium, bottom, objects and
//!   their mesh files, render settings, radiometer depths — pass 1 tallies at
//!   them — and the plan's pass flags) against each sensor's definition.
//! - [`session`] keeps the light field (pass 1 + photon map) in memory and
//!   records which sensor outputs on disk are current; it renders in stages,
//!   a fast preview and then each quality preset up to the requested one,
//!   writing the outputs atomically after each.
//! - [`files`] watches the parent directory of the scene and of every file it
//!   imports.
//!
//! The loop runs each render on a worker thread; a save during a render sets
//! its cancel flag, the render stops within a chunk of photons or a camera
//! row, and the new scene is compiled and rendered from what is cached.

pub mod files;
pub mod keys;
pub mod session;

use session::{RenderEnd, Session, WatchOptions};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Why `run` returned with an error: the exit code to use and the message.
#[derive(Debug)]
pub struct WatchError {
    /// 1 user error (the scene does not compile, with `--once`), 2 internal.
    pub code: u8,
    pub message: String,
}

enum Msg {
    Changed(Vec<PathBuf>),
    WatchError(String),
    RenderDone,
}

fn stamp() -> String {
    let s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    format!("{:02}:{:02}:{:02}", s / 3600 % 24, s / 60 % 60, s % 60)
}

/// The files to watch: the last good compile's (imports included), the
/// latest compile's (which may have failed before reading them all), the
/// scene file itself and the files of objects' meshes (with their buffers).
fn watch_set(
    main: &Path,
    latest: &crate::Compiled,
    last_good: &[(String, String)],
    meshes: &[String],
) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = vec![main.to_path_buf()];
    v.extend(latest.files.iter().map(|(n, _)| PathBuf::from(n)));
    v.extend(last_good.iter().map(|(n, _)| PathBuf::from(n)));
    v.extend(meshes.iter().map(PathBuf::from));
    v
}

/// A compiled scene waiting to be rendered, with its plan (computed once
/// per compile: the keys, the classification and every stage read it).
pub(super) struct Next {
    pub(super) scene: crate::scene::ir::Scene,
    pub(super) plan: crate::scene::plan::Plan,
    pub(super) files: Vec<(String, String)>,
    pub(super) keys: keys::SceneKeys,
    pub(super) t_save: Instant,
}

/// The loop's state between events.
struct Loop<'a> {
    file: &'a Path,
    overrides: &'a [(String, String)],
    allow: Vec<PathBuf>,
    out: PathBuf,
    watcher: Option<files::FileWatcher>,
    last_good: Vec<(String, String)>,
    announced: bool,
}

impl Loop<'_> {
    /// Compiles the scene, prints its diagnostics, updates the watched files;
    /// the scene when it compiled.
    fn compile(&mut self, t_save: Instant) -> Option<Next> {
        let c = crate::compile_file_allowing(self.file, self.overrides, &self.allow);
        let diags = crate::lang::diagnostics::render_terminal(&c.diagnostics, &c.sources);
        if !diags.is_empty() {
            eprint!("{diags}");
        }
        // The mesh files and their external buffers.
        let meshes: Vec<String> = c
            .scene
            .as_ref()
            .map(|s| {
                s.objects
                    .iter()
                    .flat_map(|o| {
                        std::iter::once(o.mesh.clone()).chain(
                            o.bytes
                                .paths()
                                .skip(1)
                                .map(|p| p.to_string_lossy().into_owned()),
                        )
                    })
                    .collect()
            })
            .unwrap_or_default();
        if let Some(w) = &mut self.watcher {
            let set = watch_set(self.file, &c, &self.last_good, &meshes);
            match w.set_files(set.iter().map(PathBuf::as_path)) {
                Ok(f) if !self.announced => {
                    self.announced = true;
                    eprintln!("[{}] watching {} file(s)", stamp(), f.len());
                }
                Ok(_) => {}
                Err(e) => eprintln!("warning: {e}"),
            }
        }
        match c.scene {
            None => {
                eprintln!(
                    "[{}] {} does not compile: keeping the last good outputs in {}",
                    stamp(),
                    self.file.display(),
                    self.out.display()
                );
                None
            }
            Some(scene) => {
                self.last_good = c.files.clone();
                let plan = scene.plan();
                Some(Next {
                    keys: keys::keys(&scene, &plan),
                    plan,
                    scene,
                    files: c.files,
                    t_save,
                })
            }
        }
    }
}

/// Runs `shoal watch`: renders `file` into `opts.out`, then (unless `once`)
/// waits for saves and re-renders until `stop` is set (by Ctrl-C).
///
/// A save is compiled at once, while any render goes on: a scene that does
/// not compile, or that changes nothing the renderer reads, leaves the
/// render running; otherwise the render is cancelled and the new scene
/// rendered from what is cached.
pub fn run(
    file: &Path,
    overrides: &[(String, String)],
    opts: WatchOptions,
    once: bool,
    stop: Arc<AtomicBool>,
) -> Result<(), WatchError> {
    let internal = |message: String| WatchError { code: 2, message };
    let (tx, rx) = mpsc::channel::<Msg>();
    let watcher = if once {
        None
    } else {
        let tx = tx.clone();
        Some(
            files::FileWatcher::new(move |r| {
                let _ = tx.send(match r {
                    Ok(p) => Msg::Changed(p),
                    Err(e) => Msg::WatchError(e),
                });
            })
            .map_err(internal)?,
        )
    };
    let mut lp = Loop {
        file,
        overrides,
        allow: opts.allow.clone(),
        out: opts.out.clone(),
        watcher,
        last_good: Vec::new(),
        announced: false,
    };
    let mut session = Some(Session::new(opts.clone()));
    type Job = std::thread::JoinHandle<(Session, RenderEnd)>;
    // The render in progress, its cancel flag and the keys of its scene.
    let mut job: Option<(Job, Arc<AtomicBool>, keys::SceneKeys)> = None;
    let mut pending = lp.compile(Instant::now());
    if pending.is_none() {
        if once {
            return Err(WatchError {
                code: 1,
                message: "the scene does not compile".into(),
            });
        }
        eprintln!("[{}] watching for changes (Ctrl-C to stop)", stamp());
    }
    let mut failed_once: Option<WatchError> = None;
    loop {
        if job.is_none()
            && let Some(next) = pending.take()
        {
            let mut s = session.take().expect("session is home when no job runs");
            eprintln!("[{}] {}", stamp(), s.classify(&next.keys));
            let cancel = Arc::new(AtomicBool::new(false));
            let flag = cancel.clone();
            let tx = tx.clone();
            let keys = next.keys.clone();
            let handle = std::thread::Builder::new()
                .name("shoal-render".into())
                .spawn(move || {
                    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        s.render(&next, flag)
                    }));
                    let end = r.unwrap_or_else(|_| {
                        RenderEnd::Failed("internal error: the render panicked".into())
                    });
                    let _ = tx.send(Msg::RenderDone);
                    (s, end)
                })
                .map_err(|e| internal(format!("cannot start the render thread: {e}")))?;
            job = Some((handle, cancel, keys));
        }
        if once && job.is_none() {
            return failed_once.map_or(Ok(()), Err);
        }
        match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(Msg::Changed(paths)) => {
                let t_save = Instant::now();
                let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
                eprintln!("[{}] saved: {}", stamp(), names.join(", "));
                match lp.compile(t_save) {
                    None => {
                        if job.is_some() {
                            eprintln!("[{}] the render of the last good scene goes on", stamp());
                        } else {
                            eprintln!("[{}] watching for changes (Ctrl-C to stop)", stamp());
                        }
                    }
                    Some(next) => match &job {
                        Some((_, _, k)) if *k == next.keys => {
                            eprintln!(
                                "[{}] nothing the renderer reads changed: the render goes on",
                                stamp()
                            );
                            pending = None;
                        }
                        Some((_, cancel, _)) => {
                            cancel.store(true, Ordering::Relaxed);
                            pending = Some(next);
                        }
                        None => pending = Some(next),
                    },
                }
            }
            Ok(Msg::WatchError(e)) => eprintln!("warning: file watcher: {e}"),
            Ok(Msg::RenderDone) => {
                if let Some((h, _, _)) = job.take() {
                    let (s, end) = h
                        .join()
                        .map_err(|_| internal("the render thread panicked".into()))?;
                    session = Some(s);
                    let idle = pending.is_none() && !once;
                    match end {
                        RenderEnd::Finished => eprintln!("[{}] up to date", stamp()),
                        RenderEnd::Cancelled => eprintln!(
                            "[{}] render cancelled (the stage in progress wrote nothing)",
                            stamp()
                        ),
                        RenderEnd::Failed(e) => {
                            eprintln!("[{}] error: {e} (the last good outputs are kept)", stamp());
                            if once {
                                failed_once = Some(internal(e));
                            }
                        }
                    }
                    if idle {
                        eprintln!("[{}] watching for changes (Ctrl-C to stop)", stamp());
                    }
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(internal("event channel closed".into()));
            }
        }
        if stop.load(Ordering::Relaxed) {
            if let Some((h, cancel, _)) = job.take() {
                cancel.store(true, Ordering::Relaxed);
                let _ = h.join();
            }
            eprintln!("[{}] stopped", stamp());
            return Ok(());
        }
    }
}

/// A flag set by Ctrl-C (SIGINT) or SIGTERM, for [`run`]'s `stop`; a second
/// signal while stopping ends the process at once (exit status 1).
pub fn stop_on_signals() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let _ = signal_hook::flag::register_conditional_shutdown(sig, 1, stop.clone());
        let _ = signal_hook::flag::register(sig, stop.clone());
    }
    stop
}
