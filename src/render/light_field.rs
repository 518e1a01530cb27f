//! The light field: pass 1 and the photon maps, everything the sensors read
//! from. Computed once per lights/medium/surface/bottom and reusable by any
//! number of sensor passes (watch mode keeps it in memory when only sensors
//! change; `experiment::mapfile` saves and loads it).

use super::integrators::{beams, inscatter, march, photon_pass};
use super::{
    CANCELLED, RenderOptions, Timer, floor_cache, floor_light, importance, inhomogeneous, lights,
    medium, photon, photon_map, settings, tally, target, water_leaving,
};
use crate::scene::ir;
use crate::scene::plan::{Pass, Plan, PropagationArea};
use std::sync::Arc;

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
    /// Shared (`Arc`) with a light field re-tallied from this one (see
    /// [`trace_light_reusing`]), as are the floor map and the beam index.
    pub map: Option<Arc<photon_map::PhotonMap>>,
    /// Photons arriving on a shaped floor (their direction is its normal),
    /// whose density is the floor's irradiance in pass 2.
    pub surface_map: Option<Arc<floor_light::FloorLight>>,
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
    pub beams: Option<Arc<beams::BeamIndex>>,
    /// The cameras' in-scatter cache (instead of the beam index where every
    /// camera is above the water; see [`camera_sources`]).
    pub cache: Option<Arc<inscatter::InScatterCache>>,
    /// Whether the photon map (with the floor map and beam index) came from
    /// an earlier light field rather than from a photon pass of this one.
    pub maps_reused: bool,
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

/// Whether every camera of the scene looks from above the water: its rays
/// then all enter through the surface, where the in-scatter cache's levels
/// are finest, and none travels far below the light the cache was sized for.
pub fn cameras_above_water(scene: &ir::Scene) -> bool {
    let mut cameras = scene.sensors.iter().filter_map(|s| match s {
        ir::Sensor::Camera { position_m, .. } => Some(position_m[2]),
        _ => None,
    });
    cameras.all(|z| z > 0.0)
}

/// What the cameras read their multiply scattered light from: the
/// in-scatter cache where every camera is above the water and
/// `settings.cache_k` > 0, else the beam index (see [`beam_index`]).
pub fn camera_sources(
    scene: &ir::Scene,
    plan: &Plan,
    column: &medium::Column,
    lights: &lights::Lights,
    stored: &[photon::StoredPhoton],
    map: &photon_map::PhotonMap,
    settings: &settings::Settings,
) -> (Option<beams::BeamIndex>, Option<inscatter::InScatterCache>) {
    let m = &settings.march;
    if m.cache_k > 0
        && plan.enabled(Pass::CameraMarch)
        && !stored.is_empty()
        && cameras_above_water(scene)
    {
        let tables = march::CappedTable::per_slab(column, m.camera_truncation());
        let area = &plan.propagation_area;
        let inputs = inscatter::CacheInputs {
            column,
            tables: &tables,
            area_center: area.center_m,
            area_side: area.side_m,
            origin: map.origin(),
            k: m.cache_k,
        };
        // As the camera march leaves photons out (Marcher::left_out).
        let sun = lights
            .disk()
            .and_then(|s| lights::sun::SunBeam::new(s, column))
            .is_some();
        let nee = m.sun_next_event && (sun || lights.lamps().next().is_some());
        let order = m.max_order.unwrap_or(u16::MAX);
        let counted =
            |p: &photon::StoredPhoton| p.scatter_order() <= order && !(nee && p.is_direct());
        if let Some(c) = inscatter::InScatterCache::build(stored, &inputs, counted) {
            return (None, Some(c));
        }
    }
    let beams = beam_index(plan, stored, map, settings.beam_k, m.max_radius);
    (beams, None)
}

