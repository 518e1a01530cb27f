//! Lowering: evaluated blocks → the scene graph ([`ir::Scene`]).
//!
//! Each block is checked against its schema (known fields, their types and
//! units, valid ranges), every formula is sampled onto the band grid (and onto
//! a depth grid where it varies with depth), and values are converted from
//! canonical SI to the scene graph's display units.

use super::ast::*;
use super::band_mean::band_value;
use super::diagnostics::{Diagnostic, suggest};
use super::eval::{Env, Evaluator};
use super::span::Span;
use super::units::Dim;
use super::value::*;
use crate::scene::ir;
use schema::BlockSchema;
use std::collections::{BTreeMap, BTreeSet};

mod bands;
mod bottom;
mod lamp;
mod medium;
mod moon;
mod object;
mod render;
mod response;
pub mod schema;
mod sensor;
mod sky;
mod sun;
mod surface;

pub use medium::{PROFILE_MAX_SLABS, PROFILE_TAU_ERROR};
pub use object::MESH_SCALE;
pub use response::MAX_SENSOR_BANDS;
pub use sensor::MAX_RADIOMETER_DEPTHS;

pub(super) const NM: f64 = 1e-9;

/// A table column of wavelength as a formula of λ (linear interpolation).
fn column_field(t: &std::sync::Arc<Table>, i: usize, dim: Dim, span: Span) -> Field {
    let t = t.clone();
    Field {
        dim,
        uses_lambda: true,
        uses_z: false,
        f: std::sync::Arc::new(move |l, _| {
            super::builtins::interp(&t, i, l, span).map_err(Box::new)
        }),
        cost: 1,
    }
}

const DEG: f64 = 180.0 / std::f64::consts::PI;

/// Names a run's own files take in its output folder (`report.json`, and
/// `tile.json` for a camera tile), which no sensor may take.
pub const RESERVED_OUTPUT_NAMES: [&str; 2] = ["report", "tile"];

