//! A sensor's spectral `response` (Gaussian bands or tabulated curves) and its `detector` (photon counts and SNR).

use super::*;

/// One band's response curve.
pub(super) enum Curve {
    /// Unit peak at `centre_nm`, full width at half maximum `fwhm_nm`.
    Gaussian { centre_nm: f64, fwhm_nm: f64 },
    /// A spectrum (table column or formula of λ).
    Spectrum(Field),
}

impl Curve {
    /// ∫ R dλ over the band of centre `c` and width `w` (nm): a Gaussian's
    /// exactly however coarse the bands, a spectrum's as its band mean × w.
    fn band_integral(
        &self,
        c: f64,
        w: f64,
        sampling: ir::BandSampling,
    ) -> Result<f64, Box<Diagnostic>> {
        match self {
            Curve::Gaussian { centre_nm, fwhm_nm } => Ok(gaussian_integral(
                *centre_nm,
                *fwhm_nm,
                c - w / 2.0,
                c + w / 2.0,
            )),
            Curve::Spectrum(f) => band_value(f, c, w, sampling, 0.0).map(|m| m * w),
        }
    }
}

/// The most bands a sensor's response may have.
pub const MAX_SENSOR_BANDS: usize = 1024;

/// Below this share of a Gaussian response band inside the simulated
/// bands, the band is an error; below [`RESPONSE_WARN_SHARE`], a warning.
pub(super) const RESPONSE_MIN_SHARE: f64 = 0.5;

pub(super) const RESPONSE_WARN_SHARE: f64 = 0.95;

/// ∫ from `lo` to `hi` (nm) of a unit-peak Gaussian of centre `mu` and full
/// width at half maximum `fwhm` (nm), by the error function.
pub(super) fn gaussian_integral(mu: f64, fwhm: f64, lo: f64, hi: f64) -> f64 {
    use crate::optics::special::erf;
    let sigma = fwhm / (2.0 * (2.0 * std::f64::consts::LN_2).sqrt());
    let s = sigma * std::f64::consts::SQRT_2;
    0.5 * sigma * (2.0 * std::f64::consts::PI).sqrt() * (erf((hi - mu) / s) - erf((lo - mu) / s))
}

