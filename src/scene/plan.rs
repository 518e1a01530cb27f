//! The effects plan: which passes a scene needs, each with the reason, derived
//! from the scene graph alone. The renderer runs exactly the enabled passes
//! and nothing else allocates; `shoal compile --emit plan` prints this, and
//! `report.json` repeats it with what actually ran.

use crate::scene::ir;
use serde::Serialize;

/// The renderer's passes, by name. The names are what `--emit plan` and
/// `report.json` print.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Pass {
    SunPhotons,
    MoonPhotons,
    SkyPhotons,
    LampPhotons,
    WaveSurface,
    VolumePhotonMap,
    BoundaryMap,
    Bottom,
    SurfacePhotonMap,
    Objects,
    CameraMarch,
    ReferencePaths,
    Radiometers,
    SpectralCollection,
    InelasticScattering,
    Polarisation,
    Emission,
}

impl Pass {
    /// The pass's name in reports.
    pub const fn name(self) -> &'static str {
        match self {
            Pass::SunPhotons => "sun_photons",
            Pass::MoonPhotons => "moon_photons",
            Pass::SkyPhotons => "sky_photons",
            Pass::LampPhotons => "lamp_photons",
            Pass::WaveSurface => "wave_surface",
            Pass::VolumePhotonMap => "volume_photon_map",
            Pass::BoundaryMap => "boundary_map",
            Pass::Bottom => "bottom",
            Pass::SurfacePhotonMap => "surface_photon_map",
            Pass::Objects => "objects",
            Pass::CameraMarch => "camera_march",
            Pass::ReferencePaths => "reference_paths",
            Pass::Radiometers => "radiometers",
            Pass::SpectralCollection => "spectral_collection",
            Pass::InelasticScattering => "inelastic_scattering",
            Pass::Polarisation => "polarisation",
            Pass::Emission => "emission",
        }
    }
}

impl Pass {
    /// The photon pass of each light kind, in emission order. A pass of
    /// pass 1 that a light owns: watch re-runs it with the light field, and
    /// its time is pass 1's.
    pub const LIGHTS: [Pass; 4] = [
        Pass::SunPhotons,
        Pass::MoonPhotons,
        Pass::SkyPhotons,
        Pass::LampPhotons,
    ];

    /// Whether this is a light's photon pass ([`Pass::LIGHTS`]).
    pub fn is_light(self) -> bool {
        Pass::LIGHTS.contains(&self)
    }
}

impl std::fmt::Display for Pass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One pass of the renderer.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlannedPass {
    pub name: Pass,
    pub enabled: bool,
    pub reason: String,
}

/// How the propagation area (where pass-1 photons enter the water) is chosen.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PropagationArea {
    /// Centre (x, y), m.
    pub center_m: [f64; 2],
    /// Side of the square, m.
    pub side_m: f64,
    /// Whether photons leaving it sideways re-enter on the far side
    /// (exact for a horizontally homogeneous scene).
    pub periodic: bool,
    pub reason: String,
}

/// The plan.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Plan {
    pub passes: Vec<PlannedPass>,
    /// Band indices simulated (all bands sensors report).
    pub bands_simulated: Vec<usize>,
    pub propagation_area: PropagationArea,
    /// Where the radiometers' pass 1 shoots its photons, when that differs
    /// from the propagation area (see `radiometer_area`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radiometer_area: Option<PropagationArea>,
    /// Effects the scene does not ask for, always off in this build.
    pub effects_off: Vec<PlannedPass>,
}

impl Plan {
    /// Whether a pass is enabled.
    pub fn enabled(&self, name: Pass) -> bool {
        self.passes.iter().any(|p| p.name == name && p.enabled)
    }
}

/// Optical depth from the surface to the bottom beyond which the bottom's
/// contribution is negligible: light reaching it and coming back is damped by
/// at least exp(−2·τ) ≤ e⁻⁴⁰ ≈ 4e−18 relative to the incident light.
pub const BOTTOM_OPTICAL_DEPTH_LIMIT: f64 = 20.0;

fn pass(name: Pass, enabled: bool, reason: impl Into<String>) -> PlannedPass {
    PlannedPass {
        name,
        enabled,
        reason: reason.into(),
    }
}

/// Derives the plan from a scene.
impl ir::Scene {
    /// The effects plan of this scene: every pass, whether it runs, and
    /// why. Computed afresh (it is cheap, and a scene's fields may have
    /// changed): a pipeline computes it once and hands it on.
    pub fn plan(&self) -> Plan {
        plan(self)
    }
}

