//! The sky dome as equal-solid-angle homogeneous quads (Goodenough et al. 2006:
//! each quad is a photon source weighted by its flux, sampled by the sphere-
//! section sampler μ = μ₁(1−ξ₁) + μ₂ξ₁, φ = φ₁ + (φ₂−φ₁)ξ₂).
//!
//! Geometry: `rings` zenith rings equally spaced in μ = cos θ over [0, 1] and
//! `sectors` equal azimuth sectors, so every quad subtends 2π/(rings·sectors) sr.
//! Ring 0 touches the zenith. The azimuth φ of a quad is the paper's (and the
//! world frame's): measured from +x (east) counter-clockwise toward +y (north),
//! direction ω = (sin θ cos φ, sin θ sin φ, cos θ). A compass azimuth A
//! (clockwise from north, the IR's sun azimuth) is φ = 90° − A.
//!
//! Per quad the dome stores the mean radiance factor ⟨L⟩/L₀ and the
//! horizontal-irradiance factor ∫ (L/L₀) cos θ dΩ. In every model **L₀ is the
//! zenith radiance**:
//! - uniform: L = L₀ (E = π L₀), exact;
//! - cardioidal: L = L₀ (1 + 2 cos θ)/3 (so L = L₀ at the zenith and L₀/3 at the
//!   horizon; E = (7π/9) L₀), exact (polynomial in μ);
//! - CIE clear: the CIE standard general sky type 12, "CIE standard clear sky,
//!   low luminance turbidity" (ISO 15469:2004 / CIE S 011/E:2003), relative to
//!   the zenith, L/L_z = f(χ) φ(Z) / (f(Z_s) φ(0)) with gradation
//!   φ(Z) = 1 + a exp(b / cos Z) and indicatrix
//!   f(χ) = 1 + c [exp(dχ) − exp(dπ/2)] + e cos²χ, a = −1, b = −0.32, c = 10,
//!   d = −3, e = 0.45, χ the angle to the sun. Integrated by tensor Gauss–Legendre
//!   (4×4) on sub-cells refined to ≤ 2° (≤ 0.25° within 5° of the sun, where the
//!   indicatrix has a cusp). The model needs the sun above the horizon.

use crate::optics::special::gauss_legendre;
use crate::scene::ir::SkyModel;
use glam::DVec3;
use std::f64::consts::{FRAC_PI_2, PI};

/// CIE S 011/E:2003 type 12 parameters (gradation a, b; indicatrix c, d, e).
pub const CIE_CLEAR_12: [f64; 5] = [-1.0, -0.32, 10.0, -3.0, 0.45];
/// Largest number of quads accepted.
pub const MAX_QUADS: usize = 1 << 20;

/// CIE gradation φ(Z) of type 12.
fn gradation(cos_z: f64) -> f64 {
    let [a, b, ..] = CIE_CLEAR_12;
    if cos_z <= 0.0 {
        1.0
    } else {
        1.0 + a * (b / cos_z).exp()
    }
}

/// CIE indicatrix f(χ) of type 12.
fn indicatrix(chi: f64) -> f64 {
    let [_, _, c, d, e] = CIE_CLEAR_12;
    let cc = chi.cos();
    1.0 + c * ((d * chi).exp() - (d * FRAC_PI_2).exp()) + e * cc * cc
}

/// CIE type-12 radiance relative to the zenith for a sky point at zenith angle
/// `z` and angular distance `chi` from the sun at zenith angle `zs` (radians).
pub fn cie_clear_relative(z: f64, chi: f64, zs: f64) -> f64 {
    indicatrix(chi) * gradation(z.cos()) / (indicatrix(zs) * gradation(1.0))
}

/// Radiance relative to L0 of a tabulated sky at zenith angle `theta_deg`:
/// linear interpolation in angle, the end values held beyond the table.
pub fn tabulated_relative(zenith_deg: &[f64], relative: &[f64], theta_deg: f64) -> f64 {
    let n = zenith_deg.len().min(relative.len());
    if n == 0 {
        return 0.0;
    }
    if theta_deg <= zenith_deg[0] || n == 1 {
        return relative[0].max(0.0);
    }
    if theta_deg >= zenith_deg[n - 1] {
        return relative[n - 1].max(0.0);
    }
    let i = zenith_deg[..n]
        .partition_point(|z| *z <= theta_deg)
        .clamp(1, n - 1);
    let (z0, z1) = (zenith_deg[i - 1], zenith_deg[i]);
    let f = (theta_deg - z0) / (z1 - z0);
    (relative[i - 1] * (1.0 - f) + relative[i] * f).max(0.0)
}

