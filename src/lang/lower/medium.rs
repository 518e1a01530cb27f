//! `medium NAME { .. }`: the base water, constituents and layers, sampled onto bands and cut into homogeneous slabs by depth.

use super::*;

/// The error bound of one homogeneous sub-slab of a depth profile: the
/// optical depth by which replacing the profile with its average over the
/// sub-slab misplaces extinction or scattering (their spread over it × half
/// its thickness). 64 uniform sub-slabs over 1000 m (the first build's cut)
/// put a 9 m wide chlorophyll maximum into 15.6 m slabs and moved Ed at 5 m
/// by 27 %.
pub const PROFILE_TAU_ERROR: f64 = 0.01;

/// At most this many sub-slabs per layer of a depth profile (each slab costs
/// phase tables in the renderer); past it the compiler warns.
pub const PROFILE_MAX_SLABS: usize = 192;

/// Sub-slabs are not cut thinner than this, m.
pub(super) const PROFILE_MIN_SLAB_M: f64 = 0.01;

/// An unbounded column's profile is cut down to this depth, then continues
/// with the values there, m.
pub(super) const PROFILE_UNBOUNDED_TO_M: f64 = 200.0;

/// Nodes (on [0, 1]) and weights of 3-point Gauss–Legendre quadrature.
pub(super) const GAUSS_LEGENDRE_3: [(f64, f64); 3] = [
    (0.5 - 0.387_298_334_620_741_7, 5.0 / 18.0),
    (0.5, 8.0 / 18.0),
    (0.5 + 0.387_298_334_620_741_7, 5.0 / 18.0),
];

/// (name, a, b, phase) of the base water or one constituent.
pub(super) type Parts = (String, Option<RecField>, Option<RecField>, Option<RecField>);

/// A profile cut's worst error bound (optical depths) and whether the cap
/// on sub-slabs was hit.
pub(super) type CutQuality = (f64, bool);

/// A scatterer at one depth: (name, b per band, its `phase` field, its `b` field).
pub(super) type Scat = (String, Vec<f64>, Option<RecField>, RecField);