/// The moon's photons run when it is up and bright; at night it is also
/// the disk that next-event estimation follows.
fn moon_pass(scene: &ir::Scene, sun_on: bool) -> PlannedPass {
    let Some(m) = scene.moon() else {
        return pass(Pass::MoonPhotons, false, "the scene has no moon");
    };
    if m.zenith_deg >= 90.0 {
        let why = format!(
            "the moon is below the horizon (zenith {:.2}°)",
            m.zenith_deg
        );
        return pass(Pass::MoonPhotons, false, why);
    }
    if m.irradiance.iter().all(|e| *e <= 0.0) {
        let why = "the moon's irradiance is zero in every band";
        return pass(Pass::MoonPhotons, false, why);
    }
    let light = if m.placeholder {
        "placeholder irradiance (Lambert sphere)"
    } else {
        "measured irradiance"
    };
    let role = if sun_on {
        "its light by photons beside the sun's"
    } else {
        "the disk next-event estimation follows"
    };
    let why = format!(
        "the moon is above the horizon (zenith {:.2}°, phase {:.1}°; {light}): {role}",
        m.zenith_deg, m.phase_angle_deg
    );
    pass(Pass::MoonPhotons, true, why)
}

pub fn plan(scene: &ir::Scene) -> Plan {
    let nb = scene.bands.len();
    let mut passes = Vec::new();

    // Sources.
    let sun_on = scene
        .sun()
        .is_some_and(|s| s.zenith_deg < 90.0 && s.irradiance.iter().any(|e| *e > 0.0));
    passes.push(pass(
        Pass::SunPhotons,
        sun_on,
        match scene.sun() {
            None => "the scene has no sun".to_string(),
            Some(s) if s.zenith_deg >= 90.0 => {
                format!("the sun is below the horizon (zenith {:.2}°)", s.zenith_deg)
            }
            Some(s) if s.irradiance.iter().all(|e| *e <= 0.0) => {
                "the sun's irradiance is zero in every band".to_string()
            }
            Some(s) => format!("the sun is above the horizon (zenith {:.2}°)", s.zenith_deg),
        },
    ));
    passes.push(moon_pass(scene, sun_on));
    let sky_on = scene
        .sky()
        .is_some_and(|s| s.radiance.iter().any(|r| *r > 0.0));
    passes.push(pass(
        Pass::SkyPhotons,
        sky_on,
        match scene.sky() {
            None => "the scene has no sky",
            Some(_) if !sky_on => "the sky's radiance is zero in every band",
            Some(_) => "the sky has radiance",
        },
    ));

    passes.push(lamp_pass(scene));

    // Surface.
    let waves = scene.surface.heightfield.is_some();
    passes.push(pass(
        Pass::WaveSurface,
        waves,
        if waves {
            "the surface has a wave spectrum: FFT height field"
        } else {
            "no waves: analytic plane intersection"
        },
    ));

    // Water column.
    let scattering = scene
        .medium
        .slabs
        .iter()
        .any(|s| s.scatterers.iter().any(|sc| sc.b.iter().any(|b| *b > 0.0)));
    let cameras = scene
        .sensors
        .iter()
        .any(|s| matches!(s, ir::Sensor::Camera { .. }));
    let radiometers: Vec<&ir::Sensor> = scene
        .sensors
        .iter()
        .filter(|s| matches!(s, ir::Sensor::Radiometer { .. }))
        .collect();
    let lu_asked = radiometers.iter().any(|s| matches!(s, ir::Sensor::Radiometer { measure, .. } if measure.contains(&ir::Quantity::Lu)));
    let reference = scene.render.integrator == ir::Integrator::Path;
    let needs_map = scattering && (cameras || lu_asked) && !reference;
    passes.push(pass(
        Pass::VolumePhotonMap,
        needs_map,
        if reference {
            "integrator = path: the reference path tracer renders radiance, no photon map".to_string()
        } else if !scattering {
            "no scattering anywhere in the water (b = 0 in every band and slab): transmittance and surface/bottom terms only".to_string()
        } else if !(cameras || lu_asked) {
            "no sensor needs in-scattered radiance (radiometer irradiances come from exact plane-crossing tallies)".to_string()
        } else {
            "the water scatters and a sensor needs radiance".to_string()
        },
    ));
    passes.push(pass(
        Pass::BoundaryMap,
        needs_map,
        if needs_map {
            "density estimates near the surface and bottom need the boundary correction"
        } else {
            "no photon map"
        },
    ));

    // Bottom within reach?
    let bottom = match &scene.bottom {
        None => pass(
            Pass::Bottom,
            false,
            "the scene has no bottom (unbounded water column)",
        ),
        Some(b) => {
            // From the surface, or from the deepest lamp in the water (an
            // ROV's lamps light a floor the sky's light never reaches).
            let lamp = scene
                .lamps()
                .map(|l| (-l.position_m[2]).clamp(0.0, b.shallowest_m()))
                .fold(0.0, f64::max);
            let tau = (0..nb)
                .map(|band| {
                    optical_depth(scene, b.shallowest_m(), band) - optical_depth(scene, lamp, band)
                })
                .fold(f64::INFINITY, f64::min);
            if tau > BOTTOM_OPTICAL_DEPTH_LIMIT {
                pass(
                    Pass::Bottom,
                    false,
                    format!(
                        "the bottom at {} m is out of reach: optical depth {tau:.1} > {BOTTOM_OPTICAL_DEPTH_LIMIT} in every band",
                        b.shallowest_m()
                    ),
                )
            } else if b.reflectance.iter().all(|r| *r == 0.0) {
                pass(
                    Pass::Bottom,
                    true,
                    "black bottom: absorbs, reflects nothing",
                )
            } else {
                pass(
                    Pass::Bottom,
                    true,
                    format!(
                        "the bottom at {} m is within reach (least optical depth {tau:.2})",
                        b.shallowest_m()
                    ),
                )
            }
        }
    };
    let bottom_lit = bottom.enabled;
    passes.push(bottom);
    let shaped = scene
        .bottom
        .as_ref()
        .is_some_and(|b| b.bathymetry.is_some());
    let objects = !scene.objects.is_empty();
    let lamps = scene.has_lamps();
    // Radiometers' Lu is marched through the map too, and sees the floor.
    let marches = cameras || (lu_asked && needs_map);
    let surface_map = marches && !reference && ((bottom_lit && (shaped || lamps)) || objects);
    passes.push(pass(
        Pass::SurfacePhotonMap,
        surface_map,
        if surface_map && lamps && !shaped && !objects {
            "a camera or a radiometer's marched Lu sees the floor under lamps: its irradiance varies across it, estimated from the density of photons arriving there (the lamps' direct light by next-event estimation)"
        } else if surface_map {
            "a camera or a radiometer's marched Lu sees a shaped sea floor or objects: their irradiance varies across them, estimated from the density of photons arriving there"
        } else if !shaped && !objects && !lamps {
            "flat floor and no objects: the floor's irradiance is the exact plane tally at its depth"
        } else if !marches || reference {
            "no photon-map camera or marched Lu looks at the floor or objects"
        } else {
            "the floor is out of reach"
        },
    ));

    passes.push(pass(
        Pass::Objects,
        !scene.objects.is_empty(),
        if scene.objects.is_empty() {
            "no objects: no BVH".to_string()
        } else {
            format!(
                "{} object(s): meshes in a BVH, hit by photons in air and water and by camera rays",
                scene.objects.len()
            )
        },
    ));
    passes.push(pass(
        Pass::CameraMarch,
        cameras,
        if cameras {
            "the scene has cameras"
        } else {
            "no camera"
        },
    ));
    passes.push(pass(
        Pass::ReferencePaths,
        reference && (cameras || !radiometers.is_empty()),
        if !reference {
            "integrator = photon_map: radiance from the photon map"
        } else if cameras || lu_asked {
            "integrator = path: radiance by brute-force backward path tracing (slow, unbiased)"
        } else if !radiometers.is_empty() {
            "integrator = path: the radiometers' above-surface Lw by brute-force backward path tracing (slow, unbiased)"
        } else {
            "integrator = path, but no sensor needs radiance"
        },
    ));
    passes.push(pass(
        Pass::Radiometers,
        !radiometers.is_empty(),
        if radiometers.is_empty() {
            "no radiometer: no plane-crossing tallies"
        } else {
            "the scene has radiometers: plane-crossing tallies in pass 1"
        },
    ));
    passes.push(pass(
        Pass::SpectralCollection,
        needs_map && nb > 1,
        if nb == 1 {
            "one band: the core search alone gives the estimate"
        } else if needs_map {
            "several bands: core search + per-band expanded search"
        } else {
            "no photon map"
        },
    ));

    let effects_off = vec![
        pass(
            Pass::InelasticScattering,
            false,
            "not asked for: no Raman or fluorescence in the scene",
        ),
        pass(
            Pass::Polarisation,
            false,
            "not asked for: scalar radiative transfer",
        ),
        pass(
            Pass::Emission,
            false,
            "not asked for: no bioluminescence in the scene",
        ),
    ];

    Plan {
        passes,
        bands_simulated: (0..nb).collect(),
        propagation_area: propagation_area(scene),
        radiometer_area: radiometer_area(scene),
        effects_off,
    }
}

