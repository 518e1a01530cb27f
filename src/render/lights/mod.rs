//! Lights: the one model of everything that emits, as every integrator sees it.
//!
//! Why one place: pass 1, the cameras, the surface-reflected radiance and the
//! reference path tracer must agree on how bright each light is, in which
//! direction it sends its light and how a photon count becomes watts — or
//! the photon map could not be measured against the reference. Each light
//! kind is one file and answers four questions:
//!
//! 1. **emit** — its emitting elements, each with the flux it sends through
//!    a horizontal unit area per band, and a direction sampled within one
//!    (pass 1 picks an element by flux, a band by the element's spectral
//!    flux, then a direction, as in the source paper's photon generation);
//! 2. **toward a point** — the light's direction and solid angle seen from a
//!    point, for next-event estimation (the sun's disk; the sun's refracted
//!    beam below the surface, flat or wavy, [`sun::SunBeam`]); a light without it (the
//!    sky) is found by the paths and photons that meet it;
//! 3. **radiance** along a ray that meets it;
//! 4. **power** — its horizontal irradiance above the surface per band.
//!
//! [`Lights`] holds the scene's lights and owns the normalisation from
//! photon counts to W ([`Lights::photon_power`], [`Lights::per_nm`]).

pub mod sky;
pub mod sun;

use crate::render::rng::Rng;
use crate::render::sampling::alias::AliasTable;
use crate::scene::ir;
use glam::DVec3;

/// Unit vector toward which light from a source at (zenith, azimuth) travels.
/// Azimuth is clockwise from north (+y) toward east (+x).
pub fn travel_direction(zenith_deg: f64, azimuth_deg: f64) -> DVec3 {
    let (t, p) = (zenith_deg.to_radians(), azimuth_deg.to_radians());
    -DVec3::new(t.sin() * p.sin(), t.sin() * p.cos(), t.cos())
}

/// One light of a scene.
#[derive(Clone, Debug)]
pub enum Light {
    /// The sun's disk (above the horizon).
    Sun(sun::Sun),
    /// The sky dome, as quads for emission and a model for radiance.
    Sky(sky::Sky),
}

impl Light {
    /// Number of emitting elements (pass 1 picks among all lights' elements).
    pub fn elements(&self) -> usize {
        match self {
            Light::Sun(_) => 1,
            Light::Sky(s) => s.quads.len(),
        }
    }

    /// Flux of element `e` through a horizontal unit area, per band, W m⁻² nm⁻¹.
    pub fn element_flux(&self, e: usize) -> Vec<f64> {
        match self {
            Light::Sun(s) => s.horizontal_irradiance(),
            Light::Sky(s) => s.quad_irradiance(e),
        }
    }

    /// A direction of travel for a photon of element `e`, from two uniforms.
    pub fn sample_emission(&self, e: usize, u: [f64; 2]) -> DVec3 {
        match self {
            Light::Sun(s) => s.sample_emission(u),
            Light::Sky(s) => s.sample_emission(e, u),
        }
    }

    /// Adds `weight ×` the radiance seen looking along `dir` (toward the
    /// light, dir.z > 0) to `out`.
    pub fn add_radiance(&self, dir: DVec3, weight: f64, out: &mut [f64]) {
        match self {
            Light::Sun(s) => s.add_radiance(dir, weight, out),
            Light::Sky(s) => s.add_radiance(dir, weight, out),
        }
    }

    /// Horizontal irradiance just above the surface, per band, W m⁻² nm⁻¹.
    pub fn power(&self) -> Vec<f64> {
        match self {
            Light::Sun(s) => s.horizontal_irradiance(),
            Light::Sky(s) => s.horizontal_irradiance(),
        }
    }
}

/// A photon leaving a light.
#[derive(Clone, Copy, Debug)]
pub struct Emitted {
    /// Direction of travel.
    pub dir: DVec3,
    pub band: usize,
    /// Straight from the sun's disk (its single scattering may come by
    /// next-event estimation instead).
    pub from_sun: bool,
}

