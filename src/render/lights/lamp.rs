//! A lamp: a small glowing sphere with a beam pattern about its aim, above
//! or under the water (a diver's torch, an ROV's lamps, a floodlight).
//!
//! Emission: photons leave its surface (radially, from the centre), directions uniform in solid angle
//! within the beam's extent and kept with probability I(θ)/I(0)
//! (rejection), so every photon carries the same power and their
//! directions follow the intensity exactly.
//!
//! Next-event estimation (under water, for a lamp in the water; in the air
//! on objects, for a lamp in the air): the irradiance normal to the lamp's
//! light at a point is I(θ) e^{−τ} / r², τ the optical depth along the
//! straight line from the sphere's surface, zero inside the sphere (no
//! water there; its body absorbs light that comes back to it) and where the
//! floor or an object is in the way. A lamp above a flat surface reaches a
//! point in the water along its one refracted path (Snell's law, Fresnel,
//! the spreading of the refracted beam); above sub-grid waves through the
//! entry point whose facet refracts its light onto the point, spread as
//! that surface spreads it; above a resolved wave field its light in the
//! water comes from the photons alone.
//!
//! Radiance: a ray that meets the sphere sees I(θ)/(πR²), the radiance of
//! a disk of the sphere's radius sending the lamp's intensity toward it.

use crate::render::medium::{Column, optical_depth};
use crate::render::rng::Rng;
use crate::render::sampling::disk::sample_cone;
use crate::scene::ir;
use glam::DVec3;

/// Draws of the rejection sampler before a photon goes along the axis
/// (never reached for a beam whose pattern is ≥ 1e-3 of its peak on
/// average over its extent; a guard, not a tuning knob).
const MAX_REJECTIONS: usize = 10_000;

/// Steps of the search for the facet a lamp's light crossed under waves;
/// a search that has not landed within 1e-7 of the depth by then finds
/// nothing (a guard: it lands in a few where the facets vary slowly).
const MAX_FACET_SEARCH: usize = 24;

/// One lamp, ready to render.
#[derive(Clone, Debug)]
pub struct Lamp {
    pub name: String,
    /// Centre, world frame, m.
    pub position: DVec3,
    /// Unit vector along the beam's axis.
    pub aim: DVec3,
    /// Radius of the glowing sphere, m.
    pub radius: f64,
    pub beam: ir::Beam,
    /// Spectral intensity along the axis per band, W sr⁻¹ nm⁻¹.
    pub intensity: Vec<f64>,
    /// Spectral power over all directions per band, W nm⁻¹.
    pub power: Vec<f64>,
    /// The beam's widest angle from the axis, radians.
    extent: f64,
    /// The pattern's largest value (1 on the axis for spots; a table's max).
    peak: f64,
}

impl Lamp {
    /// The scene's lamp.
    pub fn new(l: &ir::Lamp) -> Lamp {
        let omega = l.beam.solid_angle();
        let peak = match &l.beam {
            ir::Beam::Tabulated { relative, .. } => relative.iter().cloned().fold(0.0, f64::max),
            _ => 1.0,
        };
        Lamp {
            name: l.name.clone(),
            position: DVec3::from_array(l.position_m),
            aim: DVec3::from_array(l.aim).normalize(),
            radius: l.radius_m,
            beam: l.beam.clone(),
            intensity: l.intensity.clone(),
            power: l.intensity.iter().map(|i| i * omega).collect(),
            extent: l.beam.extent_deg().to_radians(),
            peak,
        }
    }

    /// Whether the lamp is under the water.
    pub fn in_water(&self) -> bool {
        self.position.z < 0.0
    }

    /// Intensity toward unit direction `travel` (away from the lamp)
    /// relative to the axis.
    pub fn relative(&self, travel: DVec3) -> f64 {
        if let ir::Beam::Isotropic = self.beam {
            return 1.0;
        }
        let theta = travel.dot(self.aim).clamp(-1.0, 1.0).acos();
        self.beam.relative(theta.to_degrees())
    }

    /// A photon's direction of travel: uniform within the beam's extent,
    /// kept with probability I(θ)/max I.
    pub fn sample_emission(&self, rng: &mut Rng) -> DVec3 {
        for _ in 0..MAX_REJECTIONS {
            let d = sample_cone(self.aim, self.extent, rng.next_2d());
            if let ir::Beam::Isotropic = self.beam {
                return d;
            }
            if rng.next_f64() * self.peak < self.relative(d) {
                return d;
            }
        }
        self.aim
    }

