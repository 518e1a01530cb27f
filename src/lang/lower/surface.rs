//! `surface { .. }`: flat, Cox–Munk or FFT waves (spectrum, extent, grid) and the index of refraction.

use super::*;

impl Lower<'_, '_> {
    pub(super) fn surface(
        &mut self,
        b: Option<&Block>,
        bands: &ir::Bands,
        n_water: Option<&Vec<f64>>,
    ) -> Option<ir::Surface> {
        let n = n_water.cloned().unwrap_or_else(|| vec![1.34; bands.len()]);
        let Some(b) = b else {
            return Some(ir::Surface {
                n_water: n,
                heightfield: None,
                subgrid_wind_mps: 0.0,
                src: ir::SrcRef::default(),
            });
        };
        let rec = self.body_record(b)?;
        let mut f = Fields::new(rec, "`surface`", &schema::SURFACE);
        let wind = self.field_quantity(&mut f, "wind");
        if f.has("wind") && wind.is_none() {
            return None;
        }
        let mut heightfield = None;
        let mut spec_wind = 0.0;
        if let Some(w) = f.get("waves") {
            match &w.value {
                Value::Keyword("flat") => {}
                Value::Record(r) if matches!(r.kind_name(), "jonswap" | "pierson_moskowitz") => {
                    let num = |n: &str| match r.fields.get(n).map(|x| &x.value) {
                        Some(Value::Num(v, _)) => Some(*v),
                        _ => None,
                    };
                    let wind_mps = num("wind").unwrap_or(0.0);
                    spec_wind = wind_mps;
                    let spectrum = if r.kind_name() == "jonswap" {
                        ir::WaveSpectrum::Jonswap {
                            wind_mps,
                            fetch_m: num("fetch").unwrap_or(1e4),
                            gamma: num("gamma").unwrap_or(3.3),
                        }
                    } else {
                        ir::WaveSpectrum::PiersonMoskowitz { wind_mps }
                    };
                    let dir = num("direction").unwrap_or(0.0) * DEG;
                    let extent = match f.get("extent") {
                        Some(x) => self.pair_lengths(&x, "extent"),
                        None => Some([200.0, 200.0]),
                    };
                    let grid = match f.get("grid") {
                        Some(x) => self
                            .pair_counts(&x, "grid")
                            .and_then(|g| self.wave_grid_in_range(g, x.value_span).then_some(g)),
                        None => Some([256, 256]),
                    };
                    let seed = match f.get("seed") {
                        Some(x) => self.count(&x.value, x.value_span, "seed", 0),
                        None => Some(1),
                    };
                    if let (Some(extent), Some(grid), Some(seed)) = (extent, grid, seed) {
                        heightfield = Some(ir::HeightField {
                            spectrum,
                            wind_dir_deg: dir,
                            extent_m: extent,
                            grid,
                            seed,
                            depth_m: None,
                        });
                    }
                }
                _ => self.type_err(
                    &w,
                    "waves",
                    "a wave spectrum such as `jonswap(wind = 5 m/s, fetch = 15 km)` or `flat`",
                ),
            }
        }
        for k in ["extent", "grid", "seed"] {
            if heightfield.is_none()
                && let Some(x) = f.rec.fields.get(k)
            {
                let s = x.name_span;
                f.used.insert(if k == "extent" {
                    "extent"
                } else if k == "grid" {
                    "grid"
                } else {
                    "seed"
                });
                self.ev.diags.push(Diagnostic::warning(
                    "shoal::field::unused",
                    format!("`{k}` has no effect without `waves`"),
                    s,
                    "ignored",
                ));
            }
        }
        let span = b.keyword_span;
        self.finish(f);
        let subgrid = wind.map_or(spec_wind, |w| w.0);
        Some(ir::Surface {
            n_water: n,
            heightfield,
            subgrid_wind_mps: subgrid,
            src: self.src(span),
        })
    }

    /// Whether a wave grid can be synthesised: at least 2 points per axis,
    /// at most `MAX_GRID_POINTS` in all (checked here, not at render).
    pub(super) fn wave_grid_in_range(&mut self, g: [u32; 2], span: Span) -> bool {
        use crate::optics::waves::synthesis::MAX_GRID_POINTS;
        let points = g[0] as u64 * g[1] as u64;
        let ok = g[0] >= 2 && g[1] >= 2 && points <= MAX_GRID_POINTS as u64;
        if !ok {
            self.err(
                Diagnostic::error(
                    "shoal::range::value",
                    format!(
                        "a wave grid of {} × {} points: it needs 2 to {MAX_GRID_POINTS} points in all, at least 2 per axis",
                        g[0], g[1]
                    ),
                    span,
                    "out of range",
                )
                .with_help("e.g. `grid = 256 x 256` (4096 x 4096 at most)"),
            );
        }
        ok
    }
}
