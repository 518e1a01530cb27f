//! Pass 2: ray marching through the water with in-scattered radiance from
//! the photon map (DESIGN.md §1, Eq. 3):
//!
//!   ΔL(ω) ≈ (1/V) Σ Φ_i β̃(ω_i→ω) · ∫_seg e^{−c t} dt
//!
//! Photons are stored at scattering events, so their density already carries
//! the factor b. Segments are adaptive — no longer than `tau_step` optical
//! depths in the most attenuating band, shortened at slab boundaries — and
//! each segment's sample point is jittered about its centre. The search
//! volume V is the ball cut by the surface, the bottom and the edges of the
//! periodic propagation area (the boundary-map correction with the exact
//! distances of a plane-parallel scene). All bands are estimated at once by
//! the two-step spectral collection.

use super::peak::PEAK_ROULETTE;
pub use super::peak::Peak;
use crate::render::boundary::effective_volume;
use crate::render::lights::lamp::Lamp;
use crate::render::lights::next_event::{Direct, NextEvent, direct_lights};
use crate::render::medium::Column;
use crate::render::phase_table::SmoothedMixture;
use crate::render::photon::StoredPhoton;
use crate::render::photon_map::{PhotonMap, SpectralQuery};
use crate::render::rng::Rng;
use glam::DVec3;

/// Knobs of the march (each trades time for error; see docs/accuracy.md).
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct MarchSettings {
    /// Photons in the core search.
    pub k: usize,
    /// Photons in the core search along camera rays. A radiometer's Lu is
    /// the mean of many marches down one profile, which averages the
    /// estimate's noise; a pixel has a few rays, and where the photon map is
    /// sparse (a harbour-sized area) each ray meets only one or two
    /// independent neighbourhoods within an attenuation length, so there the
    /// renderer uses [`crate::render::INHOMOGENEOUS_MAP_FACTOR`] times this
    /// (a radius nearer the pixel's footprint) unless the caller set the
    /// march settings.
    pub k_camera: usize,
    /// Largest search radius, m.
    pub max_radius: f64,
    /// Expanded / core radius of the spectral step.
    pub expansion: f64,
    /// Half-width in bands of the spectral-shape kernel (see
    /// [`SpectralQuery::band_kernel`]); applied only on band grids no
    /// coarser than [`KERNEL_MAX_STEP_NM`].
    pub band_kernel: usize,
    /// Largest optical depth of one segment.
    pub tau_step: f64,
    /// Largest segment length, m.
    pub max_step: f64,
    /// Stop when the transmittance of every band is below this.
    pub min_transmittance: f64,
    /// Apply the boundary correction to the search volume.
    pub boundary_correction: bool,
    /// Count only photons of scattering order ≤ this (1 = single scattering),
    /// for validation against single-scattering theory; None = all orders.
    pub max_order: Option<u16>,
    /// Half-angle of the cone over which the phase function is averaged in
    /// the in-scatter estimate (see render::phase_table); 0 = exact.
    pub phase_blur_deg: f64,
    /// Forward-peak truncation angle, degrees (0 = off): scattering within
    /// this angle of the forward direction is treated as no scattering at
    /// all (delta-M): the in-scatter weight is capped at β̃(θt) and the
    /// march's extinction drops by the truncated fraction f·b. Exact where
    /// the radiance is constant across θt; bounds the weight a single photon
    /// can carry, which is what makes forward-peaked estimates noisy.
    pub truncation_deg: f64,
    /// Add the sun's single scattering by next-event estimation where the
    /// surface is flat (and leave the photons that came straight from the
    /// sun out of the map's estimate, so nothing is counted twice); false =
    /// every order from the photon map, as the first build did.
    pub sun_next_event: bool,
    /// Photons a camera ray's beam radiance estimate sizes each photon's
    /// disc for (see [`crate::render::integrators::beams`]); 0 = the point estimate at
    /// every segment instead. Where the map is thin (as for `k_camera`) the
    /// renderer uses [`crate::render::INHOMOGENEOUS_MAP_FACTOR`] times this
    /// unless the caller set the march settings.
    pub beam_k: usize,
    /// Photons (over all bands) the in-scatter cache's kernel holds at the
    /// surface water's mean density, for cameras above the water (see
    /// [`crate::render::integrators::inscatter`]); 0 = no cache, the beam
    /// estimate (or the point estimate) for every camera.
    pub cache_k: usize,
    /// Photons the floor cache's horizontal ratio holds at the floor
    /// photons' mean density, for points on a sea floor in scenes without
    /// lamps (see [`crate::render::floor_cache`]); 0 = the k nearest
    /// everywhere. Wider kernels are smoother but carry the ratio's
    /// horizontal smoothing further (docs/accuracy.md).
    pub floor_cache_k: usize,
    /// Cameras follow the truncated forward peak as real scattering: the
    /// ray is deflected at the peak's scattering rate by an angle drawn from
    /// it, and the march's extinction drops by that rate, so the estimate is
    /// exact for any truncation angle (see [`Peak`]) and cameras truncate at
    /// `camera_truncation_deg`. False: delta-M at `truncation_deg`, the peak
    /// treated as no scattering, exact only where the radiance is constant
    /// across the cone (the cameras' estimator before deflection). The
    /// radiometers' Lu marches always use delta-M: they average many
    /// marches of one direction, where the cone's bias is measured small
    /// (docs/accuracy.md).
    pub peak_deflection: bool,
    /// The cameras' truncation angle when they follow the peak, degrees.
    /// Wider cuts each photon's weight (less noise) at the cost of more
    /// deflections per ray (time); the estimate is exact at any angle.
    pub camera_truncation_deg: f64,
}

/// Forward-peak truncation of one slab, per band: (cap on β̃, truncated
/// fraction f of the scattering).
#[derive(Clone, Debug, Default)]
pub struct Truncation {
    pub cap: Vec<f64>,
    pub fraction: Vec<f64>,
    /// cos θt: the cap applies only within the forward cone.
    pub cos_theta: f64,
}

impl Truncation {
    /// β̃ capped at its value at `theta` (radians) inside the forward cone
    /// ψ < θ (a backward lobe above the cap, as Rayleigh's, is left alone):
    /// f = P(ψ < θ) − cap·2π(1 − cos θ), for a phase function that does not
    /// rise toward θ inside the cone.
    pub fn new(mix: &crate::optics::phase::PhaseMixture, theta: f64) -> Truncation {
        let t = 1.0 - theta.cos();
        let (mut cap, mut fraction) = (Vec::new(), Vec::new());
        for b in 0..mix.bands() {
            let c = mix.eval_t(b, t);
            let p: f64 = mix
                .weights(b)
                .iter()
                .zip(mix.components())
                .filter(|(w, _)| **w > 0.0)
                .map(|(w, pf)| w * pf.cdf_t(t))
                .sum();
            cap.push(c);
            fraction.push((p - c * std::f64::consts::TAU * t).clamp(0.0, 1.0));
        }
        Truncation {
            cap,
            fraction,
            cos_theta: theta.cos(),
        }
    }
}