impl Lower<'_, '_> {
    pub(super) fn medium(
        &mut self,
        b: &Block,
        bands: &ir::Bands,
        bottom: Option<f64>,
    ) -> Option<(ir::Medium, Vec<f64>)> {
        let name = b
            .name
            .as_ref()
            .map_or("water".to_string(), |n| n.name.clone());
        let body = b.body.as_ref()?;
        let env = self.env.clone();
        let mut base: Option<(Record, Span)> = None;
        let mut base_failed = false;
        let mut n_override: Option<(Value, Span)> = None;
        let mut constituents: Vec<(Ident, Record, Span)> = Vec::new();
        let mut layers: Vec<(f64, f64, Span, &Body)> = Vec::new();
        let mut ok = true;
        for st in &body.stmts {
            match st {
                Stmt::Field {
                    path, vars, value, ..
                } if path.len() == 1 && schema::MEDIUM.field(&path[0].name).is_some() => {
                    match self.ev.eval_formula(vars, value, &env) {
                        Ok(v) => {
                            if path[0].name == "n" {
                                n_override = Some((v, value.span));
                            } else {
                                match v {
                                    Value::Record(r) if r.kind_name() == "water" => {
                                        base = Some((r, value.span))
                                    }
                                    other => {
                                        self.err(Diagnostic::error(
                                            "shoal::type::mismatch",
                                            format!("`base` must be a water such as `water.sea`, found {}", other.type_name()),
                                            value.span,
                                            "not a water",
                                        ));
                                        base_failed = true;
                                        ok = false;
                                    }
                                }
                            }
                        }
                        Err(e) => {
                            self.fail(e);
                            base_failed |= path[0].name == "base";
                            ok = false;
                        }
                    }
                }
                Stmt::Field { path, .. } => {
                    self.err(unknown_field(
                        "`medium`",
                        &schema::MEDIUM,
                        &path[0].name,
                        path[0].span,
                        &[],
                        Some("a medium holds `base = ..`, `n = ..`, `constituent NAME = ..` and `layer A .. B { .. }`"),
                    ));
                    ok = false;
                }
                Stmt::Constituent { name, value, span } => match self.ev.eval(value, &env) {
                    Ok(Value::Record(r)) if r.kind_name() == "constituent" => {
                        if let Some(prev) = constituents.iter().find(|c| c.0.name == name.name) {
                            self.err(
                                Diagnostic::error(
                                    "shoal::name::duplicate",
                                    format!("constituent `{}` is defined twice", name.name),
                                    name.span,
                                    "again",
                                )
                                .with_label(prev.0.span, "first here"),
                            );
                            ok = false;
                        } else {
                            constituents.push((name.clone(), r, *span));
                        }
                    }
                    Ok(other) => {
                        self.err(Diagnostic::error(
                            "shoal::type::mismatch",
                            format!("a constituent must be a `constituent` record, found {}", other.type_name()),
                            value.span,
                            "not a constituent",
                        ).with_help("use e.g. `particles.chlorophyll(2 mg/m^3)` or `constituent x { a(λ) = .. }`"));
                        ok = false;
                    }
                    Err(e) => {
                        self.fail(e);
                        ok = false;
                    }
                },
                Stmt::Layer { range, body, span } => match self.ev.eval(range, &env) {
                    Ok(Value::Range {
                        start,
                        end,
                        step: None,
                        dim,
                    }) if dim == Dim::LENGTH => {
                        if start < 0.0 {
                            self.err(Diagnostic::error(
                                "shoal::layer::range",
                                "layer depths are positive downward (≥ 0 m)",
                                range.span,
                                "negative depth",
                            ));
                            ok = false;
                        } else if end <= start {
                            self.err(Diagnostic::error(
                                "shoal::layer::range",
                                "a layer needs a positive thickness",
                                range.span,
                                "empty layer",
                            ));
                            ok = false;
                        } else {
                            layers.push((start, end, range.span, body));
                            let _ = span;
                        }
                    }
                    Ok(_) => {
                        self.err(Diagnostic::error(
                            "shoal::layer::range",
                            "a layer is a depth range like `0 m .. 2 m`",
                            range.span,
                            "not a depth range",
                        ));
                        ok = false;
                    }
                    Err(e) => {
                        self.fail(e);
                        ok = false;
                    }
                },
            }
        }
        layers.sort_by(|a, b| a.0.total_cmp(&b.0));
        for w in layers.windows(2) {
            if w[1].0 < w[0].1 {
                self.err(
                    Diagnostic::error(
                        "shoal::layer::overlap",
                        format!(
                            "layers overlap between {} m and {} m",
                            w[1].0,
                            w[0].1.min(w[1].1)
                        ),
                        w[1].2,
                        "this layer",
                    )
                    .with_label(w[0].2, "overlaps this one")
                    .with_help("make one layer end where the next begins"),
                );
                ok = false;
            }
        }
        let Some((base, base_span)) = base else {
            if base_failed {
                return None;
            }
            let span = b.name.as_ref().map_or(b.keyword_span, |n| n.span);
            let example = schema::MEDIUM.field("base").and_then(|f| f.required);
            self.err(missing_field(
                "`medium`",
                "base",
                span,
                example.unwrap_or_default(),
            ));
            return None;
        };
        if !ok {
            return None;
        }
        // Refractive index: the base's, unless overridden.
        let n_value = match &n_override {
            Some((v, s)) => Some((v.clone(), *s)),
            None => base
                .fields
                .get("n")
                .map(|f| (f.value.clone(), f.value_span)),
        };
        let n = match n_value {
            Some((v, s)) => self.spectrum_of(&v, s, "n", Dim::NONE, 1.0, bands)?,
            None => {
                self.err(missing_field(
                    "the base water (or the medium)",
                    "n",
                    base_span,
                    "write the index in the medium, e.g. `n = 1.34`",
                ));
                return None;
            }
        };
        if !self.in_range(&n, 1.0, 2.0, "the water's index", bands, base_span) {
            return None;
        }
        // Depth intervals: from the surface to the bottom (or unbounded), cut at layer edges.
        let mut cuts: Vec<f64> = vec![0.0];
        for l in &layers {
            cuts.push(l.0);
            cuts.push(l.1);
        }
        if let Some(d) = bottom {
            cuts.push(d);
            cuts.retain(|c| *c <= d);
        }
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        let mut slabs = Vec::new();
        let mut profile = ir::ProfileCut::default();
        for i in 0..cuts.len() {
            let top = cuts[i];
            let bot = cuts.get(i + 1).copied();
            if bot.is_none() && bottom.is_some() {
                break;
            }
            let mid = bot.map_or(top + 1.0, |b| 0.5 * (top + b));
            let layer = layers.iter().find(|l| mid >= l.0 && mid < l.1);
            let parts = self.layer_constituents(&constituents, layer.map(|l| l.3))?;
            let (mut s, cut) = self.slabs(&base, &parts, top, bot, bands)?;
            if let Some((err, capped)) = cut {
                profile.slabs += s.len();
                profile.tau_error = profile.tau_error.max(err);
                profile.capped |= capped;
            }
            slabs.append(&mut s);
        }
        if profile.tau_error > PROFILE_TAU_ERROR {
            let why = if profile.capped {
                format!("more than {PROFILE_MAX_SLABS} sub-slabs per layer")
            } else {
                format!("sub-slabs thinner than {PROFILE_MIN_SLAB_M} m")
            };
            self.ev.diags.push(
                Diagnostic::warning(
                    "shoal::medium::profile_cap",
                    format!(
                        "the depth profile varies too fast to cut into homogeneous sub-slabs within {PROFILE_TAU_ERROR} optical depths each without {why}; the worst is off by {:.3}",
                        profile.tau_error
                    ),
                    b.keyword_span,
                    "this medium",
                )
                .with_help("split the column with `layer` blocks where the profile changes fastest"),
            );
        }
        Some((
            ir::Medium {
                name,
                slabs,
                profile: (profile.slabs > 0).then_some(profile),
                src: self.src(b.span),
            },
            n,
        ))
    }