    /// Where a ray from `origin` along unit `dir` first meets the sphere
    /// within `t_max` (None from inside it).
    pub fn hit(&self, origin: DVec3, dir: DVec3, t_max: f64) -> Option<f64> {
        sphere_hit(self.position, self.radius, origin, dir, t_max)
    }

    /// The part `[t0, t1]` of the segment from `pos` along unit `dir` of
    /// length `len` that lies inside the beam (where its light can be),
    /// None when none does. The whole segment for a beam wider than 90°.
    pub fn beam_interval(&self, pos: DVec3, dir: DVec3, len: f64) -> Option<(f64, f64)> {
        if self.extent >= std::f64::consts::FRAC_PI_2 {
            return Some((0.0, len));
        }
        let o = pos - self.position;
        let v = self.aim;
        let cos2 = self.extent.cos().powi(2);
        let (ov, dv) = (o.dot(v), dir.dot(v));
        // Inside: along the axis (g > 0) and within the half angle (f ≥ 0).
        let f = |t: f64| (ov + t * dv).powi(2) - cos2 * (o + dir * t).length_squared();
        let g = |t: f64| ov + t * dv;
        let (a, b, c) = (
            dv * dv - cos2,
            2.0 * (ov * dv - cos2 * o.dot(dir)),
            ov * ov - cos2 * o.length_squared(),
        );
        let mut cuts = vec![0.0, len];
        if dv != 0.0 {
            cuts.push(-ov / dv);
        }
        if a.abs() > 1e-300 {
            let disc = b * b - 4.0 * a * c;
            if disc >= 0.0 {
                let q = -0.5 * (b + b.signum() * disc.sqrt());
                cuts.push(q / a);
                if q != 0.0 {
                    cuts.push(c / q);
                }
            }
        } else if b != 0.0 {
            cuts.push(-c / b);
        }
        cuts.retain(|t| (0.0..=len).contains(t));
        cuts.sort_by(f64::total_cmp);
        // The cone is convex, so the inside pieces form one interval.
        let mut span: Option<(f64, f64)> = None;
        for w in cuts.windows(2) {
            let m = 0.5 * (w[0] + w[1]);
            if w[1] > w[0] && g(m) > 0.0 && f(m) >= 0.0 {
                span = Some(span.map_or((w[0], w[1]), |(s, _)| (s, w[1])));
            }
        }
        span
    }

    /// Adds `weight ×` the radiance of the sphere seen by a ray along `dir`
    /// (the light travels along −dir) to `out`.
    pub fn add_radiance(&self, dir: DVec3, weight: f64, out: &mut [f64]) {
        let area = std::f64::consts::PI * self.radius * self.radius;
        let w = weight * self.relative(-dir) / area;
        if w > 0.0 {
            for (o, i) in out.iter_mut().zip(&self.intensity) {
                *o += w * i;
            }
        }
    }

    /// Adds `weight ×` the lamp's glint on a rough surface at `hit` seen
    /// along `view` (a ray travelling down) to `out`, by next-event
    /// estimation: the surface's glint density toward the lamp
    /// ([`crate::render::surface::Surface::glint`], as for the sun) times
    /// its irradiance there, I(θ)/d² normal to its light, unless an object
    /// shades the point. Cameras and radiometers' Lsr both use it.
    pub fn add_glint(
        &self,
        column: &Column,
        hit: DVec3,
        view: DVec3,
        n_water: f64,
        weight: f64,
        out: &mut [f64],
    ) {
        let to = self.position - hit;
        let d = to.length();
        if d <= self.radius {
            return;
        }
        let to_lamp = to / d;
        let g = column.surface.glint(hit.x, hit.y, view, to_lamp, n_water);
        let solids = &column.solids;
        let shaded =
            solids.top_z > 0.0 && solids.object_hit(hit, to_lamp, d - self.radius).is_some();
        if g <= 0.0 || shaded {
            return;
        }
        let w = weight * g * self.relative(-to_lamp) / (d * d);
        for (o, i) in out.iter_mut().zip(&self.intensity) {
            *o += w * i;
        }
    }

