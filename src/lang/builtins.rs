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

// ------------------------------------------------------------------ arithmetic

fn as_field(v: &Value) -> Option<Field> {
    match v {
        Value::Num(x, d) => {
            let x = *x;
            Some(Field {
                dim: *d,
                uses_lambda: false,
                uses_z: false,
                f: Arc::new(move |_, _| Ok(x)),
                cost: 1,
            })
        }
        Value::Field(f) => Some(f.clone()),
        _ => None,
    }
}

/// Combines two numeric values (constants or formulas) pointwise.
fn lift2(a: &Value, b: &Value, dim: Dim, op: fn(f64, f64) -> f64) -> Option<Value> {
    if let (Value::Num(x, _), Value::Num(y, _)) = (a, b) {
        return Some(Value::Num(op(*x, *y), dim));
    }
    let fa = as_field(a)?;
    let fb = as_field(b)?;
    let (ga, gb) = (fa.f.clone(), fb.f.clone());
    Some(Value::Field(Field {
        dim,
        uses_lambda: fa.uses_lambda || fb.uses_lambda,
        uses_z: fa.uses_z || fb.uses_z,
        f: Arc::new(move |l, z| Ok(op(ga(l, z)?, gb(l, z)?))),
        cost: 1u64.saturating_add(fa.cost).saturating_add(fb.cost),
    }))
}

/// Applies a one-argument function pointwise.
pub fn lift1(a: &Value, dim: Dim, op: fn(f64) -> f64) -> Option<Value> {
    match a {
        Value::Num(x, _) => Some(Value::Num(op(*x), dim)),
        Value::Field(f) => {
            let g = f.f.clone();
            Some(Value::Field(Field {
                dim,
                uses_lambda: f.uses_lambda,
                uses_z: f.uses_z,
                f: Arc::new(move |l, z| Ok(op(g(l, z)?))),
                cost: f.cost.saturating_add(1),
            }))
        }
        _ => None,
    }
}

fn not_numeric(v: &Value, span: Span, what: &str) -> Fail {
    Diagnostic::error(
        "shoal::type::mismatch",
        format!("{what} needs numbers, found {}", v.type_name()),
        span,
        format!("this is {}", v.type_name()),
    )
    .into()
}

/// `-x`
pub fn negate(v: Value, span: Span) -> R<Value> {
    match &v {
        Value::Vector(xs, d) => Ok(Value::Vector(xs.iter().map(|x| -x).collect(), *d)),
        _ => {
            let d = v.num_dim().ok_or_else(|| not_numeric(&v, span, "`-`"))?;
            lift1(&column_field(v.clone()), d, |x| -x).ok_or_else(|| not_numeric(&v, span, "`-`"))
        }
    }
}

/// A table column used where a number is expected is a formula of its x (λ or z).
fn column_field(v: Value) -> Value {
    if let Value::Column(t, i) = &v
        && t.x_dim == Dim::LENGTH
    {
        let t = t.clone();
        let i = *i;
        return Value::Field(Field {
            dim: t.columns[i].1,
            uses_lambda: true,
            uses_z: false,
            f: Arc::new(move |l, _| interp(&t, i, l, Span::default()).map_err(Box::new)),
            cost: 1,
        });
    }
    v
}

/// `head op₁ x₁ op₂ x₂ …` (one precedence level, no `^`), folded left to
/// right. Constants fold as nested [`binary`]s would; once a formula joins,
/// the rest becomes one formula that loops over its terms, so a sum of
/// 50 000 formulas is one closure deep, not 50 000.
pub fn chain(head: Value, sh: Span, rest: Vec<(BinOp, Value, Span)>) -> R<Value> {
    let mut acc = column_field(head);
    let mut sacc = sh;
    let mut rest = rest.into_iter();
    while let Some((op, v, s)) = rest.next() {
        let v = column_field(v);
        if matches!(acc, Value::Field(_)) || matches!(v, Value::Field(_)) {
            let mut terms = vec![(op, v, s)];
            terms.extend(rest.map(|(o, x, sx)| (o, column_field(x), sx)));
            return formula_chain(acc, sacc, terms);
        }
        acc = binary(op, acc, sacc, v, s)?;
        sacc = sacc.to(s);
    }
    Ok(acc)
}

