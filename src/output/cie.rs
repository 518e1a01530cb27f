//! Spectral → colour: CIE 1931 matching functions, chromatic adaptation,
//! XYZ → sRGB.
//!
//! Why here: the preview PNG must show what a human observer would see of
//! the spectral radiance, not an arbitrary band-to-RGB mapping, so that a
//! turbid green harbour looks green and clear blue water looks blue.
//!
//! * Matching functions: the CIE 1931 2° standard observer, 1 nm table
//!   (`cie1931_table.rs`, generated from `shared/data/cie1931_2deg_cmf.csv`
//!   by `tools/gen_cie1931_table.py`; citation in that file), linearly
//!   interpolated; zero outside 360–830 nm.
//! * Bands are integrated over their full width: band `b` with centre `c`
//!   and width `w` carries a spectral radiance taken constant over
//!   `[c − w/2, c + w/2]`, so its tristimulus weight is `∫ x̄(λ) dλ` over that
//!   interval (exact for the piecewise-linear table), not `x̄(c)·w`.
//! * XYZ → linear sRGB: IEC 61966-2-1:1999 (sRGB), matrix as published
//!   there (D65 white, 4-decimal coefficients).
//! * Chromatic adaptation: the linearised Bradford transform (Lam 1985;
//!   as used by ICC v4 and CIECAM97s) from a chosen scene white to D65.
//!   [`WhiteBalance::EqualEnergy`] makes a flat (equal-energy, CIE
//!   illuminant E) spectrum render neutral grey; [`WhiteBalance::Illuminant`]
//!   does the same for any spectrum on the band grid (e.g. the sun's);
//!   [`WhiteBalance::None`] treats XYZ as D65-relative (a flat spectrum then
//!   looks slightly pink).

use super::cie1931_table::{CIE1931_START_NM, CIE1931_STEP_NM, CIE1931_XYZ};

/// CIE 1931 2° x̄, ȳ, z̄ at `nm`, linearly interpolated; 0 outside the table.
pub fn cmf(nm: f64) -> [f64; 3] {
    if !nm.is_finite() {
        return [0.0; 3];
    }
    let t = (nm - CIE1931_START_NM) / CIE1931_STEP_NM;
    let last = (CIE1931_XYZ.len() - 1) as f64;
    if t < 0.0 || t > last {
        return [0.0; 3];
    }
    let i = (t.floor() as usize).min(CIE1931_XYZ.len() - 2);
    let f = t - i as f64;
    let (a, b) = (CIE1931_XYZ[i], CIE1931_XYZ[i + 1]);
    [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * f)
}

/// `∫_lo^hi (x̄, ȳ, z̄) dλ` (nm), exact for the linearly interpolated table.
pub fn cmf_integral(lo: f64, hi: f64) -> [f64; 3] {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return [0.0; 3];
    }
    let t_end = CIE1931_START_NM + CIE1931_STEP_NM * (CIE1931_XYZ.len() - 1) as f64;
    let (lo, hi) = (lo.max(CIE1931_START_NM), hi.min(t_end));
    if hi <= lo {
        return [0.0; 3];
    }
    // Break at table nodes; trapezoid on each linear piece is exact.
    let mut acc = [0.0; 3];
    let mut a = lo;
    while a < hi {
        let next_node = CIE1931_START_NM
            + CIE1931_STEP_NM * (((a - CIE1931_START_NM) / CIE1931_STEP_NM).floor() + 1.0);
        let b = next_node.min(hi);
        let (fa, fb) = (cmf(a), cmf(b));
        for k in 0..3 {
            acc[k] += 0.5 * (fa[k] + fb[k]) * (b - a);
        }
        a = b;
    }
    acc
}

/// Per-band tristimulus weights `∫_band (x̄, ȳ, z̄) dλ` for bands with the
/// given centres and widths (nm). `X = Σ_b L_b · w_b[0]`, etc.
pub fn band_weights(center_nm: &[f64], width_nm: &[f64]) -> Vec<[f64; 3]> {
    center_nm
        .iter()
        .zip(width_nm)
        .map(|(&c, &w)| cmf_integral(c - 0.5 * w, c + 0.5 * w))
        .collect()
}

