//! One number per band from a spectrum: its mean over the band.
//!
//! A band stands for the light between its edges (band power = value ×
//! width), so a spectrum enters as its mean over the band, not its value at
//! the centre. The difference is largest for the sun: the solar tables
//! resolve Fraunhofer lines ~1 nm wide, and a 10 nm band's centre can sit in
//! one (docs/physics.md, "Spectra over a band").
//!
//! The mean is a composite two-point Gauss–Legendre rule on sub-intervals of
//! at most [`NODE_STEP_NM`]: for a tabulated spectrum whose knots are that
//! far apart or more it is within the interpolant's own curvature of exact.
//! Where the spectrum is not defined over the whole band (a table that ends
//! at the grid's first centre, say), the band is averaged over the widest
//! interval centred on it where it is, down to the centre value itself.

use super::diagnostics::Diagnostic;
use super::lower::NM;
use super::span::Span;
use super::value::Field;
use crate::scene::ir::{self, BandSampling};

/// Largest sub-interval of the rule, nm (the finest tables are 0.5–1 nm).
pub const NODE_STEP_NM: f64 = 0.5;
/// At most this many sub-intervals per band (a 256 nm-wide band).
const MAX_PIECES: usize = 512;
/// How many times the interval is narrowed (÷4) before the centre value alone.
const NARROWINGS: usize = 5;

/// The value of `field` for the band at `centre_nm` of width `width_nm`, at depth `z_m`.
pub fn band_value(
    field: &Field,
    centre_nm: f64,
    width_nm: f64,
    sampling: BandSampling,
    z_m: f64,
) -> Result<f64, Box<Diagnostic>> {
    if sampling == BandSampling::Centre || !field.uses_lambda || width_nm <= 0.0 {
        return field.at(centre_nm * NM, z_m);
    }
    let mut half = width_nm / 2.0;
    for _ in 0..=NARROWINGS {
        if let Ok(v) = mean_over(field, centre_nm - half, centre_nm + half, z_m) {
            return Ok(v);
        }
        half /= 4.0;
    }
    field.at(centre_nm * NM, z_m)
}

/// The mean of `field` over [lo, hi] nm; the first failed evaluation aborts it.
fn mean_over(field: &Field, lo: f64, hi: f64, z_m: f64) -> Result<f64, Box<Diagnostic>> {
    let pieces = (((hi - lo) / NODE_STEP_NM).ceil() as usize).clamp(1, MAX_PIECES);
    let h = (hi - lo) / pieces as f64;
    // Gauss–Legendre nodes ±1/√3 on each piece, equal weights.
    let off = 0.5 * h * (1.0 - 1.0 / 3f64.sqrt());
    let mut sum = 0.0;
    for k in 0..pieces {
        let a = lo + k as f64 * h;
        sum += field.at((a + off) * NM, z_m)? + field.at((a + h - off) * NM, z_m)?;
    }
    Ok(sum / (2 * pieces) as f64)
}

