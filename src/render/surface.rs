//! The air/water interface as the renderer sees it: the mean plane z = 0 with
//! facet normals that carry the wave slopes — the resolved slopes of the FFT
//! height field at the crossing point, plus a Cox–Munk facet for the slopes
//! finer than the grid (or for the whole wind sea when there is no grid).
//!
//! Rays cross the mean plane and refract or reflect about the local facet
//! normal (normal mapping): the slope statistics are exact, wave heights
//! (shadowing by wave crests, focusing by curvature) are not modelled. The
//! facet weight — the facet's share of the projected area a ray sees, times
//! the Smith masking of the sub-grid facet — has mean 1 and multiplies the
//! photon's weight, which keeps the estimators unbiased.
//!
//! A ray that leaves a sub-grid facet back toward the mean plane (reflected
//! downward from the air, or refracted upward into the water — at grazing
//! sun a few % of the light) meets the microsurface again: it walks on,
//! facet after facet, each sampled for the direction it arrives from and
//! multiplying the weight, until it leaves on one side (the random walk of
//! Heitz et al. 2016, "Multiple-scattering microfacet BSDFs with the Smith
//! model", without its heights: a ray going away from the mean plane
//! leaves). Every ray then ends on one side, so a lossless interface keeps
//! R + T = 1 at every angle and wind (tested).

use crate::optics::waves::cox_munk::{
    cox_munk_slope_variance, sample_facet, subgrid_slope_variance,
};
use crate::optics::waves::synthesis::WaveField;
use crate::render::sampling::frame::orthonormal_basis;
use crate::scene::ir;
use glam::DVec3;

/// The surface model of one scene.
pub struct SurfaceModel {
    field: Option<WaveField>,
    /// Mean-square slope of the sub-grid facets.
    pub subgrid_sigma2: f64,
    /// Mean-square slope resolved by the height field (0 without one).
    pub resolved_sigma2: f64,
}

/// Result of a ray meeting the surface.
pub struct Crossing {
    /// Estimator weight (mean 1); 0 when the facet is hidden from the ray.
    pub weight: f64,
    pub reflectance: f64,
    /// Directions after reflection/refraction: back into the incident
    /// medium, and into the other one. After a walk over several facets the
    /// outcome is decided (`reflectance` 1 or 0) and only its side is Some.
    pub reflected: Option<DVec3>,
    pub transmitted: Option<DVec3>,
}

/// Most facets a walk on the microsurface visits before the ray is dropped.
const MAX_FACET_BOUNCES: usize = 16;

impl SurfaceModel {
    /// Builds the model; synthesises the height field when the scene has waves.
    pub fn new(s: &ir::Surface) -> Result<SurfaceModel, String> {
        let field = match &s.heightfield {
            Some(h) => Some(WaveField::from_ir(h)?),
            None => None,
        };
        let resolved = field.as_ref().map_or(0.0, |f| f.resolved_slope_variance());
        let wind = s.subgrid_wind_mps;
        let sub = if wind <= 0.0 {
            0.0
        } else if field.is_some() {
            subgrid_slope_variance(wind, resolved)
        } else {
            cox_munk_slope_variance(wind)
        };
        Ok(SurfaceModel {
            field,
            subgrid_sigma2: sub,
            resolved_sigma2: resolved,
        })
    }

    /// A flat mirror (the mean plane of any surface).
    pub fn flat() -> SurfaceModel {
        SurfaceModel {
            field: None,
            subgrid_sigma2: 0.0,
            resolved_sigma2: 0.0,
        }
    }

    /// True for a flat mirror surface.
    pub fn is_flat(&self) -> bool {
        self.field.is_none() && self.subgrid_sigma2 <= 0.0
    }

    /// True when the surface has a resolved wave field (not only flat or
    /// sub-grid facets on the mean plane).
    pub fn is_resolved(&self) -> bool {
        self.field.is_some()
    }