/// (∫ R dμ, ∫ R μ dμ) × Δφ over a ring of a tabulated sky, by composite
/// 4-point Gauss–Legendre in μ (64 panels per ring).
fn integrate_tabulated(zen: &[f64], rel: &[f64], mu_lo: f64, mu_hi: f64, dphi: f64) -> (f64, f64) {
    let (xs, ws) = gauss_legendre(4);
    let panels = 64;
    let (mut l, mut e) = (0.0, 0.0);
    for p in 0..panels {
        let a = mu_lo + (mu_hi - mu_lo) * p as f64 / panels as f64;
        let b = mu_lo + (mu_hi - mu_lo) * (p + 1) as f64 / panels as f64;
        for (x, w) in xs.iter().zip(&ws) {
            let mu = 0.5 * (a + b) + 0.5 * (b - a) * x;
            let r = tabulated_relative(zen, rel, mu.clamp(-1.0, 1.0).acos().to_degrees());
            l += 0.5 * (b - a) * w * r;
            e += 0.5 * (b - a) * w * r * mu;
        }
    }
    (l * dphi, e * dphi)
}

/// One homogeneous quad of the dome.
#[derive(Clone, Debug, PartialEq)]
pub struct SkyQuad {
    pub ring: usize,
    pub sector: usize,
    /// μ range (μ_lo < μ_hi), μ = cos θ.
    pub mu_lo: f64,
    pub mu_hi: f64,
    /// Azimuth range, radians from +x counter-clockwise.
    pub phi_lo: f64,
    pub phi_hi: f64,
    /// Solid angle, sr: (μ_hi − μ_lo)(φ_hi − φ_lo).
    pub solid_angle: f64,
    /// Mean radiance over the quad / L₀.
    pub radiance_factor: f64,
    /// ∫ (L/L₀) cos θ dΩ over the quad, sr.
    pub irradiance_factor: f64,
}

impl SkyQuad {
    /// The paper's sphere-section sampler: a direction uniformly distributed in
    /// solid angle over the quad (inputs clamped to [0, 1]).
    pub fn sample_direction(&self, u1: f64, u2: f64) -> DVec3 {
        let (u1, u2) = (clamp01(u1), clamp01(u2));
        let mu = self.mu_lo * (1.0 - u1) + self.mu_hi * u1;
        let phi = self.phi_lo + (self.phi_hi - self.phi_lo) * u2;
        let s = ((1.0 - mu) * (1.0 + mu)).max(0.0).sqrt();
        DVec3::new(s * phi.cos(), s * phi.sin(), mu)
    }
}

fn clamp01(u: f64) -> f64 {
    if u.is_nan() { 0.5 } else { u.clamp(0.0, 1.0) }
}

/// The dome of quads for one sky model and sun position.
#[derive(Clone, Debug, PartialEq)]
pub struct SkyDome {
    pub rings: usize,
    pub sectors: usize,
    pub quads: Vec<SkyQuad>,
}

struct Cie {
    sun: DVec3,
    zs: f64,
}

impl Cie {
    fn rel(&self, mu: f64, phi: f64) -> f64 {
        let s = ((1.0 - mu) * (1.0 + mu)).max(0.0).sqrt();
        let d = DVec3::new(s * phi.cos(), s * phi.sin(), mu);
        let chi = d.dot(self.sun).clamp(-1.0, 1.0).acos();
        cie_clear_relative(mu.clamp(-1.0, 1.0).acos(), chi, self.zs)
    }

