//! The operators of the language: arithmetic with dimensions over numbers,
//! vectors and formulas (lifted pointwise), and tables and formulas called
//! as functions.

use super::*;

pub(super) fn as_field(v: &Value) -> Option<Field> {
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
pub(super) fn lift2(a: &Value, b: &Value, dim: Dim, op: fn(f64, f64) -> f64) -> Option<Value> {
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

pub(super) fn not_numeric(v: &Value, span: Span, what: &str) -> Fail {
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
pub(super) fn column_field(v: Value) -> Value {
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
pub(super) fn formula_chain(head: Value, sh: Span, terms: Vec<(BinOp, Value, Span)>) -> R<Value> {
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
            return Err(crate::lang::eval::mismatch("vectors", *dx, sa, *dy, sb).into());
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
                crate::lang::units::MAX_EXPONENT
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
pub(super) fn substitute(f: Field, lambda: bool, v: Value) -> Field {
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
