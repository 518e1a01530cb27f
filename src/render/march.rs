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

use crate::render::boundary::effective_volume;
use crate::render::phase_table::SmoothedMixture;
use crate::render::photon::StoredPhoton;
use crate::render::photon_map::{PhotonMap, SpectralQuery};
use crate::render::rng::Rng;
use crate::render::transport::Column;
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
    /// [`SpectralQuery::band_kernel`]).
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
    /// The sun's refracted beam for next-event estimation of its single
    /// scattering (flat surface, sun up); see [`MarchSettings::sun_next_event`].
    pub sun: Option<&'a crate::render::lights::sun::SunBeam>,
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
        _: &mut Rng,
        out: &mut [f64],
    ) -> bool {
        Marcher::solid_radiance(self, p, hit, out);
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
        // Truncation replaces smoothing (its fraction is of the exact phase function).
        let smoothed = if settings.phase_blur_deg > 0.0 && settings.truncation_deg <= 0.0 {
            column
                .slabs
                .iter()
                .map(|s| SmoothedMixture::new(&s.4, settings.phase_blur_deg.to_radians()))
                .collect()
        } else {
            Vec::new()
        };
        let truncation = if settings.truncation_deg > 0.0 {
            let theta = settings.truncation_deg.clamp(0.0, 90.0).to_radians();
            column
                .slabs
                .iter()
                .map(|s| Truncation::new(&s.4, theta))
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
        }
    }

    /// Radiance leaving a solid (floor or object) at `p`: Lambertian,
    /// ρ E / π, with E from the photons that arrived on faces turned the
    /// same way there.
    pub fn solid_radiance(&self, p: DVec3, h: &crate::render::geometry::Hit, out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        let Some(m) = self.floor_map else { return };
        let bottom = self.column.bottom.as_ref().map_or(&[][..], |b| &b.1[..]);
        let s = &self.settings;
        m.irradiance(
            self.wrap(p),
            h.normal,
            s.k * FLOOR_K_FACTOR,
            s.max_radius,
            self.widths_nm,
            out,
        );
        for (b, v) in out.iter_mut().enumerate() {
            *v *= self.column.solids.reflectance(h.solid, bottom, b) / std::f64::consts::PI;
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
        let down = match (&self.column.solids.floor, &self.column.bottom) {
            (Some(f), _) => f.depth_at(p.x, p.y) - depth,
            (None, Some(b)) => b.0 - depth,
            _ => f64::INFINITY,
        };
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
    /// along −dir), per band.
    pub fn march(&self, origin: DVec3, dir: DVec3, rng: &mut Rng) -> RayResult {
        let nb = self.widths_nm.len();
        let mut radiance = vec![0.0; nb];
        let mut trans = vec![1.0; nb];
        let mut est = vec![0.0; nb];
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
        let mut at_surface = None;
        let mut min_step = 0.0f64;
        for _ in 0..100_000 {
            let depth = -pos.z;
            let i = self.column.slab_index(depth, mu > 0.0);
            let (top, bot, c_full, albedo, mix) = &self.column.slabs[i];
            let trunc = self.truncation.get(i);
            // Extinction along the view, less the truncated forward scattering.
            let c_eff: Vec<f64>;
            let c: &Vec<f64> = match trunc {
                Some(t) => {
                    c_eff = (0..nb)
                        .map(|b| {
                            // A slab without scatterers has no fractions (nothing to truncate).
                            let f = t.fraction.get(b).copied().unwrap_or(0.0);
                            c_full[b] * (1.0 - f * albedo[b])
                        })
                        .collect();
                    &c_eff
                }
                None => c_full,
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
            if !step.is_finite() || step <= 0.0 {
                if floor_hit.is_none() {
                    break;
                }
                step = 0.0;
            }
            // Jittered sample point within the segment.
            // The sample point, drawn with density ∝ e^{−c̄t} over the
            // segment (c̄ the bands' mean extinction) and each band weighted
            // by e^{−c_b t}/pdf(t): unbiased for any source along the
            // segment, and where the segment is longer than an attenuation
            // length (a sparse map's long segments) the point falls where the
            // light that reaches the eye comes from, not uniformly.
            let c_mean = c.iter().sum::<f64>() / nb.max(1) as f64;
            let (t, pdf) = sample_attenuated(step, c_mean, rng.next_f64());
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
            let max_order = s.max_order.unwrap_or(u16::MAX);
            let sun = self.sun.filter(|_| s.sun_next_event);
            // The phase function the estimate weights by: smoothed or
            // capped inside the truncation cone, as the settings say.
            let phase = |b: usize, cos: f64| {
                let v = match self.smoothed.get(i) {
                    Some(t) => t.eval(b, cos),
                    None => mix.eval(b, cos),
                };
                match trunc {
                    Some(t) if cos > t.cos_theta => {
                        v.min(t.cap.get(b).copied().unwrap_or(f64::INFINITY))
                    }
                    _ => v,
                }
            };
            let weight = |p: &StoredPhoton| {
                if p.scatter_order() > max_order || (sun.is_some() && p.is_direct_sun()) {
                    return 0.0;
                }
                phase(p.band as usize, p.direction().dot(w_out))
            };
            let found = self.map.estimate_spectral(q, &query, weight, vol, &mut est);
            // The sun's single scattering, exactly: b·β̃(ψ)·E_beam(point),
            // with the scene's own phase function averaged over the disk
            // near the beam (no truncation: the beam is a near-delta, which
            // delta-M's smooth-radiance assumption does not fit).
            if let Some(sun) = sun {
                let at = pos + dir * t;
                for (b, e) in est.iter_mut().enumerate() {
                    if let Some((travel, irr, sigma)) = sun.at(self.column, at, b) {
                        let scatter = c_full[b] * albedo[b];
                        let beta = crate::render::lights::sun::SunBeam::phase(
                            mix,
                            b,
                            travel.dot(w_out),
                            sigma,
                        );
                        *e += scatter * beta * irr * self.widths_nm[b];
                    }
                }
            }
            min_step = 0.5 * found.core.radius;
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
            }
            pos += dir * step;
            if let Some(h) = floor_hit {
                let mut l = vec![0.0; nb];
                self.solid_radiance(pos, &h, &mut l);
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
                    // Lambertian bottom: L = ρ E_d / π.
                    if let Some((_, refl)) = &self.column.bottom {
                        for b in 0..nb {
                            radiance[b] +=
                                trans[b] * refl[b] * self.bottom_ed[b] / std::f64::consts::PI;
                        }
                    }
                    break;
                }
                if mu < 0.0 && depth <= 1e-9 {
                    pos.z = 0.0;
                    at_surface = Some((pos, dir));
                    break;
                }
                // Nudge into the next slab.
                pos += dir * 1e-9;
            }
            if trans.iter().all(|t| *t < s.min_transmittance) {
                break;
            }
        }
        RayResult {
            radiance,
            transmittance: trans,
            at_surface,
        }
    }
}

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
    use crate::optics::phase::PhaseMixture;
    use crate::scene::ir;

    fn mixture(p: ir::Phase) -> PhaseMixture {
        PhaseMixture::from_scatterers(&[ir::Scatterer {
            name: "x".into(),
            phase: p,
            b: vec![1.0],
        }])
        .unwrap()
    }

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
