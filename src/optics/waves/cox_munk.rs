//! Sub-grid surface roughness: Cox–Munk slope statistics and the microfacet
//! BRDF/BTDF of a wind-roughened air/water interface.
//!
//! Slope statistics: C. Cox, W. Munk, "Measurement of the roughness of the sea
//! surface from photographs of the sun's glitter", J. Opt. Soc. Am. 44, 838–850
//! (1954): for a clean surface the total mean square slope is
//! σ² = σ_u² + σ_c² = 0.003 + 5.12e-3 U (±0.004), U the wind at 12.5 m in m/s
//! (measured for 1–14 m/s). Here the slopes are isotropic Gaussian,
//! p(zₓ, z_y) = exp(−(zₓ² + z_y²)/σ²)/(π σ²), the usual simplification (e.g.
//! Mobley 1994, *Light and Water*, §4.3). When a height field resolves part of
//! the slope spectrum, the microfacets carry only the remainder,
//! σ²_sub = max(0, σ²_CM − σ²_resolved), so the total matches Cox–Munk.
//!
//! Microfacets: a Gaussian slope distribution is the Beckmann normal distribution
//! with α² = σ² (P. Beckmann, A. Spizzichino, *The Scattering of Electromagnetic
//! Waves from Rough Surfaces*, 1963), D(m) = exp(−tan²θₘ/σ²)/(π σ² cos⁴θₘ), with
//! ∫ D(m) cos θₘ dω = 1. Shadowing–masking is Smith's, with the closed form
//! Λ(a) = (erf(a) − 1)/2 + e^{−a²}/(2a√π), a = 1/(σ tan θ). The BRDF and BTDF are
//! those of B. Walter, S. R. Marschner, H. Li, K. E. Torrance, "Microfacet models
//! for refraction through rough surfaces", EGSR 2007 (Eqs. 20–21), with the
//! unpolarised Fresnel factor of [`crate::optics::fresnel`].
//!
//! Local frame: z is the mean surface normal (up, into the air), directions point
//! away from the surface (ωᵢ toward where the light came from). The medium above
//! has index `n_above`, below `n_below`. σ² = 0 is a flat facet: D is a delta,
//! so `bsdf` returns 0 and `sample_facet` returns the flat normal with weight 1.

use crate::optics::fresnel::{self, reflectance};
use crate::optics::special::erf;
use glam::DVec3;
use std::f64::consts::PI;

/// Cox & Munk (1954) clean-surface total mean square slope, σ² = 0.003 + 5.12e-3 U
/// (U at 12.5 m, m/s; negative or NaN wind is taken as 0).
pub fn cox_munk_slope_variance(wind_mps: f64) -> f64 {
    let u = if wind_mps > 0.0 { wind_mps } else { 0.0 };
    0.003 + 5.12e-3 * u
}

/// The slope variance the microfacets must carry when a height field already
/// resolves `resolved` of it: max(0, σ²_CM(U) − resolved).
pub fn subgrid_slope_variance(wind_mps: f64, resolved: f64) -> f64 {
    let r = if resolved > 0.0 { resolved } else { 0.0 };
    (cox_munk_slope_variance(wind_mps) - r).max(0.0)
}

/// Isotropic Gaussian slope density p(zₓ, z_y), per unit slope².
pub fn slope_pdf(zx: f64, zy: f64, sigma2: f64) -> f64 {
    if !(sigma2 > 0.0) {
        return 0.0;
    }
    (-(zx * zx + zy * zy) / sigma2).exp() / (PI * sigma2)
}

/// Beckmann normal distribution D(m), 1/sr, for a facet normal m (unit, in the
/// local frame); 0 for m below the horizon or σ² ≤ 0.
pub fn beckmann_d(m: DVec3, sigma2: f64) -> f64 {
    let c = m.z;
    if !(c > 0.0) || !(sigma2 > 0.0) {
        return 0.0;
    }
    let c2 = c * c;
    let tan2 = ((1.0 - c2) / c2).max(0.0);
    (-tan2 / sigma2).exp() / (PI * sigma2 * c2 * c2)
}

/// Smith's Λ for the Beckmann distribution, direction w (unit, either
/// hemisphere: only |w_z| matters).
pub fn smith_lambda(w: DVec3, sigma2: f64) -> f64 {
    let c = w.z.abs().min(1.0);
    if !(sigma2 > 0.0) || c >= 1.0 {
        return 0.0;
    }
    if c <= 0.0 {
        return f64::INFINITY;
    }
    let tan = (1.0 - c * c).sqrt() / c;
    let a = 1.0 / (sigma2.sqrt() * tan);
    if a > 26.0 {
        return 0.0; // e^{−a²} underflows; Λ < 1e-295
    }
    ((erf(a) - 1.0) / 2.0 + (-a * a).exp() / (2.0 * a * PI.sqrt())).max(0.0)
}