    /// The lamp's direct light at `p` for next-event estimation: its unit
    /// direction of travel there, the sphere's angular radius seen from
    /// `p`, and per band the irradiance on a plane normal to that direction
    /// (W m⁻² nm⁻¹) written to `out`. None (and `out` untouched) where `p`
    /// is inside the sphere, on the other side of the surface, or shaded by
    /// the floor or an object.
    ///
    /// Under sub-grid waves a lamp in the air reaches a point in the water
    /// through the facet its light crossed ([`Lamp::rough_refracted_at`]),
    /// which draws one facet from `rng`; nothing else draws from it. Under
    /// a resolved wave field its light in the water comes from the photons
    /// alone ([`Lamp::reaches_water`]).
    ///
    pub fn light_at(
        &self,
        column: &Column,
        p: DVec3,
        rng: &mut Rng,
        out: &mut [f64],
    ) -> Option<(DVec3, f64)> {
        if (p.z < 0.0) != self.in_water() {
            if p.z < 0.0 && column.surface.is_flat() {
                return self.refracted_at(column, p, out);
            }
            if p.z < 0.0 && through_surface(column) {
                return self.rough_refracted_at(column, p, rng.next_2d(), out);
            }
            return None;
        }
        let d = p - self.position;
        let r = d.length();
        if !(r > self.radius) {
            return None;
        }
        let travel = d / r;
        let rel = self.relative(travel);
        if rel <= 0.0 {
            return None;
        }
        let solids = &column.solids;
        let reach = r - self.radius;
        let shaded = if self.in_water() {
            solids.hit(p, -travel, reach).is_some()
        } else {
            solids.object_hit(p, -travel, reach).is_some()
        };
        if shaded {
            return None;
        }
        let g = rel / (r * r);
        // Through the water from the sphere's surface.
        let start = self.position + travel * self.radius;
        for (b, o) in out.iter_mut().enumerate() {
            let tau = if self.in_water() {
                segment_optical_depth(column, -start.z, -p.z, reach, b)
            } else {
                0.0
            };
            *o = self.intensity[b] * g * (-tau).exp();
        }
        Some((travel, (self.radius / r).min(1.0).asin()))
    }
}

impl Lamp {
    /// Whether next-event estimation reaches points in the water: a lamp in
    /// the water; one in the air over a flat surface (its one refracted
    /// path, [`Lamp::refracted_at`]) or over sub-grid waves (the entry point
    /// whose facet refracts its light onto the point,
    /// [`Lamp::rough_refracted_at`]). Not over a resolved wave field, where
    /// its light in the water comes from the photons alone: there the same
    /// estimate (the map's spreading, its waves' focusing included) was
    /// exact for a lamp 1 m up (+0.07 % and −0.2 % over JONSWAP and
    /// Pierson–Moskowitz fields, 3–4 m down) but lost 19–33 % of a distant
    /// lamp's light 50° from the zenith past the waves' caustics, where a
    /// point has several entry points and the search finds one; and the
    /// flat surface's spreading lost 11 % under the near one
    /// (docs/accuracy.md, "A lamp above waves").
    pub fn reaches_water(&self, column: &Column) -> bool {
        self.in_water() || through_surface(column)
    }

    /// [`Lamp::light_at`] for a lamp in the air and a point `p` in the
    /// water under a flat surface: the path through the one surface point
    /// where Snell's law holds (found by bisection on the horizontal
    /// distance, for the bands' mean index), Fresnel-transmitted per band,
    /// attenuated along the refracted leg, and spread by refraction:
    /// E = I T sin θa / (ρ (dρ/dθa) cos θw), ρ the horizontal distance and
    /// dρ/dθa = h / cos²θa + d cos θa / (n cos³θw), which straight below
    /// the lamp is I T / (h + d/n)² (the lamp's apparent height).
    fn refracted_at(&self, column: &Column, p: DVec3, out: &mut [f64]) -> Option<(DVec3, f64)> {
        let path = self.snell_path(column, p)?;
        let SnellPath {
            in_air,
            travel,
            la,
            lw,
            ca,
            cw,
            g,
            ..
        } = path;
        if self.shaded_through_surface(column, p, (in_air, la), (travel, lw)) {
            return None;
        }
        let d = -p.z;
        for (b, o) in out.iter_mut().enumerate() {
            let t = crate::optics::fresnel::transmittance(ca, 1.0, column.n[b]);
            let tau = optical_depth(column, d, b) / cw;
            *o = self.intensity[b] * t * g * (-tau).exp();
        }
        Some((travel, (self.radius / (la + lw)).min(1.0).asin()))
    }

