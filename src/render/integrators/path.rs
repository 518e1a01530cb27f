//! The reference integrator: brute-force backward Monte Carlo path tracing
//! over the same scene graph (`integrator = path`).
//!
//! It shares nothing with the photon map but the scene's optics (the column,
//! the surface model, the sky), so it can measure the photon map's error. It
//! is unbiased: free paths are sampled exactly through the slabs, absorption
//! and bottom absorption are Russian roulette on the single-scattering albedo
//! and the reflectance (analog, weights stay 1), the phase function is the
//! scene's own (not the smoothed table the march uses), and every band is
//! traced on its own path.
//!
//! The sun is a near-delta source, so a path that only hit it by chance would
//! converge very slowly. The sun's refracted beam below the surface is known
//! (exactly when flat; through a sampled facet under waves) and every collision and bottom vertex adds it by next-event
//! estimation (the disk refracted, Fresnel transmitted, attenuated along the
//! refracted beam, and the phase function averaged over the disk); paths that escape then
//! see the sky without the sun. A path that has only met specular events
//! since the sensor (a camera looking through Snell's window) still sees the
//! sun's disk, which next-event estimation cannot reach. Under waves each
//! vertex draws the facet its beam crossed ([`SunBeam::sample`]), the same
//! estimate the march uses, checked against pass 1's photons.

use crate::optics::phase::scatter_direction;
use crate::render::integrators::march::{InWaterRadiance, RayResult};
use crate::render::lights::Lights;
use crate::render::lights::lamp::Lamp;
use crate::render::lights::next_event::{Direct, direct_lights};
use crate::render::lights::sun::SunBeam;
use crate::render::medium::{Column, Slab};
use crate::render::rng::Rng;
use crate::render::sampling::hemisphere::sample_cosine_hemisphere;
use crate::scene::ir;
use glam::DVec3;
use std::f64::consts::PI;

/// A path that has interacted this many times is ended (its remaining
/// contribution is below any tolerance the tests use: each scattering
/// survives with probability ω < 1 unless ω = 1 exactly).
pub const MAX_EVENTS: u32 = 100_000;

/// The reference path tracer of one scene.
pub struct PathTracer<'a> {
    pub column: &'a Column,
    lights: Lights,
    /// Next-event estimation of the sun (sun up).
    sun: Option<SunBeam>,
    /// The lamps next-event estimation reaches in the water (in it, or in
    /// the air over a surface that is not a resolved wave field:
    /// [`Lamp::reaches_water`]), added at every vertex; the spheres of
    /// those in the water end a path that meets them.
    lamps: Vec<Lamp>,
    /// The lamps in the air, whose light on objects there comes by
    /// next-event estimation whatever the surface.
    air_lamps: Vec<Lamp>,
}

/// Where a free flight ended.
enum Flight {
    /// A collision in slab `slab` at the given position.
    Collision(DVec3, usize),
    /// On the floor or an object, with its normal facing the water.
    Bottom(DVec3, DVec3, crate::render::geometry::SolidId),
    /// Reached the surface from below at this position.
    Surface(DVec3),
    /// Met a lamp's sphere (it absorbs): the lamp.
    Lamp(usize),
    /// Left through an unbounded column, or flew horizontally forever.
    Lost,
}

