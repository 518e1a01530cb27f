//! Water-leaving radiance Lw by next-event estimation from pass 1.
//!
//! Why: ocean colour lives on the radiance leaving the water toward a
//! sensor above it. Counting the photons that happen to leave inside a small
//! cone around the view (the first build's estimate) wastes almost every
//! photon and blurs the view direction. Instead every collision and every
//! bottom (or object) arrival adds what it sends toward the sensor:
//!
//!   Lw(v) = Σ Φ · s(u) · e^{−τ/μ} · t(u→v) / (n² μ)  / (A Δλ)
//!
//! with `u` the in-water direction that refracts into the view `v`, `μ` its
//! cosine, `s(u)` the event's strength per steradian toward `u` (β̃(ψ) for a
//! scattering, ρ·cos/π for a Lambertian surface), `τ` the optical depth from
//! the event up to the surface, `t` the Fresnel transmittance and `n²` the
//! radiance law across the interface. `1/μ` turns intensity into radiance of
//! a horizontally averaged field (the area a slanted beam crosses). On a
//! flat surface the view's refracted direction is fixed per band; on a
//! rough one each photon samples a facet per view as a camera ray from the
//! sensor would (the facet weight keeps the estimate unbiased). β̃ is
//! capped inside the forward-truncation cone, which bounds the weight a
//! single event can carry; the capped-off
//! peak is followed as real scattering along a random path down from the
//! surface (`peak_path`): `u`, `μ` and `τ` are those of the path's leg at
//! the event's depth, and the estimate is exact; or, with
//! `follow_peak` off, dropped from the extinction (delta-M, the estimator
//! before: 1 % low on the validation slab). Each photon draws one path and,
//! on a rough surface, one facet per view, from a stream of its own, so
//! pass 1's photons are unchanged.

use crate::optics::phase::PhaseMixture;
use crate::render::integrators::march::Truncation;
use crate::render::medium::Column;
use crate::render::peak_path::{Path, PeakWalk, truncated_optical_depth};
use crate::render::rng::Rng;
use crate::render::tally::Window;
use glam::DVec3;

/// One sensor the water-leaving radiance is estimated for.
#[derive(Clone, Copy, Debug)]
pub struct View {
    /// Unit vector from the water toward the sensor (z > 0).
    pub dir: DVec3,
    /// In scenes that vary across the water, the radiometer's footprint:
    /// an event counts where its light leaves the surface inside it (× the
    /// window's gain), so Lw averages the footprint, not the whole area.
    pub window: Option<Window>,
}

/// Where an event is: area-relative position, the area's origin (world =
/// pos + origin), its depth below the mean surface and its band.
#[derive(Clone, Copy, Debug)]
pub struct Event {
    pos: DVec3,
    origin: DVec3,
    depth: f64,
    band: usize,
}

impl Event {
    /// An event at area-relative `pos`, `depth` m down, in `band`.
    pub fn new(pos: DVec3, origin: DVec3, depth: f64, band: usize) -> Event {
        Event {
            pos,
            origin,
            depth,
            band,
        }
    }
}

/// What an event sends out, per sr toward a direction.
#[derive(Clone, Copy)]
pub enum Emission<'a> {
    /// A scattering of weight `weight` of light travelling along `dir`, in
    /// slab `slab` with phase functions `mix`: β̃ (capped by the estimate's
    /// own truncation).
    Scatter {
        mix: &'a PhaseMixture,
        slab: usize,
        dir: DVec3,
        weight: f64,
    },
    /// A Lambertian surface of radiance `radiance` (ρ·weight/π) facing
    /// `normal`: radiance × cos about the normal.
    Lambertian { radiance: f64, normal: DVec3 },
}

impl Emission<'_> {
    /// The strength toward `u`, with β̃ capped as `trunc` (per slab) says.
    pub(crate) fn toward(&self, u: DVec3, band: usize, trunc: &[Truncation]) -> f64 {
        match *self {
            Emission::Scatter {
                mix,
                slab,
                dir,
                weight,
            } => {
                let cos = dir.dot(u);
                let b = mix.eval(band, cos);
                weight
                    * match trunc.get(slab) {
                        Some(t) if cos > t.cos_theta => {
                            b.min(t.cap.get(band).copied().unwrap_or(f64::INFINITY))
                        }
                        _ => b,
                    }
            }
            Emission::Lambertian { radiance, normal } => radiance * u.dot(normal).max(0.0),
        }
    }
}

/// The in-water direction of one view through the surface.
#[derive(Clone, Copy, Debug)]
struct Refracted {
    /// Direction of travel in the water toward the surface (z > 0).
    up: DVec3,
    /// Facet weight × Fresnel transmittance over n².
    transmit: f64,
}

/// The views water-leaving radiance is estimated for.
pub struct WaterLeaving {
    /// The sensors.
    views: Vec<View>,
    /// Flat surface: [view][band] refracted direction; empty when rough.
    flat: Vec<Vec<Option<Refracted>>>,
    /// The forward peak's paths.
    walk: PeakWalk,
    /// Follow the capped-off peak (exact) rather than drop it (delta-M).
    follow_peak: bool,
}