/// Lowers the main module. Returns None when errors were reported.
pub fn lower(ev: &mut Evaluator, main: usize) -> Option<ir::Scene> {
    let blocks: Vec<Block> = ev.modules[main]
        .ast
        .items
        .iter()
        .filter_map(|i| {
            if let Item::Block(b) = i {
                Some(b.clone())
            } else {
                None
            }
        })
        .collect();
    let env = ev.module_env(main);
    ev.force_definitions(main);
    let bands_span = blocks
        .iter()
        .find(|b| b.kind == BlockKind::Bands)
        .map(|b| b.span);
    let mut cx = Lower {
        ev,
        env,
        bands_span,
    };
    cx.check_singletons(&blocks);
    let first = |k: BlockKind| blocks.iter().find(|b| b.kind == k);

    let bands = match first(BlockKind::Bands) {
        Some(b) => cx.bands(b),
        None => {
            let span = Span::new(cx.ev.modules[main].file, 0, 0);
            cx.err(
                Diagnostic::error(
                    "shoal::scene::missing_block",
                    "the scene has no `bands`",
                    span,
                    "expected a `bands` line",
                )
                .with_help("add e.g. `bands 400 nm .. 700 nm step 10 nm`"),
            );
            None
        }
    };
    let bands = bands?;
    let bottom = first(BlockKind::Bottom).and_then(|b| cx.bottom(b, &bands));
    let sun = first(BlockKind::Sun).and_then(|b| cx.sun(b, &bands));
    let moon = first(BlockKind::Moon).and_then(|b| cx.moon(b, &bands));
    let sky = first(BlockKind::Sky).and_then(|b| cx.sky(b, &bands));
    if let (Some(k), Some(s)) = (&sky, &sun)
        && k.model == ir::SkyModel::CieClear
        && s.zenith_deg >= 90.0
    {
        cx.ev.diags.push(
                Diagnostic::warning(
                    "shoal::sky::cie_twilight",
                    "the CIE clear sky is defined for a sun above the horizon; it is evaluated with the sun on the horizon",
                    b_span(first(BlockKind::Sky)),
                    "this sky",
                )
                .with_help("for twilight, give a measured distribution with std.sky.tabulated"),
            );
    }
    let medium = match first(BlockKind::Medium) {
        Some(b) => cx.medium(b, &bands, bottom.as_ref().map(|b| b.depth_m)),
        None => {
            let span = Span::new(cx.ev.modules[main].file, 0, 0);
            cx.err(
                Diagnostic::error(
                    "shoal::scene::missing_block",
                    "the scene has no `medium`",
                    span,
                    "expected a water column",
                )
                .with_help("add e.g. `medium sea { base = water.sea }` after `import std.water`"),
            );
            None
        }
    };
    let surface = cx.surface(
        first(BlockKind::Surface),
        &bands,
        medium.as_ref().map(|m| &m.1),
    );
    let mut sensors = Vec::new();
    let mut sensor_spans = Vec::new();
    for b in blocks.iter().filter(|b| b.kind == BlockKind::Sensor) {
        if let Some(s) = cx.sensor(b, bottom.as_ref(), &bands) {
            sensors.push(s);
            sensor_spans.push(b.keyword_span);
        }
    }
    let mut objects = Vec::new();
    for b in blocks.iter().filter(|b| b.kind == BlockKind::Object) {
        if let Some(o) = cx.object(b, &bands) {
            objects.push(o);
        }
    }
    let mut lamps = Vec::new();
    for b in blocks.iter().filter(|b| b.kind == BlockKind::Lamp) {
        if let Some(l) = cx.lamp(b, &bands, &sensors, bottom.as_ref()) {
            lamps.push(l);
        }
    }
    let render = cx.render(first(BlockKind::Render));
    for (lo, hi, model, span) in std::mem::take(&mut cx.ev.wavelength_fits) {
        let outside: Vec<String> = bands
            .center_nm
            .iter()
            .filter(|c| **c < lo || **c > hi)
            .map(|c| format!("{c} nm"))
            .collect();
        if !outside.is_empty() {
            cx.ev.diags.push(
                Diagnostic::warning(
                    "shoal::range::extrapolated",
                    format!(
                        "{model} is fitted on {lo}–{hi} nm: at {} it is extrapolated",
                        outside.join(", ")
                    ),
                    span,
                    "extrapolated outside its fit",
                )
                .with_help("give the index as a number or a table for those bands"),
            );
        }
    }
    if let (Some(m), Some(b)) = (&medium, first(BlockKind::Bands)) {
        let camera = sensors
            .iter()
            .any(|s| matches!(s, ir::Sensor::Camera { .. }));
        let deepest = sensors
            .iter()
            .filter_map(|s| match s {
                ir::Sensor::Radiometer { depths_m, .. } => depths_m.last().copied(),
                _ => None,
            })
            .chain(bottom.as_ref().filter(|_| camera).map(|b| b.depth_m))
            .fold(0.0, f64::max);
        if let Some(d) =
            super::band_mean::within_band_attenuation(&bands, &m.0, deepest, b.keyword_span)
        {
            cx.ev.diags.push(d);
        }
    }
    if sun.is_none()
        && moon.is_none()
        && sky.is_none()
        && lamps.is_empty()
        && !cx.ev.diags.has_errors()
    {
        let span = blocks.first().map_or(Span::default(), |b| b.keyword_span);
        cx.ev.diags.push(
            Diagnostic::warning(
                "shoal::scene::no_light",
                "the scene has no `sun`, `moon`, `sky` or `lamp`: everything will be dark",
                span,
                "no light source",
            )
            .with_help("add a `sun { .. }` or `sky { .. }` block"),
        );
    }
    let params = cx.params(main);
    let sweep = cx.sweep(first(BlockKind::Sweep), main);
    if cx.ev.diags.has_errors() {
        return None;
    }
    let mut scene = ir::Scene {
        version: env!("CARGO_PKG_VERSION").to_string(),
        bands,
        lights: sun
            .map(ir::Light::Sun)
            .into_iter()
            .chain(moon.map(ir::Light::Moon))
            .chain(sky.map(ir::Light::Sky))
            .chain(lamps.into_iter().map(ir::Light::Lamp))
            .collect(),
        surface: surface?,
        medium: medium?.0,
        bottom,
        objects,
        sensors,
        render: render?,
        params,
        warnings: Vec::new(),
        sweep,
    };
    warn_views_beyond_area(&mut cx, &scene, &sensor_spans);
    scene.warnings = cx
        .ev
        .diags
        .items
        .iter()
        .filter(|d| !d.is_error())
        .map(|d| d.message.clone())
        .collect();
    Some(scene)
}

