//! Choosing the photon count for a target error.
//!
//! The plane-crossing estimators are means of independent per-photon
//! totals, so their standard error falls as 1/√N. A short pilot run gives
//! each radiometer value's relative standard error at N₀ photons; the count
//! that meets the target for the worst value is N₀·(e₀/target)², clamped.
//! Quality presets are such targets (docs/accuracy.md measures them).

use crate::render::integrators::photon_pass::PassOne;
use crate::render::tally::TALLIED;
use crate::scene::ir;
use serde::Serialize;

/// Photons in the pilot run.
pub const PILOT_PHOTONS: u64 = 50_000;

/// Values fainter than this fraction of Ed(0⁺) in their band do not count
/// toward the worst error (the "where Ed ≥ 1e-3·Ed(0⁺)").
pub const FAINT: f64 = 1e-3;

/// Nor do values that are themselves below this fraction of Ed(0⁺) (an
/// irradiance, or π × a radiance): in a strongly absorbing band the upwelling
/// light can be 10⁻⁵ of the incident, and chasing 1 % on it would cost
/// hundreds of millions of photons for a value no instrument resolves.
pub const FAINT_VALUE: f64 = 1e-4;

/// What a target-driven run chose and achieved (written to report.json).
#[derive(Clone, Debug, Serialize)]
pub struct TargetReport {
    /// Requested relative standard error of every radiometer value.
    pub target: f64,
    pub pilot_photons: u64,
    pub pilot_error: f64,
    /// Photons chosen for pass 1.
    pub photons: u64,
    /// True when the cap stopped the count short of the target.
    pub capped: bool,
    /// Worst relative standard error of the final run.
    pub achieved: f64,
}

/// The worst relative standard error over the tallied quantities in
/// `measured`, at the `planes` radiometers asked for and every band where
/// Ed ≥ FAINT·Ed(0⁺), for values ≥ FAINT_VALUE·Ed(0⁺). A value that is
/// exactly zero (Eu over a black bottom, say) has no relative error and
/// does not count.
pub fn worst_relative_error(
    p1: &PassOne,
    planes: &[usize],
    measured: &[ir::Quantity],
    lights: &crate::render::lights::Lights,
) -> f64 {
    let ed_above = lights.ed_above();
    let n = p1.budget.shot.max(1) as f64;
    let mut worst: f64 = 0.0;
    let t = &p1.tally;
    for (q, quantity) in TALLIED.iter().enumerate() {
        if !measured.contains(quantity) {
            continue;
        }
        for &p in planes.iter().filter(|p| **p < t.sum[q].len()) {
            for b in 0..t.sum[q][p].len() {
                if ed_above[b] <= 0.0 {
                    continue;
                }
                let ed = lights.per_nm(b) * t.sum[0][p][b] / n;
                if ed < FAINT * ed_above[b] {
                    continue;
                }
                let mean = t.sum[q][p][b] / n;
                if mean <= 0.0 {
                    continue;
                }
                let value = lights.per_nm(b) * mean;
                let as_irradiance = if *quantity == ir::Quantity::Lu {
                    std::f64::consts::PI * value
                } else {
                    value
                };
                if as_irradiance < FAINT_VALUE * ed_above[b] {
                    continue;
                }
                let (_, se) = crate::render::sensors::radiometer::mean_err(
                    t.sum[q][p][b],
                    t.sum_sq[q][p][b],
                    n,
                );
                worst = worst.max(se / mean);
            }
        }
    }
    worst
}

/// Photons needed to bring `pilot_error` (at `pilot` photons) down to
/// `target`, clamped to [pilot, cap]; and whether the cap applied.
pub fn photons_for(pilot: u64, pilot_error: f64, target: f64, cap: u64) -> (u64, bool) {
    if !(pilot_error > 0.0) || !(target > 0.0) {
        return (pilot, false);
    }
    // Aim 10 % below the target: the pilot's own error estimate is noisy.
    let n = pilot as f64 * (pilot_error / (0.9 * target)).powi(2);
    if n > cap as f64 {
        (cap, true)
    } else {
        ((n.ceil() as u64).max(pilot), false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn photon_count_scales_with_the_square_of_the_error_ratio() {
        assert_eq!(
            photons_for(50_000, 0.09, 0.01, u64::MAX),
            (5_000_000, false)
        );
        assert_eq!(photons_for(50_000, 0.1, 0.01, 1_000_000), (1_000_000, true));
        // Already better than the target: the pilot count stands.
        assert_eq!(photons_for(50_000, 0.001, 0.01, u64::MAX), (50_000, false));
        assert_eq!(photons_for(50_000, 0.0, 0.01, u64::MAX), (50_000, false));
    }
}
