//! Built-in functions, values and words of the language: arithmetic with
//! dimensions, elementary functions lifted over formulas, phase-function and
//! wave-spectrum constructors, tables as functions, and the bare words
//! (`Ed`, `standard`, ...) that fields of the scene accept.

use super::ast::{BinOp, Ident};
use super::diagnostics::{Diagnostic, suggest};
use super::eval::Evaluator;
use super::span::Span;
use super::units::Dim;
use super::value::*;
use crate::scene::ir;
use std::collections::BTreeMap;
use std::sync::Arc;

mod library;
mod operators;

use library::*;
pub use library::{BACKWARD_TABLE_DEG, DOMAINS, Domain};
use operators::*;
pub use operators::{binary, chain, field_call, interp, lift1, negate, table_call};

/// Arguments of a call as written: (name if named, value, span).
pub struct ArgList {
    pub items: Vec<(Option<Ident>, Value, Span)>,
    pub span: Span,
}

/// Arguments bound to a builtin's parameters.
pub struct Bound {
    pub args: BTreeMap<&'static str, (Value, Span)>,
    pub span: Span,
    pub name: &'static str,
}

impl Bound {
    /// The argument, if given.
    pub fn get(&self, n: &str) -> Option<&(Value, Span)> {
        self.args.get(n)
    }
    /// A required argument (presence is checked by `bind`).
    pub fn req(&self, n: &str) -> &(Value, Span) {
        &self.args[n]
    }
    /// A constant dimensionless number, with an optional default.
    pub fn num(&self, n: &str, dim: Dim, default: Option<f64>) -> R<f64> {
        match self.get(n) {
            None => default.ok_or_else(|| missing(self.name, n, self.span)),
            Some((Value::Num(v, d), _)) if *d == dim => Ok(*v),
            Some((v, s)) => Err(Diagnostic::error(
                "shoal::unit::mismatch",
                format!(
                    "`{}` expects {dim} for `{n}`, found {}",
                    self.name,
                    v.type_name()
                ),
                *s,
                format!("this is {}", v.type_name()),
            )
            .into()),
        }
    }
}

fn missing(f: &str, n: &str, span: Span) -> Fail {
    Diagnostic::error(
        "shoal::call::missing_arg",
        format!("`{f}` needs the argument `{n}`"),
        span,
        format!("`{n}` is missing"),
    )
    .into()
}

