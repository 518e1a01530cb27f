//! `sky { .. }`: the radiance model and the dome's quads.

use super::*;

impl Lower<'_, '_> {
    pub(super) fn sky(&mut self, b: &Block, bands: &ir::Bands) -> Option<ir::Sky> {
        let rec = self.body_record(b)?;
        let mut f = Fields::new(rec, "`sky`", &schema::SKY);
        let rad = f.get("radiance");
        let quads = match f.get("quads") {
            Some(q) => self.pair_counts(&q, "quads").filter(|[r, s]| {
                let ok = (*r as usize) * (*s as usize) <= crate::optics::sky::MAX_QUADS;
                if !ok {
                    self.err(Diagnostic::error(
                        "shoal::range::value",
                        format!(
                            "`quads` asks for more than {} sky quads",
                            crate::optics::sky::MAX_QUADS
                        ),
                        q.value_span,
                        "too many",
                    ));
                }
                ok
            }),
            None => Some([8, 16]),
        };
        let span = b.keyword_span;
        let Some(rad) = rad else {
            self.missing(
                &f,
                "radiance",
                "e.g. `radiance = std.sky.cardioidal(0.05 W/m^2/sr/nm)`",
            );
            self.finish(f);
            return None;
        };
        self.finish(f);
        let (model, value, vspan) = match &rad.value {
            Value::Record(r) if r.kind_name() == "sky_model" => {
                let m = match r.fields.get("model").map(|x| &x.value) {
                    Some(Value::Keyword("cardioidal")) => ir::SkyModel::Cardioidal,
                    Some(Value::Keyword("cie_clear")) => ir::SkyModel::CieClear,
                    Some(Value::Keyword("tabulated")) => {
                        let deg = 180.0 / std::f64::consts::PI;
                        let (t, i) = match r.fields.get("distribution").map(|x| &x.value) {
                            Some(Value::Column(t, i)) => (t.clone(), *i),
                            Some(Value::Table(t)) => (t.clone(), 0),
                            _ => return None,
                        };
                        let zenith_deg: Vec<f64> = t.x.iter().map(|x| x * deg).collect();
                        let relative = t.columns[i].2.clone();
                        if !self.sky_distribution_ok(&zenith_deg, &relative, rad.value_span) {
                            return None;
                        }
                        ir::SkyModel::Tabulated {
                            zenith_deg,
                            relative,
                        }
                    }
                    _ => ir::SkyModel::Uniform,
                };
                let v = r.fields.get("radiance")?;
                (m, v.value.clone(), v.value_span)
            }
            other => (ir::SkyModel::Uniform, other.clone(), rad.value_span),
        };
        let radiance = self.spectrum_of(
            &value,
            vspan,
            "radiance",
            Dim::spectral_radiance(),
            1e9,
            bands,
        )?;
        if radiance.iter().any(|x| *x < 0.0) {
            self.err(Diagnostic::error(
                "shoal::range::value",
                "sky radiance cannot be negative",
                vspan,
                "negative",
            ));
            return None;
        }
        Some(ir::Sky {
            model,
            radiance,
            quads: quads?,
            src: self.src(span),
        })
    }

    /// A tabulated sky must cover the dome (0°–90°) with finite,
    /// non-negative relative radiances: the renderer would otherwise hold
    /// its end values flat and clip negatives to 0, silently.
    pub(super) fn sky_distribution_ok(
        &mut self,
        zenith_deg: &[f64],
        relative: &[f64],
        span: Span,
    ) -> bool {
        let (first, last) = (zenith_deg[0], zenith_deg[zenith_deg.len() - 1]);
        if first > 1e-9 || last < 90.0 - 1e-9 {
            self.err(
                Diagnostic::error(
                    "shoal::range::value",
                    format!(
                        "a sky distribution must cover zenith angles 0°–90°; this one covers {first}°–{last}°"
                    ),
                    span,
                    "this table",
                )
                .with_help("add rows at 0° and 90°"),
            );
            return false;
        }
        if let Some(k) = relative.iter().position(|r| !(r.is_finite() && *r >= 0.0)) {
            self.err(Diagnostic::error(
                "shoal::range::value",
                format!(
                    "relative sky radiance must be finite and ≥ 0; it is {} at {}°",
                    relative[k], zenith_deg[k]
                ),
                span,
                "this table",
            ));
            return false;
        }
        true
    }
}
