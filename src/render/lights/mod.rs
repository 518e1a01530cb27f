//! Lights: the one model of everything that emits, as every integrator sees it.
//!
//! Why one place: pass 1, the cameras, the surface-reflected radiance and the
//! reference path tracer must agree on how bright each light is, in which
//! direction it sends its light and how a photon count becomes watts — or
//! the photon map could not be measured against the reference. Each light
//! kind is one file (sun, moon, sky, lamp) and answers four questions:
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
//! 4. **power** — its horizontal irradiance above the surface per band
//!    (sun, sky), or its spectral power in W/nm (a lamp).
//!
//! A lamp is a point-like source in the scene, not a flux through the
//! surface: over a propagation area of side L the sun and sky send
//! E·L² watts, a lamp its power whatever L is, so how photons are shared
//! between them depends on the area ([`Lights::emitter`]).
//!
//! [`Lights`] holds the scene's lights and owns the normalisation from
//! photon counts to W ([`Emitter::photon_power`], [`Lights::per_nm`]).

pub mod lamp;
pub mod moon;
pub mod next_event;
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
    /// The moon's disk (above the horizon).
    Moon(moon::Moon),
    /// The sky dome, as quads for emission and a model for radiance.
    Sky(sky::Sky),
    /// A lamp in the scene (its power is in W per nm, not per m²).
    Lamp(lamp::Lamp),
}

impl Light {
    /// Number of emitting elements (pass 1 picks among all lights' elements).
    pub fn elements(&self) -> usize {
        match self {
            Light::Sun(_) | Light::Moon(_) | Light::Lamp(_) => 1,
            Light::Sky(s) => s.quads.len(),
        }
    }

    /// Flux of element `e` per band: through a horizontal unit area,
    /// W m⁻² nm⁻¹, for the sun and sky; a lamp's power, W nm⁻¹.
    pub fn element_flux(&self, e: usize) -> Vec<f64> {
        match self {
            Light::Sun(s) => s.horizontal_irradiance(),
            Light::Moon(m) => m.disk.horizontal_irradiance(),
            Light::Sky(s) => s.quad_irradiance(e),
            Light::Lamp(l) => l.power.clone(),
        }
    }

    /// A direction of travel for a photon of element `e`: from two
    /// uniforms for the sun and sky, by rejection for a lamp's beam.
    pub fn sample_emission(&self, e: usize, rng: &mut Rng) -> DVec3 {
        match self {
            Light::Sun(s) => s.sample_emission(rng.next_2d()),
            Light::Moon(m) => m.disk.sample_emission(rng.next_2d()),
            Light::Sky(s) => s.sample_emission(e, rng.next_2d()),
            Light::Lamp(l) => l.sample_emission(rng),
        }
    }

    /// Whether its flux is per unit area of the water (sun, sky) rather
    /// than a power (a lamp).
    pub fn is_area_light(&self) -> bool {
        !matches!(self, Light::Lamp(_))
    }

    /// Adds `weight ×` the radiance seen looking along `dir` (toward the
    /// light, dir.z > 0) to `out`; a lamp is seen where a ray meets it
    /// ([`lamp::Lamp::hit`]), not by direction alone.
    pub fn add_radiance(&self, dir: DVec3, weight: f64, out: &mut [f64]) {
        match self {
            Light::Sun(s) => s.add_radiance(dir, weight, out),
            Light::Moon(m) => m.disk.add_radiance(dir, weight, out),
            Light::Sky(s) => s.add_radiance(dir, weight, out),
            Light::Lamp(_) => {}
        }
    }

    /// Per band: horizontal irradiance just above the surface, W m⁻² nm⁻¹
    /// (sun, sky), or spectral power, W nm⁻¹ (a lamp).
    pub fn power(&self) -> Vec<f64> {
        match self {
            Light::Sun(s) => s.horizontal_irradiance(),
            Light::Moon(m) => m.disk.horizontal_irradiance(),
            Light::Sky(s) => s.horizontal_irradiance(),
            Light::Lamp(l) => l.power.clone(),
        }
    }
}