    /// [`Lamp::light_at`] for a lamp in the air and a point `p` in the
    /// water under sub-grid waves. With one sub-grid facet drawn (`u`), the
    /// surface is a map from the entry point `s` on the mean plane to the
    /// point `q(s)` where the light refracted there reaches `p`'s depth.
    /// The entry point with `q(s) = p` is found by Newton's method on that
    /// map from the flat surface's Snell point ([`facet_search`]); the
    /// light there, I(θ)/|s − L|² normal to its direction, crosses with the
    /// facet's weight and Fresnel transmittance at the bands' mean index,
    /// compressed by μa/μw, and is spread by the map: ÷ |det ∂q/∂s|.
    ///
    /// Measured against the flux that entry points spread over the surface
    /// carry onto a 6 m square 4 m down, a lamp 1 m up
    /// (`light_through_subgrid_waves_carries_what_its_entry_points_carry`):
    /// +0.14 % at 5 m/s, +0.01 % at 12 m/s (± 0.15 %). The flat surface's
    /// spreading with steps at its rates, the estimate before, read −0.6 %
    /// and −1.3 %. Over resolved wave fields see [`Lamp::reaches_water`].
    fn rough_refracted_at(
        &self,
        column: &Column,
        p: DVec3,
        u: [f64; 2],
        out: &mut [f64],
    ) -> Option<(DVec3, f64)> {
        let flat = self.snell_path(column, p)?;
        let depth = -p.z;
        let n = column.n.iter().sum::<f64>() / column.n.len().max(1) as f64;
        // Where the light entering at (x, y) lands at `depth`, and what it
        // carries.
        let land = |x: f64, y: f64| -> Option<Landing> {
            let to = DVec3::new(x, y, 0.0) - self.position;
            let in_air = to.normalize();
            let c = column.surface.cross(x, y, in_air, n, u);
            let t = c.transmitted?;
            if c.weight <= 0.0 || t.z >= 0.0 {
                return None;
            }
            let s = depth / -t.z;
            Some(Landing {
                in_air,
                travel: t,
                carried: c.weight * (1.0 - c.reflectance),
                at: [x + t.x * s, y + t.y * s],
            })
        };
        let (s, at) = facet_search(&land, &flat, [p.x, p.y], depth)?;
        let det = map_rates(&land, s, &at, depth)?.1.abs();
        let Landing {
            in_air,
            travel,
            carried,
            ..
        } = at;
        let la = DVec3::new(s[0], s[1], 0.0).distance(self.position);
        let rel = self.relative(in_air);
        let (mu_a, mu_w) = (-in_air.z, -travel.z);
        if rel <= 0.0 || la <= self.radius || mu_a <= 0.0 || mu_w <= 0.0 || !(det > 0.0) {
            return None;
        }
        let lw = depth / mu_w;
        if self.shaded_through_surface(column, p, (in_air, la), (travel, lw)) {
            return None;
        }
        let g = rel / (la * la) * carried * mu_a / mu_w / det;
        for (b, o) in out.iter_mut().enumerate() {
            let tau = optical_depth(column, depth, b) / mu_w;
            *o = self.intensity[b] * g * (-tau).exp();
        }
        Some((travel, (self.radius / (la + lw)).min(1.0).asin()))
    }

    /// Whether the floor or an object shades a refracted path from the lamp
    /// to `p`: its leg in the air (direction, length from the centre) and
    /// in the water (direction of travel, length).
    fn shaded_through_surface(
        &self,
        column: &Column,
        p: DVec3,
        (in_air, la): (DVec3, f64),
        (travel, lw): (DVec3, f64),
    ) -> bool {
        let solids = &column.solids;
        solids.hit(p, -travel, lw).is_some()
            || (solids.top_z > 0.0
                && solids
                    .object_hit(
                        self.position + in_air * self.radius,
                        in_air,
                        la - self.radius,
                    )
                    .is_some())
    }