/// The formula part of [`chain`]. Units and types are checked on stand-ins
/// (a formula's stand-in is `1` in its unit), so the diagnostics are those of
/// the nested form.
fn formula_chain(head: Value, sh: Span, terms: Vec<(BinOp, Value, Span)>) -> R<Value> {
    let stand_in = |v: &Value| match v {
        Value::Field(f) => Value::Num(1.0, f.dim),
        other => other.clone(),
    };
    let mut check = stand_in(&head);
    let mut sacc = sh;
    let mut parts = Vec::with_capacity(terms.len());
    let symbol = format!("`{}`", terms[0].0.symbol());
    let first = as_field(&head).ok_or_else(|| not_numeric(&head, sh, &symbol))?;
    let (mut uses_lambda, mut uses_z) = (first.uses_lambda, first.uses_z);
    let mut cost = first.cost.saturating_add(1);
    for (op, v, s) in terms {
        let f = as_field(&v).ok_or_else(|| not_numeric(&v, s, &format!("`{}`", op.symbol())))?;
        check = binary(op, check, sacc, stand_in(&v), s)?;
        sacc = sacc.to(s);
        uses_lambda |= f.uses_lambda;
        uses_z |= f.uses_z;
        cost = cost.saturating_add(f.cost);
        parts.push((op, f.f));
    }
    let dim = check.num_dim().unwrap_or(Dim::NONE);
    let head = first.f;
    Ok(Value::Field(Field {
        dim,
        uses_lambda,
        uses_z,
        cost,
        f: Arc::new(move |l, z| {
            let mut x = head(l, z)?;
            for (op, g) in &parts {
                let y = g(l, z)?;
                x = match op {
                    BinOp::Add => x + y,
                    BinOp::Sub => x - y,
                    BinOp::Mul => x * y,
                    BinOp::Div => x / y,
                    BinOp::Pow => x.powf(y),
                };
            }
            Ok(x)
        }),
    }))
}

/// `a op b` with dimension rules: + and − need equal units; ^ needs a
/// dimensionless exponent, and an integer constant one when the base has units.
pub fn binary(op: BinOp, a: Value, sa: Span, b: Value, sb: Span) -> R<Value> {
    let a = column_field(a);
    let b = column_field(b);
    if let (Value::Vector(x, dx), Value::Vector(y, dy)) = (&a, &b)
        && matches!(op, BinOp::Add | BinOp::Sub)
        && x.len() == y.len()
    {
        if dx != dy {
            return Err(super::eval::mismatch("vectors", *dx, sa, *dy, sb).into());
        }
        let s = if op == BinOp::Add { 1.0 } else { -1.0 };
        return Ok(Value::Vector(
            x.iter().zip(y).map(|(p, q)| p + s * q).collect(),
            *dx,
        ));
    }
    if let (Value::Vector(x, dx), Value::Num(k, dk)) | (Value::Num(k, dk), Value::Vector(x, dx)) =
        (&a, &b)
        && op == BinOp::Mul
    {
        return Ok(Value::Vector(
            x.iter().map(|v| v * k).collect(),
            dx.mul(*dk),
        ));
    }
    let da = a
        .num_dim()
        .ok_or_else(|| not_numeric(&a, sa, &format!("`{}`", op.symbol())))?;
    let db = b
        .num_dim()
        .ok_or_else(|| not_numeric(&b, sb, &format!("`{}`", op.symbol())))?;
    let r = match op {
        BinOp::Add | BinOp::Sub => {
            if da != db {
                let verb = if op == BinOp::Add {
                    "cannot add"
                } else {
                    "cannot subtract"
                };
                return Err(Diagnostic::error(
                    "shoal::unit::mismatch",
                    format!("{verb} {db} and {da}"),
                    sb,
                    format!("this is {db}"),
                )
                .with_label(sa, format!("this is {da}"))
                .with_help("both sides of + and − need the same unit")
                .into());
            }
            if op == BinOp::Add {
                lift2(&a, &b, da, |x, y| x + y)
            } else {
                lift2(&a, &b, da, |x, y| x - y)
            }
        }
        BinOp::Mul => lift2(&a, &b, da.mul(db), |x, y| x * y),
        BinOp::Div => lift2(&a, &b, da.div(db), |x, y| x / y),
        BinOp::Pow => {
            if !db.is_none() {
                return Err(Diagnostic::error(
                    "shoal::unit::exponent",
                    format!("an exponent must be dimensionless, found {db}"),
                    sb,
                    format!("this is {db}"),
                )
                .into());
            }
            if da.is_none() {
                lift2(&a, &b, Dim::NONE, f64::powf)
            } else {
                match &b {
                    Value::Num(n, _) if n.fract() == 0.0 && n.abs() <= 12.0 => {
                        let n = *n;
                        lift2(&a, &b, da.powi(n as i32), |x, y| x.powi(y as i32))
                    }
                    _ => {
                        return Err(Diagnostic::error(
                            "shoal::unit::power",
                            format!("{da} can only be raised to a constant integer power"),
                            sb,
                            "not a constant integer",
                        )
                        .with_label(sa, format!("this is {da}"))
                        .with_help("divide by a reference first, e.g. (chl / (1 mg/m^3))^0.62")
                        .into());
                    }
                }
            }
        }
    };
    let r = r.ok_or_else(|| not_numeric(&a, sa, "arithmetic"))?;
    match r.num_dim() {
        Some(d) if !d.in_range() => Err(Diagnostic::error(
            "shoal::unit::exponent",
            format!(
                "the unit of this result has an exponent beyond ±{}",
                super::units::MAX_EXPONENT
            ),
            sa.to(sb),
            "its unit runs away",
        )
        .into()),
        _ => Ok(r),
    }
}