/// The lights of a scene and the photon generator over all of them.
pub struct Lights {
    /// In emission order: the sun, then the sky.
    pub lights: Vec<Light>,
    /// Per emitting element with flux: (light index, element index).
    elements: Vec<(usize, usize)>,
    /// Band pickers per element (alias tables over band flux × width).
    band_pick: Vec<AliasTable>,
    elem_pick: Option<AliasTable>,
    /// Total horizontal flux density, W m⁻², summed over bands.
    total_flux: f64,
    /// Band widths, nm.
    widths_nm: Vec<f64>,
    /// Horizontal downwelling spectral irradiance just above the surface per
    /// band, W m⁻² nm⁻¹ (all lights), the exact value of Ed(0⁺).
    ed_above: Vec<f64>,
}

impl Lights {
    /// The scene's lights. Elements with zero flux are never picked.
    pub fn new(scene: &ir::Scene) -> Lights {
        let nb = scene.bands.len();
        let widths = &scene.bands.width_nm;
        let mut lights = Vec::new();
        if let Some(s) = sun::Sun::new(scene) {
            lights.push(Light::Sun(s));
        }
        if let Some(s) = sky::Sky::new(scene) {
            lights.push(Light::Sky(s));
        }
        let mut ed_above = vec![0.0; nb];
        let (mut elements, mut band_pick, mut weights) = (Vec::new(), Vec::new(), Vec::new());
        for (li, light) in lights.iter().enumerate() {
            for e in 0..light.elements() {
                let f = light.element_flux(e);
                for b in 0..nb {
                    ed_above[b] += f[b];
                }
                let w: Vec<f64> = f.iter().zip(widths).map(|(x, w)| x * w).collect();
                let total: f64 = w.iter().sum();
                if let (true, Ok(t)) = (total > 0.0, AliasTable::new(&w)) {
                    band_pick.push(t);
                    weights.push(total);
                    elements.push((li, e));
                }
            }
        }
        Lights {
            lights,
            elements,
            band_pick,
            elem_pick: AliasTable::new(&weights).ok(),
            total_flux: weights.iter().sum(),
            widths_nm: widths.clone(),
            ed_above,
        }
    }

    /// True when nothing emits.
    pub fn is_dark(&self) -> bool {
        self.elem_pick.is_none()
    }

    /// Samples a photon's direction, band and origin light. Four uniforms,
    /// in this order: element, band, direction (2).
    pub fn emit(&self, rng: &mut Rng) -> Option<Emitted> {
        let pick = self.elem_pick.as_ref()?;
        let (k, _) = pick.sample(rng.next_f64());
        let (band, _) = self.band_pick[k].sample(rng.next_f64());
        let (li, e) = self.elements[k];
        let light = &self.lights[li];
        let dir = light.sample_emission(e, rng.next_2d());
        Some(Emitted {
            dir: dir.normalize(),
            band,
            from_sun: matches!(light, Light::Sun(_)),
        })
    }

    /// Power carried by each of `shots` photons shot over a square of side
    /// `side_m`, W (summed over bands).
    pub fn photon_power(&self, shots: u64, side_m: f64) -> f64 {
        (self.total_flux / shots as f64) * side_m * side_m
    }

    /// Spectral irradiance of a unit tally weight per photon shot per unit
    /// area in `band`, W m⁻² nm⁻¹: multiply by Σ weight / shots.
    pub fn per_nm(&self, band: usize) -> f64 {
        self.total_flux / self.widths_nm[band]
    }

    /// Horizontal downwelling irradiance just above the surface per band,
    /// W m⁻² nm⁻¹ (the exact Ed(0⁺)).
    pub fn ed_above(&self) -> &[f64] {
        &self.ed_above
    }

    /// The sun, when it is up.
    pub fn sun(&self) -> Option<&sun::Sun> {
        self.lights.iter().find_map(|l| match l {
            Light::Sun(s) => Some(s),
            _ => None,
        })
    }

    /// Number of emitting elements of each light kind: (sun, sky quads).
    pub fn element_counts(&self) -> (usize, usize) {
        let sun = self
            .elements
            .iter()
            .filter(|(li, _)| matches!(self.lights[*li], Light::Sun(_)))
            .count();
        (sun, self.elements.len() - sun)
    }