/// Tristimulus values of a band spectrum under the weights of [`band_weights`].
pub fn spectrum_to_xyz(values: &[f64], weights: &[[f64; 3]]) -> [f64; 3] {
    let mut xyz = [0.0; 3];
    for (v, w) in values.iter().zip(weights) {
        for k in 0..3 {
            xyz[k] += v * w[k];
        }
    }
    xyz
}

/// XYZ → linear sRGB, IEC 61966-2-1:1999 (D65 reference white).
pub const XYZ_TO_SRGB: [[f64; 3]; 3] = [
    [3.2406, -1.5372, -0.4986],
    [-0.9689, 1.8758, 0.0415],
    [0.0557, -0.2040, 1.0570],
];

/// CIE D65 white point, XYZ with Y = 1 (CIE 015:2018; x = 0.3127, y = 0.3290).
pub const D65_WHITE: [f64; 3] = [0.950_47, 1.0, 1.088_83];

/// Bradford cone-response matrix (Lam 1985; Lindbloom's tabulation).
const BRADFORD: [[f64; 3]; 3] = [
    [0.8951, 0.2664, -0.1614],
    [-0.7502, 1.7135, 0.0367],
    [0.0389, -0.0685, 1.0296],
];

/// 3×3 matrix product `a · b`.
pub fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

/// `m · v`.
pub fn mat_vec(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
}

/// Inverse of a 3×3 matrix (adjugate / determinant); `None` if singular.
pub fn mat_inv(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c =
        |r0: usize, r1: usize, c0: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    let det = m[0][0] * c(1, 2, 1, 2) - m[0][1] * c(1, 2, 0, 2) + m[0][2] * c(1, 2, 0, 1);
    if !(det.is_finite() && det.abs() > 1e-300) {
        return None;
    }
    let adj = [
        [c(1, 2, 1, 2), -c(0, 2, 1, 2), c(0, 1, 1, 2)],
        [-c(1, 2, 0, 2), c(0, 2, 0, 2), -c(0, 1, 0, 2)],
        [c(1, 2, 0, 1), -c(0, 2, 0, 1), c(0, 1, 0, 1)],
    ];
    Some(adj.map(|row| row.map(|v| v / det)))
}

/// Bradford adaptation matrix taking colours seen under white `src` (XYZ)
/// to the corresponding colours under `dst`. Identity if `src` is degenerate.
pub fn bradford(src: [f64; 3], dst: [f64; 3]) -> [[f64; 3]; 3] {
    let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let (s, d) = (mat_vec(&BRADFORD, src), mat_vec(&BRADFORD, dst));
    if s.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return identity;
    }
    let scale = [
        [d[0] / s[0], 0.0, 0.0],
        [0.0, d[1] / s[1], 0.0],
        [0.0, 0.0, d[2] / s[2]],
    ];
    match mat_inv(&BRADFORD) {
        Some(inv) => mat_mul(&inv, &mat_mul(&scale, &BRADFORD)),
        None => identity,
    }
}

/// Which spectrum the preview shows as neutral.
#[derive(Clone, Debug, PartialEq)]
pub enum WhiteBalance {
    /// No adaptation: XYZ taken as D65-relative.
    None,
    /// A flat spectral radiance (CIE illuminant E) renders neutral.
    EqualEnergy,
    /// This spectrum (one value per band of the image) renders neutral.
    Illuminant(Vec<f64>),
}

/// The XYZ → linear sRGB matrix including white balance, for an image
/// with the given band weights. The scene white is normalised to Y = 1 so
/// the adaptation does not change luminance scale.
pub fn xyz_to_rgb_balanced(wb: &WhiteBalance, weights: &[[f64; 3]]) -> [[f64; 3]; 3] {
    let white = match wb {
        WhiteBalance::None => return XYZ_TO_SRGB,
        // Equal-energy white: X = Y = Z for the CIE 1931 observer up to the
        // table's rounding; use the table's own integrals so "flat" is exactly neutral.
        WhiteBalance::EqualEnergy => {
            let all = cmf_integral(CIE1931_START_NM, 1e9);
            [all[0] / all[1], 1.0, all[2] / all[1]]
        }
        WhiteBalance::Illuminant(s) => {
            let xyz = spectrum_to_xyz(s, weights);
            if !(xyz[1].is_finite() && xyz[1] > 0.0) {
                return XYZ_TO_SRGB;
            }
            [xyz[0] / xyz[1], 1.0, xyz[2] / xyz[1]]
        }
    };
    mat_mul(&XYZ_TO_SRGB, &bradford(white, D65_WHITE))
}