// ------------------------------------------------------------------ tables

/// Linear interpolation in a table column; outside the table is an error.
pub fn interp(t: &Table, col: usize, x: f64, span: Span) -> Result<f64, Diagnostic> {
    let xs = &t.x;
    let ys = &t.columns[col].2;
    let (lo, hi) = (xs[0], xs[xs.len() - 1]);
    // Tolerate rounding at the ends.
    let eps = 1e-9 * (hi - lo).abs();
    if !(x >= lo - eps && x <= hi + eps) {
        let s = t.x_scale;
        return Err(Diagnostic::error(
            "shoal::table::range",
            format!(
                "`{}` covers {} {:.6}..{:.6} (in its unit); {:.6} is outside",
                t.qualified,
                t.def.x.name.name,
                lo / s,
                hi / s,
                x / s
            ),
            span,
            "evaluated outside the table here",
        )
        .with_help(
            "tables are not extrapolated: choose bands inside the table, or another model",
        ));
    }
    let x = x.clamp(lo, hi);
    let i = xs.partition_point(|v| *v <= x).clamp(1, xs.len() - 1);
    let (x0, x1, y0, y1) = (xs[i - 1], xs[i], ys[i - 1], ys[i]);
    Ok(y0 + (y1 - y0) * (x - x0) / (x1 - x0))
}

/// `table(x)` or `table.col(x)`.
pub fn table_call(t: Arc<Table>, col: usize, args: ArgList, callee: Span) -> R<Value> {
    if args.items.len() != 1 || args.items[0].0.is_some() {
        return Err(Diagnostic::error(
            "shoal::call::arity",
            "a table takes one positional argument",
            args.span,
            "one argument",
        )
        .into());
    }
    let (_, v, s) = args.items.into_iter().next().unwrap();
    let d = v
        .num_dim()
        .ok_or_else(|| not_numeric(&v, s, "a table lookup"))?;
    if d != t.x_dim {
        return Err(Diagnostic::error(
            "shoal::unit::mismatch",
            format!("`{}` is indexed by {}, found {d}", t.qualified, t.x_dim),
            s,
            format!("this is {d}"),
        )
        .with_label(callee, format!("indexed by {}", t.x_dim))
        .into());
    }
    let dim = t.columns[col].1;
    match column_field(v) {
        Value::Num(x, _) => Ok(Value::Num(interp(&t, col, x, s)?, dim)),
        Value::Field(f) => {
            let g = f.f.clone();
            Ok(Value::Field(Field {
                dim,
                uses_lambda: f.uses_lambda,
                uses_z: f.uses_z,
                f: Arc::new(move |l, z| interp(&t, col, g(l, z)?, s).map_err(Box::new)),
                cost: f.cost.saturating_add(1),
            }))
        }
        other => Err(not_numeric(&other, s, "a table lookup")),
    }
}