    /// (∫ L/L₀ dΩ, ∫ L/L₀ μ dΩ) over a (μ, φ) cell, refined near the sun.
    fn integrate(
        &self,
        mu0: f64,
        mu1: f64,
        p0: f64,
        p1: f64,
        gl: &(Vec<f64>, Vec<f64>),
        depth: u32,
    ) -> (f64, f64) {
        let (th0, th1) = (mu1.clamp(-1.0, 1.0).acos(), mu0.clamp(-1.0, 1.0).acos());
        let ext_t = th1 - th0;
        let ext_p = (p1 - p0) * th1.sin();
        // Angular distance from the cell centre to the sun.
        let (mc, pc) = (0.5 * (mu0 + mu1), 0.5 * (p0 + p1));
        let s = ((1.0 - mc) * (1.0 + mc)).max(0.0).sqrt();
        let centre = DVec3::new(s * pc.cos(), s * pc.sin(), mc);
        let dist = centre.dot(self.sun).clamp(-1.0, 1.0).acos();
        let target = if dist < 5f64.to_radians() + ext_t.max(ext_p) {
            0.25f64.to_radians()
        } else {
            2f64.to_radians()
        };
        // Split only along the directions that are too wide (near the zenith the
        // cells are narrow in φ already), so the refinement stays local.
        let split_t = ext_t > target && depth < 24;
        let split_p = ext_p > target && depth < 24;
        if split_t || split_p {
            let mus: &[(f64, f64)] = if split_t {
                &[(mu0, mc), (mc, mu1)]
            } else {
                &[(mu0, mu1)]
            };
            let phis: &[(f64, f64)] = if split_p {
                &[(p0, pc), (pc, p1)]
            } else {
                &[(p0, p1)]
            };
            let mut acc = (0.0, 0.0);
            for &(a, b) in mus {
                for &(c, d) in phis {
                    let r = self.integrate(a, b, c, d, gl, depth + 1);
                    acc.0 += r.0;
                    acc.1 += r.1;
                }
            }
            return acc;
        }
        let (x, w) = gl;
        let (hm, hp) = (0.5 * (mu1 - mu0), 0.5 * (p1 - p0));
        let (mut l, mut e) = (0.0, 0.0);
        for (xi, wi) in x.iter().zip(w) {
            let mu = mc + hm * xi;
            for (xj, wj) in x.iter().zip(w) {
                let v = wi * wj * self.rel(mu, pc + hp * xj);
                l += v;
                e += v * mu;
            }
        }
        (l * hm * hp, e * hm * hp)
    }
}

impl SkyDome {
    /// Builds the dome. `sun_zenith_deg` and `sun_azimuth_deg` (compass, clockwise
    /// from north) are used by the CIE model only. Errors for zero rings or
    /// sectors, more than [`MAX_QUADS`] quads, non-finite sun angles with the CIE
    /// model, or a CIE sky with the sun below the horizon (zenith > 90°).
    pub fn new(
        model: &SkyModel,
        rings: usize,
        sectors: usize,
        sun_zenith_deg: f64,
        sun_azimuth_deg: f64,
    ) -> Result<SkyDome, String> {
        if rings == 0 || sectors == 0 {
            return Err(format!(
                "sky dome needs at least one ring and one sector, got {rings} × {sectors}"
            ));
        }
        if rings.checked_mul(sectors).is_none_or(|n| n > MAX_QUADS) {
            return Err(format!(
                "sky dome {rings} × {sectors} exceeds {MAX_QUADS} quads"
            ));
        }
        let cie = match model {
            SkyModel::CieClear => {
                if !(sun_zenith_deg.is_finite() && sun_azimuth_deg.is_finite()) {
                    return Err("CIE clear sky needs a finite sun position".into());
                }
                if !(0.0..=90.0).contains(&sun_zenith_deg) {
                    return Err(format!(
                        "CIE clear sky needs the sun above the horizon (zenith {sun_zenith_deg}° is not in [0°, 90°])"
                    ));
                }
                let zs = sun_zenith_deg.to_radians();
                let ps = (90.0 - sun_azimuth_deg).to_radians();
                Some(Cie {
                    sun: DVec3::new(zs.sin() * ps.cos(), zs.sin() * ps.sin(), zs.cos()),
                    zs,
                })
            }
            _ => None,
        };
        let gl = gauss_legendre(4);
        let dphi = 2.0 * PI / sectors as f64;
        let mut quads = Vec::with_capacity(rings * sectors);
        for r in 0..rings {
            let mu_hi = 1.0 - r as f64 / rings as f64;
            let mu_lo = 1.0 - (r + 1) as f64 / rings as f64;
            for s in 0..sectors {
                let phi_lo = dphi * s as f64;
                let phi_hi = dphi * (s + 1) as f64;
                let omega = (mu_hi - mu_lo) * (phi_hi - phi_lo);
                let (l, e) = match model {
                    SkyModel::Uniform => (omega, 0.5 * (mu_hi * mu_hi - mu_lo * mu_lo) * dphi),
                    SkyModel::Cardioidal => {
                        // ∫(1+2μ)/3 dμ = (μ + μ²)/3; ∫(1+2μ)μ/3 dμ = (μ²/2 + 2μ³/3)/3.
                        let p = |m: f64| (m + m * m) / 3.0;
                        let q = |m: f64| (m * m / 2.0 + 2.0 * m * m * m / 3.0) / 3.0;
                        ((p(mu_hi) - p(mu_lo)) * dphi, (q(mu_hi) - q(mu_lo)) * dphi)
                    }
                    SkyModel::CieClear => match &cie {
                        Some(c) => c.integrate(mu_lo, mu_hi, phi_lo, phi_hi, &gl, 0),
                        None => (0.0, 0.0),
                    },
                    SkyModel::Tabulated {
                        zenith_deg,
                        relative,
                    } => integrate_tabulated(zenith_deg, relative, mu_lo, mu_hi, dphi),
                };
                quads.push(SkyQuad {
                    ring: r,
                    sector: s,
                    mu_lo,
                    mu_hi,
                    phi_lo,
                    phi_hi,
                    solid_angle: omega,
                    radiance_factor: l / omega,
                    irradiance_factor: e,
                });
            }
        }
        Ok(SkyDome {
            rings,
            sectors,
            quads,
        })
    }