/// Smith's masking G₁(w, m) = χ⁺((w·m)/(w·z)) / (1 + Λ(w)).
pub fn smith_g1(w: DVec3, m: DVec3, sigma2: f64) -> f64 {
    if w.dot(m) * w.z <= 0.0 {
        return 0.0;
    }
    1.0 / (1.0 + smith_lambda(w, sigma2))
}

/// Samples a facet normal with density D(m) cos θₘ (per unit solid angle):
/// |slope|² = −σ² ln(1 − u₁) (exponential, the Gaussian's radial law) at
/// azimuth 2π u₂. Inputs are clamped to [0, 1); σ² ≤ 0 gives +z.
pub fn sample_normal(u1: f64, u2: f64, sigma2: f64) -> DVec3 {
    if !(sigma2 > 0.0) {
        return DVec3::Z;
    }
    let u1 = if u1.is_nan() {
        0.5
    } else {
        u1.clamp(0.0, 1.0 - 1e-16)
    };
    let u2 = if u2.is_finite() {
        u2.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let tan2 = -sigma2 * (-u1).ln_1p();
    let cos = 1.0 / (1.0 + tan2).sqrt();
    let sin = (tan2 / (1.0 + tan2)).sqrt();
    let phi = 2.0 * PI * u2;
    DVec3::new(sin * phi.cos(), sin * phi.sin(), cos)
}

/// Density of [`sample_normal`], D(m) cos θₘ, per unit solid angle.
pub fn normal_pdf(m: DVec3, sigma2: f64) -> f64 {
    beckmann_d(m, sigma2) * m.z.max(0.0)
}

/// One sampled facet interaction of light arriving from direction ωᵢ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FacetSample {
    /// Facet normal (oriented into the incident medium).
    pub normal: DVec3,
    /// Estimator weight |ωᵢ·m| G₁(ωᵢ) / (|ωᵢ·z| |m·z|): the facet's share of the
    /// projected area the ray sees; its expectation over sampled normals is 1.
    /// 0 when the sampled facet faces away from the ray.
    pub weight: f64,
    /// Fresnel reflectance of the facet (1 beyond the critical angle).
    pub reflectance: f64,
    /// Mirror direction about the facet (pointing away from the surface).
    pub reflected: DVec3,
    /// Refracted direction, None for total internal reflection.
    pub transmitted: Option<DVec3>,
    /// Smith G₁ of the reflected and transmitted directions (outgoing masking;
    /// multiply the weight by it for single-scattering energy accounting).
    pub g1_reflected: f64,
    pub g1_transmitted: f64,
}

/// Samples the facet that a ray arriving from ωᵢ (unit, pointing away from the
/// surface, either hemisphere) meets, with Fresnel reflectance and the reflected
/// and refracted directions. `n_above`/`n_below` are the indices on the +z and −z
/// sides. The reflected share of the weight is `weight · reflectance`, the
/// transmitted `weight · (1 − reflectance)`: they add up to the weight, whose
/// mean is 1.
pub fn sample_facet(
    wi: DVec3,
    u1: f64,
    u2: f64,
    sigma2: f64,
    n_above: f64,
    n_below: f64,
) -> FacetSample {
    // Work with the incident side up.
    let flip = wi.z < 0.0;
    let s = if flip { -1.0 } else { 1.0 };
    let w = DVec3::new(wi.x, wi.y, wi.z * s);
    let (n_i, n_t) = if flip {
        (n_below, n_above)
    } else {
        (n_above, n_below)
    };
    let m = sample_normal(u1, u2, sigma2);
    let cos_im = w.dot(m);
    let unflip = |v: DVec3| DVec3::new(v.x, v.y, v.z * s);
    let reflected = fresnel::reflect(-w, m);
    if cos_im <= 0.0 || w.z <= 0.0 {
        return FacetSample {
            normal: unflip(m),
            weight: 0.0,
            reflectance: 1.0,
            reflected: unflip(reflected),
            transmitted: None,
            g1_reflected: 0.0,
            g1_transmitted: 0.0,
        };
    }
    let weight = cos_im * smith_g1(w, m, sigma2) / (w.z * m.z);
    let r = reflectance(cos_im, n_i, n_t);
    let transmitted = fresnel::refract(-w, m, n_i, n_t);
    let g1r = if sigma2 > 0.0 {
        smith_g1(reflected, m, sigma2)
    } else {
        1.0
    };
    let g1t = match transmitted {
        Some(t) if sigma2 > 0.0 => smith_g1(t, m, sigma2),
        Some(_) => 1.0,
        None => 0.0,
    };
    FacetSample {
        normal: unflip(m),
        weight: if sigma2 > 0.0 { weight } else { 1.0 },
        reflectance: r,
        reflected: unflip(reflected),
        transmitted: transmitted.map(unflip),
        g1_reflected: g1r,
        g1_transmitted: g1t,
    }
}