/// Whether the floor's own points read the floor cache: asked for
/// (`floor_cache_k` > 0) and no lamp in the scene, whose pools on the floor
/// are narrower than the cache's kernel.
fn floor_cache_wanted(lights: &lights::Lights, settings: &settings::Settings) -> bool {
    settings.march.floor_cache_k > 0 && lights.lamps().next().is_none()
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
            let win = footprint_window(*at_m, *footprint_m, area);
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

/// A radiometer's footprint square as a tally window over `area`.
fn footprint_window(
    at_m: [f64; 2],
    footprint_m: Option<f64>,
    area: &PropagationArea,
) -> tally::Window {
    let w = footprint_m
        .unwrap_or(crate::scene::plan::DEFAULT_FOOTPRINT_M)
        .min(area.side_m);
    tally::Window {
        center: [at_m[0] - area.center_m[0], at_m[1] - area.center_m[1]],
        half: 0.5 * w,
        gain: (area.side_m * area.side_m) / (w * w),
        period_half: 0.5 * area.side_m,
    }
}

/// Pass 1 (tallies) and, where the plan needs it, the storing photon pass
/// and the photon map.
pub fn trace_light(scene: &ir::Scene, opts: &RenderOptions) -> Result<LightField, String> {
    trace_light_reusing(scene, &scene.plan(), opts, None)
}

/// [`trace_light`], with the photon map, floor map and beam index taken from
/// `maps` when given: pass 1 (the radiometers' tallies) alone runs. For an
/// edit that changes only what pass 1 tallies (a radiometer's depths, view
/// or footprint) while the map's inputs stay as they were (watch's
/// `maps` key). The map was sized from the earlier pass 1's statistics, so
/// the result is statistically, not bit-for-bit, that of a fresh render.
pub fn trace_light_reusing(
    scene: &ir::Scene,
    plan: &Plan,
    opts: &RenderOptions,
    maps: Option<&LightField>,
) -> Result<LightField, String> {
    let settings = settings::Settings::resolve(scene, opts);
    let (quality, seed) = (settings.quality, settings.seed);
    let (preset_shots, preset_stored) = (settings.preset_photons, settings.stored_photons);
    let fixed_photons = settings.photons;
    let plan = plan.clone();
    let mut warnings = Vec::new();
    let mut timer = Timer {
        times: Default::default(),
    };
    let lights = lights::Lights::new(scene);
    if let Some(h) = &scene.surface.heightfield {
        warnings.push("waves are rendered by their slopes on the mean plane (normal mapping): no crest shadowing or focusing".to_string());
        if !inhomogeneous(scene) && crate::scene::plan::wave_period_square(h).is_none() {
            warnings.push(format!(
                "the waves' extent {} m × {} m has no common multiple of 16 periods or fewer: the radiometers' periodic square holds a part of a period in one direction, where the mean slope is not zero (bias of a few %); make one extent a multiple of the other",
                h.extent_m[0], h.extent_m[1]
            ));
        }
    }
    if inhomogeneous(scene)
        && scene
            .sensors
            .iter()
            .any(|s| matches!(s, ir::Sensor::Radiometer { .. }))
    {
        warnings.push("radiometers average over their footprint squares (Lw where its light leaves the surface); above-surface Eu averages the whole propagation area".to_string());
    }
    let column = medium::Column::new(scene)?;
    let (planes, owners) = tally_planes(scene, &plan);
    let depths = planes.depths.clone();
    let needs_map = plan.enabled(Pass::VolumePhotonMap);
    let needs_surface = plan.enabled(Pass::SurfacePhotonMap);
    let area = &plan.propagation_area;
    // The radiometers' pass 1 may shoot over a smaller square of its own.
    let tally_area = plan.radiometer_area.as_ref().unwrap_or(area);
    let measured = measured_quantities(scene);
    let mut set = photon_pass::PassOneSettings {
        photons: 0, // set below: fixed, preset or target-driven
        seed,
        planes,
        store_photons: false,
        store_surface: false,
        area_side: tally_area.side_m,
        area_center: tally_area.center_m,
        views: water_leaving_views(scene, tally_area),
        importance: None,
        expected_upwelling: settings.expected_upwelling && reads_upwelling(scene),
        follow_peak: settings.lw_follow_peak,
        lw_cone_deg: settings.lw_cone_deg,
    };
    let ctl = opts.control();
    // One traced pass, shown as a progress stage of its photons.
    let trace = |what: &str, set: &photon_pass::PassOneSettings| {
        ctl.stage(what, set.photons, || {
            photon_pass::trace_cancellable(scene, &lights, &column, set, ctl)
        })
    };
    let mut target_report = None;
    let p1 = match fixed_photons {
        Some(n) => {
            set.photons = n;
            timer
                .time("pass1", || trace("pass 1", &set))
                .ok_or(CANCELLED)?
        }
        None if measured.is_empty() => {
            set.photons = preset_shots;
            timer
                .time("pass1", || trace("pass 1", &set))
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
            let mut pilot = timer
                .time("pass1", || trace("pass 1", &set))
                .ok_or(CANCELLED)?;
            // Light asked for deep down: splitting at depth planes, and the
            // pilot again with it.
            let deepest = asked.iter().map(|p| depths[*p]).fold(0.0, f64::max);
            if settings.splitting && needs_splitting(&pilot, &asked, &lights) {
                let imp = timer
                    .time("pass1", || {
                        importance_pilot(scene, &lights, &column, &set, deepest, ctl)
                    })
                    .ok_or(CANCELLED)?;
                if imp.worth_it() {
                    set.importance = Some(imp);
                    pilot = timer
                        .time("pass1", || trace("pass 1", &set))
                        .ok_or(CANCELLED)?;
                }
            }
            let pilot_error = worst(&pilot);
            // The cap bounds photon histories, copies included, so that
            // splitting cannot make a run longer than the cap allows.
            let b = &pilot.budget;
            let histories = (b.shot + b.split) as f64 / b.shot.max(1) as f64;
            let cap = ((cap as f64 / histories) as u64).max(target::PILOT_PHOTONS);
            let (n, capped) = target::photons_for(target::PILOT_PHOTONS, pilot_error, goal, cap);
            let p1 = if n == target::PILOT_PHOTONS {
                pilot
            } else {
                set.photons = n;
                timer
                    .time("pass1", || trace("pass 1", &set))
                    .ok_or(CANCELLED)?
            };
            let missed = target::missed_values(
                &p1,
                &asked,
                &depths,
                &measured,
                &lights,
                &scene.bands.center_nm,
                goal,
                capped,
            );
            let requested = asked.len() * measured.len() * scene.bands.len();
            if let Some(w) = target::missed_warning(goal, &missed, requested) {
                warnings.push(w);
            }
            target_report = Some(target::TargetReport {
                target: goal,
                pilot_photons: target::PILOT_PHOTONS,
                pilot_error,
                photons: n,
                capped,
                achieved: worst(&p1),
                missed,
                splitting: p1.importance.as_ref().map(|imp| target::Splitting {
                    importance_pilot_photons: target::PILOT_PHOTONS,
                    deepest_target_weight: imp.deepest_target(),
                    planes: imp.plane_count(),
                    copies: p1.budget.split,
                    rouletted: p1.budget.rouletted,
                }),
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
                .map(|k| {
                    lights.per_nm(k, p1.area_side) * p1.tally.sum[0][p][k] / p1.budget.shot as f64
                })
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
    let mut cache = None;
    if let Some(old) = maps.filter(|_| needs_map || needs_surface) {
        map = old.map.clone();
        surface_map = old.surface_map.clone();
        beam_idx = old.beams.clone();
        cache = old.cache.clone();
        map_shots = old.map_shots;
        max_radius_m = old.max_radius_m;
    } else if needs_map || needs_surface {
        let per_shot = (p1.budget.scattered as f64 / p1.budget.shot.max(1) as f64).max(1e-3);
        map_shots = if needs_map {
            // At least 10 000 histories, unless that many would store more
            // than 10× the map's size: in water that scatters a million
            // times per metre each history stores thousands (10 000 of them
            // filled 3.4 GB from 5000 pass-1 photons).
            let floor = ((10.0 * preset_stored as f64 / per_shot).ceil() as u64).clamp(1, 10_000);
            ((preset_stored as f64 / per_shot).ceil() as u64).clamp(floor, 50_000_000)
        } else {
            preset_shots
        };
        set.photons = map_shots;
        set.seed = seed ^ 0x9E37_79B9_7F4A_7C15;
        set.store_photons = needs_map;
        set.store_surface = needs_surface;
        // The map's photons stay analog: equal flux is what its density
        // estimates assume.
        set.importance = None;
        set.planes = tally::Planes::default();
        set.views = Vec::new();
        set.area_side = area.side_m;
        set.area_center = area.center_m;
        let pass = timer
            .time("photon_pass", || trace("photon map pass", &set))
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
                    ctl.stage("photon map build", 0, || {
                        photon_map::PhotonMap::build(&pass.stored, origin)
                    })
                })
                .map_err(|e| e.to_string())?;
            let (b, c) = timer.time("beam_build", || {
                camera_sources(
                    scene,
                    &plan,
                    &column,
                    &lights,
                    &pass.stored,
                    &built,
                    &settings,
                )
            });
            beam_idx = b.map(Arc::new);
            cache = c.map(Arc::new);
            map = Some(Arc::new(built));
        }
        if needs_surface {
            let floor =
                |x: f64, y: f64| (column.floor_depth_at(x, y), column.floor_normal_z_at(x, y));
            let has_floor = column.solids.floor.is_some() || column.bottom.is_some();
            let cache = (has_floor && floor_cache_wanted(&lights, &settings)).then_some(
                floor_cache::FloorCacheInputs {
                    floor: &floor,
                    area_center: area.center_m,
                    area_side: area.side_m,
                    origin,
                    nb,
                    k: settings.march.floor_cache_k,
                },
            );
            surface_map = Some(Arc::new(
                timer
                    .time("map_build", || {
                        floor_light::FloorLight::build(&pass.surface, origin, nb, cache.as_ref())
                    })
                    .map_err(|e| e.to_string())?,
            ));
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
        cache,
        maps_reused: maps.is_some() && (needs_map || needs_surface),
    })
}

/// Whether an analog pilot's light at the deepest plane asked for falls
/// below [`importance::WORTH_SPLITTING`] of the incident in some lit band
/// (Ed + Eu per photon shot; none at all counts).
fn needs_splitting(pilot: &photon_pass::PassOne, asked: &[usize], lights: &lights::Lights) -> bool {
    let Some(&deep) = asked.iter().max() else {
        return false;
    };
    let n = pilot.budget.shot.max(1) as f64;
    let t = &pilot.tally;
    let ed_above = lights.reference_irradiance(pilot.area_side);
    (0..ed_above.len()).any(|b| {
        ed_above[b] > 0.0
            && (t.sum[0][deep][b] + t.sum[1][deep][b]) / n < importance::WORTH_SPLITTING
    })
}

/// The depth importance from an analog pilot of its own (an independent
/// stream, so the windows do not depend on the photons they steer) over
/// [`importance::DepthImportance::grid`] down to `deepest` m.
fn importance_pilot(
    scene: &ir::Scene,
    lights: &lights::Lights,
    column: &medium::Column,
    set: &photon_pass::PassOneSettings,
    deepest: f64,
    ctl: crate::render::control::Control,
) -> Option<importance::DepthImportance> {
    let grid = importance::DepthImportance::grid(deepest);
    let pilot_set = photon_pass::PassOneSettings {
        photons: target::PILOT_PHOTONS,
        seed: set.seed ^ 0x1A9F_0000_D33D_0001,
        planes: tally::Planes::global(grid.clone()),
        views: Vec::new(),
        importance: None,
        ..set.clone()
    };
    let p = ctl.stage("pass 1 (depth pilot)", pilot_set.photons, || {
        photon_pass::trace_cancellable(scene, lights, column, &pilot_set, ctl)
    })?;
    Some(importance::DepthImportance::from_pilot(&p, &grid, column))
}

/// The views of the scene's radiometers, (zenith, azimuth) in degrees
/// (nadir for a radiometer without one): pass 1 estimates the water-leaving
/// radiance toward each. In a horizontally homogeneous scene each distinct
/// view once, in order of first appearance; in one that varies across the
/// water one per radiometer, in order, since each averages its own footprint.
pub fn radiometer_views(scene: &ir::Scene) -> Vec<[f64; 2]> {
    let per_radiometer = inhomogeneous(scene);
    let mut out: Vec<[f64; 2]> = Vec::new();
    for s in &scene.sensors {
        if let ir::Sensor::Radiometer { view_deg, .. } = s {
            let v = view_deg.unwrap_or([0.0, 0.0]);
            if per_radiometer || !out.contains(&v) {
                out.push(v);
            }
        }
    }
    out
}

/// The row of [`radiometer_views`] that holds `sensor`'s water-leaving radiance.
pub fn radiometer_view_row(scene: &ir::Scene, sensor: &ir::Sensor) -> Option<usize> {
    let ir::Sensor::Radiometer { view_deg, .. } = sensor else {
        return None;
    };
    if inhomogeneous(scene) {
        let name = sensor.name();
        return scene
            .sensors
            .iter()
            .filter(|s| matches!(s, ir::Sensor::Radiometer { .. }))
            .position(|s| s.name() == name);
    }
    let v = view_deg.unwrap_or([0.0, 0.0]);
    radiometer_views(scene).iter().position(|x| *x == v)
}

/// [`radiometer_views`] as pass 1 takes them: directions, and footprints
/// where the scene varies across the water.
fn water_leaving_views(scene: &ir::Scene, area: &PropagationArea) -> Vec<water_leaving::View> {
    let views = radiometer_views(scene);
    let windows: Vec<Option<tally::Window>> = if inhomogeneous(scene) {
        scene
            .sensors
            .iter()
            .filter_map(|s| match s {
                ir::Sensor::Radiometer {
                    at_m, footprint_m, ..
                } => Some(Some(footprint_window(*at_m, *footprint_m, area))),
                _ => None,
            })
            .collect()
    } else {
        vec![None; views.len()]
    };
    views
        .iter()
        .zip(windows)
        .map(|(v, window)| water_leaving::View {
            dir: water_leaving::view_vector(v[0], v[1]),
            window,
        })
        .collect()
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
/// Whether a radiometer reads Eu or Eou, the only use of the expected upward
/// crossings (which cost up to 40 % of a pass 1 that only Lw needs).
pub fn reads_upwelling(scene: &ir::Scene) -> bool {
    measured_quantities(scene)
        .iter()
        .any(|q| matches!(q, ir::Quantity::Eu | ir::Quantity::Eou))
}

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
