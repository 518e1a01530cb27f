//! Disk projection and sampling of directions within a cone.
//!
//! Why: the sun and moon are disks on the sky; Goodenough et al. sample them
//! by projecting the unit square onto a disk (`r = ρ√ξ1`, angle `2πξ2`, area
//! preserving because `dA = r dr dα = ρ²/2 dξ1 · 2π dξ2`) and rotating that
//! disk to the ephemeris direction. For directions we apply the same map to
//! the spherical cap of half-angle α around the sun axis: the disk sample's
//! normalised squared radius `s = (r/ρ)²` (uniform on \[0, 1\]) sets
//! `cos θ = 1 − s (1 − cos α)`, which is uniform in solid angle over the cap
//! (`dΩ = d(cos θ) dφ`) and reduces to the tangent-plane disk of radius
//! `tan α` as α → 0. Stratification of the unit-square sample is preserved.

use super::frame::local_to_world;
use super::sphere_section::clamp01;
use glam::DVec3;
use std::f64::consts::TAU;

/// Maps a unit-square sample to a point of the disk of radius `radius`
/// centred at the origin: `r = ρ√ξ1`, angle `2πξ2`. Uniform in area.
/// A negative or non-finite radius is treated as 0.
pub fn sample_disk(radius: f64, u: [f64; 2]) -> [f64; 2] {
    let rho = if radius.is_finite() {
        radius.max(0.0)
    } else {
        0.0
    };
    let r = rho * clamp01(u[0]).sqrt();
    let a = TAU * clamp01(u[1]);
    [r * a.cos(), r * a.sin()]
}

/// A direction uniformly distributed in solid angle within the cone of
/// half-angle `half_angle` (radians, clamped to [0, π]) around `axis`
/// (e.g. the direction toward the sun centre; normalised here).
pub fn sample_cone(axis: DVec3, half_angle: f64, u: [f64; 2]) -> DVec3 {
    let alpha = if half_angle.is_finite() {
        half_angle.clamp(0.0, std::f64::consts::PI)
    } else {
        0.0
    };
    let d = sample_disk(1.0, u);
    let s = d[0] * d[0] + d[1] * d[1];
    let one_minus_cos_alpha = 2.0 * (alpha / 2.0).sin().powi(2); // accurate for tiny α
    let cos_t = 1.0 - s * one_minus_cos_alpha;
    // sin θ = √(1 − cos²θ) = √(s·k(2 − s·k)) with k = 1 − cos α (no cancellation).
    let sk = s * one_minus_cos_alpha;
    let sin_t = (sk * (2.0 - sk)).max(0.0).sqrt();
    let (cx, cy) = if s > 0.0 {
        let r = s.sqrt();
        (d[0] / r, d[1] / r)
    } else {
        (1.0, 0.0)
    };
    local_to_world(axis, DVec3::new(sin_t * cx, sin_t * cy, cos_t))
}

/// Solid angle of a cone of half-angle α: `2π(1 − cos α)`.
pub fn cone_solid_angle(half_angle: f64) -> f64 {
    let a = half_angle.clamp(0.0, std::f64::consts::PI);
    TAU * 2.0 * (a / 2.0).sin().powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::rng::Rng;

    #[test]
    fn disk_uniform_in_area() {
        // Bin in r² (equal-area annuli) × angle: equal expected counts.
        let rho = 2.5;
        let n = 100_000;
        let nb = 10;
        let mut counts = vec![0u64; nb * nb];
        let mut r = Rng::new(7, 0);
        for _ in 0..n {
            let p = sample_disk(rho, r.next_2d());
            let rr = (p[0] * p[0] + p[1] * p[1]) / (rho * rho);
            assert!(rr <= 1.0 + 1e-12);
            let a = p[1].atan2(p[0]).rem_euclid(TAU) / TAU;
            let i = ((rr * nb as f64) as usize).min(nb - 1);
            let j = ((a * nb as f64) as usize).min(nb - 1);
            counts[i * nb + j] += 1;
        }
        let e = n as f64 / (nb * nb) as f64;
        let x: f64 = counts.iter().map(|&c| (c as f64 - e).powi(2) / e).sum();
        // 99 dof, 5 sd ≈ 70.
        assert!(x < 99.0 + 70.0, "chi2 {x}");
        // Independent moment check: E[x²] = ρ²/4 for a uniform disk.
        let mut r = Rng::new(8, 0);
        let m: f64 = (0..n)
            .map(|_| sample_disk(rho, r.next_2d())[0].powi(2))
            .sum::<f64>()
            / n as f64;
        // Var(x²) = E[x⁴] − (ρ²/4)² = ρ⁴/8 − ρ⁴/16 = ρ⁴/16 → se = ρ²/(4√n).
        let se = rho * rho / (4.0 * (n as f64).sqrt());
        assert!((m - rho * rho / 4.0).abs() < 5.0 * se, "E[x²] {m}");
    }

    #[test]
    fn cone_uniform_in_solid_angle_around_axis() {
        let axis = DVec3::new(0.3, -0.5, 0.81).normalize();
        for alpha in [0.00465f64, 0.3, 1.2] {
            let n = 100_000;
            let nb = 10;
            let mut counts = vec![0u64; nb * nb];
            let (t, b) = super::super::frame::orthonormal_basis(axis);
            let mut r = Rng::new(3, alpha.to_bits());
            let cos_a = alpha.cos();
            for _ in 0..n {
                let w = sample_cone(axis, alpha, r.next_2d());
                assert!((w.length() - 1.0).abs() < 1e-12);
                let c = w.dot(axis);
                assert!(c >= cos_a - 1e-12, "outside the cone");
                // cos θ uniform on [cos α, 1]; azimuth uniform around the axis.
                let f = ((1.0 - c) / (1.0 - cos_a)).clamp(0.0, 1.0);
                let phi = w.dot(b).atan2(w.dot(t)).rem_euclid(TAU) / TAU;
                let i = ((f * nb as f64) as usize).min(nb - 1);
                let j = ((phi * nb as f64) as usize).min(nb - 1);
                counts[i * nb + j] += 1;
            }
            let e = n as f64 / (nb * nb) as f64;
            let x: f64 = counts.iter().map(|&c| (c as f64 - e).powi(2) / e).sum();
            assert!(x < 99.0 + 70.0, "alpha {alpha}: chi2 {x}");
        }
        assert!(
            (cone_solid_angle(std::f64::consts::PI) - 4.0 * std::f64::consts::PI).abs() < 1e-12
        );
        // Degenerate inputs do not panic and stay on the axis.
        assert!((sample_cone(DVec3::Z, 0.0, [0.3, 0.4]) - DVec3::Z).length() < 1e-15);
        assert!(sample_cone(DVec3::ZERO, f64::NAN, [f64::NAN, 2.0]).is_finite());
    }
}
