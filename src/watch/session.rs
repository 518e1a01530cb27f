//! A watch session: the cached light field, which sensor outputs on disk are
//! up to date, and the staged (progressive) render of one compiled scene.

use super::keys::{Change, SceneKeys, classify};
use crate::render::integrators::march;
use crate::render::{self, LightField, PassRecord, RenderOptions};
use crate::scene::ir;
use crate::scene::plan::Pass;
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// One stage of the progressive render.
#[derive(Clone, Debug)]
pub struct Stage {
    /// `preview`, `draft`, `standard` or `final`.
    pub name: &'static str,
    pub quality: ir::Quality,
    /// Cameras are rendered at 1/`downscale` of their resolution per axis
    /// (then enlarged by pixel replication to the requested size).
    pub downscale: u32,
    /// Photons shot and stored (None: the quality preset's, or the scene's / `--photons`).
    pub photons: Option<u64>,
    pub stored_photons: Option<u64>,
    pub march: Option<march::MarchSettings>,
    pub lu_marches: Option<usize>,
}

/// Photons shot and stored at most in the preview stage.
pub const PREVIEW_PHOTONS: u64 = 50_000;
/// Camera downscale of the preview stage, per axis.
pub const PREVIEW_DOWNSCALE: u32 = 4;

/// The stages from a fast preview up to `requested`: `preview`, then every
/// quality preset from draft to the requested one. `photons` is the photon
/// count the final render would shoot (`--photons`, the scene's, or None for
/// the preset's); the preview shoots at most [`PREVIEW_PHOTONS`].
pub fn stages(requested: ir::Quality, photons: Option<u64>) -> Vec<Stage> {
    let requested_stored = render::settings::preset(requested).stored_photons;
    let preview_shots = photons.unwrap_or(PREVIEW_PHOTONS).clamp(1, PREVIEW_PHOTONS);
    let mut v = vec![Stage {
        name: "preview",
        quality: ir::Quality::Draft,
        downscale: PREVIEW_DOWNSCALE,
        photons: Some(preview_shots),
        stored_photons: Some(PREVIEW_PHOTONS.min(requested_stored)),
        march: Some(march::MarchSettings {
            k: 30,
            k_camera: 30,
            tau_step: 1.0,
            ..Default::default()
        }),
        lu_marches: Some(16),
    }];
    let all = [
        ("draft", ir::Quality::Draft),
        ("standard", ir::Quality::Standard),
        ("final", ir::Quality::Final),
    ];
    for (name, q) in all {
        v.push(Stage {
            name,
            quality: q,
            downscale: 1,
            photons,
            stored_photons: None,
            march: None,
            lu_marches: None,
        });
        if q == requested {
            break;
        }
    }
    v
}

/// Settings of a watch session.
#[derive(Clone, Debug)]
pub struct WatchOptions {
    /// Output directory.
    pub out: PathBuf,
    /// `--allow-path` folders the scene may read besides its own tree.
    pub allow: Vec<PathBuf>,
    /// Overrides `--photons`, `--seed`, `--quality` (the requested, last stage).
    pub photons: Option<u64>,
    pub seed: Option<u64>,
    pub quality: Option<ir::Quality>,
}

/// The light field kept in memory.
struct Cached {
    light_key: String,
    maps_key: String,
    stage: usize,
    /// The stage the photon map was built at (earlier than `stage`'s pass
    /// 1 when it was kept through a re-tally).
    maps_stage: usize,
    lf: Arc<LightField>,
}

/// What the outputs on disk of one sensor were rendered from.
#[derive(Clone, PartialEq)]
struct Done {
    sensor_key: String,
    light_key: String,
    stage: usize,
}

/// How a staged render ended.
#[derive(Debug)]
pub enum RenderEnd {
    /// Every stage finished (or nothing needed rendering).
    Finished,
    /// The cancel flag was set: the stage in progress wrote nothing.
    Cancelled,
    /// The render failed (the message); earlier stages' outputs stay.
    Failed(String),
}

