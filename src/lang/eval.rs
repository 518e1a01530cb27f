//! The evaluator: resolves names across modules, evaluates expressions with
//! dimensions, calls functions and builds tables. Evaluation is lazy per
//! definition and memoised, so a scene only evaluates what it uses, a cycle
//! is reported with its chain, and a broken definition is reported once.

use super::ast::*;
use super::builtins::{self, ArgList};
use super::diagnostics::{Diagnostic, Diagnostics, suggest};
use super::span::{FileId, SourceMap, Span};
use super::syntax;
use super::units::{self, Dim};
use super::value::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;

mod modules;
mod resolve;

pub use resolve::{ConfinedResolver, FileResolver, FsResolver, NoFiles};

/// `v`, unless it is a formula whose one evaluation would make more than
/// [`MAX_FIELD_COST`] closure calls: refused where it is built, before a
/// sampling of it could run for hours.
fn affordable(v: Value, e: &Expr) -> R<Value> {
    match &v {
        Value::Field(f) if f.cost > MAX_FIELD_COST => Err(Diagnostic::error(
            "shoal::formula::too_costly",
            format!(
                "this formula takes {} steps to evaluate once, more than the limit of {MAX_FIELD_COST}",
                if f.cost == u64::MAX { "more than 10^19".to_string() } else { f.cost.to_string() }
            ),
            e.span,
            "built here",
        )
        .with_help("a formula that uses a `let` formula twice doubles its cost at each level: use it once (`2 * b` instead of `b + b`)")
        .into()),
        _ => Ok(v),
    }
}

/// `m^3` for `m3`, `m^-1` for `m-1`: a unit written with its exponent but
/// without the `^`.
fn bare_exponent(name: &str) -> Option<String> {
    let i = name.find(|c: char| c.is_ascii_digit() || c == '-')?;
    let (stem, exp) = name.split_at(i);
    (exp.parse::<i32>().is_ok() && units::lookup(stem).is_some()).then(|| format!("{stem}^{exp}"))
}

/// State of a global definition.
enum Slot {
    Pending,
    InProgress,
    Done(Value),
    Failed,
}

/// A top-level definition of a module.
#[derive(Clone)]
enum Decl {
    Param { value: Expr },
    Let { vars: Vec<Ident>, value: Expr },
    Fn(Arc<FnDef>),
    Table(Arc<TableDef>),
    Import { target: ImportTarget },
}

struct Global {
    decl: Decl,
    name_span: Span,
    slot: Slot,
}

/// One loaded module.
pub struct ModuleData {
    /// `std.water` or the file path.
    pub key: String,
    pub file: FileId,
    pub dir: Option<PathBuf>,
    pub ast: Module,
    globals: BTreeMap<String, Global>,
}

/// A lexical scope for function parameters and formula variables.
pub struct Scope {
    vars: BTreeMap<String, Value>,
    parent: Option<Rc<Scope>>,
    /// The module whose globals are visible.
    pub module: usize,
}

/// Scope handle.
pub type Env = Rc<Scope>;

/// The evaluator and everything it has loaded.
pub struct Evaluator<'r> {
    pub sources: SourceMap,
    pub modules: Vec<ModuleData>,
    resolver: &'r dyn FileResolver,
    pub diags: Diagnostics,
    /// `--set` overrides: name → (expression, its span in its own file).
    overrides: BTreeMap<String, Expr>,
    /// Chain of (module, global) being evaluated, for cycle messages.
    stack: Vec<(usize, String, Span)>,
    /// Modules being loaded, for import cycles.
    loading: Vec<(String, Span)>,
    depth: usize,
    /// Expressions evaluated so far, against [`MAX_EVAL_STEPS`].
    steps: u64,
    /// Files read (path → text), for provenance hashes and watch mode.
    pub files_read: Vec<(String, String)>,
    /// Models used in the scene that are fitted on a limited wavelength
    /// range: (lo nm, hi nm, model, where it was called). The lowering
    /// warns where a band lies outside (the model is extrapolated there).
    pub wavelength_fits: Vec<(f64, f64, &'static str, Span)>,
}

use super::syntax::MAX_DEPTH;

/// The most expressions one compile evaluates. The harbour takes 228
/// (formulas are built once as closures, not re-evaluated per band); a
/// function that calls another twice per level reaches the limit in 24
/// levels, in about a second, instead of running for days.
pub const MAX_EVAL_STEPS: u64 = 10_000_000;

impl<'r> Evaluator<'r> {
    /// A fresh evaluator.
    pub fn new(resolver: &'r dyn FileResolver) -> Self {
        Evaluator {
            sources: SourceMap::default(),
            modules: Vec::new(),
            resolver,
            diags: Diagnostics::default(),
            overrides: BTreeMap::new(),
            stack: Vec::new(),
            loading: Vec::new(),
            depth: 0,
            steps: 0,
            files_read: Vec::new(),
            wavelength_fits: Vec::new(),
        }
    }

