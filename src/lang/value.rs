//! Runtime values of the compile-time evaluator.
//!
//! Checking a Shoal scene *is* evaluating it: every number carries its
//! dimension, so a unit mismatch surfaces as soon as the two quantities meet,
//! with both spans. Formulas of wavelength and depth are [`Field`]s: closures
//! composed from the formula's parts, sampled onto the band grid at lowering.

use super::ast::{FnDef, Ident, TableDef};
use super::diagnostics::Diagnostic;
use super::span::Span;
use super::units::Dim;
use crate::scene::ir;
use std::collections::BTreeMap;
use std::fmt;
use std::sync::Arc;

/// A failure during evaluation: a new diagnostic, or one already recorded
/// (so a broken definition is reported once, not at every use).
#[derive(Debug)]
pub enum Fail {
    New(Box<Diagnostic>),
    Reported,
}

impl From<Diagnostic> for Fail {
    fn from(d: Diagnostic) -> Fail {
        Fail::New(Box::new(d))
    }
}

/// Result of evaluation.
pub type R<T> = Result<T, Fail>;

/// The closure behind a field: value in canonical units at (wavelength m, depth m).
pub type FieldFn = Arc<dyn Fn(f64, f64) -> Result<f64, Box<Diagnostic>> + Send + Sync>;

/// A quantity that varies with wavelength and/or depth.
#[derive(Clone)]
pub struct Field {
    pub dim: Dim,
    pub uses_lambda: bool,
    pub uses_z: bool,
    pub f: FieldFn,
    /// Closure calls one evaluation makes (saturating). Parts are shared,
    /// not copied, so `let b1 = b0 + b0`, `let b2 = b1 + b1`, … builds a
    /// formula of 2ⁿ calls from n lines; the evaluator refuses one over
    /// [`MAX_FIELD_COST`] before it is ever sampled.
    pub cost: u64,
}

/// The most closure calls one evaluation of a formula may make: a flat sum
/// of 50 000 terms makes about 50 000; sampled on every band and depth, a
/// formula at the limit takes seconds, not hours.
pub const MAX_FIELD_COST: u64 = 1_000_000;

impl Field {
    /// Evaluates at wavelength `lambda_m` and depth `z_m`.
    pub fn at(&self, lambda_m: f64, z_m: f64) -> Result<f64, Box<Diagnostic>> {
        (self.f)(lambda_m, z_m)
    }
}

/// A calendar date-time, as written, with its UTC offset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DateTime {
    pub year: i32,
    pub month: u32,
    pub day: u32,
    pub hour: u32,
    pub minute: u32,
    pub second: f64,
    /// Offset from UTC in minutes (0 for `Z` or no zone).
    pub offset_min: i32,
}

impl DateTime {
    /// The same instant in UTC (offset 0), with day, month and year rollover.
    pub fn to_utc(&self) -> crate::optics::sun::UtcDateTime {
        // Days from the civil date (H. Hinnant's algorithm), exact for the proleptic Gregorian calendar.
        let days_from_civil = |y: i64, m: i64, d: i64| {
            let y = if m <= 2 { y - 1 } else { y };
            let era = y.div_euclid(400);
            let yoe = y - era * 400;
            let doy = (153 * (m + if m > 2 { -3 } else { 9 }) + 2) / 5 + d - 1;
            let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
            era * 146_097 + doe - 719_468
        };
        let minutes = days_from_civil(self.year as i64, self.month as i64, self.day as i64) * 1440
            + self.hour as i64 * 60
            + self.minute as i64
            - self.offset_min as i64;
        let (days, mins) = (minutes.div_euclid(1440), minutes.rem_euclid(1440));
        let z = days + 719_468;
        let era = z.div_euclid(146_097);
        let doe = z - era * 146_097;
        let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
        let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
        let mp = (5 * doy + 2) / 153;
        let day = doy - (153 * mp + 2) / 5 + 1;
        let month = if mp < 10 { mp + 3 } else { mp - 9 };
        let year = yoe + era * 400 + i64::from(month <= 2);
        crate::optics::sun::UtcDateTime {
            year: year as i32,
            month: month as u32,
            day: day as u32,
            hour: (mins / 60) as u32,
            minute: (mins % 60) as u32,
            second: self.second,
        }
    }
}

