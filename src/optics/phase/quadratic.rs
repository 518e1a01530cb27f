//! Phase functions of the form β̃ ∝ 1 + a cos²ψ: Rayleigh (a = 1) and pure water
//! (a = 0.835).
//!
//! Rayleigh: β̃ = 3/(16π)(1 + cos²ψ) for unpolarised light (Lord Rayleigh 1871;
//! e.g. Bohren & Huffman, *Absorption and Scattering of Light by Small Particles*,
//! 1983, §5.1). Pure water: β̃_w ∝ 1 + 0.835 cos²ψ, the depolarisation-corrected
//! molecular form of Morel (1974), as used by Mobley (1994, *Light and Water*,
//! Eq. 3.29) and the source paper (Goodenough et al. 2006).
//!
//! Normalised: β̃ = (1 + a μ²) / (4π (1 + a/3)), since ∫(1 + aμ²) dΩ = 4π(1 + a/3).
//! Sampling solves the CDF cubic a μ³/3 + μ = r analytically: for p = 3/a > 0
//! the depressed cubic has one real root, μ = (2/√a) sinh(asinh(1.5 r √a)/3),
//! which (unlike Cardano's two cube roots) has no cancellation near μ = 0.

use std::f64::consts::PI;

/// Rayleigh-like lobe 1 + a cos²ψ with a > 0.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Quadratic {
    pub a: f64,
}

impl Quadratic {
    #[inline]
    pub fn eval_mu(&self, mu: f64) -> f64 {
        (1.0 + self.a * mu * mu) / (4.0 * PI * (1.0 + self.a / 3.0))
    }

    /// P(1 − cos ψ ≤ t) = [t + a t (3 − 3t + t²)/3] / (2 (1 + a/3)).
    pub fn cdf_t(&self, t: f64) -> f64 {
        let a = self.a;
        ((t + a * t * (3.0 - 3.0 * t + t * t) / 3.0) / (2.0 * (1.0 + a / 3.0))).clamp(0.0, 1.0)
    }

    /// cos ψ with P(cos ψ' ≥ cos ψ) = u, i.e. u = 0 is forward as for every
    /// phase function in this module.
    pub fn sample_mu(&self, u: f64) -> f64 {
        let a = self.a;
        let r = (1.0 - 2.0 * u) * (1.0 + a / 3.0);
        let sa = a.sqrt();
        (2.0 / sa * ((1.5 * r * sa).asinh() / 3.0).sinh()).clamp(-1.0, 1.0)
    }
}