/// Warns about each camera that sees the water beyond the propagation area
/// of a scene that varies across the water: there it sees the area's light
/// field repeated, not the light of the place it looks at.
fn warn_views_beyond_area(cx: &mut Lower, scene: &ir::Scene, spans: &[Span]) {
    let (area, cameras) = crate::scene::plan::camera_views_beyond_area(scene);
    for (i, beyond) in cameras {
        cx.ev.diags.push(
            Diagnostic::warning(
                "shoal::camera::beyond_area",
                format!(
                    "camera `{}` sees the water up to {beyond:.0} m beyond the {area:.0} m propagation area (the grid, 30 m around each object, the margin around each lamp, the radiometers' footprints): there the light field repeats the area's",
                    scene.sensors[i].name()
                ),
                spans[i],
                "this camera",
            )
            .with_help("aim it inside the area, or write `render { area = camera_views }` to spread pass 1 over what the cameras see (fewer photons per m², and an edit of a camera then re-shoots pass 1)"),
        );
    }
}

/// The error for a field `name`, written at `span`, that `what` (a block
/// or record read through `schema`) does not have: "did you mean" the
/// nearest of the schema's names and `also` (a record's constructor
/// arguments, say), or else `listing`, or else the schema's names.
fn unknown_field(
    what: &str,
    schema: &BlockSchema,
    name: &str,
    span: Span,
    also: &[String],
    listing: Option<&str>,
) -> Diagnostic {
    let d = Diagnostic::error(
        "shoal::field::unknown",
        format!("{what} has no field `{name}`"),
        span,
        "unknown field",
    );
    let mut names: Vec<&str> = schema.names().collect();
    names.extend(also.iter().map(String::as_str));
    match suggest(name, names.iter().copied()) {
        Some(s) => d.with_help(format!("did you mean `{s}`?")),
        None => d.with_help(listing.map_or_else(
            || format!("{what} takes: {}", names.join(", ")),
            str::to_string,
        )),
    }
}

/// The error for a field that `what` needs and lacks, pointing at `span`
/// (the block's name or keyword); `example` (the schema's, or the block's
/// own where the need depends on other fields) shows how to write it.
fn missing_field(what: &str, name: &str, span: Span, example: &str) -> Diagnostic {
    let d = Diagnostic::error(
        "shoal::field::missing",
        format!("{what} needs `{name}`"),
        span,
        format!("`{name}` is missing"),
    );
    if example.is_empty() {
        d
    } else {
        d.with_help(example.to_string())
    }
}

struct Lower<'a, 'r> {
    ev: &'a mut Evaluator<'r>,
    env: Env,
    /// Where the band grid was written: tables evaluated outside their range point here too.
    bands_span: Option<Span>,
}

/// A record being checked against a schema: tracks which fields were read so
/// the rest can be reported as unknown, with suggestions.
struct Fields {
    rec: Record,
    what: String,
    schema: &'static BlockSchema,
    used: BTreeSet<&'static str>,
}

impl Fields {
    fn new(rec: Record, what: impl Into<String>, schema: &'static BlockSchema) -> Fields {
        Fields {
            rec,
            what: what.into(),
            schema,
            used: BTreeSet::new(),
        }
    }

    /// The field as written (and marks it read). `name` must be in the
    /// schema: a field read but not declared would be unknown to the
    /// unknown-field check and to editors.
    fn get(&mut self, name: &'static str) -> Option<RecField> {
        assert!(
            self.schema.field(name).is_some(),
            "`{name}` is read but not in the `{}` schema",
            self.schema.name
        );
        self.used.insert(name);
        self.rec.fields.get(name).cloned()
    }

    /// Whether the field is written.
    fn has(&self, name: &str) -> bool {
        self.rec.fields.contains_key(name)
    }

