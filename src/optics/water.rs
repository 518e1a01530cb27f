//! The base medium: pure (sea) water's absorption, scattering and refractive
//! index.
//!
//! - Absorption comes from a table (Pope & Fry 1997, Smith & Baker 1981, in the
//!   stdlib's data modules) read by [`interp_linear`]: linear interpolation, and an
//!   error — never an extrapolation — outside the table.
//! - Scattering is Morel's (1974) power law [`morel_scattering`].
//! - The refractive index is Quan & Fry (1995) [`quan_fry_1995`] (sea water,
//!   relative to air, 400–700 nm) or IAPWS R9-97 [`iapws_1997`] (pure water,
//!   relative to vacuum, 0.2–1.1 µm). The checked forms return an error outside
//!   their published validity; the `_unchecked` forms evaluate anyway for
//!   callers that have decided to extrapolate (and said so).
//!
//! The pure-water phase function (β̃ ∝ 1 + 0.835 cos²ψ) is
//! [`crate::optics::phase`]'s `Water` variant.

use std::fmt;

// ---------------------------------------------------------------------------
// Tables

/// A wavelength (or any abscissa) outside a table's range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutOfRange {
    /// The requested abscissa.
    pub x: f64,
    /// First abscissa of the table (+∞ for an empty table).
    pub min: f64,
    /// Last abscissa of the table (−∞ for an empty table).
    pub max: f64,
}

impl fmt::Display for OutOfRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.min > self.max {
            write!(f, "{} cannot be looked up in an empty table", self.x)
        } else {
            write!(
                f,
                "{} is outside the table's range [{}, {}]",
                self.x, self.min, self.max
            )
        }
    }
}

impl std::error::Error for OutOfRange {}

/// Linear interpolation in a table (xs strictly increasing). x outside
/// `[xs[0], xs[last]]` — or NaN — is an [`OutOfRange`] error carrying the table's
/// range; there is no extrapolation. Only the common length of `xs` and `ys` is
/// used. Monotonicity is the caller's contract (checked once by [`Table::new`]);
/// a non-monotone table gives some value between neighbouring ys, never a panic.
pub fn interp_linear(xs: &[f64], ys: &[f64], x: f64) -> Result<f64, OutOfRange> {
    let n = xs.len().min(ys.len());
    if n == 0 {
        return Err(OutOfRange {
            x,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
        });
    }
    let (lo, hi) = (xs[0], xs[n - 1]);
    if !(x >= lo && x <= hi) {
        return Err(OutOfRange {
            x,
            min: lo,
            max: hi,
        });
    }
    if n == 1 {
        return Ok(ys[0]);
    }
    // First index with xs[i] > x, so xs[i-1] <= x < xs[i].
    let i = xs[..n].partition_point(|&v| v <= x).clamp(1, n - 1);
    let (x0, x1, y0, y1) = (xs[i - 1], xs[i], ys[i - 1], ys[i]);
    if x1 == x0 {
        return Ok(y0);
    }
    let f = ((x - x0) / (x1 - x0)).clamp(0.0, 1.0);
    Ok(y0 + f * (y1 - y0))
}

/// A validated table y(x): same lengths, at least one point, finite values,
/// strictly increasing x.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    xs: Vec<f64>,
    ys: Vec<f64>,
}

impl Table {
    pub fn new(xs: Vec<f64>, ys: Vec<f64>) -> Result<Table, String> {
        if xs.len() != ys.len() {
            return Err(format!(
                "table has {} abscissae but {} values",
                xs.len(),
                ys.len()
            ));
        }
        if xs.is_empty() {
            return Err("table is empty".into());
        }
        if xs.iter().chain(&ys).any(|v| !v.is_finite()) {
            return Err("table contains a non-finite number".into());
        }
        if let Some(w) = xs.windows(2).find(|w| w[1] <= w[0]) {
            return Err(format!(
                "table abscissae not increasing at {} → {}",
                w[0], w[1]
            ));
        }
        Ok(Table { xs, ys })
    }

    /// y(x) by [`interp_linear`].
    pub fn at(&self, x: f64) -> Result<f64, OutOfRange> {
        interp_linear(&self.xs, &self.ys, x)
    }

    /// (first, last) abscissa.
    pub fn range(&self) -> (f64, f64) {
        (self.xs[0], self.xs[self.xs.len() - 1])
    }
}