    /// Records a failure as a diagnostic (if it is new).
    pub fn report(&mut self, f: Fail) {
        if let Fail::New(d) = f {
            self.diags.push(*d);
        }
    }

    pub fn global(&mut self, module: usize, name: &str, use_span: Span) -> R<Option<Value>> {
        let Some(g) = self.modules[module].globals.get_mut(name) else {
            return Ok(None);
        };
        match &g.slot {
            Slot::Done(v) => return Ok(Some(v.clone())),
            Slot::Failed => return Err(Fail::Reported),
            Slot::InProgress => {
                let pos = self
                    .stack
                    .iter()
                    .position(|(m, n, _)| *m == module && n == name)
                    .unwrap_or(0);
                let chain: Vec<String> = self.stack[pos..]
                    .iter()
                    .map(|(_, n, _)| n.clone())
                    .chain([name.to_string()])
                    .collect();
                let mut d = Diagnostic::error(
                    "shoal::name::cycle",
                    format!(
                        "`{name}` is defined in terms of itself: {}",
                        chain.join(" → ")
                    ),
                    use_span,
                    "used here, while it is being defined",
                );
                if let Some((_, _, s)) = self.stack.get(pos) {
                    d = d.with_label(*s, "definition");
                }
                return Err(d.into());
            }
            Slot::Pending => {}
        }
        let decl = g.decl.clone();
        let name_span = g.name_span;
        g.slot = Slot::InProgress;
        self.stack.push((module, name.to_string(), name_span));
        let env = self.module_env(module);
        let r = match &decl {
            Decl::Param { value } => self.eval_param(module, name, value, &env),
            Decl::Let { vars, value } => self.eval_formula(vars, value, &env),
            Decl::Fn(def) => Ok(Value::Func(Func::User {
                def: def.clone(),
                module,
            })),
            Decl::Table(def) => self.eval_table(module, def),
            Decl::Import { target } => self.import(module, target, name_span),
        };
        self.stack.pop();
        let g = self.modules[module].globals.get_mut(name).expect("global");
        match r {
            Ok(v) => {
                g.slot = Slot::Done(v.clone());
                Ok(Some(v))
            }
            Err(e) => {
                g.slot = Slot::Failed;
                self.report(e);
                Err(Fail::Reported)
            }
        }
    }

    fn eval_param(&mut self, module: usize, name: &str, default: &Expr, env: &Env) -> R<Value> {
        let dv = self.eval(default, env)?;
        if module != 0 {
            return Ok(dv);
        }
        let Some(ov) = self.overrides.get(name).cloned() else {
            return Ok(dv);
        };
        let v = self.eval(&ov, env)?;
        if !v.same_type(&dv) {
            return Err(Diagnostic::error(
                "shoal::override::type",
                format!(
                    "`--set {name}` gives {}, but the param is {}",
                    v.type_name(),
                    dv.type_name()
                ),
                ov.span,
                format!("this is {}", v.type_name()),
            )
            .with_label(
                default.span,
                format!("the param's default is {}", dv.type_name()),
            )
            .into());
        }
        Ok(v)
    }

    /// Evaluates a definition with formula variables `(λ, z)`.
    pub fn eval_formula(&mut self, vars: &[Ident], value: &Expr, env: &Env) -> R<Value> {
        if vars.is_empty() {
            return self.eval(value, env);
        }
        let mut scope = BTreeMap::new();
        for v in vars {
            let f = match v.name.as_str() {
                "λ" | "lambda" => Field {
                    dim: Dim::LENGTH,
                    uses_lambda: true,
                    uses_z: false,
                    f: Arc::new(|l, _| Ok(l)),
                    cost: 1,
                },
                "z" => Field {
                    dim: Dim::LENGTH,
                    uses_lambda: false,
                    uses_z: true,
                    f: Arc::new(|_, z| Ok(z)),
                    cost: 1,
                },
                other => {
                    return Err(Diagnostic::error(
                        "shoal::formula::variable",
                        format!("`{other}` cannot be a formula variable"),
                        v.span,
                        "not λ or z",
                    )
                    .with_help(
                        "formulas are functions of wavelength `λ` (or `lambda`) and depth `z`",
                    )
                    .into());
                }
            };
            scope.insert(v.name.clone(), Value::Field(f));
        }
        let inner = Rc::new(Scope {
            vars: scope,
            parent: Some(env.clone()),
            module: env.module,
        });
        let r = self.eval(value, &inner)?;
        // A formula that ignores its variables is still valid (a constant).
        Ok(r)
    }

