//! The renderer: pass 1 (photons from the lights, plane-crossing tallies,
//! the photon map) and pass 2 (ray march for radiance: radiometer Lu and
//! cameras), run as the effects plan says.
pub mod boundary;
pub mod control;
pub mod floor_cache;
pub mod floor_light;
pub mod geometry;
pub mod importance;
pub mod integrators;
pub mod light_field;
pub mod lights;
pub mod medium;
pub mod peak_path;
pub mod periodic_grid;
pub mod phase_table;
pub mod photon;
pub mod photon_map;
pub mod rng;
pub mod sampling;
pub mod sensors;
pub mod settings;
pub mod surface;
pub mod tally;
pub mod target;
pub mod upwelling;
pub mod water_leaving;

use integrators::{march, path};
use sensors::{camera, radiometer};

pub use light_field::{
    LightField, beam_index, camera_sources, cameras_above_water, radiometer_views,
    search_radius_for, trace_light, trace_light_reusing,
};

use crate::scene::ir;
use crate::scene::plan::{Pass, Plan};
use radiometer::RadiometerResult;
use serde::Serialize;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// The error [`trace_light`] and [`sense`] return when their cancel flag was set.
pub const CANCELLED: &str = "render cancelled";

/// Options the command line (or a host) adds to the scene's render settings.
#[derive(Clone, Debug, Default)]
pub struct RenderOptions {
    pub photons: Option<u64>,
    pub seed: Option<u64>,
    pub quality: Option<ir::Quality>,
    /// Pass-2 settings (default: [`march::MarchSettings::default`]).
    pub march: Option<march::MarchSettings>,
    /// Photons to store in the map (default: the quality preset's).
    pub stored_photons: Option<u64>,
    /// Camera rays per pixel (default: the quality preset's).
    pub samples_per_pixel: Option<u32>,
    /// Reference integrator: independent paths per radiometer depth and band
    /// for `Lu_path`, and paths per pixel (default: the quality preset, [`settings::preset`]).
    pub reference_paths: Option<u64>,
    pub reference_spp: Option<u32>,
    /// Relative standard error every radiometer value must reach (pass-1
    /// photons chosen by a pilot run); default: the quality preset's target.
    /// Ignored when the photon count is given (`--photons`, `render { photons }`).
    pub target_error: Option<f64>,
    /// Splitting and roulette at depth planes where a target-driven run's
    /// pilot finds the light asked for far below the incident (default on;
    /// see [`importance`]).
    pub splitting: Option<bool>,
    /// Eu and Eou by the expected upward crossings of each collision's next
    /// flight where the scene allows (default on; see [`upwelling`]).
    pub expected_upwelling: Option<bool>,
    /// The water-leaving radiance follows the forward peak its cap cuts
    /// off as real scattering (default on, exact) rather than delta-M (see
    /// [`water_leaving`]).
    pub lw_follow_peak: Option<bool>,
    /// The water-leaving estimate's truncation cone, degrees (default 30°
    /// following the peak, 20° with delta-M).
    pub lw_cone_deg: Option<f64>,
    /// Render only tile `k` of `n` of every camera (a band of rows, see
    /// [`camera::tile_rows`]); radiometers are skipped.
    pub tile: Option<(usize, usize)>,
    /// Keep the stored photons in [`LightField::stored`] (to save the map).
    pub keep_photons: bool,
    /// Marches averaged per radiometer depth for `Lu_march` (default
    /// [`radiometer::LU_MARCHES`]).
    pub lu_marches: Option<usize>,
    /// Set from another thread to stop a render promptly (checked between
    /// pass-1 chunks, camera rows and sensors); the render then returns
    /// [`CANCELLED`] and nothing partial. Unset, results are unchanged.
    pub cancel: Option<Arc<AtomicBool>>,
    /// Where to report progress (stages and their counts); None: nowhere.
    pub progress: Option<control::ProgressSink>,
    /// Worker threads for this render alone (its own pool); None: rayon's
    /// global pool. Results are identical for any count.
    pub threads: Option<usize>,
}

impl RenderOptions {
    /// The stop flag and progress sink, borrowed for a render.
    pub fn control(&self) -> control::Control<'_> {
        control::Control {
            cancel: self.cancel.as_deref(),
            progress: self.progress.as_ref().map(|p| &*p.0),
        }
    }

    /// Whether the cancel flag is set.
    pub fn cancelled(&self) -> bool {
        self.cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
    }
}

