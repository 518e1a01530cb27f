//! Cosine-weighted hemisphere sampling (the Lambertian BRDF lobe).
//!
//! Why: photons reflected by a Lambertian bottom or object leave with a
//! density ∝ cos θ about the surface normal, and BRDF-weighted hemisphere
//! sampling is among the paper's projections. Malley's method maps a
//! uniform disk sample (area preserving, see `disk`) straight up onto the
//! hemisphere, `z = √(1 − r²)`; the projected-area argument gives density
//! `cos θ / π` per steradian and keeps the stratification of the input.

use super::disk::sample_disk;
use super::frame::local_to_world;
use glam::DVec3;
use std::f64::consts::FRAC_1_PI;

/// A direction on the hemisphere around `normal` with density `cos θ / π`.
pub fn sample_cosine_hemisphere(normal: DVec3, u: [f64; 2]) -> DVec3 {
    let d = sample_disk(1.0, u);
    let z = (1.0 - d[0] * d[0] - d[1] * d[1]).max(0.0).sqrt();
    local_to_world(normal, DVec3::new(d[0], d[1], z))
}

/// Density of [`sample_cosine_hemisphere`] per steradian for a direction
/// with cosine `cos_theta` to the normal (0 below the surface).
pub fn cosine_hemisphere_pdf(cos_theta: f64) -> f64 {
    if cos_theta > 0.0 {
        cos_theta * FRAC_1_PI
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::rng::Rng;

    #[test]
    fn cosine_distribution() {
        let normal = DVec3::new(-0.2, 0.9, 0.3).normalize();
        let n = 100_000;
        let nb = 20;
        let mut counts = vec![0u64; nb];
        let mut mean_cos = 0.0;
        let mut r = Rng::new(6, 1);
        for _ in 0..n {
            let w = sample_cosine_hemisphere(normal, r.next_2d());
            assert!((w.length() - 1.0).abs() < 1e-12);
            let c = w.dot(normal);
            assert!(c >= -1e-12);
            mean_cos += c;
            // For density cos θ/π, P(cos θ ≤ t) = t²: bins of equal Δ(cos²θ).
            counts[((c * c * nb as f64) as usize).min(nb - 1)] += 1;
        }
        mean_cos /= n as f64;
        // E[cos θ] = 2/3, Var = 1/2 − 4/9 = 1/18.
        let se = (1.0f64 / 18.0 / n as f64).sqrt();
        assert!(
            (mean_cos - 2.0 / 3.0).abs() < 5.0 * se,
            "mean cos {mean_cos}"
        );
        let e = n as f64 / nb as f64;
        let x: f64 = counts.iter().map(|&c| (c as f64 - e).powi(2) / e).sum();
        // 19 dof: p = 1e-5 at ≈ 53.
        assert!(x < 53.0, "chi2 {x}");
        assert_eq!(cosine_hemisphere_pdf(-0.5), 0.0);
        assert!((cosine_hemisphere_pdf(1.0) - FRAC_1_PI).abs() < 1e-15);
    }
}