/// The lamps' pass: each lamp, where it is and how its light reaches what
/// the sensors see.
fn lamp_pass(scene: &ir::Scene) -> PlannedPass {
    let lit: Vec<&ir::Lamp> = scene
        .lamps()
        .filter(|l| l.intensity.iter().any(|i| *i > 0.0))
        .collect();
    if lit.is_empty() {
        return pass(
            Pass::LampPhotons,
            false,
            if !scene.has_lamps() {
                "the scene has no lamp"
            } else {
                "every lamp's intensity is zero in every band"
            },
        );
    }
    let each: Vec<String> = lit
        .iter()
        .map(|l| {
            if l.position_m[2] < 0.0 {
                format!(
                    "`{}` under water (its direct light in the water by next-event estimation)",
                    l.name
                )
            } else {
                format!(
                    "`{}` above the water (its direct light on objects by next-event estimation; into the water {})",
                    l.name,
                    if surface_flat(scene) {
                        "by next-event estimation along its refracted path"
                    } else {
                        "through the waves by photons"
                    }
                )
            }
        })
        .collect();
    pass(
        Pass::LampPhotons,
        true,
        format!(
            "{} lamp(s) shine: {}; photons leave each in proportion to its power",
            lit.len(),
            each.join(", ")
        ),
    )
}