/// The rough-interface BSDF f(ωᵢ, ωₒ), 1/sr, for radiance: the BRDF when ωᵢ and
/// ωₒ are on the same side, the BTDF (with its (nₒ/nᵢ)²-carrying Jacobian) when
/// they are on opposite sides (Walter et al. 2007, Eqs. 20–21). Energy: for each
/// ωᵢ, ∫ f |cos θₒ| dωₒ ≤ 1. Zero for σ² ≤ 0 (a delta) or grazing directions.
pub fn bsdf(wi: DVec3, wo: DVec3, sigma2: f64, n_above: f64, n_below: f64) -> f64 {
    if !(sigma2 > 0.0) || wi.z == 0.0 || wo.z == 0.0 {
        return 0.0;
    }
    let flip = wi.z < 0.0;
    let s = if flip { -1.0 } else { 1.0 };
    let i = DVec3::new(wi.x, wi.y, wi.z * s);
    let o = DVec3::new(wo.x, wo.y, wo.z * s);
    let (n_i, n_o) = if flip {
        (n_below, n_above)
    } else {
        (n_above, n_below)
    };
    if o.z > 0.0 {
        // Reflection.
        let Some(h) = (i + o).try_normalize() else {
            return 0.0;
        };
        let d = beckmann_d(h, sigma2);
        if d == 0.0 {
            return 0.0;
        }
        let f = reflectance(i.dot(h), n_i, n_o);
        let g = smith_g1(i, h, sigma2) * smith_g1(o, h, sigma2);
        f * d * g / (4.0 * i.z * o.z)
    } else {
        // Transmission: h_t = −(nᵢ i + nₒ o), oriented up.
        let Some(mut h) = (-(n_i * i + n_o * o)).try_normalize() else {
            return 0.0;
        };
        if h.z < 0.0 {
            h = -h;
        }
        let (ih, oh) = (i.dot(h), o.dot(h));
        if ih <= 0.0 || oh >= 0.0 {
            return 0.0; // not a refraction geometry
        }
        let d = beckmann_d(h, sigma2);
        if d == 0.0 {
            return 0.0;
        }
        let f = reflectance(ih, n_i, n_o);
        let g = smith_g1(i, h, sigma2) * smith_g1(o, h, sigma2);
        let den = n_i * ih + n_o * oh;
        (ih * oh).abs() / (i.z * o.z).abs() * n_o * n_o * (1.0 - f) * d * g / (den * den)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics::testutil::{Rng, simpson};

    const NW: f64 = 1.34;

    #[test]
    fn cox_munk_total_is_split_between_grid_and_facets() {
        for u in [0.0, 2.0, 5.0, 10.0, 14.0] {
            let total = 0.003 + 5.12e-3 * u; // Cox & Munk (1954)
            assert!((cox_munk_slope_variance(u) - total).abs() < 1e-15);
            for resolved in [0.0, 0.3 * total, total] {
                let sub = subgrid_slope_variance(u, resolved);
                assert!((sub + resolved - total).abs() < 1e-15);
            }
            assert_eq!(subgrid_slope_variance(u, 2.0 * total), 0.0);
        }
        assert_eq!(cox_munk_slope_variance(-3.0), 0.003);
    }

    #[test]
    fn resolved_plus_subgrid_equals_cox_munk_for_a_synthesised_sea() {
        use super::super::{DirectionalSpectrum, FrequencySpectrum, Spreading, WaveField};
        let u = 10.0;
        let j = FrequencySpectrum::jonswap(u, 100e3, 3.3).unwrap();
        let spec = DirectionalSpectrum::new(
            j.clone(),
            Spreading::Mitsuyasu {
                omega_p: j.omega_peak(),
                wind_mps: u,
            },
            0.0,
            None,
        );
        let f = WaveField::synthesize(&spec, [500.0, 500.0], [128, 128], 5).unwrap();
        let resolved = f.slope_variance(); // measured on the grid
        let total = 0.003 + 5.12e-3 * u;
        assert!(resolved > 0.0 && resolved < total, "resolved {resolved}");
        let sub = subgrid_slope_variance(u, f.resolved_slope_variance());
        assert!((sub + resolved - total).abs() < 1e-9 * total);
    }

    #[test]
    fn gaussian_slopes_and_beckmann_are_normalised() {
        for s2 in [0.003, 0.02, 0.2] {
            // ∫∫ p dzₓ dz_y = 1 and ⟨zₓ² + z_y²⟩ = σ² (polar, Simpson).
            let r_max = 12.0 * f64::sqrt(s2);
            let norm = simpson(|r| 2.0 * PI * r * slope_pdf(r, 0.0, s2), 0.0, r_max, 4000);
            let msq = simpson(
                |r| 2.0 * PI * r.powi(3) * slope_pdf(r, 0.0, s2),
                0.0,
                r_max,
                4000,
            );
            assert!((norm - 1.0).abs() < 1e-10 && (msq / s2 - 1.0).abs() < 1e-9);
            // ∫ D(m) cos θ dω = 1 over the hemisphere.
            let d = simpson(
                |t| {
                    let m = DVec3::new(t.sin(), 0.0, t.cos());
                    2.0 * PI * beckmann_d(m, s2) * t.cos() * t.sin()
                },
                0.0,
                0.5 * PI,
                20_000,
            );
            assert!((d - 1.0).abs() < 1e-8, "σ² {s2}: {d}");
            // Projected-area identity behind Smith's Λ: ∫ D max(0, w·m) dω = (1+Λ) w_z.
            for th in [0.3f64, 1.0, 1.4] {
                let w = DVec3::new(th.sin(), 0.0, th.cos());
                let lhs = simpson(
                    |t| {
                        simpson(
                            |p| {
                                let m = DVec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos());
                                beckmann_d(m, s2) * w.dot(m).max(0.0) * t.sin()
                            },
                            0.0,
                            2.0 * PI,
                            400,
                        )
                    },
                    0.0,
                    0.5 * PI,
                    2000,
                );
                let rhs = (1.0 + smith_lambda(w, s2)) * w.z;
                assert!(
                    (lhs / rhs - 1.0).abs() < 1e-5,
                    "σ² {s2} θ {th}: {lhs} vs {rhs}"
                );
            }
        }
    }

    #[test]
    fn sampled_normals_follow_d_cos() {
        // Sample tan²θ histogram against the exponential law of the slopes.
        let s2 = 0.05;
        let mut rng = Rng(21);
        let n = 100_000;
        let mut below = [0usize; 4];
        let qs = [0.5 * s2, s2, 2.0 * s2, 4.0 * s2];
        for _ in 0..n {
            let m = sample_normal(rng.uniform(), rng.uniform(), s2);
            assert!((m.length() - 1.0).abs() < 1e-12 && m.z > 0.0);
            let t2 = (1.0 - m.z * m.z) / (m.z * m.z);
            for (k, q) in qs.iter().enumerate() {
                if t2 <= *q {
                    below[k] += 1;
                }
            }
        }
        for (k, q) in qs.iter().enumerate() {
            let p = 1.0 - (-q / s2).exp();
            let f = below[k] as f64 / n as f64;
            assert!(
                (f - p).abs() < 4.0 * (p * (1.0 - p) / n as f64).sqrt(),
                "{q}: {f} vs {p}"
            );
        }
        assert_eq!(sample_normal(0.3, 0.3, 0.0), DVec3::Z);
        assert!(sample_normal(1.0, 1.0, 0.1).z > 0.0);
    }

    fn dir(theta: f64) -> DVec3 {
        DVec3::new(theta.sin(), 0.0, theta.cos())
    }

    #[test]
    fn facet_weights_average_to_one_and_split_into_r_and_t() {
        let mut rng = Rng(33);
        for s2 in [0.01, 0.05, 0.2] {
            for deg in [0.0f64, 30.0, 60.0, 80.0] {
                for (n_above, n_below, from_below) in [(1.0, NW, false), (1.0, NW, true)] {
                    let mut wi = dir(deg.to_radians());
                    if from_below {
                        wi.z = -wi.z;
                    }
                    let n = 40_000;
                    let (mut s, mut s2m) = (0.0, 0.0);
                    for _ in 0..n {
                        let f =
                            sample_facet(wi, rng.uniform(), rng.uniform(), s2, n_above, n_below);
                        let r = f.weight * f.reflectance;
                        let t = f.weight * (1.0 - f.reflectance);
                        assert!((r + t - f.weight).abs() < 1e-12);
                        if f.transmitted.is_none() {
                            assert!(t.abs() < 1e-15);
                        }
                        s += f.weight;
                        s2m += f.weight * f.weight;
                    }
                    let mean = s / n as f64;
                    let sd = ((s2m / n as f64 - mean * mean) / n as f64).sqrt();
                    assert!(
                        (mean - 1.0).abs() < 5.0 * sd + 1e-3,
                        "σ² {s2} θ {deg} below {from_below}: ⟨w⟩ = {mean} ± {sd}"
                    );
                }
            }
        }
    }

    #[test]
    fn nearly_flat_surface_reflects_the_flat_fresnel_value() {
        let mut rng = Rng(8);
        let n = 50_000;
        let flat = ((1.0 - NW) / (1.0 + NW)).powi(2);
        let mut r = 0.0;
        for _ in 0..n {
            let f = sample_facet(DVec3::Z, rng.uniform(), rng.uniform(), 1e-4, 1.0, NW);
            r += f.weight * f.reflectance * f.g1_reflected;
        }
        let r = r / n as f64;
        assert!((r / flat - 1.0).abs() < 0.01, "R = {r}, flat {flat}");
        // σ² = 0: exactly flat.
        let f = sample_facet(dir(0.5), 0.3, 0.7, 0.0, 1.0, NW);
        assert_eq!(f.weight, 1.0);
        assert!((f.reflectance - reflectance(0.5f64.cos(), 1.0, NW)).abs() < 1e-15);
    }

    /// ∫ f |cos θₒ| dωₒ over reflection and transmission, on a (θ, φ) grid.
    fn albedo_by_quadrature(wi: DVec3, s2: f64, n_above: f64, n_below: f64) -> (f64, f64) {
        let (nt, np) = (1600, 400);
        let (mut r, mut t) = (0.0, 0.0);
        let dt = PI / nt as f64;
        let dp = 2.0 * PI / np as f64;
        for a in 0..nt {
            let th = (a as f64 + 0.5) * dt;
            for b in 0..np {
                let ph = (b as f64 + 0.5) * dp;
                let wo = DVec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
                let v = bsdf(wi, wo, s2, n_above, n_below) * wo.z.abs() * th.sin() * dt * dp;
                if (wo.z > 0.0) == (wi.z > 0.0) {
                    r += v;
                } else {
                    t += v;
                }
            }
        }
        (r, t)
    }

    #[test]
    fn bsdf_integrates_to_the_sampled_energy() {
        // The evaluated BRDF/BTDF and the facet sampler describe the same surface:
        // ∫ f_r |cos| dω = E[w F G₁(o_r)], ∫ f_t |cos| dω = E[w (1−F) G₁(o_t)],
        // both below 1 (single scattering loses only the masked part).
        let s2 = 0.05;
        let mut rng = Rng(99);
        for (wi, n_above, n_below) in [
            (dir(0.0), 1.0, NW),
            (dir(50f64.to_radians()), 1.0, NW),
            (-dir(20f64.to_radians()), 1.0, NW),
        ] {
            let (qr, qt) = albedo_by_quadrature(wi, s2, n_above, n_below);
            let n = 200_000;
            let (mut mr, mut mt) = (0.0, 0.0);
            for _ in 0..n {
                let f = sample_facet(wi, rng.uniform(), rng.uniform(), s2, n_above, n_below);
                mr += f.weight * f.reflectance * f.g1_reflected;
                mt += f.weight * (1.0 - f.reflectance) * f.g1_transmitted;
            }
            let (mr, mt) = (mr / n as f64, mt / n as f64);
            assert!(qr + qt <= 1.0 + 1e-3, "energy {}", qr + qt);
            assert!(
                (qr / mr - 1.0).abs() < 0.03,
                "{wi:?}: R quad {qr} vs MC {mr}"
            );
            assert!(
                (qt / mt - 1.0).abs() < 0.01,
                "{wi:?}: T quad {qt} vs MC {mt}"
            );
            // Close to the flat-surface Fresnel split at moderate roughness.
            let flat_t = 1.0
                - reflectance(
                    wi.z.abs(),
                    if wi.z > 0.0 { n_above } else { n_below },
                    if wi.z > 0.0 { n_below } else { n_above },
                );
            assert!((qt - flat_t).abs() < 0.05, "T {qt} vs flat {flat_t}");
        }
    }
}
