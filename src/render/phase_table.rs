//! A phase-function mixture smoothed over a small cone, tabulated in
//! scattering angle, for the photon-map in-scatter estimate.
//!
//! Why: with a sharply forward-peaked phase function (Petzold: β̃ spans six
//! decades) a single photon travelling almost along the view direction
//! dominates a density estimate, and images fill with fireflies. Averaging
//! β̃ over a cone of half-angle σ around the view direction keeps ∫β̃ dΩ = 1
//! and is the same as blurring the light field by σ in angle: negligible
//! bias where radiance varies slowly with direction, a blurred solar
//! aureole where it does not. σ is a knob of pass 2 (MarchSettings::phase_blur_deg);
//! 0 turns smoothing off.

use crate::optics::phase::PhaseMixture;

/// Points of the scattering-angle grid (0..180°).
const N_PSI: usize = 1441;
/// Rings per grid point in the smoothing integral.
const N_RINGS: usize = 256;

/// Fraction of the ring of angular radius `rho` about a direction at angle
/// `psi` from the cap's axis that lies inside the cap of half-angle `sigma`.
fn inside_fraction(psi: f64, rho: f64, sigma: f64) -> f64 {
    let (sp, sr) = (psi.sin(), rho.sin());
    if sp * sr < 1e-12 {
        // Concentric: all in or all out.
        return if (psi - rho).abs() <= sigma { 1.0 } else { 0.0 };
    }
    let c0 = (sigma.cos() - psi.cos() * rho.cos()) / (sp * sr);
    c0.clamp(-1.0, 1.0).acos() / std::f64::consts::PI
}

/// The mean of one phase function over the cap of half-angle `sigma`
/// (solid angle `omega`) whose axis is at angle `psi` from the forward
/// direction: a sum over thin rings about the axis, each ring's probability
/// from the CDF (exact even at an integrable forward singularity), times the
/// fraction of the ring inside the cap.
fn component_cap_average(
    pf: &crate::optics::phase::PhaseFunction,
    psi: f64,
    sigma: f64,
    omega: f64,
) -> f64 {
    let lo = (psi - sigma).max(0.0);
    let hi = (psi + sigma).min(std::f64::consts::PI);
    let mut sum = 0.0;
    let mut prev = pf.cdf_t(1.0 - lo.cos());
    for r in 0..N_RINGS {
        let b = lo + (hi - lo) * (r + 1) as f64 / N_RINGS as f64;
        let a = lo + (hi - lo) * r as f64 / N_RINGS as f64;
        let cdf = pf.cdf_t(1.0 - b.cos());
        let mass = (cdf - prev).max(0.0);
        prev = cdf;
        sum += mass * inside_fraction(psi, 0.5 * (a + b), sigma);
    }
    sum / omega
}

/// The mixture's phase function for `band` averaged over a cap of
/// half-angle `sigma` whose axis is at scattering angle `psi`: what a source
/// of angular radius `sigma` (the sun's disk) sees.
pub fn cap_average(mix: &PhaseMixture, band: usize, psi: f64, sigma: f64) -> f64 {
    let sigma = sigma.clamp(1e-9, std::f64::consts::FRAC_PI_2);
    let omega = std::f64::consts::TAU * (1.0 - sigma.cos());
    mix.weights(band)
        .iter()
        .zip(mix.components())
        .filter(|(w, _)| **w > 0.0)
        .map(|(w, pf)| w * component_cap_average(pf, psi, sigma, omega))
        .sum()
}

/// The smoothed mixture of one slab: per band, β̃_s on the ψ grid (1/sr).
pub struct SmoothedMixture {
    tables: Vec<Vec<f64>>,
}

impl SmoothedMixture {
    /// Tabulates `mix` smoothed over a cone of half-angle `sigma_rad` (> 0).
    ///
    /// β̃_s(ψ) = (1/Ω_cap) ∫_cap β̃ dΩ, written as a sum over thin rings about
    /// the direction at ψ from the cap's axis: each ring's probability comes
    /// from the phase function's CDF (exact even at an integrable forward
    /// singularity), times the fraction of the ring inside the cap.
    pub fn new(mix: &PhaseMixture, sigma_rad: f64) -> SmoothedMixture {
        let sigma = sigma_rad.clamp(1e-6, std::f64::consts::FRAC_PI_2);
        let omega = std::f64::consts::TAU * (1.0 - sigma.cos());
        let comps: Vec<Vec<f64>> = mix
            .components()
            .iter()
            .map(|pf| {
                (0..N_PSI)
                    .map(|j| {
                        let psi = std::f64::consts::PI * j as f64 / (N_PSI - 1) as f64;
                        component_cap_average(pf, psi, sigma, omega)
                    })
                    .collect()
            })
            .collect();
        let tables = (0..mix.bands())
            .map(|b| {
                let w = mix.weights(b);
                (0..N_PSI)
                    .map(|j| comps.iter().zip(w).map(|(c, wc)| c[j] * wc).sum())
                    .collect()
            })
            .collect();
        SmoothedMixture { tables }
    }

    /// β̃_s for band `band` at scattering cosine `cos_psi`.
    pub fn eval(&self, band: usize, cos_psi: f64) -> f64 {
        let Some(t) = self.tables.get(band) else {
            return 0.0;
        };
        let x = cos_psi.clamp(-1.0, 1.0).acos() / std::f64::consts::PI * (N_PSI - 1) as f64;
        let i = (x.floor() as usize).min(N_PSI - 2);
        let f = x - i as f64;
        t[i] * (1.0 - f) + t[i + 1] * f
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::ir;

    use crate::optics::testutil::one_phase as mixture;

    /// Smoothing keeps the normalisation and leaves smooth functions alone.
    #[test]
    fn smoothing_preserves_normalisation_and_smooth_functions() {
        for p in [
            ir::Phase::HenyeyGreenstein { g: 0.95 },
            ir::Phase::Rayleigh,
            ir::Phase::HenyeyGreenstein { g: -0.5 },
        ] {
            let m = mixture(p.clone());
            let s = SmoothedMixture::new(&m, 4f64.to_radians());
            // ∫ β̃_s dΩ by fine midpoint quadrature in ψ.
            let n = 20_000;
            let mut total = 0.0;
            for j in 0..n {
                let psi = std::f64::consts::PI * (j as f64 + 0.5) / n as f64;
                total += s.eval(0, psi.cos()) * psi.sin() * std::f64::consts::PI / n as f64;
            }
            total *= std::f64::consts::TAU;
            assert!((total - 1.0).abs() < 2e-3, "{p:?}: ∫ = {total}");
        }
        let m = mixture(ir::Phase::Rayleigh);
        let s = SmoothedMixture::new(&m, 4f64.to_radians());
        for c in [-0.9, -0.3, 0.2, 0.7] {
            let exact = m.eval(0, c);
            assert!((s.eval(0, c) / exact - 1.0).abs() < 2e-3);
        }
    }

    /// A sharp forward peak is capped near its cone average.
    #[test]
    fn forward_peak_is_tamed() {
        let m = mixture(ir::Phase::HenyeyGreenstein { g: 0.99 });
        let s = SmoothedMixture::new(&m, 4f64.to_radians());
        assert!(s.eval(0, 1.0) < m.eval(0, 1.0) / 20.0);
        assert!(s.eval(0, 1.0).is_finite() && s.eval(0, -1.0) > 0.0);
    }
}