/// Seed of the stream a photon's peak paths and facets are drawn from (its
/// index is the stream).
const PATH_STREAM_SEED: u64 = 0x5045_414B_5041_5448;

/// The photon under way's paths, one per view, and their random stream.
pub struct Paths {
    rng: Rng,
    views: Vec<ViewPath>,
}

/// One view's surface crossing (drawn at the photon's first event) and path.
#[derive(Clone, Debug, Default)]
struct ViewPath {
    /// None until drawn; then the crossing, None where the view is not
    /// transmitted there.
    crossing: Option<Option<Refracted>>,
    path: Path,
}

impl Paths {
    /// Room for `views` paths.
    pub fn new(views: usize) -> Paths {
        Paths {
            rng: Rng::new(PATH_STREAM_SEED, 0),
            views: vec![ViewPath::default(); views],
        }
    }

    /// Forgets the paths for photon `index` of a run seeded `seed`.
    pub fn reset(&mut self, seed: u64, index: u64) {
        self.rng = Rng::new(seed ^ PATH_STREAM_SEED, index);
        self.views.iter_mut().for_each(|v| v.crossing = None);
    }
}

impl WaterLeaving {
    /// Prepares the views (each a unit vector toward the sensor, z > 0) for a
    /// column truncated as `trunc`; `follow_peak` as in the module's doc.
    pub fn new(
        column: &Column,
        views: &[View],
        trunc: &[Truncation],
        follow_peak: bool,
    ) -> WaterLeaving {
        let flat = if column.surface.is_flat() {
            views
                .iter()
                .map(|v| {
                    column
                        .n
                        .iter()
                        .map(|&n| refract_view(column, 0.0, 0.0, v.dir, n, [0.5, 0.5]))
                        .collect()
                })
                .collect()
        } else {
            Vec::new()
        };
        WaterLeaving {
            views: views.to_vec(),
            flat,
            walk: PeakWalk::new(column, trunc),
            follow_peak,
        }
    }

    /// Number of views.
    pub fn len(&self) -> usize {
        self.views.len()
    }

    /// True without views (nothing to estimate).
    pub fn is_empty(&self) -> bool {
        self.views.is_empty()
    }

    /// Adds each view's contribution of one event `at` to `out[view]`:
    /// `emit` what it sends toward an in-water direction; `paths` the
    /// photon's.
    pub fn add(
        &self,
        column: &Column,
        at: Event,
        emit: Emission,
        paths: &mut Paths,
        out: &mut [f64],
    ) {
        if self.views.is_empty() {
            return;
        }
        let trunc = self.walk.trunc();
        let tau = truncated_optical_depth(column, trunc, at.depth, at.band);
        let world = at.pos + at.origin;
        let Paths { rng, views } = paths;
        for (k, (v, vp)) in self.views.iter().zip(views.iter_mut()).enumerate() {
            let crossing = *vp.crossing.get_or_insert_with(|| {
                let r = match self.flat.get(k) {
                    Some(per_band) => per_band[at.band],
                    None => refract_view(
                        column,
                        world.x,
                        world.y,
                        v.dir,
                        column.n[at.band],
                        rng.next_2d(),
                    ),
                };
                if let Some(r) = r {
                    vp.path.start(r.up, self.follow_peak);
                }
                r
            });
            let Some(r) = crossing else { continue };
            let leg = vp
                .path
                .leg_at(column, &self.walk, at.depth, tau, at.band, rng);
            // Where this light leaves the surface, for a footprint.
            let gain = v.window.map_or(1.0, |w| {
                w.weight(at.pos.x + leg.to_exit.x, at.pos.y + leg.to_exit.y)
            });
            if gain == 0.0 {
                continue;
            }
            let s = emit.toward(leg.up, at.band, trunc);
            if s > 0.0 {
                out[k] += gain * s * (-leg.tau).exp() * r.transmit / leg.up.z;
            }
        }
    }
}

/// The in-water direction whose light leaves along `view` at (x, y), and its
/// gain: a ray from the sensor (travelling along −view) meets the surface
/// and is transmitted through the facet `u` samples; None where it is not
/// (hidden facet, or transmitted the wrong way).
fn refract_view(
    column: &Column,
    x: f64,
    y: f64,
    view: DVec3,
    n: f64,
    u: [f64; 2],
) -> Option<Refracted> {
    let c = column.surface.cross(x, y, -view, n, u);
    let t = c.transmitted?;
    let up = -t;
    if c.weight <= 0.0 || up.z <= 1e-9 {
        return None;
    }
    Some(Refracted {
        up,
        transmit: c.weight * (1.0 - c.reflectance) / (n * n),
    })
}

/// The unit vector from the water toward a sensor at view zenith and
/// azimuth (degrees; azimuth clockwise from north, +y, toward east, +x).
pub fn view_vector(zenith_deg: f64, azimuth_deg: f64) -> DVec3 {
    let (t, p) = (zenith_deg.to_radians(), azimuth_deg.to_radians());
    DVec3::new(t.sin() * p.sin(), t.sin() * p.cos(), t.cos())
}