    fn eval_table(&mut self, module: usize, def: &Arc<TableDef>) -> R<Value> {
        let unit_of = |u: &UnitExpr| -> R<units::Unit> { unit_from_expr(u) };
        let xu = unit_of(&def.x.unit)?;
        let ncol = def.columns.len() + 1;
        if !def.cells.len().is_multiple_of(ncol) {
            let last = def.cells.last().map_or(def.span, |c| c.1);
            return Err(Diagnostic::error(
                "shoal::table::shape",
                format!(
                    "table `{}` has {} numbers, not a multiple of its {ncol} columns",
                    def.name.name,
                    def.cells.len()
                ),
                last,
                "the last row is incomplete",
            )
            .into());
        }
        let mut x = Vec::new();
        let mut cols: Vec<(String, Dim, Vec<f64>)> = Vec::new();
        let mut scales = Vec::new();
        for c in &def.columns {
            let u = unit_of(&c.unit)?;
            scales.push(u);
            cols.push((c.name.name.clone(), u.dim, Vec::new()));
        }
        for (r, row) in def.cells.chunks(ncol).enumerate() {
            let xv = units::to_canonical(row[0].0, xu);
            if let Some(&prev) = x.last()
                && xv <= prev
            {
                return Err(Diagnostic::error(
                    "shoal::table::order",
                    format!(
                        "table `{}`: {} values must increase (row {})",
                        def.name.name,
                        def.x.name.name,
                        r + 1
                    ),
                    row[0].1,
                    "not greater than the previous row",
                )
                .into());
            }
            x.push(xv);
            for (i, cell) in row[1..].iter().enumerate() {
                cols[i].2.push(units::to_canonical(cell.0, scales[i]));
            }
        }
        if x.len() < 2 {
            return Err(Diagnostic::error(
                "shoal::table::shape",
                "a table needs at least two rows",
                def.span,
                "too short",
            )
            .into());
        }
        let qualified = format!("{}.{}", self.modules[module].key, def.name.name);
        Ok(Value::Table(Arc::new(Table {
            def: def.clone(),
            qualified,
            x_dim: xu.dim,
            x_scale: xu.scale,
            x,
            columns: cols,
        })))
    }

    /// Looks a name up: local scopes, the module's globals, then the prelude.
    pub fn lookup(&mut self, id: &Ident, env: &Env) -> R<Value> {
        let mut s = Some(env.clone());
        while let Some(sc) = s {
            if let Some(v) = sc.vars.get(&id.name) {
                return Ok(v.clone());
            }
            s = sc.parent.clone();
        }
        if let Some(v) = self.global(env.module, &id.name, id.span)? {
            return Ok(v);
        }
        if id.name == "std" {
            return Ok(Value::Namespace("std".into()));
        }
        if let Some(v) = builtins::prelude(&id.name) {
            return Ok(v);
        }
        Err(self.unknown_name(id, env).into())
    }

    fn unknown_name(&self, id: &Ident, env: &Env) -> Diagnostic {
        let mut cands: Vec<String> = Vec::new();
        let mut s = Some(env.clone());
        while let Some(sc) = s {
            cands.extend(sc.vars.keys().cloned());
            s = sc.parent.clone();
        }
        cands.extend(self.modules[env.module].globals.keys().cloned());
        cands.extend(builtins::prelude_names().map(String::from));
        let mut d = Diagnostic::error(
            "shoal::name::unknown",
            format!("unknown name `{}`", id.name),
            id.span,
            "not defined",
        );
        if let Some(fixed) = bare_exponent(&id.name) {
            d = d.with_help(format!(
                "did you mean the unit `{fixed}`? (exponents are written with `^`)"
            ));
        } else if let Some(s) = suggest(&id.name, cands.iter().map(String::as_str)) {
            d = d.with_help(format!("did you mean `{s}`?"));
        } else if let Some(u) = suggest(&id.name, units::names()) {
            d = d.with_help(format!(
                "if this is a unit, write it right after a number (did you mean `{u}`?)"
            ));
        } else if matches!(id.name.as_str(), "λ" | "lambda" | "z") {
            d = d.with_help(format!(
                "`{}` is only defined inside a formula such as `a(λ, z) = ...`",
                id.name
            ));
        }
        d
    }