/// A warning where one absorption per band cannot stand for the band's light
/// at depth. Light at depth is ∫ e^(−a(λ)z) dλ over the band, which exceeds
/// e^(−ā z) (Jensen): for an absorption changing linearly by Δτ over the
/// depth the scene asks about (radiometers, and the floor where a camera
/// looks), by sinh(Δτ/2)/(Δτ/2) − 1; only down to where the band's light
/// falls to 1e-3 of the incident. The change within a band is estimated
/// from the slope between its neighbours' band values.
/// Measured on a 50 nm grid (docs/physics.md, "Spectra over a band"), Ed at
/// 5 m read 6–17 % low in the bands this flags.
pub fn within_band_attenuation(
    bands: &ir::Bands,
    medium: &ir::Medium,
    deepest_m: f64,
    span: Span,
) -> Option<Diagnostic> {
    let n = bands.len();
    if n < 2 || deepest_m <= 0.0 {
        return None;
    }
    let c = &bands.center_nm;
    let (mut worst, mut at) = (0.0f64, 0);
    for i in 0..n {
        let (l, r) = (i.saturating_sub(1), (i + 1).min(n - 1));
        // Deeper than the band's light falls to 1e-3 of the incident (the
        // target error's faint rule) no value counts.
        let mean_a = medium.slabs.first().map_or(0.0, |s| s.a[i]);
        let reach = deepest_m.min(FAINT_OPTICAL_DEPTH / mean_a.max(1e-12));
        let dtau: f64 = medium
            .slabs
            .iter()
            .map(|s| {
                let thick = s.bottom_m.unwrap_or(f64::INFINITY).min(reach) - s.top_m;
                let slope = (s.a[r] - s.a[l]) / (c[r] - c[l]);
                (slope * bands.width_nm[i]).abs() * thick.max(0.0)
            })
            .sum();
        if dtau > worst {
            (worst, at) = (dtau, i);
        }
    }
    let x = worst / 2.0;
    let bias = x.sinh() / x - 1.0;
    (bias > MAX_WITHIN_BAND_BIAS).then(|| {
        let (ci, wi) = (c[at], bands.width_nm[at]);
        Diagnostic::warning(
            "shoal::bands::too_wide",
            format!(
                "absorption changes by {worst:.2} optical depths across the band at {ci} nm \
                 ({:.0}–{:.0} nm) down to where its light fades: one value per band \
                 misses the band's light there by about {}",
                ci - wi / 2.0,
                ci + wi / 2.0,
                if bias < 1.0 {
                    format!("{:.0} %", 100.0 * bias)
                } else {
                    format!("a factor {:.1}", 1.0 + bias)
                }
            ),
            span,
            "this grid",
        )
        .with_help(
            "use narrower bands where the water's absorption changes fast, e.g. `step 10 nm`",
        )
    })
}

/// ln(1000): the optical depth where light falls to 1e-3 of the incident.
const FAINT_OPTICAL_DEPTH: f64 = 6.907_755;