    /// Horizontal irradiance of the whole sky / L₀ = Σ irradiance factors, sr.
    pub fn total_irradiance_factor(&self) -> f64 {
        self.quads.iter().map(|q| q.irradiance_factor).sum()
    }

    /// Index into `quads` of the quad containing the (upward) direction `d`;
    /// None below the horizon (d.z < 0) or for a zero/non-finite vector.
    pub fn quad_of(&self, d: DVec3) -> Option<usize> {
        let d = d.try_normalize()?;
        if d.z < 0.0 {
            return None;
        }
        let r = (((1.0 - d.z) * self.rings as f64).floor() as usize).min(self.rings - 1);
        let phi = d.y.atan2(d.x).rem_euclid(2.0 * PI);
        let s = ((phi / (2.0 * PI) * self.sectors as f64).floor() as usize).min(self.sectors - 1);
        Some(r * self.sectors + s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics::testutil::{Rng, simpson};

    #[test]
    fn tabulated_sky_integrates_like_the_models_it_tabulates() {
        // A constant table is the uniform sky: E = π L0 for any quads.
        let flat = SkyModel::Tabulated {
            zenith_deg: vec![0.0, 90.0],
            relative: vec![1.0, 1.0],
        };
        let d = SkyDome::new(&flat, 5, 3, 0.0, 0.0).unwrap();
        assert!((d.total_irradiance_factor() - PI).abs() < 1e-12);
        // The cardioidal law sampled every 0.5°: E → 7π/9 (linear interpolation error ~1e-5).
        let z: Vec<f64> = (0..=180).map(|i| i as f64 * 0.5).collect();
        let r: Vec<f64> = z
            .iter()
            .map(|t: &f64| (1.0 + 2.0 * t.to_radians().cos()) / 3.0)
            .collect();
        let d = SkyDome::new(
            &SkyModel::Tabulated {
                zenith_deg: z,
                relative: r,
            },
            8,
            16,
            0.0,
            0.0,
        )
        .unwrap();
        assert!(
            (d.total_irradiance_factor() - 7.0 * PI / 9.0).abs() < 1e-4,
            "{}",
            d.total_irradiance_factor()
        );
    }

    #[test]
    fn uniform_sky_gives_pi_l_for_any_quad_counts() {
        for (r, s) in [(1, 1), (1, 5), (3, 7), (8, 16), (20, 33), (64, 128)] {
            let d = SkyDome::new(&SkyModel::Uniform, r, s, 0.0, 0.0).unwrap();
            assert_eq!(d.quads.len(), r * s);
            let e = d.total_irradiance_factor();
            assert!((e - PI).abs() < 1e-12, "{r}×{s}: {e}");
            let omega: f64 = d.quads.iter().map(|q| q.solid_angle).sum();
            assert!((omega - 2.0 * PI).abs() < 1e-12);
            let each = 2.0 * PI / (r * s) as f64;
            for q in &d.quads {
                assert!((q.solid_angle - each).abs() < 1e-14);
                assert!((q.radiance_factor - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn cardioidal_sky_matches_quadrature_and_closed_form() {
        let d = SkyDome::new(&SkyModel::Cardioidal, 6, 4, 0.0, 0.0).unwrap();
        // E/L₀ = 2π ∫₀¹ (1+2μ)/3 μ dμ = 7π/9.
        assert!((d.total_irradiance_factor() - 7.0 * PI / 9.0).abs() < 1e-12);
        for q in &d.quads {
            let l =
                simpson(|m| (1.0 + 2.0 * m) / 3.0, q.mu_lo, q.mu_hi, 100) * (q.phi_hi - q.phi_lo);
            let e = simpson(|m| (1.0 + 2.0 * m) / 3.0 * m, q.mu_lo, q.mu_hi, 100)
                * (q.phi_hi - q.phi_lo);
            assert!((q.radiance_factor * q.solid_angle - l).abs() < 1e-13);
            assert!((q.irradiance_factor - e).abs() < 1e-13);
        }
        // Zenith ring → ~L₀, horizon ring → ~L₀/3.
        let fine = SkyDome::new(&SkyModel::Cardioidal, 1000, 1, 0.0, 0.0).unwrap();
        assert!((fine.quads[0].radiance_factor - 1.0).abs() < 1e-3);
        assert!((fine.quads[999].radiance_factor - 1.0 / 3.0).abs() < 1e-3);
    }

    #[test]
    fn cie_formula_hand_values() {
        // Evaluated by hand from the CIE S 011 type-12 formula.
        let r = |z: f64, c: f64, s: f64| {
            cie_clear_relative(z.to_radians(), c.to_radians(), s.to_radians())
        };
        assert!((r(0.0, 35.0, 35.0) - 1.0).abs() < 1e-15); // zenith = 1
        assert!((r(60.0, 60.0, 0.0) - 0.221_054_18).abs() < 1e-7);
        assert!((r(45.0, 10.0, 35.0) - 3.436_459_69).abs() < 1e-7);
        assert!((r(90.0, 90.0, 0.0) - 0.321_440_81).abs() < 1e-7);
    }

    /// (∫ L/L₀ dΩ, ∫ L/L₀ μ dΩ) over the hemisphere by a 2-D Simpson rule in
    /// (μ, φ) on a fine grid — a different rule and grid from the dome's.
    fn cie_reference(zs_deg: f64, az_deg: f64) -> (f64, f64) {
        let zs = zs_deg.to_radians();
        let ps = (90.0 - az_deg).to_radians();
        let sun = DVec3::new(zs.sin() * ps.cos(), zs.sin() * ps.sin(), zs.cos());
        let (nm, np) = (1200usize, 1600usize);
        let (hm, hp) = (1.0 / nm as f64, 2.0 * PI / np as f64);
        let wt = |i: usize, n: usize| {
            if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            }
        };
        let (mut l, mut e) = (0.0, 0.0);
        for i in 0..=nm {
            let mu = i as f64 * hm;
            let st = ((1.0 - mu) * (1.0 + mu)).sqrt();
            for j in 0..=np {
                let phi = j as f64 * hp;
                let d = DVec3::new(st * phi.cos(), st * phi.sin(), mu);
                let chi = d.dot(sun).clamp(-1.0, 1.0).acos();
                let v = wt(i, nm) * wt(j, np) * cie_clear_relative(mu.acos(), chi, zs);
                l += v;
                e += v * mu;
            }
        }
        let k = hm * hp / 9.0;
        (l * k, e * k)
    }

    #[test]
    fn cie_dome_matches_an_independent_integration() {
        for (zs, az) in [(30.0, 135.0), (60.0, 250.0)] {
            let (l_ref, e_ref) = cie_reference(zs, az);
            for (r, s) in [(1, 1), (4, 8)] {
                let d = SkyDome::new(&SkyModel::CieClear, r, s, zs, az).unwrap();
                let e = d.total_irradiance_factor();
                eprintln!("CIE zs {zs}: E/Lz = {e} (reference {e_ref})");
                let l: f64 = d
                    .quads
                    .iter()
                    .map(|q| q.radiance_factor * q.solid_angle)
                    .sum();
                assert!(
                    (e / e_ref - 1.0).abs() < 1e-6,
                    "zs {zs} {r}×{s}: E {e} vs {e_ref}"
                );
                assert!(
                    (l / l_ref - 1.0).abs() < 1e-6,
                    "zs {zs} {r}×{s}: L {l} vs {l_ref}"
                );
            }
            // Different quad counts agree with each other to quadrature accuracy.
            let a = SkyDome::new(&SkyModel::CieClear, 1, 1, zs, az)
                .unwrap()
                .total_irradiance_factor();
            let b = SkyDome::new(&SkyModel::CieClear, 7, 12, zs, az)
                .unwrap()
                .total_irradiance_factor();
            assert!((a / b - 1.0).abs() < 1e-7, "{a} vs {b}");
        }
    }

    #[test]
    fn cie_dome_is_symmetric_about_the_sun_meridian() {
        // Sun toward the east (compass 90°) = φ 0: sector s mirrors S−1−s.
        let (r, s) = (5, 12);
        let d = SkyDome::new(&SkyModel::CieClear, r, s, 40.0, 90.0).unwrap();
        for ring in 0..r {
            for k in 0..s {
                let a = &d.quads[ring * s + k];
                let b = &d.quads[ring * s + (s - 1 - k)];
                assert!((a.radiance_factor / b.radiance_factor - 1.0).abs() < 1e-9);
            }
        }
        // The brightest quad is the one holding the sun.
        let sun_dir = DVec3::new(40f64.to_radians().sin(), 0.0, 40f64.to_radians().cos());
        let best = d
            .quads
            .iter()
            .enumerate()
            .max_by(|x, y| x.1.radiance_factor.total_cmp(&y.1.radiance_factor))
            .unwrap()
            .0;
        let holds = d.quad_of(sun_dir + DVec3::new(0.0, 1e-6, 0.0)).unwrap();
        let holds2 = d.quad_of(sun_dir - DVec3::new(0.0, 1e-6, 0.0)).unwrap();
        assert!(best == holds || best == holds2);
    }

    #[test]
    fn sampled_directions_fall_in_their_quad() {
        let d = SkyDome::new(&SkyModel::Uniform, 4, 6, 0.0, 0.0).unwrap();
        let mut rng = Rng(2);
        for (i, q) in d.quads.iter().enumerate() {
            for _ in 0..50 {
                let v = q.sample_direction(rng.uniform(), rng.uniform());
                assert!((v.length() - 1.0).abs() < 1e-12);
                assert_eq!(d.quad_of(v), Some(i));
            }
        }
        assert_eq!(d.quad_of(DVec3::new(0.0, 0.0, -1.0)), None);
        assert_eq!(d.quad_of(DVec3::ZERO), None);
        assert_eq!(d.quad_of(DVec3::Z), Some(0));
    }

    #[test]
    fn invalid_domes_are_errors() {
        assert!(SkyDome::new(&SkyModel::Uniform, 0, 4, 0.0, 0.0).is_err());
        assert!(SkyDome::new(&SkyModel::CieClear, 2, 4, 95.0, 0.0).is_err());
        assert!(SkyDome::new(&SkyModel::CieClear, 2, 4, f64::NAN, 0.0).is_err());
        assert!(SkyDome::new(&SkyModel::Uniform, 1 << 11, 1 << 11, 0.0, 0.0).is_err());
        // Sun at the zenith and on the horizon are fine.
        assert!(SkyDome::new(&SkyModel::CieClear, 2, 4, 0.0, 0.0).is_ok());
        assert!(SkyDome::new(&SkyModel::CieClear, 2, 4, 90.0, 0.0).is_ok());
    }
}
