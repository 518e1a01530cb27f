//! The renderer: pass 1 (photons from the lights, plane-crossing tallies,
//! the photon map) and pass 2 (ray march for radiance: radiometer Lu and
//! cameras), run as the effects plan says.
pub mod boundary;
pub mod floor_light;
pub mod geometry;
pub mod integrators;
pub mod lights;
pub mod medium;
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
pub mod water_leaving;

use integrators::{beams, march, path, photon_pass};
use sensors::{camera, radiometer};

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
    /// Reference integrator: independent paths per radiometer depth and band
    /// for `Lu_path`, and paths per pixel (default: the quality preset, [`settings::preset`]).
    pub reference_paths: Option<u64>,
    pub reference_spp: Option<u32>,
    /// Relative standard error every radiometer value must reach (pass-1
    /// photons chosen by a pilot run); default: the quality preset's target.
    /// Ignored when the photon count is given (`--photons`, `render { photons }`).
    pub target_error: Option<f64>,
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
}

impl RenderOptions {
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

/// Pass 1 and the photon map: everything the sensors read from, computed
/// once per medium/lights/surface/bottom and reusable by any number of
/// sensor passes (watch mode keeps it in memory when only sensors change).
pub struct LightField {
    pub column: medium::Column,
    pub lights: lights::Lights,
    pub plan: Plan,
    /// Depths of the tally planes (radiometer depths and the bottom), non-decreasing.
    pub depths: Vec<f64>,
    /// Per plane, the sensor (index in the scene's list) whose footprint it
    /// tallies over; None = the whole area, shared by every radiometer.
    pub owners: Vec<Option<usize>>,
    pub p1: photon_pass::PassOne,
    /// Downwelling irradiance on the bottom per band, W m⁻² nm⁻¹.
    pub bottom_ed: Vec<f64>,
    pub map: Option<photon_map::PhotonMap>,
    /// Photons arriving on a shaped floor (their direction is its normal),
    /// whose density is the floor's irradiance in pass 2.
    pub surface_map: Option<floor_light::FloorLight>,
    /// The photons the map was built from, in storing order, when
    /// [`RenderOptions::keep_photons`] asked for them (else empty).
    pub stored: Vec<photon::StoredPhoton>,
    /// Photons shot for the photon map (its flux normalisation).
    pub map_shots: u64,
    pub seed: u64,
    pub photons: u64,
    pub quality: ir::Quality,
    /// Photons the map was sized to store.
    pub stored_target: u64,
    pub warnings: Vec<String>,
    /// Seconds per stage ("pass1", "photon_pass", "map_build").
    pub times: std::collections::BTreeMap<&'static str, f64>,
    /// What a target-error run chose (None when the photon count was given).
    pub target: Option<target::TargetReport>,
    /// Largest search radius the march should allow, m, from the map's mean
    /// density (see [`search_radius_for`]).
    pub max_radius_m: f64,
    /// The volume photons indexed for the cameras' beam radiance estimate
    /// (when the scene has cameras and the march's `beam_k` is not 0).
    pub beams: Option<beams::BeamIndex>,
}

/// The beam index over the map's photons, when the plan runs cameras and
/// `k` > 0: radii sized for `k` photons, capped as the point search is (see
/// [`search_radius_for`]).
pub fn beam_index(
    plan: &Plan,
    stored: &[photon::StoredPhoton],
    map: &photon_map::PhotonMap,
    k: usize,
    floor_radius: f64,
) -> Option<beams::BeamIndex> {
    if k == 0 || !plan.enabled(Pass::CameraMarch) || stored.is_empty() {
        return None;
    }
    let area = &plan.propagation_area;
    let cap = search_radius_for(stored, map.origin(), area.side_m, k).max(floor_radius);
    Some(beams::BeamIndex::build(
        stored,
        map,
        area.center_m,
        area.side_m,
        k,
        cap,
    ))
}

/// A search-radius ceiling that the k-nearest search will rarely hit: 1.5×
/// the radius that holds `k` photons at the map's mean density, and never
/// below the default 1 m. The density is the photon count over the area
/// times twice the photons' mean depth (for a density falling off like an
/// exponential with depth, the layer that holds most of them). A scene
/// spread over a harbour-sized area has far fewer photons per m³ than a
/// 10 m periodic square, and a fixed 1 m ceiling would leave most searches
/// with a handful of photons (spread over the bands: confetti colours).
pub fn search_radius_for(
    photons: &[photon::StoredPhoton],
    origin: glam::DVec3,
    area_side: f64,
    k: usize,
) -> f64 {
    let default = march::MarchSettings::default().max_radius;
    if photons.is_empty() {
        return default;
    }
    let mean_depth = photons
        .iter()
        .map(|p| -p.world_position(origin).z)
        .sum::<f64>()
        / photons.len() as f64;
    let volume = area_side * area_side * (2.0 * mean_depth).max(0.1);
    let density = photons.len() as f64 / volume;
    let r_k = (3.0 * k as f64 / (4.0 * std::f64::consts::PI * density)).cbrt();
    (1.5 * r_k).max(default)
}

impl LightField {
    /// Index of the tally plane at depth `d` for sensor `sensor` (the depth
    /// must be one the sensor asked for).
    pub fn plane_of(&self, sensor: usize, d: f64) -> usize {
        let first = self.depths.partition_point(|x| *x < d);
        (first..self.depths.len())
            .find(|&p| {
                self.owners
                    .get(p)
                    .copied()
                    .flatten()
                    .is_none_or(|o| o == sensor)
            })
            .unwrap_or(first)
    }
}

/// Renders a compiled scene: [`trace_light`] then [`sense`] for every sensor.
pub fn render(scene: &ir::Scene, opts: &RenderOptions) -> Result<RenderOutput, String> {
    let lf = trace_light(scene, opts)?;
    sense(scene, &lf, opts, &|_| true)
}

pub use settings::INHOMOGENEOUS_MAP_FACTOR;

/// Whether the light field varies across the water (a shaped floor or
/// objects), so radiometers must tally over their own footprints.
pub fn inhomogeneous(scene: &ir::Scene) -> bool {
    !scene.objects.is_empty()
        || scene
            .bottom
            .as_ref()
            .is_some_and(|b| b.bathymetry.is_some())
}

/// The tally planes a scene needs and each plane's owner (see
/// [`LightField::owners`]).
///
/// Horizontally homogeneous: every radiometer depth once, over the whole
/// area, and a flat bottom's depth (its irradiance lights the bottom in
/// pass 2) unless the plan skips the bottom as out of reach (transport still
/// stops any photon that gets there). Otherwise each radiometer's depths
/// over its footprint square.
fn tally_planes(scene: &ir::Scene, plan: &Plan) -> (tally::Planes, Vec<Option<usize>>) {
    if !inhomogeneous(scene) {
        let mut depths: Vec<f64> = radiometer_depths(scene).collect();
        let needs_map = plan.enabled(Pass::VolumePhotonMap);
        let lit = plan.enabled(Pass::Bottom) && (needs_map || plan.enabled(Pass::CameraMarch));
        if let (Some(b), true) = (&scene.bottom, lit) {
            depths.push(b.depth_m);
        }
        depths.sort_by(f64::total_cmp);
        depths.dedup();
        let n = depths.len();
        return (tally::Planes::global(depths), vec![None; n]);
    }
    let area = plan
        .radiometer_area
        .as_ref()
        .unwrap_or(&plan.propagation_area);
    let mut planes: Vec<(f64, tally::Window, usize)> = Vec::new();
    for (k, s) in scene.sensors.iter().enumerate() {
        if let ir::Sensor::Radiometer {
            at_m,
            depths_m,
            footprint_m,
            ..
        } = s
        {
            let w = footprint_m
                .unwrap_or(crate::scene::plan::DEFAULT_FOOTPRINT_M)
                .min(area.side_m);
            let win = tally::Window {
                center: [at_m[0] - area.center_m[0], at_m[1] - area.center_m[1]],
                half: 0.5 * w,
                gain: (area.side_m * area.side_m) / (w * w),
                period_half: 0.5 * area.side_m,
            };
            planes.extend(depths_m.iter().map(|d| (*d, win, k)));
        }
    }
    planes.sort_by(|a, b| a.0.total_cmp(&b.0));
    (
        tally::Planes {
            depths: planes.iter().map(|p| p.0).collect(),
            windows: planes.iter().map(|p| Some(p.1)).collect(),
        },
        planes.iter().map(|p| Some(p.2)).collect(),
    )
}

/// Pass 1 (tallies) and, where the plan needs it, the storing photon pass
/// and the photon map.
pub fn trace_light(scene: &ir::Scene, opts: &RenderOptions) -> Result<LightField, String> {
    let settings = settings::Settings::resolve(scene, opts);
    let (quality, seed) = (settings.quality, settings.seed);
    let (preset_shots, preset_stored) = (settings.preset_photons, settings.stored_photons);
    let fixed_photons = settings.photons;
    let plan = crate::scene::plan::plan(scene);
    let mut warnings = Vec::new();
    let mut timer = Timer {
        times: Default::default(),
    };
    let lights = lights::Lights::new(scene);
    if scene.surface.heightfield.is_some() {
        warnings.push("waves are rendered by their slopes on the mean plane (normal mapping): no crest shadowing or focusing".to_string());
    }
    if inhomogeneous(scene)
        && scene
            .sensors
            .iter()
            .any(|s| matches!(s, ir::Sensor::Radiometer { .. }))
    {
        warnings.push("radiometers average over their footprint squares; above-surface Eu and Lu average the whole propagation area".to_string());
    }
    let column = medium::Column::new(scene)?;
    let (planes, owners) = tally_planes(scene, &plan);
    let depths = planes.depths.clone();
    let needs_map = plan.enabled(Pass::VolumePhotonMap);
    let needs_surface = plan.enabled(Pass::SurfacePhotonMap);
    let area = &plan.propagation_area;
    // The radiometers' pass 1 may shoot over a smaller square of its own.
    let tally_area = plan.radiometer_area.as_ref().unwrap_or(area);
    let mut set = photon_pass::PassOneSettings {
        photons: 0, // set below: fixed, preset or target-driven
        seed,
        planes,
        store_photons: false,
        store_surface: false,
        area_side: tally_area.side_m,
        area_center: tally_area.center_m,
        views: radiometer_views(scene)
            .iter()
            .map(|v| water_leaving::view_vector(v[0], v[1]))
            .collect(),
    };
    let cancel = opts.cancel.as_deref();
    let measured = measured_quantities(scene);
    let mut target_report = None;
    let p1 = match fixed_photons {
        Some(n) => {
            set.photons = n;
            timer
                .time("pass1", || {
                    photon_pass::trace_cancellable(scene, &lights, &column, &set, cancel)
                })
                .ok_or(CANCELLED)?
        }
        None if measured.is_empty() => {
            set.photons = preset_shots;
            timer
                .time("pass1", || {
                    photon_pass::trace_cancellable(scene, &lights, &column, &set, cancel)
                })
                .ok_or(CANCELLED)?
        }
        None => {
            let (goal, cap) = (settings.target_error, settings.photon_cap);
            // The planes radiometers asked for (not the bottom's own plane).
            let asked: Vec<usize> = if inhomogeneous(scene) {
                (0..depths.len()).collect()
            } else {
                radiometer_depths(scene)
                    .map(|d| depths.partition_point(|x| *x < d))
                    .collect()
            };
            let worst = |p: &photon_pass::PassOne| {
                target::worst_relative_error(p, &asked, &measured, &lights)
            };
            set.photons = target::PILOT_PHOTONS;
            let pilot = timer
                .time("pass1", || {
                    photon_pass::trace_cancellable(scene, &lights, &column, &set, cancel)
                })
                .ok_or(CANCELLED)?;
            let pilot_error = worst(&pilot);
            let (n, capped) = target::photons_for(target::PILOT_PHOTONS, pilot_error, goal, cap);
            let p1 = if n == target::PILOT_PHOTONS {
                pilot
            } else {
                set.photons = n;
                timer
                    .time("pass1", || {
                        photon_pass::trace_cancellable(scene, &lights, &column, &set, cancel)
                    })
                    .ok_or(CANCELLED)?
            };
            target_report = Some(target::TargetReport {
                target: goal,
                pilot_photons: target::PILOT_PHOTONS,
                pilot_error,
                photons: n,
                capped,
                achieved: worst(&p1),
            });
            if capped {
                warnings.push(format!(
                    "target error {:.2} %: capped at {n} photons (achieved {:.2} %); pass --photons or a lower quality",
                    goal * 100.0,
                    worst(&p1) * 100.0
                ));
            }
            p1
        }
    };
    let photons = p1.budget.shot;
    let nb = scene.bands.len();
    let bottom_ed: Vec<f64> = match &scene.bottom {
        Some(b) if depths.contains(&b.depth_m) => {
            let p = depths.partition_point(|x| *x < b.depth_m);
            (0..nb)
                .map(|k| lights.per_nm(k) * p1.tally.sum[0][p][k] / p1.budget.shot as f64)
                .collect()
        }
        _ => vec![0.0; nb],
    };

    // The photon map: a second, storing run sized for the preset's photon count.
    let mut map_shots = 0;
    let mut map = None;
    let mut surface_map = None;
    let mut max_radius_m = march::MarchSettings::default().max_radius;
    let mut kept = Vec::new();
    let mut beam_idx = None;
    if needs_map || needs_surface {
        let per_shot = (p1.budget.scattered as f64 / p1.budget.shot.max(1) as f64).max(1e-3);
        map_shots = if needs_map {
            ((preset_stored as f64 / per_shot).ceil() as u64).clamp(10_000, 50_000_000)
        } else {
            preset_shots
        };
        set.photons = map_shots;
        set.seed = seed ^ 0x9E37_79B9_7F4A_7C15;
        set.store_photons = needs_map;
        set.store_surface = needs_surface;
        set.planes = tally::Planes::default();
        set.views = Vec::new();
        set.area_side = area.side_m;
        set.area_center = area.center_m;
        let pass = timer
            .time("photon_pass", || {
                photon_pass::trace_cancellable(scene, &lights, &column, &set, cancel)
            })
            .ok_or(CANCELLED)?;
        if opts.cancelled() {
            return Err(CANCELLED.into());
        }
        let origin = glam::DVec3::new(area.center_m[0], area.center_m[1], 0.0);
        if needs_map {
            max_radius_m = search_radius_for(
                &pass.stored,
                origin,
                area.side_m,
                march::MarchSettings::default().k,
            );
            let built = timer
                .time("map_build", || {
                    photon_map::PhotonMap::build(&pass.stored, origin)
                })
                .map_err(|e| e.to_string())?;
            let floor = settings.march.max_radius;
            let k = settings.beam_k;
            beam_idx = timer.time("beam_build", || {
                beam_index(&plan, &pass.stored, &built, k, floor)
            });
            map = Some(built);
        }
        if needs_surface {
            surface_map = Some(
                timer
                    .time("map_build", || {
                        floor_light::FloorLight::build(&pass.surface, origin, nb)
                    })
                    .map_err(|e| e.to_string())?,
            );
        }
        if opts.keep_photons && needs_map {
            kept = pass.stored;
        }
    }
    Ok(LightField {
        column,
        lights,
        plan,
        depths,
        owners,
        p1,
        bottom_ed,
        map,
        surface_map,
        stored: kept,
        map_shots,
        seed,
        photons,
        quality,
        stored_target: preset_stored,
        warnings,
        times: timer.times,
        target: target_report,
        max_radius_m,
        beams: beam_idx,
    })
}

/// The distinct views of the scene's radiometers, (zenith, azimuth) in
/// degrees, in order of first appearance (nadir for a radiometer without
/// one): pass 1 estimates the water-leaving radiance toward each.
pub fn radiometer_views(scene: &ir::Scene) -> Vec<[f64; 2]> {
    let mut out: Vec<[f64; 2]> = Vec::new();
    for s in &scene.sensors {
        if let ir::Sensor::Radiometer { view_deg, .. } = s {
            let v = view_deg.unwrap_or([0.0, 0.0]);
            if !out.contains(&v) {
                out.push(v);
            }
        }
    }
    out
}

/// Every depth any radiometer asks for (with repeats).
fn radiometer_depths(scene: &ir::Scene) -> impl Iterator<Item = f64> + '_ {
    scene
        .sensors
        .iter()
        .flat_map(|s| match s {
            ir::Sensor::Radiometer { depths_m, .. } => depths_m.as_slice(),
            _ => &[],
        })
        .copied()
}

