//! The sun: a disk on the sky (emission, radiance, power) and its direct
//! beam below the surface, flat or wavy, for next-event estimation.
//!
//! Why the beam is here: the reference tracer and the camera march both add the
//! unscattered sun at a point in the water (every collision, every segment
//! of a march); they must agree on the Fresnel transmission, the
//! compression of the beam by refraction, its attenuation along the
//! refracted path and the shade of the floor and objects, or the photon map
//! could not be measured against the reference.
//!
//! On a flat surface the refracted direction of each band does not depend on
//! where the beam enters, so it is prepared once per band. Under waves it
//! does, and each point's beam is found through the facet it crossed.

use super::travel_direction;
use crate::render::medium::Column;
use crate::render::rng::Rng;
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
    pub(crate) mu: f64,
}

impl Sun {
    /// The scene's sun, when it is above the horizon.
    pub fn new(scene: &ir::Scene) -> Option<Sun> {
        let s = scene.sun().filter(|s| s.zenith_deg < 90.0)?;
        Some(Sun::disk(
            s.zenith_deg,
            s.azimuth_deg,
            s.half_angle_deg,
            &s.irradiance,
        ))
    }

    /// A uniform disk at (zenith, azimuth) of angular radius `half_angle_deg`
    /// sending `irradiance` per band onto a plane normal to its beam (the
    /// sun's, or the moon's: [`super::moon::Moon`]).
    pub fn disk(zenith_deg: f64, azimuth_deg: f64, half_angle_deg: f64, irradiance: &[f64]) -> Sun {
        let cos_half = half_angle_deg.to_radians().cos();
        let omega = std::f64::consts::TAU * (1.0 - cos_half);
        Sun {
            travel: travel_direction(zenith_deg, azimuth_deg),
            half_angle: half_angle_deg.to_radians(),
            cos_half,
            radiance: irradiance.iter().map(|e| e / omega).collect(),
            irradiance: irradiance.to_vec(),
            mu: zenith_deg.to_radians().cos(),
        }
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

/// The sun as next-event estimation sees it below the surface.
///
/// Under a flat surface each band's refracted beam is the same everywhere
/// and is prepared once. Under waves the beam reaching a point crossed one
/// facet: [`SunBeam::sample`] finds where (see [`RoughCrossing`]), from a
/// random sub-grid facet, and all bands share that crossing.
pub struct SunBeam {
    /// Direction of travel of the disk's centre, in air.
    pub travel: DVec3,
    /// Angular radius of the disk in air, radians.
    pub half_angle: f64,
    /// Per band: the refracted beam of a flat surface (under waves, of the
    /// mean plane: the disk's size in water), or None where it does not enter.
    bands: Vec<Option<Refracted>>,
    /// The sun's irradiance on a plane normal to its beam, per band.
    irradiance: Vec<f64>,
    /// Whether the surface has waves (resolved or sub-grid).
    rough: bool,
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

/// Where the sun's beam that reaches one point under waves crossed the
/// surface, and what it carries.
///
/// The surface is the mean plane with the wave field's facet normals
/// (`render::surface`), as pass 1 sees it: a photon entering at s travels
/// straight along the direction t(s) refracted about the facet at s (the
/// resolved normal plus a random sub-grid facet). The crossing that lands
/// on a point x at depth d solves s + t(s)·d/μ(s) = x, found by fixed-point
/// iteration. The beam there is the flux that entered per horizontal m²
/// (E μa · facet weight · T) spread over the landing area, E μa w T / μ(s).
///
/// The focusing of the resolved waves (the Jacobian |∂x/∂s| of entry →
/// landing point) is left out, measured: with it the mean direct
/// irradiance over a depth plane is right above the waves' focal depth
/// (−0.07 % at 0.5 m) but 27 % high at 3 m, past the caustics, where
/// several crossings land on x and the fixed point finds one; without it
/// the mean is within 0.05 % and 0.2 % at both depths (the
/// `beam_under_waves_carries_what_photons_carry` test). The caustic
/// network itself is the price: a metre-scale pattern that the photon
/// map's metre-wide searches did not resolve either.
#[derive(Clone, Copy, Debug)]
pub struct RoughCrossing {
    /// Direction of travel in the water.
    pub travel: DVec3,
    /// Irradiance on a plane normal to the beam just below the surface per
    /// unit of the sun's irradiance normal to its beam (before attenuation).
    pub factor: f64,
    /// |cos| of the refracted direction's zenith angle.
    pub mu_w: f64,
}

/// The sun's beam at one point in the water, for all bands: from
/// [`SunBeam::sample`].
pub struct BeamAt<'a> {
    beam: &'a SunBeam,
    pos: DVec3,
    /// Under waves, the crossing all bands share (None when flat).
    crossing: Option<RoughCrossing>,
}

impl BeamAt<'_> {
    /// The beam in `band`: its direction of travel, its irradiance on a
    /// plane normal to it (attenuated along the refracted path) and the
    /// disk's angular radius in water. None where the floor or an object
    /// shades the point, or the beam does not enter.
    pub fn band(&self, column: &Column, band: usize) -> Option<(DVec3, f64, f64)> {
        match &self.crossing {
            None => self.beam.at(column, self.pos, band),
            Some(x) => {
                let r = self.beam.bands.get(band).copied().flatten()?;
                let tau = crate::render::medium::optical_depth(column, -self.pos.z, band) / x.mu_w;
                let e = self.beam.irradiance.get(band)? * x.factor * (-tau).exp();
                Some((x.travel, e, r.sigma))
            }
        }
    }
}

impl SunBeam {
    /// The sun's beam below the scene's surface; None when no band's beam
    /// enters the water.
    pub fn new(sun: &Sun, column: &Column) -> Option<SunBeam> {
        let travel = sun.travel;
        let half_angle = sun.half_angle;
        let flat = crate::render::surface::SurfaceModel::flat();
        let surface = if column.surface.is_flat() {
            &column.surface
        } else {
            &flat
        };
        let bands: Vec<Option<Refracted>> = (0..column.n.len())
            .map(|b| {
                let n = column.n[b];
                let c = surface.cross(0.0, 0.0, travel, n, [0.5, 0.5]);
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
        if bands.iter().all(Option::is_none) {
            return None;
        }
        Some(SunBeam {
            travel,
            half_angle,
            bands,
            irradiance: sun.irradiance.clone(),
            rough: !column.surface.is_flat(),
        })
    }

    /// The beam's direction of travel in the water, refracted by the mean
    /// plane (of the first band that enters).
    pub fn travel_in_water(&self) -> Option<DVec3> {
        self.bands.iter().flatten().next().map(|r| r.travel)
    }

    /// Whether the beam crosses waves (so [`SunBeam::sample`] draws from `rng`).
    pub fn is_rough(&self) -> bool {
        self.rough
    }

    /// The beam at `pos` (in the water) for every band. Under a flat
    /// surface nothing is drawn from `rng`; under waves one sub-grid facet
    /// is, and None means that facet lets no sunlight reach `pos` (masked,
    /// shaded, or reflected away) — zero, in an estimate whose mean over
    /// facets is right.
    pub fn sample(&self, column: &Column, pos: DVec3, rng: &mut Rng) -> Option<BeamAt<'_>> {
        let crossing = if self.rough {
            Some(self.rough_crossing(column, pos, rng.next_2d())?)
        } else {
            None
        };
        Some(BeamAt {
            beam: self,
            pos,
            crossing,
        })
    }

    /// The crossing of the beam that lands on `pos` through sub-grid facet
    /// `u` (see [`RoughCrossing`]), with the shade of the floor and objects;
    /// None where there is none.
    pub fn rough_crossing(
        &self,
        column: &Column,
        pos: DVec3,
        u: [f64; 2],
    ) -> Option<RoughCrossing> {
        let depth = (-pos.z).max(0.0);
        let n = column.n.iter().sum::<f64>() / column.n.len().max(1) as f64;
        let mu_a = -self.travel.z;
        if mu_a <= 0.0 {
            return None;
        }
        // Where a ray entering at (x, y) lands at `depth`, and what it carries.
        let land = |x: f64, y: f64| -> Option<(DVec3, f64, [f64; 2])> {
            let c = column.surface.cross(x, y, self.travel, n, u);
            let t = c.transmitted?;
            if c.weight <= 0.0 || t.z >= 0.0 {
                return None;
            }
            let s = depth / -t.z;
            Some((
                t,
                c.weight * (1.0 - c.reflectance),
                [x + t.x * s, y + t.y * s],
            ))
        };
        let mut s = [pos.x, pos.y];
        let mut found = None;
        for _ in 0..12 {
            let (t, carried, at) = land(s[0], s[1])?;
            let miss = [pos.x - at[0], pos.y - at[1]];
            found = Some((t, carried));
            if miss[0].abs().max(miss[1].abs()) < 1e-7 * (1.0 + depth) {
                break;
            }
            s = [s[0] + miss[0], s[1] + miss[1]];
        }
        let (t, carried) = found?;
        let mu_w = -t.z;
        if self.shaded(column, pos, t, depth / mu_w) {
            return None;
        }
        Some(RoughCrossing {
            travel: t,
            factor: mu_a * carried / mu_w,
            mu_w,
        })
    }

    /// The sun's irradiance on a plane normal to its beam above the
    /// water, per band.
    pub fn irradiance(&self) -> &[f64] {
        &self.irradiance
    }

    /// The beam at `pos` (in the water) in `band` under a flat surface: its
    /// direction of travel, its irradiance on a plane normal to it there
    /// (attenuated along the refracted path) and the disk's angular radius
    /// in water. None where the floor or an object shades the point, or the
    /// beam does not enter. Under waves use [`SunBeam::sample`].
    pub fn at(&self, column: &Column, pos: DVec3, band: usize) -> Option<(DVec3, f64, f64)> {
        let r = self.bands.get(band).copied().flatten()?;
        let t = r.travel;
        if self.shaded(column, pos, t, -pos.z / r.mu_w) {
            return None;
        }
        let tau = crate::render::medium::optical_depth(column, -pos.z, band) / r.mu_w;
        Some((t, r.e0 * (-tau).exp(), r.sigma))
    }

    /// Whether the floor or an object shades `pos` from the beam that
    /// travels along `t` in the water, `to_surface` metres from where it
    /// entered: in the water, or (a pier's deck) above the entry point.
    fn shaded(&self, column: &Column, pos: DVec3, t: DVec3, to_surface: f64) -> bool {
        let solids = &column.solids;
        if solids.is_empty() {
            return false;
        }
        if solids.hit(pos, -t, to_surface).is_some() {
            return true;
        }
        let entry = pos - t * to_surface;
        solids.top_z > 0.0 && solids.object_hit(entry, -self.travel, 1e5).is_some()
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::compile_for_test as scene;

    /// Under waves the direct beam found for a point (fixed-point crossing,
    /// one sub-grid facet) must bring, averaged over the points of a depth
    /// plane, the light that pass 1's photons carry there: entry points
    /// uniform on the surface, a sub-grid facet each, straight on along the
    /// refracted direction. Compared in a pure absorber, whose direct
    /// horizontal irradiance E_d(z) = E μa ⟨w T e^{−a z/μw}⟩ is all there is.
    /// A dropped facet weight or Fresnel factor, a factor μa/μw the wrong
    /// way round or the focusing Jacobian put in moves the mean by 5–30 %.
    #[test]
    fn beam_under_waves_carries_what_photons_carry() {
        let surfaces = [
            ("surface { wind = 10 m/s }", 0.0),
            (
                "surface { waves = pierson_moskowitz(wind = 7 m/s) extent = 20 m x 20 m grid = 128 x 128 }",
                20.0,
            ),
        ];
        let a = 0.3;
        for (surface, extent) in surfaces {
            let s = scene(&format!(
                "import std.water\nbands [550 nm]\n\
                 sun {{ zenith = 50 deg irradiance = 1 W/m^2/nm }}\n{surface}\n\
                 medium m {{ base = water.slab(a = {a} /m, b = 0 /m, n = 1.34) }}\n\
                 sensor p = radiometer {{ depths = [1 m] }}\n"
            ));
            let column = Column::new(&s).unwrap();
            let sun = Sun::new(&s).unwrap();
            let beam = SunBeam::new(&sun, &column).unwrap();
            assert!(beam.is_rough());
            let side = if extent > 0.0 { extent } else { 1.0 };
            let n = 200_000;
            for depth in [0.5, 3.0] {
                let mut rng = Rng::new(11, 0);
                let (mut nee, mut nee2) = (0.0, 0.0);
                let (mut ph, mut ph2) = (0.0, 0.0);
                for _ in 0..n {
                    let pos = DVec3::new(rng.next_f64() * side, rng.next_f64() * side, -depth);
                    let v = beam.sample(&column, pos, &mut rng).map_or(0.0, |b| {
                        let (t, e, _) = b.band(&column, 0).unwrap();
                        e * -t.z
                    });
                    nee += v;
                    nee2 += v * v;
                    // A photon as pass 1 traces it.
                    let (x, y) = (rng.next_f64() * side, rng.next_f64() * side);
                    let c = column.surface.cross(x, y, sun.travel, 1.34, rng.next_2d());
                    let v = match c.transmitted {
                        Some(t) if c.weight > 0.0 => {
                            c.weight * (1.0 - c.reflectance) * sun.mu * (-a * depth / -t.z).exp()
                        }
                        _ => 0.0,
                    };
                    ph += v;
                    ph2 += v * v;
                }
                let nf = n as f64;
                let (m1, m2) = (nee / nf, ph / nf);
                let s1 = ((nee2 / nf - m1 * m1) / nf).sqrt();
                let s2 = ((ph2 / nf - m2 * m2) / nf).sqrt();
                let sigma = (s1 * s1 + s2 * s2).sqrt();
                eprintln!("{surface} z {depth}: beam {m1:.5} ± {s1:.5}, photons {m2:.5} ± {s2:.5}");
                // 4σ, plus the 0.2 % that leaving out the focusing costs
                // past the caustics (see `RoughCrossing`).
                assert!(
                    (m1 - m2).abs() < 4.0 * sigma + 0.003 * m2 && sigma < 0.003 * m2,
                    "{surface}, {depth} m: beam {m1} ± {s1}, photons {m2} ± {s2}"
                );
            }
        }
    }
}
