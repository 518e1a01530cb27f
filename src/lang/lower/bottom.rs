//! `bottom { .. }`: a flat depth or a bathymetry grid, and the floor's reflectance.

use super::*;

impl Lower<'_, '_> {
    pub(super) fn bottom(&mut self, b: &Block, bands: &ir::Bands) -> Option<ir::Bottom> {
        let rec = self.body_record(b)?;
        let mut f = Fields::new(rec, "`bottom`", &schema::BOTTOM);
        let grid = match f.rec.fields.get("depth").map(|d| d.value.clone()) {
            Some(Value::Record(r)) if r.kind_name() == "bathymetry" => {
                f.used.insert("depth");
                Some(self.bathymetry(&r))
            }
            _ => None,
        };
        let depth = match &grid {
            Some(Some(g)) => Some((
                g.depths_m.iter().cloned().fold(0.0, f64::max),
                f.rec.fields["depth"].value_span,
            )),
            Some(None) => None,
            None => self.field_quantity(&mut f, "depth"),
        };
        let rfield = f.rec.fields.get("reflectance").cloned();
        let refl = self.field_spectrum(&mut f, "reflectance", 1.0, bands);
        self.finish(f);
        let (depth, ds) = depth?;
        if !(depth > 0.0 && depth <= 1.2e4) {
            self.err(Diagnostic::error(
                "shoal::range::value",
                format!("bottom depth must be in (0, 12000] m, found {depth} m"),
                ds,
                "out of range",
            ));
            return None;
        }
        let refl = refl?;
        if !self.in_unit_interval(
            &refl,
            bands,
            "reflectance",
            rfield.map_or(b.span, |r| r.value_span),
        ) {
            return None;
        }
        Some(ir::Bottom {
            depth_m: depth,
            reflectance: refl,
            bathymetry: grid.flatten(),
            src: self.src(b.keyword_span),
        })
    }

    /// Loads a `bathymetry(..)` grid; mistakes in the file are labelled on
    /// the path, with the line they concern.
    pub(super) fn bathymetry(&mut self, r: &crate::lang::value::Record) -> Option<ir::Bathymetry> {
        let path = r.fields.get("path")?;
        let Value::Text(p) = &path.value else {
            return None;
        };
        let values = match r.fields.get("values").map(|v| (&v.value, v.value_span)) {
            None => crate::scene::asc::Values::Depth,
            Some((Value::Text(t), _)) if t == "depth" => crate::scene::asc::Values::Depth,
            Some((Value::Text(t), _)) if t == "elevation" => crate::scene::asc::Values::Elevation,
            Some((v, span)) => {
                self.err(
                    Diagnostic::error(
                        "shoal::range::value",
                        format!(
                            "`values` is \"depth\" or \"elevation\", found {}",
                            display_value(v)
                        ),
                        span,
                        "unknown convention",
                    )
                    .with_help(
                        "\"depth\": positive down; \"elevation\": positive up, as DEMs store it",
                    ),
                );
                return None;
            }
        };
        let ps = path.value_span;
        if !p.to_ascii_lowercase().ends_with(".asc") {
            self.err(
                Diagnostic::error(
                    "shoal::bathymetry::format",
                    format!("`{p}` is not an ESRI ASCII grid (.asc)"),
                    ps,
                    "unsupported format",
                )
                .with_help("convert it, e.g. `gdal_translate -of AAIGrid floor.tif floor.asc`"),
            );
            return None;
        }
        let dir = self.ev.modules[0].dir.clone().unwrap_or_default();
        let full = dir.join(p);
        let text = match self.ev.read_data_file(&full) {
            Ok(t) => t,
            Err(e) => {
                self.err(
                    Diagnostic::error(
                        "shoal::bathymetry::file",
                        format!("cannot read `{p}`: {e}"),
                        ps,
                        "bathymetry file",
                    )
                    .with_help(format!(
                        "paths are relative to the scene file (looked for {})",
                        full.display()
                    )),
                );
                return None;
            }
        };
        match crate::scene::asc::parse(&full.to_string_lossy(), &text, values) {
            Ok(g) => Some(g),
            Err(e) => {
                let at = if e.line > 0 {
                    format!("{p}, line {}: ", e.line)
                } else {
                    format!("{p}: ")
                };
                let mut d = Diagnostic::error(
                    "shoal::bathymetry::grid",
                    format!("{at}{}", e.message),
                    ps,
                    "in this grid",
                );
                if let Some(h) = e.help {
                    d = d.with_help(h);
                }
                self.err(d);
                None
            }
        }
    }
}