/// The in-scatter cache's default kernel, in photons (see
/// [`MarchSettings::cache_k`]).
pub const CACHE_K: usize = 4000;

/// The floor cache's default kernel, in photons (see
/// [`MarchSettings::floor_cache_k`]): on the harbour at 256² 250 and 4000
/// photons give 3.7 % and 3.5 % per-pixel noise (the k nearest: 4.9 %), but
/// 4000's 37 m kernel shifts the shallowest 30 m of floor by −1 to −4 %
/// against the k nearest, 250's by under ±1.3 % (docs/accuracy.md).
pub const FLOOR_CACHE_K: usize = 500;

/// The cameras' default truncation angle with peak deflection, degrees:
/// on the harbour scene 60° halves the per-pixel noise of 20° for 1.5× the
/// camera time, and 90° gains little more (docs/accuracy.md).
pub const CAMERA_TRUNCATION_DEG: f64 = 60.0;

impl MarchSettings {
    /// Whether a camera march follows the forward peak: asked for, and no
    /// cap on the scattering order (a deflection is a scattering, which an
    /// order-limited march must not add).
    pub fn follows_peak(&self) -> bool {
        self.peak_deflection && self.max_order.is_none()
    }

    /// These settings with the scene's camera cone (`render {
    /// camera_truncation = … }`) where the scene names one, and without
    /// deflection in the forward peak where a lamp shines in the water.
    ///
    /// Why: a lamp's light fills a narrow beam, and a ray deflected out of
    /// it loses the beam's next-event estimate (one deflected into it gains
    /// it), so the walk's exactness costs grain: in a 64² draft of the
    /// diver's-torch example 6.3 % of the pixels were specks (under half or over twice
    /// their neighbours' median), 0.2 % with delta-M at the radiometers'
    /// 20°. Against the reference tracer (tests/lamps.rs, HG 0.8) delta-M's
    /// image means were +5.1 ± 3.2 % and −1.8 ± 3.4 % with 2–4× less noise
    /// than deflection's (+4.4 ± 4.2 %, −1.4 ± 4.6 %): no bias resolved.
    pub fn for_scene(self, scene: &crate::scene::ir::Scene) -> MarchSettings {
        let lamp_in_water = scene.lamps().any(|l| l.position_m[2] < 0.0);
        MarchSettings {
            camera_truncation_deg: scene
                .render
                .camera_truncation_deg
                .unwrap_or(self.camera_truncation_deg),
            peak_deflection: self.peak_deflection && !lamp_in_water,
            ..self
        }
    }

    /// The truncation angle a camera march uses, degrees.
    pub fn camera_truncation(&self) -> f64 {
        if self.follows_peak() {
            self.camera_truncation_deg
        } else {
            self.truncation_deg
        }
    }
}

impl Default for MarchSettings {
    fn default() -> Self {
        MarchSettings {
            k: 100,
            k_camera: 100,
            max_radius: 1.0,
            expansion: 1.5,
            band_kernel: 1,
            tau_step: 0.25,
            max_step: 1.0,
            min_transmittance: 1e-3,
            boundary_correction: true,
            max_order: None,
            phase_blur_deg: 0.0,
            truncation_deg: 20.0,
            sun_next_event: true,
            beam_k: 300,
            cache_k: CACHE_K,
            floor_cache_k: FLOOR_CACHE_K,
            peak_deflection: true,
            camera_truncation_deg: CAMERA_TRUNCATION_DEG,
        }
    }
}

/// The floor's irradiance is one estimate per ray (nothing along the ray
/// averages its noise), so it takes this many times the volume's k.
const FLOOR_K_FACTOR: usize = 4;

/// What pass 2 needs from pass 1 and the scene.
pub struct Marcher<'a> {
    pub column: &'a Column,
    pub map: &'a PhotonMap,
    /// Band widths, nm (photon flux is per band; radiance is per nm).
    pub widths_nm: &'a [f64],
    /// Downwelling irradiance on the bottom per band, W m⁻² nm⁻¹ (from pass 1).
    pub bottom_ed: Vec<f64>,
    /// Propagation area: centre (x, y) and side, m (periodic).
    pub area_center: [f64; 2],
    pub area_side: f64,
    pub settings: MarchSettings,
    /// Smoothed phase tables per slab (when `phase_blur_deg > 0`).
    pub smoothed: Vec<SmoothedMixture>,
    /// Forward-peak truncation per slab (when `truncation_deg > 0`).
    pub truncation: Vec<Truncation>,
    /// Photons that arrived on a shaped floor or on objects (see
    /// [`crate::render::LightField::surface_map`]): their local irradiance.
    pub floor_map: Option<&'a crate::render::floor_light::FloorLight>,
    /// The sun's beam for next-event estimation of its single scattering
    /// and of its light on solids (sun up); see [`MarchSettings::sun_next_event`].
    pub sun: Option<&'a crate::render::lights::sun::SunBeam>,
    /// The scene's lamps: next-event estimation of their single scattering
    /// (in the water, or in the air over a flat surface) and of their light
    /// on solids, and the spheres of those in the water where a ray meets
    /// them.
    pub lamps: &'a [Lamp],
    /// The photons indexed for the beam radiance estimate (set by
    /// [`Marcher::with_beams`]): when set, the march gathers the
    /// in-scattered light along the whole ray from it instead of a point
    /// estimate per segment.
    beams: Option<&'a crate::render::integrators::beams::BeamIndex>,
    /// The in-scatter cache (set by [`Marcher::with_cache`]): when set, the
    /// march reads the in-scattered light along the ray from it (before
    /// the beams).
    cache: Option<&'a crate::render::integrators::inscatter::InScatterCache>,
    /// Per slab, the capped phase function tabulated in cos ψ (when
    /// truncation is on): the beam estimate weighs every photon a ray
    /// passes, and a mixture of Fournier–Forand components costs far more
    /// to evaluate than a table lookup.
    capped_tables: Vec<CappedTable>,
    /// Per slab, the full phase function tabulated in cos ψ, for the sun's
    /// single scattering away from its direction (see [`Marcher::sun_phase`]).
    phase_tables: Vec<CappedTable>,
    /// Per slab, the truncated peak a camera ray follows (when
    /// `peak_deflection` and truncation are on).
    peaks: Vec<Peak>,
}

/// A slab's truncated phase function min(β̃, cap) (see [`Truncation`]) per
/// band at [`CappedTable::N`] + 1 points uniform in cos ψ, linearly
/// interpolated. The capped function is continuous and smooth away from the
/// cone's edge, so the table is accurate to ~1e-4 of the value (HG(0.9)).
#[derive(Clone, Debug, Default)]
pub struct CappedTable {
    values: Vec<f64>,
}

impl CappedTable {
    const N: usize = 2048;