    /// The schema's entry for a field this block's code reads.
    fn spec(&self, name: &str) -> &'static schema::FieldSpec {
        self.schema
            .field(name)
            .unwrap_or_else(|| panic!("`{name}` is not in the `{}` schema", self.schema.name))
    }
}

impl<'a, 'r> Lower<'a, 'r> {
    fn err(&mut self, mut d: Diagnostic) {
        if d.code == "shoal::table::range"
            && let Some(s) = self.bands_span
        {
            d = d.with_label(s, "the bands that fall outside");
        }
        self.ev.diags.push(d);
    }

    fn fail(&mut self, f: Fail) {
        self.ev.report(f);
    }

    fn src(&self, span: Span) -> ir::SrcRef {
        ir::SrcRef {
            file: self.ev.sources.get(span.file).name.clone(),
            start: span.start,
            end: span.end,
        }
    }

    /// Sensors name their output files (`NAME.json`, `NAME.exr`, …), so no two
    /// may differ only in case (they collide on macOS and Windows file
    /// systems) and none may take the name of a run's own files.
    fn check_output_name(
        &mut self,
        kind: BlockKind,
        n: &Ident,
        names: &mut BTreeMap<String, (String, Span)>,
    ) {
        let folded = n.name.to_lowercase();
        if kind == BlockKind::Sensor && RESERVED_OUTPUT_NAMES.contains(&folded.as_str()) {
            self.err(
                Diagnostic::error(
                    "shoal::name::reserved",
                    format!(
                        "a sensor cannot be named `{}`: `{folded}.json` is the run's own file",
                        n.name
                    ),
                    n.span,
                    "reserved output name",
                )
                .with_help(format!(
                    "the names {} are taken by a run's outputs",
                    RESERVED_OUTPUT_NAMES.join(", ")
                )),
            );
        }
        if let Some((first, prev)) = names.insert(folded, (n.name.clone(), n.span)) {
            let message = if first == n.name {
                format!("two sensors, objects or lamps are named `{first}`")
            } else {
                format!("`{first}` and `{}` differ only in case", n.name)
            };
            self.err(
                Diagnostic::error("shoal::name::duplicate", message, n.span, "used again here")
                    .with_label(prev, "first used here")
                    .with_help(
                        "outputs are named after sensors, so names must be unique \
                         (ignoring case: file systems on macOS and Windows do)",
                    ),
            );
        }
    }

    fn check_singletons(&mut self, blocks: &[Block]) {
        let mut seen: BTreeMap<BlockKind, Span> = BTreeMap::new();
        let mut names = BTreeMap::new();
        for b in blocks {
            if matches!(
                b.kind,
                BlockKind::Sensor | BlockKind::Object | BlockKind::Lamp
            ) {
                if let Some(n) = &b.name {
                    self.check_output_name(b.kind, n, &mut names);
                }
                continue;
            }
            if let Some(prev) = seen.insert(b.kind, b.keyword_span) {
                let what = if b.kind == BlockKind::Medium {
                    " (one water column per scene)"
                } else {
                    ""
                };
                self.err(
                    Diagnostic::error(
                        "shoal::scene::duplicate_block",
                        format!("the scene has two `{}` blocks{what}", b.kind.keyword()),
                        b.keyword_span,
                        "second one",
                    )
                    .with_label(prev, "first one")
                    .with_help("merge them into one block"),
                );
            }
        }
    }