impl<'a> PathTracer<'a> {
    /// Prepares the tracer for a scene whose column has been built.
    pub fn new(scene: &'a ir::Scene, column: &'a Column) -> PathTracer<'a> {
        let lights = Lights::new(scene);
        let sun = lights.disk().and_then(|s| SunBeam::new(s, column));
        let lamps = lights
            .lamps()
            .filter(|l| l.reaches_water(column))
            .cloned()
            .collect();
        let air_lamps = lights.lamps().filter(|l| !l.in_water()).cloned().collect();
        PathTracer {
            column,
            lights,
            sun,
            lamps,
            air_lamps,
        }
    }

    /// True when the sun is added by next-event estimation (otherwise paths
    /// must find it by chance, and convergence is slow).
    pub fn sun_by_next_event(&self) -> bool {
        self.sun.is_some()
    }

    /// One path's estimate of the radiance arriving at `pos` (in water) from
    /// direction `dir` (light travelling along −dir), in `band`.
    pub fn path(&self, mut pos: DVec3, mut dir: DVec3, band: usize, rng: &mut Rng) -> f64 {
        let col = self.column;
        let n = col.n[band];
        let mut l = 0.0;
        // Path throughput: the surface's facet weights (mean 1; exactly 1 when flat).
        let mut w = 1.0;
        // Only specular events since the sensor: the sun's disk is still visible.
        let mut specular = true;
        for _ in 0..MAX_EVENTS {
            match self.fly(pos, dir, band, rng) {
                Flight::Lost => break,
                Flight::Lamp(k) => {
                    // Seen straight or through specular bounces only: every
                    // scattered path has the lamp by next-event estimation.
                    if specular {
                        let mut v = vec![0.0; self.column.n.len()];
                        self.lamps[k].add_radiance(dir, 1.0, &mut v);
                        l += w * v[band];
                    }
                    break;
                }
                Flight::Collision(p, i) => {
                    pos = p;
                    let Slab {
                        albedo, phase: mix, ..
                    } = &col.slabs[i];
                    let albedo = albedo[band];
                    for d in self.direct_at(pos, band, rng) {
                        let beta = SunBeam::phase(mix, band, d.travel.dot(-dir), d.sigma);
                        l += w * albedo * d.irradiance * beta;
                    }
                    if rng.next_f64() >= albedo {
                        break;
                    }
                    let cos = mix.sample_cos(band, rng.next_f64(), rng.next_f64());
                    dir = scatter_direction(dir, cos, 2.0 * PI * rng.next_f64()).normalize();
                    specular = false;
                }
                Flight::Bottom(p, normal, solid) => {
                    pos = p + normal * 1e-7;
                    let bottom = col.bottom.as_ref().map_or(&[][..], |b| &b.1[..]);
                    let rho = col.solids.reflectance(solid, bottom, band);
                    for d in self.direct_at(pos, band, rng) {
                        // The light's irradiance on the (possibly sloping) floor.
                        l += w * rho / PI * d.irradiance * (-d.travel.dot(normal)).max(0.0);
                    }
                    if rng.next_f64() >= rho {
                        break;
                    }
                    dir = sample_cosine_hemisphere(normal, rng.next_2d());
                    specular = false;
                }
                Flight::Surface(p) => {
                    let c = col.surface.cross(p.x, p.y, dir, n, rng.next_2d());
                    if c.weight <= 0.0 {
                        break;
                    }
                    w *= c.weight;
                    if rng.next_f64() < c.reflectance {
                        let Some(r) = c.reflected else { break };
                        dir = r;
                        pos = DVec3::new(p.x, p.y, -1e-9);
                        // A specular bounce: `specular` keeps its value.
                    } else {
                        let Some(out) = c.transmitted else { break };
                        let with_sun = specular || self.sun.is_none();
                        l += w * n * n * self.sky_radiance(out, band, with_sun);
                        break;
                    }
                }
            }
        }
        l
    }

    /// Sky radiance looking along `dir` (upward), with or without the sun's disk.
    fn sky_radiance(&self, dir: DVec3, band: usize, with_sun: bool) -> f64 {
        let nb = self.column.n.len();
        let mut v = vec![0.0; nb];
        if with_sun {
            self.lights.add_radiance(dir, 1.0, &mut v);
        } else {
            self.lights.add_diffuse_radiance(dir, 1.0, &mut v);
        }
        v[band]
    }

    /// The direct light at `pos` in `band` of every light next-event
    /// estimation follows (the sun's refracted beam, the lamps), in that
    /// order.
    fn direct_at(&self, pos: DVec3, band: usize, rng: &mut Rng) -> Vec<Direct> {
        direct_lights(self.sun.as_ref(), &self.lamps)
            .filter_map(|l| l.direct_in_band(self.column, pos, band, rng))
            .collect()
    }

    /// The first lamp sphere a flight from `pos` along `dir` meets within
    /// `reach`: (distance, lamp).
    fn lamp_hit(&self, pos: DVec3, dir: DVec3, reach: f64) -> Option<(f64, usize)> {
        self.lamps
            .iter()
            .enumerate()
            .filter(|(_, l)| l.in_water())
            .filter_map(|(k, l)| l.hit(pos, dir, reach).map(|t| (t, k)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }

    /// Samples a free flight from `pos` along `dir` through the slabs.
    fn fly(&self, pos: DVec3, dir: DVec3, band: usize, rng: &mut Rng) -> Flight {
        let flight = self.fly_water(pos, dir, band, rng);
        if self.lamps.is_empty() {
            return flight;
        }
        let end = match &flight {
            Flight::Collision(p, _) | Flight::Bottom(p, ..) | Flight::Surface(p) => {
                (*p - pos).length()
            }
            Flight::Lamp(_) | Flight::Lost => f64::INFINITY,
        };
        match self.lamp_hit(pos, dir, end) {
            Some((_, k)) => Flight::Lamp(k),
            None => flight,
        }
    }

    /// [`PathTracer::fly`] through the water alone.
    fn fly_water(&self, mut pos: DVec3, dir: DVec3, band: usize, rng: &mut Rng) -> Flight {
        let col = self.column;
        let mu = -dir.z; // positive downward
        let mut depth = -pos.z;
        let mut tau = -(1.0 - rng.next_f64()).ln();
        let mut i = col.slab_index(depth, mu > 0.0);
        loop {
            let Slab {
                top,
                bottom: bot,
                c,
                ..
            } = &col.slabs[i];
            let c = c[band];
            let going_down = mu > 0.0;
            let bound = if going_down { *bot } else { *top };
            let dist = if mu.abs() < 1e-12 {
                f64::INFINITY
            } else {
                (bound - depth) / mu
            };
            if !col.solids.is_empty() {
                let leg = if c > 0.0 && tau < c * dist {
                    tau / c
                } else {
                    dist
                };
                if let Some(h) = col.solids.hit(pos, dir, leg) {
                    return Flight::Bottom(pos + dir * h.t, h.normal, h.solid);
                }
            }
            if c > 0.0 && tau < c * dist {
                return Flight::Collision(pos + dir * (tau / c), i);
            }
            if !dist.is_finite() {
                return Flight::Lost;
            }
            tau -= c * dist;
            pos += dir * dist;
            depth = bound;
            if going_down {
                let at_bottom = col.bottom.as_ref().is_some_and(|b| bound >= b.0);
                if at_bottom {
                    pos.z = -bound;
                    let n = col
                        .solids
                        .floor
                        .as_ref()
                        .map_or(DVec3::Z, |f| f.normal_at(pos.x, pos.y));
                    return Flight::Bottom(pos, n, crate::render::geometry::SolidId::Bottom);
                }
                if i + 1 >= col.slabs.len() {
                    return Flight::Lost;
                }
                i += 1;
            } else {
                if i == 0 || bound <= 0.0 {
                    pos.z = 0.0;
                    return Flight::Surface(pos);
                }
                i -= 1;
            }
        }
    }
}

impl InWaterRadiance for PathTracer<'_> {
    fn column(&self) -> &Column {
        self.column
    }

    /// An object above the water: Lambertian, ρ/π times the direct light
    /// on it of the sun's beam and of every lamp in the air (next-event
    /// estimation through [`NextEvent`], shaded by objects, as the camera
    /// march adds it) plus one cosine-sampled incoming direction per band:
    /// the sky without the sun's disk, or the water (reflected sky, or a
    /// path traced into it through the surface). Light arriving from
    /// another object is left out (an underestimate where objects face
    /// each other closely).
    fn solid_radiance(
        &self,
        p: DVec3,
        hit: &crate::render::geometry::Hit,
        rng: &mut Rng,
        out: &mut [f64],
    ) -> bool {
        let col = self.column;
        let solids = &col.solids;
        let bottom = col.bottom.as_ref().map_or(&[][..], |b| &b.1[..]);
        let from = p + hit.normal * 1e-6;
        let mut direct = vec![0.0; out.len()];
        for light in direct_lights(self.sun.as_ref(), &self.air_lamps) {
            light.add_irradiance_on(col, p, hit.normal, rng, &mut direct);
        }
        for (b, o) in out.iter_mut().enumerate() {
            let rho = solids.reflectance(hit.solid, bottom, b);
            let d = sample_cosine_hemisphere(hit.normal, rng.next_2d());
            let to_water = if d.z < 0.0 {
                from.z.max(0.0) / -d.z
            } else {
                1e6
            };
            let incoming = if solids.object_hit(from, d, to_water).is_some() {
                0.0
            } else if d.z >= 0.0 {
                self.sky_radiance(d, b, false)
            } else {
                let q = from + d * to_water;
                let n = col.n[b];
                let c = col.surface.cross(q.x, q.y, d, n, rng.next_2d());
                let mut l = 0.0;
                if let Some(r) = c.reflected {
                    l += c.reflectance * self.sky_radiance(r, b, false);
                }
                if let Some(t) = c.transmitted {
                    let under = DVec3::new(q.x, q.y, -1e-9);
                    l += (1.0 - c.reflectance) * self.path(under, t, b, rng) / (n * n);
                }
                c.weight * l
            };
            *o = rho * (direct[b] / std::f64::consts::PI + incoming);
        }
        true
    }

    /// One path per band; everything the path meets (the surface included)
    /// is in the estimate, so the caller adds nothing at the surface.
    fn march(&self, origin: DVec3, dir: DVec3, rng: &mut Rng) -> RayResult {
        let nb = self.column.n.len();
        let radiance = (0..nb).map(|b| self.path(origin, dir, b, rng)).collect();
        RayResult {
            radiance,
            transmittance: vec![0.0; nb],
            at_surface: None,
            disk_by_next_event: false,
        }
    }
}