/// One finished stage, for the log and the tests.
#[derive(Clone, Debug)]
pub struct StageSummary {
    pub stage: &'static str,
    /// Whether pass 1 and the photon map came from memory.
    pub light_reused: bool,
    /// Whether pass 1 ran but the photon map came from memory (only what
    /// pass 1 tallies changed).
    pub maps_reused: bool,
    pub sensors_rendered: Vec<String>,
    /// Seconds: pass 1 (tallies), photon pass + map build, sensing, writing.
    pub times: BTreeMap<String, f64>,
    /// Seconds from the save that triggered the render to this stage's outputs on disk.
    pub since_save_s: f64,
}

/// A watch session.
pub struct Session {
    pub opts: WatchOptions,
    cache: Option<Cached>,
    done: BTreeMap<String, Done>,
    last_keys: Option<SceneKeys>,
    /// Renders started (written into report.json as `watch.generation`).
    pub generation: u64,
    /// Called after every finished stage.
    pub on_stage: Box<dyn FnMut(&StageSummary) + Send>,
}

impl Session {
    /// A session writing into `opts.out`, logging stages to stderr.
    pub fn new(opts: WatchOptions) -> Session {
        Session {
            opts,
            cache: None,
            done: BTreeMap::new(),
            last_keys: None,
            generation: 0,
            on_stage: Box::new(|s| eprintln!("{}", format_stage(s))),
        }
    }

    /// The classification of a scene's keys against the last scene rendered.
    pub fn classify(&self, keys: &SceneKeys) -> Change {
        classify(self.last_keys.as_ref(), keys)
    }

    /// Renders the scene progressively, re-using what the last render left:
    /// the light field (when no light input changed) and every sensor output
    /// already on disk for the same sensor and light field. `next.t_save` is
    /// when the triggering save was seen. Outputs are written after each stage.
    pub(super) fn render(&mut self, next: &super::Next, cancel: Arc<AtomicBool>) -> RenderEnd {
        let (scene, k) = (&next.scene, &next.keys);
        self.last_keys = Some(k.clone());
        self.generation += 1;
        // Forget sensors that are gone.
        self.done.retain(|n, _| k.sensors.contains_key(n));
        let requested = requested_settings(scene, &self.opts);
        let stages = stages(requested.quality, requested.photons);
        let last = stages.len() - 1;
        for (si, st) in stages.iter().enumerate() {
            let cached_stage = self
                .cache
                .as_ref()
                .filter(|c| c.light_key == k.light)
                .map(|c| c.stage);
            // A middle stage adds nothing when a better light field is already in memory.
            if si > 0 && si < last && cached_stage.is_some_and(|c| c > si) {
                continue;
            }
            let wanted: BTreeSet<String> = scene
                .sensors
                .iter()
                .map(|s| s.name().to_string())
                .filter(|n| {
                    !self.done.get(n).is_some_and(|d| {
                        d.sensor_key == k.sensors[n]
                            && d.light_key == *sensor_light(scene, k, n)
                            && d.stage >= si
                    })
                })
                .collect();
            if wanted.is_empty() {
                continue;
            }
            match self.stage(next, si, st, &wanted, &cancel) {
                Ok(summary) => (self.on_stage)(&summary),
                Err(e) if e == render::CANCELLED => return RenderEnd::Cancelled,
                Err(e) => return RenderEnd::Failed(e),
            }
        }
        RenderEnd::Finished
    }