    /// Per slab of `column`, its phase function capped at `truncation_deg`
    /// as a camera march weighs photons.
    pub fn per_slab(column: &Column, truncation_deg: f64) -> Vec<CappedTable> {
        let theta = truncation_deg.clamp(0.0, 90.0).to_radians();
        column
            .slabs
            .iter()
            .map(|s| CappedTable::new(&s.phase, &Truncation::new(&s.phase, theta)))
            .collect()
    }

    /// Band `b`'s values at the table's points (uniform in cos ψ from −1 to 1).
    pub fn row(&self, b: usize) -> Vec<f64> {
        let row = b * (Self::N + 1);
        self.values
            .get(row..row + Self::N + 1)
            .map(|v| v.to_vec())
            .unwrap_or_else(|| vec![0.0; Self::N + 1])
    }

    fn new(mix: &crate::optics::phase::PhaseMixture, t: &Truncation) -> CappedTable {
        let mut values = Vec::with_capacity(mix.bands() * (Self::N + 1));
        for b in 0..mix.bands() {
            let cap = t.cap.get(b).copied().unwrap_or(f64::INFINITY);
            for i in 0..=Self::N {
                let cos = -1.0 + 2.0 * i as f64 / Self::N as f64;
                let v = mix.eval(b, cos);
                values.push(if cos > t.cos_theta { v.min(cap) } else { v });
            }
        }
        CappedTable { values }
    }

    /// Band `b`'s value at cos ψ.
    pub fn eval(&self, b: usize, cos: f64) -> f64 {
        let row = b * (Self::N + 1);
        let x = ((cos.clamp(-1.0, 1.0) + 1.0) * 0.5 * Self::N as f64).min(Self::N as f64 - 1e-9);
        let i = x as usize;
        let f = x - i as f64;
        match self.values.get(row + i..row + i + 2) {
            Some(v) => v[0] + (v[1] - v[0]) * f,
            None => 0.0,
        }
    }
}

/// One stretch of a marched ray (for the beam estimate's transmittance).
#[derive(Clone, Copy)]
struct Stretch {
    /// Distance along the ray where the stretch starts, m.
    t0: f64,
    slab: usize,
    /// Depth of the floor under the stretch (infinite without one), m.
    floor: f64,
}

/// What cameras need from an in-water radiance estimator: the photon-map
/// march or the reference path tracer.
pub trait InWaterRadiance: Sync {
    /// The water column (surface, indices) the estimator works in.
    fn column(&self) -> &Column;
    /// Radiance arriving at `origin` (in water) from `dir`; where the result
    /// has `at_surface`, the caller adds what lies beyond the surface.
    fn march(&self, origin: DVec3, dir: DVec3, rng: &mut Rng) -> RayResult;
    /// Radiance leaving an object above the water at `p` towards the
    /// viewer (the hit's normal faces the viewer), per band, into `out`;
    /// false where the estimator cannot tell.
    fn solid_radiance(
        &self,
        p: DVec3,
        hit: &crate::render::geometry::Hit,
        rng: &mut Rng,
        out: &mut [f64],
    ) -> bool;
}

impl InWaterRadiance for Marcher<'_> {
    fn column(&self) -> &Column {
        self.column
    }
    fn march(&self, origin: DVec3, dir: DVec3, rng: &mut Rng) -> RayResult {
        Marcher::march(self, origin, dir, rng)
    }
    fn solid_radiance(
        &self,
        p: DVec3,
        hit: &crate::render::geometry::Hit,
        rng: &mut Rng,
        out: &mut [f64],
    ) -> bool {
        Marcher::solid_radiance(self, p, hit, rng, out);
        true
    }
}

/// Radiance along one ray and its estimated variance, per band.
pub struct RayResult {
    /// W m⁻² sr⁻¹ nm⁻¹ per band.
    pub radiance: Vec<f64>,
    /// Transmittance to where the march stopped.
    pub transmittance: Vec<f64>,
    /// Where the ray ended: the surface (from below) with its direction, or None.
    pub at_surface: Option<(DVec3, DVec3)>,
    /// The ray was deflected in the forward peak on the way (see
    /// [`MarchSettings::peak_deflection`]) while the sun's next-event
    /// estimate was on: the sun's disk it may meet at the surface is
    /// already in that estimate, with the full phase function, so the
    /// caller leaves the disk out.
    pub disk_by_next_event: bool,
}

