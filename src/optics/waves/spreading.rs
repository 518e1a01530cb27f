//! Directional spreading functions D(θ; ω), θ the wave direction relative to the
//! wind, normalised so that ∫_{−π}^{π} D dθ = 1.
//!
//! - cos-2s: D = N(s) cos^{2s}(θ/2), N(s) = 2^{2s−1} Γ(s+1)² / (π Γ(2s+1))
//!   (M. S. Longuet-Higgins, D. E. Cartwright, N. D. Smith, "Observations of the
//!   directional spectrum of sea waves using the motions of a floating buoy", in
//!   *Ocean Wave Spectra*, Prentice-Hall, 1963, pp. 111–136).
//! - Mitsuyasu: cos-2s with the frequency-dependent s of H. Mitsuyasu et al.,
//!   "Observations of the directional spectrum of ocean waves using a cloverleaf
//!   buoy", J. Phys. Oceanogr. 5, 750–760 (1975): s = s_max (ω/ω_p)⁵ below the
//!   peak and s_max (ω/ω_p)^−2.5 above, s_max = 11.5 (ω_p U₁₀/g)^−2.5 (the form
//!   of Y. Goda, *Random Seas and Design of Maritime Structures*, 1985).
//! - cos²: D = (2/π) cos²θ for |θ| < π/2, 0 behind (W. J. Pierson, G. Neumann,
//!   R. W. James, *Practical Methods for Observing and Forecasting Ocean Waves*,
//!   H.O. Pub. 603, 1955).

use super::spectrum::GRAVITY;
use crate::optics::special::ln_gamma;
use std::f64::consts::PI;

/// Largest s used (beyond it the lobe is narrower than any grid resolves).
const S_MAX_CAP: f64 = 1e4;

#[derive(Clone, Debug, PartialEq)]
pub enum Spreading {
    /// cos-2s with a constant s ≥ 0.
    Cos2s { s: f64 },
    /// cos-2s with Mitsuyasu's frequency-dependent s (needs ω_p and U₁₀).
    Mitsuyasu { omega_p: f64, wind_mps: f64 },
    /// cos²θ, forward half-plane only.
    Cos2,
}

/// N(s) of the cos-2s law, from ln Γ.
pub fn cos2s_normalisation(s: f64) -> f64 {
    let s = s.clamp(0.0, S_MAX_CAP);
    ((2.0 * s - 1.0) * std::f64::consts::LN_2 + 2.0 * ln_gamma(s + 1.0) - ln_gamma(2.0 * s + 1.0))
        .exp()
        / PI
}

impl Spreading {
    /// The cos-2s exponent s at ω (None for cos²).
    pub fn s_at(&self, omega: f64) -> Option<f64> {
        match *self {
            Spreading::Cos2s { s } => Some(s.clamp(0.0, S_MAX_CAP)),
            Spreading::Mitsuyasu { omega_p, wind_mps } => {
                if !(omega > 0.0 && omega_p > 0.0 && wind_mps > 0.0) {
                    return Some(0.0);
                }
                let smax = 11.5 * (omega_p * wind_mps / GRAVITY).powf(-2.5);
                let r = omega / omega_p;
                let s = if r <= 1.0 {
                    smax * r.powi(5)
                } else {
                    smax * r.powf(-2.5)
                };
                Some(s.clamp(0.0, S_MAX_CAP))
            }
            Spreading::Cos2 => None,
        }
    }

    /// D(θ; ω) in 1/rad, θ relative to the wind (any real angle; wrapped).
    pub fn density(&self, theta: f64, omega: f64) -> f64 {
        if !theta.is_finite() {
            return 0.0;
        }
        let th = (theta + PI).rem_euclid(2.0 * PI) - PI;
        match self.s_at(omega) {
            Some(s) => {
                let c = (0.5 * th).cos().max(0.0);
                if c == 0.0 {
                    return if s == 0.0 { 1.0 / (2.0 * PI) } else { 0.0 };
                }
                cos2s_normalisation(s) * (2.0 * s * c.ln()).exp()
            }
            None => {
                if th.abs() < 0.5 * PI {
                    2.0 / PI * th.cos().powi(2)
                } else {
                    0.0
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics::testutil::simpson;

    /// ∫_{−π}^{π} D dθ = 2∫₀^π D dθ with θ = π(1 − v⁴), which smooths the
    /// (π − θ)^{2s} cusp that D has at the back for s < 1.
    fn total(sp: &Spreading, w: f64) -> f64 {
        2.0 * simpson(
            |v| sp.density(PI * (1.0 - v.powi(4)), w) * PI * 4.0 * v.powi(3),
            0.0,
            1.0,
            20_000,
        )
    }

    #[test]
    fn spreading_functions_are_normalised() {
        let cases = [
            Spreading::Cos2s { s: 0.0 },
            Spreading::Cos2s { s: 1.0 },
            Spreading::Cos2s { s: 7.3 },
            Spreading::Cos2s { s: 80.0 },
            Spreading::Cos2,
        ];
        for sp in cases {
            let i = total(&sp, 1.0);
            assert!((i - 1.0).abs() < 1e-9, "{sp:?}: {i}");
        }
        let m = Spreading::Mitsuyasu {
            omega_p: 1.0,
            wind_mps: 10.0,
        };
        for w in [0.5, 1.0, 2.0, 5.0] {
            let i = total(&m, w);
            assert!((i - 1.0).abs() < 1e-9, "ω {w} (s = {:?}): {i}", m.s_at(w));
        }
    }

    #[test]
    fn closed_forms() {
        // s = 1: cos²(θ/2)/π = (1 + cos θ)/(2π).
        let sp = Spreading::Cos2s { s: 1.0 };
        assert!((sp.density(0.7, 1.0) - (1.0 + 0.7f64.cos()) / (2.0 * PI)).abs() < 1e-14);
        assert!((cos2s_normalisation(1.0) - 1.0 / PI).abs() < 1e-14);
        assert!(
            (Spreading::Cos2.density(0.3, 1.0) - 2.0 / PI * 0.3f64.cos().powi(2)).abs() < 1e-15
        );
        assert_eq!(Spreading::Cos2.density(2.0, 1.0), 0.0);
        // Mitsuyasu s at the peak: 11.5 (ω_p U/g)^-2.5.
        let m = Spreading::Mitsuyasu {
            omega_p: 0.8,
            wind_mps: 10.0,
        };
        let e = 11.5 * (0.8 * 10.0 / GRAVITY).powf(-2.5);
        assert!((m.s_at(0.8).unwrap() - e).abs() < 1e-12);
        assert!((m.s_at(1.6).unwrap() - e * 2f64.powf(-2.5)).abs() < 1e-12);
    }
}
