//! Frequency spectra of a wind sea, S(ω) in m² s (so that m₀ = ∫ S dω is the
//! height variance, Hs = 4√m₀).
//!
//! - JONSWAP, fetch-limited (K. Hasselmann et al., "Measurements of wind-wave
//!   growth and swell decay during the Joint North Sea Wave Project (JONSWAP)",
//!   Dtsch. Hydrogr. Z. Suppl. A 8(12), 1973):
//!
//!   S(ω) = α g² ω⁻⁵ exp(−(5/4)(ω_p/ω)⁴) γ^{exp(−(ω−ω_p)²/(2σ²ω_p²))},
//!   σ = 0.07 (ω ≤ ω_p), 0.09 (ω > ω_p), γ = 3.3 by default,
//!
//!   with the fetch laws of the same report, in the dimensionless fetch
//!   X̃ = gF/U₁₀²: α = 0.076 X̃^−0.22 and f_p = 3.5 (g/U₁₀) X̃^−0.33 (ω_p = 2π f_p).
//!   The fit covers X̃ ≈ 1e1 … 1e4; towards X̃ ~ 1e4–1e5 the sea becomes fully
//!   developed and Pierson–Moskowitz is the better model.
//! - Pierson–Moskowitz, fully developed (W. J. Pierson, L. Moskowitz, "A proposed
//!   spectral form for fully developed wind seas based on the similarity theory
//!   of S. A. Kitaigorodskii", J. Geophys. Res. 69, 5181–5190, 1964):
//!
//!   S(ω) = α g² ω⁻⁵ exp(−β (ω₀/ω)⁴),  α = 8.1e-3, β = 0.74, ω₀ = g/U₁₉.₅,
//!
//!   whose height variance is closed-form, m₀ = α g²/(4β ω₀⁴). The wind is given
//!   at 10 m and converted with U₁₉.₅ ≈ 1.026 U₁₀ (R. H. Stewart, *Introduction to
//!   Physical Oceanography*, 2008, §16.3).

use crate::optics::special::integrate;
use crate::scene::ir;

/// Standard gravity, m s⁻² (CGPM 1901).
pub const GRAVITY: f64 = 9.80665;
/// Default JONSWAP peak enhancement (Hasselmann et al. 1973).
pub const JONSWAP_GAMMA: f64 = 3.3;
/// U₁₉.₅ / U₁₀ (Stewart 2008).
pub const U195_PER_U10: f64 = 1.026;
const PM_ALPHA: f64 = 8.1e-3;
const PM_BETA: f64 = 0.74;

/// A frequency spectrum of wind waves.
#[derive(Clone, Debug, PartialEq)]
pub enum FrequencySpectrum {
    Jonswap {
        /// Wind speed at 10 m, m/s.
        wind_mps: f64,
        /// Fetch, m.
        fetch_m: f64,
        gamma: f64,
        /// Phillips constant α (from the fetch law).
        alpha: f64,
        /// Peak angular frequency, rad/s.
        omega_p: f64,
    },
    PiersonMoskowitz {
        /// Wind speed at 10 m, m/s.
        wind_mps: f64,
        /// ω₀ = g/U₁₉.₅, rad/s.
        omega0: f64,
    },
}

impl FrequencySpectrum {
    /// Fetch-limited JONSWAP. Errors for a non-positive or non-finite wind or
    /// fetch, or γ < 1.
    pub fn jonswap(wind_mps: f64, fetch_m: f64, gamma: f64) -> Result<Self, String> {
        if !(wind_mps > 0.0 && wind_mps.is_finite()) {
            return Err(format!(
                "JONSWAP wind speed {wind_mps} m/s must be positive"
            ));
        }
        if !(fetch_m > 0.0 && fetch_m.is_finite()) {
            return Err(format!("JONSWAP fetch {fetch_m} m must be positive"));
        }
        if !(gamma >= 1.0 && gamma.is_finite()) {
            return Err(format!("JONSWAP peak enhancement γ = {gamma} must be ≥ 1"));
        }
        let x = GRAVITY * fetch_m / (wind_mps * wind_mps);
        let alpha = 0.076 * x.powf(-0.22);
        let omega_p = 2.0 * std::f64::consts::PI * 3.5 * GRAVITY / wind_mps * x.powf(-0.33);
        Ok(FrequencySpectrum::Jonswap {
            wind_mps,
            fetch_m,
            gamma,
            alpha,
            omega_p,
        })
    }