/// Pure-water absorption a_w(λ) (1/m) from a tabulated spectrum, e.g. Pope & Fry
/// (1997, Appl. Opt. 36, 8710–8723; 380–727.5 nm) or Smith & Baker (1981, Appl.
/// Opt. 20, 177–184; 200–800 nm), both in the stdlib's data modules.
pub fn pure_water_absorption(table: &Table, lambda_nm: f64) -> Result<f64, OutOfRange> {
    table.at(lambda_nm)
}

// ---------------------------------------------------------------------------
// Scattering

/// Morel (1974) spectral exponent: b_w(λ) = b_w(λ₀)(λ₀/λ)^4.32.
/// A. Morel, "Optical properties of pure water and pure sea water", in *Optical
/// Aspects of Oceanography*, N. G. Jerlov, E. Steemann Nielsen (eds.), Academic
/// Press, 1974, pp. 1–24. (Value as used by WASI/SABER, NASA OCSSW, Riops; see
/// data/pure_water_scattering_morel_1974_parameters.csv.)
pub const MOREL_EXPONENT: f64 = 4.32;
/// Morel (1974) pure *fresh* water total scattering at 500 nm, 1/m
/// (= 2 × b_b = 2 × 0.00111, from raphidoc/SABER `retrive.rb.spectral.R`).
pub const MOREL_B500_FRESH: f64 = 0.00222;
/// Morel (1974) pure *sea* water (S = 35–38) total scattering at 500 nm, 1/m
/// (= 2 × b_b = 2 × 0.00144, same source).
pub const MOREL_B500_SEA: f64 = 0.00288;
/// Morel's salinity enhancement: b_sw = b_w (1 + 0.3 S/37) (quoted by J. Werdell,
/// NASA b_sw routine, 2008).
pub const MOREL_SALINITY_FACTOR: f64 = 0.3 / 37.0;

/// Which of Morel's two pure-water cases.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WaterKind {
    Fresh,
    Sea,
}

/// Morel (1974) molecular scattering coefficient b_w(λ), 1/m. Nominal range
/// 350–700 nm (the power law is the molecular λ^-4 law corrected for the
/// dispersion of n). A non-positive or NaN wavelength gives 0.
pub fn morel_scattering(lambda_nm: f64, kind: WaterKind) -> f64 {
    if !(lambda_nm > 0.0) {
        return 0.0;
    }
    let b500 = match kind {
        WaterKind::Fresh => MOREL_B500_FRESH,
        WaterKind::Sea => MOREL_B500_SEA,
    };
    b500 * (500.0 / lambda_nm).powf(MOREL_EXPONENT)
}

/// Morel (1974) scattering at salinity S (psu): the fresh-water value times
/// 1 + 0.3 S/37. Negative or NaN salinity is taken as 0.
pub fn morel_scattering_salinity(lambda_nm: f64, salinity_psu: f64) -> f64 {
    let s = if salinity_psu > 0.0 {
        salinity_psu
    } else {
        0.0
    };
    morel_scattering(lambda_nm, WaterKind::Fresh) * (1.0 + MOREL_SALINITY_FACTOR * s)
}

// ---------------------------------------------------------------------------
// Refractive index

/// An argument outside a model's published validity.
#[derive(Clone, Debug, PartialEq)]
pub struct ValidityError {
    pub model: &'static str,
    pub quantity: &'static str,
    pub value: f64,
    pub min: f64,
    pub max: f64,
}

impl fmt::Display for ValidityError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {} = {} is outside its validity [{}, {}]",
            self.model, self.quantity, self.value, self.min, self.max
        )
    }
}

impl std::error::Error for ValidityError {}

fn check(
    model: &'static str,
    quantity: &'static str,
    value: f64,
    min: f64,
    max: f64,
) -> Result<(), ValidityError> {
    if value >= min && value <= max {
        Ok(())
    } else {
        Err(ValidityError {
            model,
            quantity,
            value,
            min,
            max,
        })
    }
}

/// Quan & Fry (1995) coefficients n0…n9: X. Quan, E. S. Fry, "Empirical equation
/// for the index of refraction of seawater", Appl. Opt. 34(18), 3477–3480 (1995),
/// fitted to the Austin & Halikas (1976) data. Read from
/// twright1521/OceanColorPolarizationModel_V2 `SeaWaterIOPs.m`, identical to the
/// S = 0 form on the Ocean Optics Web Book's "Water" page.
pub const QUAN_FRY_COEFFS: [f64; 10] = [
    1.31405, 1.779e-4, -1.05e-6, 1.6e-8, -2.02e-6, 15.868, 0.01155, -0.00423, -4382.0, 1.1455e6,
];

