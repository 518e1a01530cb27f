//! Area-preserving projection of the unit square onto a sphere section.
//!
//! Why: the sky dome is cut into equal-solid-angle quads, each treated as a
//! homogeneous emitter, and photon directions must be uniform in solid angle
//! within a quad (Goodenough et al. 2006, sky photon generation). The map
//! `μ = μ1(1−ξ1) + μ2 ξ1`, `φ = φ1 + (φ2−φ1) ξ2`,
//! `ω = (sin θ cos φ, sin θ sin φ, μ)` (μ = cos θ) is area preserving because
//! the solid-angle element is `dΩ = dμ dφ`: uniform (ξ1, ξ2) give uniform ω,
//! and stratification of the unit-square samples carries over to the quad.
//!
//! Angles follow the mathematical convention of that formula: zenith θ from
//! +z, azimuth φ counter-clockwise from +x in radians. Callers holding
//! compass azimuths (clockwise from north, as in the scene IR) convert with
//! `φ = π/2 − azimuth`.

use glam::DVec3;
use thiserror::Error;

/// Invalid sphere-section bounds.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SphereSectionError {
    /// A bound is NaN or infinite.
    #[error("sphere section bounds must be finite (θ {0}..{1}, φ {2}..{3})")]
    NonFinite(f64, f64, f64, f64),
    /// Zenith range outside [0, π] or empty / reversed.
    #[error("zenith range must satisfy 0 ≤ θ1 < θ2 ≤ π, got {0}..{1}")]
    BadZenith(f64, f64),
    /// Azimuth range empty / reversed or wider than 2π.
    #[error("azimuth range must satisfy φ1 < φ2 ≤ φ1 + 2π, got {0}..{1}")]
    BadAzimuth(f64, f64),
}

/// A section of the unit sphere between two zenith angles and two azimuths.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereSection {
    mu1: f64,
    mu2: f64,
    phi1: f64,
    phi2: f64,
}

impl SphereSection {
    /// The section θ1 ≤ θ ≤ θ2 (zenith, radians), φ1 ≤ φ ≤ φ2 (azimuth, radians).
    pub fn new(theta1: f64, theta2: f64, phi1: f64, phi2: f64) -> Result<Self, SphereSectionError> {
        if !(theta1.is_finite() && theta2.is_finite() && phi1.is_finite() && phi2.is_finite()) {
            return Err(SphereSectionError::NonFinite(theta1, theta2, phi1, phi2));
        }
        if !(0.0..std::f64::consts::PI + 1e-12).contains(&theta1)
            || theta2 > std::f64::consts::PI + 1e-12
            || theta2 <= theta1
        {
            return Err(SphereSectionError::BadZenith(theta1, theta2));
        }
        if phi2 <= phi1 || phi2 - phi1 > std::f64::consts::TAU + 1e-12 {
            return Err(SphereSectionError::BadAzimuth(phi1, phi2));
        }
        Ok(SphereSection {
            mu1: theta1.cos(),
            mu2: theta2.cos(),
            phi1,
            phi2,
        })
    }

    /// Solid angle of the section, sr: `(μ1 − μ2)(φ2 − φ1)`.
    pub fn solid_angle(&self) -> f64 {
        (self.mu1 - self.mu2) * (self.phi2 - self.phi1)
    }

    /// Probability density of [`sample`](Self::sample) per steradian (constant).
    pub fn pdf(&self) -> f64 {
        1.0 / self.solid_angle()
    }

    /// Cosine bounds (μ1 = cos θ1 ≥ μ2 = cos θ2).
    pub fn mu_range(&self) -> (f64, f64) {
        (self.mu1, self.mu2)
    }

    /// Azimuth bounds in radians.
    pub fn phi_range(&self) -> (f64, f64) {
        (self.phi1, self.phi2)
    }

    /// Maps a unit-square sample to a unit direction in the section.
    /// Components of `u` are clamped to \[0, 1\].
    pub fn sample(&self, u: [f64; 2]) -> DVec3 {
        let (u1, u2) = (clamp01(u[0]), clamp01(u[1]));
        let mu = self.mu1 * (1.0 - u1) + self.mu2 * u1;
        let phi = self.phi1 + (self.phi2 - self.phi1) * u2;
        let sin_t = (1.0 - mu * mu).max(0.0).sqrt();
        DVec3::new(sin_t * phi.cos(), sin_t * phi.sin(), mu)
    }
}

pub(crate) fn clamp01(v: f64) -> f64 {
    if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::rng::Rng;
    use std::f64::consts::PI;

    fn chi2(counts: &[u64], expected: &[f64]) -> f64 {
        counts
            .iter()
            .zip(expected)
            .map(|(&c, &e)| (c as f64 - e).powi(2) / e)
            .sum()
    }

    #[test]
    fn uniform_in_solid_angle() {
        let (t1, t2, p1, p2) = (0.3, 1.1, -0.5, 1.7);
        let s = SphereSection::new(t1, t2, p1, p2).unwrap();
        assert!((s.solid_angle() - (t1.cos() - t2.cos()) * (p2 - p1)).abs() < 1e-15);
        // Bin by μ in equal μ steps and by φ in equal steps: under uniform
        // solid angle each of 20 × 20 bins has equal probability (dΩ = dμ dφ).
        let n = 200_000;
        let nb = 20;
        let mut counts = vec![0u64; nb * nb];
        let mut r = Rng::new(1, 2);
        for _ in 0..n {
            let w = s.sample(r.next_2d());
            assert!((w.length() - 1.0).abs() < 1e-12);
            let mu = w.z;
            let phi = w.y.atan2(w.x);
            let phi = if phi < p1 - 1e-9 { phi + 2.0 * PI } else { phi };
            let i = (((t1.cos() - mu) / (t1.cos() - t2.cos())) * nb as f64) as usize;
            let j = (((phi - p1) / (p2 - p1)) * nb as f64) as usize;
            counts[i.min(nb - 1) * nb + j.min(nb - 1)] += 1;
        }
        let e = vec![n as f64 / (nb * nb) as f64; nb * nb];
        // 399 dof: mean 399, sd 28.2; 5 sd bound.
        let x = chi2(&counts, &e);
        assert!(x < 399.0 + 5.0 * 28.2, "chi2 {x}");
    }

    #[test]
    fn full_sphere_and_hemisphere_corners() {
        let s = SphereSection::new(0.0, PI, 0.0, 2.0 * PI).unwrap();
        assert!((s.solid_angle() - 4.0 * PI).abs() < 1e-12);
        assert!((s.sample([0.0, 0.0]) - DVec3::Z).length() < 1e-12);
        assert!((s.sample([1.0, 0.0]) + DVec3::Z).length() < 1e-12);
        let h = SphereSection::new(0.0, PI / 2.0, 0.0, 2.0 * PI).unwrap();
        assert!(h.sample([1.0, 0.25]).z.abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_bounds() {
        assert!(SphereSection::new(1.0, 0.5, 0.0, 1.0).is_err());
        assert!(SphereSection::new(0.0, 4.0, 0.0, 1.0).is_err());
        assert!(SphereSection::new(0.0, 1.0, 1.0, 1.0).is_err());
        assert!(SphereSection::new(0.0, 1.0, 0.0, 7.0).is_err());
        assert!(SphereSection::new(f64::NAN, 1.0, 0.0, 1.0).is_err());
    }
}
