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
//! flat surface `u` is fixed per view and band; on a rough one each event
//! samples a facet as a camera ray from the sensor would (the facet weight
//! keeps the estimate unbiased), with a random stream of its own so pass 1's
//! photons are unchanged. Like the in-water nadir estimator, β̃ is capped
//! inside the forward-truncation cone and τ uses the truncated extinction
//! (delta-M), which bounds the weight a single event can carry.

use crate::render::medium::Column;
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

/// The in-water direction of one view on a flat surface, per band.
#[derive(Clone, Copy, Debug)]
struct Refracted {
    /// Direction of travel in the water toward the surface (z > 0).
    up: DVec3,
    /// Fresnel transmittance over n², divided by μ = up.z.
    gain: f64,
}

/// The views water-leaving radiance is estimated for.
pub struct WaterLeaving {
    /// The sensors.
    views: Vec<View>,
    /// Flat surface: [view][band] refracted direction; empty when rough.
    flat: Vec<Vec<Option<Refracted>>>,
}

impl WaterLeaving {
    /// Prepares the views (each a unit vector toward the sensor, z > 0).
    pub fn new(column: &Column, views: &[View]) -> WaterLeaving {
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
    /// `tau` the vertical (truncated) optical depth from it up to the
    /// surface, and `emit(u)` its strength per steradian toward the
    /// in-water direction `u`.
    pub fn add(
        &self,
        column: &Column,
        at: Event,
        tau: f64,
        emit: impl Fn(DVec3) -> f64,
        rng: &mut Rng,
        out: &mut [f64],
    ) {
        let world = at.pos + at.origin;
        for (k, v) in self.views.iter().enumerate() {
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
            let Some(r) = r else { continue };
            // Where this light leaves the surface, for a footprint.
            let gain = v.window.map_or(1.0, |w| {
                let run = at.depth / r.up.z;
                w.weight(at.pos.x + r.up.x * run, at.pos.y + r.up.y * run)
            });
            if gain == 0.0 {
                continue;
            }
            let s = emit(r.up);
            if s > 0.0 {
                out[k] += gain * s * (-tau / r.up.z).exp() * r.gain;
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
        gain: c.weight * (1.0 - c.reflectance) / (n * n * up.z),
    })
}

/// The unit vector from the water toward a sensor at view zenith and
/// azimuth (degrees; azimuth clockwise from north, +y, toward east, +x).
pub fn view_vector(zenith_deg: f64, azimuth_deg: f64) -> DVec3 {
    let (t, p) = (zenith_deg.to_radians(), azimuth_deg.to_radians());
    DVec3::new(t.sin() * p.sin(), t.sin() * p.cos(), t.cos())
}
