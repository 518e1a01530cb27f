//! Bio-optical models of the water's constituents and the linear mixture rule.
//!
//! Each function is the published closed form evaluated at one wavelength; the
//! tables they need (Bricaud's A(λ), E(λ)) are passed in by the caller (the
//! stdlib carries them, with their citation, in `stdlib/data/`). Inputs that have
//! no physical meaning are clamped, never a panic: a negative or NaN
//! concentration or coefficient is treated as 0; a non-positive or NaN
//! wavelength gives 0. Wavelengths are in nm, coefficients in 1/m.

/// Phytoplankton absorption a_φ(λ) = A(λ) · Chl^{E(λ)} (1/m), Chl in mg m⁻³.
///
/// A. Bricaud, A. Morel, M. Babin, K. Allali, H. Claustre, "Variations of light
/// absorption by suspended particles with chlorophyll a concentration in oceanic
/// (case 1) waters", J. Geophys. Res. 103(C13), 31033–31044 (1998), Eq. 2 with
/// Table 2's A_φ, E_φ (e.g. 440 nm: A = 0.0378 m²/mg, E = 0.627). The same form,
/// with A_p, E_p, gives total particulate absorption. Fitted for
/// 0.02 ≤ Chl ≤ 25 mg m⁻³ in case-1 waters.
pub fn chlorophyll_absorption(a_coef: f64, e_coef: f64, chl: f64) -> f64 {
    let chl = nonneg(chl);
    let a = nonneg(a_coef);
    if chl == 0.0 || a == 0.0 || !e_coef.is_finite() {
        return 0.0;
    }
    a * chl.powf(e_coef)
}

/// [`chlorophyll_absorption`] over a spectrum: `a_coef[k]`, `e_coef[k]` per band.
/// The result has the length of the shorter table.
pub fn chlorophyll_absorption_spectrum(a_coef: &[f64], e_coef: &[f64], chl: f64) -> Vec<f64> {
    a_coef
        .iter()
        .zip(e_coef)
        .map(|(&a, &e)| chlorophyll_absorption(a, e, chl))
        .collect()
}

/// Coloured dissolved organic matter (CDOM, "gelbstoff") absorption
/// a_g(λ) = a_g(λ₀) exp(−S (λ − λ₀)) (1/m), S in 1/nm (typically 0.010–0.020,
/// 0.014 a common default).
///
/// A. Bricaud, A. Morel, L. Prieur, "Absorption by dissolved organic matter of
/// the sea (yellow substance) in the UV and visible domains", Limnol. Oceanogr.
/// 26, 43–53 (1981).
pub fn cdom_absorption(ag_ref: f64, slope_per_nm: f64, lambda_ref_nm: f64, lambda_nm: f64) -> f64 {
    exponential(ag_ref, slope_per_nm, lambda_ref_nm, lambda_nm)
}

/// Non-algal particle (detritus, minerals) absorption, the same exponential form
/// a_nap(λ) = a_nap(λ₀) exp(−S (λ − λ₀)), S ≈ 0.011 1/nm typical.
///
/// C. S. Roesler, M. J. Perry, K. L. Carder, "Modeling in situ phytoplankton
/// absorption from total absorption spectra in productive inland marine waters",
/// Limnol. Oceanogr. 34, 1510–1523 (1989); M. Babin et al., "Variations in the
/// light absorption coefficients of phytoplankton, nonalgal particles, and
/// dissolved organic matter in coastal waters around Europe", J. Geophys. Res.
/// 108(C7), 3211 (2003).
pub fn nap_absorption(anap_ref: f64, slope_per_nm: f64, lambda_ref_nm: f64, lambda_nm: f64) -> f64 {
    exponential(anap_ref, slope_per_nm, lambda_ref_nm, lambda_nm)
}

fn exponential(c_ref: f64, slope: f64, lambda_ref: f64, lambda: f64) -> f64 {
    let c = nonneg(c_ref);
    if c == 0.0 || !(lambda > 0.0) || !(lambda_ref > 0.0) || !slope.is_finite() {
        return 0.0;
    }
    let v = c * (-slope * (lambda - lambda_ref)).exp();
    if v.is_finite() { v } else { f64::MAX }
}