/// Whether the surface is flat (no waves, no sub-grid slopes): a lamp in
/// the air then reaches the water along one refracted path.
fn surface_flat(scene: &ir::Scene) -> bool {
    scene.surface.heightfield.is_none() && scene.surface.subgrid_wind_mps <= 0.0
}

/// Optical depth c·z from the surface to `depth` in one band.
pub fn optical_depth(scene: &ir::Scene, depth: f64, band: usize) -> f64 {
    let mut tau = 0.0;
    for s in &scene.medium.slabs {
        let top = s.top_m.min(depth);
        let bot = s.bottom_m.unwrap_or(f64::INFINITY).min(depth);
        if bot > top {
            tau += s.c(band) * (bot - top);
        }
    }
    tau
}

/// Side of the square a radiometer averages over when the scene is not
/// horizontally homogeneous and the sensor names no `footprint`, m: wide
/// enough for a useful error at a few million photons over a harbour-sized
/// area, narrow against the length over which a sloping floor changes depth.
pub const DEFAULT_FOOTPRINT_M: f64 = 10.0;

/// Where pass-1 photons enter the water.
///
/// A horizontally homogeneous scene (flat or statistically uniform surface,
/// flat floor, no objects) has the same light field at every (x, y): a
/// small periodic square centred on the sensors gives the same answers as an
/// infinite one. A bathymetry grid or objects make the light field depend on
/// (x, y), so the area must cover everything the sensors see: the grid, the
/// objects' surroundings, the cameras' footprints on the water and the
/// radiometers' footprints. It stays periodic (a photon leaving one side
/// re-enters on the other), which keeps the light at the edges from
/// draining away.
/// The periodic square of a horizontally homogeneous scene without waves.
pub const HOMOGENEOUS_SIDE_M: f64 = 10.0;

/// The side of the smallest periodic square of at least
/// [`HOMOGENEOUS_SIDE_M`] that holds a whole number of the height field's
/// periods in x and in y, if the longer period times at most 16 is a whole
/// number of the shorter.
///
/// Why: pass 1 wraps photons at the square's edges. Over a part of a
/// period the waves' mean slope is not zero, so the facets intercept more
/// or less than the sun's horizontal irradiance: on a 10 m square of a
/// 20 m Pierson–Moskowitz field the mean facet weight was 0.975, and Ed at
/// 6 m came out 2.3 % low against the reference tracer averaged over the
/// whole period (tests/reference.rs).
pub fn wave_period_square(h: &ir::HeightField) -> Option<f64> {
    let [ex, ey] = h.extent_m;
    if !(ex > 0.0 && ey > 0.0 && ex.is_finite() && ey.is_finite()) {
        return None;
    }
    let (long, short) = (ex.max(ey), ex.min(ey));
    let base = (1..=16u32).map(|k| k as f64 * long).find(|s| {
        let r = s / short;
        (r - r.round()).abs() < 1e-9 * r
    })?;
    Some(base * (HOMOGENEOUS_SIDE_M / base).ceil().max(1.0))
}