impl<'a> Marcher<'a> {
    /// Prepares pass 2 (tabulating the smoothed phase functions once).
    pub fn new(
        column: &'a Column,
        map: &'a PhotonMap,
        widths_nm: &'a [f64],
        bottom_ed: Vec<f64>,
        area: &crate::scene::plan::PropagationArea,
        settings: MarchSettings,
    ) -> Marcher<'a> {
        let mut settings = settings;
        if widths_nm
            .iter()
            .any(|w| !(*w <= KERNEL_MAX_STEP_NM * (1.0 + 1e-9)))
        {
            settings.band_kernel = 0;
        }
        // Truncation replaces smoothing (its fraction is of the exact phase function).
        let smoothed = if settings.phase_blur_deg > 0.0 && settings.truncation_deg <= 0.0 {
            column
                .slabs
                .iter()
                .map(|s| SmoothedMixture::new(&s.phase, settings.phase_blur_deg.to_radians()))
                .collect()
        } else {
            Vec::new()
        };
        let truncation = if settings.truncation_deg > 0.0 {
            let theta = settings.truncation_deg.clamp(0.0, 90.0).to_radians();
            column
                .slabs
                .iter()
                .map(|s| Truncation::new(&s.phase, theta))
                .collect()
        } else {
            Vec::new()
        };
        let peaks = if settings.follows_peak() {
            column
                .slabs
                .iter()
                .zip(&truncation)
                .map(|(s, t)| {
                    let scatter = s.c.iter().zip(&s.albedo).map(|(c, a)| c * a).collect();
                    Peak::new(&s.phase, t, &s.c, scatter)
                })
                .collect()
        } else {
            Vec::new()
        };
        Marcher {
            column,
            map,
            widths_nm,
            bottom_ed,
            area_center: area.center_m,
            area_side: area.side_m,
            settings,
            smoothed,
            truncation,
            floor_map: None,
            sun: None,
            lamps: &[],
            beams: None,
            cache: None,
            capped_tables: Vec::new(),
            phase_tables: if settings.sun_next_event {
                column
                    .slabs
                    .iter()
                    .map(|s| CappedTable::new(&s.phase, &Truncation::default()))
                    .collect()
            } else {
                Vec::new()
            },
            peaks,
        }
    }

    /// The march with the in-scatter from the beam estimate over `beams`
    /// (tabulating the capped phase functions it weighs photons by).
    pub fn with_beams(mut self, beams: &'a crate::render::integrators::beams::BeamIndex) -> Self {
        if self.smoothed.is_empty() {
            self.capped_tables = self
                .column
                .slabs
                .iter()
                .zip(&self.truncation)
                .map(|(s, t)| CappedTable::new(&s.phase, t))
                .collect();
        }
        self.beams = Some(beams);
        self
    }

    /// The march with the in-scatter read from `cache` (built with this
    /// march's capped phase functions; see
    /// [`crate::render::integrators::inscatter`]).
    pub fn with_cache(
        mut self,
        cache: &'a crate::render::integrators::inscatter::InScatterCache,
    ) -> Self {
        self.cache = Some(cache);
        self
    }

    /// The in-scattered light along the ray `origin + t·dir`, t < `t_end`,
    /// read from the cache and added to `radiance` (per nm): each stretch
    /// cut into bins no thicker than a cache level nor [`CACHE_BIN_TAU`]
    /// optical depths in the bands' mean extinction, the cache read at the
    /// bin's middle and each band's transmittance integrated over the bin.
    #[allow(clippy::too_many_arguments)]
    fn cache_in_scatter(
        &self,
        cache: &crate::render::integrators::inscatter::InScatterCache,
        origin: DVec3,
        dir: DVec3,
        t_end: f64,
        path: &[Stretch],
        c: &[f64],
        tau0: &[f64],
        radiance: &mut [f64],
    ) {
        let nb = radiance.len();
        let w_out = -dir;
        let mut l = vec![0.0; nb];
        let mut weights = None;
        let mut weights_slab = usize::MAX;
        for (k, st) in path.iter().enumerate() {
            let t1 = path.get(k + 1).map_or(t_end, |n| n.t0);
            let len = (t1 - st.t0).max(0.0);
            if len <= 0.0 {
                continue;
            }
            if st.slab != weights_slab {
                weights = Some(cache.weights(st.slab, w_out));
                weights_slab = st.slab;
            }
            let Some(w) = weights.as_ref() else {
                continue;
            };
            let ck = &c[k * nb..(k + 1) * nb];
            let c_mean = ck.iter().sum::<f64>() / nb.max(1) as f64;
            let mid_depth = -(origin.z + dir.z * (st.t0 + 0.5 * len));
            let dz = cache.level_step(mid_depth.max(0.0));
            let by_tau = len * c_mean / CACHE_BIN_TAU;
            let by_level = len * dir.z.abs() / dz.max(1e-9);
            let n = (by_tau.max(by_level).ceil() as usize).clamp(1, 256);
            let h = len / n as f64;
            for j in 0..n {
                let ta = st.t0 + h * j as f64;
                l.iter_mut().for_each(|v| *v = 0.0);
                cache.add_in_scatter(origin + dir * (ta + 0.5 * h), w, &mut l);
                for b in 0..nb {
                    if l[b] <= 0.0 {
                        continue;
                    }
                    let cb = ck[b];
                    let tau = tau0[k * nb + b] + cb * (ta - st.t0);
                    let x = cb * h;
                    // ∫ e^{−c t} dt over the bin: h (1 − e^{−x})/x.
                    let span = if x > 1e-6 {
                        -(-x).exp_m1() / cb
                    } else {
                        h * (1.0 - 0.5 * x)
                    };
                    radiance[b] += l[b] * span * (-tau).exp() / self.widths_nm[b];
                }
            }
        }
    }

    /// The phase function the sun's single scattering sees in slab `slab`
    /// (see [`crate::render::lights::sun::SunBeam::phase`]): tabulated more
    /// than [`SUN_TABLE_DEG`] from the forward direction, where the table's
    /// linear interpolation is within 10⁻⁴ of the value and a mixture of
    /// Fournier–Forand components costs far more per band (it was 40 % of
    /// the harbour camera's time); exact nearer, where the peak is steep.
    fn sun_phase(&self, slab: usize, b: usize, cos: f64, sigma: f64) -> f64 {
        match self.phase_tables.get(slab) {
            Some(t) if cos < SUN_TABLE_DEG.to_radians().cos() => t.eval(b, cos),
            _ => crate::render::lights::sun::SunBeam::phase(
                &self.column.slabs[slab].phase,
                b,
                cos,
                sigma,
            ),
        }
    }

    /// The weight a photon's flux gets in slab `i`'s in-scatter estimate
    /// toward `w_out`: the phase function (smoothed or capped inside the
    /// truncation cone, as the settings say), 0 for photons the estimate
    /// leaves out (above `max_order`, or straight from the sun when its
    /// single scattering comes by next-event estimation).
    fn photon_weight(&self, i: usize, p: &StoredPhoton, w_out: DVec3, sun_nee: bool) -> f64 {
        if self.left_out(p, sun_nee) {
            return 0.0;
        }
        let b = p.band as usize;
        let cos = p.direction().dot(w_out);
        let v = match self.smoothed.get(i) {
            Some(t) => t.eval(b, cos),
            None => self.column.slabs[i].phase.eval(b, cos),
        };
        match self.truncation.get(i) {
            Some(t) if cos > t.cos_theta => v.min(t.cap.get(b).copied().unwrap_or(f64::INFINITY)),
            _ => v,
        }
    }

    /// Photons the in-scatter estimate does not count: above `max_order`,
    /// or straight from a light whose single scattering comes by
    /// next-event estimation (`nee`, see [`Marcher::direct_by_next_event`]).
    fn left_out(&self, p: &StoredPhoton, nee: bool) -> bool {
        p.scatter_order() > self.settings.max_order.unwrap_or(u16::MAX) || (nee && p.is_direct())
    }

    /// Whether the direct light of the sun and the lamps comes by
    /// next-event estimation, so the photons marked direct must not count
    /// (the sun's beam and every lamp's light are added wherever such
    /// photons could be: a lamp in the water in the water; a lamp in the
    /// air on objects in the air and, through a flat surface or sub-grid
    /// waves, in the water — the cases where its photons in the water are
    /// marked).
    pub fn direct_by_next_event(&self) -> bool {
        self.settings.sun_next_event && (self.sun.is_some() || !self.lamps.is_empty())
    }

    /// [`photon_weight`](Self::photon_weight) from the tabulated capped
    /// phase function where there is one.
    fn photon_weight_fast(&self, i: usize, p: &StoredPhoton, w_out: DVec3, sun_nee: bool) -> f64 {
        let Some(t) = self.capped_tables.get(i) else {
            return self.photon_weight(i, p, w_out, sun_nee);
        };
        if self.left_out(p, sun_nee) {
            return 0.0;
        }
        t.eval(p.band as usize, p.direction().dot(w_out))
    }

    /// The depth of the floor under `p` (infinite without a bottom).
    fn floor_depth(&self, p: DVec3) -> f64 {
        self.column.floor_depth_at(p.x, p.y)
    }

    /// The beam radiance estimate of the in-scattered light along the ray
    /// `origin + t·dir`, t < `t_end`, added to `radiance` (per nm), with the
    /// two-step spectral collection of the point estimate carried over to
    /// the beam: every photon whose disc the ray pierces adds Φ β̃ K / M
    /// (see [`crate::render::integrators::beams`]) to the total over all bands of a short
    /// bin of the ray (≤ [`BEAM_BIN_TAU`] optical depths), and to its own
    /// band's share in that bin. Each bin's total is then split over the
    /// bands by the shares of the bins within `expansion` × the photons'
    /// mean radius of it (smoothed by the band kernel), and attenuated per
    /// band to the bin's flux-weighted centre. The total has the photons of
    /// every band, the shape a longer stretch of the ray: colour noise falls
    /// as it does for the point estimate. The stretches' extinctions `c`
    /// and optical depths at their starts `tau0` hold `nb` values each.
    #[allow(clippy::too_many_arguments)]
    fn beam_in_scatter(
        &self,
        beams: &crate::render::integrators::beams::BeamIndex,
        origin: DVec3,
        dir: DVec3,
        t_end: f64,
        path: &[Stretch],
        c: &[f64],
        tau0: &[f64],
        radiance: &mut [f64],
    ) {
        use crate::render::integrators::beams::kernel::{epanechnikov_2d, water_mass};
        let nb = radiance.len();
        let w_out = -dir;
        let sun_nee = self.direct_by_next_event();
        // Bins: each stretch cut into pieces of ≤ BEAM_BIN_TAU in its most
        // attenuating band.
        let mut bin_t0 = Vec::new();
        let mut bin_stretch = Vec::new();
        for (k, st) in path.iter().enumerate() {
            let t1 = path.get(k + 1).map_or(t_end, |n| n.t0);
            let len = (t1 - st.t0).max(0.0);
            let c_max = c[k * nb..(k + 1) * nb].iter().cloned().fold(0.0, f64::max);
            let n = ((len * c_max / BEAM_BIN_TAU).ceil() as usize).clamp(1, 64);
            for j in 0..n {
                bin_t0.push(st.t0 + len * j as f64 / n as f64);
                bin_stretch.push(k);
            }
        }
        let nbin = bin_t0.len();
        let mut total = vec![0.0; nbin];
        let mut moment = vec![0.0; nbin];
        let mut share = vec![0.0; nbin * nb];
        let (mut r_sum, mut r_n) = (0.0, 0usize);
        beams.gather(origin, dir, t_end, |bp, t, d2| {
            let j = bp.photon.band as usize;
            if j >= nb {
                return;
            }
            let bin = bin_t0.partition_point(|t0| *t0 <= t).saturating_sub(1);
            let st = &path[bin_stretch[bin]];
            let w = self.photon_weight_fast(st.slab, &bp.photon, w_out, sun_nee);
            if !(w > 0.0) {
                return;
            }
            let r = bp.radius as f64;
            let depth = -(origin.z + t * dir.z);
            let m = water_mass(depth.max(0.0), st.floor, r, dir.z).max(1e-3);
            let v = bp.photon.flux as f64 * w * epanechnikov_2d(d2, r * r) / m;
            if !v.is_finite() {
                return;
            }
            total[bin] += v;
            moment[bin] += v * t;
            share[bin * nb + j] += v;
            r_sum += r;
            r_n += 1;
        });
        if r_n == 0 {
            return;
        }
        // Prefix sums of the shares, for the shape windows.
        let mut prefix = vec![0.0; (nbin + 1) * nb];
        for bin in 0..nbin {
            for b in 0..nb {
                prefix[(bin + 1) * nb + b] = prefix[bin * nb + b] + share[bin * nb + b];
            }
        }
        let half = self.settings.expansion.max(1.0) * r_sum / r_n as f64;
        let mut shape = vec![0.0; nb];
        let (mut lo, mut hi) = (0, 0);
        for bin in 0..nbin {
            if total[bin] <= 0.0 {
                continue;
            }
            let tc = moment[bin] / total[bin];
            // The window: bins that end after tc − half and start before tc + half.
            let bin_end = |k: usize| bin_t0.get(k + 1).copied().unwrap_or(t_end);
            while lo < bin && bin_end(lo) < tc - half {
                lo += 1;
            }
            hi = hi.max(bin + 1);
            while hi < nbin && bin_t0[hi] <= tc + half {
                hi += 1;
            }
            for b in 0..nb {
                shape[b] = prefix[hi * nb + b] - prefix[lo * nb + b];
            }
            crate::render::photon_map::smooth_bands(&mut shape, self.settings.band_kernel);
            let sum: f64 = shape.iter().sum();
            if !(sum > 0.0) {
                continue;
            }
            let k = bin_stretch[bin];
            let t0 = path[k].t0;
            for b in 0..nb {
                let tau = tau0[k * nb + b] + c[k * nb + b] * (tc - t0);
                radiance[b] += total[bin] * shape[b] / sum / self.widths_nm[b] * (-tau).exp();
            }
        }
    }

    /// Radiance leaving a solid (floor or object) at `p`: Lambertian,
    /// ρ E / π, with E from the photons that arrived on faces turned the
    /// same way there. With the sun and lamps by next-event estimation
    /// their light is added exactly (the sun's refracted and shaded, or in
    /// the air shaded by objects; each lamp's attenuated and shaded) and
    /// the photons that came straight from them are left out.
    pub fn solid_radiance(
        &self,
        p: DVec3,
        h: &crate::render::geometry::Hit,
        rng: &mut Rng,
        out: &mut [f64],
    ) {
        out.iter_mut().for_each(|v| *v = 0.0);
        let Some(m) = self.floor_map else { return };
        let bottom = self.column.bottom.as_ref().map_or(&[][..], |b| &b.1[..]);
        let s = &self.settings;
        let sun = self.sun.filter(|_| s.sun_next_event);
        m.irradiance(
            self.wrap(p),
            h.normal,
            h.solid == crate::render::geometry::SolidId::Bottom,
            s.k * FLOOR_K_FACTOR,
            s.max_radius,
            self.widths_nm,
            self.direct_by_next_event(),
            out,
        );
        let lamps = if s.sun_next_event { self.lamps } else { &[] };
        for light in direct_lights(sun, lamps) {
            light.add_irradiance_on(self.column, p, h.normal, rng, out);
        }
        for (b, v) in out.iter_mut().enumerate() {
            *v *= self.column.solids.reflectance(h.solid, bottom, b) / std::f64::consts::PI;
        }
    }

    /// Adds the single scattering of a lamp in the water along the segment
    /// from `pos` along `dir` of length `len` (one slab: extinction `c` as
    /// the march applies it, scattering `scatter`, phase functions `mix`),
    /// weighted by `trans` at its start, to `radiance`. One point per
    /// segment, drawn equiangularly about the lamp (density ∝ 1/r², Kulla &
    /// Fajardo 2012, "Importance sampling techniques for path tracing in
    /// participating media"): the 1/r² of a lamp beside the camera then
    /// cancels in the weight, where a point drawn by attenuation would give
    /// a ray passing close to it an unbounded variance.
    #[allow(clippy::too_many_arguments)]
    fn lamp_in_scatter(
        &self,
        lamp: &Lamp,
        (pos, dir, len): (DVec3, DVec3, f64),
        (c, scatter, mix): (&[f64], &[f64], &crate::optics::phase::PhaseMixture),
        trans: &[f64],
        rng: &mut Rng,
        radiance: &mut [f64],
    ) {
        // Only where the beam reaches (a ray grazing a narrow spot would
        // otherwise draw most points in the dark); a lamp in the air's
        // beam bends at the surface, so there the whole segment.
        let span = if lamp.in_water() {
            lamp.beam_interval(pos, dir, len)
        } else {
            Some((0.0, len))
        };
        let Some((t0, t1)) = span else {
            return;
        };
        let to = lamp.position - pos;
        let delta = to.dot(dir);
        let h = (to - dir * delta).length().max(1e-9 * (1.0 + delta.abs()));
        let (a, b) = (((t0 - delta) / h).atan(), ((t1 - delta) / h).atan());
        if !(b > a) {
            return;
        }
        let theta = a + rng.next_f64() * (b - a);
        let t = (delta + h * theta.tan()).clamp(t0, t1);
        let x = t - delta;
        let pdf = h / ((b - a) * (h * h + x * x));
        let mut e = vec![0.0; radiance.len()];
        let Some((travel, sigma)) = lamp.light_at(self.column, pos + dir * t, rng, &mut e) else {
            return;
        };
        let cos = travel.dot(-dir);
        for (band, r) in radiance.iter_mut().enumerate() {
            if e[band] > 0.0 && scatter[band] > 0.0 {
                let beta = crate::render::lights::sun::SunBeam::phase(mix, band, cos, sigma);
                *r += trans[band] * (-c[band] * t).exp() * scatter[band] * beta * e[band] / pdf;
            }
        }
    }

    fn wrap(&self, p: DVec3) -> DVec3 {
        let h = self.area_side / 2.0;
        let w = |x: f64, c: f64| (x - c + h).rem_euclid(self.area_side) - h + c;
        DVec3::new(
            w(p.x, self.area_center[0]),
            w(p.y, self.area_center[1]),
            p.z,
        )
    }

    /// The six axial distances from `p` to the surface, the bottom and the area's edges.
    fn distances(&self, p: DVec3) -> [f64; 6] {
        let h = self.area_side / 2.0;
        let dx = p.x - self.area_center[0];
        let dy = p.y - self.area_center[1];
        let depth = -p.z;
        let down = self.column.floor_depth_at(p.x, p.y) - depth;
        [
            h + dx,
            h - dx,
            h + dy,
            h - dy,
            down.max(0.0),
            depth.max(0.0),
        ]
    }

    /// Marches the ray from `origin` (in water) along `dir` and returns the
    /// radiance arriving at `origin` from direction `dir` (light travelling
    /// along −dir), per band. With `peak_deflection` the ray is a walk of
    /// straight legs, deflected in the truncated forward peak (see [`Peak`]).
    pub fn march(&self, origin: DVec3, dir: DVec3, rng: &mut Rng) -> RayResult {
        let nb = self.widths_nm.len();
        let mut radiance = vec![0.0; nb];
        // Transmittance along the walk times the bands' deflection weights.
        let mut trans = vec![1.0; nb];
        let mut event = vec![0.0; nb];
        let (mut pos, mut dir) = (origin, dir);
        let mut deflected = false;
        let sun_nee = self.sun.is_some() && self.settings.sun_next_event;
        let toward_sun = self
            .sun
            .filter(|_| sun_nee)
            .and_then(|s| s.travel_in_water())
            .map(|t| -t);
        loop {
            let leg = self.march_leg(pos, dir, !deflected, &mut trans, &mut radiance, rng);
            match leg {
                Leg::Deflect(at, slab) => {
                    let (Some(peak), Some(t)) = (self.peaks.get(slab), self.truncation.get(slab))
                    else {
                        break;
                    };
                    let mix = &self.column.slabs[slab].phase;
                    // A failed draw: the ray goes on straight (weight kept).
                    let new_dir = peak.deflect(mix, t, dir, toward_sun, rng, &mut event);
                    if let Some(d) = new_dir {
                        for (tr, e) in trans.iter_mut().zip(&event) {
                            *tr *= e;
                        }
                        dir = d;
                        deflected = true;
                    }
                    pos = at;
                    let most = trans.iter().cloned().fold(0.0, f64::max);
                    if most < PEAK_ROULETTE {
                        let survive = most / PEAK_ROULETTE;
                        if !(rng.next_f64() < survive) {
                            break;
                        }
                        trans.iter_mut().for_each(|v| *v /= survive);
                    }
                }
                Leg::Surface(at) => {
                    return RayResult {
                        radiance,
                        transmittance: trans,
                        at_surface: Some((at, dir)),
                        disk_by_next_event: deflected && sun_nee,
                    };
                }
                Leg::End => break,
            }
        }
        RayResult {
            radiance,
            transmittance: trans,
            at_surface: None,
            disk_by_next_event: deflected && sun_nee,
        }
    }

    /// One straight leg of [`march`](Self::march) from `origin` along `dir`:
    /// adds its in-scattered light and what it ends on (floor, bottom,
    /// object; a lamp's sphere, seen only by a leg `direct` from the eye, as
    /// every scattered view has the lamp's light by next-event estimation)
    /// to `radiance`, weighted by `trans` at each point, and leaves `trans`
    /// at the leg's end.
    fn march_leg(
        &self,
        origin: DVec3,
        dir: DVec3,
        direct: bool,
        trans: &mut [f64],
        radiance: &mut [f64],
        rng: &mut Rng,
    ) -> Leg {
        let nb = self.widths_nm.len();
        let mut est = vec![0.0; nb];
        let mut sun_light = vec![Direct::default(); nb];
        let w_out = -dir;
        let s = &self.settings;
        let query = SpectralQuery {
            k_core: s.k,
            max_radius: s.max_radius,
            expansion: s.expansion,
            band_kernel: s.band_kernel,
        };
        let mut pos = origin;
        let mu = -dir.z; // positive when the ray goes down
        let mut end = Leg::End;
        let mut min_step = 0.0f64;
        let beams = self.beams;
        let (mut path, mut ext, mut tau0) = (Vec::new(), Vec::new(), Vec::new());
        let mut tau = vec![0.0; nb];
        // The weight at the leg's start: the beam estimate runs after the
        // leg, with the optical depths from here.
        let start = if self.peaks.is_empty() {
            Vec::new()
        } else {
            trans.to_vec()
        };
        let mut travelled = 0.0;
        for _ in 0..100_000 {
            let depth = -pos.z;
            let i = self.column.slab_index(depth, mu > 0.0);
            let crate::render::medium::Slab {
                top,
                bottom: bot,
                c: c_full,
                albedo,
                phase: mix,
            } = &self.column.slabs[i];
            let trunc = self.truncation.get(i);
            let peak = self.peaks.get(i).filter(|p| p.rate > 0.0);
            // Extinction along the view, less the truncated forward
            // scattering (delta-M), or less the rate at which the walk
            // follows it (deflection; see Peak).
            let c_eff: Vec<f64>;
            let c: &Vec<f64> = match (trunc, peak) {
                (Some(_), Some(p)) => {
                    c_eff = c_full.iter().map(|c| c - p.rate).collect();
                    &c_eff
                }
                (Some(t), None) => {
                    c_eff = (0..nb)
                        .map(|b| {
                            // A slab without scatterers has no fractions (nothing to truncate).
                            let f = t.fraction.get(b).copied().unwrap_or(0.0);
                            c_full[b] * (1.0 - f * albedo[b])
                        })
                        .collect();
                    &c_eff
                }
                _ => c_full,
            };
            // Segments are sized by the extinction the march applies.
            let c_max = c.iter().cloned().fold(0.0, f64::max);
            // Distance to the slab boundary along the ray.
            let to_bound = if mu > 1e-12 {
                (bot - depth) / mu
            } else if mu < -1e-12 {
                (top - depth) / mu
            } else {
                f64::INFINITY
            };
            let mut step = s.max_step;
            if c_max > 0.0 {
                step = step.min(s.tau_step / c_max);
            }
            // No segment shorter than half the last search radius: two
            // queries closer than that share most of their photons, so the
            // extra query costs time and resolves nothing (in a sparse map
            // the radius is metres while τ-sized steps are centimetres).
            step = step.max(min_step);
            let mut hits = to_bound <= step;
            let mut step = step.min(to_bound);
            // A shaped floor or an object may end the segment early.
            let mut floor_hit = None;
            if let Some(h) = self.column.solids.hit(pos, dir, step) {
                step = h.t;
                hits = true;
                floor_hit = Some(h);
            }
            // So may a lamp in the water.
            let mut lamp_hit = None;
            for lamp in self.lamps.iter().filter(|l| l.in_water()) {
                if let Some(t) = lamp.hit(pos, dir, step) {
                    step = t;
                    hits = true;
                    floor_hit = None;
                    lamp_hit = Some(lamp);
                }
            }
            if !step.is_finite() || step <= 0.0 {
                if floor_hit.is_none() {
                    break;
                }
                step = 0.0;
            }
            // A scattering in the peak before the segment's end ends the leg
            // there (exponential distances: memoryless, drawn per segment).
            let mut deflect = false;
            if let Some(p) = peak {
                let at = -(1.0 - rng.next_f64()).ln() / p.rate;
                if at < step {
                    step = at;
                    hits = false;
                    floor_hit = None;
                    lamp_hit = None;
                    deflect = true;
                }
            }
            // The sample point, drawn with density ∝ e^{−c̄t} over the
            // segment (c̄ the bands' mean extinction) and each band weighted
            // by e^{−c_b t}/pdf(t): unbiased for any source along the
            // segment, and where the segment is longer than an attenuation
            // length (a sparse map's long segments) the point falls where the
            // light that reaches the eye comes from, not uniformly.
            let c_mean = (c.iter().sum::<f64>() / nb.max(1) as f64).max(0.0);
            let (t, pdf) = sample_attenuated(step, c_mean, rng.next_f64());
            let sun = self.sun.filter(|_| s.sun_next_event);
            if beams.is_some() || self.cache.is_some() {
                // The in-scatter comes from the beam estimate after the
                // march; record what it needs to attenuate each photon.
                path.push(Stretch {
                    t0: travelled,
                    slab: i,
                    floor: self.floor_depth(pos + dir * (0.5 * step)),
                });
                ext.extend_from_slice(c);
                tau0.extend_from_slice(&tau);
                est.iter_mut().for_each(|v| *v = 0.0);
            } else {
                let q = self.wrap(pos + dir * t);
                let d = self.distances(q);
                let bc = s.boundary_correction;
                let vol = |r: f64| {
                    if bc {
                        effective_volume(r, d)
                    } else {
                        4.0 / 3.0 * std::f64::consts::PI * r * r * r
                    }
                };
                let nee = self.direct_by_next_event();
                let weight = |p: &StoredPhoton| self.photon_weight(i, p, w_out, nee);
                let found = self.map.estimate_spectral(q, &query, weight, vol, &mut est);
                min_step = 0.5 * found.core.radius;
            }
            // The sun's single scattering, exactly: b·β̃(ψ)·E_beam(point),
            // with the scene's own phase function averaged over the disk
            // near the beam (no truncation: the beam is a near-delta, which
            // delta-M's smooth-radiance assumption does not fit; a walk
            // deflected in the peak leaves the disk out for this reason).
            if let Some(sun) = sun
                && sun.direct_at(self.column, pos + dir * t, rng, &mut sun_light)
            {
                for (b, (e, d)) in est.iter_mut().zip(&sun_light).enumerate() {
                    // A band the beam does not reach adds nothing.
                    if d.irradiance != 0.0 {
                        let scatter = c_full[b] * albedo[b];
                        let beta = self.sun_phase(i, b, d.travel.dot(w_out), d.sigma);
                        *e += scatter * beta * d.irradiance * self.widths_nm[b];
                    }
                }
            }
            if s.sun_next_event && !self.lamps.is_empty() {
                let scatter: Vec<f64> = c_full.iter().zip(albedo).map(|(c, a)| c * a).collect();
                for lamp in self.lamps.iter().filter(|l| l.reaches_water(self.column)) {
                    let seg = (pos, dir, step);
                    let medium = (&c[..], &scatter[..], mix);
                    self.lamp_in_scatter(lamp, seg, medium, trans, rng, radiance);
                }
            }
            for b in 0..nb {
                // ∫ S(t) e^{−c t} dt over the segment ≈ S(t*) e^{−c t*}/pdf(t*).
                let seg = if pdf > 0.0 {
                    (-c[b] * t).exp() / pdf
                } else {
                    0.0
                };
                let j = est[b] / self.widths_nm[b];
                radiance[b] += trans[b] * j * seg;
                trans[b] *= (-c[b] * step).exp();
                tau[b] += c[b] * step;
            }
            pos += dir * step;
            travelled += step;
            if deflect {
                end = Leg::Deflect(pos, i);
                break;
            }
            if let Some(lamp) = lamp_hit {
                if direct {
                    let mut l = vec![0.0; nb];
                    lamp.add_radiance(dir, 1.0, &mut l);
                    for b in 0..nb {
                        radiance[b] += trans[b] * l[b];
                    }
                }
                break;
            }
            if let Some(h) = floor_hit {
                let mut l = vec![0.0; nb];
                self.solid_radiance(pos, &h, rng, &mut l);
                for b in 0..nb {
                    radiance[b] += trans[b] * l[b];
                }
                break;
            }
            if hits {
                let depth = -pos.z;
                if mu > 0.0
                    && self
                        .column
                        .bottom
                        .as_ref()
                        .is_some_and(|b| depth >= b.0 - 1e-9)
                {
                    // Lambertian bottom: L = ρ E_d / π. Beside objects the
                    // flat floor's light varies (their shadows) and no plane
                    // tallies it: it comes from the floor's photons, as a
                    // shaped floor's does.
                    if self.floor_map.is_some() {
                        let h = crate::render::geometry::Hit {
                            t: 0.0,
                            normal: DVec3::Z,
                            solid: crate::render::geometry::SolidId::Bottom,
                        };
                        let mut l = vec![0.0; nb];
                        self.solid_radiance(pos, &h, rng, &mut l);
                        for b in 0..nb {
                            radiance[b] += trans[b] * l[b];
                        }
                    } else if let Some((_, refl)) = &self.column.bottom {
                        for b in 0..nb {
                            radiance[b] +=
                                trans[b] * refl[b] * self.bottom_ed[b] / std::f64::consts::PI;
                        }
                    }
                    break;
                }
                if mu < 0.0 && depth <= 1e-9 {
                    pos.z = 0.0;
                    end = Leg::Surface(pos);
                    break;
                }
                // Nudge into the next slab.
                pos += dir * 1e-9;
                travelled += 1e-9;
            }
            if trans.iter().all(|t| *t < s.min_transmittance) {
                break;
            }
        }
        if let Some(cache) = self.cache
            && !path.is_empty()
        {
            if self.peaks.is_empty() {
                self.cache_in_scatter(cache, origin, dir, travelled, &path, &ext, &tau0, radiance);
            } else {
                let mut leg = vec![0.0; nb];
                self.cache_in_scatter(cache, origin, dir, travelled, &path, &ext, &tau0, &mut leg);
                for b in 0..nb {
                    radiance[b] += start[b] * leg[b];
                }
            }
        } else if let Some(bi) = beams
            && !path.is_empty()
        {
            if self.peaks.is_empty() {
                self.beam_in_scatter(bi, origin, dir, travelled, &path, &ext, &tau0, radiance);
            } else {
                let mut leg = vec![0.0; nb];
                self.beam_in_scatter(bi, origin, dir, travelled, &path, &ext, &tau0, &mut leg);
                for b in 0..nb {
                    radiance[b] += start[b] * leg[b];
                }
            }
        }
        end
    }
}

