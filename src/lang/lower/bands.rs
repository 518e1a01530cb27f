//! `bands ..`: the band grid (centres, widths, sampling) and the extraterrestrial F0 per band.

use super::*;

impl Lower<'_, '_> {
    pub(super) fn bands(&mut self, b: &Block) -> Option<ir::Bands> {
        let (e, v) = self.block_value(b)?;
        let bad = |s: &mut Self, msg: &str| {
            s.err(
                Diagnostic::error("shoal::bands::invalid", msg.to_string(), e.span, "here")
                    .with_help("write `bands 400 nm .. 700 nm step 10 nm`, `bands [440 nm, 550 nm]` or `bands 550 nm`"),
            );
            None
        };
        let (centers, width): (Vec<f64>, Option<f64>) = match &v {
            Value::Num(x, d) if *d == Dim::LENGTH => (vec![*x], None),
            Value::Range {
                start,
                end,
                step: Some(st),
                dim,
            } if *dim == Dim::LENGTH => {
                let Some(c) = range_points(*start, *end, *st, 10_000) else {
                    return bad(self, "more than 10 000 bands");
                };
                (c, Some(*st))
            }
            Value::Range { step: None, .. } => return bad(self, "a band range needs a `step`"),
            Value::List(xs) => {
                let mut c = Vec::new();
                for (x, s) in xs {
                    match x {
                        Value::Num(v, d) if *d == Dim::LENGTH => c.push(*v),
                        _ => {
                            self.err(Diagnostic::error(
                                "shoal::unit::mismatch",
                                "each band must be a wavelength",
                                *s,
                                "not a length",
                            ));
                            return None;
                        }
                    }
                }
                (c, None)
            }
            other if other.num_dim().is_some() => {
                let d = other.num_dim().unwrap_or_default();
                self.err(Diagnostic::error(
                    "shoal::unit::mismatch",
                    format!("bands are wavelengths (a length), found {d}"),
                    e.span,
                    format!("this is {d}"),
                ));
                return None;
            }
            _ => {
                return bad(
                    self,
                    &format!("bands must be wavelengths, found {}", v.type_name()),
                );
            }
        };
        if centers.is_empty() {
            return bad(self, "no bands");
        }
        let nm: Vec<f64> = centers
            .iter()
            .map(|c| (c / NM * 1e6).round() / 1e6)
            .collect();
        if nm.windows(2).any(|w| w[1] <= w[0]) {
            return bad(self, "band wavelengths must increase");
        }
        if nm.iter().any(|c| !(200.0..=2500.0).contains(c)) {
            return bad(self, "band wavelengths must lie in 200–2500 nm");
        }
        let (width_set, sampling) = self.band_options(b)?;
        let widths = match width_set.or(width) {
            Some(w) => vec![w / NM; nm.len()],
            None if nm.len() == 1 => vec![1.0],
            None => (0..nm.len())
                .map(|i| {
                    let lo = if i > 0 {
                        (nm[i] - nm[i - 1]) / 2.0
                    } else {
                        (nm[1] - nm[0]) / 2.0
                    };
                    let hi = if i + 1 < nm.len() {
                        (nm[i + 1] - nm[i]) / 2.0
                    } else {
                        lo
                    };
                    lo + hi
                })
                .collect(),
        };
        let mut bands = ir::Bands {
            center_nm: nm,
            width_nm: widths,
            sampling,
            solar_f0: Vec::new(),
        };
        bands.solar_f0 = self.solar_f0(&bands, b.keyword_span);
        Some(bands)
    }

    /// The mean extraterrestrial solar irradiance over each band (for nLw),
    /// from the stdlib's table; None for a band not wholly inside it. The
    /// compiler attaches it by itself, so nothing is said when it fails.
    pub(super) fn solar_f0(&mut self, bands: &ir::Bands, span: Span) -> Vec<Option<f64>> {
        let Some(Value::Column(t, i)) = self.ev.std_value("std.solar", "extraterrestrial", span)
        else {
            return vec![None; bands.len()];
        };
        let (lo, hi) = (t.x.first().copied(), t.x.last().copied());
        let field = column_field(&t, i, Dim::spectral_irradiance(), span);
        bands
            .center_nm
            .iter()
            .zip(&bands.width_nm)
            .map(|(&c, &w)| {
                let nm = |x: f64| x * 1e-9;
                let inside = lo.is_some_and(|lo| nm(c - w / 2.0) >= lo - 1e-15)
                    && hi.is_some_and(|hi| nm(c + w / 2.0) <= hi + 1e-15);
                if !inside {
                    return None;
                }
                band_value(&field, c, w, bands.sampling, 0.0)
                    .ok()
                    .filter(|x| x.is_finite())
                    .map(|x| x / 1e9)
            })
            .collect()
    }

    /// The optional `{ width = .., sampling = mean | centre }` after a band grid.
    pub(super) fn band_options(&mut self, b: &Block) -> Option<(Option<f64>, ir::BandSampling)> {
        if b.body.is_none() {
            return Some((None, ir::BandSampling::Mean));
        }
        let rec = self.body_record(b)?;
        let mut f = Fields::new(rec, "`bands`", &schema::BANDS);
        let width = self.field_quantity(&mut f, "width");
        if f.has("width") && width.is_none() {
            return None;
        }
        let sampling = match self.keyword(&mut f, "sampling", "sampling") {
            Some(("centre", _)) => ir::BandSampling::Centre,
            _ => ir::BandSampling::Mean,
        };
        self.finish(f);
        Some((width.map(|w| w.0), sampling))
    }
}