fn propagation_area(scene: &ir::Scene) -> PropagationArea {
    let pts: Vec<[f64; 2]> = scene
        .sensors
        .iter()
        .map(|s| match s {
            ir::Sensor::Radiometer { at_m, .. } => *at_m,
            ir::Sensor::Camera { look_at_m, .. } => [look_at_m[0], look_at_m[1]],
        })
        .collect();
    let grid = scene.bottom.as_ref().and_then(|b| b.bathymetry.as_ref());
    let homogeneous = scene.objects.is_empty() && grid.is_none() && !scene.has_lamps();
    if homogeneous {
        let center = if pts.is_empty() {
            [0.0, 0.0]
        } else {
            let n = pts.len() as f64;
            [
                pts.iter().map(|p| p[0]).sum::<f64>() / n,
                pts.iter().map(|p| p[1]).sum::<f64>() / n,
            ]
        };
        return PropagationArea {
            center_m: center,
            side_m: HOMOGENEOUS_SIDE_M,
            periodic: true,
            reason: "horizontally homogeneous scene: a 10 m periodic square centred on the sensors is exact".into(),
        };
    }
    let mut scene_box = Bounds::EMPTY;
    let mut covers = Vec::new();
    if let Some(g) = grid {
        let (a, b) = g.extent_m();
        scene_box.grow(a, 0.0);
        scene_box.grow(b, 0.0);
        covers.push("the bathymetry grid");
    }
    for o in &scene.objects {
        scene_box.grow([o.placement.position_m[0], o.placement.position_m[1]], 30.0);
    }
    if !scene.objects.is_empty() {
        covers.push("30 m around each object");
    }
    let lamp_margin = lamp_margin_m(scene);
    for l in scene.lamps() {
        scene_box.grow([l.position_m[0], l.position_m[1]], lamp_margin);
    }
    let lamp_cover = format!("{lamp_margin:.0} m around each lamp");
    if scene.has_lamps() {
        covers.push(&lamp_cover);
    }
    let mut cameras = Bounds::EMPTY;
    for s in &scene.sensors {
        match s {
            ir::Sensor::Radiometer {
                at_m, footprint_m, ..
            } => {
                scene_box.grow(*at_m, footprint_m.unwrap_or(DEFAULT_FOOTPRINT_M));
            }
            ir::Sensor::Camera { .. } => {
                for p in camera_footprint(s) {
                    cameras.grow(p, 0.0);
                }
            }
        }
    }
    if scene
        .sensors
        .iter()
        .any(|s| matches!(s, ir::Sensor::Radiometer { .. }))
    {
        covers.push("the radiometers' footprints");
    }
    if scene.render.area == ir::AreaCover::CameraViews && cameras.side() > 0.0 {
        scene_box.grow(cameras.lo, 0.0);
        scene_box.grow(cameras.hi, 0.0);
        covers.push("the cameras' views (render { area = camera_views })");
    }
    let Bounds { lo, hi } = scene_box;
    let side = (hi[0] - lo[0]).max(hi[1] - lo[1]).clamp(1.0, 5_000.0);
    PropagationArea {
        center_m: [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])],
        side_m: side,
        periodic: true,
        reason: format!(
            "{} make(s) the light field vary across the water: a {side:.0} m square covering {}",
            if grid.is_some() {
                "the bathymetry"
            } else if scene.objects.is_empty() {
                "lamps"
            } else {
                "objects"
            },
            covers.join(", ")
        ),
    }
}

/// An axis-aligned box on the water, m.
#[derive(Clone, Copy, Debug)]
struct Bounds {
    lo: [f64; 2],
    hi: [f64; 2],
}

impl Bounds {
    const EMPTY: Bounds = Bounds {
        lo: [f64::INFINITY; 2],
        hi: [f64::NEG_INFINITY; 2],
    };

    /// Grows the box to hold the square of half-side `r` around `p`.
    fn grow(&mut self, p: [f64; 2], r: f64) {
        for k in 0..2 {
            self.lo[k] = self.lo[k].min(p[k] - r);
            self.hi[k] = self.hi[k].max(p[k] + r);
        }
    }

    /// The longer side (0 for an empty box).
    fn side(&self) -> f64 {
        (self.hi[0] - self.lo[0])
            .max(self.hi[1] - self.lo[1])
            .max(0.0)
    }
}