/// The wavelengths (nm) of the Austin & Halikas data Quan & Fry fitted.
pub const QUAN_FRY_WAVELENGTH_NM: [f64; 2] = [400.0, 700.0];
/// The temperatures (°C) of the Austin & Halikas data Quan & Fry fitted.
pub const QUAN_FRY_TEMPERATURE_C: [f64; 2] = [0.0, 30.0];
/// The salinities (psu) of that data.
pub const QUAN_FRY_SALINITY_PSU: [f64; 2] = [0.0, 35.0];

/// Refractive index of sea water relative to air, Quan & Fry (1995):
/// n = n0 + (n1 + n2T + n3T²)S + n4T² + (n5 + n6S + n7T)/λ + n8/λ² + n9/λ³,
/// λ in nm, T in °C, S in psu. Errors outside the fit: 400–700 nm, 0–30 °C,
/// 0–35 psu.
pub fn quan_fry_1995(lambda_nm: f64, temp_c: f64, salinity_psu: f64) -> Result<f64, ValidityError> {
    const M: &str = "Quan & Fry (1995) refractive index";
    let [l0, l1] = QUAN_FRY_WAVELENGTH_NM;
    check(M, "wavelength (nm)", lambda_nm, l0, l1)?;
    let ([t0, t1], [s0, s1]) = (QUAN_FRY_TEMPERATURE_C, QUAN_FRY_SALINITY_PSU);
    check(M, "temperature (°C)", temp_c, t0, t1)?;
    check(M, "salinity (psu)", salinity_psu, s0, s1)?;
    Ok(quan_fry_1995_unchecked(lambda_nm, temp_c, salinity_psu))
}

/// [`quan_fry_1995`] without the validity check (extrapolation is the caller's
/// responsibility). NaN in, NaN out; λ ≤ 0 gives NaN.
pub fn quan_fry_1995_unchecked(lambda_nm: f64, temp_c: f64, salinity_psu: f64) -> f64 {
    if !(lambda_nm > 0.0) {
        return f64::NAN;
    }
    let c = QUAN_FRY_COEFFS;
    let (l, t, s) = (lambda_nm, temp_c, salinity_psu);
    c[0] + (c[1] + c[2] * t + c[3] * t * t) * s
        + c[4] * t * t
        + (c[5] + c[6] * s + c[7] * t) / l
        + c[8] / (l * l)
        + c[9] / (l * l * l)
}

/// IAPWS R9-97 coefficients a0…a7 and the reduced resonance wavelengths
/// λ̄_UV, λ̄_IR: "Release on the refractive index of ordinary water substance as a
/// function of wavelength, temperature and pressure" (IAPWS, 1997); A. H.
/// Harvey, J. S. Gallagher, J. M. H. Levelt Sengers, J. Phys. Chem. Ref. Data 27,
/// 761–774 (1998). Read from jjgomera/iapws `iapws/_iapws.py` (`_Refractive`).
pub const IAPWS_A: [f64; 8] = [
    0.244257733,
    0.974634476e-2,
    -0.373234996e-2,
    0.268678472e-3,
    0.158920570e-2,
    0.245934259e-2,
    0.900704920,
    -0.166626219e-1,
];
/// λ̄_UV of IAPWS R9-97.
pub const IAPWS_LAMBDA_UV: f64 = 0.229202;
/// λ̄_IR of IAPWS R9-97.
pub const IAPWS_LAMBDA_IR: f64 = 5.432937;

/// Refractive index of pure water relative to vacuum, IAPWS R9-97:
///
///   (n²−1)/(n²+2) = ρ̄ [a0 + a1ρ̄ + a2T̄ + a3λ̄²T̄ + a4/λ̄² + a5/(λ̄²−λ̄_UV²)
///                   + a6/(λ̄²−λ̄_IR²) + a7ρ̄²],
///
/// with ρ̄ = ρ/(1000 kg m⁻³), T̄ = T/273.15 K, λ̄ = λ/0.589 µm. Density in
/// kg/m³, temperature in K, vacuum wavelength in µm. Errors outside the
/// release's validity: 0.2–1.1 µm, 261.15–773.15 K, 0–1060 kg/m³.
pub fn iapws_1997(rho_kg_m3: f64, temp_k: f64, lambda_um: f64) -> Result<f64, ValidityError> {
    const M: &str = "IAPWS R9-97 refractive index";
    check(M, "wavelength (µm)", lambda_um, 0.2, 1.1)?;
    check(M, "temperature (K)", temp_k, 261.15, 773.15)?;
    check(M, "density (kg/m³)", rho_kg_m3, 0.0, 1060.0)?;
    Ok(iapws_1997_unchecked(rho_kg_m3, temp_k, lambda_um))
}

