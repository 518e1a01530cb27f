//! The wind-driven air/water interface: wave spectra, dispersion, directional
//! spreading, FFT height-field synthesis, and the Cox–Munk microfacet model for
//! the waves finer than the grid.
//!
//! Pipeline: a [`FrequencySpectrum`] S(ω) (JONSWAP or Pierson–Moskowitz) and a
//! [`Spreading`] D(θ; ω) give the wavenumber spectrum Ψ(k) through the
//! [`dispersion`] relation ([`DirectionalSpectrum`]); [`WaveField`] synthesises a
//! periodic height field from it with seeded random phases; the slope variance
//! the grid cannot resolve goes to the microfacets of [`cox_munk`], so that the
//! total mean square slope is Cox & Munk's for the wind.

pub mod cox_munk;
pub mod directional;
pub mod dispersion;
pub mod spectrum;
pub mod spreading;
pub mod synthesis;

pub use cox_munk::{
    FacetSample, beckmann_d, bsdf, cox_munk_slope_variance, sample_facet, sample_normal, smith_g1,
    subgrid_slope_variance,
};
pub use directional::DirectionalSpectrum;
pub use spectrum::{FrequencySpectrum, GRAVITY};
pub use spreading::Spreading;
pub use synthesis::WaveField;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics::testutil::simpson;

    #[test]
    fn pierson_moskowitz_m0_is_closed_form_and_hs_is_0_21_u2_over_g() {
        // Numerical ∫S dω against the closed form α g²/(4β ω₀⁴).
        let p = FrequencySpectrum::pierson_moskowitz(12.0).unwrap();
        let num = simpson(
            |x| p.density(x.exp()) * x.exp(),
            (0.05f64).ln(),
            (200.0f64).ln(),
            20_000,
        );
        assert!((num / p.m0() - 1.0).abs() < 1e-6, "{num} vs {}", p.m0());
        // Hs ≈ 0.21 U₁₉.₅²/g (Pierson & Moskowitz 1964).
        let u195 = 12.0 * spectrum::U195_PER_U10;
        let hs = p.significant_height();
        assert!(
            (hs / (0.21 * u195 * u195 / GRAVITY) - 1.0).abs() < 0.01,
            "Hs {hs}"
        );
        // Peak at 0.877 ω₀: S'(ω_p) = 0.
        let wp = p.omega_peak();
        assert!(p.density(wp) > p.density(wp * 1.01) && p.density(wp) > p.density(wp * 0.99));
    }

    #[test]
    fn jonswap_fetch_laws_and_m0() {
        // U = 10 m/s, F = 100 km: X̃ = gF/U² = 9806.65.
        let j = FrequencySpectrum::jonswap(10.0, 100e3, 3.3).unwrap();
        let x: f64 = GRAVITY * 100e3 / 100.0;
        let FrequencySpectrum::Jonswap { alpha, omega_p, .. } = j else {
            unreachable!()
        };
        assert!((alpha - 0.076 * x.powf(-0.22)).abs() < 1e-15);
        assert!(
            (omega_p - 2.0 * std::f64::consts::PI * 3.5 * GRAVITY / 10.0 * x.powf(-0.33)).abs()
                < 1e-12
        );
        // m0 by an independent rule over a wide range.
        let num = simpson(
            |x| j.density(x.exp()) * x.exp(),
            (0.05f64).ln(),
            (500.0f64).ln(),
            40_000,
        );
        assert!((num / j.m0() - 1.0).abs() < 1e-6, "{num} vs {}", j.m0());
        // Peak enhancement: S(ω_p) = γ × the PM-shaped S without it.
        let pm_shape = alpha * GRAVITY * GRAVITY * omega_p.powi(-5) * (-1.25f64).exp();
        assert!((j.density(omega_p) / pm_shape - 3.3).abs() < 1e-12);
        assert!(FrequencySpectrum::jonswap(0.0, 1e3, 3.3).is_err());
        assert!(FrequencySpectrum::jonswap(5.0, -1.0, 3.3).is_err());
        assert!(FrequencySpectrum::jonswap(5.0, 1e3, 0.5).is_err());
    }
}