/// The plane-crossing quantities the scene's radiometers measure.
fn measured_quantities(scene: &ir::Scene) -> Vec<ir::Quantity> {
    tally::TALLIED
        .into_iter()
        .filter(|t| {
            scene
                .sensors
                .iter()
                .any(|s| matches!(s, ir::Sensor::Radiometer { measure, .. } if measure.contains(t)))
        })
        .collect()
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
        && scene.sun.as_ref().is_some_and(|s| s.zenith_deg < 90.0)
    {
        warnings.push("reference path tracer with a rough surface: the sun is found only by paths that happen to hit its disk, so convergence is slow".to_string());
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
        .sun()
        .and_then(|s| lights::sun::SunBeam::new(s, column));
    let make = |settings: march::MarchSettings| {
        let mut m = march::Marcher::new(
            column,
            map,
            &scene.bands.width_nm,
            lf.bottom_ed.clone(),
            area,
            settings,
        );
        m.floor_map = lf.surface_map.as_ref();
        m.sun = sun_beam.as_ref();
        m
    };
    let marcher = make(march_settings);
    // Cameras search with their own core k (4× where the map is thin).
    let mut cam_marcher = make(march::MarchSettings {
        k: settings.camera_k,
        ..march_settings
    });
    if let Some(b) = &lf.beams {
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
                radiometer::assemble(scene, s, &idx, &lf.p1, &lf.lights, &lf.column)
            {
                if let (Some(t), true) = (&tracer, measure.contains(&ir::Quantity::Lu)) {
                    timer.time("reference_paths", || {
                        radiometer::path_lu(&mut r, t, *at_m, ref_paths, seed)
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
                radiometers.push(r);
            }
        }
    }
    let mut cameras = Vec::new();
    if plan.enabled(Pass::CameraMarch) {
        for s in scene.sensors.iter().filter(|s| wanted(s)) {
            let (estimator, spp): (&dyn march::InWaterRadiance, u32) = match &tracer {
                Some(t) => (t, ref_spp),
                None => (&cam_marcher, spp),
            };
            let img = timer.time("camera_march", || {
                camera::render_camera_tile(
                    s,
                    estimator,
                    &lf.lights,
                    seed,
                    spp,
                    opts.tile,
                    opts.cancel.as_deref(),
                )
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
                Pass::SunPhotons | Pass::SkyPhotons | Pass::Bottom | Pass::Objects => {
                    t("pass1") + t("photon_pass")
                }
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
