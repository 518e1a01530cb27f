//! `sensor NAME = camera { .. } | radiometer { .. }`: views, depths, footprints and the quantities measured.

use super::*;

/// The most depths one radiometer may ask for. Pass 1 adds each
/// collision's expected crossings and nadir radiance to every plane above
/// it, so its cost grows with the planes: 1000 depths over 10 m of water
/// take about a minute on 2 cores.
pub const MAX_RADIOMETER_DEPTHS: usize = 2000;

/// A field's value as list items: a list's own, or the one value as a
/// list of one.
pub(super) fn list_items(v: &RecField) -> Vec<(Value, Span)> {
    match &v.value {
        Value::List(xs) => xs.clone(),
        one => vec![(one.clone(), v.value_span)],
    }
}

/// The shallowest floor over the square of side `side` centred on `at`
/// (17 × 17 points, the corners included), with where it is.
pub(super) fn shallowest_in_square(g: &ir::Bathymetry, at: [f64; 2], side: f64) -> (f64, f64, f64) {
    let mut best = (f64::INFINITY, at[0], at[1]);
    for i in 0..=16 {
        for j in 0..=16 {
            let x = at[0] + side * (i as f64 / 16.0 - 0.5);
            let y = at[1] + side * (j as f64 / 16.0 - 0.5);
            let d = g.depth_at(x, y);
            if d < best.0 {
                best = (d, x, y);
            }
        }
    }
    best
}

