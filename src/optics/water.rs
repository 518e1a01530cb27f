//! Pure-water optical constants.

/// Quan & Fry (1995) coefficients n0..n9, from
/// X. Quan and E. S. Fry, "Empirical equation for the index of refraction of
/// seawater," Appl. Opt. 34(18), 3477-3480 (1995); read from
/// twright1521/OceanColorPolarizationModel_V2 SeaWaterIOPs.m (see the data README).
const QUAN_FRY: [f64; 10] = [
    1.31405, 1.779e-4, -1.05e-6, 1.6e-8, -2.02e-6, 15.868, 0.01155, -0.00423, -4382.0, 1.1455e6,
];

/// Refractive index of seawater relative to air (Quan & Fry 1995), λ in nm,
/// T in °C, S in psu. Nominal validity 400–700 nm, 0–30 °C, 0–35 psu.
pub fn quan_fry_index(lambda_nm: f64, t_c: f64, s_psu: f64) -> f64 {
    let n = QUAN_FRY;
    let (l, t, s) = (lambda_nm, t_c, s_psu);
    n[0] + (n[1] + n[2] * t + n[3] * t * t) * s
        + n[4] * t * t
        + (n[5] + n[6] * s + n[7] * t) / l
        + n[8] / (l * l)
        + n[9] / (l * l * l)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn quan_fry_matches_the_published_check_values() {
        // Check values from the data file's header (evaluated from the published coefficients).
        assert!((quan_fry_index(589.3, 20.0, 0.0) - 1.333004).abs() < 5e-7);
        assert!((quan_fry_index(589.3, 20.0, 35.0) - 1.339406).abs() < 5e-7);
        assert!((quan_fry_index(450.0, 20.0, 0.0) - 1.339247).abs() < 5e-7);
    }
}