/// Calls a formula of λ and/or z like a function: `C(z)`, `C(z - 2 m)`,
/// `C(3 m)`, `a(λ = 500 nm)`, `f(λ, z)`. A formula of one variable takes
/// one argument for it; a formula of both takes two positional ones, λ
/// first, or names them. Each argument is a length (a constant or a formula
/// itself); the result is the formula with its variables replaced, a
/// constant when nothing variable is left.
pub fn field_call(f: Field, args: ArgList, callee: Span) -> R<Value> {
    let both = f.uses_lambda && f.uses_z;
    let of = match (f.uses_lambda, f.uses_z) {
        (true, true) => "λ and z",
        (true, false) => "λ",
        _ => "z",
    };
    let arity = || {
        Diagnostic::error(
            "shoal::call::arity",
            format!(
                "a formula of {of} takes {}",
                if both {
                    "two arguments, λ then z"
                } else {
                    "one argument"
                }
            ),
            args.span,
            "wrong arguments",
        )
        .with_help(if both {
            "write e.g. `f(λ, z)`, `f(500 nm, 3 m)` or `f(z = 3 m)`"
        } else if f.uses_lambda {
            "write e.g. `f(λ)` or `f(500 nm)`"
        } else {
            "write e.g. `C(z)` or `C(3 m)`"
        })
    };
    // (variable, argument): true for λ, false for z.
    let mut subs: Vec<(bool, Value, Span)> = Vec::new();
    let positional: Vec<bool> = if both {
        vec![true, false]
    } else {
        vec![f.uses_lambda]
    };
    let mut next = 0;
    for (name, v, s) in args.items.iter().cloned() {
        let var = match &name {
            None => {
                let Some(&var) = positional.get(next) else {
                    return Err(arity().into());
                };
                next += 1;
                var
            }
            Some(id) => match id.name.as_str() {
                "λ" | "lambda" => true,
                "z" => false,
                other => {
                    return Err(Diagnostic::error(
                        "shoal::call::unknown_argument",
                        format!("a formula has no argument `{other}`"),
                        id.span,
                        "not λ or z",
                    )
                    .with_help(format!("this formula is of {of}"))
                    .into());
                }
            },
        };
        if subs.iter().any(|(w, _, _)| *w == var) {
            return Err(arity().into());
        }
        if (var && !f.uses_lambda) || (!var && !f.uses_z) {
            return Err(Diagnostic::error(
                "shoal::call::unknown_argument",
                format!(
                    "this formula does not depend on {}",
                    if var { "λ" } else { "z" }
                ),
                s,
                "not a variable of it",
            )
            .with_label(callee, format!("a formula of {of}"))
            .into());
        }
        let v = column_field(v);
        match v.num_dim() {
            Some(d) if d == Dim::LENGTH && matches!(v, Value::Num(..) | Value::Field(_)) => {}
            _ => {
                return Err(Diagnostic::error(
                    "shoal::unit::mismatch",
                    format!(
                        "{} is a length; found {}",
                        if var {
                            "λ (a wavelength)"
                        } else {
                            "z (a depth)"
                        },
                        v.type_name()
                    ),
                    s,
                    "not a length",
                )
                .with_label(callee, format!("a formula of {of}"))
                .into());
            }
        }
        subs.push((var, v, s));
    }
    if subs.is_empty() || (both && subs.len() == 1 && args.items.iter().all(|a| a.0.is_none())) {
        return Err(arity().into());
    }
    let mut out = f;
    for (var, v, _) in subs {
        out = substitute(out, var, v);
    }
    if !out.uses_lambda && !out.uses_z {
        let x = out.at(0.0, 0.0).map_err(|d| *d)?;
        return Ok(Value::Num(x, out.dim));
    }
    Ok(Value::Field(out))
}