    /// Constituents with a layer's overrides applied.
    pub(super) fn layer_constituents(
        &mut self,
        cons: &[(Ident, Record, Span)],
        layer: Option<&Body>,
    ) -> Option<Vec<(String, Record)>> {
        let mut out: Vec<(String, Record)> = cons
            .iter()
            .map(|(n, r, _)| (n.name.clone(), r.clone()))
            .collect();
        let Some(body) = layer else { return Some(out) };
        let env = self.env.clone();
        for st in &body.stmts {
            let Stmt::Field {
                path, vars, value, ..
            } = st
            else {
                self.err(Diagnostic::error(
                    "shoal::layer::statement",
                    "a layer holds `constituent.field = value` overrides",
                    st.span(),
                    "not allowed in a layer",
                ));
                return None;
            };
            if path.len() != 2 {
                self.err(
                    Diagnostic::error(
                        "shoal::layer::statement",
                        "a layer override names a constituent and a field",
                        path[0].span,
                        "expected `constituent.field`",
                    )
                    .with_help("e.g. `phyto.chl = 4 mg/m^3`"),
                );
                return None;
            }
            let Some(idx) = out.iter().position(|(n, _)| *n == path[0].name) else {
                let names: Vec<&str> = out.iter().map(|(n, _)| n.as_str()).collect();
                let mut d = Diagnostic::error(
                    "shoal::name::unknown",
                    format!("the medium has no constituent `{}`", path[0].name),
                    path[0].span,
                    "unknown constituent",
                );
                if let Some(s) = suggest(&path[0].name, names.iter().copied()) {
                    d = d.with_help(format!("did you mean `{s}`?"));
                }
                self.err(d);
                return None;
            };
            let v = match self.ev.eval_formula(vars, value, &env) {
                Ok(v) => v,
                Err(e) => {
                    self.fail(e);
                    return None;
                }
            };
            let rec = out[idx].1.clone();
            let field = &path[1];
            let is_arg = rec
                .origin
                .as_ref()
                .is_some_and(|o| o.args.contains_key(&field.name));
            if is_arg {
                match self.ev.remake(&rec, field, v, value.span) {
                    Ok(Value::Record(r)) => out[idx].1 = r,
                    Ok(_) => return None,
                    Err(e) => {
                        self.fail(e);
                        return None;
                    }
                }
            } else if schema::CONSTITUENT.field(&field.name).is_some() {
                let mut r = rec;
                r.fields.insert(
                    field.name.clone(),
                    RecField {
                        value: v,
                        name_span: field.span,
                        value_span: value.span,
                    },
                );
                out[idx].1 = r;
            } else {
                // A constituent made by a constructor also takes its arguments.
                let args: Vec<String> = rec
                    .origin
                    .as_ref()
                    .map(|o| o.args.keys().cloned().collect())
                    .unwrap_or_default();
                self.err(unknown_field(
                    &format!("constituent `{}`", path[0].name),
                    &schema::CONSTITUENT,
                    &field.name,
                    field.span,
                    &args,
                    None,
                ));
                return None;
            }
        }
        Some(out)
    }