    fn stage(
        &mut self,
        next: &super::Next,
        si: usize,
        st: &Stage,
        wanted: &BTreeSet<String>,
        cancel: &Arc<AtomicBool>,
    ) -> Result<StageSummary, String> {
        let super::Next {
            scene,
            plan,
            files,
            keys: k,
            t_save,
        } = next;
        let t0 = Instant::now();
        let opts = RenderOptions {
            photons: st.photons.or(self.opts.photons),
            seed: self.opts.seed,
            quality: Some(st.quality),
            // The preview's own march keeps the scene's camera cone.
            march: st.march.map(|m| m.for_scene(scene)),
            stored_photons: st.stored_photons,
            lu_marches: st.lu_marches,
            cancel: Some(cancel.clone()),
            ..RenderOptions::default()
        };
        let mut times = BTreeMap::new();
        let reuse = self
            .cache
            .as_ref()
            .filter(|c| c.light_key == k.light && c.stage >= si)
            .map(|c| c.lf.clone());
        let light_reused = reuse.is_some();
        // Only what pass 1 tallies changed (a radiometer moved, or its
        // depths or view): pass 1 runs, the photon map is kept.
        let maps_from = self
            .cache
            .as_ref()
            .filter(|c| c.maps_key == k.maps && c.maps_stage >= si)
            .map(|c| (c.lf.clone(), c.maps_stage));
        let lf = match reuse {
            Some(lf) => lf,
            None => {
                let lf = Arc::new(render::trace_light_reusing(
                    scene,
                    plan,
                    &opts,
                    maps_from.as_ref().map(|m| &*m.0),
                )?);
                let maps_stage = match &maps_from {
                    Some((_, st)) if lf.maps_reused => *st,
                    _ => si,
                };
                for (n, t) in &lf.times {
                    times.insert(n.to_string(), *t);
                }
                // Kept as soon as it exists: a cancelled sensing still leaves it.
                self.cache = Some(Cached {
                    light_key: k.light.clone(),
                    maps_key: k.maps.clone(),
                    stage: si,
                    maps_stage,
                    lf: lf.clone(),
                });
                lf
            }
        };
        // The preview renders cameras small.
        let mut small;
        let sensed_scene = if st.downscale > 1 {
            small = scene.clone();
            for s in &mut small.sensors {
                if let ir::Sensor::Camera { resolution, .. } = s {
                    for r in resolution.iter_mut() {
                        *r = r.div_ceil(st.downscale).max(1);
                    }
                }
            }
            &small
        } else {
            scene
        };
        let t_sense = Instant::now();
        let mut out = render::sense(sensed_scene, &lf, &opts, &|s| wanted.contains(s.name()))?;
        times.insert("sense".into(), t_sense.elapsed().as_secs_f64());
        if st.downscale > 1 {
            for (name, img) in &mut out.cameras {
                if let Some(ir::Sensor::Camera { resolution, .. }) =
                    scene.sensors.iter().find(|s| s.name() == name)
                {
                    *img = enlarge(img, resolution[0] as usize, resolution[1] as usize);
                }
            }
        }
        mark_passes(&mut out.passes, light_reused, lf.maps_reused, scene, wanted);
        if cancel.load(std::sync::atomic::Ordering::Relaxed) {
            return Err(render::CANCELLED.into());
        }
        let t_write = Instant::now();
        let kept: Vec<String> = scene
            .sensors
            .iter()
            .map(|s| s.name().to_string())
            .filter(|n| !wanted.contains(n))
            .collect();
        let watch_info = serde_json::json!({
            "generation": self.generation,
            "stage": st.name,
            "stage_index": si,
            "final": si + 1 == stages_len(scene, &self.opts),
            "light_reused": light_reused,
            "photon_map_reused": light_reused || lf.maps_reused,
            "sensors_rendered": wanted,
            "sensors_kept": kept,
            "camera_downscale": st.downscale,
        });
        crate::output::write::write_outputs(
            scene,
            files,
            &out,
            &self.opts.out,
            t0.elapsed().as_secs_f64(),
            Some(("watch", watch_info)),
        )?;
        times.insert("write".into(), t_write.elapsed().as_secs_f64());
        for n in wanted {
            self.done.insert(
                n.clone(),
                Done {
                    sensor_key: k.sensors[n].clone(),
                    light_key: sensor_light(scene, k, n).clone(),
                    stage: si,
                },
            );
        }
        Ok(StageSummary {
            stage: st.name,
            light_reused,
            maps_reused: !light_reused && lf.maps_reused,
            sensors_rendered: wanted.iter().cloned().collect(),
            times,
            since_save_s: t_save.elapsed().as_secs_f64(),
        })
    }
}

fn stages_len(scene: &ir::Scene, o: &WatchOptions) -> usize {
    stages(requested_settings(scene, o).quality, None).len()
}

/// The settings the session's last stage renders with.
fn requested_settings(scene: &ir::Scene, o: &WatchOptions) -> render::settings::Settings {
    render::settings::Settings::resolve(
        scene,
        &RenderOptions {
            quality: o.quality,
            photons: o.photons,
            seed: o.seed,
            ..Default::default()
        },
    )
}