impl Lower<'_, '_> {
    pub(super) fn sensor(
        &mut self,
        b: &Block,
        bottom: Option<&ir::Bottom>,
        bands: &ir::Bands,
    ) -> Option<ir::Sensor> {
        let name = b.name.as_ref()?.name.clone();
        let (e, v) = self.block_value(b)?;
        let rec = match v {
            Value::Record(r) if matches!(r.kind_name(), "camera" | "radiometer") => r,
            Value::Record(r) if r.kind.is_some() => {
                let k = r.kind.clone().unwrap();
                let mut d = Diagnostic::error(
                    "shoal::sensor::kind",
                    format!("unknown sensor kind `{}`", k.name),
                    k.span,
                    "not a sensor kind",
                );
                d = match suggest(&k.name, ["camera", "radiometer"]) {
                    Some(s) => d.with_help(format!("did you mean `{s}`?")),
                    None => d.with_help("sensors are `camera { .. }` or `radiometer { .. }` (a pushbroom scanner is planned)"),
                };
                self.err(d);
                return None;
            }
            other => {
                self.err(Diagnostic::error(
                    "shoal::type::mismatch",
                    format!(
                        "a sensor is `camera {{ .. }}` or `radiometer {{ .. }}`, found {}",
                        other.type_name()
                    ),
                    e.span,
                    "not a sensor",
                ));
                return None;
            }
        };
        let src = self.src(b.span);
        if rec.kind_name() == "camera" {
            let mut f = Fields::new(rec, "a camera", &schema::CAMERA);
            let response = self.response(&mut f, bands);
            let detector = self.detector(&mut f, bands);
            let span_of = |n: &str| f.rec.fields.get(n).map_or(b.keyword_span, |d| d.value_span);
            let (pos_span, look_span) = (span_of("position"), span_of("look_at"));
            let pos = self
                .vector(&mut f, "position", 3, Dim::LENGTH)
                .filter(|v| self.in_world(v, pos_span, "a camera's `position`"));
            let look = self
                .vector(&mut f, "look_at", 3, Dim::LENGTH)
                .filter(|v| self.in_world(v, look_span, "a camera's `look_at`"));
            let up_given = f.rec.fields.contains_key("up");
            let up = if up_given {
                self.vector(&mut f, "up", 3, Dim::NONE)
            } else {
                Some(vec![0.0, 0.0, 1.0])
            };
            self.require_all(&mut f);
            let fov = self.field_quantity(&mut f, "fov");
            let res = f
                .get("resolution")
                .and_then(|r| self.pair_counts(&r, "resolution"));
            self.finish(f);
            let (pos, look, up) = (pos?, look?, up?);
            let (fov, _) = fov?;
            if pos == look {
                self.err(Diagnostic::error(
                    "shoal::camera::degenerate",
                    "the camera looks at its own position",
                    src_span(b),
                    "position = look_at",
                ));
                return None;
            }
            if let Some(bot) = bottom {
                let floor = bot
                    .bathymetry
                    .as_ref()
                    .map_or(bot.depth_m, |g| g.depth_at(pos[0], pos[1]));
                if -pos[2] > floor + 1e-9 {
                    self.ev.diags.push(
                        Diagnostic::warning(
                            "shoal::camera::below_floor",
                            format!(
                                "the camera is {} m deep, below the sea floor ({floor:.3} m deep there): its view starts inside the floor",
                                -pos[2]
                            ),
                            pos_span,
                            "below the floor",
                        )
                        .with_help(format!("put the camera within 0 m .. {floor:.3} m of depth")),
                    );
                }
            }
            let dir: Vec<f64> = (0..3).map(|i| look[i] - pos[i]).collect();
            let mut up = up;
            let vertical = dir[0] == 0.0 && dir[1] == 0.0;
            if vertical && !up_given {
                // Straight down (or up) the default `up` is the view axis:
                // north-up, as maps and nadir imagery are, and said so.
                up = vec![0.0, 1.0, 0.0];
                self.ev.diags.push(
                    Diagnostic::warning(
                        "shoal::camera::north_up",
                        "the camera looks straight along the vertical: its image is north-up (`up = (0, 1, 0)`, +y at the top)",
                        src_span(b),
                        "no `up` given",
                    )
                    .with_help("write `up = (0, 1, 0)` to say so, or another direction to turn the image"),
                );
            }
            let cross = [
                dir[1] * up[2] - dir[2] * up[1],
                dir[2] * up[0] - dir[0] * up[2],
                dir[0] * up[1] - dir[1] * up[0],
            ];
            if cross.iter().map(|c| c * c).sum::<f64>()
                < 1e-20 * dir.iter().map(|c| c * c).sum::<f64>().max(1e-300)
            {
                self.err(
                    Diagnostic::error(
                        "shoal::camera::degenerate",
                        "the camera's `up` is parallel to its view direction",
                        src_span(b),
                        "choose another `up`",
                    )
                    .with_help("for a camera looking straight down, set e.g. `up = (0, 1, 0)`"),
                );
                return None;
            }
            return Some(ir::Sensor::Camera {
                name,
                position_m: [pos[0], pos[1], pos[2]],
                look_at_m: [look[0], look[1], look[2]],
                up: [up[0], up[1], up[2]],
                fov_deg: fov * DEG,
                resolution: res?,
                response: response?,
                detector: detector?,
                src,
            });
        }
        let mut f = Fields::new(rec, "a radiometer", &schema::RADIOMETER);
        let response = self.response(&mut f, bands);
        let at = if f.rec.fields.contains_key("at") {
            let span = f
                .rec
                .fields
                .get("at")
                .map_or(b.keyword_span, |d| d.value_span);
            self.vector(&mut f, "at", 2, Dim::LENGTH)
                .filter(|v| self.in_world(v, span, "a radiometer's `at`"))
        } else {
            Some(vec![0.0, 0.0])
        };
        let depths = match f.get("depths") {
            Some(d) => self.depth_list(&d),
            None => {
                self.require_all(&mut f);
                None
            }
        };
        let measure = match f.get("measure") {
            Some(m) => self.measure_list(&m),
            None => Some(ir::Quantity::ALL.to_vec()),
        };
        let footprint = match f.has("footprint") {
            true => Some(self.field_quantity(&mut f, "footprint")?.0),
            false => None,
        };
        let view = if f.rec.fields.contains_key("view") {
            let span = f.rec.fields.get("view").map(|d| d.value_span);
            match (self.vector(&mut f, "view", 2, Dim::ANGLE), span) {
                (Some(v), Some(span)) => {
                    let (zen, az) = (v[0] * DEG, v[1] * DEG);
                    if !(zen.is_finite() && az.is_finite() && (0.0..89.0).contains(&zen)) {
                        self.err(
                            Diagnostic::error(
                                "shoal::range::value",
                                format!("a view zenith must be in [0°, 89°), found {zen}°"),
                                span,
                                "out of range",
                            )
                            .with_help("`view = (zenith, azimuth)` of the sensor seen from the water, e.g. `view = (40 deg, 135 deg)`"),
                        );
                        return None;
                    }
                    Some([zen, az.rem_euclid(360.0)])
                }
                _ => return None,
            }
        } else {
            None
        };
        let depth_span = f.rec.fields.get("depths").map(|d| d.value_span);
        self.finish(f);
        let at = at?;
        let depths = depths?;
        if let (Some(bot), Some(span)) = (bottom, depth_span) {
            let floor = bot
                .bathymetry
                .as_ref()
                .map_or(bot.depth_m, |g| g.depth_at(at[0], at[1]));
            // A warning, not an error: a sweep over the floor's depth with a
            // fixed profile is legitimate; those depths simply read 0.
            if let Some(d) = depths.iter().find(|d| **d > floor + 1e-9) {
                self.ev.diags.push(
                    Diagnostic::warning(
                        "shoal::range::depth",
                        format!("depth {d} m is below the sea floor, which is {floor:.3} m deep at ({} m, {} m): values there will be 0", at[0], at[1]),
                        span,
                        "deeper than the floor",
                    )
                    .with_help(format!("keep the radiometer's depths within 0 m .. {floor:.3} m")),
                );
            } else if let Some((shallow, x, y)) = bot.bathymetry.as_ref().map(|g| {
                shallowest_in_square(
                    g,
                    [at[0], at[1]],
                    footprint.unwrap_or(crate::scene::plan::DEFAULT_FOOTPRINT_M),
                )
            }) && let Some(d) = depths.iter().find(|d| **d > shallow + 1e-9)
            {
                // The footprint tallies average over the square: the part
                // of it under a shallower floor reads 0 and dilutes the rest.
                self.ev.diags.push(
                    Diagnostic::warning(
                        "shoal::range::depth",
                        format!("depth {d} m is below the sea floor in part of the radiometer's footprint (the floor is {shallow:.3} m deep at ({x:.1} m, {y:.1} m)): the footprint average counts that part as 0"),
                        span,
                        "deeper than the floor in part of the footprint",
                    )
                    .with_help(format!("keep the depths within 0 m .. {shallow:.3} m, or a smaller `footprint`")),
                );
            }
        }
        Some(ir::Sensor::Radiometer {
            name,
            at_m: [at[0], at[1]],
            depths_m: depths,
            measure: measure?,
            footprint_m: footprint,
            view_deg: view,
            response: response?,
            src,
        })
    }