/// A pass and whether it ran, with the reason.
#[derive(Clone, Debug, Serialize)]
pub struct PassRecord {
    pub name: String,
    pub enabled: bool,
    pub ran: bool,
    pub reused: bool,
    pub reason: String,
    pub time_s: f64,
}

/// Everything a render produced.
pub struct RenderOutput {
    pub radiometers: Vec<RadiometerResult>,
    pub cameras: Vec<(String, camera::CameraImage)>,
    pub passes: Vec<PassRecord>,
    pub budget: tally::Budget,
    pub photons_stored: usize,
    /// Photons shot for the photon map (its flux normalisation).
    pub map_shots: u64,
    pub map_bytes: usize,
    pub seed: u64,
    pub photons: u64,
    pub march: march::MarchSettings,
    pub warnings: Vec<String>,
    /// What a target-error run chose and achieved.
    pub target: Option<target::TargetReport>,
    /// The quality preset used, the map's stored-photon target and samples per pixel.
    pub quality: ir::Quality,
    pub stored_target: u64,
    pub samples_per_pixel: u32,
    /// The camera tile rendered (k, n), if only one was.
    pub tile: Option<(usize, usize)>,
    /// Wall time of the whole render, s ([`render`] sets it; 0 from
    /// [`sense`] alone).
    pub wall_s: f64,
}

struct Timer {
    times: std::collections::BTreeMap<&'static str, f64>,
}

impl Timer {
    fn time<T>(&mut self, name: &'static str, f: impl FnOnce() -> T) -> T {
        let t = Instant::now();
        let r = f();
        *self.times.entry(name).or_default() += t.elapsed().as_secs_f64();
        r
    }
}

/// Renders a compiled scene: [`trace_light`] then [`sense`] for every sensor.
pub fn render(scene: &ir::Scene, opts: &RenderOptions) -> Result<RenderOutput, String> {
    let start = Instant::now();
    let run = || {
        let lf = trace_light(scene, opts)?;
        let mut out = sense(scene, &lf, opts, &|_| true)?;
        out.wall_s = start.elapsed().as_secs_f64();
        Ok(out)
    };
    match opts.threads {
        None => run(),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()
            .map_err(|e| format!("cannot start {n} worker threads: {e}"))?
            .install(run),
    }
}

pub use settings::INHOMOGENEOUS_MAP_FACTOR;

/// Whether the light field varies across the water (a shaped floor,
/// objects or lamps), so radiometers must tally over their own footprints.
pub fn inhomogeneous(scene: &ir::Scene) -> bool {
    !scene.objects.is_empty()
        || scene.has_lamps()
        || scene
            .bottom
            .as_ref()
            .is_some_and(|b| b.bathymetry.is_some())
}

