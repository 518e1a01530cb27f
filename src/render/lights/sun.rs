//! The sun: a disk on the sky (emission, radiance, power) and its direct
//! beam below a flat surface, for next-event estimation.
//!
//! Why the beam is here: the reference tracer and the camera march both add the
//! unscattered sun at a point in the water (every collision, every segment
//! of a march); they must agree on the Fresnel transmission, the
//! compression of the beam by refraction, its attenuation along the
//! refracted path and the shade of the floor and objects, or the photon map
//! could not be measured against the reference.
//!
//! On a flat surface the refracted direction of each band does not depend on
//! where the beam enters, so it is prepared once per band.

use super::travel_direction;
use crate::render::medium::Column;
use crate::render::sampling::disk::sample_cone;
use crate::scene::ir;
use glam::DVec3;

/// The sun's disk, above the horizon.
#[derive(Clone, Debug)]
pub struct Sun {
    /// Direction of travel of the disk's centre.
    pub travel: DVec3,
    /// Angular radius of the disk, radians.
    pub half_angle: f64,
    /// cos of the angular radius.
    pub cos_half: f64,
    /// Radiance of the disk per band (its irradiance over its solid angle),
    /// W m⁻² sr⁻¹ nm⁻¹.
    pub radiance: Vec<f64>,
    /// Irradiance on a plane normal to the beam per band, W m⁻² nm⁻¹.
    irradiance: Vec<f64>,
    /// cos of the zenith angle.
    mu: f64,
}

impl Sun {
    /// The scene's sun, when it is above the horizon.
    pub fn new(scene: &ir::Scene) -> Option<Sun> {
        let s = scene.sun.as_ref().filter(|s| s.zenith_deg < 90.0)?;
        let cos_half = s.half_angle_deg.to_radians().cos();
        let omega = std::f64::consts::TAU * (1.0 - cos_half);
        Some(Sun {
            travel: travel_direction(s.zenith_deg, s.azimuth_deg),
            half_angle: s.half_angle_deg.to_radians(),
            cos_half,
            radiance: s.irradiance.iter().map(|e| e / omega).collect(),
            irradiance: s.irradiance.clone(),
            mu: s.zenith_deg.to_radians().cos(),
        })
    }

    /// Direction toward the disk's centre.
    pub fn toward(&self) -> DVec3 {
        -self.travel
    }

    /// Solid angle of the disk, sr.
    pub fn solid_angle(&self) -> f64 {
        std::f64::consts::TAU * (1.0 - self.cos_half)
    }

    /// Irradiance through a horizontal plane per band, W m⁻² nm⁻¹.
    pub fn horizontal_irradiance(&self) -> Vec<f64> {
        self.irradiance.iter().map(|e| e * self.mu).collect()
    }

    /// A direction of travel uniformly within the disk.
    pub fn sample_emission(&self, u: [f64; 2]) -> DVec3 {
        sample_cone(self.travel, self.half_angle, u)
    }

    /// Adds `weight ×` the disk's radiance when `dir` looks into it.
    pub fn add_radiance(&self, dir: DVec3, weight: f64, out: &mut [f64]) {
        if dir.dot(self.toward()) >= self.cos_half {
            for (o, v) in out.iter_mut().zip(&self.radiance) {
                *o += weight * v;
            }
        }
    }
}

/// The sun as next-event estimation sees it (flat surface, sun up).
pub struct SunBeam {
    /// Direction of travel of the disk's centre, in air.
    pub travel: DVec3,
    /// Angular radius of the disk in air, radians.
    pub half_angle: f64,
    /// Per band: the refracted beam, or None where it does not enter.
    bands: Vec<Option<Refracted>>,
}

/// The refracted beam of one band.
#[derive(Clone, Copy, Debug)]
struct Refracted {
    /// Direction of travel in the water.
    travel: DVec3,
    /// Irradiance on a plane normal to the beam just below the surface,
    /// W m⁻² nm⁻¹ (Fresnel transmitted, compressed by μa/μw).
    e0: f64,
    /// cos of the refracted beam's zenith angle.
    mu_w: f64,
    /// The disk's angular radius in water, radians.
    sigma: f64,
}

impl SunBeam {
    /// The sun's refracted beam, where next-event estimation applies: a
    /// flat surface (through waves there is no single refracted beam).
    /// None otherwise.
    pub fn new(sun: &Sun, column: &Column) -> Option<SunBeam> {
        if !column.surface.is_flat() {
            return None;
        }
        let travel = sun.travel;
        let half_angle = sun.half_angle;
        let bands = (0..column.n.len())
            .map(|b| {
                let n = column.n[b];
                let c = column.surface.cross(0.0, 0.0, travel, n, [0.5, 0.5]);
                let t = c.transmitted?;
                let (mu_a, mu_w) = (-travel.z, -t.z);
                if mu_a <= 0.0 || mu_w <= 0.0 {
                    return None;
                }
                // Refraction maps solid angle as dΩw = dΩa·μa/(n² μw): the
                // cone of equal solid angle (its ellipticity at oblique
                // incidence is ignored).
                Some(Refracted {
                    travel: t,
                    e0: sun.irradiance[b] * (1.0 - c.reflectance) * mu_a / mu_w,
                    mu_w,
                    sigma: half_angle * (mu_a / (n * n * mu_w)).sqrt(),
                })
            })
            .collect();
        Some(SunBeam {
            travel,
            half_angle,
            bands,
        })
    }

    /// The beam at `pos` (in the water) in `band`: its direction of travel,
    /// its irradiance on a plane normal to it there (attenuated along the
    /// refracted path) and the disk's angular radius in water. None where
    /// the floor or an object shades the point, or the beam does not enter.
    pub fn at(&self, column: &Column, pos: DVec3, band: usize) -> Option<(DVec3, f64, f64)> {
        let r = self.bands.get(band).copied().flatten()?;
        let t = r.travel;
        // The floor or an object can shade the point from the refracted
        // beam, in the water or (a pier's deck) above it.
        let solids = &column.solids;
        if !solids.is_empty() {
            let to_surface = -pos.z / r.mu_w;
            if solids.hit(pos, -t, to_surface).is_some() {
                return None;
            }
            let at = pos - t * to_surface;
            if solids.top_z > 0.0 && solids.object_hit(at, -self.travel, 1e5).is_some() {
                return None;
            }
        }
        let tau = crate::render::medium::optical_depth(column, -pos.z, band) / r.mu_w;
        Some((t, r.e0 * (-tau).exp(), r.sigma))
    }

    /// The phase function a collision sees the sun's disk (angular radius
    /// `sigma` in water) with: near the disk the cap average over the disk —
    /// its exact expectation, where a point value would give a forward-peaked
    /// phase function (Petzold's spans six decades) an unbounded variance — and
    /// farther out the point value, which differs from the cap average by
    /// O((σ/ψ)²) < 1 %.
    pub fn phase(
        mix: &crate::optics::phase::PhaseMixture,
        band: usize,
        cos: f64,
        sigma: f64,
    ) -> f64 {
        let psi = cos.clamp(-1.0, 1.0).acos();
        if psi < 10.0 * sigma {
            crate::render::phase_table::cap_average(mix, band, psi, sigma)
        } else {
            mix.eval(band, cos)
        }
    }
}