    /// A list of texts (`["B1", "B2"]`, or one text).
    pub(super) fn text_list(&mut self, v: &RecField, what: &str) -> Option<Vec<String>> {
        let items = list_items(v);
        let mut out = Vec::with_capacity(items.len());
        for (x, s) in items {
            match x {
                Value::Text(t) => out.push(t),
                other => {
                    self.err(Diagnostic::error(
                        "shoal::type::mismatch",
                        format!("`{what}` is a list of texts, found {}", other.type_name()),
                        s,
                        "not text",
                    ));
                    return None;
                }
            }
        }
        Some(out)
    }

    /// A list of lengths (`[443 nm, 490 nm]`, or one length), in m.
    pub(super) fn length_list(&mut self, v: &RecField, what: &str) -> Option<Vec<f64>> {
        let items: Vec<(Value, Span)> = match &v.value {
            Value::List(xs) => xs.clone(),
            // A hyperspectral imager: `400 nm .. 700 nm step 5 nm`.
            Value::Range {
                start,
                end,
                step: Some(st),
                dim,
            } if *dim == Dim::LENGTH && *st > 0.0 && st.is_finite() => {
                let Some(points) = range_points(*start, *end, *st, MAX_SENSOR_BANDS) else {
                    self.err(Diagnostic::error(
                        "shoal::range::value",
                        format!("`{what}` spans more than {MAX_SENSOR_BANDS} bands"),
                        v.value_span,
                        "too many",
                    ));
                    return None;
                };
                points
                    .into_iter()
                    .map(|x| (Value::Num(x, Dim::LENGTH), v.value_span))
                    .collect()
            }
            _ => list_items(v),
        };
        let mut out = Vec::with_capacity(items.len());
        for (x, s) in items {
            match x {
                Value::Num(n, d) if d == Dim::LENGTH => out.push(n),
                other => {
                    self.err(Diagnostic::error(
                        "shoal::unit::mismatch",
                        format!(
                            "`{what}` are wavelengths, found {}",
                            other.num_dim().map_or(other.type_name(), |d| d.to_string())
                        ),
                        s,
                        "not a length",
                    ));
                    return None;
                }
            }
        }
        Some(out)
    }