    /// Adds `weight ×` the radiance seen looking along `dir` (dir.z > 0) to
    /// `out`: every light, the sun's disk included.
    pub fn add_radiance(&self, dir: DVec3, weight: f64, out: &mut [f64]) {
        if dir.z <= 0.0 {
            return;
        }
        // The sky first, then the disk: the order of the sums the outputs
        // have always had.
        for l in self.lights.iter().rev() {
            l.add_radiance(dir, weight, out);
        }
    }

    /// As [`Lights::add_radiance`] without the sun's disk, for views whose
    /// sun comes by next-event estimation (glint on rough water, a
    /// collision's single scattering).
    pub fn add_diffuse_radiance(&self, dir: DVec3, weight: f64, out: &mut [f64]) {
        if dir.z <= 0.0 {
            return;
        }
        for l in &self.lights {
            if let Light::Sky(s) = l {
                s.add_radiance(dir, weight, out);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::scene::compile_for_test as scene;

    /// The lights' powers add up to Ed(0⁺), and pass 1 emits from each light
    /// in proportion to its power (summed over bands × widths): a sun or sky
    /// drawn too often or too rarely would shift every result by the ratio.
    /// Bands of unequal width, so the per-nm scaling is exercised.
    #[test]
    fn photons_leave_each_light_in_proportion_to_its_power() {
        let s = scene(
            "import std.water\nbands [450 nm, 500 nm, 620 nm]\n\
             sun { zenith = 50 deg irradiance = 1.5 W/m^2/nm }\n\
             sky { radiance = std.sky.cardioidal(0.08 W/m^2/sr/nm) }\n\
             medium m { base = water.slab(a = 0.1 /m, b = 0.5 /m) }\n\
             sensor p = radiometer { depths = [1 m] }\n",
        );
        let lights = Lights::new(&s);
        let widths = &s.bands.width_nm;
        let powers: Vec<Vec<f64>> = lights.lights.iter().map(Light::power).collect();
        for b in 0..widths.len() {
            let sum: f64 = powers.iter().map(|p| p[b]).sum();
            assert!((sum - lights.ed_above()[b]).abs() < 1e-12 * sum, "band {b}");
        }
        let watts = |p: &Vec<f64>| p.iter().zip(widths).map(|(e, w)| e * w).sum::<f64>();
        let sun_share = watts(&powers[0]) / powers.iter().map(watts).sum::<f64>();
        let n = 200_000;
        let mut from_sun = 0;
        let mut band_count = vec![0usize; widths.len()];
        for i in 0..n {
            let e = lights.emit(&mut Rng::new(3, i)).unwrap();
            from_sun += e.from_sun as usize;
            band_count[e.band] += 1;
        }
        let f = from_sun as f64 / n as f64;
        let sigma = (sun_share * (1.0 - sun_share) / n as f64).sqrt();
        assert!(
            (f - sun_share).abs() < 4.0 * sigma,
            "sun share {f} vs {sun_share}"
        );
        // Bands in proportion to Ed(0⁺) × width.
        let total: f64 = (0..widths.len())
            .map(|b| lights.ed_above()[b] * widths[b])
            .sum();
        for (b, c) in band_count.iter().enumerate() {
            let p = lights.ed_above()[b] * widths[b] / total;
            let f = *c as f64 / n as f64;
            assert!(
                (f - p).abs() < 4.0 * (p * (1.0 - p) / n as f64).sqrt(),
                "band {b}: {f} vs {p}"
            );
        }
        // One photon's power is the whole flux over the photons shot.
        let side = 10.0;
        assert!(
            (lights.photon_power(n, side) * n as f64 - total * side * side).abs()
                < 1e-9 * total * side * side
        );
    }

    #[test]
    fn sun_direction_points_down_and_away_from_the_sun() {
        let d = travel_direction(30.0, 180.0);
        // Sun in the south (azimuth 180°): light travels north (+y) and down.
        assert!(d.z < 0.0 && d.y > 0.0 && d.x.abs() < 1e-12);
        assert!((d.z + 30f64.to_radians().cos()).abs() < 1e-12);
    }
}
