//! `render { .. }`, `sweep { .. }` and the scene's `param`s: the run's settings as the scene gives them.

use super::*;

impl Lower<'_, '_> {
    pub(super) fn render(&mut self, b: Option<&Block>) -> Option<ir::RenderSettings> {
        let mut out = ir::RenderSettings {
            photons: None,
            quality: ir::Quality::Standard,
            seed: 1,
            integrator: ir::Integrator::PhotonMap,
            area: ir::AreaCover::SceneExtent,
            camera_truncation_deg: None,
        };
        let Some(b) = b else { return Some(out) };
        let rec = self.body_record(b)?;
        let mut f = Fields::new(rec, "`render`", &schema::RENDER);
        let mut ok = true;
        if f.has("camera_truncation") {
            match self.field_quantity(&mut f, "camera_truncation") {
                Some((t, _)) => out.camera_truncation_deg = Some(t * DEG),
                None => ok = false,
            }
        }
        if let Some(p) = f.get("photons") {
            // 0 = chosen by the quality preset (its target error).
            match self.count(&p.value, p.value_span, "photons", 0) {
                Some(n) => out.photons = (n > 0).then_some(n),
                None => ok = false,
            }
        }
        if let Some(s) = f.get("seed") {
            match self.count(&s.value, s.value_span, "seed", 0) {
                Some(n) => out.seed = n,
                None => ok = false,
            }
        }
        if f.rec.fields.contains_key("quality") {
            match self.keyword(&mut f, "quality", "quality") {
                Some((k, _)) => {
                    out.quality = match k {
                        "draft" => ir::Quality::Draft,
                        "final" => ir::Quality::Final,
                        _ => ir::Quality::Standard,
                    }
                }
                None => ok = false,
            }
        }
        if f.rec.fields.contains_key("integrator") {
            match self.keyword(&mut f, "integrator", "integrator") {
                Some(("path", _)) => out.integrator = ir::Integrator::Path,
                Some(_) => {}
                None => ok = false,
            }
        }
        if f.rec.fields.contains_key("area") {
            match self.keyword(&mut f, "area", "area") {
                Some(("camera_views", _)) => out.area = ir::AreaCover::CameraViews,
                Some(_) => {}
                None => ok = false,
            }
        }
        self.finish(f);
        ok.then_some(out)
    }

    /// The `sweep { param = [v1, v2, …] }` block: each field names a param of
    /// the main file and lists its values; each value must have the param's
    /// type. The values are kept as source text, compiled as overrides per run.
    pub(super) fn sweep(&mut self, b: Option<&Block>, main: usize) -> Vec<ir::SweepAxis> {
        let Some(body) = b.and_then(|b| b.body.as_ref()) else {
            return Vec::new();
        };
        let params = self.ev.param_names(main);
        let env = self.env.clone();
        let mut axes: Vec<ir::SweepAxis> = Vec::new();
        let mut seen: BTreeMap<String, Span> = BTreeMap::new();
        for st in &body.stmts {
            let (name, value) = match st {
                Stmt::Field {
                    path, vars, value, ..
                } if path.len() == 1 && vars.is_empty() => (&path[0], value),
                _ => {
                    self.err(Diagnostic::error(
                        "shoal::sweep::syntax",
                        "a `sweep` block holds only `param = [values]` lines",
                        st.span(),
                        "not a param = [values] line",
                    ));
                    continue;
                }
            };
            if !params.contains(&name.name) {
                let mut d = Diagnostic::error(
                    "shoal::sweep::unknown",
                    format!(
                        "`sweep` varies `{}`, but the scene has no param `{}`",
                        name.name, name.name
                    ),
                    name.span,
                    "not a param",
                );
                d = match suggest(&name.name, params.iter().map(String::as_str)) {
                    Some(s) => d.with_help(format!("did you mean `{s}`?")),
                    None if params.is_empty() => {
                        d.with_help("declare it with `param NAME = default`")
                    }
                    None => d.with_help(format!("the scene's params are: {}", params.join(", "))),
                };
                self.err(d);
                continue;
            }
            if let Some(prev) = seen.insert(name.name.clone(), name.span) {
                self.err(
                    Diagnostic::error(
                        "shoal::sweep::duplicate",
                        format!("`sweep` varies `{}` twice", name.name),
                        name.span,
                        "again here",
                    )
                    .with_label(prev, "first here"),
                );
                continue;
            }
            let ExprKind::List(items) = &value.kind else {
                self.err(
                    Diagnostic::error(
                        "shoal::sweep::not_list",
                        format!("`sweep` needs a list of values for `{}`", name.name),
                        value.span,
                        "not a list",
                    )
                    .with_help(format!("write `{} = [v1, v2, …]`", name.name)),
                );
                continue;
            };
            if items.is_empty() {
                self.err(Diagnostic::error(
                    "shoal::sweep::empty",
                    format!("`sweep` gives `{}` no values", name.name),
                    value.span,
                    "empty list",
                ));
                continue;
            }
            let default = match self.ev.global(main, &name.name, name.span) {
                Ok(Some(v)) => v,
                _ => continue,
            };
            let mut values = Vec::new();
            for it in items {
                match self.ev.eval(it, &env) {
                    Ok(v) if v.same_type(&default) => {}
                    Ok(v) => self.err(
                        Diagnostic::error(
                            "shoal::sweep::type",
                            format!(
                                "`sweep` gives `{}` {}, but the param is {}",
                                name.name,
                                v.type_name(),
                                default.type_name()
                            ),
                            it.span,
                            format!("this is {}", v.type_name()),
                        )
                        .with_label(
                            name.span,
                            format!("`{}` is {}", name.name, default.type_name()),
                        ),
                    ),
                    Err(e) => self.fail(e),
                }
                values.push(self.ev.sources.slice(it.span).to_string());
            }
            axes.push(ir::SweepAxis {
                param: name.name.clone(),
                values,
            });
        }
        axes
    }

    pub(super) fn params(&mut self, main: usize) -> BTreeMap<String, String> {
        let mut out = BTreeMap::new();
        for name in self.ev.param_names(main) {
            if let Ok(Some(v)) = self.ev.global(main, &name, Span::default()) {
                let shown = match (&v, self.ev.param_unit(main, &name)) {
                    (Value::Num(x, d), Some((text, u))) if u.dim == *d && u.scale != 0.0 => {
                        format!("{} {text}", significant((x - u.offset) / u.scale))
                    }
                    _ => display_value(&v),
                };
                out.insert(name, shown);
            }
        }
        out
    }
}