    /// Fully developed Pierson–Moskowitz for the wind at 10 m.
    pub fn pierson_moskowitz(wind_mps: f64) -> Result<Self, String> {
        if !(wind_mps > 0.0 && wind_mps.is_finite()) {
            return Err(format!(
                "Pierson–Moskowitz wind speed {wind_mps} m/s must be positive"
            ));
        }
        Ok(FrequencySpectrum::PiersonMoskowitz {
            wind_mps,
            omega0: GRAVITY / (U195_PER_U10 * wind_mps),
        })
    }

    /// From the scene IR.
    pub fn from_ir(s: &ir::WaveSpectrum) -> Result<Self, String> {
        match *s {
            ir::WaveSpectrum::Jonswap {
                wind_mps,
                fetch_m,
                gamma,
            } => Self::jonswap(wind_mps, fetch_m, gamma),
            ir::WaveSpectrum::PiersonMoskowitz { wind_mps } => Self::pierson_moskowitz(wind_mps),
        }
    }

    /// Wind speed at 10 m, m/s.
    pub fn wind_mps(&self) -> f64 {
        match *self {
            FrequencySpectrum::Jonswap { wind_mps, .. }
            | FrequencySpectrum::PiersonMoskowitz { wind_mps, .. } => wind_mps,
        }
    }

    /// Peak angular frequency ω_p, rad/s (PM: (4β/5)^{1/4} ω₀ = 0.877 ω₀).
    pub fn omega_peak(&self) -> f64 {
        match *self {
            FrequencySpectrum::Jonswap { omega_p, .. } => omega_p,
            FrequencySpectrum::PiersonMoskowitz { omega0, .. } => {
                (4.0 * PM_BETA / 5.0).powf(0.25) * omega0
            }
        }
    }

    /// S(ω) in m² s; 0 for ω ≤ 0 or NaN.
    pub fn density(&self, omega: f64) -> f64 {
        if !(omega > 0.0) || !omega.is_finite() {
            return 0.0;
        }
        let g2 = GRAVITY * GRAVITY;
        match *self {
            FrequencySpectrum::Jonswap {
                gamma,
                alpha,
                omega_p,
                ..
            } => {
                let r = omega_p / omega;
                let sigma = if omega <= omega_p { 0.07 } else { 0.09 };
                let d = (omega - omega_p) / (sigma * omega_p);
                let peak = (gamma.ln() * (-0.5 * d * d).exp()).exp();
                alpha * g2 * omega.powi(-5) * (-1.25 * r.powi(4)).exp() * peak
            }
            FrequencySpectrum::PiersonMoskowitz { omega0, .. } => {
                let r = omega0 / omega;
                PM_ALPHA * g2 * omega.powi(-5) * (-PM_BETA * r.powi(4)).exp()
            }
        }
    }

    /// Height variance m₀ = ∫₀^∞ S dω, m². PM: closed form. JONSWAP: Gauss–Legendre
    /// over [0.3, 30] ω_p in ln ω, where the peak factor is 1 beyond 30 ω_p, plus
    /// the exact PM-shaped tail ∫_{ω_c}^∞ = α g²/(5 ω_p⁴)(1 − e^{−1.25 (ω_p/ω_c)⁴});
    /// below 0.3 ω_p the spectrum is < e^{−154} of its peak.
    pub fn m0(&self) -> f64 {
        let g2 = GRAVITY * GRAVITY;
        match *self {
            FrequencySpectrum::PiersonMoskowitz { omega0, .. } => {
                PM_ALPHA * g2 / (4.0 * PM_BETA * omega0.powi(4))
            }
            FrequencySpectrum::Jonswap { alpha, omega_p, .. } => {
                let (a, b) = ((0.3 * omega_p).ln(), (30.0 * omega_p).ln());
                let body = integrate(
                    |x| {
                        let w = x.exp();
                        self.density(w) * w
                    },
                    a,
                    b,
                    200,
                    8,
                );
                let wc = 30.0 * omega_p;
                let tail = alpha * g2 / (5.0 * omega_p.powi(4))
                    * -(-1.25 * (omega_p / wc).powi(4)).exp_m1();
                body + tail
            }
        }
    }

    /// Significant wave height Hs = 4√m₀, m.
    pub fn significant_height(&self) -> f64 {
        4.0 * self.m0().sqrt()
    }
}