    /// Builds the homogeneous slabs of one depth interval. Where a property
    /// is a formula of z the interval is cut adaptively (see
    /// [`PROFILE_TAU_ERROR`]) and each sub-slab gets the average of a and b
    /// over its thickness (3-point Gauss–Legendre, so the optical depth is
    /// exact for any cubic profile); an unbounded interval is cut down to
    /// 200 m (or its top) and continues with the values there. Returns the
    /// slabs and, for a depth-varying interval, the worst sub-slab's error
    /// bound and whether the cap on sub-slabs stopped the refinement.
    pub(super) fn slabs(
        &mut self,
        base: &Record,
        parts: &[(String, Record)],
        top: f64,
        bot: Option<f64>,
        bands: &ir::Bands,
    ) -> Option<(Vec<ir::Slab>, Option<CutQuality>)> {
        // (name, a, b, phase) of the base water and each constituent.
        let mut comps: Vec<Parts> = Vec::new();
        comps.push((
            "water".into(),
            base.fields.get("a").cloned(),
            base.fields.get("b").cloned(),
            base.fields.get("phase").cloned(),
        ));
        for (n, r) in parts {
            for k in r.fields.keys() {
                if schema::CONSTITUENT.field(k).is_none() {
                    let what = format!("constituent `{n}`");
                    let span = r.fields[k].name_span;
                    let d = unknown_field(&what, &schema::CONSTITUENT, k, span, &[], None);
                    self.err(d);
                    return None;
                }
            }
            comps.push((
                n.clone(),
                r.fields.get("a").cloned(),
                r.fields.get("b").cloned(),
                r.fields.get("phase").cloned(),
            ));
        }
        let depth_varying = comps.iter().any(|(_, a, b, _)| {
            [a, b]
                .iter()
                .any(|f| matches!(f, Some(RecField { value: Value::Field(x), .. }) if x.uses_z))
        });
        if !depth_varying {
            let (a, sc) = self.sample_iops(&comps, top, bands)?;
            return Some((vec![self.slab(top, bot, a, sc)?], None));
        }
        let end = bot.unwrap_or(top.max(PROFILE_UNBOUNDED_TO_M));
        let (cuts, quality) = self.profile_cuts(&comps, top, end, bands)?;
        let mut out = Vec::with_capacity(cuts.len() + 1);
        for (t, b) in cuts {
            let (mut a, mut sc) = (vec![0.0; bands.len()], Vec::new());
            for (x, w) in GAUSS_LEGENDRE_3 {
                let (ai, si) = self.sample_iops(&comps, t + (b - t) * x, bands)?;
                a.iter_mut().zip(&ai).for_each(|(s, v)| *s += w * v);
                if sc.is_empty() {
                    sc = si
                        .iter()
                        .map(|(n, v, p, f)| (n.clone(), vec![0.0; v.len()], p.clone(), f.clone()))
                        .collect();
                }
                for ((_, acc, _, _), (_, v, _, _)) in sc.iter_mut().zip(&si) {
                    acc.iter_mut().zip(v).for_each(|(s, x)| *s += w * x);
                }
            }
            out.push(self.slab(t, Some(b), a, sc)?);
        }
        if bot.is_none() {
            let (a, sc) = self.sample_iops(&comps, end, bands)?;
            out.push(self.slab(end, None, a, sc)?);
        }
        Some((out, Some(quality)))
    }

