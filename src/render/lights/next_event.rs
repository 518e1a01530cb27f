//! Next-event estimation: a light's direct light at a point, one interface
//! for the sun's beam and the lamps.
//!
//! Why one interface: the camera march (single scattering, light on the
//! floor and objects) and the reference path tracer (every collision and
//! floor hit) add the direct light of every light that next-event
//! estimation follows. Written per light kind they drift apart — a lamp
//! shaded in one integrator and not the other would bias the photon map's
//! comparison with the reference. Each such light answers one question
//! here ([`NextEvent::direct_at`]); [`direct_lights`] lists them in the
//! order every integrator adds them (the sun, then the lamps), so the sums
//! and the random numbers drawn keep one order.

use super::lamp::Lamp;
use super::sun::SunBeam;
use crate::render::medium::Column;
use crate::render::rng::Rng;
use glam::DVec3;

/// A light's direct light in one band at a point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Direct {
    /// Direction of travel of the light there.
    pub travel: DVec3,
    /// Irradiance on a plane normal to `travel`, W m⁻² nm⁻¹ (0 where the
    /// band gets none).
    pub irradiance: f64,
    /// Angular radius of the source seen from the point, radians (for the
    /// phase function averaged over its disk).
    pub sigma: f64,
}

/// A light that next-event estimation follows.
pub trait NextEvent {
    /// Its direct light at `p`, per band, written to `out` (one entry per
    /// band); false (and `out` untouched) where none arrives: shaded, on
    /// the far side of the surface, inside the lamp. `rng` picks the facet
    /// the sun's beam crossed under waves.
    fn direct_at(&self, column: &Column, p: DVec3, rng: &mut Rng, out: &mut [Direct]) -> bool;

    /// [`NextEvent::direct_at`] in one band, for integrators that follow
    /// one band at a time (the reference tracer), drawing the same random
    /// numbers. By default all bands, of which one is kept (a lamp computes
    /// them together); the sun's beam finds one band alone.
    fn direct_in_band(
        &self,
        column: &Column,
        p: DVec3,
        band: usize,
        rng: &mut Rng,
    ) -> Option<Direct> {
        let mut d = vec![Direct::default(); column.n.len()];
        if self.direct_at(column, p, rng, &mut d) {
            d.get(band).copied()
        } else {
            None
        }
    }

    /// Adds its direct irradiance on a face at `p` with outward `normal`
    /// (W m⁻² nm⁻¹ per band) to `out`.
    fn add_irradiance_on(
        &self,
        column: &Column,
        p: DVec3,
        normal: DVec3,
        rng: &mut Rng,
        out: &mut [f64],
    ) {
        let mut d = vec![Direct::default(); out.len()];
        let from = p + normal * 1e-6;
        if self.direct_at(column, from, rng, &mut d) {
            for (o, d) in out.iter_mut().zip(&d) {
                *o += d.irradiance * (-d.travel.dot(normal)).max(0.0);
            }
        }
    }
}

impl NextEvent for SunBeam {
    /// Above the water the disk's beam unless an object shades it; in the
    /// water the refracted beam of [`SunBeam::sample`], shaded by the
    /// floor and objects.
    fn direct_at(&self, column: &Column, p: DVec3, rng: &mut Rng, out: &mut [Direct]) -> bool {
        if p.z > 0.0 {
            let to = -self.travel;
            if column.solids.object_hit(p, to, 1e6).is_some() {
                return false;
            }
            for (o, e) in out.iter_mut().zip(self.irradiance()) {
                *o = Direct {
                    travel: self.travel,
                    irradiance: *e,
                    sigma: self.half_angle,
                };
            }
            return true;
        }
        let Some(beam) = self.sample(column, p, rng) else {
            return false;
        };
        for (b, o) in out.iter_mut().enumerate() {
            *o = beam.band(column, b).map_or(Direct::default(), direct);
        }
        true
    }

    fn direct_in_band(
        &self,
        column: &Column,
        p: DVec3,
        band: usize,
        rng: &mut Rng,
    ) -> Option<Direct> {
        self.sample(column, p, rng)?.band(column, band).map(direct)
    }
}