/// Within-band attenuation bias above which [`within_band_attenuation`] warns.
pub const MAX_WITHIN_BAND_BIAS: f64 = 0.05;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lang::units::Dim;
    use std::sync::Arc;

    fn field(f: impl Fn(f64) -> Option<f64> + Send + Sync + 'static) -> Field {
        Field {
            dim: Dim::NONE,
            cost: 1,
            uses_lambda: true,
            uses_z: false,
            f: Arc::new(move |l, _| {
                f(l / NM).ok_or_else(|| {
                    Box::new(Diagnostic::error(
                        "shoal::table::range",
                        "outside",
                        Default::default(),
                        "here",
                    ))
                })
            }),
        }
    }

    #[test]
    fn a_cubic_is_averaged_exactly() {
        // Two-point Gauss–Legendre integrates cubics exactly on each piece.
        let f = field(|l| Some((l - 500.0).powi(3) + 2.0 * (l - 500.0).powi(2)));
        let v = band_value(&f, 505.0, 10.0, BandSampling::Mean, 0.0).unwrap();
        // ∫_0^10 x³ + 2x² dx / 10 = (2500 + 2000/3) / 10
        let exact = (2500.0 + 2000.0 / 3.0) / 10.0;
        assert!((v - exact).abs() < 1e-9 * exact, "{v} vs {exact}");
    }

    #[test]
    fn a_narrow_line_counts_by_its_area_not_by_where_the_centre_falls() {
        // A 1 nm-wide triangular dip of depth 1 at 503 nm on a flat 1:
        // the band mean over 500 ± 5 nm loses 0.5 nm / 10 nm = 5 %.
        let f = field(|l| Some(1.0 - (1.0 - 2.0 * (l - 503.0).abs()).max(0.0)));
        let v = band_value(&f, 500.0, 10.0, BandSampling::Mean, 0.0).unwrap();
        assert!((v - 0.95).abs() < 2e-3, "{v}");
        let c = band_value(&f, 500.0, 10.0, BandSampling::Centre, 0.0).unwrap();
        assert_eq!(c, 1.0);
    }

    /// The Thuillier table's rows, read from its data module's text.
    fn thuillier() -> Vec<(f64, f64)> {
        include_str!("../../stdlib/data/thuillier_2003.shoal")
            .lines()
            .filter_map(|l| {
                let mut it = l.split_whitespace().map(str::parse::<f64>);
                match (it.next(), it.next(), it.next()) {
                    (Some(Ok(x)), Some(Ok(y)), None) => Some((x, y)),
                    _ => None,
                }
            })
            .collect()
    }

    /// ∫ of the table's linear interpolant over [a, b], knot by knot.
    fn integral(t: &[(f64, f64)], a: f64, b: f64) -> f64 {
        let at = |x: f64| {
            let i = t.partition_point(|r| r.0 <= x).clamp(1, t.len() - 1);
            let ((x0, y0), (x1, y1)) = (t[i - 1], t[i]);
            y0 + (y1 - y0) * (x - x0) / (x1 - x0)
        };
        let mut xs = vec![a];
        xs.extend(t.iter().map(|r| r.0).filter(|x| *x > a && *x < b));
        xs.push(b);
        xs.windows(2)
            .map(|w| 0.5 * (at(w[0]) + at(w[1])) * (w[1] - w[0]))
            .sum()
    }

    fn sun_bands(grid: &str) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let text = format!(
            "bands {grid}\nsun {{ zenith = 30 deg  irradiance = std.solar.extraterrestrial }}\n\
             medium m {{ base = std.water.slab(a = 0.1 /m, b = 0 /m) }}\n\
             sensor r = radiometer {{ depths = [1 m]  measure = [Ed] }}\n"
        );
        let c = crate::compile_source("spectra.shoal", &text, None, &crate::NoFiles, &[]);
        assert!(!c.has_errors(), "{}", c.render_diagnostics());
        let s = c.scene.unwrap();
        let e = s.sun().unwrap().clone().irradiance;
        (s.bands.center_nm, s.bands.width_nm, e)
    }

    #[test]
    fn band_powers_are_the_solar_tables_integral_over_each_band() {
        let t = thuillier();
        for grid in ["400 nm .. 700 nm step 50 nm", "400 nm .. 700 nm step 10 nm"] {
            let (c, w, e) = sun_bands(grid);
            for i in 0..c.len() {
                let exact = integral(&t, c[i] - w[i] / 2.0, c[i] + w[i] / 2.0);
                let got = e[i] * w[i];
                assert!(
                    (got / exact - 1.0).abs() < 1e-3,
                    "{grid}: band {} nm holds {got} W/m², the table {exact}",
                    c[i]
                );
            }
        }
        // Sampled at the centres, the same 10 nm grid misses by ≥ 5 % somewhere
        // (the G band at 430 nm): what this test would catch.
        let (c, w, e) = sun_bands("400 nm .. 700 nm step 10 nm { sampling = centre }");
        let worst = (0..c.len())
            .map(|i| (e[i] * w[i] / integral(&t, c[i] - 5.0, c[i] + 5.0) - 1.0).abs())
            .fold(0.0, f64::max);
        assert!(worst > 0.05, "centre sampling is off by at most {worst}");
    }

    #[test]
    fn a_band_past_the_data_is_averaged_where_the_data_are() {
        // Defined from 398 nm: the band at 400 ± 5 narrows to 400 ± 1.25,
        // and a spectrum defined only from its centre falls back to that value.
        let from398 = field(|l| (l >= 398.0).then_some(l));
        let v = band_value(&from398, 400.0, 10.0, BandSampling::Mean, 0.0).unwrap();
        assert!((v - 400.0).abs() < 1e-9);
        let from400 = field(|l| (l >= 400.0).then_some(l * l));
        let v = band_value(&from400, 400.0, 10.0, BandSampling::Mean, 0.0).unwrap();
        assert_eq!(v, 160_000.0);
        let from401 = field(|l| (l >= 401.0).then_some(l));
        assert!(band_value(&from401, 400.0, 10.0, BandSampling::Mean, 0.0).is_err());
    }
}