/// The cameras that see the water beyond the propagation area of a scene
/// that varies across the water: the area's side, m, and per such camera
/// (index in `scene.sensors`, how far beyond, m). More than 1 % of the
/// area's side counts; underwater cameras are judged by the 20 m around
/// them and the point they look at.
pub fn camera_views_beyond_area(scene: &ir::Scene) -> (f64, Vec<(usize, f64)>) {
    let area = propagation_area(scene);
    let grid = scene.bottom.as_ref().and_then(|b| b.bathymetry.as_ref());
    if scene.objects.is_empty() && grid.is_none() && !scene.has_lamps() {
        return (area.side_m, Vec::new());
    }
    let h = 0.5 * area.side_m;
    let c = area.center_m;
    let beyond = scene
        .sensors
        .iter()
        .enumerate()
        .filter_map(|(i, s)| {
            let beyond = camera_footprint(s)
                .iter()
                .map(|p| ((p[0] - c[0]).abs() - h).max((p[1] - c[1]).abs() - h))
                .fold(0.0f64, f64::max);
            (beyond > 0.01 * area.side_m).then_some((i, beyond))
        })
        .collect();
    (area.side_m, beyond)
}

/// Margin of the propagation area around each lamp, m: 3 absorption
/// lengths of the least absorbing band and slab (the lamp's light,
/// scattered or not, fades at least as e^{−a r}), plus the lamp's height
/// above the water for one in the air, within 25–200 m (25 m holds the
/// 20 m an underwater camera is judged by, for a torch riding on it). The
/// square wraps, so a lamp's periodic image is at least twice this away.
pub fn lamp_margin_m(scene: &ir::Scene) -> f64 {
    let a_min = least_absorption(scene);
    let height = scene
        .lamps()
        .map(|l| l.position_m[2].max(0.0))
        .fold(0.0, f64::max);
    (RADIOMETER_MARGIN_ABSORPTION_LENGTHS / a_min.max(1e-6) + height).clamp(25.0, 200.0)
}

/// The absorption coefficient of the least absorbing band and slab, 1/m.
fn least_absorption(scene: &ir::Scene) -> f64 {
    scene
        .medium
        .slabs
        .iter()
        .flat_map(|s| s.a.iter().copied())
        .fold(f64::INFINITY, f64::min)
}

/// Absorption lengths of margin around the radiometers' footprints in
/// their own pass-1 square.
pub const RADIOMETER_MARGIN_ABSORPTION_LENGTHS: f64 = 3.0;

/// The square the radiometers' pass 1 shoots over in a scene that varies
/// across the water: their footprints plus a margin of 3 absorption lengths
/// (of the least absorbing band and slab, 10 m at least), when that is
/// smaller than the propagation area. Light reaching a footprint comes from
/// photons that entered the water within a few absorption lengths (a photon
/// travels 1/a on average before it is absorbed, and scattering only turns
/// it), so a footprint 1/500 of a harbour-sized area needs its photons
/// there, not everywhere: at equal photons the variance falls by the ratio
/// of the areas. The square is periodic like the area; a photon wrapping
/// across it sees the floor on the far side, e^{−3} or less of the light at
/// the footprint. Objects shade the water by their real position (rays from
/// the sky are traced in world coordinates).
fn radiometer_area(scene: &ir::Scene) -> Option<PropagationArea> {
    let grid = scene.bottom.as_ref().and_then(|b| b.bathymetry.as_ref());
    if scene.objects.is_empty() && grid.is_none() && !scene.has_lamps() {
        return wave_period_area(scene);
    }
    let a_min = least_absorption(scene);
    let margin = (RADIOMETER_MARGIN_ABSORPTION_LENGTHS / a_min.max(1e-6)).max(10.0);
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for s in &scene.sensors {
        if let ir::Sensor::Radiometer {
            at_m, footprint_m, ..
        } = s
        {
            let r = 0.5 * footprint_m.unwrap_or(DEFAULT_FOOTPRINT_M) + margin;
            for k in 0..2 {
                lo[k] = lo[k].min(at_m[k] - r);
                hi[k] = hi[k].max(at_m[k] + r);
            }
        }
    }
    // The lamps shine from inside the square (it wraps: outside it a lamp
    // would light the footprints from where it is not).
    if lo[0].is_finite() {
        let m = lamp_margin_m(scene);
        for l in scene.lamps() {
            for k in 0..2 {
                lo[k] = lo[k].min(l.position_m[k] - m);
                hi[k] = hi[k].max(l.position_m[k] + m);
            }
        }
    }
    let side = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let full = propagation_area(scene);
    if !side.is_finite() || side >= full.side_m {
        return None;
    }
    Some(PropagationArea {
        center_m: [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])],
        side_m: side,
        periodic: true,
        reason: format!(
            "radiometer tallies: a {side:.0} m square around their footprints with a {margin:.0} m margin (3 absorption lengths at a = {a_min:.3} /m), instead of the {:.0} m area",
            full.side_m
        ),
    })
}