    /// Evaluates an expression.
    pub fn eval(&mut self, e: &Expr, env: &Env) -> R<Value> {
        self.steps += 1;
        if self.steps > MAX_EVAL_STEPS + 1 {
            // Said once; whatever is still evaluating stops quietly.
            return Err(Fail::Reported);
        }
        if self.steps > MAX_EVAL_STEPS {
            return Err(Diagnostic::error(
                "shoal::eval::too_long",
                format!("the scene takes more than {MAX_EVAL_STEPS} steps to evaluate"),
                e.span,
                "still evaluating here",
            )
            .with_help("a function that calls another twice doubles the work at each level: compute the value once with `let`")
            .into());
        }
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            self.depth -= 1;
            return Err(Diagnostic::error(
                "shoal::eval::too_deep",
                format!("evaluation nested more than {MAX_DEPTH} levels deep (runaway recursion?)"),
                e.span,
                "here",
            )
            .into());
        }
        let r = self
            .eval_inner(e, env)
            .and_then(|v| finite(v, e))
            .and_then(|v| affordable(v, e));
        self.depth -= 1;
        r
    }

    fn eval_inner(&mut self, e: &Expr, env: &Env) -> R<Value> {
        match &e.kind {
            ExprKind::Number { value, unit } => {
                if !value.is_finite() {
                    return Err(Diagnostic::error(
                        "shoal::number::invalid",
                        "this number is too large",
                        e.span,
                        "not finite",
                    )
                    .into());
                }
                match unit {
                    None => Ok(Value::Num(*value, Dim::NONE)),
                    Some(u) => {
                        let unit = unit_from_expr(u)?;
                        Ok(Value::Num(units::to_canonical(*value, unit), unit.dim))
                    }
                }
            }
            ExprKind::Str(s) => Ok(Value::Text(s.clone())),
            ExprKind::Date(s) => parse_date(s).map(Value::Date).ok_or_else(|| {
                Diagnostic::error(
                    "shoal::date::invalid",
                    format!("`{s}` is not a valid date"),
                    e.span,
                    "invalid date",
                )
                .with_help("write ISO 8601, e.g. 2006-07-15T14:30Z")
                .into()
            }),
            ExprKind::Name(id) => self.lookup(id, env),
            ExprKind::Member { base, field } => {
                let b = self.eval(base, env)?;
                self.member(b, field, base.span)
            }
            ExprKind::Call { callee, args } => {
                let f = self.eval(callee, env)?;
                let mut list = ArgList {
                    items: Vec::new(),
                    span: e.span,
                };
                for a in args {
                    let v = self.eval(&a.value, env)?;
                    list.items.push((a.name.clone(), v, a.value.span));
                }
                self.call(f, list, callee.span)
            }
            ExprKind::Neg(x) => {
                let v = self.eval(x, env)?;
                builtins::negate(v, x.span)
            }
            ExprKind::Binary { op, lhs, rhs } => {
                let a = self.eval(lhs, env)?;
                let b = self.eval(rhs, env)?;
                builtins::binary(*op, a, lhs.span, b, rhs.span)
            }
            ExprKind::Chain { first, rest } => {
                let head = self.eval(first, env)?;
                let mut tail = Vec::with_capacity(rest.len());
                for (op, x) in rest {
                    tail.push((*op, self.eval(x, env)?, x.span));
                }
                builtins::chain(head, first.span, tail)
            }
            ExprKind::Tuple(xs) => {
                let mut vals = Vec::new();
                let mut dim = None;
                for x in xs {
                    match self.eval(x, env)? {
                        Value::Num(v, d) => {
                            if let Some((d0, s0)) = dim {
                                if d0 != d {
                                    return Err(Diagnostic::error(
                                        "shoal::unit::mismatch",
                                        format!(
                                            "vector components must share a unit: {d0} and {d}"
                                        ),
                                        x.span,
                                        format!("this is {d}"),
                                    )
                                    .with_label(s0, format!("this is {d0}"))
                                    .into());
                                }
                            } else {
                                dim = Some((d, x.span));
                            }
                            vals.push(v);
                        }
                        other => {
                            return Err(Diagnostic::error(
                                "shoal::type::mismatch",
                                format!(
                                    "a vector component must be a constant quantity, not {}",
                                    other.type_name()
                                ),
                                x.span,
                                "not a quantity",
                            )
                            .into());
                        }
                    }
                }
                Ok(Value::Vector(vals, dim.map_or(Dim::NONE, |d| d.0)))
            }
            ExprKind::List(xs) => {
                let mut out = Vec::new();
                for x in xs {
                    out.push((self.eval(x, env)?, x.span));
                }
                Ok(Value::List(out))
            }
            ExprKind::Record(fields) => {
                let mut rec = Record {
                    kind: None,
                    fields: BTreeMap::new(),
                    origin: None,
                    span: e.span,
                };
                for (n, x) in fields {
                    let v = self.eval(x, env)?;
                    self.insert_field(&mut rec, n, v, x.span)?;
                }
                Ok(Value::Record(rec))
            }
            ExprKind::TypedRecord { kind, body } => self.typed_record(kind, body, env, e.span),
            ExprKind::Range { start, end, step } => {
                let (a, da) = self.const_num(start, env)?;
                let (b, db) = self.const_num(end, env)?;
                if da != db {
                    return Err(mismatch("range ends", da, start.span, db, end.span).into());
                }
                let st = match step {
                    Some(s) => {
                        let (v, ds) = self.const_num(s, env)?;
                        if ds != da {
                            return Err(mismatch("range step", da, start.span, ds, s.span).into());
                        }
                        if v <= 0.0 {
                            return Err(Diagnostic::error(
                                "shoal::range::step",
                                "a range step must be positive",
                                s.span,
                                "not positive",
                            )
                            .into());
                        }
                        Some(v)
                    }
                    None => None,
                };
                if b < a {
                    return Err(Diagnostic::error(
                        "shoal::range::order",
                        "a range must go from low to high",
                        e.span,
                        "the end is below the start",
                    )
                    .with_help("swap the two ends")
                    .into());
                }
                Ok(Value::Range {
                    start: a,
                    end: b,
                    step: st,
                    dim: da,
                })
            }
            ExprKind::Lambda { vars, body } => self.eval_formula(vars, body, env),
            ExprKind::Pair(a, b) => {
                let va = self.eval(a, env)?;
                let vb = self.eval(b, env)?;
                Ok(Value::Pair(Box::new(va), Box::new(vb)))
            }
        }
    }

    /// Evaluates to a constant quantity (no formula).
    pub fn const_num(&mut self, e: &Expr, env: &Env) -> R<(f64, Dim)> {
        match self.eval(e, env)? {
            Value::Num(v, d) => Ok((v, d)),
            other => Err(Diagnostic::error(
                "shoal::type::mismatch",
                format!("expected a constant quantity, found {}", other.type_name()),
                e.span,
                "not a constant quantity",
            )
            .into()),
        }
    }

    fn insert_field(&mut self, rec: &mut Record, n: &Ident, v: Value, vspan: Span) -> R<()> {
        if let Some(prev) = rec.fields.get(&n.name) {
            return Err(Diagnostic::error(
                "shoal::name::duplicate",
                format!("`{}` is set twice", n.name),
                n.span,
                "set again here",
            )
            .with_label(prev.name_span, "first set here")
            .into());
        }
        rec.fields.insert(
            n.name.clone(),
            RecField {
                value: v,
                name_span: n.span,
                value_span: vspan,
            },
        );
        Ok(())
    }

    /// `kind { stmts }`: fields evaluated now, in the enclosing scope.
    pub fn typed_record(&mut self, kind: &Ident, body: &Body, env: &Env, span: Span) -> R<Value> {
        let mut rec = Record {
            kind: Some(kind.clone()),
            fields: BTreeMap::new(),
            origin: None,
            span,
        };
        let mut first_err = None;
        for st in &body.stmts {
            match st {
                Stmt::Field {
                    path,
                    vars,
                    value,
                    span,
                } => {
                    if path.len() != 1 {
                        self.report(
                            Diagnostic::error(
                                "shoal::record::path",
                                "a record field is a plain name",
                                *span,
                                "dotted name",
                            )
                            .into(),
                        );
                        continue;
                    }
                    match self.eval_formula(vars, value, env) {
                        Ok(v) => {
                            if let Err(e) = self.insert_field(&mut rec, &path[0], v, value.span) {
                                self.report(e);
                            }
                        }
                        Err(e) => {
                            self.report(e);
                            first_err = Some(Fail::Reported);
                        }
                    }
                }
                other => {
                    self.report(
                        Diagnostic::error(
                            "shoal::record::statement",
                            format!("`{}` records hold `name = value` fields only", kind.name),
                            other.span(),
                            "not allowed here",
                        )
                        .into(),
                    );
                }
            }
        }
        if let Some(e) = first_err {
            return Err(e);
        }
        Ok(Value::Record(rec))
    }

    /// `base.field`
    pub fn member(&mut self, base: Value, field: &Ident, base_span: Span) -> R<Value> {
        match &base {
            Value::Module(m) => {
                let m = *m;
                if let Some(v) = self.global(m, &field.name, field.span)? {
                    return Ok(v);
                }
                let key = self.modules[m].key.clone();
                let names: Vec<String> = self.modules[m].globals.keys().cloned().collect();
                let mut d = Diagnostic::error(
                    "shoal::name::unknown_member",
                    format!("module `{key}` has no `{}`", field.name),
                    field.span,
                    "not in this module",
                );
                if let Some(s) = suggest(&field.name, names.iter().map(String::as_str)) {
                    d = d.with_help(format!("did you mean `{s}`?"));
                }
                Err(d.into())
            }
            Value::Namespace(ns) => {
                let key = format!("{ns}.{}", field.name);
                if super::stdlib::source(&key).is_some() {
                    return Ok(Value::Module(self.std_module(&key, field.span)?));
                }
                if super::stdlib::is_namespace(&key) {
                    return Ok(Value::Namespace(key));
                }
                let children = super::stdlib::children(ns);
                let mut d = Diagnostic::error(
                    "shoal::name::unknown_member",
                    format!("`{ns}` has no module `{}`", field.name),
                    field.span,
                    "no such module",
                );
                d = match suggest(&field.name, children.iter().map(String::as_str)) {
                    Some(s) => d.with_help(format!("did you mean `{s}`?")),
                    None => d.with_help(format!("`{ns}` holds: {}", children.join(", "))),
                };
                Err(d.into())
            }
            Value::Record(r) => {
                if let Some(f) = r.fields.get(&field.name) {
                    return Ok(f.value.clone());
                }
                if let Some(o) = &r.origin
                    && let Some((v, _)) = o.args.get(&field.name)
                {
                    return Ok(v.clone());
                }
                let mut names: Vec<&str> = r.fields.keys().map(String::as_str).collect();
                if let Some(o) = &r.origin {
                    names.extend(o.args.keys().map(String::as_str));
                }
                let mut d = Diagnostic::error(
                    "shoal::name::unknown_member",
                    format!("{} has no field `{}`", base.type_name(), field.name),
                    field.span,
                    "no such field",
                )
                .with_label(base_span, base.type_name());
                if let Some(s) = suggest(&field.name, names) {
                    d = d.with_help(format!("did you mean `{s}`?"));
                }
                Err(d.into())
            }
            Value::Table(t) => {
                if let Some(i) = t.columns.iter().position(|c| c.0 == field.name) {
                    return Ok(Value::Column(t.clone(), i));
                }
                let names: Vec<&str> = t.columns.iter().map(|c| c.0.as_str()).collect();
                let mut d = Diagnostic::error(
                    "shoal::name::unknown_member",
                    format!("table `{}` has no column `{}`", t.qualified, field.name),
                    field.span,
                    "no such column",
                );
                d = match suggest(&field.name, names.iter().copied()) {
                    Some(s) => d.with_help(format!("did you mean `{s}`?")),
                    None => d.with_help(format!("its columns are: {}", names.join(", "))),
                };
                Err(d.into())
            }
            Value::Vector(v, d) => {
                let i = match field.name.as_str() {
                    "x" => 0,
                    "y" => 1,
                    "z" => 2,
                    _ => usize::MAX,
                };
                v.get(i).map(|x| Value::Num(*x, *d)).ok_or_else(|| {
                    Diagnostic::error(
                        "shoal::name::unknown_member",
                        format!("a vector has no `{}`", field.name),
                        field.span,
                        "use x, y or z",
                    )
                    .into()
                })
            }
            other => Err(Diagnostic::error(
                "shoal::type::no_members",
                format!("{} has no fields", other.type_name()),
                field.span,
                "cannot take a field here",
            )
            .with_label(base_span, other.type_name())
            .into()),
        }
    }

    /// Calls a function value.
    pub fn call(&mut self, f: Value, args: ArgList, callee_span: Span) -> R<Value> {
        match f {
            Value::Func(Func::Builtin(b)) => {
                let bound = builtins::bind(b.name, b.params, args, callee_span)?;
                (b.f)(self, bound)
            }
            Value::Func(Func::User { def, module }) => {
                self.call_user(def, module, args, callee_span)
            }
            Value::Table(t) if t.columns.len() == 1 => {
                builtins::table_call(t, 0, args, callee_span)
            }
            Value::Column(t, i) => builtins::table_call(t, i, args, callee_span),
            Value::Field(f) => builtins::field_call(f, args, callee_span),
            Value::Table(t) => Err(Diagnostic::error(
                "shoal::call::table_column",
                format!("table `{}` has several columns; pick one", t.qualified),
                callee_span,
                "which column?",
            )
            .with_help(format!(
                "write e.g. `{}.{}(λ)`",
                t.def.name.name,
                t.columns.first().map_or("col", |c| c.0.as_str())
            ))
            .into()),
            other => Err(Diagnostic::error(
                "shoal::call::not_function",
                format!("{} cannot be called", other.type_name()),
                callee_span,
                "not a function",
            )
            .into()),
        }
    }

    /// A constant argument `v` (written at `at`) outside `p`'s declared
    /// `in LO .. HI` is an error at the call (formulas are checked where
    /// they are sampled).
    fn check_domain(&mut self, func: &str, p: &FnParam, v: &Value, at: Span, env: &Env) -> R<()> {
        let (Some((lo, hi)), Value::Num(x, d)) = (&p.domain, v) else {
            return Ok(());
        };
        let (param, hi) = (p.name.name.as_str(), hi.as_ref());
        let mut end = |e: &Expr| -> R<f64> {
            match self.eval(e, env)? {
                Value::Num(y, dy) if dy == *d => Ok(y),
                other => Err(Diagnostic::error(
                    "shoal::unit::mismatch",
                    format!(
                        "the domain of `{param}` is in {}, its value in {d}",
                        other.num_dim().map_or(other.type_name(), |d| d.to_string())
                    ),
                    e.span,
                    "this end",
                )
                .into()),
            }
        };
        let l = end(lo)?;
        let h = match hi {
            Some(hi) => end(hi)?,
            None => f64::INFINITY,
        };
        if *x >= l && *x <= h {
            return Ok(());
        }
        let range = hi.map_or(lo.span, |hi| lo.span.to(hi.span));
        Err(Diagnostic::error(
            "shoal::range::value",
            match hi {
                Some(_) => format!(
                    "`{func}` is defined for `{param}` in {}",
                    self.sources.slice(range)
                ),
                None => format!(
                    "`{func}` is defined for `{param}` ≥ {}",
                    self.sources.slice(range)
                ),
            },
            at,
            "outside that range",
        )
        .with_label(range, "the model's domain")
        .into())
    }

    fn call_user(
        &mut self,
        def: Arc<FnDef>,
        module: usize,
        args: ArgList,
        callee_span: Span,
    ) -> R<Value> {
        let call_span = args.span;
        let mut bound: BTreeMap<String, (Value, Span)> = BTreeMap::new();
        let params: Vec<&str> = def.params.iter().map(|p| p.name.name.as_str()).collect();
        let mut pos = 0;
        for (name, v, s) in args.items {
            let pname = match name {
                Some(n) => {
                    if !params.contains(&n.name.as_str()) {
                        let mut d = Diagnostic::error(
                            "shoal::call::unknown_arg",
                            format!("`{}` has no parameter `{}`", def.name.name, n.name),
                            n.span,
                            "unknown parameter",
                        )
                        .with_label(def.name.span, "defined here");
                        if let Some(sug) = suggest(&n.name, params.iter().copied()) {
                            d = d.with_help(format!("did you mean `{sug}`?"));
                        }
                        return Err(d.into());
                    }
                    n.name
                }
                None => {
                    let Some(p) = params.get(pos) else {
                        return Err(Diagnostic::error(
                            "shoal::call::arity",
                            format!("`{}` takes {} argument(s)", def.name.name, params.len()),
                            s,
                            "one too many",
                        )
                        .into());
                    };
                    pos += 1;
                    p.to_string()
                }
            };
            if bound.contains_key(&pname) {
                return Err(Diagnostic::error(
                    "shoal::call::duplicate_arg",
                    format!("`{pname}` is given twice"),
                    s,
                    "again",
                )
                .into());
            }
            bound.insert(pname, (v, s));
        }
        let denv = self.module_env(module);
        for p in &def.params {
            if !bound.contains_key(&p.name.name) {
                match &p.default {
                    Some(d) => {
                        let v = self.eval(d, &denv)?;
                        bound.insert(p.name.name.clone(), (v, d.span));
                    }
                    None => {
                        return Err(Diagnostic::error(
                            "shoal::call::missing_arg",
                            format!("`{}` needs the argument `{}`", def.name.name, p.name.name),
                            call_span,
                            format!("`{}` is missing", p.name.name),
                        )
                        .with_label(p.name.span, "parameter declared here")
                        .into());
                    }
                }
            }
            if let Some(TypeAnn::Unit(u)) = &p.ty {
                let want = unit_from_expr(u)?.dim;
                let (v, s) = &bound[&p.name.name];
                match v.num_dim() {
                    Some(d) if d == want => {}
                    _ => {
                        return Err(Diagnostic::error(
                            "shoal::unit::mismatch",
                            format!(
                                "`{}` expects {want} for `{}`, found {}",
                                def.name.name,
                                p.name.name,
                                v.type_name()
                            ),
                            *s,
                            format!("this is {}", v.type_name()),
                        )
                        .with_label(u.span, format!("{want} expected here"))
                        .into());
                    }
                }
            }
        }
        for p in &def.params {
            let (v, s) = &bound[&p.name.name];
            self.check_domain(&def.name.name, p, v, *s, &denv)?;
        }
        let vars = bound
            .iter()
            .map(|(k, (v, _))| (k.clone(), v.clone()))
            .collect();
        let scope = Rc::new(Scope {
            vars,
            parent: None,
            module,
        });
        let mut out = self.eval(&def.body, &scope)?;
        if let Value::Record(r) = &mut out {
            r.origin = Some(Box::new(Origin {
                func: Func::User {
                    def: def.clone(),
                    module,
                },
                args: bound,
                call_span: callee_span.to(call_span),
            }));
        }
        Ok(out)
    }

    /// Re-makes a record with one constructor argument changed (layers).
    pub fn remake(&mut self, rec: &Record, arg: &Ident, value: Value, vspan: Span) -> R<Value> {
        let Some(o) = &rec.origin else {
            return Err(Fail::Reported);
        };
        let mut items: Vec<(Option<Ident>, Value, Span)> = Vec::new();
        for (k, (v, s)) in &o.args {
            if *k == arg.name {
                continue;
            }
            items.push((
                Some(Ident {
                    name: k.clone(),
                    span: *s,
                }),
                v.clone(),
                *s,
            ));
        }
        items.push((Some(arg.clone()), value, vspan));
        self.call(
            Value::Func(o.func.clone()),
            ArgList {
                items,
                span: o.call_span,
            },
            o.call_span,
        )
    }
}