/// A photon leaving a light.
#[derive(Clone, Copy, Debug)]
pub struct Emitted {
    /// Direction of travel.
    pub dir: DVec3,
    pub band: usize,
    /// Straight from the disk that next-event estimation follows
    /// ([`Lights::disk`]: the sun, or the moon at night), whose single
    /// scattering may come by next-event estimation instead.
    pub from_sun: bool,
    /// Where it starts, world frame, for a lamp's photon; None for the sun
    /// and sky (they start on the surface, uniform over the area).
    pub at: Option<DVec3>,
    /// The lamp's radius (its photons leave from its surface), m; 0 for
    /// the sun and sky.
    pub radius: f64,
}

/// The lights of a scene.
pub struct Lights {
    /// In emission order: the sun, the moon, the sky, then the lamps.
    pub lights: Vec<Light>,
    /// Index of the disk that next-event estimation follows.
    disk: Option<usize>,
    /// Per emitting element with flux: (light index, element index).
    elements: Vec<(usize, usize)>,
    /// Band pickers per element (alias tables over band flux × width).
    band_pick: Vec<AliasTable>,
    /// Per element, its flux summed over bands × widths: W m⁻² for the sun
    /// and sky, W for a lamp.
    weights: Vec<f64>,
    /// The element picker of a scene without lamps (whatever the area).
    elem_pick: Option<AliasTable>,
    /// Total horizontal flux density of the sun and sky, W m⁻², summed over bands.
    total_flux: f64,
    /// Total power of the lamps, W, summed over bands.
    lamp_power: f64,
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
        if let Some(m) = moon::Moon::new(scene) {
            lights.push(Light::Moon(m));
        }
        // The sun when it is up, else the moon (the first disk).
        let disk = lights
            .iter()
            .position(|l| matches!(l, Light::Sun(_) | Light::Moon(_)));
        if let Some(s) = sky::Sky::new(scene) {
            lights.push(Light::Sky(s));
        }
        lights.extend(scene.lamps().map(|l| Light::Lamp(lamp::Lamp::new(l))));
        let mut ed_above = vec![0.0; nb];
        let (mut elements, mut band_pick, mut weights) = (Vec::new(), Vec::new(), Vec::new());
        for (li, light) in lights.iter().enumerate() {
            for e in 0..light.elements() {
                let f = light.element_flux(e);
                if light.is_area_light() {
                    for b in 0..nb {
                        ed_above[b] += f[b];
                    }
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
        let is_lamp = |&(li, _): &(usize, usize)| !lights[li].is_area_light();
        let area_flux = elements
            .iter()
            .zip(&weights)
            .filter(|(e, _)| !is_lamp(e))
            .map(|(_, w)| w)
            .sum();
        let lamp_power = elements
            .iter()
            .zip(&weights)
            .filter(|(e, _)| is_lamp(e))
            .map(|(_, w)| w)
            .sum();
        Lights {
            elem_pick: AliasTable::new(&weights).ok(),
            lights,
            disk,
            elements,
            band_pick,
            weights,
            total_flux: area_flux,
            lamp_power,
            widths_nm: widths.clone(),
            ed_above,
        }
    }

    /// True when nothing emits.
    pub fn is_dark(&self) -> bool {
        self.elem_pick.is_none()
    }

    /// Whether the scene has lamps.
    pub fn has_lamps(&self) -> bool {
        self.lamps().next().is_some()
    }

    /// The photon generator over a propagation area of side `side_m`: the
    /// sun and sky send E·side² watts through it, the lamps their power.
    pub fn emitter(&self, side_m: f64) -> Emitter<'_> {
        let pick = if self.lamp_power > 0.0 {
            let area = side_m * side_m;
            let w: Vec<f64> = self
                .elements
                .iter()
                .zip(&self.weights)
                .map(|(&(li, _), w)| {
                    if self.lights[li].is_area_light() {
                        w * area
                    } else {
                        *w
                    }
                })
                .collect();
            AliasTable::new(&w).ok()
        } else {
            self.elem_pick.clone()
        };
        Emitter {
            lights: self,
            pick,
            side_m,
        }
    }

    /// Spectral irradiance of a unit tally weight per photon shot per unit
    /// area in `band`, over an area of side `side_m`, W m⁻² nm⁻¹: multiply
    /// by Σ weight / shots.
    pub fn per_nm(&self, band: usize, side_m: f64) -> f64 {
        if self.lamp_power > 0.0 {
            (self.total_flux + self.lamp_power / (side_m * side_m)) / self.widths_nm[band]
        } else {
            self.total_flux / self.widths_nm[band]
        }
    }

    /// Everything the lights send over an area of side `side_m`, W.
    fn total_power(&self, side_m: f64) -> f64 {
        self.total_flux * side_m * side_m + self.lamp_power
    }

    /// Per band, the light reaching the water per unit area over an area of
    /// side `side_m`, W m⁻² nm⁻¹: Ed(0⁺) of the sun and sky plus the lamps'
    /// power spread over the area. The scale against which a tally is
    /// faint; without lamps exactly [`Lights::ed_above`].
    pub fn reference_irradiance(&self, side_m: f64) -> Vec<f64> {
        let mut e = self.ed_above.clone();
        for l in self.lamps() {
            for (e, p) in e.iter_mut().zip(&l.power) {
                *e += p / (side_m * side_m);
            }
        }
        e
    }

    /// The lamps.
    pub fn lamps(&self) -> impl Iterator<Item = &lamp::Lamp> {
        self.lights.iter().filter_map(|l| match l {
            Light::Lamp(l) => Some(l),
            _ => None,
        })
    }

    /// Downwelling irradiance just above the surface at (x, y), per band,
    /// W m⁻² nm⁻¹: the sun and sky's exact Ed(0⁺) plus the direct light of
    /// every lamp above the water (unshaded).
    pub fn ed_above_at(&self, at: [f64; 2]) -> Vec<f64> {
        let mut e = self.ed_above.clone();
        for l in self.lamps().filter(|l| !l.in_water()) {
            let d = DVec3::new(at[0], at[1], 0.0) - l.position;
            let r = d.length();
            if r <= l.radius || d.z >= 0.0 {
                continue;
            }
            let g = l.relative(d / r) * (-d.z / r) / (r * r);
            for (e, i) in e.iter_mut().zip(&l.intensity) {
                *e += i * g;
            }
        }
        e
    }

    /// Horizontal downwelling irradiance just above the surface per band,
    /// W m⁻² nm⁻¹ (the exact Ed(0⁺)).
    pub fn ed_above(&self) -> &[f64] {
        &self.ed_above
    }

    /// The disk that next-event estimation follows: the sun when it is up,
    /// else the moon. Its direct light at a point, its single scattering
    /// and its glint come by next-event estimation; every other light's by
    /// photons and by the paths that meet it.
    pub fn disk(&self) -> Option<&sun::Sun> {
        match &self.lights[self.disk?] {
            Light::Sun(s) => Some(s),
            Light::Moon(m) => Some(&m.disk),
            _ => None,
        }
    }

    /// Number of emitting elements with flux: (the disks, sun and moon;
    /// every other: sky quads and lamps), for the plan's tests.
    pub fn element_counts(&self) -> (usize, usize) {
        let disks = self
            .elements
            .iter()
            .filter(|(li, _)| matches!(self.lights[*li], Light::Sun(_) | Light::Moon(_)))
            .count();
        (disks, self.elements.len() - disks)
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

    /// As [`Lights::add_radiance`] without the disk of [`Lights::disk`],
    /// for views whose disk comes by next-event estimation (glint on rough
    /// water, a collision's single scattering).
    pub fn add_diffuse_radiance(&self, dir: DVec3, weight: f64, out: &mut [f64]) {
        if dir.z <= 0.0 {
            return;
        }
        for (i, l) in self.lights.iter().enumerate() {
            if Some(i) != self.disk {
                l.add_radiance(dir, weight, out);
            }
        }
    }
}

/// The photon generator of one pass, over its propagation area.
pub struct Emitter<'a> {
    lights: &'a Lights,
    pick: Option<AliasTable>,
    side_m: f64,
}

impl Emitter<'_> {
    /// Samples a photon's direction, band and origin light. Uniforms in
    /// this order: element, band, direction (two for the sun and sky).
    pub fn emit(&self, rng: &mut Rng) -> Option<Emitted> {
        let l = self.lights;
        let (k, _) = self.pick.as_ref()?.sample(rng.next_f64());
        let (band, _) = l.band_pick[k].sample(rng.next_f64());
        let (li, e) = l.elements[k];
        let light = &l.lights[li];
        let dir = light.sample_emission(e, rng);
        Some(Emitted {
            dir: dir.normalize(),
            band,
            from_sun: l.disk == Some(li),
            at: match light {
                Light::Lamp(lamp) => Some(lamp.position),
                _ => None,
            },
            radius: match light {
                Light::Lamp(lamp) => lamp.radius,
                _ => 0.0,
            },
        })
    }