/// Mean and standard error of `samples` independent path estimates of the
/// radiance at `pos` from `dir`, per band.
pub fn radiance_with_error(
    tracer: &PathTracer,
    pos: DVec3,
    dir: DVec3,
    samples: u64,
    seed: u64,
    stream: u64,
) -> (Vec<f64>, Vec<f64>) {
    mean_of_paths(
        tracer,
        samples,
        seed ^ stream.rotate_left(32),
        |_| (dir, 1.0),
        pos,
    )
}

/// Upwelling plane irradiance Eu at `pos` from the reference tracer: π times
/// the mean radiance over cosine-distributed downward view directions, per
/// band, with its standard error. Independent of the pass-1 plane-crossing
/// tally, which makes the two a check on each other.
pub fn upwelling_irradiance(
    tracer: &PathTracer,
    pos: DVec3,
    samples: u64,
    seed: u64,
) -> (Vec<f64>, Vec<f64>) {
    mean_of_paths(
        tracer,
        samples,
        seed ^ 0xE0_0000_0000,
        |rng| (sample_cosine_hemisphere(-DVec3::Z, rng.next_2d()), PI),
        pos,
    )
}

/// Upwelling scalar irradiance Eou at `pos` from the reference tracer: 2π
/// times the mean radiance over view directions uniform on the lower
/// hemisphere, per band, with its standard error (independent of pass 1's
/// 1/|cos θ|-weighted crossing tally).
pub fn upwelling_scalar_irradiance(
    tracer: &PathTracer,
    pos: DVec3,
    samples: u64,
    seed: u64,
) -> (Vec<f64>, Vec<f64>) {
    mean_of_paths(
        tracer,
        samples,
        seed ^ 0xE0_0000_0001,
        |rng| {
            let [u, v] = rng.next_2d();
            let cos = u; // uniform in cos θ: uniform in solid angle
            let sin = (1.0 - cos * cos).max(0.0).sqrt();
            let phi = 2.0 * PI * v;
            (DVec3::new(sin * phi.cos(), sin * phi.sin(), -cos), 2.0 * PI)
        },
        pos,
    )
}