/// `f` with λ (`lambda == true`) or z replaced by the length `v`.
fn substitute(f: Field, lambda: bool, v: Value) -> Field {
    let g = f.f.clone();
    let (arg, uses_l, uses_z, arg_cost): (FieldFn, bool, bool, u64) = match v {
        Value::Field(a) => (a.f.clone(), a.uses_lambda, a.uses_z, a.cost),
        Value::Num(x, _) => (Arc::new(move |_, _| Ok(x)), false, false, 1),
        _ => unreachable!("checked to be a length"),
    };
    let (keep_l, keep_z) = if lambda {
        (false, f.uses_z)
    } else {
        (f.uses_lambda, false)
    };
    Field {
        dim: f.dim,
        uses_lambda: keep_l || uses_l,
        uses_z: keep_z || uses_z,
        f: if lambda {
            Arc::new(move |l, z| g(arg(l, z)?, z))
        } else {
            Arc::new(move |l, z| g(l, arg(l, z)?))
        },
        cost: f.cost.saturating_add(arg_cost).saturating_add(1),
    }
}

// ------------------------------------------------------------------ functions

fn math1(ev: &mut Evaluator, b: Bound, op: fn(f64) -> f64, angle_ok: bool, out: Dim) -> R<Value> {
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
        fn $fname(ev: &mut Evaluator, b: Bound) -> R<Value> {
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

fn f_sqrt(_: &mut Evaluator, b: Bound) -> R<Value> {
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

fn f_abs(_: &mut Evaluator, b: Bound) -> R<Value> {
    let (v, s) = b.req("x").clone();
    let v = column_field(v);
    let d = v.num_dim().ok_or_else(|| not_numeric(&v, s, "abs"))?;
    lift1(&v, d, f64::abs).ok_or_else(|| not_numeric(&v, s, "abs"))
}

fn minmax(b: Bound, op: fn(f64, f64) -> f64) -> R<Value> {
    let (x, sx) = b.req("a").clone();
    let (y, sy) = b.req("b").clone();
    let (x, y) = (column_field(x), column_field(y));
    let dx = x.num_dim().ok_or_else(|| not_numeric(&x, sx, b.name))?;
    let dy = y.num_dim().ok_or_else(|| not_numeric(&y, sy, b.name))?;
    if dx != dy {
        return Err(super::eval::mismatch("the arguments", dx, sx, dy, sy).into());
    }
    lift2(&x, &y, dx, op).ok_or_else(|| not_numeric(&x, sx, b.name))
}
fn f_min(_: &mut Evaluator, b: Bound) -> R<Value> {
    minmax(b, f64::min)
}
fn f_max(_: &mut Evaluator, b: Bound) -> R<Value> {
    minmax(b, f64::max)
}

fn range_check(v: f64, lo: f64, hi: f64, incl: bool, what: &str, s: Span) -> R<()> {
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

const fn dom(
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
fn in_domain(builtin: &str, param: &str, v: f64, s: Span) -> R<()> {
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

fn f_hg(_: &mut Evaluator, b: Bound) -> R<Value> {
    let g = b.num("g", Dim::NONE, None)?;
    in_domain("hg", "g", g, b.req("g").1)?;
    Ok(Value::Phase(ir::Phase::HenyeyGreenstein { g }))
}

fn f_two_term_hg(_: &mut Evaluator, b: Bound) -> R<Value> {
    let alpha = b.num("alpha", Dim::NONE, None)?;
    let g1 = b.num("g1", Dim::NONE, None)?;
    let g2 = b.num("g2", Dim::NONE, None)?;
    in_domain("two_term_hg", "alpha", alpha, b.req("alpha").1)?;
    in_domain("two_term_hg", "g1", g1, b.req("g1").1)?;
    in_domain("two_term_hg", "g2", g2, b.req("g2").1)?;
    Ok(Value::Phase(ir::Phase::TwoTermHg { alpha, g1, g2 }))
}

fn f_ff(_: &mut Evaluator, b: Bound) -> R<Value> {
    let r = b.num("bb_ratio", Dim::NONE, None)?;
    in_domain("fournier_forand", "bb_ratio", r, b.req("bb_ratio").1)?;
    Ok(Value::Phase(ir::Phase::FournierForand { bb_ratio: r }))
}

/// The angle a phase table must reach, degrees: the backward part of a
/// phase function (backscattering, bb) is not extrapolated.
pub const BACKWARD_TABLE_DEG: f64 = 179.0;

/// `tabulated_phase(table.column)`: a phase function from a table of angle.
fn f_tabulated(_: &mut Evaluator, b: Bound) -> R<Value> {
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

fn record(kind: &str, span: Span, fields: Vec<(&str, Value, Span)>) -> Value {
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

fn pass_through(kind: &'static str, b: Bound) -> Value {
    let span = b.span;
    let fields = b.args.into_iter().map(|(k, (v, s))| (k, v, s)).collect();
    record(kind, span, fields)
}

fn f_ephemeris(_: &mut Evaluator, b: Bound) -> R<Value> {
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

fn f_jonswap(_: &mut Evaluator, b: Bound) -> R<Value> {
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

fn f_pm(_: &mut Evaluator, b: Bound) -> R<Value> {
    let w = b.num("wind", Dim::SPEED, None)?;
    in_domain("pierson_moskowitz", "wind", w, b.req("wind").1)?;
    Ok(pass_through("pierson_moskowitz", b))
}

fn f_lambertian(_: &mut Evaluator, b: Bound) -> R<Value> {
    Ok(pass_through("lambertian", b))
}

fn f_mesh(_: &mut Evaluator, b: Bound) -> R<Value> {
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

fn f_bathymetry(_: &mut Evaluator, b: Bound) -> R<Value> {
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

fn f_spot_beam(_: &mut Evaluator, b: Bound) -> R<Value> {
    b.num("cone", Dim::ANGLE, None)?;
    if b.get("falloff").is_some() {
        b.num("falloff", Dim::ANGLE, None)?;
    }
    Ok(pass_through("spot_beam", b))
}

fn f_tabulated_beam(_: &mut Evaluator, b: Bound) -> R<Value> {
    Ok(pass_through("tabulated_beam", b))
}

fn sky_model(kind: &'static str, b: Bound) -> Value {
    let span = b.span;
    let (v, s) = b.req("radiance").clone();
    record(
        "sky_model",
        span,
        vec![("model", Value::Keyword(kind), span), ("radiance", v, s)],
    )
}
fn f_uniform_sky(_: &mut Evaluator, b: Bound) -> R<Value> {
    Ok(sky_model("uniform", b))
}
fn f_cardioidal_sky(_: &mut Evaluator, b: Bound) -> R<Value> {
    Ok(sky_model("cardioidal", b))
}
fn f_cie_clear_sky(_: &mut Evaluator, b: Bound) -> R<Value> {
    Ok(sky_model("cie_clear", b))
}

/// A sky whose relative radiance is a table of zenith angle.
fn f_tabulated_sky(_: &mut Evaluator, b: Bound) -> R<Value> {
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
fn f_placeholder(ev: &mut Evaluator, b: Bound) -> R<Value> {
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
fn f_quan_fry(ev: &mut Evaluator, b: Bound) -> R<Value> {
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

/// Built-in values that are not functions.
fn prelude_value(name: &str) -> Option<Value> {
    Some(match name {
        "isotropic" => Value::Phase(ir::Phase::Isotropic),
        "rayleigh" => Value::Phase(ir::Phase::Rayleigh),
        "water_phase" => Value::Phase(ir::Phase::Water),
        "pi" => Value::Num(std::f64::consts::PI, Dim::NONE),
        _ => return None,
    })
}

/// A name of the prelude (functions, values, words).
pub fn prelude(name: &str) -> Option<Value> {
    if let Some(b) = BUILTINS.iter().find(|b| b.name == name) {
        return Some(Value::Func(Func::Builtin(b)));
    }
    if let Some((k, _)) = KEYWORDS.iter().find(|(n, _)| *n == name) {
        return Some(Value::Keyword(k));
    }
    prelude_value(name)
}

/// All prelude names (for suggestions).
pub fn prelude_names() -> impl Iterator<Item = &'static str> {
    BUILTINS
        .iter()
        .map(|b| b.name)
        .chain(KEYWORDS.iter().map(|k| k.0))
        .chain(["isotropic", "rayleigh", "water_phase", "pi", "std"])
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