/// How one leg of a march ended.
enum Leg {
    /// Scattered in the forward peak at this point, in this slab.
    Deflect(DVec3, usize),
    /// At the surface from below, here.
    Surface(DVec3),
    /// On the floor, the bottom or an object, beyond reach, or lost.
    End,
}

/// The coarsest band grid (nm per band) the spectral kernel smooths across
/// (see [`MarchSettings::band_kernel`]). Across wider steps a spectrum is
/// not smooth (water's absorption doubles between 600 and 650 nm): on the
/// bands 450, 500 and 620 nm the kernel moved camera radiance by up to 9 %
/// against the path tracer (tests/camera_radiance.rs). Coarser grids get
/// no kernel.
pub const KERNEL_MAX_STEP_NM: f64 = 10.0;

/// The longest bin of the beam estimate, in optical depth of the most
/// attenuating band: within it each band's transmittance is taken at the
/// bin's flux-weighted centre (error ≈ τ²/24 ≈ 4 × 10⁻⁴).
const BEAM_BIN_TAU: f64 = 0.1;

/// Scattering angles beyond which the sun's single scattering reads the
/// phase function from a table (see [`Marcher::sun_phase`]), degrees.
const SUN_TABLE_DEG: f64 = 20.0;

/// How much longer a camera march's segments are where the in-scatter
/// comes from the cache: a segment then only places one sample of the
/// sun's single scattering (the cache is read in its own bins), and on the
/// harbour at 256² four times longer segments took the camera from 24 to
/// 11 s at 4.9 % noise instead of 4.8 % (docs/accuracy.md).
pub const CACHE_SEGMENT_FACTOR: f64 = 4.0;