/// The radiometers' square in a horizontally homogeneous scene under FFT
/// waves: a whole number of the waves' periods (see
/// [`wave_period_square`]), where their values are the average over the sea
/// state. The photon map keeps the 10 m square around the sensors: a camera
/// sees the light under the waves where it looks, and a larger square would
/// spread the map thinner (25× on a 50 m field).
fn wave_period_area(scene: &ir::Scene) -> Option<PropagationArea> {
    let h = scene.surface.heightfield.as_ref()?;
    let pts: Vec<[f64; 2]> = scene
        .sensors
        .iter()
        .filter_map(|s| match s {
            ir::Sensor::Radiometer { at_m, .. } => Some(*at_m),
            ir::Sensor::Camera { .. } => None,
        })
        .collect();
    if pts.is_empty() {
        return None;
    }
    let n = pts.len() as f64;
    let center = [
        pts.iter().map(|p| p[0]).sum::<f64>() / n,
        pts.iter().map(|p| p[1]).sum::<f64>() / n,
    ];
    let [ex, ey] = h.extent_m;
    let (side, whole) = match wave_period_square(h) {
        Some(s) => (
            s,
            "a whole number of wave periods, so the waves' slopes average to zero over it",
        ),
        None => (
            ex.max(ey) * (HOMOGENEOUS_SIDE_M / ex.max(ey)).ceil(),
            "NOT a whole number of periods in both directions (no common multiple of 16 periods or fewer): the waves' mean slope over it is not zero",
        ),
    };
    (side != HOMOGENEOUS_SIDE_M).then(|| PropagationArea {
        center_m: center,
        side_m: side,
        periodic: true,
        reason: format!(
            "radiometer tallies under waves of period {ex} m × {ey} m: a {side} m periodic square, {whole}"
        ),
    })
}