    /// Cuts [top, end] where the water's properties vary: starting from
    /// pieces of at most a sixteenth of the interval (and ≤ 64 of them),
    /// the piece with the largest error bound (the spread of c and of b
    /// over five points of it, per band, times half its thickness: the
    /// optical depth a homogeneous piece misplaces) is halved until every
    /// piece is within [`PROFILE_TAU_ERROR`] or there are
    /// [`PROFILE_MAX_SLABS`]. Returns the pieces, the worst bound, and
    /// whether the cap was hit.
    pub(super) fn profile_cuts(
        &mut self,
        comps: &[Parts],
        top: f64,
        end: f64,
        bands: &ir::Bands,
    ) -> Option<(Vec<(f64, f64)>, CutQuality)> {
        let span = end - top;
        if span <= 0.0 {
            return Some((Vec::new(), (0.0, false)));
        }
        let n0 = ((span / 5.0).ceil() as usize).clamp(16, 64);
        let mut pieces: Vec<(f64, f64, f64)> = Vec::with_capacity(PROFILE_MAX_SLABS);
        for i in 0..n0 {
            let (t, b) = (
                top + span * i as f64 / n0 as f64,
                top + span * (i + 1) as f64 / n0 as f64,
            );
            pieces.push((t, b, self.piece_error(comps, t, b, bands)?));
        }
        let mut capped = false;
        loop {
            // The worst piece that may still be halved.
            let (k, worst) = pieces
                .iter()
                .enumerate()
                .filter(|(_, p)| p.1 - p.0 >= 2.0 * PROFILE_MIN_SLAB_M)
                .map(|(k, p)| (k, p.2))
                .fold((0, 0.0), |m, x| if x.1 > m.1 { x } else { m });
            if worst <= PROFILE_TAU_ERROR {
                break;
            }
            if pieces.len() >= PROFILE_MAX_SLABS {
                capped = true;
                break;
            }
            let (t, b, _) = pieces[k];
            let m = 0.5 * (t + b);
            pieces[k] = (t, m, self.piece_error(comps, t, m, bands)?);
            pieces.push((m, b, self.piece_error(comps, m, b, bands)?));
        }
        pieces.sort_by(|x, y| x.0.total_cmp(&y.0));
        let worst = pieces.iter().map(|p| p.2).fold(0.0, f64::max);
        Some((pieces.iter().map(|p| (p.0, p.1)).collect(), (worst, capped)))
    }

    /// The error bound of one homogeneous piece [t, b]: over its ends and
    /// Gauss–Legendre nodes, per band, the spread of c and of b, times half
    /// the thickness.
    pub(super) fn piece_error(
        &mut self,
        comps: &[Parts],
        t: f64,
        b: f64,
        bands: &ir::Bands,
    ) -> Option<f64> {
        let nb = bands.len();
        let (mut c_lo, mut c_hi) = (vec![f64::INFINITY; nb], vec![f64::NEG_INFINITY; nb]);
        let (mut b_lo, mut b_hi) = (c_lo.clone(), c_hi.clone());
        let nodes = [0.0, GAUSS_LEGENDRE_3[0].0, 0.5, GAUSS_LEGENDRE_3[2].0, 1.0];
        for x in nodes {
            let (a, sc) = self.sample_iops(comps, t + (b - t) * x, bands)?;
            for k in 0..nb {
                let bs: f64 = sc.iter().map(|s| s.1[k]).sum();
                let c = a[k] + bs;
                c_lo[k] = c_lo[k].min(c);
                c_hi[k] = c_hi[k].max(c);
                b_lo[k] = b_lo[k].min(bs);
                b_hi[k] = b_hi[k].max(bs);
            }
        }
        let spread = (0..nb)
            .map(|k| (c_hi[k] - c_lo[k]).max(b_hi[k] - b_lo[k]))
            .fold(0.0, f64::max);
        Some(spread * 0.5 * (b - t))
    }

