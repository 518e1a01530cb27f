//! The domain library behind the prelude's functions: elementary maths,
//! phase functions, wave spectra, the sun's ephemeris, sky models, beams,
//! meshes and bathymetry, the refractive index; each checks its arguments'
//! units and the range its model was fitted on ([`DOMAINS`]).

use super::*;

pub(super) fn math1(
    ev: &mut Evaluator,
    b: Bound,
    op: fn(f64) -> f64,
    angle_ok: bool,
    out: Dim,
) -> R<Value> {
    let _ = ev;
    let (v, s) = b.req("x").clone();
    let v = column_field(v);
    let d = v.num_dim().ok_or_else(|| not_numeric(&v, s, b.name))?;
    if !(d.is_none() || (angle_ok && d == Dim::ANGLE)) {
        let want = if angle_ok {
            "an angle or a dimensionless number"
        } else {
            "a dimensionless number"
        };
        return Err(Diagnostic::error(
            "shoal::unit::mismatch",
            format!("`{}` needs {want}, found {d}", b.name),
            s,
            format!("this is {d}"),
        )
        .with_help("divide by a reference value to make it dimensionless")
        .into());
    }
    lift1(&v, out, op).ok_or_else(|| not_numeric(&v, s, b.name))
}

macro_rules! math_fn {
    ($fname:ident, $op:expr, $angle:expr, $out:expr) => {
        pub(super) fn $fname(ev: &mut Evaluator, b: Bound) -> R<Value> {
            math1(ev, b, $op, $angle, $out)
        }
    };
}
math_fn!(f_exp, f64::exp, false, Dim::NONE);
math_fn!(f_ln, f64::ln, false, Dim::NONE);
math_fn!(f_log10, f64::log10, false, Dim::NONE);
math_fn!(f_sin, f64::sin, true, Dim::NONE);
math_fn!(f_cos, f64::cos, true, Dim::NONE);
math_fn!(f_tan, f64::tan, true, Dim::NONE);
math_fn!(f_asin, f64::asin, false, Dim::ANGLE);
math_fn!(f_acos, f64::acos, false, Dim::ANGLE);
math_fn!(f_atan, f64::atan, false, Dim::ANGLE);

pub(super) fn f_sqrt(_: &mut Evaluator, b: Bound) -> R<Value> {
    let (v, s) = b.req("x").clone();
    let v = column_field(v);
    let d = v.num_dim().ok_or_else(|| not_numeric(&v, s, "sqrt"))?;
    if d.0.iter().any(|e| e % 2 != 0) {
        return Err(Diagnostic::error(
            "shoal::unit::sqrt",
            format!("the square root of {d} has no unit"),
            s,
            format!("this is {d}"),
        )
        .into());
    }
    lift1(&v, Dim(d.0.map(|e| e / 2)), f64::sqrt).ok_or_else(|| not_numeric(&v, s, "sqrt"))
}

pub(super) fn f_abs(_: &mut Evaluator, b: Bound) -> R<Value> {
    let (v, s) = b.req("x").clone();
    let v = column_field(v);
    let d = v.num_dim().ok_or_else(|| not_numeric(&v, s, "abs"))?;
    lift1(&v, d, f64::abs).ok_or_else(|| not_numeric(&v, s, "abs"))
}

pub(super) fn minmax(b: Bound, op: fn(f64, f64) -> f64) -> R<Value> {
    let (x, sx) = b.req("a").clone();
    let (y, sy) = b.req("b").clone();
    let (x, y) = (column_field(x), column_field(y));
    let dx = x.num_dim().ok_or_else(|| not_numeric(&x, sx, b.name))?;
    let dy = y.num_dim().ok_or_else(|| not_numeric(&y, sy, b.name))?;
    if dx != dy {
        return Err(crate::lang::eval::mismatch("the arguments", dx, sx, dy, sy).into());
    }
    lift2(&x, &y, dx, op).ok_or_else(|| not_numeric(&x, sx, b.name))
}
pub(super) fn f_min(_: &mut Evaluator, b: Bound) -> R<Value> {
    minmax(b, f64::min)
}
pub(super) fn f_max(_: &mut Evaluator, b: Bound) -> R<Value> {
    minmax(b, f64::max)
}