fn direct((travel, irradiance, sigma): (DVec3, f64, f64)) -> Direct {
    Direct {
        travel,
        irradiance,
        sigma,
    }
}

impl NextEvent for Lamp {
    /// See [`Lamp::light_at`]: straight from the sphere (attenuated in the
    /// water), or from a lamp in the air into the water along the refracted
    /// path (under waves through a facet drawn from `rng`).
    fn direct_at(&self, column: &Column, p: DVec3, rng: &mut Rng, out: &mut [Direct]) -> bool {
        let mut e = vec![0.0; out.len()];
        let Some((travel, sigma)) = self.light_at(column, p, rng, &mut e) else {
            return false;
        };
        for (o, e) in out.iter_mut().zip(e) {
            *o = direct((travel, e, sigma));
        }
        true
    }
}

/// The lights next-event estimation follows, in the order every integrator
/// adds them: the sun's beam (if any), then the lamps.
pub fn direct_lights<'a>(
    sun: Option<&'a SunBeam>,
    lamps: &'a [Lamp],
) -> impl Iterator<Item = &'a dyn NextEvent> {
    sun.map(|s| s as &dyn NextEvent)
        .into_iter()
        .chain(lamps.iter().map(|l| l as &dyn NextEvent))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::lights::Lights;
    use crate::scene::compile_for_test as scene;

    /// The sun's beam and a lamp through the one interface: a lamp in a
    /// pure absorber gives I e^{−a(r−R)}/r² toward the point (written out
    /// here); the sun's beam above the water is its irradiance along its
    /// travel, and in the water each band's value agrees with the
    /// one-band query that the reference tracer makes with the same draws.
    #[test]
    fn the_sun_and_a_lamp_answer_the_same_question() {
        let s = scene(
            "import std.water\nbands [450 nm, 550 nm]\n\
             sun { zenith = 30 deg irradiance = 1.5 W/m^2/nm }\n\
             medium m { base = water.slab(a = 0.2 /m, b = 0 /m) }\n\
             lamp l { position = (0 m, 0 m, -2 m) intensity = 0.5 W/sr/nm radius = 0.1 m }\n\
             sensor p = radiometer { depths = [1 m] }\n",
        );
        let column = Column::new(&s).unwrap();
        let lights = Lights::new(&s);
        let beam = SunBeam::new(lights.disk().unwrap(), &column).unwrap();
        let lamps: Vec<Lamp> = lights.lamps().cloned().collect();
        assert_eq!(direct_lights(Some(&beam), &lamps).count(), 2);
        let mut rng = Rng::new(1, 1);
        let mut d = vec![Direct::default(); 2];
        // The lamp, 3 m to the side and 1 m below itself.
        let p = DVec3::new(3.0, 0.0, -3.0);
        assert!(lamps[0].direct_at(&column, p, &mut rng, &mut d));
        let r = 10f64.sqrt();
        let want = 0.5 * (-0.2 * (r - 0.1)).exp() / (r * r);
        for x in &d {
            assert!(
                (x.irradiance - want).abs() < 1e-12 * want,
                "{} vs {want}",
                x.irradiance
            );
            assert!((x.travel - DVec3::new(3.0, 0.0, -1.0) / r).length() < 1e-12);
        }
        // The sun above the water.
        assert!(beam.direct_at(&column, DVec3::new(0.0, 0.0, 1.0), &mut rng, &mut d));
        assert!(
            d.iter()
                .all(|x| (x.irradiance - 1.5).abs() < 1e-12 && x.travel == beam.travel),
            "{d:?}"
        );
        // And in it: all bands at once against one band at a time.
        let q = DVec3::new(0.5, -0.5, -4.0);
        assert!(beam.direct_at(&column, q, &mut Rng::new(2, 7), &mut d));
        for (b, x) in d.iter().enumerate() {
            let one = beam
                .direct_in_band(&column, q, b, &mut Rng::new(2, 7))
                .unwrap();
            assert_eq!(*x, one, "band {b}");
            assert!(x.irradiance > 0.0 && x.irradiance < 1.5 && x.travel.z < 0.0);
        }
    }
}