    /// The one path from the lamp (in the air) to `p` (in the water)
    /// through a flat surface where Snell's law holds, for the bands' mean
    /// index; None where the lamp does not shine along it.
    fn snell_path(&self, column: &Column, p: DVec3) -> Option<SnellPath> {
        let (h, d) = (self.position.z, -p.z);
        let n = column.n.iter().sum::<f64>() / column.n.len().max(1) as f64;
        let (dx, dy) = (p.x - self.position.x, p.y - self.position.y);
        let rho = dx.hypot(dy);
        // f(ra) = sin θa − n sin θw, increasing in ra on [0, ρ].
        let f = |ra: f64| ra / ra.hypot(h) - n * (rho - ra) / (rho - ra).hypot(d);
        let (mut lo, mut hi) = (0.0, rho);
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if f(mid) < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let ra = 0.5 * (lo + hi);
        let (la, lw) = (ra.hypot(h), (rho - ra).hypot(d));
        let (sa, ca, sw, cw) = (ra / la, h / la, (rho - ra) / lw, d / lw);
        let (ux, uy) = if rho > 0.0 {
            (dx / rho, dy / rho)
        } else {
            (1.0, 0.0)
        };
        let in_air = DVec3::new(ux * sa, uy * sa, -ca);
        let travel = DVec3::new(ux * sw, uy * sw, -cw);
        let rel = self.relative(in_air);
        if rel <= 0.0 || la <= self.radius {
            return None;
        }
        let entry = self.position + in_air * la;
        if entry.z.abs() > 1e-6 * la.max(1.0) {
            return None;
        }
        let drho = h / (ca * ca) + d * ca / (n * cw * cw * cw);
        // sin θa / ρ, with its limit 1/(h + d/n) straight below.
        let sa_over_rho = if rho > 1e-9 * (h + d) {
            sa / rho
        } else {
            1.0 / (h + d / n)
        };
        // How far the landing point moves per metre the entry point moves:
        // along the radius dρ/dra = (dρ/dθa)/(dra/dθa), across it ρ/ra
        // (both 1 + d/(n h) straight below).
        let jr = drho * ca * ca / h;
        let jt = if ra > 1e-9 * (h + d) { rho / ra } else { jr };
        Some(SnellPath {
            in_air,
            travel,
            la,
            lw,
            ca,
            cw,
            g: rel * sa_over_rho / (drho * cw),
            radial: [ux, uy],
            jr,
            jt,
        })
    }
}

/// A lamp's refracted path through a flat surface ([`Lamp::snell_path`]).
struct SnellPath {
    /// Directions of travel in the air and in the water.
    in_air: DVec3,
    travel: DVec3,
    /// Lengths of the legs in the air (from the centre) and in the water.
    la: f64,
    lw: f64,
    /// Cosines of the directions with the vertical.
    ca: f64,
    cw: f64,
    /// The irradiance normal to the refracted light per unit intensity and
    /// transmittance, before attenuation: I(θ)/I₀ · sin θa / (ρ (dρ/dθa)
    /// cos θw).
    g: f64,
    /// Horizontal unit vector from the lamp toward the point, and the rates
    /// at which the landing point moves with the entry point along it and
    /// across it (for the search under waves).
    radial: [f64; 2],
    jr: f64,
    jt: f64,
}

/// Where the light of a lamp in the air that enters the mean plane at one
/// point reaches a depth ([`Lamp::rough_refracted_at`]).
struct Landing {
    /// Directions of travel in the air and in the water.
    in_air: DVec3,
    travel: DVec3,
    /// The facet's weight × its Fresnel transmittance.
    carried: f64,
    /// (x, y) where it reaches the depth.
    at: [f64; 2],
}

/// The rates of the entry → landing map at `s` (whose landing is `at`), by
/// forward differences over 1e-6 (1 + depth) m — the map is smooth
/// between caustics — and their determinant (negative where the map has
/// folded over); None where a nearby entry lets nothing through.
fn map_rates(
    land: &impl Fn(f64, f64) -> Option<Landing>,
    s: [f64; 2],
    at: &Landing,
    depth: f64,
) -> Option<([[f64; 2]; 2], f64)> {
    let eps = 1e-6 * (1.0 + depth);
    let ax = land(s[0] + eps, s[1])?.at;
    let ay = land(s[0], s[1] + eps)?.at;
    let j = [
        [(ax[0] - at.at[0]) / eps, (ay[0] - at.at[0]) / eps],
        [(ax[1] - at.at[1]) / eps, (ay[1] - at.at[1]) / eps],
    ];
    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    Some((j, det))
}