/// Particle scattering power law b_p(λ) = b_p(λ₀) (λ₀/λ)^n (1/m), n typically
/// 0–2 (n = 1 the classic value for oceanic particles).
///
/// H. R. Gordon, A. Morel, *Remote Assessment of Ocean Color for Interpretation
/// of Satellite Visible Imagery*, Springer (1983); Mobley 1994, *Light and
/// Water*, Eq. 3.40.
pub fn particle_scattering(bp_ref: f64, lambda_ref_nm: f64, exponent: f64, lambda_nm: f64) -> f64 {
    let b = nonneg(bp_ref);
    if b == 0.0 || !(lambda_nm > 0.0) || !(lambda_ref_nm > 0.0) || !exponent.is_finite() {
        return 0.0;
    }
    b * (lambda_ref_nm / lambda_nm).powf(exponent)
}

/// Weights wᵢ = bᵢ / b of the linear mixture rule (Mobley 1994, §3.10). Negative
/// or NaN entries count as 0; where b = Σ bᵢ = 0 every weight is 0 (no NaN).
pub fn mixture_weights(b: &[f64]) -> Vec<f64> {
    let total: f64 = b.iter().map(|&x| nonneg(x)).sum();
    if !(total > 0.0) || !total.is_finite() {
        return vec![0.0; b.len()];
    }
    b.iter().map(|&x| nonneg(x) / total).collect()
}

/// Inherent optical properties of a mixture at one wavelength.
#[derive(Clone, Debug, PartialEq)]
pub struct MixtureIops {
    /// Total absorption a = Σ aᵢ (1/m).
    pub a: f64,
    /// Total scattering b = Σ bᵢ (1/m).
    pub b: f64,
    /// Beam attenuation c = a + b (1/m).
    pub c: f64,
    /// Phase-function weights wᵢ = bᵢ/b (zeros where b = 0).
    pub weights: Vec<f64>,
}

/// The linear mixture rule of the source paper (Goodenough et al. 2006; Mobley
/// 1994 §3.10): a = Σ aᵢ, b = Σ bᵢ, β̃ = Σ (bᵢ/b) β̃ᵢ, for the constituents'
/// absorption `a_parts` and scattering `b_parts` (base medium included as one
/// of them). Negative or NaN parts count as 0.
pub fn mix(a_parts: &[f64], b_parts: &[f64]) -> MixtureIops {
    let a: f64 = a_parts.iter().map(|&x| nonneg(x)).sum();
    let b: f64 = b_parts.iter().map(|&x| nonneg(x)).sum();
    MixtureIops {
        a,
        b,
        c: a + b,
        weights: mixture_weights(b_parts),
    }
}