impl Lower<'_, '_> {
    /// A sensor's optional `response`: `gaussian { centres = [..], fwhm = [..] }`
    /// (one FWHM or one per band) or a list of response curves (spectra:
    /// table columns, formulas of λ), each normalised over the simulation
    /// bands. Some(None) when absent; None after a diagnostic.
    pub(super) fn response(
        &mut self,
        f: &mut Fields,
        bands: &ir::Bands,
    ) -> Option<Option<ir::Response>> {
        if !f.rec.fields.contains_key("response") {
            return Some(None);
        }
        let field = f.get("response")?;
        let span = field.value_span;
        let help = "e.g. `response = gaussian { centres = [443 nm, 560 nm] fwhm = [20 nm, 35 nm] }` or `response = [t.blue, t.green]` (response curves)";
        let (source, curves): (&str, Vec<(String, Curve)>) = match &field.value {
            Value::Record(r) if r.kind_name() == "gaussian" => {
                ("gaussian", self.gaussian_curves(r, span, help)?)
            }
            Value::List(items) => {
                let mut out = Vec::new();
                for (k, (v, s)) in items.iter().enumerate() {
                    let name = match v {
                        Value::Column(t, i) => t.columns[*i].0.clone(),
                        _ => format!("band{}", k + 1),
                    };
                    let spectrum = match v {
                        Value::Column(t, i) if t.x_dim == Dim::LENGTH => {
                            column_field(t, *i, t.columns[*i].1, *s)
                        }
                        Value::Field(fl) if fl.uses_lambda && !fl.uses_z => fl.clone(),
                        other => {
                            self.err(
                                Diagnostic::error(
                                    "shoal::type::mismatch",
                                    format!("a response curve is a spectrum (a formula of λ or a table column), found {}", other.type_name()),
                                    *s,
                                    "not a spectrum",
                                )
                                .with_help(help),
                            );
                            return None;
                        }
                    };
                    out.push((name, Curve::Spectrum(spectrum)));
                }
                ("curves", out)
            }
            other => {
                self.err(
                    Diagnostic::error(
                        "shoal::type::mismatch",
                        format!("`response` is `gaussian {{ .. }}` or a list of response curves, found {}", other.type_name()),
                        span,
                        "not a response",
                    )
                    .with_help(help),
                );
                return None;
            }
        };
        if curves.is_empty() || curves.len() > MAX_SENSOR_BANDS {
            self.err(Diagnostic::error(
                "shoal::range::value",
                format!(
                    "a response has 1 to {MAX_SENSOR_BANDS} bands, found {}",
                    curves.len()
                ),
                span,
                "band count",
            ));
            return None;
        }
        let range = format!(
            "{:.1}–{:.1} nm",
            bands.center_nm[0] - bands.width_nm[0] / 2.0,
            bands.center_nm[bands.len() - 1] + bands.width_nm[bands.len() - 1] / 2.0
        );
        let mut out = Vec::with_capacity(curves.len());
        for (name, curve) in curves {
            let fwhm = match &curve {
                Curve::Gaussian { fwhm_nm, .. } => Some(*fwhm_nm),
                Curve::Spectrum(_) => None,
            };
            let mut weights = Vec::with_capacity(bands.len());
            for (&c, &w) in bands.center_nm.iter().zip(&bands.width_nm) {
                match curve.band_integral(c, w, bands.sampling) {
                    Ok(x) if x.is_finite() && x >= 0.0 => weights.push(x),
                    // Outside a curve's table it does not respond.
                    Err(_) => weights.push(0.0),
                    _ => {
                        self.err(Diagnostic::error(
                            "shoal::range::value",
                            format!("response band `{name}` is negative or not finite at {c} nm"),
                            span,
                            "not a response",
                        ));
                        return None;
                    }
                }
            }
            let total: f64 = weights.iter().sum();
            if !(total > 0.0) {
                self.err(
                    Diagnostic::error(
                        "shoal::range::value",
                        format!(
                            "response band `{name}` does not overlap the simulated bands ({range})"
                        ),
                        span,
                        "outside the bands",
                    )
                    .with_help("simulate the sensor's range: the `bands` line sets it"),
                );
                return None;
            }
            // A Gaussian mostly outside the simulated range would read the
            // edge bands' light as its own: its covered share is known.
            if let Curve::Gaussian { fwhm_nm, .. } = &curve {
                let whole = gaussian_integral(0.0, *fwhm_nm, -10.0 * fwhm_nm, 10.0 * fwhm_nm);
                let share = total / whole;
                if share < RESPONSE_MIN_SHARE {
                    self.err(
                        Diagnostic::error(
                            "shoal::range::value",
                            format!("response band `{name}` lies mostly outside the simulated bands: {:.1} % of it falls within {range}", 100.0 * share),
                            span,
                            "outside the bands",
                        )
                        .with_help("simulate the sensor's range: the `bands` line sets it"),
                    );
                    return None;
                }
                if share < RESPONSE_WARN_SHARE {
                    self.ev.diags.push(
                        Diagnostic::warning(
                            "shoal::response::partial",
                            format!("only {:.1} % of response band `{name}` falls within the simulated bands ({range}): it reads the light of that part alone", 100.0 * share),
                            span,
                            "partly outside the bands",
                        )
                        .with_help("widen the `bands` line to cover the sensor's range"),
                    );
                }
            }
            weights.iter_mut().for_each(|x| *x /= total);
            let center_nm = weights
                .iter()
                .zip(&bands.center_nm)
                .map(|(w, c)| w * c)
                .sum();
            let peak = bands
                .center_nm
                .iter()
                .zip(&bands.width_nm)
                .zip(&weights)
                .map(|((_, w), x)| x / w)
                .fold(0.0, f64::max);
            let width_nm = fwhm.unwrap_or(1.0 / peak);
            out.push(ir::SensorBand {
                name,
                center_nm,
                width_nm,
                weights,
            });
        }
        Some(Some(ir::Response {
            source: source.to_string(),
            bands: out,
        }))
    }

    /// A camera's optional `detector { aperture, exposure, qe, read_noise }`
    /// (qe a number or a spectrum in [0, 1]; read noise in electrons rms).
    /// Some(None) when absent; None after a diagnostic.
    pub(super) fn detector(
        &mut self,
        f: &mut Fields,
        bands: &ir::Bands,
    ) -> Option<Option<ir::Detector>> {
        if !f.rec.fields.contains_key("detector") {
            return Some(None);
        }
        let field = f.get("detector")?;
        let help = "e.g. `detector = detector { aperture = 5 cm exposure = 10 ms qe = 0.6 read_noise = 10 }`";
        let Value::Record(r) = &field.value else {
            self.err(
                Diagnostic::error(
                    "shoal::type::mismatch",
                    format!(
                        "`detector` is `detector {{ .. }}`, found {}",
                        field.value.type_name()
                    ),
                    field.value_span,
                    "not a detector",
                )
                .with_help(help),
            );
            return None;
        };
        let mut d = Fields::new(r.clone(), "a detector", &schema::DETECTOR);
        self.require_all(&mut d);
        let aperture = self.field_quantity(&mut d, "aperture");
        let exposure = self.field_quantity(&mut d, "exposure");
        let read = self.field_quantity(&mut d, "read_noise");
        let qe_span = d.rec.fields.get("qe").map(|q| q.value_span);
        let qe = self.field_spectrum(&mut d, "qe", 1.0, bands).zip(qe_span);
        self.finish(d);
        let ((aperture, asp), (exposure, esp), (read, rsp), (qe, qsp)) =
            (aperture?, exposure?, read?, qe?);
        for (ok, what, span) in [
            (
                aperture > 0.0 && aperture.is_finite(),
                "the aperture must be > 0",
                asp,
            ),
            (
                exposure > 0.0 && exposure.is_finite(),
                "the exposure must be > 0",
                esp,
            ),
            (
                read >= 0.0 && read.is_finite(),
                "the read noise must be ≥ 0",
                rsp,
            ),
        ] {
            if !ok {
                self.err(Diagnostic::error(
                    "shoal::range::value",
                    what,
                    span,
                    "out of range",
                ));
                return None;
            }
        }
        if !self.in_range(&qe, 0.0, 1.0, "the quantum efficiency", bands, qsp) {
            return None;
        }
        Some(Some(ir::Detector {
            aperture_m: aperture,
            exposure_s: exposure,
            qe,
            read_noise_e: read,
        }))
    }