    /// Total absorption and each scatterer at depth `z`.
    pub(super) fn sample_iops(
        &mut self,
        comps: &[Parts],
        z: f64,
        bands: &ir::Bands,
    ) -> Option<(Vec<f64>, Vec<Scat>)> {
        let mut a_tot = vec![0.0; bands.len()];
        let mut scatterers = Vec::new();
        for (name, a, bf, ph) in comps {
            if let Some(a) = a {
                let v = self.iop(a, "a", z, bands)?;
                for (x, y) in a_tot.iter_mut().zip(&v) {
                    *x += y;
                }
            }
            if let Some(bf) = bf {
                let v = self.iop(bf, "b", z, bands)?;
                scatterers.push((name.clone(), v, ph.clone(), bf.clone()));
            }
        }
        Some((a_tot, scatterers))
    }

    /// One homogeneous slab; a scatterer with some b > 0 needs a phase function.
    pub(super) fn slab(
        &mut self,
        top: f64,
        bot: Option<f64>,
        a: Vec<f64>,
        sc: Vec<Scat>,
    ) -> Option<ir::Slab> {
        let mut scatterers = Vec::new();
        for (name, v, ph, bf) in sc {
            if !v.iter().any(|x| *x > 0.0) {
                continue;
            }
            let phase = match ph {
                Some(RecField {
                    value: Value::Phase(p),
                    ..
                }) => p.clone(),
                Some(p) => {
                    self.type_err(&p, "phase", "a phase function such as `hg(0.9)`");
                    return None;
                }
                None => {
                    // Needed only where it scatters, so the example is here.
                    self.err(missing_field(
                        &format!("constituent `{name}`, which scatters,"),
                        "phase",
                        bf.name_span,
                        "add e.g. `phase = hg(0.9)` or `phase = particles.petzold`",
                    ));
                    return None;
                }
            };
            scatterers.push(ir::Scatterer { name, phase, b: v });
        }
        Some(ir::Slab {
            top_m: top,
            bottom_m: bot,
            a,
            scatterers,
        })
    }

    /// Samples an absorption/scattering coefficient at depth `z` on the bands.
    pub(super) fn iop(
        &mut self,
        f: &RecField,
        name: &str,
        z: f64,
        bands: &ir::Bands,
    ) -> Option<Vec<f64>> {
        let field = match &f.value {
            Value::Field(x) if x.dim == Dim::PER_LENGTH => x.clone(),
            other => {
                let v = self.spectrum_of(other, f.value_span, name, Dim::PER_LENGTH, 1.0, bands)?;
                return self.non_negative(v, name, f, bands);
            }
        };
        let mut v = Vec::with_capacity(bands.len());
        for (&c, &w) in bands.center_nm.iter().zip(&bands.width_nm) {
            match band_value(&field, c, w, bands.sampling, z) {
                Ok(x) if x.is_finite() => v.push(x),
                Ok(x) => {
                    self.err(Diagnostic::error(
                        "shoal::formula::not_finite",
                        format!("`{name}` is {x} at {c} nm, {z} m"),
                        f.value_span,
                        "not finite",
                    ));
                    return None;
                }
                Err(d) => {
                    self.err(*d);
                    return None;
                }
            }
        }
        self.non_negative(v, name, f, bands)
    }

    pub(super) fn non_negative(
        &mut self,
        v: Vec<f64>,
        name: &str,
        f: &RecField,
        bands: &ir::Bands,
    ) -> Option<Vec<f64>> {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            self.err(
                Diagnostic::error(
                    "shoal::formula::not_finite",
                    format!("`{name}` is {} at {} nm", v[i], bands.center_nm[i]),
                    f.value_span,
                    "not finite",
                )
                .with_help("a coefficient must be a finite number of 1/m: check for a division by zero or an overflowing exp"),
            );
            return None;
        }
        if let Some(i) = v.iter().position(|x| *x < 0.0) {
            let what = if name == "a" {
                "absorption"
            } else {
                "scattering"
            };
            self.err(Diagnostic::error(
                "shoal::range::value",
                format!(
                    "{what} cannot be negative; `{name}` is {:.4e} /m at {} nm",
                    v[i], bands.center_nm[i]
                ),
                f.value_span,
                "negative here",
            ));
            return None;
        }
        Some(v)
    }
}