    pub(super) fn too_many_depths(&mut self, span: Span) {
        self.err(
            Diagnostic::error(
                "shoal::range::value",
                format!("more than {MAX_RADIOMETER_DEPTHS} depths in one radiometer"),
                span,
                "too many",
            )
            .with_help(
                "space the depths wider: every depth is a tally plane that each photon's collisions add to, so pass 1 slows with their number",
            ),
        );
    }

    pub(super) fn depth_list(&mut self, d: &RecField) -> Option<Vec<f64>> {
        let mut out = Vec::new();
        match &d.value {
            Value::Range {
                start,
                end,
                step: Some(st),
                dim,
            } if *dim == Dim::LENGTH => {
                let Some(points) = range_points(*start, *end, *st, MAX_RADIOMETER_DEPTHS) else {
                    self.too_many_depths(d.value_span);
                    return None;
                };
                out.extend(points);
            }
            Value::Num(x, dim) if *dim == Dim::LENGTH => out.push(*x),
            Value::List(xs) => {
                for (x, s) in xs {
                    match x {
                        Value::Num(v, dim) if *dim == Dim::LENGTH => out.push(*v),
                        other => {
                            self.err(Diagnostic::error(
                                "shoal::unit::mismatch",
                                format!("a depth must be a length, found {}", other.type_name()),
                                *s,
                                "not a length",
                            ));
                            return None;
                        }
                    }
                }
            }
            _ => {
                self.type_err(d, "depths", "depths (a list or a range with `step`, in m)");
                return None;
            }
        }
        if out.len() > MAX_RADIOMETER_DEPTHS {
            self.too_many_depths(d.value_span);
            return None;
        }
        if out.is_empty() {
            self.err(Diagnostic::error(
                "shoal::range::value",
                "a radiometer needs at least one depth",
                d.value_span,
                "empty",
            ));
            return None;
        }
        if out.iter().any(|z| *z < 0.0) {
            self.err(Diagnostic::error(
                "shoal::range::value",
                "depths are positive downward from the surface (≥ 0 m)",
                d.value_span,
                "negative depth",
            ));
            return None;
        }
        if out.windows(2).any(|w| w[1] <= w[0]) {
            self.err(
                Diagnostic::error(
                    "shoal::range::order",
                    "depths must increase",
                    d.value_span,
                    "not increasing",
                )
                .with_help("list depths from shallow to deep"),
            );
            return None;
        }
        Some(out)
    }

    pub(super) fn measure_list(&mut self, m: &RecField) -> Option<Vec<ir::Quantity>> {
        let Value::List(xs) = &m.value else {
            self.type_err(m, "measure", "a list such as `[Ed, Eu, Lu]`");
            return None;
        };
        let mut out = Vec::new();
        let mut words = Vec::new();
        for (x, s) in xs {
            // A tallied quantity is itself; a product (Kd, Rrs, …) brings the
            // quantities it is computed from.
            let found = match x {
                Value::Keyword(k) => ir::Quantity::ALL
                    .iter()
                    .find(|q| q.name() == *k)
                    .map(|q| (*k, vec![*q]))
                    .or_else(|| {
                        ir::PRODUCTS
                            .iter()
                            .find(|(p, _)| p == k)
                            .map(|(p, q)| (*p, q.to_vec()))
                    }),
                _ => None,
            };
            let Some((word, needs)) = found else {
                let names = |it: &mut dyn Iterator<Item = &str>| it.collect::<Vec<_>>().join(", ");
                self.err(Diagnostic::error(
                    "shoal::type::mismatch",
                    format!(
                        "`measure` lists quantities ({}) and products ({}); found {}",
                        names(&mut ir::Quantity::ALL.iter().map(|q| q.name())),
                        names(&mut ir::PRODUCTS.iter().map(|p| p.0)),
                        x.type_name()
                    ),
                    *s,
                    "not a quantity",
                ));
                return None;
            };
            if words.contains(&word) {
                self.err(Diagnostic::error(
                    "shoal::name::duplicate",
                    "this quantity is listed twice",
                    *s,
                    "again",
                ));
                continue;
            }
            words.push(word);
            for q in needs {
                if !out.contains(&q) {
                    out.push(q);
                }
            }
        }
        out.sort();
        Some(out)
    }
}