/// A builtin parameter: name and whether it must be given.
pub struct Param(pub &'static str, pub bool);

/// A builtin function.
pub struct Builtin {
    pub name: &'static str,
    pub params: &'static [Param],
    pub doc: &'static str,
    pub f: fn(&mut Evaluator, Bound) -> R<Value>,
}

/// Binds positional and named arguments to parameters, with diagnostics for
/// unknown, duplicate, missing and surplus arguments.
pub fn bind(name: &'static str, params: &'static [Param], args: ArgList, callee: Span) -> R<Bound> {
    let mut out: BTreeMap<&'static str, (Value, Span)> = BTreeMap::new();
    let mut pos = 0;
    for (n, v, s) in args.items {
        let p = match n {
            Some(id) => match params.iter().find(|p| p.0 == id.name) {
                Some(p) => p.0,
                None => {
                    let mut d = Diagnostic::error(
                        "shoal::call::unknown_arg",
                        format!("`{name}` has no parameter `{}`", id.name),
                        id.span,
                        "unknown parameter",
                    );
                    d = match suggest(&id.name, params.iter().map(|p| p.0)) {
                        Some(sug) => d.with_help(format!("did you mean `{sug}`?")),
                        None => d.with_help(format!("`{name}` takes: {}", names(params))),
                    };
                    return Err(d.into());
                }
            },
            None => match params.get(pos) {
                Some(p) => {
                    pos += 1;
                    p.0
                }
                None => {
                    return Err(Diagnostic::error(
                        "shoal::call::arity",
                        format!("`{name}` takes at most {} argument(s)", params.len()),
                        s,
                        "one too many",
                    )
                    .with_label(callee, format!("`{name}({})`", names(params)))
                    .into());
                }
            },
        };
        if out.insert(p, (v, s)).is_some() {
            return Err(Diagnostic::error(
                "shoal::call::duplicate_arg",
                format!("`{p}` is given twice"),
                s,
                "again",
            )
            .into());
        }
    }
    for p in params {
        if p.1 && !out.contains_key(p.0) {
            return Err(Diagnostic::error(
                "shoal::call::missing_arg",
                format!("`{name}` needs the argument `{}`", p.0),
                args.span,
                format!("`{}` is missing", p.0),
            )
            .with_help(format!("`{name}` takes: {}", names(params)))
            .into());
        }
    }
    Ok(Bound {
        args: out,
        span: args.span,
        name,
    })
}

/// The parameters as a signature shows them: `x, g?` (`?`: optional).
pub fn names(params: &[Param]) -> String {
    params
        .iter()
        .map(|p| {
            if p.1 {
                p.0.to_string()
            } else {
                format!("{}?", p.0)
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

macro_rules! builtin {
    ($name:expr, [$($p:expr),*], $doc:expr, $f:expr) => {
        Builtin { name: $name, params: &[$($p),*], doc: $doc, f: $f }
    };
}

/// Every builtin function.
pub static BUILTINS: &[Builtin] = &[
    builtin!(
        "exp",
        [Param("x", true)],
        "e^x of a dimensionless number",
        f_exp
    ),
    builtin!("ln", [Param("x", true)], "natural logarithm", f_ln),
    builtin!("log10", [Param("x", true)], "decimal logarithm", f_log10),
    builtin!(
        "sqrt",
        [Param("x", true)],
        "square root (halves the unit's exponents)",
        f_sqrt
    ),
    builtin!("abs", [Param("x", true)], "absolute value", f_abs),
    builtin!(
        "min",
        [Param("a", true), Param("b", true)],
        "smaller of two quantities of one unit",
        f_min
    ),
    builtin!(
        "max",
        [Param("a", true), Param("b", true)],
        "larger of two quantities of one unit",
        f_max
    ),
    builtin!("sin", [Param("x", true)], "sine of an angle", f_sin),
    builtin!("cos", [Param("x", true)], "cosine of an angle", f_cos),
    builtin!("tan", [Param("x", true)], "tangent of an angle", f_tan),
    builtin!("asin", [Param("x", true)], "arc sine, an angle", f_asin),
    builtin!("acos", [Param("x", true)], "arc cosine, an angle", f_acos),
    builtin!("atan", [Param("x", true)], "arc tangent, an angle", f_atan),
    builtin!(
        "hg",
        [Param("g", true)],
        "Henyey–Greenstein phase function, −1 < g < 1",
        f_hg
    ),
    builtin!(
        "two_term_hg",
        [Param("alpha", true), Param("g1", true), Param("g2", true)],
        "alpha·HG(g1) + (1−alpha)·HG(g2)",
        f_two_term_hg
    ),
    builtin!(
        "fournier_forand",
        [Param("bb_ratio", true)],
        "Fournier–Forand phase function with backscatter ratio bb/b",
        f_ff
    ),
    builtin!(
        "tabulated_phase",
        [Param("table", true)],
        "phase function from a table of angle → 1/sr (renormalised)",
        f_tabulated
    ),
    builtin!(
        "ephemeris",
        [
            Param("time", true),
            Param("lat", true),
            Param("lon", true),
            Param("elevation", false)
        ],
        "sun position from date, time and place (NREL SPA)",
        f_ephemeris
    ),
    builtin!(
        "jonswap",
        [
            Param("wind", true),
            Param("fetch", true),
            Param("gamma", false),
            Param("direction", false)
        ],
        "fetch-limited JONSWAP wave spectrum",
        f_jonswap
    ),
    builtin!(
        "pierson_moskowitz",
        [Param("wind", true), Param("direction", false)],
        "fully developed Pierson–Moskowitz wave spectrum",
        f_pm
    ),
    builtin!(
        "lambertian",
        [Param("reflectance", true)],
        "Lambertian material",
        f_lambertian
    ),
    builtin!(
        "bathymetry",
        [Param("path", true), Param("values", false)],
        "a sea-floor depth grid (ESRI ASCII .asc)",
        f_bathymetry
    ),
    builtin!(
        "mesh",
        [
            Param("path", true),
            Param("material", false),
            Param("position", false),
            Param("scale", false),
            Param("rotate", false)
        ],
        "a glTF/GLB mesh object (position, uniform scale, turn about the vertical)",
        f_mesh
    ),
    builtin!(
        "spot_beam",
        [Param("cone", true), Param("falloff", false)],
        "a lamp's beam: full out to `cone` from the axis, then smoothly to zero over `falloff`",
        f_spot_beam
    ),
    builtin!(
        "tabulated_beam",
        [Param("angle", true), Param("relative", true)],
        "a lamp's measured beam: relative intensity against the angle from the axis",
        f_tabulated_beam
    ),
    builtin!(
        "uniform_sky",
        [Param("radiance", true)],
        "sky of uniform radiance",
        f_uniform_sky
    ),
    builtin!(
        "cardioidal_sky",
        [Param("radiance", true)],
        "cardioidal sky L(θ) = L0(1 + 2 cos θ)/3",
        f_cardioidal_sky
    ),
    builtin!(
        "cie_clear_sky",
        [Param("radiance", true)],
        "CIE standard clear sky scaled to zenith radiance",
        f_cie_clear_sky
    ),
    builtin!(
        "tabulated_sky",
        [Param("distribution", true), Param("radiance", true)],
        "sky with relative radiance from a table of zenith angle",
        f_tabulated_sky
    ),
    builtin!(
        "placeholder",
        [Param("reason", true), Param("value", true)],
        "a value without shipped data; warns on use",
        f_placeholder
    ),
    builtin!(
        "quan_fry_index",
        [Param("temperature", true), Param("salinity", true)],
        "Quan & Fry (1995) index of seawater, a formula of λ",
        f_quan_fry
    ),
];

/// Bare words and their groups (a `--set` must keep the group; user names
/// shadow them). The quantity words are `ir::Quantity::ALL`'s names and
/// `ir::PRODUCTS`'s (a unit test keeps them equal).
pub const KEYWORDS: &[(&str, &str)] = &[
    ("Ed", "quantity"),
    ("Eu", "quantity"),
    ("Eod", "quantity"),
    ("Eou", "quantity"),
    ("Lu", "quantity"),
    ("Rrs", "quantity"),
    ("nLw", "quantity"),
    ("R", "quantity"),
    ("rrs", "quantity"),
    ("mu_d", "quantity"),
    ("mu_u", "quantity"),
    ("Kd", "quantity"),
    ("Kd_layer", "quantity"),
    ("Ku", "quantity"),
    ("Ku_layer", "quantity"),
    ("KLu", "quantity"),
    ("KLu_layer", "quantity"),
    ("draft", "quality"),
    ("standard", "quality"),
    ("final", "quality"),
    ("photon_map", "integrator"),
    ("path", "integrator"),
    ("scene_extent", "area"),
    ("camera_views", "area"),
    ("flat", "waves"),
    ("mean", "sampling"),
    ("centre", "sampling"),
];

/// The group of a keyword.
pub fn keyword_group(k: &str) -> &'static str {
    KEYWORDS
        .iter()
        .find(|(n, _)| *n == k)
        .map_or("", |(_, g)| g)
}

/// A prelude value: its name and how to make it.
type PreludeValue = (&'static str, fn() -> Value);

/// The prelude's values that are not functions or words: one table for
/// lookups and for the names suggestions offer.
const PRELUDE_VALUES: &[PreludeValue] = &[
    ("isotropic", || Value::Phase(ir::Phase::Isotropic)),
    ("rayleigh", || Value::Phase(ir::Phase::Rayleigh)),
    ("water_phase", || Value::Phase(ir::Phase::Water)),
    ("pi", || Value::Num(std::f64::consts::PI, Dim::NONE)),
];

/// A name of the prelude (functions, values, words).
pub fn prelude(name: &str) -> Option<Value> {
    if let Some(b) = BUILTINS.iter().find(|b| b.name == name) {
        return Some(Value::Func(Func::Builtin(b)));
    }
    if let Some((k, _)) = KEYWORDS.iter().find(|(n, _)| *n == name) {
        return Some(Value::Keyword(k));
    }
    PRELUDE_VALUES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, v)| v())
}

/// All prelude names (for suggestions), `std` included.
pub fn prelude_names() -> impl Iterator<Item = &'static str> {
    BUILTINS
        .iter()
        .map(|b| b.name)
        .chain(KEYWORDS.iter().map(|k| k.0))
        .chain(PRELUDE_VALUES.iter().map(|(n, _)| *n))
        .chain(["std"])
}

#[cfg(test)]
mod tests {
    use crate::scene::compile_for_test as scene;
    use crate::scene::ir;

    /// The quantity words are exactly the tallied quantities and the
    /// products (a product added to one list and not the other would be
    /// unknown in `measure`, or a word with nothing behind it).
    #[test]
    fn quantity_words_are_the_quantities_and_products() {
        let words: Vec<&str> = super::KEYWORDS
            .iter()
            .filter(|(_, g)| *g == "quantity")
            .map(|(w, _)| *w)
            .collect();
        let want: Vec<&str> = ir::Quantity::ALL
            .iter()
            .map(|q| q.name())
            .chain(ir::PRODUCTS.iter().map(|p| p.0))
            .collect();
        assert_eq!(words, want);
    }

    fn medium(lets: &str, a: &str) -> crate::scene::ir::Medium {
        scene(&format!(
            "import std.water\nbands [450 nm, 550 nm]\n\
             sun {{ zenith = 30 deg irradiance = 1 W/m^2/nm }}\n{lets}\n\
             medium m {{\n base = water.slab(a = 0.1 /m, b = 0.3 /m)\n\
             constituent c {{ a(λ, z) = {a} }}\n}}\n\
             bottom {{ depth = 20 m reflectance = 0.1 }}\n\
             sensor p = radiometer {{ depths = [1 m] }}\n"
        ))
        .medium
    }

    /// A called formula is the formula with its variable replaced: the same
    /// water as the expression written out, for a profile of z, a spectrum
    /// of λ, a formula of both, a shifted argument and named arguments.
    #[test]
    fn formulas_called_like_functions_equal_the_expression_written_out() {
        let lets = "let C(z) = 2 + exp(-(z - 5 m)^2 / (2 * (3 m)^2))\n\
                    let s(λ) = exp(-0.01 /nm * (λ - 440 nm))\n\
                    let f(λ, z) = s(λ) * C(z)";
        let gauss = |z: &str| format!("(2 + exp(-(({z}) - 5 m)^2 / (2 * (3 m)^2)))");
        let spec = "exp(-0.01 /nm * (λ - 440 nm))";
        for (called, written) in [
            (
                "0.05 /m * C(z)".to_string(),
                format!("0.05 /m * {}", gauss("z")),
            ),
            (
                "0.05 /m * C(z - 2 m)^0.62".to_string(),
                format!("0.05 /m * {}^0.62", gauss("z - 2 m")),
            ),
            ("0.05 /m * s(λ)".to_string(), format!("0.05 /m * {spec}")),
            (
                "0.05 /m * f(λ, z)".to_string(),
                format!("0.05 /m * {spec} * {}", gauss("z")),
            ),
            (
                "0.05 /m * f(z = z, λ = λ)".to_string(),
                format!("0.05 /m * {spec} * {}", gauss("z")),
            ),
            ("0.05 /m * C(5 m)".to_string(), "0.15 /m".to_string()),
        ] {
            let (x, y) = (medium(lets, &called), medium(lets, &written));
            assert_eq!(x.slabs.len(), y.slabs.len(), "{called}");
            for (p, q) in x.slabs.iter().zip(&y.slabs) {
                for (u, v) in p.a.iter().zip(&q.a) {
                    assert!((u - v).abs() <= 1e-12 * v.abs(), "{called}: {u} vs {v}");
                }
            }
        }
        // A constant from a call: C(5 m) = 3, so a = 0.1 + 0.15 everywhere.
        let m = medium(lets, "0.05 /m * C(5 m)");
        assert!(m.slabs.iter().all(|s| (s.a[0] - 0.25).abs() < 1e-12));
    }
}