    /// Evaluates the expression of a `bands EXPR`, `sensor NAME = EXPR` or
    /// `object NAME = EXPR` block (None, reported, when it fails).
    fn block_value<'b>(&mut self, b: &'b Block) -> Option<(&'b Expr, Value)> {
        let e = b.value.as_ref()?;
        match self.ev.eval(e, &self.env.clone()) {
            Ok(v) => Some((e, v)),
            Err(f) => {
                self.fail(f);
                None
            }
        }
    }

    /// Evaluates a block body as a typed record named after the block.
    fn body_record(&mut self, b: &Block) -> Option<Record> {
        let body = b.body.as_ref()?;
        let kind = Ident {
            name: b.kind.keyword().to_string(),
            span: b.keyword_span,
        };
        match self.ev.typed_record(&kind, body, &self.env.clone(), b.span) {
            Ok(Value::Record(r)) => Some(r),
            Ok(_) => None,
            Err(e) => {
                self.fail(e);
                None
            }
        }
    }

    /// Reports the fields written that the block did not read (unknown to
    /// its schema), with the nearest field name as a suggestion.
    fn finish(&mut self, f: Fields) {
        for (name, field) in &f.rec.fields {
            if !f.used.contains(name.as_str()) {
                let d = unknown_field(&f.what, f.schema, name, field.name_span, &[], None);
                self.err(d);
            }
        }
    }

    fn missing(&mut self, f: &Fields, name: &str, hint: &str) {
        let span = f.rec.kind.as_ref().map_or(f.rec.span, |k| k.span);
        self.err(missing_field(&f.what, name, span, hint));
    }

    fn type_err(&mut self, field: &RecField, name: &str, want: &str) {
        self.err(
            Diagnostic::error(
                "shoal::type::mismatch",
                format!("`{name}` must be {want}, found {}", field.value.type_name()),
                field.value_span,
                format!("this is {}", field.value.type_name()),
            )
            .with_label(field.name_span, format!("{want} expected")),
        );
    }

    fn unit_err(&mut self, field: &RecField, name: &str, want: Dim, found: Dim, meaning: &str) {
        self.err(
            Diagnostic::error(
                "shoal::unit::mismatch",
                format!("`{name}` {meaning} expected {want}, found {found}"),
                field.value_span,
                format!("this is {found}"),
            )
            .with_label(field.name_span, format!("{want} expected")),
        );
    }

    // ------------------------------------------------------------ typed getters

    /// A constant quantity in canonical units.
    fn quantity(
        &mut self,
        f: &mut Fields,
        name: &'static str,
        dim: Dim,
        meaning: &str,
    ) -> Option<(f64, Span)> {
        let field = f.get(name)?;
        match &field.value {
            Value::Num(v, d) if *d == dim => Some((*v, field.value_span)),
            Value::Num(_, d) => {
                let d = *d;
                self.unit_err(&field, name, dim, d, meaning);
                None
            }
            _ => {
                self.type_err(&field, name, &format!("a constant quantity in {dim}"));
                None
            }
        }
    }

    /// A constant quantity read by its schema entry: when absent, the
    /// missing-field error if the block needs it (with the entry's example);
    /// when written, the unit error (with its meaning), the type error and
    /// the range error (with its hint) all from the entry. Canonical units.
    fn field_quantity(&mut self, f: &mut Fields, name: &'static str) -> Option<(f64, Span)> {
        let spec = f.spec(name);
        let schema::Kind::Quantity(dim) = spec.kind else {
            panic!(
                "`{name}` is not a quantity in the `{}` schema",
                f.schema.name
            );
        };
        if self.left_out(f, name) {
            return None;
        }
        let (v, span) = self.quantity(f, name, dim, &format!("({})", spec.doc))?;
        if let Some(r) = spec.range
            && !r.contains(v)
        {
            let mut d = Diagnostic::error(
                "shoal::range::value",
                format!(
                    "`{name}` of {} must be in {}, found {}",
                    f.what,
                    r.text(),
                    r.shown.show(v)
                ),
                span,
                "out of range",
            );
            if !spec.hint.is_empty() {
                d = d.with_help(spec.hint);
            }
            self.err(d);
            return None;
        }
        Some((v, span))
    }

    /// A value per band read by its schema entry (`scale`: canonical units
    /// per display unit): the missing-field error when the block needs it,
    /// the unit and type errors with the entry's dimension.
    fn field_spectrum(
        &mut self,
        f: &mut Fields,
        name: &'static str,
        scale: f64,
        bands: &ir::Bands,
    ) -> Option<Vec<f64>> {
        let spec = f.spec(name);
        let schema::Kind::Spectrum(dim) = spec.kind else {
            panic!(
                "`{name}` is not a spectrum in the `{}` schema",
                f.schema.name
            );
        };
        if self.left_out(f, name) {
            return None;
        }
        self.spectrum(f, name, dim, scale, bands)
    }

    /// Whether the field `name` is not written; then it is marked read and,
    /// when the block needs it, reported missing with the schema's example.
    fn left_out(&mut self, f: &mut Fields, name: &'static str) -> bool {
        if f.has(name) {
            return false;
        }
        f.used.insert(name);
        if let Some(example) = f.spec(name).required {
            self.missing(f, name, example);
        }
        true
    }

    /// Reports each field the block needs that is not written (with its
    /// schema example), and marks them read; true when all are there.
    fn require_all(&mut self, f: &mut Fields) -> bool {
        let mut ok = true;
        for spec in f.schema.fields {
            if spec.required.is_some() && self.left_out(f, spec.name) {
                ok = false;
            }
        }
        ok
    }

    /// A non-negative integer count.
    fn count(&mut self, v: &Value, span: Span, name: &str, min: u64) -> Option<u64> {
        match v {
            Value::Num(x, d)
                if d.is_none() && x.fract() == 0.0 && *x >= min as f64 && *x <= 9.007e15 =>
            {
                Some(*x as u64)
            }
            Value::Num(x, d) if d.is_none() => {
                self.err(Diagnostic::error(
                    "shoal::range::value",
                    format!("`{name}` must be a whole number ≥ {min}, found {x}"),
                    span,
                    "not a valid count",
                ));
                None
            }
            other => {
                self.err(Diagnostic::error(
                    "shoal::type::mismatch",
                    format!(
                        "`{name}` must be a whole number, found {}",
                        other.type_name()
                    ),
                    span,
                    "not a count",
                ));
                None
            }
        }
    }

    fn pair_counts(&mut self, field: &RecField, name: &str) -> Option<[u32; 2]> {
        match &field.value {
            Value::Pair(a, b) => {
                let x = self.count(a, field.value_span, name, 1)?;
                let y = self.count(b, field.value_span, name, 1)?;
                if x > 65536 || y > 65536 {
                    self.err(Diagnostic::error(
                        "shoal::range::value",
                        format!("`{name}` is too large (at most 65536 each)"),
                        field.value_span,
                        "too large",
                    ));
                    return None;
                }
                Some([x as u32, y as u32])
            }
            _ => {
                self.type_err(field, name, "a pair of counts like `256 x 256`");
                None
            }
        }
    }

    fn pair_lengths(&mut self, field: &RecField, name: &str) -> Option<[f64; 2]> {
        match &field.value {
            Value::Pair(a, b) => match (&**a, &**b) {
                (Value::Num(x, dx), Value::Num(y, dy))
                    if *dx == Dim::LENGTH && *dy == Dim::LENGTH && *x > 0.0 && *y > 0.0 =>
                {
                    Some([*x, *y])
                }
                _ => {
                    self.type_err(field, name, "two positive lengths like `200 m x 200 m`");
                    None
                }
            },
            _ => {
                self.type_err(field, name, "two lengths like `200 m x 200 m`");
                None
            }
        }
    }

    /// Samples a numeric value (constant, formula of λ, table column of λ) on the bands.
    fn spectrum_of(
        &mut self,
        v: &Value,
        span: Span,
        name: &str,
        dim: Dim,
        scale: f64,
        bands: &ir::Bands,
    ) -> Option<Vec<f64>> {
        let field = match v {
            Value::Num(x, d) if *d == dim => return Some(vec![x / scale; bands.len()]),
            Value::Field(f) if f.dim == dim => {
                if f.uses_z {
                    self.err(
                        Diagnostic::error(
                            "shoal::formula::depth",
                            format!("`{name}` cannot vary with depth"),
                            span,
                            "this formula uses z",
                        )
                        .with_help("only water-column properties may depend on z"),
                    );
                    return None;
                }
                f.clone()
            }
            Value::Column(t, i) if t.columns[*i].1 == dim && t.x_dim == Dim::LENGTH => {
                column_field(t, *i, dim, span)
            }
            other => {
                let found = other.num_dim().map_or(other.type_name(), |d| d.to_string());
                let d = if other.num_dim().is_some() {
                    Diagnostic::error(
                        "shoal::unit::mismatch",
                        format!("`{name}` expected {dim}, found {found}"),
                        span,
                        format!("this is {found}"),
                    )
                } else {
                    Diagnostic::error(
                        "shoal::type::mismatch",
                        format!("`{name}` must be a spectrum in {dim}, found {found}"),
                        span,
                        format!("this is {found}"),
                    )
                };
                self.err(d);
                return None;
            }
        };
        let mut out = Vec::with_capacity(bands.len());
        for (&c, &w) in bands.center_nm.iter().zip(&bands.width_nm) {
            match band_value(&field, c, w, bands.sampling, 0.0) {
                Ok(x) if x.is_finite() => out.push(x / scale),
                Ok(x) => {
                    self.err(Diagnostic::error(
                        "shoal::formula::not_finite",
                        format!("`{name}` is {x} at {c} nm"),
                        span,
                        "this formula is not finite there",
                    ));
                    return None;
                }
                Err(d) => {
                    self.err(*d);
                    return None;
                }
            }
        }
        Some(out)
    }

    fn spectrum(
        &mut self,
        f: &mut Fields,
        name: &'static str,
        dim: Dim,
        scale: f64,
        bands: &ir::Bands,
    ) -> Option<Vec<f64>> {
        let field = f.get(name)?;
        self.spectrum_of(&field.value, field.value_span, name, dim, scale, bands)
    }

    /// Checks every band's value lies in [lo, hi]; reports the first that does not.
    fn in_range(
        &mut self,
        v: &[f64],
        lo: f64,
        hi: f64,
        what: &str,
        bands: &ir::Bands,
        span: Span,
    ) -> bool {
        let Some(i) = v.iter().position(|x| !(lo..=hi).contains(x)) else {
            return true;
        };
        self.err(Diagnostic::error(
            "shoal::range::value",
            format!(
                "{what} must be in [{lo}, {hi}]; it is {} at {} nm",
                v[i], bands.center_nm[i]
            ),
            span,
            "out of range",
        ));
        false
    }

    fn in_unit_interval(&mut self, v: &[f64], bands: &ir::Bands, name: &str, span: Span) -> bool {
        self.in_range(v, 0.0, 1.0, &format!("`{name}`"), bands, span)
    }

    fn vector(
        &mut self,
        f: &mut Fields,
        name: &'static str,
        len: usize,
        dim: Dim,
    ) -> Option<Vec<f64>> {
        let field = f.get(name)?;
        match &field.value {
            Value::Vector(v, d) if v.len() == len && *d == dim => Some(v.clone()),
            _ => {
                let want = if len == 3 {
                    format!("a vector (x, y, z) in {dim}")
                } else {
                    format!("a pair (x, y) in {dim}")
                };
                self.type_err(&field, name, &want);
                None
            }
        }
    }

    fn keyword(
        &mut self,
        f: &mut Fields,
        name: &'static str,
        group: &str,
    ) -> Option<(&'static str, Span)> {
        let field = f.get(name)?;
        match &field.value {
            Value::Keyword(k) if super::builtins::keyword_group(k) == group => {
                Some((k, field.value_span))
            }
            _ => {
                let opts: Vec<&str> = super::builtins::KEYWORDS
                    .iter()
                    .filter(|k| k.1 == group)
                    .map(|k| k.0)
                    .collect();
                self.type_err(&field, name, &format!("one of {}", opts.join(", ")));
                None
            }
        }
    }

    // ------------------------------------------------------------ blocks

    /// Whether every coordinate of `v` (m) lies within
    /// [`crate::scene::asc::MAX_COORDINATE_M`] of the origin: beyond, f64
    /// positions lose the millimetres a ray step needs (at 1e17 m one ulp
    /// is 16 m) and radiances come out wrong, not refused.
    fn in_world(&mut self, v: &[f64], span: Span, what: &str) -> bool {
        use crate::scene::asc::MAX_COORDINATE_M;
        let ok = v.iter().all(|x| x.abs() <= MAX_COORDINATE_M);
        if !ok {
            self.err(
                Diagnostic::error(
                    "shoal::range::value",
                    format!("{what} lies beyond {MAX_COORDINATE_M:e} m from the origin, where positions lose the precision rays need"),
                    span,
                    "too far out",
                )
                .with_help("put the scene's origin near what it shows (a local east/north frame, in metres)"),
            );
        }
        ok
    }
}