    /// The bands of `gaussian { centres = [..], fwhm = [..] }`: (name,
    /// FWHM, curve) per centre; one FWHM serves every centre.
    pub(super) fn gaussian_curves(
        &mut self,
        r: &Record,
        span: Span,
        help: &str,
    ) -> Option<Vec<(String, Curve)>> {
        let mut g = Fields::new(r.clone(), "a gaussian response", &schema::GAUSSIAN);
        let centres = g
            .get("centres")
            .and_then(|c| self.length_list(&c, "centres"));
        let fwhm = g.get("fwhm").and_then(|c| self.length_list(&c, "fwhm"));
        let names = match g.get("names") {
            Some(n) => Some(self.text_list(&n, "names")?),
            None => None,
        };
        let approximates = match g.get("approximates") {
            Some(RecField {
                value: Value::Text(t),
                ..
            }) => Some(t),
            Some(other) => {
                self.err(Diagnostic::error(
                    "shoal::type::mismatch",
                    format!(
                        "`approximates` names the instrument, as text, found {}",
                        other.value.type_name()
                    ),
                    other.value_span,
                    "not text",
                ));
                return None;
            }
            None => None,
        };
        self.finish(g);
        let (Some(centres), Some(fwhm)) = (centres, fwhm) else {
            if !r.fields.contains_key("centres") || !r.fields.contains_key("fwhm") {
                self.err(
                    Diagnostic::error(
                        "shoal::field::missing",
                        "a gaussian response needs `centres` and `fwhm`",
                        span,
                        "incomplete",
                    )
                    .with_help(help),
                );
            }
            return None;
        };
        if fwhm.len() != 1 && fwhm.len() != centres.len() {
            self.err(Diagnostic::error(
                "shoal::range::value",
                format!(
                    "{} centres but {} widths: give one `fwhm` for all, or one per centre",
                    centres.len(),
                    fwhm.len()
                ),
                span,
                "counts differ",
            ));
            return None;
        }
        if let Some(n) = names.as_ref()
            && let Some(dup) = n
                .iter()
                .enumerate()
                .find_map(|(i, a)| n[..i].contains(a).then_some(a))
        {
            self.err(Diagnostic::error(
                "shoal::range::value",
                format!("the band name `{dup}` is given twice"),
                span,
                "names repeat",
            ));
            return None;
        }
        if let Some(n) = names.as_ref().filter(|n| n.len() != centres.len()) {
            self.err(Diagnostic::error(
                "shoal::range::value",
                format!(
                    "{} centres but {} names: give one name per centre",
                    centres.len(),
                    n.len()
                ),
                span,
                "counts differ",
            ));
            return None;
        }
        if let Some(inst) = approximates {
            self.ev.diags.push(
                Diagnostic::warning(
                    "shoal::response::approximation",
                    format!("this response is a Gaussian approximation of {inst}'s nominal bands (centre and width as published), not its measured spectral response functions"),
                    span,
                    "approximate response",
                )
                .with_help("for the instrument's own curves, give them as a table: `response = [srf.B1, srf.B2, …]`"),
            );
        }
        let mut out = Vec::new();
        for (k, &c) in centres.iter().enumerate() {
            let w = if fwhm.len() == 1 { fwhm[0] } else { fwhm[k] };
            if !(c > 0.0 && w > 0.0 && c.is_finite() && w.is_finite()) {
                self.err(Diagnostic::error(
                    "shoal::range::value",
                    format!(
                        "a gaussian band needs a centre and a FWHM > 0, found {} nm and {} nm",
                        c * 1e9,
                        w * 1e9
                    ),
                    span,
                    "not a band",
                ));
                return None;
            }
            let (c_nm, w_nm) = (c * 1e9, w * 1e9);
            let name = match &names {
                Some(n) => n[k].clone(),
                None => format!("{}nm", (c_nm * 1e6).round() / 1e6),
            };
            out.push((
                name,
                Curve::Gaussian {
                    centre_nm: c_nm,
                    fwhm_nm: w_nm,
                },
            ));
        }
        Some(out)
    }
}