pub(super) fn range_check(v: f64, lo: f64, hi: f64, incl: bool, what: &str, s: Span) -> R<()> {
    let ok = if incl {
        v >= lo && v <= hi
    } else {
        v > lo && v < hi
    };
    if ok && v.is_finite() {
        Ok(())
    } else {
        let (l, r) = if incl { ('[', ']') } else { ('(', ')') };
        Err(Diagnostic::error(
            "shoal::range::value",
            format!("{what} must be in {l}{lo}, {hi}{r}, found {v}"),
            s,
            "out of range",
        )
        .into())
    }
}

/// The domain of one builtin's numeric parameter, in the units of `unit`
/// (what a scene writes after the number). One table for the compiler's
/// checks, `docs/language.md` and the test that walks every domain
/// (tests/builtin_domains.rs): a value inside compiles *and* renders, one
/// outside is a `shoal::range::value` error, never a render-time failure.
#[derive(Clone, Copy, Debug)]
pub struct Domain {
    pub builtin: &'static str,
    pub param: &'static str,
    /// Words for the diagnostic.
    pub what: &'static str,
    pub lo: f64,
    pub hi: f64,
    /// Whether the ends belong to the domain.
    pub inclusive: bool,
    pub unit: &'static str,
}

pub(super) const fn dom(
    builtin: &'static str,
    param: &'static str,
    what: &'static str,
    (lo, hi): (f64, f64),
    inclusive: bool,
    unit: &'static str,
) -> Domain {
    Domain {
        builtin,
        param,
        what,
        lo,
        hi,
        inclusive,
        unit,
    }
}

use crate::optics::phase::fournier_forand::{BB_MAX, BB_MIN};
use crate::optics::water::{QUAN_FRY_SALINITY_PSU as QF_S, QUAN_FRY_TEMPERATURE_C as QF_T};

/// Every range-checked numeric parameter of the builtins. The renderer's
/// own domains are imported, not restated (Fournier–Forand's slope table,
/// the Quan & Fry fit's data), so that a scene that checks clean renders.
pub const DOMAINS: &[Domain] = &[
    dom("hg", "g", "the HG asymmetry g", (-1.0, 1.0), false, ""),
    dom(
        "two_term_hg",
        "alpha",
        "the weight alpha",
        (0.0, 1.0),
        true,
        "",
    ),
    dom("two_term_hg", "g1", "g1", (-1.0, 1.0), false, ""),
    dom("two_term_hg", "g2", "g2", (-1.0, 1.0), false, ""),
    dom(
        "fournier_forand",
        "bb_ratio",
        "the backscatter ratio bb/b",
        (BB_MIN, BB_MAX),
        true,
        "",
    ),
    dom(
        "ephemeris",
        "lat",
        "latitude (deg)",
        (-90.0, 90.0),
        true,
        "deg",
    ),
    dom(
        "ephemeris",
        "lon",
        "longitude (deg)",
        (-180.0, 180.0),
        true,
        "deg",
    ),
    dom(
        "ephemeris",
        "elevation",
        "elevation above sea level (m; from below the Dead Sea shore to above Everest)",
        (-500.0, 9000.0),
        true,
        "m",
    ),
    dom(
        "jonswap",
        "wind",
        "wind speed (m/s)",
        (0.0, 60.0),
        false,
        "m/s",
    ),
    dom("jonswap", "fetch", "fetch (m)", (0.0, 1e7), false, "m"),
    dom(
        "jonswap",
        "gamma",
        "the peak enhancement gamma",
        (1.0, 10.0),
        true,
        "",
    ),
    dom(
        "pierson_moskowitz",
        "wind",
        "wind speed (m/s)",
        (0.0, 60.0),
        false,
        "m/s",
    ),
    dom(
        "quan_fry_index",
        "temperature",
        "temperature (°C; the range of the data Quan & Fry fitted)",
        (QF_T[0], QF_T[1]),
        true,
        "degC",
    ),
    dom(
        "quan_fry_index",
        "salinity",
        "salinity (psu; the range of the data Quan & Fry fitted)",
        (QF_S[0], QF_S[1]),
        true,
        "psu",
    ),
];

/// Checks `v` (in the domain's units) against the domain of
/// `builtin`'s `param`.
pub(super) fn in_domain(builtin: &str, param: &str, v: f64, s: Span) -> R<()> {
    match DOMAINS
        .iter()
        .find(|d| d.builtin == builtin && d.param == param)
    {
        Some(d) => range_check(v, d.lo, d.hi, d.inclusive, d.what, s),
        // A missing row is a bug in this file, found by the unit test
        // below; the value is then not checked rather than a panic.
        None => Ok(()),
    }
}

