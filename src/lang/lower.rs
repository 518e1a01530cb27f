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
use std::collections::{BTreeMap, BTreeSet};

mod lamp;

pub(super) const NM: f64 = 1e-9;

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
const PROFILE_MIN_SLAB_M: f64 = 0.01;
/// An unbounded column's profile is cut down to this depth, then continues
/// with the values there, m.
const PROFILE_UNBOUNDED_TO_M: f64 = 200.0;
/// Nodes (on [0, 1]) and weights of 3-point Gauss–Legendre quadrature.
const GAUSS_LEGENDRE_3: [(f64, f64); 3] = [
    (0.5 - 0.387_298_334_620_741_7, 5.0 / 18.0),
    (0.5, 8.0 / 18.0),
    (0.5 + 0.387_298_334_620_741_7, 5.0 / 18.0),
];

/// (name, a, b, phase) of the base water or one constituent.
type Parts = (String, Option<RecField>, Option<RecField>, Option<RecField>);
/// The most depths one radiometer may ask for. Pass 1 adds each
/// collision's expected crossings and nadir radiance to every plane above
/// it, so its cost grows with the planes: 1000 depths over 10 m of water
/// take about a minute on 2 cores.
pub const MAX_RADIOMETER_DEPTHS: usize = 2000;

/// The range of a mesh's `scale`: micrometres to megametres per file unit.
/// Beyond it triangle areas overflow (1e300 made every face "degenerate").
pub const MESH_SCALE: (f64, f64) = (1e-6, 1e6);