    /// Sun glint by next-event estimation: the radiance reflected towards a
    /// viewer from the mean-plane point (x, y), per unit of the sun's
    /// irradiance on a plane normal to its beam, averaged over the sub-grid
    /// facets — Cox & Munk's L = E F(ω) p(zx, zy) / (4 cos θv cos⁴ β) in the
    /// frame of the resolved facet, times that facet's share of the
    /// projected area. `view` is the camera ray's direction of travel (down
    /// onto the water), `to_sun` the unit vector towards the sun. 0 for a
    /// mirror surface, whose glint is the disk seen in the reflected ray.
    pub fn glint(&self, x: f64, y: f64, view: DVec3, to_sun: DVec3, n_water: f64) -> f64 {
        let s2 = self.subgrid_sigma2;
        if s2 <= 0.0 || view.z >= 0.0 || to_sun.z <= 0.0 {
            return 0.0;
        }
        let normal = self.field.as_ref().map_or(DVec3::Z, |f| f.normal(x, y));
        let wo = -view;
        let (cos_o, cos_i) = (wo.dot(normal), to_sun.dot(normal));
        if cos_o <= 0.0 || cos_i <= 0.0 {
            return 0.0;
        }
        let h = (wo + to_sun).normalize();
        let cos_h = h.dot(normal);
        if cos_h <= 0.0 {
            return 0.0;
        }
        // Facet slopes in the resolved facet's frame: tan²β = (1 − cos²)/cos².
        let tan2 = (1.0 - cos_h * cos_h).max(0.0) / (cos_h * cos_h);
        let p = (-tan2 / s2).exp() / (std::f64::consts::PI * s2);
        let f = crate::optics::fresnel::reflectance(h.dot(to_sun).clamp(0.0, 1.0), 1.0, n_water);
        let w_macro = cos_o / (wo.z * normal.z);
        w_macro * f * p / (4.0 * cos_o * cos_h.powi(4))
    }

    /// The sun seen from below through the surface by next-event
    /// estimation: the radiance arriving at an under-water viewer whose ray
    /// travels along `up` (z > 0) to the mean-plane point (x, y), per unit
    /// of the sun's irradiance normal to its beam, averaged over the
    /// sub-grid facets. It is the microfacet transmission of Walter et al.
    /// (2007), L = E |i·h||o·h| n² (1 − F) D(h) / (|o·N| (i·h + n o·h)²),
    /// with h the half-vector of refraction −(i + n o), D the Cox–Munk
    /// slope density in the resolved facet's frame N, times that facet's
    /// share of the projected area. The n² is the radiance law. 0 on a
    /// surface without sub-grid slopes (there the disk is seen in the
    /// refracted ray itself).
    pub fn sun_through(&self, x: f64, y: f64, up: DVec3, to_sun: DVec3, n_water: f64) -> f64 {
        let s2 = self.subgrid_sigma2;
        if s2 <= 0.0 || up.z <= 0.0 || to_sun.z <= 0.0 {
            return 0.0;
        }
        let normal = self.field.as_ref().map_or(DVec3::Z, |f| f.normal(x, y));
        let (i, o) = (to_sun, -up);
        if i.dot(normal) <= 0.0 || o.dot(normal) >= 0.0 {
            return 0.0;
        }
        let h = -(i + o * n_water);
        let len = h.length();
        if len <= 1e-12 {
            return 0.0;
        }
        let h = h / len;
        let (ih, oh, cos_h) = (i.dot(h), o.dot(h), h.dot(normal));
        if ih <= 0.0 || oh >= 0.0 || cos_h <= 0.0 {
            return 0.0;
        }
        let tan2 = (1.0 - cos_h * cos_h).max(0.0) / (cos_h * cos_h);
        let d = (-tan2 / s2).exp() / (std::f64::consts::PI * s2 * cos_h.powi(4));
        let t = 1.0 - crate::optics::fresnel::reflectance(ih.clamp(0.0, 1.0), 1.0, n_water);
        let denom = (ih + n_water * oh).powi(2);
        // f_t |i·N| × the macro facet's share |o·N| / (|o_z| N_z).
        ih * oh.abs() * n_water * n_water * t * d / (o.z.abs() * normal.z * denom)
    }