/// The points `start, start + step, …` up to `end` (inclusive, with a
/// tolerance for rounding), or None when there would be more than `max`.
fn range_points(start: f64, end: f64, step: f64, max: usize) -> Option<Vec<f64>> {
    let n = ((end - start) / step + 1e-9).floor() as usize + 1;
    (n <= max).then(|| (0..n).map(|i| start + i as f64 * step).collect())
}

fn b_span(b: Option<&Block>) -> Span {
    b.map_or(Span::default(), |b| b.keyword_span)
}

fn src_span(b: &Block) -> Span {
    b.name.as_ref().map_or(b.keyword_span, |n| n.span)
}

/// Prints a value back as Shoal text (canonical units), for reports.
/// `x` to 12 significant digits, so a value converted back into the unit it
/// was written in reads as written (2, not 1.9999999999999998).
fn significant(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let p = 10f64.powi(11 - x.abs().log10().floor() as i32);
    let r = (x * p).round() / p;
    if r.is_finite() {
        format!("{r}")
    } else {
        format!("{x}")
    }
}

pub fn display_value(v: &Value) -> String {
    fn num(x: f64, d: Dim) -> String {
        // Wavelengths in nm and angles in degrees read as a scientist wrote them.
        if d == Dim::LENGTH && x.abs() > 0.0 && x.abs() < 1e-5 {
            return format!("{} nm", (x * 1e9 * 1e9).round() / 1e9);
        }
        if d == Dim::ANGLE {
            return format!("{} deg", (x * DEG * 1e9).round() / 1e9);
        }
        if d.is_none() {
            format!("{x}")
        } else {
            format!("{x} {}", dim_unit(d))
        }
    }
    match v {
        Value::Num(x, d) => num(*x, *d),
        Value::Field(f) => format!("<formula in {}>", dim_unit(f.dim)),
        Value::Text(t) => format!("{t:?}"),
        Value::Date(d) => d.to_string(),
        Value::Vector(xs, d) => format!(
            "({})",
            xs.iter()
                .map(|x| num(*x, *d))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        Value::List(xs) => format!(
            "[{}]",
            xs.iter()
                .map(|(x, _)| display_value(x))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        Value::Range {
            start,
            end,
            step,
            dim,
        } => {
            let mut s = format!("{} .. {}", num(*start, *dim), num(*end, *dim));
            if let Some(st) = step {
                s.push_str(&format!(" step {}", num(*st, *dim)));
            }
            s
        }
        Value::Pair(a, b) => format!("{} x {}", display_value(a), display_value(b)),
        Value::Phase(p) => match p {
            ir::Phase::HenyeyGreenstein { g } => format!("hg({g})"),
            ir::Phase::TwoTermHg { alpha, g1, g2 } => format!("two_term_hg({alpha}, {g1}, {g2})"),
            ir::Phase::FournierForand { bb_ratio } => {
                format!("fournier_forand(bb_ratio = {bb_ratio})")
            }
            ir::Phase::Isotropic => "isotropic".into(),
            ir::Phase::Rayleigh => "rayleigh".into(),
            ir::Phase::Water => "water_phase".into(),
            ir::Phase::Tabulated { name, .. } => format!("tabulated_phase({name})"),
        },
        Value::Keyword(k) => k.to_string(),
        other => other.type_name(),
    }
}

/// A canonical unit string for a dimension, in the language's own syntax.
fn dim_unit(d: Dim) -> String {
    let names = ["m", "kg", "s", "K", "rad"];
    let mut num = Vec::new();
    let mut den = String::new();
    for (i, &e) in d.0.iter().enumerate() {
        match e.cmp(&0) {
            std::cmp::Ordering::Greater => num.push(if e == 1 {
                names[i].to_string()
            } else {
                format!("{}^{e}", names[i])
            }),
            std::cmp::Ordering::Less => den.push_str(&if e == -1 {
                format!("/{}", names[i])
            } else {
                format!("/{}^{}", names[i], -e)
            }),
            _ => {}
        }
    }
    format!("{}{den}", num.join("·"))
}