/// One band's response curve.
enum Curve {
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
const RESPONSE_MIN_SHARE: f64 = 0.5;
const RESPONSE_WARN_SHARE: f64 = 0.95;

/// ∫ from `lo` to `hi` (nm) of a unit-peak Gaussian of centre `mu` and full
/// width at half maximum `fwhm` (nm), by the error function.
fn gaussian_integral(mu: f64, fwhm: f64, lo: f64, hi: f64) -> f64 {
    use crate::optics::special::erf;
    let sigma = fwhm / (2.0 * (2.0 * std::f64::consts::LN_2).sqrt());
    let s = sigma * std::f64::consts::SQRT_2;
    0.5 * sigma * (2.0 * std::f64::consts::PI).sqrt() * (erf((hi - mu) / s) - erf((lo - mu) / s))
}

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

/// A profile cut's worst error bound (optical depths) and whether the cap
/// on sub-slabs was hit.
type CutQuality = (f64, bool);
/// A scatterer at one depth: (name, b per band, its `phase` field, its `b` field).
type Scat = (String, Vec<f64>, Option<RecField>, RecField);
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
    if let Some(m) = first(BlockKind::Moon) {
        cx.ev.diags.push(
            Diagnostic::warning("shoal::moon::unsupported", "the `moon` block is not rendered yet: it is ignored", m.keyword_span, "ignored")
                .with_help("moon position and phase exist in the optics library (optics::moon); lunar irradiance needs data Shoal does not ship yet"),
        );
    }
    if sun.is_none() && sky.is_none() && lamps.is_empty() && !cx.ev.diags.has_errors() {
        let span = blocks.first().map_or(Span::default(), |b| b.keyword_span);
        cx.ev.diags.push(
            Diagnostic::warning(
                "shoal::scene::no_light",
                "the scene has no `sun`, `sky` or `lamp`: everything will be dark",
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
        sun,
        sky,
        surface: surface?,
        medium: medium?.0,
        bottom,
        objects,
        lamps,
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
    used: BTreeSet<&'static str>,
}

impl Fields {
    fn new(rec: Record, what: impl Into<String>) -> Fields {
        Fields {
            rec,
            what: what.into(),
            used: BTreeSet::new(),
        }
    }
    fn get(&mut self, name: &'static str) -> Option<RecField> {
        self.used.insert(name);
        self.rec.fields.get(name).cloned()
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

    /// Reports fields the schema did not read.
    fn finish(&mut self, f: Fields, schema: &[&str]) {
        for (name, field) in &f.rec.fields {
            if !f.used.contains(name.as_str()) {
                let mut d = Diagnostic::error(
                    "shoal::field::unknown",
                    format!("{} has no field `{name}`", f.what),
                    field.name_span,
                    "unknown field",
                );
                d = match suggest(name, schema.iter().copied()) {
                    Some(s) => d.with_help(format!("did you mean `{s}`?")),
                    None => d.with_help(format!("{} takes: {}", f.what, schema.join(", "))),
                };
                self.err(d);
            }
        }
    }

    fn missing(&mut self, f: &Fields, name: &str, hint: &str) {
        let span = f.rec.kind.as_ref().map_or(f.rec.span, |k| k.span);
        let mut d = Diagnostic::error(
            "shoal::field::missing",
            format!("{} needs `{name}`", f.what),
            span,
            format!("`{name}` is missing"),
        );
        if !hint.is_empty() {
            d = d.with_help(hint.to_string());
        }
        self.err(d);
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

    fn required_quantity(
        &mut self,
        f: &mut Fields,
        name: &'static str,
        dim: Dim,
        meaning: &str,
        hint: &str,
    ) -> Option<(f64, Span)> {
        if !f.rec.fields.contains_key(name) {
            f.used.insert(name);
            self.missing(f, name, hint);
            return None;
        }
        self.quantity(f, name, dim, meaning)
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

    fn bands(&mut self, b: &Block) -> Option<ir::Bands> {
        let e = b.value.as_ref()?;
        let v = match self.ev.eval(e, &self.env.clone()) {
            Ok(v) => v,
            Err(f) => {
                self.fail(f);
                return None;
            }
        };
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
    fn solar_f0(&mut self, bands: &ir::Bands, span: Span) -> Vec<Option<f64>> {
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
    fn band_options(&mut self, b: &Block) -> Option<(Option<f64>, ir::BandSampling)> {
        if b.body.is_none() {
            return Some((None, ir::BandSampling::Mean));
        }
        let rec = self.body_record(b)?;
        let mut f = Fields::new(rec, "`bands`");
        let width = self.quantity(&mut f, "width", Dim::LENGTH, "(every band's width)");
        if let Some((w, span)) = width
            && !(w > 0.0 && w / NM <= 1000.0)
        {
            self.err(Diagnostic::error(
                "shoal::range::value",
                "a band's width must be in (0, 1000] nm",
                span,
                "out of range",
            ));
            return None;
        }
        let sampling = match self.keyword(&mut f, "sampling", "sampling") {
            Some(("centre", _)) => ir::BandSampling::Centre,
            _ => ir::BandSampling::Mean,
        };
        self.finish(f, &["width", "sampling"]);
        Some((width.map(|w| w.0), sampling))
    }

    fn sun(&mut self, b: &Block, bands: &ir::Bands) -> Option<ir::Sun> {
        let rec = self.body_record(b)?;
        let mut f = Fields::new(rec, "`sun`");
        let schema = ["position", "zenith", "azimuth", "irradiance", "half_angle"];
        let (zenith, azimuth, disk, origin) = if let Some(pos) = f.get("position") {
            for clash in ["zenith", "azimuth"] {
                if let Some(c) = f.rec.fields.get(clash) {
                    self.err(
                        Diagnostic::error(
                            "shoal::field::conflict",
                            format!("`sun` has both `position` and `{clash}`"),
                            c.name_span,
                            "conflicts",
                        )
                        .with_label(pos.name_span, "position given here"),
                    );
                }
            }
            f.used.insert("zenith");
            f.used.insert("azimuth");
            match &pos.value {
                Value::Record(r) if r.kind_name() == "ephemeris" => {
                    self.ephemeris(r, pos.value_span)?
                }
                _ => {
                    self.type_err(&pos, "position", "an `ephemeris(..)`");
                    return None;
                }
            }
        } else {
            let z = self.required_quantity(
                &mut f,
                "zenith",
                Dim::ANGLE,
                "(the sun's zenith angle)",
                "give `zenith = 30 deg` or `position = ephemeris(..)`",
            );
            let a = self
                .quantity(&mut f, "azimuth", Dim::ANGLE, "(the sun's azimuth)")
                .map_or(0.0, |x| x.0);
            let (z, zs) = z?;
            if !(0.0..=180.0).contains(&(z * DEG)) {
                self.err(Diagnostic::error(
                    "shoal::range::value",
                    "the zenith angle must be in [0°, 180°]",
                    zs,
                    "out of range",
                ));
                return None;
            }
            (
                z * DEG,
                a * DEG,
                crate::optics::sun::MEAN_ANGULAR_RADIUS_DEG,
                "zenith angle".to_string(),
            )
        };
        let irr_field = f.rec.fields.get("irradiance").cloned();
        let irradiance = match irr_field {
            Some(_) => self.spectrum(&mut f, "irradiance", Dim::spectral_irradiance(), 1e9, bands),
            None => {
                f.used.insert("irradiance");
                self.missing(
                    &f,
                    "irradiance",
                    "e.g. `irradiance = std.solar.extraterrestrial`",
                );
                None
            }
        };
        let half = self
            .quantity(
                &mut f,
                "half_angle",
                Dim::ANGLE,
                "(the disk's angular radius)",
            )
            .and_then(|(x, s)| {
                let deg = x * DEG;
                // The sun's disk is ~0.27°; 10° is far past any halo model.
                if (0.0..=10.0).contains(&deg) {
                    Some(deg)
                } else {
                    self.err(
                        Diagnostic::error(
                            "shoal::range::value",
                            format!("the sun's half angle must be in [0°, 10°], found {deg}°"),
                            s,
                            "out of range",
                        )
                        .with_help("the solar disk's angular radius is about 0.27°"),
                    );
                    None
                }
            });
        let span = b.keyword_span;
        self.finish(f, &schema);
        let irradiance = irradiance?;
        if let Some(i) = irradiance.iter().position(|x| *x < 0.0) {
            self.err(Diagnostic::error(
                "shoal::range::value",
                format!(
                    "the sun's irradiance is negative at {} nm",
                    bands.center_nm[i]
                ),
                span,
                "negative",
            ));
        }
        if zenith >= 90.0 {
            self.ev.diags.push(
                Diagnostic::warning(
                    "shoal::sun::below_horizon",
                    format!("the sun is below the horizon (zenith {zenith:.2}°): no sun photons"),
                    span,
                    "this sun",
                )
                .with_help("the sky (if any) still lights the scene"),
            );
        }
        Some(ir::Sun {
            zenith_deg: zenith,
            azimuth_deg: azimuth.rem_euclid(360.0),
            half_angle_deg: half.unwrap_or(disk),
            irradiance,
            origin,
            src: self.src(span),
        })
    }

    fn ephemeris(&mut self, r: &Record, span: Span) -> Option<(f64, f64, f64, String)> {
        let get = |n: &str| r.fields.get(n).map(|f| f.value.clone());
        let Some(Value::Date(t)) = get("time") else {
            return None;
        };
        let Some(Value::Num(lat, _)) = get("lat") else {
            return None;
        };
        let Some(Value::Num(lon, _)) = get("lon") else {
            return None;
        };
        let elev = match get("elevation") {
            Some(Value::Num(e, d)) if d == Dim::LENGTH => e,
            Some(_) => {
                self.err(Diagnostic::error(
                    "shoal::unit::mismatch",
                    "`elevation` must be a length",
                    span,
                    "not a length",
                ));
                return None;
            }
            None => 0.0,
        };
        let utc = t.to_utc();
        let obs = crate::optics::sun::Observer {
            latitude_deg: lat * DEG,
            longitude_deg: lon * DEG,
            elevation_m: elev,
            atmosphere: None,
        };
        match crate::optics::sun::sun_position(&utc, &obs, None) {
            Ok(p) => Some((
                p.zenith_deg,
                p.azimuth_deg,
                p.angular_radius_deg,
                format!(
                    "ephemeris (NREL SPA) {t} lat {:.4}° lon {:.4}°, {:.5} au",
                    lat * DEG,
                    lon * DEG,
                    p.distance_au
                ),
            )),
            Err(e) => {
                self.err(Diagnostic::error(
                    "shoal::sun::ephemeris",
                    format!("cannot compute the sun position: {e}"),
                    span,
                    "here",
                ));
                None
            }
        }
    }

    fn sky(&mut self, b: &Block, bands: &ir::Bands) -> Option<ir::Sky> {
        let rec = self.body_record(b)?;
        let mut f = Fields::new(rec, "`sky`");
        let schema = ["radiance", "quads"];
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
            self.finish(f, &schema);
            return None;
        };
        self.finish(f, &schema);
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
    fn sky_distribution_ok(&mut self, zenith_deg: &[f64], relative: &[f64], span: Span) -> bool {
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

    fn surface(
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
        let mut f = Fields::new(rec, "`surface`");
        let schema = ["waves", "extent", "grid", "seed", "wind"];
        let wind = self.quantity(
            &mut f,
            "wind",
            Dim::SPEED,
            "(wind speed for the Cox–Munk sub-grid slopes)",
        );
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
        self.finish(f, &schema);
        let subgrid = match wind {
            Some((w, s)) => {
                if !(0.0..=60.0).contains(&w) {
                    self.err(Diagnostic::error(
                        "shoal::range::value",
                        "wind speed must be in [0, 60] m/s",
                        s,
                        "out of range",
                    ));
                    return None;
                }
                w
            }
            None => spec_wind,
        };
        Some(ir::Surface {
            n_water: n,
            heightfield,
            subgrid_wind_mps: subgrid,
            src: self.src(span),
        })
    }

    fn bottom(&mut self, b: &Block, bands: &ir::Bands) -> Option<ir::Bottom> {
        let rec = self.body_record(b)?;
        let mut f = Fields::new(rec, "`bottom`");
        let schema = ["depth", "reflectance"];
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
            None => self.required_quantity(
                &mut f,
                "depth",
                Dim::LENGTH,
                "(depth of the sea floor)",
                "e.g. `depth = 10 m` or `depth = bathymetry(\"floor.asc\")`",
            ),
        };
        let rfield = f.rec.fields.get("reflectance").cloned();
        let refl = match &rfield {
            Some(_) => self.spectrum(&mut f, "reflectance", Dim::NONE, 1.0, bands),
            None => {
                f.used.insert("reflectance");
                self.missing(
                    &f,
                    "reflectance",
                    "e.g. `reflectance = 0.2` or `std.bottoms.sand`",
                );
                None
            }
        };
        self.finish(f, &schema);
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
    fn bathymetry(&mut self, r: &crate::lang::value::Record) -> Option<ir::Bathymetry> {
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

    fn object(&mut self, b: &Block, bands: &ir::Bands) -> Option<ir::Object> {
        let name = b.name.as_ref()?.name.clone();
        let e = b.value.as_ref()?;
        let v = match self.ev.eval(e, &self.env.clone()) {
            Ok(v) => v,
            Err(f) => {
                self.fail(f);
                return None;
            }
        };
        let Value::Record(r) = &v else {
            self.err(Diagnostic::error(
                "shoal::type::mismatch",
                format!("an object is a `mesh(..)`, found {}", v.type_name()),
                e.span,
                "not a mesh",
            ));
            return None;
        };
        if r.kind_name() != "mesh" {
            self.err(Diagnostic::error(
                "shoal::type::mismatch",
                format!("an object is a `mesh(..)`, found {}", v.type_name()),
                e.span,
                "not a mesh",
            ));
            return None;
        }
        let Some(Value::Text(path)) = r.fields.get("path").map(|f| f.value.clone()) else {
            return None;
        };
        let material = match r.fields.get("material") {
            Some(m) => match &m.value {
                Value::Record(mr) if mr.kind_name() == "lambertian" => {
                    let rf = mr.fields.get("reflectance")?;
                    let refl = self.spectrum_of(
                        &rf.value,
                        rf.value_span,
                        "reflectance",
                        Dim::NONE,
                        1.0,
                        bands,
                    )?;
                    if !self.in_unit_interval(&refl, bands, "reflectance", rf.value_span) {
                        return None;
                    }
                    ir::Material::Lambertian { reflectance: refl }
                }
                _ => {
                    self.type_err(m, "material", "a material such as `lambertian(0.2)`");
                    return None;
                }
            },
            None => ir::Material::Lambertian {
                reflectance: vec![0.2; bands.len()],
            },
        };
        let path_span = r.fields.get("path").map_or(e.span, |f| f.value_span);
        let placement = self.placement(r)?;
        let dir = self.ev.modules[0].dir.clone().unwrap_or_default();
        let full = dir.join(&path);
        let (mesh_sha256, bytes) = self.check_mesh(&path, &full, path_span, &placement)?;
        Some(ir::Object {
            name,
            mesh: full.to_string_lossy().into_owned(),
            mesh_sha256,
            bytes,
            placement,
            material,
            src: self.src(b.span),
        })
    }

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

    /// Whether a wave grid can be synthesised: at least 2 points per axis,
    /// at most `MAX_GRID_POINTS` in all (checked here, not at render).
    fn wave_grid_in_range(&mut self, g: [u32; 2], span: Span) -> bool {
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

    /// The optional `position`, `scale` and `rotate` of a `mesh(..)`.
    fn placement(&mut self, r: &Record) -> Option<ir::Placement> {
        let mut f = Fields::new(r.clone(), "a mesh");
        let schema = ["path", "material", "position", "scale", "rotate"];
        f.get("path");
        f.get("material");
        let has = |n: &str| r.fields.contains_key(n);
        let position = if has("position") {
            self.vector(&mut f, "position", 3, Dim::LENGTH)
        } else {
            Some(vec![0.0; 3])
        };
        let scale = if has("scale") {
            self.quantity(&mut f, "scale", Dim::NONE, "(a scale factor)")
                .map(|(v, s)| (v, Some(s)))
        } else {
            Some((1.0, None))
        };
        let rotate = if has("rotate") {
            self.quantity(&mut f, "rotate", Dim::ANGLE, "(a turn about the vertical)")
        } else {
            Some((0.0, r.span))
        };
        self.finish(f, &schema);
        let (position, (scale, scale_span), (rotate, rotate_span)) = (position?, scale?, rotate?);
        if !(MESH_SCALE.0..=MESH_SCALE.1).contains(&scale) {
            self.err(
                Diagnostic::error(
                    "shoal::range::value",
                    format!(
                        "a mesh's `scale` must lie in {:e} .. {:e}, found {scale}",
                        MESH_SCALE.0, MESH_SCALE.1
                    ),
                    scale_span.unwrap_or(r.span),
                    "out of range",
                )
                .with_help(
                    "`scale` is a dimensionless factor on the file's metres, e.g. `scale = 0.5`",
                ),
            );
            return None;
        }
        if !rotate.is_finite() || position.iter().any(|x| !x.is_finite()) {
            self.err(Diagnostic::error(
                "shoal::range::value",
                "a mesh's `position` and `rotate` must be finite",
                rotate_span,
                "not finite",
            ));
            return None;
        }
        Some(ir::Placement {
            position_m: [position[0], position[1], position[2]],
            scale,
            rotate_z_deg: rotate * DEG,
        })
    }

    /// Loads the mesh file once (no BVH) so that every mistake in it is a
    /// diagnostic on the path now rather than a failure at render time;
    /// returns the hash of the bytes read (the file and its buffers).
    fn check_mesh(
        &mut self,
        path: &str,
        full: &std::path::Path,
        span: Span,
        placement: &ir::Placement,
    ) -> Option<(String, ir::MeshBytes)> {
        use crate::assets::gltf::{MeshError, recording, scan};
        let ev = &*self.ev;
        let (scanned, files) = recording(&|p| ev.read_bytes(p), |read| {
            scan(full, &placement.into(), read)
        });
        let err = match scanned {
            Ok(summary) => {
                // Vertices or a position far out (1e300 m) would reach the
                // renderer as infinities in the BVH: refused here, as a
                // sensor that far out is.
                let (lo, hi) = summary.bounds;
                let corners = [lo.x, lo.y, lo.z, hi.x, hi.y, hi.z];
                let what = format!("mesh `{path}` as placed");
                if summary.triangles > 0 && !self.in_world(&corners, span, &what) {
                    return None;
                }
                let bytes = ir::MeshBytes(std::sync::Arc::new(files));
                return Some((bytes.sha256(), bytes));
            }
            Err(e) => e,
        };
        let shown = full.display();
        let d = match err {
            MeshError::Read { error, .. } => {
                let mut d = Diagnostic::error(
                    "shoal::mesh::read",
                    format!("cannot read mesh `{path}`: {error}"),
                    span,
                    "this file",
                );
                let dir = full.parent().unwrap_or(std::path::Path::new(""));
                let name = full.file_name().map(|n| n.to_string_lossy().into_owned());
                let names: Vec<String> = self
                    .ev
                    .list_dir(dir)
                    .into_iter()
                    .filter(|n| {
                        let l = n.to_lowercase();
                        l.ends_with(".glb") || l.ends_with(".gltf")
                    })
                    .collect();
                let close = name
                    .as_deref()
                    .and_then(|n| suggest(n, names.iter().map(String::as_str)));
                d = match close {
                    Some(c) => {
                        let fixed = match path.rfind(['/', '\\']) {
                            Some(i) => format!("{}{c}", &path[..=i]),
                            None => c.to_string(),
                        };
                        d.with_help(format!("did you mean `{fixed}`? (looked for {shown})"))
                    }
                    None => d.with_help(format!(
                        "paths are relative to the scene file (looked for {shown})"
                    )),
                };
                d
            }
            MeshError::Buffer { uri, path: bp, error } => Diagnostic::error(
                "shoal::mesh::read",
                format!("mesh `{path}` needs the buffer `{uri}`, which cannot be read: {error}"),
                span,
                "this file",
            )
            .with_help(format!(
                "a .gltf's buffers are read from beside it (looked for {}); or export a single .glb",
                bp.display()
            )),
            MeshError::Format(m) => Diagnostic::error(
                "shoal::mesh::format",
                format!("`{path}` is not a readable glTF 2.0 file: {m}"),
                span,
                "not glTF",
            )
            .with_help("Shoal reads glTF 2.0: a .glb, or a .gltf with its .bin buffers (e.g. Blender's File › Export › glTF 2.0)"),
            MeshError::Unsupported(m) => Diagnostic::error(
                "shoal::mesh::unsupported",
                format!("`{path}`: {m}"),
                span,
                "not supported",
            ),
            MeshError::NoTriangles(m) => Diagnostic::error(
                "shoal::mesh::empty",
                format!("`{path}` has no triangles: {m}"),
                span,
                "no surface",
            )
            .with_help("an object needs faces (triangles); points and lines are skipped"),
            MeshError::NonFinite(m) => Diagnostic::error(
                "shoal::mesh::non_finite",
                format!("`{path}` has a vertex that is not a finite number: {m}"),
                span,
                "NaN or infinite vertex",
            )
            .with_help("re-export the model; check for NaN positions or a zero/huge node scale"),
            MeshError::Placement(m) => {
                Diagnostic::error("shoal::range::value", m, span, "bad placement")
            }
        };
        self.err(d);
        None
    }

    fn sensor(
        &mut self,
        b: &Block,
        bottom: Option<&ir::Bottom>,
        bands: &ir::Bands,
    ) -> Option<ir::Sensor> {
        let name = b.name.as_ref()?.name.clone();
        let e = b.value.as_ref()?;
        let v = match self.ev.eval(e, &self.env.clone()) {
            Ok(v) => v,
            Err(f) => {
                self.fail(f);
                return None;
            }
        };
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
            let mut f = Fields::new(rec, "a camera");
            let schema = [
                "position",
                "look_at",
                "up",
                "fov",
                "resolution",
                "response",
                "detector",
            ];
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
            for (n, hint) in [
                ("position", "e.g. `position = (0 m, 0 m, 1500 m)`"),
                ("look_at", "e.g. `look_at = (0 m, 0 m, 0 m)`"),
                ("fov", "e.g. `fov = 30 deg`"),
                ("resolution", "e.g. `resolution = 256 x 256`"),
            ] {
                if !f.rec.fields.contains_key(n) {
                    self.missing(&f, n, hint);
                }
            }
            let fov = self.quantity(&mut f, "fov", Dim::ANGLE, "(horizontal field of view)");
            let res = f
                .get("resolution")
                .and_then(|r| self.pair_counts(&r, "resolution"));
            self.finish(f, &schema);
            let (pos, look, up) = (pos?, look?, up?);
            let (fov, fs) = fov?;
            if !(fov * DEG > 0.0 && fov * DEG < 179.0) {
                self.err(Diagnostic::error(
                    "shoal::range::value",
                    "the field of view must be in (0°, 179°)",
                    fs,
                    "out of range",
                ));
                return None;
            }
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
        let mut f = Fields::new(rec, "a radiometer");
        let schema = ["at", "depths", "measure", "footprint", "view", "response"];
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
                self.missing(&f, "depths", "e.g. `depths = 0 m .. 10 m step 1 m`");
                None
            }
        };
        let measure = match f.get("measure") {
            Some(m) => self.measure_list(&m),
            None => Some(ir::Quantity::ALL.to_vec()),
        };
        let footprint = match f.rec.fields.contains_key("footprint") {
            true => match self.quantity(
                &mut f,
                "footprint",
                Dim::LENGTH,
                "(side of the square the radiometer averages over)",
            ) {
                Some((w, _)) if w > 0.0 && w.is_finite() => Some(w),
                Some((w, span)) => {
                    self.err(Diagnostic::error(
                        "shoal::range::value",
                        format!("a footprint must be a positive length, found {w} m"),
                        span,
                        "not positive",
                    ));
                    return None;
                }
                None => return None,
            },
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
        self.finish(f, &schema);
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

    /// A sensor's optional `response`: `gaussian { centres = [..], fwhm = [..] }`
    /// (one FWHM or one per band) or a list of response curves (spectra:
    /// table columns, formulas of λ), each normalised over the simulation
    /// bands. Some(None) when absent; None after a diagnostic.
    fn response(&mut self, f: &mut Fields, bands: &ir::Bands) -> Option<Option<ir::Response>> {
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
    fn detector(&mut self, f: &mut Fields, bands: &ir::Bands) -> Option<Option<ir::Detector>> {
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
        let mut d = Fields::new(r.clone(), "a detector");
        for (n, hint) in [
            (
                "aperture",
                "the entrance pupil's diameter, e.g. `aperture = 5 cm`",
            ),
            ("exposure", "the integration time, e.g. `exposure = 10 ms`"),
            ("qe", "the quantum efficiency, e.g. `qe = 0.6`"),
            ("read_noise", "electrons rms, e.g. `read_noise = 10`"),
        ] {
            if !d.rec.fields.contains_key(n) {
                self.missing(&d, n, hint);
            }
        }
        let aperture = self.quantity(
            &mut d,
            "aperture",
            Dim::LENGTH,
            "(the entrance pupil's diameter)",
        );
        let exposure = self.quantity(&mut d, "exposure", Dim::TIME, "(the integration time)");
        let read = self.quantity(&mut d, "read_noise", Dim::NONE, "(electrons rms)");
        let qe = d.get("qe").and_then(|q| {
            self.spectrum_of(&q.value, q.value_span, "qe", Dim::NONE, 1.0, bands)
                .map(|v| (v, q.value_span))
        });
        self.finish(d, &["aperture", "exposure", "qe", "read_noise"]);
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
    fn gaussian_curves(
        &mut self,
        r: &Record,
        span: Span,
        help: &str,
    ) -> Option<Vec<(String, Curve)>> {
        let mut g = Fields::new(r.clone(), "a gaussian response");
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
        self.finish(g, &["centres", "fwhm", "names", "approximates"]);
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

    /// A list of texts (`["B1", "B2"]`, or one text).
    fn text_list(&mut self, v: &RecField, what: &str) -> Option<Vec<String>> {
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
    fn length_list(&mut self, v: &RecField, what: &str) -> Option<Vec<f64>> {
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

    fn too_many_depths(&mut self, span: Span) {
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

    fn depth_list(&mut self, d: &RecField) -> Option<Vec<f64>> {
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

    fn measure_list(&mut self, m: &RecField) -> Option<Vec<ir::Quantity>> {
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

    fn render(&mut self, b: Option<&Block>) -> Option<ir::RenderSettings> {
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
        let mut f = Fields::new(rec, "`render`");
        let schema = [
            "photons",
            "quality",
            "seed",
            "integrator",
            "area",
            "camera_truncation",
        ];
        let mut ok = true;
        if let Some((t, span)) = self.quantity(
            &mut f,
            "camera_truncation",
            Dim::ANGLE,
            "(the cameras' forward-peak cone)",
        ) {
            let deg = t * DEG;
            if (0.0..=90.0).contains(&deg) {
                out.camera_truncation_deg = Some(deg);
            } else {
                self.err(
                    Diagnostic::error(
                        "shoal::range::value",
                        format!("`camera_truncation` must be in [0°, 90°], found {}°", significant(deg)),
                        span,
                        "out of range",
                    )
                    .with_help("60 deg is the default; 20 deg keeps rays near their pixel's direction (fewer bright specks, more grain)"),
                );
                ok = false;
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
        self.finish(f, &schema);
        ok.then_some(out)
    }

    /// The `sweep { param = [v1, v2, …] }` block: each field names a param of
    /// the main file and lists its values; each value must have the param's
    /// type. The values are kept as source text, compiled as overrides per run.
    fn sweep(&mut self, b: Option<&Block>, main: usize) -> Vec<ir::SweepAxis> {
        let Some(body) = b.and_then(|b| b.body.as_ref()) else {
            return Vec::new();
        };
        let params = self.ev.param_names(main);
        let env = self.env.clone();
        let mut axes: Vec<ir::SweepAxis> = Vec::new();
        let mut seen: BTreeMap<String, Span> = BTreeMap::new();
        for st in &body.stmts {
            let Stmt::Field {
                path, vars, value, ..
            } = st
            else {
                self.err(Diagnostic::error(
                    "shoal::sweep::syntax",
                    "a `sweep` block holds only `param = [values]` lines",
                    st.span(),
                    "not a param = [values] line",
                ));
                continue;
            };
            let name = &path[0];
            if path.len() > 1 || !vars.is_empty() {
                self.err(Diagnostic::error(
                    "shoal::sweep::syntax",
                    "a `sweep` block holds only `param = [values]` lines",
                    st.span(),
                    "not a param = [values] line",
                ));
                continue;
            }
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

    fn params(&mut self, main: usize) -> BTreeMap<String, String> {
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

    // ------------------------------------------------------------ medium

    fn medium(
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
                } if path.len() == 1 && matches!(path[0].name.as_str(), "base" | "n") => {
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
                    let mut d = Diagnostic::error(
                        "shoal::field::unknown",
                        format!("`medium` has no field `{}`", path[0].name),
                        path[0].span,
                        "unknown field",
                    );
                    d = match suggest(&path[0].name, ["base", "n"]) {
                        Some(s) => d.with_help(format!("did you mean `{s}`?")),
                        None => d.with_help("a medium holds `base = ..`, `n = ..`, `constituent NAME = ..` and `layer A .. B { .. }`"),
                    };
                    self.err(d);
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
            self.err(
                Diagnostic::error(
                    "shoal::field::missing",
                    "`medium` needs `base`",
                    span,
                    "`base` is missing",
                )
                .with_help("e.g. `base = water.sea` after `import std.water`"),
            );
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
                self.err(Diagnostic::error(
                    "shoal::field::missing",
                    "the base water has no refractive index `n`",
                    base_span,
                    "no `n`",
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
    fn layer_constituents(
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
            } else if matches!(field.name.as_str(), "a" | "b" | "phase") {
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
                let mut cands: Vec<String> = vec!["a".into(), "b".into(), "phase".into()];
                if let Some(o) = &rec.origin {
                    cands.extend(o.args.keys().cloned());
                }
                let mut d = Diagnostic::error(
                    "shoal::field::unknown",
                    format!(
                        "constituent `{}` has no field or argument `{}`",
                        path[0].name, field.name
                    ),
                    field.span,
                    "unknown",
                );
                if let Some(s) = suggest(&field.name, cands.iter().map(String::as_str)) {
                    d = d.with_help(format!("did you mean `{s}`?"));
                }
                self.err(d);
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
    fn slabs(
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
                if !matches!(k.as_str(), "a" | "b" | "phase") {
                    let f = &r.fields[k];
                    let mut d = Diagnostic::error(
                        "shoal::field::unknown",
                        format!("a constituent has no field `{k}`"),
                        f.name_span,
                        "unknown field",
                    );
                    if let Some(s) = suggest(k, ["a", "b", "phase"]) {
                        d = d.with_help(format!("did you mean `{s}`?"));
                    }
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
    fn profile_cuts(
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
    fn piece_error(&mut self, comps: &[Parts], t: f64, b: f64, bands: &ir::Bands) -> Option<f64> {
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
    fn sample_iops(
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
    fn slab(&mut self, top: f64, bot: Option<f64>, a: Vec<f64>, sc: Vec<Scat>) -> Option<ir::Slab> {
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
                    self.err(
                        Diagnostic::error(
                            "shoal::field::missing",
                            format!("constituent `{name}` scatters but has no `phase`"),
                            bf.name_span,
                            "scattering given here",
                        )
                        .with_help("add e.g. `phase = hg(0.9)` or `phase = particles.petzold`"),
                    );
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
    fn iop(&mut self, f: &RecField, name: &str, z: f64, bands: &ir::Bands) -> Option<Vec<f64>> {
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

    fn non_negative(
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

/// The points `start, start + step, …` up to `end` (inclusive, with a
/// tolerance for rounding), or None when there would be more than `max`.
fn range_points(start: f64, end: f64, step: f64, max: usize) -> Option<Vec<f64>> {
    let n = ((end - start) / step + 1e-9).floor() as usize + 1;
    (n <= max).then(|| (0..n).map(|i| start + i as f64 * step).collect())
}

/// A field's value as list items: a list's own, or the one value as a
/// list of one.
fn list_items(v: &RecField) -> Vec<(Value, Span)> {
    match &v.value {
        Value::List(xs) => xs.clone(),
        one => vec![(one.clone(), v.value_span)],
    }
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

/// The shallowest floor over the square of side `side` centred on `at`
/// (17 × 17 points, the corners included), with where it is.
fn shallowest_in_square(g: &ir::Bathymetry, at: [f64; 2], side: f64) -> (f64, f64, f64) {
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