    /// A ray travelling along `dir` meets the surface at (x, y). `n_water` is
    /// the water's index; the ray comes from the air when `dir.z < 0`.
    pub fn cross(&self, x: f64, y: f64, dir: DVec3, n_water: f64, u: [f64; 2]) -> Crossing {
        let from_air = dir.z < 0.0;
        // The macro facet of the resolved waves, seen from the ray's side.
        let normal = self.field.as_ref().map_or(DVec3::Z, |f| f.normal(x, y));
        let wi = -dir; // points away from the surface, into the incident medium
        let side = if from_air { 1.0 } else { -1.0 };
        let facing = wi.dot(normal) * side;
        if facing <= 0.0 {
            return Crossing {
                weight: 0.0,
                reflectance: 1.0,
                reflected: None,
                transmitted: None,
            };
        }
        let w_macro = facing / (wi.z.abs() * normal.z);
        // Sub-grid facet in the frame of the macro normal.
        let (t, b) = orthonormal_basis(normal);
        let to_local = |v: DVec3| DVec3::new(v.dot(t), v.dot(b), v.dot(normal));
        let to_world = |v: DVec3| t * v.x + b * v.y + normal * v.z;
        let fs = sample_facet(to_local(wi), u[0], u[1], self.subgrid_sigma2, 1.0, n_water);
        let refl = to_world(fs.reflected);
        let trans = fs.transmitted.map(to_world);
        // Reflection stays on the incident side, transmission crosses over.
        let reflected = (refl.z * side > 0.0).then_some(refl);
        let transmitted = trans.filter(|d| d.z * side < 0.0);
        let weight = w_macro * fs.weight;
        let stays = reflected.is_none() && fs.reflectance > 0.0;
        let turns = trans.is_some() && transmitted.is_none();
        if weight > 0.0 && (stays || turns) {
            // The walk's own numbers, drawn from the crossing's (so the
            // caller's stream is unchanged).
            let seed = crate::render::rng::mix64(u[0].to_bits() ^ u[1].to_bits().rotate_left(29));
            let mut rng = crate::render::rng::Rng::new(seed, 0x5EA_FACE7);
            let first = (fs.reflectance, refl, trans);
            return self.walk(
                first,
                from_air,
                weight,
                n_water,
                (&to_local, &to_world),
                &mut rng,
            );
        }
        Crossing {
            weight,
            reflectance: fs.reflectance,
            reflected,
            transmitted,
        }
    }