impl fmt::Display for DateTime {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}",
            self.year, self.month, self.day, self.hour, self.minute, self.second as u32
        )?;
        if self.offset_min == 0 {
            write!(f, "Z")
        } else {
            let s = if self.offset_min < 0 { '-' } else { '+' };
            write!(
                f,
                "{s}{:02}:{:02}",
                self.offset_min.abs() / 60,
                self.offset_min.abs() % 60
            )
        }
    }
}

/// A table evaluated from a `table` item: x values and columns, canonical units.
#[derive(Debug)]
pub struct Table {
    pub def: Arc<TableDef>,
    /// Module-qualified name for messages.
    pub qualified: String,
    pub x_dim: Dim,
    /// Unit scale of x, to print ranges back in the written unit.
    pub x_scale: f64,
    pub x: Vec<f64>,
    /// (name, dim, values)
    pub columns: Vec<(String, Dim, Vec<f64>)>,
}

/// What a function value refers to.
#[derive(Clone)]
pub enum Func {
    Builtin(&'static super::builtins::Builtin),
    User { def: Arc<FnDef>, module: usize },
}

impl Func {
    /// The function's name.
    pub fn name(&self) -> &str {
        match self {
            Func::Builtin(b) => b.name,
            Func::User { def, .. } => &def.name.name,
        }
    }
}

/// How a record was made, so a layer can re-make it with one argument changed
/// (`layer 0 m .. 2 m { phyto.chl = 4 mg/m^3 }`).
#[derive(Clone)]
pub struct Origin {
    pub func: Func,
    pub args: BTreeMap<String, (Value, Span)>,
    pub call_span: Span,
}

/// One field of a record: its value, and where its name and value were written.
#[derive(Clone)]
pub struct RecField {
    pub value: Value,
    pub name_span: Span,
    pub value_span: Span,
}

/// A record: a typed record (`camera { .. }`) or a plain one (`{ a = 1 }`).
#[derive(Clone)]
pub struct Record {
    pub kind: Option<Ident>,
    pub fields: BTreeMap<String, RecField>,
    pub origin: Option<Box<Origin>>,
    pub span: Span,
}

impl Record {
    /// The kind name, or "" for a plain record.
    pub fn kind_name(&self) -> &str {
        self.kind.as_ref().map_or("", |k| k.name.as_str())
    }
}

/// A value.
#[derive(Clone)]
pub enum Value {
    /// A constant quantity, canonical units.
    Num(f64, Dim),
    /// A formula of λ and/or z.
    Field(Field),
    Text(String),
    Date(DateTime),
    /// A 2- or 3-vector with one dimension.
    Vector(Vec<f64>, Dim),
    List(Vec<(Value, Span)>),
    Range {
        start: f64,
        end: f64,
        step: Option<f64>,
        dim: Dim,
    },
    Pair(Box<Value>, Box<Value>),
    Record(Record),
    Phase(ir::Phase),
    Func(Func),
    Table(Arc<Table>),
    /// One column of a table, usable as a function of its x.
    Column(Arc<Table>, usize),
    /// A loaded module.
    Module(usize),
    /// A namespace of modules (`std`, `std.data`).
    Namespace(String),
    /// A bare word with a fixed meaning (`Ed`, `standard`, `uniform`).
    Keyword(&'static str),
}

impl Value {
    /// A one-line description of the value's type, for messages.
    pub fn type_name(&self) -> String {
        match self {
            Value::Num(_, d) => format!("a quantity in {d}"),
            Value::Field(f) => {
                let of = match (f.uses_lambda, f.uses_z) {
                    (true, true) => "λ and z",
                    (true, false) => "λ",
                    _ => "z",
                };
                format!("a formula of {of} in {}", f.dim)
            }
            Value::Text(_) => "text".into(),
            Value::Date(_) => "a date".into(),
            Value::Vector(v, d) => format!("a {}-vector in {d}", v.len()),
            Value::List(_) => "a list".into(),
            Value::Range { dim, .. } => format!("a range in {dim}"),
            Value::Pair(..) => "a pair `a x b`".into(),
            Value::Record(r) if r.kind.is_some() => format!("a `{}` record", r.kind_name()),
            Value::Record(_) => "a record".into(),
            Value::Phase(_) => "a phase function".into(),
            Value::Func(f) => format!("the function `{}`", f.name()),
            Value::Table(t) => format!("the table `{}`", t.qualified),
            Value::Column(t, i) => {
                format!("the table column `{}.{}`", t.qualified, t.columns[*i].0)
            }
            Value::Module(_) => "a module".into(),
            Value::Namespace(n) => format!("the module namespace `{n}`"),
            Value::Keyword(k) => format!("the word `{k}`"),
        }
    }