pub(super) fn f_hg(_: &mut Evaluator, b: Bound) -> R<Value> {
    let g = b.num("g", Dim::NONE, None)?;
    in_domain("hg", "g", g, b.req("g").1)?;
    Ok(Value::Phase(ir::Phase::HenyeyGreenstein { g }))
}

pub(super) fn f_two_term_hg(_: &mut Evaluator, b: Bound) -> R<Value> {
    let alpha = b.num("alpha", Dim::NONE, None)?;
    let g1 = b.num("g1", Dim::NONE, None)?;
    let g2 = b.num("g2", Dim::NONE, None)?;
    in_domain("two_term_hg", "alpha", alpha, b.req("alpha").1)?;
    in_domain("two_term_hg", "g1", g1, b.req("g1").1)?;
    in_domain("two_term_hg", "g2", g2, b.req("g2").1)?;
    Ok(Value::Phase(ir::Phase::TwoTermHg { alpha, g1, g2 }))
}

pub(super) fn f_ff(_: &mut Evaluator, b: Bound) -> R<Value> {
    let r = b.num("bb_ratio", Dim::NONE, None)?;
    in_domain("fournier_forand", "bb_ratio", r, b.req("bb_ratio").1)?;
    Ok(Value::Phase(ir::Phase::FournierForand { bb_ratio: r }))
}

/// The angle a phase table must reach, degrees: the backward part of a
/// phase function (backscattering, bb) is not extrapolated.
pub const BACKWARD_TABLE_DEG: f64 = 179.0;

/// `tabulated_phase(table.column)`: a phase function from a table of angle.
pub(super) fn f_tabulated(_: &mut Evaluator, b: Bound) -> R<Value> {
    let (v, s) = b.req("table").clone();
    let (t, col) = match &v {
        Value::Column(t, i) => (t.clone(), *i),
        Value::Table(t) if t.columns.len() == 1 => (t.clone(), 0),
        _ => {
            return Err(Diagnostic::error(
                "shoal::type::mismatch",
                format!("expected a table column, found {}", v.type_name()),
                s,
                "not a table",
            )
            .into());
        }
    };
    if t.x_dim != Dim::ANGLE || t.columns[col].1 != Dim::PER_SR {
        return Err(Diagnostic::error(
            "shoal::unit::mismatch",
            format!(
                "a phase table maps an angle to 1/sr; `{}` maps {} to {}",
                t.qualified, t.x_dim, t.columns[col].1
            ),
            s,
            "wrong units",
        )
        .into());
    }
    let deg = 180.0 / std::f64::consts::PI;
    if t.columns[col]
        .2
        .iter()
        .any(|v| !(*v >= 0.0) || !v.is_finite())
    {
        return Err(Diagnostic::error(
            "shoal::range::value",
            "a phase function cannot be negative",
            s,
            "negative values",
        )
        .into());
    }
    let angles_deg: Vec<f64> = t.x.iter().map(|a| a * deg).collect();
    let values = t.columns[col].2.clone();
    // Near 0° a forward peak extrapolates (as ψ^-2, integrably); the back
    // of the function has no such law, so the table must reach it.
    let last = angles_deg.last().copied().unwrap_or(0.0);
    if last < BACKWARD_TABLE_DEG {
        return Err(Diagnostic::error(
            "shoal::range::value",
            format!("the phase table stops at {last}°: between there and 180° the phase function is unknown"),
            s,
            "this table",
        )
        .with_help(format!("give rows up to 180° (at least {BACKWARD_TABLE_DEG}°); Shoal does not extrapolate the backward part"))
        .into());
    }
    // The renderer's own constructor is the domain: angles in [0°, 180°],
    // not all zero, an integrable forward extrapolation. Checked here so a
    // scene that checks clean renders.
    if let Err(why) =
        crate::optics::phase::tabulated::Tabulated::new(&t.qualified, &angles_deg, &values)
    {
        return Err(Diagnostic::error("shoal::range::value", why, s, "this table")
            .with_help("a phase table needs angles within 0°–180°, some non-zero value, and near 0° a value that does not rise faster than ψ^-2")
            .into());
    }
    Ok(Value::Phase(ir::Phase::Tabulated {
        name: t.qualified.clone(),
        angles_deg,
        values,
    }))
}

