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
    /// Directions after reflection/refraction; None when it would not leave
    /// to the proper side (multiple facet bounces, not modelled).
    pub reflected: Option<DVec3>,
    pub transmitted: Option<DVec3>,
}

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
        Crossing {
            weight: w_macro * fs.weight,
            reflectance: fs.reflectance,
            reflected,
            transmitted,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