    /// The dimension of a numeric value (constant or formula).
    pub fn num_dim(&self) -> Option<Dim> {
        match self {
            Value::Num(_, d) => Some(*d),
            Value::Field(f) => Some(f.dim),
            Value::Column(t, i) => Some(t.columns[*i].1),
            _ => None,
        }
    }

    /// True when two values have the same type, for `--set` checks: numbers
    /// and formulas of the same dimension are interchangeable.
    pub fn same_type(&self, other: &Value) -> bool {
        use Value::*;
        match (self, other) {
            (a, b) if a.num_dim().is_some() && b.num_dim().is_some() => a.num_dim() == b.num_dim(),
            (List(a), List(b)) => match (a.first(), b.first()) {
                (Some(x), Some(y)) => x.0.same_type(&y.0),
                _ => true,
            },
            (List(a), Range { .. }) | (Range { .. }, List(a)) => {
                a.first().is_none_or(|x| x.0.num_dim().is_some())
            }
            (Range { dim: a, .. }, Range { dim: b, .. }) => a == b,
            (Vector(a, d), Vector(b, e)) => a.len() == b.len() && d == e,
            (Record(a), Record(b)) => a.kind_name() == b.kind_name(),
            (Text(_), Text(_))
            | (Date(_), Date(_))
            | (Phase(_), Phase(_))
            | (Pair(..), Pair(..)) => true,
            (Keyword(a), Keyword(b)) => {
                super::builtins::keyword_group(a) == super::builtins::keyword_group(b)
            }
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::DateTime;

    fn dt(year: i32, month: u32, day: u32, hour: u32, minute: u32, offset_min: i32) -> DateTime {
        DateTime {
            year,
            month,
            day,
            hour,
            minute,
            second: 0.0,
            offset_min,
        }
    }

    /// Offsets across a leap day and a year end, worked by hand.
    #[test]
    fn utc_conversion_rolls_days_months_and_years() {
        let u = dt(2024, 3, 1, 1, 30, 180).to_utc(); // 01:30+03:00 → 2024-02-29 22:30Z
        assert_eq!(
            (u.year, u.month, u.day, u.hour, u.minute),
            (2024, 2, 29, 22, 30)
        );
        let u = dt(2023, 12, 31, 20, 0, -480).to_utc(); // 20:00-08:00 → 2024-01-01 04:00Z
        assert_eq!(
            (u.year, u.month, u.day, u.hour, u.minute),
            (2024, 1, 1, 4, 0)
        );
        let u = dt(2006, 7, 15, 14, 30, 0).to_utc();
        assert_eq!(
            (u.year, u.month, u.day, u.hour, u.minute),
            (2006, 7, 15, 14, 30)
        );
    }
}