pub(super) fn record(kind: &str, span: Span, fields: Vec<(&str, Value, Span)>) -> Value {
    let mut r = Record {
        kind: Some(Ident {
            name: kind.into(),
            span,
        }),
        fields: BTreeMap::new(),
        origin: None,
        span,
    };
    for (n, v, s) in fields {
        r.fields.insert(
            n.to_string(),
            RecField {
                value: v,
                name_span: s,
                value_span: s,
            },
        );
    }
    Value::Record(r)
}

pub(super) fn pass_through(kind: &'static str, b: Bound) -> Value {
    let span = b.span;
    let fields = b.args.into_iter().map(|(k, (v, s))| (k, v, s)).collect();
    record(kind, span, fields)
}

pub(super) fn f_ephemeris(_: &mut Evaluator, b: Bound) -> R<Value> {
    if !matches!(b.req("time").0, Value::Date(_)) {
        let (v, s) = b.req("time");
        return Err(Diagnostic::error(
            "shoal::type::mismatch",
            format!("`ephemeris` needs a date-time, found {}", v.type_name()),
            *s,
            "not a date",
        )
        .with_help("write e.g. ephemeris(2006-07-15T14:30Z, lat = 43.27 deg, lon = -77.60 deg)")
        .into());
    }
    let lat = b.num("lat", Dim::ANGLE, None)?;
    let lon = b.num("lon", Dim::ANGLE, None)?;
    let deg = 180.0 / std::f64::consts::PI;
    in_domain("ephemeris", "lat", lat * deg, b.req("lat").1)?;
    in_domain("ephemeris", "lon", lon * deg, b.req("lon").1)?;
    if b.get("elevation").is_some() {
        let e = b.num("elevation", Dim::LENGTH, None)?;
        in_domain("ephemeris", "elevation", e, b.req("elevation").1)?;
    }
    Ok(pass_through("ephemeris", b))
}

pub(super) fn f_jonswap(_: &mut Evaluator, b: Bound) -> R<Value> {
    let w = b.num("wind", Dim::SPEED, None)?;
    in_domain("jonswap", "wind", w, b.req("wind").1)?;
    let f = b.num("fetch", Dim::LENGTH, None)?;
    in_domain("jonswap", "fetch", f, b.req("fetch").1)?;
    if let Some((_, s)) = b.get("gamma") {
        let g = b.num("gamma", Dim::NONE, None)?;
        in_domain("jonswap", "gamma", g, *s)?;
    }
    Ok(pass_through("jonswap", b))
}

pub(super) fn f_pm(_: &mut Evaluator, b: Bound) -> R<Value> {
    let w = b.num("wind", Dim::SPEED, None)?;
    in_domain("pierson_moskowitz", "wind", w, b.req("wind").1)?;
    Ok(pass_through("pierson_moskowitz", b))
}

pub(super) fn f_lambertian(_: &mut Evaluator, b: Bound) -> R<Value> {
    Ok(pass_through("lambertian", b))
}

pub(super) fn f_mesh(_: &mut Evaluator, b: Bound) -> R<Value> {
    if !matches!(b.req("path").0, Value::Text(_)) {
        let (v, s) = b.req("path");
        return Err(Diagnostic::error(
            "shoal::type::mismatch",
            format!("`mesh` needs a file path, found {}", v.type_name()),
            *s,
            "not text",
        )
        .into());
    }
    Ok(pass_through("mesh", b))
}

pub(super) fn f_bathymetry(_: &mut Evaluator, b: Bound) -> R<Value> {
    for (k, what) in [
        ("path", "a file path"),
        ("values", "\"depth\" or \"elevation\""),
    ] {
        if let Some((v, s)) = b.args.get(k)
            && !matches!(v, Value::Text(_))
        {
            return Err(Diagnostic::error(
                "shoal::type::mismatch",
                format!(
                    "`bathymetry` needs {what} for `{k}`, found {}",
                    v.type_name()
                ),
                *s,
                "not text",
            )
            .into());
        }
    }
    Ok(pass_through("bathymetry", b))
}