/// Mean and standard error per band of `samples` path estimates from `pos`,
/// sample k drawing from stream (seed, k): `view` picks its direction and a
/// factor. Fixed chunks summed in order, so bit-identical at any thread count.
fn mean_of_paths(
    tracer: &PathTracer,
    samples: u64,
    seed: u64,
    view: impl Fn(&mut Rng) -> (DVec3, f64) + Sync,
    pos: DVec3,
) -> (Vec<f64>, Vec<f64>) {
    use rayon::prelude::*;
    let nb = tracer.column.n.len();
    const CH: u64 = 256;
    let parts: Vec<(Vec<f64>, Vec<f64>)> = (0..samples.div_ceil(CH))
        .into_par_iter()
        .map(|c| {
            let mut s = vec![0.0; nb];
            let mut s2 = vec![0.0; nb];
            for k in c * CH..((c + 1) * CH).min(samples) {
                let mut rng = Rng::new(seed, k);
                let (dir, factor) = view(&mut rng);
                for b in 0..nb {
                    let v = factor * tracer.path(pos, dir, b, &mut rng);
                    s[b] += v;
                    s2[b] += v * v;
                }
            }
            (s, s2)
        })
        .collect();
    let mut s = vec![0.0; nb];
    let mut s2 = vec![0.0; nb];
    for (a, a2) in parts {
        for b in 0..nb {
            s[b] += a[b];
            s2[b] += a2[b];
        }
    }
    (0..nb)
        .map(|b| crate::render::sensors::radiometer::mean_err(s[b], s2[b], samples as f64))
        .unzip()
}