/// The entry point whose light lands on `target` (x, y) at `depth`, with
/// its landing: Newton's method with the map's own rates from the flat
/// surface's Snell point, each step halved until the miss shrinks; where
/// the map's rates fail (near a caustic, or a neighbouring entry blocked),
/// a step with the flat surface's rates along and across the radius. None
/// when it has not landed within 1e-7 (1 + depth) m after
/// [`MAX_FACET_SEARCH`] steps, or the light stops on the way. (The flat
/// rates alone left 9 % of the points under a resolved field unfound.)
fn facet_search(
    land: &impl Fn(f64, f64) -> Option<Landing>,
    flat: &SnellPath,
    target: [f64; 2],
    depth: f64,
) -> Option<([f64; 2], Landing)> {
    let tol = 1e-7 * (1.0 + depth);
    let miss_of = |l: &Landing| [target[0] - l.at[0], target[1] - l.at[1]];
    let size = |m: [f64; 2]| m[0].abs().max(m[1].abs());
    // The flat surface's entry point: back from the target along its leg.
    let mut s = [
        target[0] - flat.travel.x * flat.lw,
        target[1] - flat.travel.y * flat.lw,
    ];
    let mut cur = land(s[0], s[1])?;
    for _ in 0..MAX_FACET_SEARCH {
        let miss = miss_of(&cur);
        let err = size(miss);
        if err < tol {
            return Some((s, cur));
        }
        // The flat surface's rates: the entry point moves less than the
        // landing point, by 1 + d/(n h) straight below.
        let [ux, uy] = flat.radial;
        let (along, across) = (miss[0] * ux + miss[1] * uy, miss[1] * ux - miss[0] * uy);
        let (a, c) = (along / flat.jr, across / flat.jt);
        let flat_step = [a * ux - c * uy, a * uy + c * ux];
        let newton = map_rates(land, s, &cur, depth).and_then(|(j, det)| {
            (det.abs() > 1e-6).then(|| {
                [
                    (j[1][1] * miss[0] - j[0][1] * miss[1]) / det,
                    (j[0][0] * miss[1] - j[1][0] * miss[0]) / det,
                ]
            })
        });
        let mut moved = false;
        'steps: for step in newton.into_iter().chain([flat_step]) {
            let mut lambda = 1.0;
            for _ in 0..6 {
                let trial = [s[0] + lambda * step[0], s[1] + lambda * step[1]];
                if let Some(next) = land(trial[0], trial[1])
                    && size(miss_of(&next)) < err
                {
                    (s, cur, moved) = (trial, next, true);
                    break 'steps;
                }
                lambda *= 0.5;
            }
        }
        if !moved {
            return None;
        }
    }
    None
}

/// Whether next-event estimation follows the light of lamps in the air
/// into the water through this column's surface: flat or sub-grid waves,
/// not a resolved wave field (see [`Lamp::reaches_water`]). Pass 1 marks
/// such lamps' photons in the water direct by the same rule.
pub fn through_surface(column: &Column) -> bool {
    !column.surface.is_resolved()
}

/// Where a ray from `origin` along unit `dir` first meets the sphere of
/// `radius` about `centre` within `t_max`; None from inside it.
pub fn sphere_hit(
    centre: DVec3,
    radius: f64,
    origin: DVec3,
    dir: DVec3,
    t_max: f64,
) -> Option<f64> {
    let oc = origin - centre;
    let b = oc.dot(dir);
    let c = oc.length_squared() - radius * radius;
    if c <= 0.0 {
        return None;
    }
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t > 0.0 && t <= t_max).then_some(t)
}