fn nonneg(x: f64) -> f64 {
    if x > 0.0 { x } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bricaud_matches_hand_values() {
        // 440 nm, Bricaud et al. 1998: A_phi = 0.0378, E_phi = 0.627 (abstract).
        // Chl = 1 → A; Chl = 2 → 0.0378 · 2^0.627 = 0.0378 · 1.5443503 = 0.0583764
        assert!((chlorophyll_absorption(0.0378, 0.627, 1.0) - 0.0378).abs() < 1e-15);
        let two_pow = (0.627 * std::f64::consts::LN_2).exp();
        assert!((two_pow - 1.544_350_3).abs() < 1e-7);
        assert!((chlorophyll_absorption(0.0378, 0.627, 2.0) - 0.058_376_44).abs() < 1e-8);
        // Chl = 0.1: 0.0378 · 0.1^0.627 = 0.0378 · 0.236047 = 0.00892261
        assert!((chlorophyll_absorption(0.0378, 0.627, 0.1) - 0.008_922_61).abs() < 1e-8);
        assert_eq!(chlorophyll_absorption(0.0378, 0.627, 0.0), 0.0);
        assert_eq!(chlorophyll_absorption(0.0378, 0.627, -3.0), 0.0);
        assert_eq!(chlorophyll_absorption(0.0378, 0.627, f64::NAN), 0.0);
        let v = chlorophyll_absorption_spectrum(&[0.0378, 0.02], &[0.627, 0.7], 1.0);
        assert_eq!(v, vec![0.0378, 0.02]);
    }

    #[test]
    fn bricaud_table_at_440_matches_abstract() {
        // The stdlib table (copied from Bricaud et al. 1998) at 440 nm.
        let text = include_str!("../../stdlib/data/bricaud_1998.shoal");
        let row = text
            .lines()
            .map(str::trim)
            .find(|l| l.starts_with("440 ") || l.starts_with("440\t"))
            .expect("440 nm row");
        let nums: Vec<f64> = row
            .split_whitespace()
            .filter_map(|s| s.parse().ok())
            .collect();
        // Some column is A_phi = 0.0378 and the one after it E_phi = 0.627.
        let i = nums
            .iter()
            .position(|v| (v - 0.0378).abs() < 5e-5)
            .expect("A_phi(440) = 0.0378");
        assert!((nums[i + 1] - 0.627).abs() < 5e-4);
    }

    #[test]
    fn cdom_and_nap_match_hand_values() {
        // a_g(440) = 0.4, S = 0.014: at 500 nm 0.4·e^{−0.84} = 0.172692…
        let v = cdom_absorption(0.4, 0.014, 440.0, 500.0);
        assert!((v - 0.4 * 0.431_710_523_8).abs() < 1e-9, "{v}");
        // at 400 nm 0.4·e^{0.56} = 0.700 270…
        let v = cdom_absorption(0.4, 0.014, 440.0, 400.0);
        assert!((v - 0.4 * 1.750_672_500_3).abs() < 1e-9);
        assert_eq!(cdom_absorption(0.4, 0.014, 440.0, 440.0), 0.4);
        let v = nap_absorption(0.1, 0.011, 443.0, 543.0);
        assert!((v - 0.1 * (-1.1f64).exp()).abs() < 1e-15);
        assert!((0.1 * (-1.1f64).exp() - 0.033_287_1).abs() < 1e-7);
        assert_eq!(cdom_absorption(-1.0, 0.014, 440.0, 500.0), 0.0);
        assert_eq!(cdom_absorption(0.4, 0.014, 440.0, -5.0), 0.0);
    }

    #[test]
    fn particle_scattering_matches_hand_values() {
        // 1.5 (550/440)^1 = 1.875
        assert!((particle_scattering(1.5, 550.0, 1.0, 440.0) - 1.875).abs() < 1e-12);
        // 0.3 (550/700)^2 = 0.3 · 0.617347 = 0.185204
        assert!((particle_scattering(0.3, 550.0, 2.0, 700.0) - 0.185_204_08).abs() < 1e-7);
        assert_eq!(particle_scattering(1.0, 550.0, 0.0, 400.0), 1.0);
        assert_eq!(particle_scattering(1.0, 550.0, 1.0, 0.0), 0.0);
    }

    #[test]
    fn mixture_rule_adds_and_weights() {
        let m = mix(&[0.01, 0.05, 0.2], &[0.002, 0.0, 0.198]);
        assert!((m.a - 0.26).abs() < 1e-15);
        assert!((m.b - 0.2).abs() < 1e-15);
        assert!((m.c - 0.46).abs() < 1e-15);
        assert!((m.weights[0] - 0.01).abs() < 1e-15);
        assert_eq!(m.weights[1], 0.0);
        assert!((m.weights[2] - 0.99).abs() < 1e-15);
        // No scattering: zero weights, no NaN.
        let m = mix(&[0.1], &[0.0, 0.0]);
        assert_eq!(m.weights, vec![0.0, 0.0]);
        assert_eq!(m.b, 0.0);
        assert_eq!(mixture_weights(&[]), Vec::<f64>::new());
        assert_eq!(mixture_weights(&[f64::NAN, 1.0]), vec![0.0, 1.0]);
    }
}