/// A unit-mismatch diagnostic with both spans.
pub fn mismatch(what: &str, a: Dim, sa: Span, b: Dim, sb: Span) -> Diagnostic {
    Diagnostic::error(
        "shoal::unit::mismatch",
        format!("{what} have different units: {a} and {b}"),
        sb,
        format!("this is {b}"),
    )
    .with_label(sa, format!("this is {a}"))
}

/// Converts a written unit to a [`units::Unit`], with a diagnostic naming the bad factor.
pub fn unit_from_expr(u: &UnitExpr) -> R<units::Unit> {
    let plain: Vec<(String, i32)> = u.factors.iter().map(|(n, e, _)| (n.clone(), *e)).collect();
    units::combine(&plain).map_err(|e| match e {
        units::UnitError::Unknown(i) => {
            let (name, _, span) = &u.factors[i];
            let mut d = Diagnostic::error(
                "shoal::unit::unknown",
                format!("unknown unit `{name}`"),
                *span,
                "not a unit",
            );
            if let Some(fixed) = bare_exponent(name) {
                d = d.with_help(format!(
                    "did you mean `{fixed}`? (exponents are written with `^`)"
                ));
            } else if let Some(s) = suggest(name, units::names()) {
                d = d.with_help(format!("did you mean `{s}`?"));
            } else {
                d = d.with_help(
                    "known units include nm, um, m, km, mg, kg, s, W, deg, rad, sr, K, degC, %",
                );
            }
            Fail::from(d)
        }
        units::UnitError::Exponent(i) => Fail::from(Diagnostic::error(
            "shoal::unit::exponent",
            format!(
                "a unit's exponents must lie within ±{}",
                units::MAX_EXPONENT
            ),
            u.factors[i].2,
            "exponent out of range",
        )),
        units::UnitError::AffineInCompound(i) => Fail::from(
            Diagnostic::error(
                "shoal::unit::affine",
                "`degC` can only stand alone",
                u.factors[i].2,
                "Celsius is an offset scale",
            )
            .with_help("use K in compound units"),
        ),
    })
}