    /// Walks a ray on the microsurface from its first facet (`first`: its
    /// reflectance and directions) until it leaves, the ray having come
    /// from the air when `from_air`. `frame` maps world ↔ the resolved
    /// facet's frame.
    #[allow(clippy::type_complexity)]
    fn walk(
        &self,
        (mut r, mut refl, mut trans): (f64, DVec3, Option<DVec3>),
        from_air: bool,
        mut weight: f64,
        n_water: f64,
        (to_local, to_world): (&dyn Fn(DVec3) -> DVec3, &dyn Fn(DVec3) -> DVec3),
        rng: &mut crate::render::rng::Rng,
    ) -> Crossing {
        let mut in_air = from_air;
        for _ in 0..MAX_FACET_BOUNCES {
            let (d, air) = match trans {
                Some(t) if rng.next_f64() >= r => (t, !in_air),
                _ => (refl, in_air),
            };
            // Away from the mean plane on its own side: it leaves.
            if (air && d.z > 0.0) || (!air && d.z < 0.0) {
                let back = air == from_air;
                return Crossing {
                    weight,
                    reflectance: if back { 1.0 } else { 0.0 },
                    reflected: back.then_some(d),
                    transmitted: (!back).then_some(d),
                };
            }
            // Toward the plane: another facet, seen from where it comes.
            let fs = sample_facet(
                to_local(-d),
                rng.next_f64(),
                rng.next_f64(),
                self.subgrid_sigma2,
                1.0,
                n_water,
            );
            weight *= fs.weight;
            if weight <= 0.0 {
                break;
            }
            (r, refl, trans, in_air) = (
                fs.reflectance,
                to_world(fs.reflected),
                fs.transmitted.map(to_world),
                air,
            );
        }
        Crossing {
            weight: 0.0,
            reflectance: 1.0,
            reflected: None,
            transmitted: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics::waves::cox_munk::cox_munk_slope_variance;

    /// ∫ f(ω) cos θ dω over the upper hemisphere by the midpoint rule on
    /// `nt` × `np` cells uniform in cos θ and azimuth.
    fn cos_weighted_over_hemisphere(nt: usize, np: usize, mut f: impl FnMut(DVec3) -> f64) -> f64 {
        let cell = (1.0 / nt as f64) * (std::f64::consts::TAU / np as f64);
        let mut total = 0.0;
        for i in 0..nt {
            let mu = (i as f64 + 0.5) / nt as f64;
            let sin = (1.0 - mu * mu).sqrt();
            for j in 0..np {
                let phi = std::f64::consts::TAU * (j as f64 + 0.5) / np as f64;
                total += f(DVec3::new(sin * phi.cos(), sin * phi.sin(), mu)) * mu * cell;
            }
        }
        total
    }

    /// A lossless interface (the facets' Fresnel split only) keeps every
    /// ray: over sampled crossings the mean of weight × (R if it can go
    /// back, 1 − R if it can go through) is 1, from the air and from the
    /// water, at every incidence angle up to grazing and for calm to gale
    /// winds (Cox–Munk σ² = 0.003 + 5.12e-3 U). Without the walk on the
    /// microsurface the rays turned back toward the plane were dropped:
    /// 3.0 % of the light at 80° from the air in a 7.23 m/s wind (the
    /// issue's 3.5 % deficit of Ed below the surface), 4.4 % from the water,
    /// 8 % at 70° from the water in 15 m/s.
    #[test]
    fn a_lossless_rough_interface_keeps_every_ray() {
        let n_w = 1.34;
        for wind in [2.0f64, 7.23, 15.0] {
            let s = SurfaceModel {
                field: None,
                subgrid_sigma2: cox_munk_slope_variance(wind),
                resolved_sigma2: 0.0,
            };
            for zen in [0.0f64, 40.0, 70.0, 80.0, 85.0, 88.0] {
                for from_air in [true, false] {
                    let (sin, cos) = zen.to_radians().sin_cos();
                    let dir = DVec3::new(sin, 0.0, if from_air { -cos } else { cos });
                    let n = 100_000;
                    let mut rng = crate::render::rng::Rng::new(3, (zen * 10.0) as u64);
                    let (mut sum, mut sq) = (0.0, 0.0);
                    for _ in 0..n {
                        let c = s.cross(0.0, 0.0, dir, n_w, rng.next_2d());
                        assert!(c.weight.is_finite() && c.weight >= 0.0);
                        let kept = c.weight
                            * (c.reflected.map_or(0.0, |_| c.reflectance)
                                + c.transmitted.map_or(0.0, |_| 1.0 - c.reflectance));
                        sum += kept;
                        sq += kept * kept;
                    }
                    let mean = sum / n as f64;
                    let se = ((sq / n as f64 - mean * mean) / n as f64).sqrt();
                    assert!(
                        (mean - 1.0).abs() <= 4.0 * se + 2e-3,
                        "wind {wind}, {zen}° from {}: {mean} ± {se}",
                        if from_air { "air" } else { "water" }
                    );
                }
            }
        }
    }

    /// The glint radiance integrated over every view direction, weighted by
    /// cos θv, is the exitance the surface reflects of the beam it
    /// intercepts (E cos θs per unit area): their ratio is close to
    /// Fresnel's reflectance at the sun's angle for gentle slopes (the
    /// facets' spread of angles shifts it slightly; masking is ignored).
    #[test]
    fn glint_integrates_to_the_fresnel_reflectance() {
        let n_w = 1.34;
        for (sigma2, zen) in [(0.01f64, 30f64), (0.03, 50.0)] {
            let s = SurfaceModel {
                field: None,
                subgrid_sigma2: sigma2,
                resolved_sigma2: 0.0,
            };
            let to_sun = DVec3::new(zen.to_radians().sin(), 0.0, zen.to_radians().cos());
            let total = cos_weighted_over_hemisphere(800, 400, |wo| {
                let g = s.glint(0.0, 0.0, -wo, to_sun, n_w);
                assert!(g.is_finite() && g >= 0.0);
                g
            });
            // Independently, over facet slopes: each facet intercepts the
            // beam in proportion to (ω_sun·n)/n_z and reflects F(ω_sun·n).
            let (ns, lim) = (600, 6.0 * sigma2.sqrt());
            let dz = 2.0 * lim / ns as f64;
            let mut want = 0.0;
            for a in 0..ns {
                for b in 0..ns {
                    let (zx, zy) = (-lim + (a as f64 + 0.5) * dz, -lim + (b as f64 + 0.5) * dz);
                    let p = (-(zx * zx + zy * zy) / sigma2).exp() / (std::f64::consts::PI * sigma2);
                    let n = DVec3::new(-zx, -zy, 1.0).normalize();
                    let c = to_sun.dot(n);
                    if c > 0.0 {
                        let f = crate::optics::fresnel::reflectance(c, 1.0, n_w);
                        want += p * f * c / n.z * dz * dz;
                    }
                }
            }
            let r = total / zen.to_radians().cos();
            let want = want / zen.to_radians().cos();
            let f = crate::optics::fresnel::reflectance(zen.to_radians().cos(), 1.0, n_w);
            assert!(
                (r / want - 1.0).abs() < 0.02,
                "σ² {sigma2}, θ {zen}: glint {r}, facets {want}"
            );
            assert!(
                (r / f - 1.0).abs() < 0.1,
                "σ² {sigma2}, θ {zen}: glint {r}, Fresnel {f}"
            );
        }
        // Seen from below: the transmitted sun integrated over the view
        // directions in the water, weighted by |cos|, is the irradiance the
        // surface transmits of the beam, close to (1 − R) cos θs.
        for (sigma2, zen) in [(0.01f64, 30f64), (0.03, 50.0)] {
            let s = SurfaceModel {
                field: None,
                subgrid_sigma2: sigma2,
                resolved_sigma2: 0.0,
            };
            let to_sun = DVec3::new(zen.to_radians().sin(), 0.0, zen.to_radians().cos());
            let total = cos_weighted_over_hemisphere(1600, 400, |up| {
                let g = s.sun_through(0.0, 0.0, up, to_sun, n_w);
                assert!(g.is_finite() && g >= 0.0);
                g
            });
            let mu_s = zen.to_radians().cos();
            let t = 1.0 - crate::optics::fresnel::reflectance(mu_s, 1.0, n_w);
            assert!(
                (total / (t * mu_s) - 1.0).abs() < 0.03,
                "σ² {sigma2}, θ {zen}: transmitted {total}, (1 − R) cos θ {}",
                t * mu_s
            );
        }
        // A mirror has no next-event glint (the disk is seen in the reflected ray).
        let flat = SurfaceModel {
            field: None,
            subgrid_sigma2: 0.0,
            resolved_sigma2: 0.0,
        };
        assert_eq!(flat.glint(0.0, 0.0, -DVec3::Z, DVec3::Z, n_w), 0.0);
    }
}