/// Optical depth in `band` along a straight segment of length `len` between
/// depths `d0` and `d1` in the water.
pub fn segment_optical_depth(col: &Column, d0: f64, d1: f64, len: f64, band: usize) -> f64 {
    let dz = (d1 - d0).abs();
    if dz > 1e-9 * len.max(1e-9) {
        (optical_depth(col, d1, band) - optical_depth(col, d0, band)).abs() * len / dz
    } else {
        let s = &col.slabs[col.slab_index(d0.max(0.0), true)];
        s.c[band] * len
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lamp(beam: ir::Beam) -> Lamp {
        Lamp::new(&ir::Lamp {
            name: "l".into(),
            position_m: [0.0, 0.0, -5.0],
            aim: [0.0, 1.0, 0.0],
            radius_m: 0.05,
            beam,
            intensity: vec![2.0],
            on: None,
            src: ir::SrcRef::default(),
        })
    }

    /// Emitted directions follow I(θ): the fraction within 10° of a spot of
    /// 15° + 10° falloff equals ∫₀^10° I dΩ / ∫ I dΩ (quadrature), within
    /// four binomial standard errors. A sampler that ignored the falloff
    /// (uniform to 25°) gives 0.16 against the true 0.25.
    #[test]
    fn emission_follows_the_beam_pattern() {
        let beam = ir::Beam::Spot {
            cone_deg: 15.0,
            falloff_deg: 10.0,
        };
        let l = lamp(beam.clone());
        let inner = ir::Beam::Spot {
            cone_deg: 10.0,
            falloff_deg: 0.0,
        }
        .solid_angle();
        let expect = inner / beam.solid_angle();
        let n = 100_000;
        let mut rng = Rng::new(7, 0);
        let cos10 = 10f64.to_radians().cos();
        let within = (0..n)
            .filter(|_| l.sample_emission(&mut rng).dot(l.aim) > cos10)
            .count() as f64
            / n as f64;
        let sigma = (expect * (1.0 - expect) / n as f64).sqrt();
        assert!(
            (within - expect).abs() < 4.0 * sigma,
            "{within} vs {expect}"
        );
        assert!(
            l.power[0] > 0.0 && (l.power[0] / l.intensity[0] - beam.solid_angle()).abs() < 1e-12
        );
    }

    /// The beam's solid angle against closed forms: 4π isotropic, a sharp
    /// cone 2π(1 − cos α), a linear table's by exact integration.
    #[test]
    fn beam_solid_angles() {
        use std::f64::consts::PI;
        assert_eq!(ir::Beam::Isotropic.solid_angle(), 4.0 * PI);
        let a = 30f64.to_radians();
        let cone = ir::Beam::Spot {
            cone_deg: 30.0,
            falloff_deg: 0.0,
        };
        assert!((cone.solid_angle() - 2.0 * PI * (1.0 - a.cos())).abs() < 1e-6);
        // relative = 1 − θ/θ₁ on [0, θ₁]: 2π ∫ (1 − θ/θ₁) sin θ dθ = 2π (1 − sin θ₁/θ₁).
        let t1 = 60f64.to_radians();
        let tab = ir::Beam::Tabulated {
            angle_deg: vec![0.0, 60.0],
            relative: vec![1.0, 0.0],
        };
        let exact = 2.0 * PI * (1.0 - t1.sin() / t1);
        assert!((tab.solid_angle() - exact).abs() < 1e-8 * exact);
    }

    /// The beam's interval along a segment: a ray along the axis from
    /// behind the lamp enters at the apex; a ray across the cone 2 m ahead
    /// crosses it over 2·2·tan 20°; one beside the cone misses it.
    #[test]
    fn segments_find_the_beam() {
        let l = lamp(ir::Beam::Spot {
            cone_deg: 15.0,
            falloff_deg: 5.0,
        });
        let (t0, t1) = l
            .beam_interval(DVec3::new(0.0, -1.0, -5.0), DVec3::Y, 3.0)
            .unwrap();
        assert!(
            (t0 - 1.0).abs() < 1e-9 && (t1 - 3.0).abs() < 1e-12,
            "{t0} {t1}"
        );
        let (t0, t1) = l
            .beam_interval(DVec3::new(-3.0, 2.0, -5.0), DVec3::X, 6.0)
            .unwrap();
        let half = 2.0 * 20f64.to_radians().tan();
        assert!((t0 - (3.0 - half)).abs() < 1e-9 && (t1 - (3.0 + half)).abs() < 1e-9);
        assert!(
            l.beam_interval(DVec3::new(-3.0, 2.0, -4.0), DVec3::X, 6.0)
                .is_none()
        );
        // Random segments: the interval holds every point inside the beam
        // and none outside (checked on 200 points each).
        let mut rng = Rng::new(11, 0);
        for _ in 0..2000 {
            let p = DVec3::new(
                rng.next_f64() * 6.0 - 3.0,
                rng.next_f64() * 6.0 - 2.0,
                rng.next_f64() * 4.0 - 7.0,
            );
            let d = sample_cone(DVec3::Y, 3.0, rng.next_2d());
            let len = 5.0 * rng.next_f64();
            let span = l.beam_interval(p, d, len);
            for k in 0..200 {
                let t = len * (k as f64 + 0.5) / 200.0;
                let v = p + d * t - l.position;
                let inside = v.normalize().dot(l.aim) > 20f64.to_radians().cos();
                let within = span.is_some_and(|(a, b)| t >= a - 1e-9 && t <= b + 1e-9);
                assert!(
                    !inside || within,
                    "{p} {d} {len}: t = {t} inside, span {span:?}"
                );
            }
        }
        // Wider than 90°: the whole segment.
        let wide = lamp(ir::Beam::Isotropic);
        assert_eq!(
            wide.beam_interval(DVec3::ZERO, DVec3::X, 2.0),
            Some((0.0, 2.0))
        );
    }

    /// A ray aimed at the centre meets the sphere at distance − radius; one
    /// passing wide of it does not; from inside there is no hit.
    #[test]
    fn rays_meet_the_sphere() {
        let l = lamp(ir::Beam::Isotropic);
        let t = l.hit(DVec3::new(0.0, -3.0, -5.0), DVec3::Y, 10.0).unwrap();
        assert!((t - 2.95).abs() < 1e-12);
        assert!(l.hit(DVec3::new(0.0, -3.0, -4.9), DVec3::Y, 10.0).is_none());
        assert!(l.hit(DVec3::new(0.0, 0.0, -5.01), DVec3::Y, 10.0).is_none());
        assert!(l.hit(DVec3::new(0.0, -3.0, -5.0), DVec3::Y, 2.0).is_none());
    }

    /// Under sub-grid waves, the light found for the points of a depth
    /// plane must bring, averaged over a square there, the flux that the
    /// lamp's light entering the surface carries onto that square: entry
    /// points stratified over the surface, a sub-grid facet each, refracted
    /// straight on (pass 1's photons, counted exactly; 16 runs, whose
    /// spread is the error). A pure absorber; a lamp 1 m up, 4 m of water.
    /// Tolerance 4σ + 0.5 %. The same test over resolved wave fields is
    /// what keeps them to the photons (docs/accuracy.md, "A lamp above
    /// waves"): the flat surface's spreading read −11 % there.
    #[test]
    fn light_through_subgrid_waves_carries_what_its_entry_points_carry() {
        for wind in [5.0, 12.0] {
            let s = crate::scene::compile_for_test(&format!(
                "import std.water\nbands 550 nm\n\
                 medium m {{ base = water.slab(a = 0.0001 /m, b = 0 /m) }}\n\
                 surface {{ wind = {wind} m/s }}\n\
                 lamp l {{ position = (0.3 m, 0.2 m, 1 m) intensity = 1 W/sr/nm radius = 0.01 m }}\n\
                 sensor p = radiometer {{ depths = [1 m] }}\n"
            ));
            let column = Column::new(&s).unwrap();
            let lights = crate::render::lights::Lights::new(&s);
            let lamp = lights.lamps().next().unwrap().clone();
            let (n, depth, q) = (column.n[0], 4.0, 3.0);
            let inside = |x: f64, y: f64| x.abs() < q && y.abs() < q;
            let mut rng = Rng::new(5, 5);
            let (m, half, runs) = (400, q + 8.0, 16);
            let cell = 2.0 * half / m as f64;
            let area = cell * cell / (4.0 * q * q);
            let (mut f1, mut f2) = (0.0, 0.0);
            for _ in 0..runs {
                let mut f = 0.0;
                for i in 0..m * m {
                    let x = -half + ((i % m) as f64 + rng.next_f64()) * cell;
                    let y = -half + ((i / m) as f64 + rng.next_f64()) * cell;
                    let to = DVec3::new(x, y, 0.0) - lamp.position;
                    let c = column.surface.cross(x, y, to.normalize(), n, rng.next_2d());
                    if let Some(t) = c.transmitted
                        && t.z < 0.0
                        && inside(x - t.x * depth / t.z, y - t.y * depth / t.z)
                    {
                        f += -to.z / to.length().powi(3) * c.weight * (1.0 - c.reflectance);
                    }
                }
                f1 += f * area;
                f2 += (f * area).powi(2);
            }
            let r = runs as f64;
            let fwd = f1 / r;
            let fwd_se = ((f2 / r - fwd * fwd) / (r - 1.0)).sqrt();
            let k = 90_000;
            let (mut e1, mut e2) = (0.0, 0.0);
            let mut out = [0.0];
            for _ in 0..k {
                let (x, y) = (
                    (2.0 * rng.next_f64() - 1.0) * q,
                    (2.0 * rng.next_f64() - 1.0) * q,
                );
                let v = lamp
                    .light_at(&column, DVec3::new(x, y, -depth), &mut rng, &mut out)
                    .map_or(0.0, |(t, _)| out[0] * -t.z);
                e1 += v;
                e2 += v * v;
            }
            let kf = k as f64;
            let nee = e1 / kf;
            let nee_se = ((e2 / kf - nee * nee) / kf).sqrt();
            let sigma = fwd_se.hypot(nee_se);
            eprintln!(
                "{wind} m/s: next-event {nee:.5e} ± {nee_se:.1e}, entry points {fwd:.5e} ± {fwd_se:.1e}, ratio {:.4}",
                nee / fwd
            );
            assert!(
                (nee - fwd).abs() < 4.0 * sigma + 0.005 * fwd && sigma < 0.005 * fwd,
                "{wind} m/s: next-event {nee} ± {nee_se}, entry points {fwd} ± {fwd_se}"
            );
        }
    }
}