/// A constant that overflowed or is undefined (`exp(1000)`, `(0 /m) / 0`) is
/// an error where it first arises, before it can reach a scene block or the
/// transport. Formulas are checked where they are sampled on the bands.
fn finite(v: Value, e: &Expr) -> R<Value> {
    let bad = match &v {
        Value::Num(x, _) => (!x.is_finite()).then_some(*x),
        Value::Vector(xs, _) => xs.iter().copied().find(|x| !x.is_finite()),
        Value::Range {
            start, end, step, ..
        } => [*start, *end, step.unwrap_or(1.0)]
            .into_iter()
            .find(|x| !x.is_finite()),
        _ => None,
    };
    match bad {
        None => Ok(v),
        Some(x) => Err(Diagnostic::error(
            "shoal::number::not_finite",
            format!("this value is {x}"),
            e.span,
            if x.is_nan() {
                "undefined (0/0, ∞−∞, …)"
            } else {
                "overflows"
            },
        )
        .with_help("check for a division by zero or an exponent too large")
        .into()),
    }
}

/// Parses ISO 8601 `YYYY-MM-DD[THH:MM[:SS[.f]][Z|±HH[:MM]]]`.
pub fn parse_date(s: &str) -> Option<DateTime> {
    let (date, time) = match s.split_once('T') {
        Some((d, t)) => (d, Some(t)),
        None => (s, None),
    };
    let mut dp = date.split('-');
    let year: i32 = dp.next()?.parse().ok()?;
    let month: u32 = dp.next()?.parse().ok()?;
    let day: u32 = dp.next()?.parse().ok()?;
    let dim = [
        31,
        if year % 4 == 0 && (year % 100 != 0 || year % 400 == 0) {
            29
        } else {
            28
        },
        31,
        30,
        31,
        30,
        31,
        31,
        30,
        31,
        30,
        31,
    ];
    if !(1..=12).contains(&month) || day == 0 || day > dim[month as usize - 1] {
        return None;
    }
    let mut dt = DateTime {
        year,
        month,
        day,
        hour: 0,
        minute: 0,
        second: 0.0,
        offset_min: 0,
    };
    if let Some(t) = time {
        let (clock, zone) = if let Some(c) = t.strip_suffix('Z') {
            (c, None)
        } else if let Some(p) = t.rfind(['+', '-']) {
            (&t[..p], Some(&t[p..]))
        } else {
            (t, None)
        };
        let mut cp = clock.split(':');
        dt.hour = cp.next()?.parse().ok()?;
        dt.minute = cp.next()?.parse().ok()?;
        dt.second = cp.next().map_or(Some(0.0), |x| x.parse().ok())?;
        if dt.hour > 23 || dt.minute > 59 || dt.second >= 61.0 {
            return None;
        }
        if let Some(z) = zone {
            let sign = if z.starts_with('-') { -1 } else { 1 };
            let digits: String = z[1..].chars().filter(char::is_ascii_digit).collect();
            let h: i32 = digits.get(0..2)?.parse().ok()?;
            let m: i32 = digits.get(2..4).map_or(Some(0), |x| x.parse().ok())?;
            if h > 14 || m > 59 {
                return None;
            }
            dt.offset_min = sign * (h * 60 + m);
        }
    }
    Some(dt)
}