/// Where a camera's view meets the mean water surface: the four image
/// corners' rays (clipped to 2 km where they reach the horizon), or 20 m
/// around an underwater camera and the point it looks at.
fn camera_footprint(cam: &ir::Sensor) -> Vec<[f64; 2]> {
    let (
        ir::Sensor::Camera {
            look_at_m: l,
            fov_deg,
            resolution,
            ..
        },
        Some([pos, right, upv, fwd]),
    ) = (cam, cam.camera_axes())
    else {
        return Vec::new();
    };
    let at = glam::DVec3::from_array(*l);
    if pos.z <= 0.0 {
        return [[pos.x, pos.y], [at.x, at.y]]
            .iter()
            .flat_map(|c| [[c[0] - 20.0, c[1] - 20.0], [c[0] + 20.0, c[1] + 20.0]])
            .collect();
    }
    let th = (fov_deg.to_radians() / 2.0).tan();
    let tv = th * resolution[1] as f64 / resolution[0].max(1) as f64;
    let mut out = Vec::new();
    for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        let d = (fwd + right * (sx * th) + upv * (sy * tv)).normalize_or_zero();
        let t = if d.z < -1e-6 {
            (pos.z / -d.z).min(2_000.0)
        } else {
            2_000.0
        };
        let q = pos + d * t;
        out.push([q.x, q.y]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::scene::compile_for_test as compile;

    const BASE: &str = "import std.water\nbands 550 nm\n";

    /// A floor 60 optical depths down is out of the sun's reach but not of
    /// an ROV's lamp 1 m above it; the lamps get their own pass, and their
    /// scene varies across the water.
    #[test]
    fn a_lamp_near_a_deep_floor_brings_it_within_reach() {
        let scene = |lamp: &str| {
            compile(&format!(
                "{BASE}import std.lamps\nsun {{ zenith = 10 deg irradiance = 1 W/m^2/nm }}\n\
                 medium m {{ base = water.slab(a = 0.5 /m, b = 1 /m) }}\n\
                 bottom {{ depth = 40 m reflectance = 0.2 }}\n\
                 sensor eye = camera {{ position = (0 m, 0 m, -38 m) look_at = (0 m, 2 m, -40 m) up = (0, 0, 1) fov = 40 deg resolution = 4 x 4 }}\n{lamp}"
            ))
        };
        let without = plan(&scene(""));
        assert!(!without.enabled(Pass::Bottom) && !without.enabled(Pass::LampPhotons));
        let with = plan(&scene(
            "lamp rov { position = (0 m, 0 m, -39 m) intensity = 1 W/sr/nm }\n",
        ));
        assert!(with.enabled(Pass::Bottom) && with.enabled(Pass::LampPhotons));
        assert!(
            with.enabled(Pass::SurfacePhotonMap),
            "the lamp's spot varies across the floor"
        );
        assert!(with.propagation_area.reason.contains("lamps"));
    }

    /// The radiometers' square under waves holds whole periods: the waves'
    /// own extent when that is ≥ 10 m, a multiple of a short one, the
    /// common multiple of two commensurate extents, none for two that share
    /// no multiple of ≤ 16 periods.
    #[test]
    fn the_square_under_waves_holds_whole_periods() {
        let side = |ex: f64, ey: f64| {
            let s = compile(&format!(
                "{BASE}sun {{ zenith = 10 deg irradiance = 1 W/m^2/nm }}\n\
                 surface {{ waves = pierson_moskowitz(wind = 5 m/s) extent = {ex} m x {ey} m grid = 16 x 16 }}\n\
                 medium m {{ base = water.slab(a = 0.1 /m, b = 0.1 /m) }}\nsensor p = radiometer {{ depths = [1 m] }}"
            ));
            let h = s.surface.heightfield.as_ref().unwrap();
            let p = plan(&s);
            // The map's square stays the 10 m one around the sensors.
            assert_eq!(p.propagation_area.side_m, HOMOGENEOUS_SIDE_M);
            let tallies = p.radiometer_area.map_or(HOMOGENEOUS_SIDE_M, |a| a.side_m);
            (wave_period_square(h), tallies)
        };
        assert_eq!(side(20.0, 20.0), (Some(20.0), 20.0));
        assert_eq!(side(3.0, 3.0), (Some(12.0), 12.0));
        assert_eq!(side(5.0, 10.0), (Some(10.0), 10.0));
        assert_eq!(side(20.0, 40.0), (Some(40.0), 40.0));
        assert_eq!(side(30.0, 20.0), (Some(60.0), 60.0));
        let (none, fallback) = side(20.0, 20.5);
        assert_eq!(none, None);
        assert!(fallback >= 20.5, "{fallback}");
    }

    #[test]
    fn no_scattering_means_no_photon_map() {
        let s = compile(&format!(
            "{BASE}sun {{ zenith = 10 deg irradiance = 1 W/m^2/nm }}\nmedium m {{ base = water.slab(a = 0.1 /m, b = 0 /m) }}\nsensor p = radiometer {{ depths = [1 m] }}"
        ));
        let p = plan(&s);
        assert!(!p.enabled(Pass::VolumePhotonMap));
        assert!(
            p.passes
                .iter()
                .find(|x| x.name == Pass::VolumePhotonMap)
                .unwrap()
                .reason
                .contains("no scattering")
        );
        assert!(
            !p.enabled(Pass::SkyPhotons)
                && p.enabled(Pass::SunPhotons)
                && !p.enabled(Pass::CameraMarch)
        );
        assert!(!p.enabled(Pass::SpectralCollection));
    }

    #[test]
    fn sun_below_horizon_and_far_bottom_are_skipped() {
        let s = compile(&format!(
            "{BASE}sun {{ zenith = 95 deg irradiance = 1 W/m^2/nm }}\nsky {{ radiance = 0.01 W/m^2/sr/nm }}\nmedium m {{ base = water.slab(a = 1 /m, b = 1 /m) }}\nbottom {{ depth = 100 m reflectance = 0.3 }}\nsensor p = radiometer {{ depths = [1 m] measure = [Ed] }}"
        ));
        let p = plan(&s);
        assert!(!p.enabled(Pass::SunPhotons) && p.enabled(Pass::SkyPhotons));
        assert!(!p.enabled(Pass::Bottom), "{:?}", p.passes);
        // Irradiance only: no map needed even though the water scatters.
        assert!(!p.enabled(Pass::VolumePhotonMap));
    }

    #[test]
    fn cameras_in_scattering_water_need_the_map_and_several_bands_the_spectral_step() {
        let s = compile(
            "import std.water\nbands 450 nm .. 550 nm step 50 nm\nsun { zenith = 10 deg irradiance = 1 W/m^2/nm }\nmedium m { base = water.slab(a = 0.1 /m, b = 0.5 /m) }\nsensor c = camera { position = (0 m, 0 m, 10 m) look_at = (0 m, 0 m, 0 m) up = (0, 1, 0) fov = 20 deg resolution = 8 x 8 }",
        );
        let p = plan(&s);
        assert!(
            p.enabled(Pass::VolumePhotonMap)
                && p.enabled(Pass::SpectralCollection)
                && p.enabled(Pass::CameraMarch)
        );
        assert!(
            !p.enabled(Pass::Radiometers)
                && !p.enabled(Pass::Objects)
                && !p.enabled(Pass::WaveSurface)
        );
    }
}