    /// Power carried by each of `shots` photons, W (summed over bands).
    pub fn photon_power(&self, shots: u64) -> f64 {
        if self.lights.lamp_power > 0.0 {
            self.lights.total_power(self.side_m) / shots as f64
        } else {
            (self.lights.total_flux / shots as f64) * self.side_m * self.side_m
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
        let emitter = lights.emitter(10.0);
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
            let e = emitter.emit(&mut Rng::new(3, i)).unwrap();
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
            (emitter.photon_power(n) * n as f64 - total * side * side).abs()
                < 1e-9 * total * side * side
        );
    }

    /// With a lamp, photons are shared by what each light sends over the
    /// area: the sun E·L², the lamp its power P, so the lamp's share is
    /// P/(E·L² + P) and changes with the side L; a photon carries
    /// (E·L² + P)/N. Per band the tallies' scale is that over L².
    #[test]
    fn lamps_share_photons_by_power_over_the_area() {
        let s = scene(
            "import std.water\nbands [500 nm]\n\
             sun { zenith = 0 deg irradiance = 1 W/m^2/nm }\n\
             medium m { base = water.slab(a = 0.1 /m, b = 0.5 /m) }\n\
             lamp l { position = (0 m, 0 m, -2 m) power = 50 W/nm }\n\
             sensor p = radiometer { depths = [1 m] }\n",
        );
        let lights = Lights::new(&s);
        let width = s.bands.width_nm[0];
        for side in [5.0, 20.0] {
            let (sun, lamp) = (side * side * width, 50.0 * width);
            let share = lamp / (sun + lamp);
            let emitter = lights.emitter(side);
            let n = 100_000;
            let from_lamp = (0..n)
                .filter(|&i| emitter.emit(&mut Rng::new(9, i)).unwrap().at.is_some())
                .count() as f64
                / n as f64;
            let sigma = (share * (1.0 - share) / n as f64).sqrt();
            assert!(
                (from_lamp - share).abs() < 4.0 * sigma,
                "{side} m: {from_lamp} vs {share}"
            );
            let total = emitter.photon_power(n) * n as f64;
            assert!((total - (sun + lamp)).abs() < 1e-9 * total);
            let per_nm = lights.per_nm(0, side);
            assert!((per_nm - (sun + lamp) / (side * side) / width).abs() < 1e-12 * per_nm);
        }
        // Ed(0⁺) is the sun's alone: the lamp is under the water.
        assert_eq!(lights.ed_above_at([0.0, 0.0]), lights.ed_above().to_vec());
    }

    #[test]
    fn sun_direction_points_down_and_away_from_the_sun() {
        let d = travel_direction(30.0, 180.0);
        // Sun in the south (azimuth 180°): light travels north (+y) and down.
        assert!(d.z < 0.0 && d.y > 0.0 && d.x.abs() < 1e-12);
        assert!((d.z + 30f64.to_radians().cos()).abs() < 1e-12);
    }
}