/// Pass 2 for the sensors `wanted` selects: radiometer profiles (from the
/// tallies, plus the photon-map march for `Lu_march`) and camera images.
pub fn sense(
    scene: &ir::Scene,
    lf: &LightField,
    opts: &RenderOptions,
    wanted: &dyn Fn(&ir::Sensor) -> bool,
) -> Result<RenderOutput, String> {
    let settings = settings::Settings::resolve(scene, opts);
    let quality = settings.quality;
    let spp = settings.samples_per_pixel;
    // The map's density sets a floor under the search-radius guard (see
    // `search_radius_for`).
    let mut march_settings = settings.march;
    march_settings.max_radius = march_settings.max_radius.max(lf.max_radius_m);
    let seed = lf.seed;
    let plan = &lf.plan;
    let mut warnings = lf.warnings.clone();
    let reference = scene.render.integrator == ir::Integrator::Path;
    let tracer = reference.then(|| path::PathTracer::new(scene, &lf.column));
    if let Some(t) = &tracer
        && !t.sun_by_next_event()
        && scene.sun().is_some_and(|s| s.zenith_deg < 90.0)
    {
        warnings.push("reference path tracer: the sun's beam does not enter the water in any band, so paths find the sun only by chance and convergence is slow".to_string());
    }
    let (ref_paths, ref_spp) = (settings.reference_paths, settings.reference_spp);
    let mut timer = Timer {
        times: lf.times.clone(),
    };
    let area = &plan.propagation_area;
    let column = &lf.column;
    let empty;
    let map = match &lf.map {
        Some(m) => m,
        None => {
            // Clear water (no scattering): an empty map, transmittance and boundaries only.
            empty =
                photon_map::PhotonMap::build(&[], glam::DVec3::ZERO).map_err(|e| e.to_string())?;
            &empty
        }
    };
    let sun_beam = lf
        .lights
        .disk()
        .and_then(|s| lights::sun::SunBeam::new(s, column));
    let lamps: Vec<lights::lamp::Lamp> = lf.lights.lamps().cloned().collect();
    let make = |settings: march::MarchSettings| {
        let mut m = march::Marcher::new(
            column,
            map,
            &scene.bands.width_nm,
            lf.bottom_ed.clone(),
            area,
            settings,
        );
        m.floor_map = lf.surface_map.as_deref();
        m.sun = sun_beam.as_ref();
        m.lamps = &lamps;
        m
    };
    // Radiometers' Lu marches use delta-M (see MarchSettings::peak_deflection).
    let marcher = make(march::MarchSettings {
        peak_deflection: false,
        ..march_settings
    });
    // Cameras search with their own core k (4× where the map is thin) and,
    // following the forward peak, truncate wider; reading the in-scatter
    // cache, their segments only place the sun's single scattering, so they
    // are longer (see march::CACHE_SEGMENT_FACTOR).
    let cam_settings = march::MarchSettings {
        k: settings.camera_k,
        truncation_deg: march_settings.camera_truncation(),
        tau_step: match lf.cache {
            Some(_) => march_settings.tau_step * march::CACHE_SEGMENT_FACTOR,
            None => march_settings.tau_step,
        },
        ..march_settings
    };
    let mut cam_marcher = make(cam_settings);
    if let Some(c) = &lf.cache {
        cam_marcher = cam_marcher.with_cache(c);
    } else if let Some(b) = &lf.beams {
        cam_marcher = cam_marcher.with_beams(b);
    }

    let lu_marches = settings.lu_marches;
    let mut radiometers = Vec::new();
    for (k, s) in scene
        .sensors
        .iter()
        .enumerate()
        .filter(|(_, s)| wanted(s) && opts.tile.is_none())
    {
        if opts.cancelled() {
            return Err(CANCELLED.into());
        }
        if let ir::Sensor::Radiometer {
            depths_m,
            at_m,
            measure,
            ..
        } = s
        {
            let idx: Vec<usize> = depths_m.iter().map(|d| lf.plane_of(k, *d)).collect();
            if let Some(mut r) =
                radiometer::assemble(scene, s, &idx, &lf.p1, &lf.lights, &lf.column, lf.seed)
            {
                if let Some(t) = &tracer {
                    // The reference's Lw whatever is measured in the water.
                    timer.time("reference_paths", || {
                        if measure.contains(&ir::Quantity::Lu) {
                            radiometer::path_lu(&mut r, t, *at_m, ref_paths, seed);
                        }
                        radiometer::path_water_leaving(&mut r, t, *at_m, ref_paths, seed);
                    });
                } else if lf.map.is_some() && measure.contains(&ir::Quantity::Lu) {
                    timer.time("radiometer_march", || {
                        radiometer::march_lu(
                            &mut r,
                            &marcher,
                            *at_m,
                            scene,
                            seed,
                            lu_marches,
                            opts.cancel.as_deref(),
                        )
                    });
                }
                if opts.cancelled() {
                    return Err(CANCELLED.into());
                }
                crate::render::sensors::products::add_products(&mut r, &scene.bands.solar_f0);
                if let Some(resp) = s.response() {
                    r.sensor_bands = Some(crate::render::sensors::response::sensor_bands(
                        resp,
                        &r.quantities,
                        &r.stderr,
                        &r.above_surface,
                        &r.above_surface_stderr,
                        &scene.bands.solar_f0,
                    ));
                }
                radiometers.push(r);
            }
        }
    }
    let mut cameras = Vec::new();
    if plan.enabled(Pass::CameraMarch) {
        let is_camera = |s: &&ir::Sensor| matches!(s, ir::Sensor::Camera { .. });
        for s in scene.sensors.iter().filter(|s| wanted(s)).filter(is_camera) {
            let (estimator, spp): (&dyn march::InWaterRadiance, u32) = match &tracer {
                Some(t) => (t, ref_spp),
                None => (&cam_marcher, spp),
            };
            let ctl = opts.control();
            let rows = camera::rows_to_render(s, opts.tile);
            let img = timer.time("camera_march", || {
                ctl.stage(&format!("camera {}", s.name()), rows, || {
                    camera::render_camera_tile(s, estimator, &lf.lights, seed, spp, opts.tile, ctl)
                })
            });
            if opts.cancelled() {
                return Err(CANCELLED.into());
            }
            if let Some(img) = img {
                cameras.push((s.name().to_string(), img));
            }
        }
    }
    let (photons_stored, map_bytes) = lf
        .map
        .as_ref()
        .map_or((0, 0), |m| (m.len(), m.memory_bytes()));
    let mut passes = records(plan, &timer, lf.map.is_some());
    if let (Some(c), Some(p)) = (
        // The cache the floor's points read: without the sun's own photons
        // where its beam comes by next-event estimation.
        lf.surface_map
            .as_deref()
            .and_then(|m| m.cache(settings.march.sun_next_event)),
        passes
            .iter_mut()
            .find(|p| p.name == Pass::SurfacePhotonMap.name() && p.ran),
    ) {
        let (n, cell) = c.shape();
        p.reason.push_str(&format!(
            "; the floor's own points from the floor cache: a depth profile times a ratio on {n} × {n} cells of {cell:.2} m, a kernel {:.1} m wide holding {:.0} photons (objects' faces: the k nearest)",
            c.kernel_width_m(),
            c.k_built,
        ));
    }
    if let (Some(c), Some(p)) = (
        &lf.cache,
        passes
            .iter_mut()
            .find(|p| p.name == Pass::CameraMarch.name() && p.ran),
    ) && tracer.is_none()
    {
        let (n, cell, levels) = c.shape();
        p.reason.push_str(&format!(
            "; every camera is above the water: multiple scattering from the in-scatter cache, {n} × {n} columns of {cell:.2} m × {levels} depth levels, a kernel {:.1} m wide holding {:.0} photons ({:.0} MB)",
            c.kernel_width_m(),
            c.k_built,
            c.memory_bytes() as f64 / 1e6
        ));
    }
    if let (Some(b), Some(p)) = (
        &lf.beams,
        passes
            .iter_mut()
            .find(|p| p.name == Pass::CameraMarch.name() && p.ran),
    ) && tracer.is_none()
    {
        p.reason.push_str(&format!(
            "; multiple scattering by the beam radiance estimate: {} photons indexed with discs for {} each ({:.0} MB)",
            b.len(),
            b.k,
            b.memory_bytes() as f64 / 1e6
        ));
    }
    Ok(RenderOutput {
        radiometers,
        cameras,
        passes,
        budget: lf.p1.budget.clone(),
        photons_stored,
        map_shots: lf.map_shots,
        map_bytes,
        seed,
        photons: lf.photons,
        march: march_settings,
        warnings,
        target: lf.target.clone(),
        quality,
        stored_target: lf.stored_target,
        samples_per_pixel: spp,
        tile: opts.tile,
        wall_s: 0.0,
    })
}