/// sRGB transfer function (IEC 61966-2-1): linear \[0, 1\] → encoded \[0, 1\].
/// Input is clamped to \[0, 1\]; NaN gives 0.
pub fn srgb_encode(c: f64) -> f64 {
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_spot_values() {
        // Literature values (shared/data README spot checks; CIE 015 tables).
        assert!((cmf(555.0)[1] - 1.0).abs() < 1e-9);
        assert!((cmf(600.0)[0] - 1.0622).abs() < 1e-9);
        assert_eq!(cmf(359.0), [0.0; 3]);
        assert_eq!(cmf(f64::NAN), [0.0; 3]);
        // Interpolation halfway between 555 and 556.
        let (a, b) = (cmf(555.0), cmf(556.0));
        let m = cmf(555.5);
        assert!((m[1] - 0.5 * (a[1] + b[1])).abs() < 1e-15);
    }

    #[test]
    fn equal_energy_sums_are_equal() {
        // Equal-energy white has chromaticity (1/3, 1/3): ∫x̄ = ∫ȳ = ∫z̄ (CIE 1931
        // normalisation), ≈ 106.86 over 360–830 nm.
        let s = cmf_integral(0.0, 2000.0);
        assert!((s[1] - 106.857).abs() < 0.01, "{s:?}");
        assert!(
            (s[0] / s[1] - 1.0).abs() < 1e-3 && (s[2] / s[1] - 1.0).abs() < 1e-3,
            "{s:?}"
        );
    }

    #[test]
    fn band_integral_matches_trapezoid_over_rows() {
        // Independent: trapezoid sum over the table rows 500..510.
        let mut t = [0.0; 3];
        for i in 140..150 {
            for k in 0..3 {
                t[k] += 0.5 * (CIE1931_XYZ[i][k] + CIE1931_XYZ[i + 1][k]);
            }
        }
        let w = band_weights(&[505.0], &[10.0])[0];
        for k in 0..3 {
            assert!((w[k] - t[k]).abs() < 1e-12);
        }
        // Fractional edges: splitting an interval adds up.
        let a = cmf_integral(500.3, 503.7);
        let b = cmf_integral(503.7, 509.2);
        let c = cmf_integral(500.3, 509.2);
        for k in 0..3 {
            assert!((a[k] + b[k] - c[k]).abs() < 1e-12);
        }
    }

    #[test]
    fn srgb_matrix_maps_d65_to_white() {
        let rgb = mat_vec(&XYZ_TO_SRGB, D65_WHITE);
        for c in rgb {
            assert!((c - 1.0).abs() < 2e-4, "{rgb:?}");
        }
        // Bradford of a white onto itself is the identity; src → dst maps src to dst.
        let m = bradford(D65_WHITE, D65_WHITE);
        for (i, row) in m.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        let e = [1.0, 1.0, 1.0];
        let to = mat_vec(&bradford(e, D65_WHITE), e);
        for k in 0..3 {
            assert!((to[k] - D65_WHITE[k]).abs() < 1e-12);
        }
    }

    #[test]
    fn srgb_transfer_function() {
        assert_eq!(srgb_encode(0.0), 0.0);
        assert!((srgb_encode(1.0) - 1.0).abs() < 1e-12);
        // Continuity at the breakpoint (the standard's constants are chosen for it).
        let a = 12.92 * 0.003_130_8;
        let b = 1.055 * 0.003_130_8f64.powf(1.0 / 2.4) - 0.055;
        assert!((a - b).abs() < 1e-6);
        // Middle grey 0.18 encodes to ≈ 0.4614.
        assert!((srgb_encode(0.18) - 0.4614).abs() < 1e-3);
        assert_eq!(srgb_encode(f64::NAN), 0.0);
    }
}