/// Passes of pass 1 (the light field) besides the lights' own
/// ([`Pass::LIGHTS`]).
pub const LIGHT_PASSES: [Pass; 4] = [
    Pass::WaveSurface,
    Pass::Bottom,
    Pass::VolumePhotonMap,
    Pass::BoundaryMap,
];

/// The key of the light a sensor's outputs were rendered from. A camera in
/// a scene that varies across the water reads only the photon map (the
/// floor's light is the floor map's, no plane tallies it), so a radiometer
/// edit that re-runs pass 1 leaves its image as it is; elsewhere a camera
/// also sees the flat bottom's tallied irradiance, and a radiometer is pass 1.
fn sensor_light<'k>(scene: &ir::Scene, k: &'k SceneKeys, name: &str) -> &'k String {
    let camera = scene
        .sensors
        .iter()
        .any(|s| s.name() == name && matches!(s, ir::Sensor::Camera { .. }));
    if camera && render::inhomogeneous(scene) {
        &k.maps
    } else {
        &k.light
    }
}

/// The passes of the photon map (kept when only pass 1's tallies change).
const MAP_PASSES: [Pass; 3] = [
    Pass::VolumePhotonMap,
    Pass::BoundaryMap,
    Pass::SurfacePhotonMap,
];

/// Marks in the pass records what came from memory: the light passes when
/// the light field was reused (the map's passes when only the map was),
/// and sensor passes none of whose sensors was rendered this time (their
/// outputs on disk are kept).
fn mark_passes(
    passes: &mut [PassRecord],
    light_reused: bool,
    maps_reused: bool,
    scene: &ir::Scene,
    wanted: &BTreeSet<String>,
) {
    let any = |camera: bool| {
        scene
            .sensors
            .iter()
            .any(|s| wanted.contains(s.name()) && matches!(s, ir::Sensor::Camera { .. }) == camera)
    };
    for p in passes.iter_mut().filter(|p| p.enabled && p.ran) {
        let name = p.name.as_str();
        let is = |pass: Pass| name == pass.name();
        let reused = if MAP_PASSES.iter().any(|l| is(*l)) && maps_reused {
            true
        } else if Pass::LIGHTS.iter().chain(&LIGHT_PASSES).any(|l| is(*l)) {
            light_reused
        } else if is(Pass::CameraMarch) {
            !any(true)
        } else if is(Pass::Radiometers) {
            !any(false)
        } else if is(Pass::SpectralCollection) {
            !any(true) && !any(false)
        } else {
            false
        };
        if reused {
            p.ran = false;
            p.reused = true;
            p.time_s = 0.0;
        }
    }
}

/// Enlarges an image to `w` × `h` by pixel replication.
fn enlarge(
    img: &render::sensors::camera::CameraImage,
    w: usize,
    h: usize,
) -> render::sensors::camera::CameraImage {
    let nb = img.bands;
    let mut data = vec![0.0; w * h * nb];
    for y in 0..h {
        let sy = (y * img.height / h).min(img.height - 1);
        for x in 0..w {
            let sx = (x * img.width / w).min(img.width - 1);
            let src = (sy * img.width + sx) * nb;
            data[(y * w + x) * nb..(y * w + x + 1) * nb].copy_from_slice(&img.data[src..src + nb]);
        }
    }
    render::sensors::camera::CameraImage {
        width: w,
        height: h,
        bands: nb,
        data,
    }
}

/// One line per stage: what was reused and how long each part took.
pub fn format_stage(s: &StageSummary) -> String {
    let t = |k: &str| s.times.get(k).copied().unwrap_or(0.0);
    let light = if s.light_reused {
        "pass 1 + photon map reused from memory".to_string()
    } else if s.maps_reused {
        format!("pass 1 {:.2} s, photon map reused from memory", t("pass1"))
    } else {
        format!(
            "pass 1 {:.2} s, photon pass {:.2} s, map build {:.2} s",
            t("pass1"),
            t("photon_pass"),
            t("map_build")
        )
    };
    format!(
        "  {:<8} {light}; sensed {} in {:.2} s; wrote in {:.2} s — {:.2} s after the save",
        s.stage,
        s.sensors_rendered.join(", "),
        t("sense"),
        t("write"),
        s.since_save_s
    )
}