pub(super) fn f_spot_beam(_: &mut Evaluator, b: Bound) -> R<Value> {
    b.num("cone", Dim::ANGLE, None)?;
    if b.get("falloff").is_some() {
        b.num("falloff", Dim::ANGLE, None)?;
    }
    Ok(pass_through("spot_beam", b))
}

pub(super) fn f_tabulated_beam(_: &mut Evaluator, b: Bound) -> R<Value> {
    Ok(pass_through("tabulated_beam", b))
}

pub(super) fn sky_model(kind: &'static str, b: Bound) -> Value {
    let span = b.span;
    let (v, s) = b.req("radiance").clone();
    record(
        "sky_model",
        span,
        vec![("model", Value::Keyword(kind), span), ("radiance", v, s)],
    )
}
pub(super) fn f_uniform_sky(_: &mut Evaluator, b: Bound) -> R<Value> {
    Ok(sky_model("uniform", b))
}
pub(super) fn f_cardioidal_sky(_: &mut Evaluator, b: Bound) -> R<Value> {
    Ok(sky_model("cardioidal", b))
}
pub(super) fn f_cie_clear_sky(_: &mut Evaluator, b: Bound) -> R<Value> {
    Ok(sky_model("cie_clear", b))
}

/// A sky whose relative radiance is a table of zenith angle.
pub(super) fn f_tabulated_sky(_: &mut Evaluator, b: Bound) -> R<Value> {
    let (d, ds) = b.req("distribution").clone();
    let ok = match &d {
        Value::Column(t, i) => t.x_dim == Dim::ANGLE && t.columns[*i].1 == Dim::NONE,
        Value::Table(t) => {
            t.columns.len() == 1 && t.x_dim == Dim::ANGLE && t.columns[0].1 == Dim::NONE
        }
        _ => false,
    };
    if !ok {
        return Err(Diagnostic::error(
            "shoal::type::mismatch",
            format!(
                "a sky distribution is a table of zenith angle → relative radiance, found {}",
                d.type_name()
            ),
            ds,
            "not an angle → 1 table",
        )
        .with_help("declare e.g. `table my_sky(zenith: deg) -> (r: 1) { 0 1.0  45 0.8  90 0.5 }`")
        .into());
    }
    let mut v = sky_model(
        "tabulated",
        Bound {
            args: b.args.clone(),
            span: b.span,
            name: b.name,
        },
    );
    if let Value::Record(r) = &mut v {
        r.fields.insert(
            "distribution".into(),
            RecField {
                value: d,
                name_span: ds,
                value_span: ds,
            },
        );
    }
    Ok(v)
}

/// `placeholder("why", value)`: a value not backed by shipped data. Returns
/// the value and warns wherever it is used.
pub(super) fn f_placeholder(ev: &mut Evaluator, b: Bound) -> R<Value> {
    let why = match &b.req("reason").0 {
        Value::Text(t) => t.clone(),
        _ => "no source".into(),
    };
    ev.diags.push(
        Diagnostic::warning(
            "shoal::data::placeholder",
            format!("placeholder value: {why}"),
            b.span,
            "placeholder used here",
        )
        .with_help("replace it with measured data before trusting the results"),
    );
    Ok(b.req("value").0.clone())
}

/// Quan & Fry (1995) refractive index of seawater relative to air, as a formula of λ.
pub(super) fn f_quan_fry(ev: &mut Evaluator, b: Bound) -> R<Value> {
    let [l0, l1] = crate::optics::water::QUAN_FRY_WAVELENGTH_NM;
    ev.wavelength_fits
        .push((l0, l1, "the Quan & Fry (1995) refractive index", b.span));
    let t_k = b.num("temperature", Dim::TEMPERATURE, None)?;
    let s = b.num("salinity", Dim::NONE, None)?;
    let t_c = t_k - 273.15;
    let s_psu = s * 1e3;
    in_domain("quan_fry_index", "temperature", t_c, b.req("temperature").1)?;
    in_domain("quan_fry_index", "salinity", s_psu, b.req("salinity").1)?;
    Ok(Value::Field(Field {
        dim: Dim::NONE,
        uses_lambda: true,
        uses_z: false,
        f: Arc::new(move |l, _| {
            Ok(crate::optics::water::quan_fry_1995_unchecked(
                l * 1e9,
                t_c,
                s_psu,
            ))
        }),
        cost: 1,
    }))
}