/// What ran, from the plan and the timings.
fn records(plan: &Plan, timer: &Timer, map_built: bool) -> Vec<PassRecord> {
    let t = |k: &str| timer.times.get(k).copied().unwrap_or(0.0);
    let mut out: Vec<PassRecord> = plan
        .passes
        .iter()
        .map(|p| {
            let ran = p.enabled;
            let time_s = match p.name {
                _ if !ran => 0.0,
                p if p.is_light() => t("pass1") + t("photon_pass"),
                Pass::Bottom | Pass::Objects => t("pass1") + t("photon_pass"),
                Pass::Radiometers => t("radiometer_march"),
                Pass::VolumePhotonMap if map_built => t("photon_pass") + t("map_build"),
                Pass::CameraMarch => t("camera_march") + t("beam_build"),
                Pass::ReferencePaths => t("reference_paths") + t("camera_march"),
                _ => 0.0,
            };
            let reason = if p.enabled && !ran {
                format!("{} — NOT IMPLEMENTED in this build", p.reason)
            } else {
                p.reason.clone()
            };
            PassRecord {
                name: p.name.to_string(),
                enabled: p.enabled,
                ran,
                reused: false,
                reason,
                time_s,
            }
        })
        .collect();
    out.extend(plan.effects_off.iter().map(|p| PassRecord {
        name: p.name.to_string(),
        enabled: false,
        ran: false,
        reused: false,
        reason: p.reason.clone(),
        time_s: 0.0,
    }));
    out
}