/// [`iapws_1997`] without the validity check. NaN where the formula has no
/// real solution (at its resonances, or for a negative density).
pub fn iapws_1997_unchecked(rho_kg_m3: f64, temp_k: f64, lambda_um: f64) -> f64 {
    let a = IAPWS_A;
    let r = rho_kg_m3 / 1000.0;
    let t = temp_k / 273.15;
    let l2 = (lambda_um / 0.589).powi(2);
    let ls = a[0]
        + a[1] * r
        + a[2] * t
        + a[3] * l2 * t
        + a[4] / l2
        + a[5] / (l2 - IAPWS_LAMBDA_UV * IAPWS_LAMBDA_UV)
        + a[6] / (l2 - IAPWS_LAMBDA_IR * IAPWS_LAMBDA_IR)
        + a[7] * r * r;
    let c = ls * r;
    ((1.0 + 2.0 * c) / (1.0 - c)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The numeric rows between `{` and `}` of a stdlib data module.
    fn rows(text: &str) -> Vec<Vec<f64>> {
        let mut inside = false;
        let mut out = Vec::new();
        for line in text.lines() {
            if line.contains('{') {
                inside = true;
                continue;
            }
            if line.contains('}') {
                break;
            }
            if inside {
                let v: Vec<f64> = line
                    .split_whitespace()
                    .filter_map(|s| s.parse().ok())
                    .collect();
                if !v.is_empty() {
                    out.push(v);
                }
            }
        }
        out
    }

    fn pope_fry() -> Table {
        let r = rows(include_str!("../../stdlib/data/pope_fry_1997.shoal"));
        Table::new(
            r.iter().map(|v| v[0]).collect(),
            r.iter().map(|v| v[1]).collect(),
        )
        .unwrap()
    }

    #[test]
    fn interp_linear_interpolates_and_refuses_to_extrapolate() {
        let xs = [400.0, 410.0, 430.0];
        let ys = [1.0, 2.0, 0.0];
        assert_eq!(interp_linear(&xs, &ys, 400.0), Ok(1.0));
        assert_eq!(interp_linear(&xs, &ys, 430.0), Ok(0.0));
        assert!((interp_linear(&xs, &ys, 405.0).unwrap() - 1.5).abs() < 1e-15);
        assert!((interp_linear(&xs, &ys, 425.0).unwrap() - 0.5).abs() < 1e-15);
        let e = interp_linear(&xs, &ys, 399.9).unwrap_err();
        assert_eq!((e.min, e.max), (400.0, 430.0));
        assert!(e.to_string().contains("[400, 430]"));
        assert!(interp_linear(&xs, &ys, 430.1).is_err());
        assert!(interp_linear(&xs, &ys, f64::NAN).is_err());
        assert!(interp_linear(&[], &[], 1.0).is_err());
        assert_eq!(interp_linear(&[5.0], &[3.0], 5.0), Ok(3.0));
        // Mismatched lengths use the common part.
        assert!(interp_linear(&xs, &ys[..2], 420.0).is_err());
        assert!(Table::new(vec![1.0, 1.0], vec![0.0, 0.0]).is_err());
        assert!(Table::new(vec![1.0], vec![]).is_err());
    }

    #[test]
    fn pope_fry_spot_values() {
        // Published values, Pope & Fry 1997 (data/README.md spot checks).
        let t = pope_fry();
        assert_eq!(t.range(), (380.0, 727.5));
        for (l, a) in [
            (440.0, 0.00635),
            (550.0, 0.0565),
            (700.0, 0.624),
            (380.0, 0.01137),
        ] {
            assert!(
                (pure_water_absorption(&t, l).unwrap() - a).abs() < 1e-12,
                "{l}"
            );
        }
        // Midway between 440 (0.00635) and 442.5 nm.
        let a442 = pure_water_absorption(&t, 442.5).unwrap();
        let mid = pure_water_absorption(&t, 441.25).unwrap();
        assert!((mid - 0.5 * (0.00635 + a442)).abs() < 1e-15);
        let e = pure_water_absorption(&t, 750.0).unwrap_err();
        assert_eq!((e.min, e.max), (380.0, 727.5));
    }

    #[test]
    fn morel_power_law() {
        assert_eq!(morel_scattering(500.0, WaterKind::Sea), 0.00288);
        assert_eq!(morel_scattering(500.0, WaterKind::Fresh), 0.00222);
        // Hand value: 0.00222 (500/450)^4.32 = 0.00222 · 1.576421 = 0.00349966
        let h = 0.00222 * (500.0f64 / 450.0).powf(4.32);
        assert!((h - 0.003_499_66).abs() < 1e-8, "{h}");
        assert!((morel_scattering(450.0, WaterKind::Fresh) - h).abs() < 1e-15);
        // Independent NASA OCSSW form for sea water: 0.0076 (400/λ)^4.32 — within 1 %.
        for l in [400.0, 450.0, 550.0, 650.0] {
            let nasa = 0.0076 * (400.0f64 / l).powf(4.32);
            let m = morel_scattering(l, WaterKind::Sea);
            assert!((m / nasa - 1.0).abs() < 0.01, "{l}: {m} vs {nasa}");
        }
        // Salinity form: S = 37 (factor 1.3) reproduces the sea value to 0.3 %.
        let s = morel_scattering_salinity(500.0, 37.0);
        assert!((s / 0.00288 - 1.0).abs() < 3e-3);
        assert_eq!(morel_scattering_salinity(500.0, -4.0), 0.00222);
        assert_eq!(morel_scattering(0.0, WaterKind::Sea), 0.0);
    }

    #[test]
    fn quan_fry_reproduces_published_test_values() {
        // data/refractive_index_quan_fry_1995_coefficients.csv header values.
        for (l, t, s, n) in [
            (589.3, 20.0, 0.0, 1.333004),
            (589.3, 20.0, 35.0, 1.339406),
            (450.0, 20.0, 0.0, 1.339247),
            (650.0, 20.0, 0.0, 1.331324),
        ] {
            let v = quan_fry_1995(l, t, s).unwrap();
            assert!((v - n).abs() < 6e-7, "n({l}, {t}, {s}) = {v}, expected {n}");
        }
        assert!(quan_fry_1995(380.0, 20.0, 0.0).is_err());
        assert!(quan_fry_1995(500.0, 40.0, 0.0).is_err());
        assert!(quan_fry_1995(500.0, 20.0, 36.0).is_err());
        assert!(quan_fry_1995(f64::NAN, 20.0, 0.0).is_err());
        assert!(quan_fry_1995_unchecked(380.0, 20.0, 0.0) > 1.34);
        assert!(quan_fry_1995_unchecked(0.0, 20.0, 0.0).is_nan());
    }

    #[test]
    fn iapws_reproduces_its_test_values() {
        // IAPWS R9-97 / jjgomera/iapws docstring: 1.39277824.
        let n = iapws_1997(997.047435, 298.15, 0.2265).unwrap();
        assert!((n - 1.392_778_24).abs() < 5e-9, "{n}");
        let n = iapws_1997(997.047435, 298.15, 0.5893).unwrap();
        assert!((n - 1.332_858).abs() < 6e-7, "{n}");
        let n = iapws_1997(998.2, 293.15, 0.45).unwrap();
        assert!((n - 1.339_606).abs() < 6e-7, "{n}");
        assert!(iapws_1997(998.2, 293.15, 1.5).is_err());
        assert!(iapws_1997(998.2, 200.0, 0.5).is_err());
        assert!(iapws_1997(-1.0, 293.15, 0.5).is_err());
        // Vacuum vs air: Quan–Fry (air) × n_air(589 nm) ≈ 1.000277 ≈ IAPWS (vacuum)
        // for fresh water at 20 °C, to the fits' few-1e-5 agreement.
        let qf = quan_fry_1995(589.3, 20.0, 0.0).unwrap() * 1.000_277;
        let ia = iapws_1997(998.2, 293.15, 0.5893).unwrap();
        assert!((qf - ia).abs() < 1e-4, "{qf} vs {ia}");
    }
}