/// The longest bin of the cache's read along a ray, in optical depth of
/// the bands' mean extinction (each band's transmittance is integrated over
/// the bin exactly; the cache is read once, at its middle).
const CACHE_BIN_TAU: f64 = 0.25;

/// A point on [0, len] with density ∝ e^{−c t} (uniform when c·len is
/// tiny), and that density there.
fn sample_attenuated(len: f64, c: f64, u: f64) -> (f64, f64) {
    let x = c * len;
    if !(x > 1e-6) || !x.is_finite() {
        return (u * len, if len > 0.0 { 1.0 / len } else { 0.0 });
    }
    // Inverse CDF of the truncated exponential.
    let norm = -(-x).exp_m1(); // 1 − e^{−c len}
    let t = (-(-u * norm).ln_1p() / c).clamp(0.0, len);
    (t, c * (-c * t).exp() / norm)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::ir;

    use crate::optics::testutil::one_phase as mixture;

    /// The capped phase function plus the truncated fraction is the whole
    /// phase function: ∫ min(β̃, cap) dΩ + f = 1, by fine quadrature; and an
    /// isotropic phase function has nothing to truncate.
    /// The attenuated sampler's density integrates to 1 and its weights
    /// reproduce ∫₀ᴸ e^{−c t} dt for another band's c.
    #[test]
    fn attenuated_segment_sampling_is_unbiased() {
        for (len, c_s, c_b) in [(2.0, 1.5, 0.4), (0.1, 1e-9, 2.0), (3.0, 4.0, 4.0)] {
            let n = 200_000;
            let mut sum = 0.0;
            for i in 0..n {
                let (t, pdf) = sample_attenuated(len, c_s, (i as f64 + 0.5) / n as f64);
                assert!((0.0..=len).contains(&t) && pdf > 0.0);
                sum += (-c_b * t).exp() / pdf;
            }
            let want = (1.0 - (-c_b * len).exp()) / c_b;
            assert!(
                (sum / n as f64 - want).abs() < 1e-3 * want,
                "{len} {c_s} {c_b}"
            );
        }
    }

    #[test]
    fn truncation_conserves_the_scattered_power() {
        for (p, theta) in [
            (ir::Phase::HenyeyGreenstein { g: 0.9 }, 20f64),
            (ir::Phase::HenyeyGreenstein { g: 0.99 }, 5.0),
            (ir::Phase::Rayleigh, 30.0),
        ] {
            let m = mixture(p.clone());
            let t = Truncation::new(&m, theta.to_radians());
            let n = 200_000;
            let mut total = 0.0;
            for j in 0..n {
                let psi = std::f64::consts::PI * (j as f64 + 0.5) / n as f64;
                let v = if psi.cos() > t.cos_theta {
                    m.eval(0, psi.cos()).min(t.cap[0])
                } else {
                    m.eval(0, psi.cos())
                };
                total += v * psi.sin() * std::f64::consts::PI / n as f64;
            }
            total *= std::f64::consts::TAU;
            assert!(
                (total + t.fraction[0] - 1.0).abs() < 1e-4,
                "{p:?}: ∫ capped {total} + f {} ≠ 1",
                t.fraction[0]
            );
            assert!(t.fraction[0] > 0.0);
        }
        let iso = Truncation::new(&mixture(ir::Phase::Isotropic), 0.3);
        assert!(iso.fraction[0].abs() < 1e-12);
    }
}
