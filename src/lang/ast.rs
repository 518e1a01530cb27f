//! The syntax tree of a Shoal file, as parsed, before names are resolved.

use super::span::Span;
use std::sync::Arc;

/// An identifier with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// One parsed file.
#[derive(Clone, Debug)]
pub struct Module {
    pub items: Vec<Item>,
}

/// What an `import` names.
#[derive(Clone, Debug)]
pub enum ImportTarget {
    /// `import std.water`
    Std(Vec<Ident>),
    /// `import "path/file.shoal"`
    File(String, Span),
}

/// A top-level item.
#[derive(Clone, Debug)]
pub enum Item {
    Import {
        target: ImportTarget,
        alias: Option<Ident>,
        span: Span,
    },
    Param {
        name: Ident,
        value: Expr,
        span: Span,
    },
    Let {
        name: Ident,
        vars: Vec<Ident>,
        value: Expr,
        span: Span,
    },
    Fn(Arc<FnDef>),
    Table(Arc<TableDef>),
    /// A scene block: `sun { .. }`, `medium NAME { .. }`, `bands EXPR`,
    /// `sensor NAME = EXPR`, ...
    Block(Block),
}

/// The kind of a scene block, from its keyword.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BlockKind {
    Bands,
    Sun,
    Moon,
    Sky,
    Surface,
    Medium,
    Bottom,
    Object,
    Lamp,
    Sensor,
    Render,
    Sweep,
}

impl BlockKind {
    /// The keyword that opens the block.
    pub fn keyword(self) -> &'static str {
        match self {
            BlockKind::Bands => "bands",
            BlockKind::Sun => "sun",
            BlockKind::Moon => "moon",
            BlockKind::Sky => "sky",
            BlockKind::Surface => "surface",
            BlockKind::Medium => "medium",
            BlockKind::Bottom => "bottom",
            BlockKind::Object => "object",
            BlockKind::Lamp => "lamp",
            BlockKind::Sensor => "sensor",
            BlockKind::Render => "render",
            BlockKind::Sweep => "sweep",
        }
    }
}

/// A scene block.
#[derive(Clone, Debug)]
pub struct Block {
    pub kind: BlockKind,
    pub keyword_span: Span,
    pub name: Option<Ident>,
    /// For `bands EXPR`, `sensor NAME = EXPR`, `object NAME = EXPR`.
    pub value: Option<Expr>,
    /// For blocks with braces.
    pub body: Option<Body>,
    pub span: Span,
}

/// `{ stmt* }`
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    pub stmts: Vec<Stmt>,
    pub span: Span,
}

/// A statement inside a block body.
#[derive(Clone, Debug, PartialEq)]
pub enum Stmt {
    /// `path(vars) = value`
    Field {
        path: Vec<Ident>,
        vars: Vec<Ident>,
        value: Expr,
        span: Span,
    },
    /// `constituent NAME = EXPR` or `constituent NAME { .. }`
    Constituent {
        name: Ident,
        value: Expr,
        span: Span,
    },
    /// `layer RANGE { .. }`
    Layer { range: Expr, body: Body, span: Span },
}

impl Stmt {
    /// The span of the whole statement.
    pub fn span(&self) -> Span {
        match self {
            Stmt::Field { span, .. }
            | Stmt::Constituent { span, .. }
            | Stmt::Layer { span, .. } => *span,
        }
    }
}

/// A parameter of a user function.
#[derive(Clone, Debug, PartialEq)]
pub struct FnParam {
    pub name: Ident,
    /// A unit annotation (`a440: 1/m`) or a type name (`phase: Phase`).
    pub ty: Option<TypeAnn>,
    /// `in LO .. HI` (or `in LO ..`, no upper end): the closed range of
    /// constant values the function's model is defined for, checked at
    /// every call.
    pub domain: Option<(Expr, Option<Expr>)>,
    pub default: Option<Expr>,
}

/// A type annotation on a function parameter.
#[derive(Clone, Debug, PartialEq)]
pub enum TypeAnn {
    Unit(UnitExpr),
    Named(Ident),
}

/// `fn NAME(params) = body`
#[derive(Clone, Debug, PartialEq)]
pub struct FnDef {
    pub name: Ident,
    pub params: Vec<FnParam>,
    pub body: Expr,
    pub span: Span,
}

/// One column of a table: name and unit.
#[derive(Clone, Debug, PartialEq)]
pub struct TableCol {
    pub name: Ident,
    pub unit: UnitExpr,
}

/// `table NAME(x: unit) -> (y: unit, ..) { numbers }`
#[derive(Clone, Debug, PartialEq)]
pub struct TableDef {
    pub name: Ident,
    pub x: TableCol,
    pub columns: Vec<TableCol>,
    /// Cells in row-major order, with spans for diagnostics.
    pub cells: Vec<(f64, Span)>,
    pub span: Span,
}

/// A unit as written: factors with integer exponents.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct UnitExpr {
    /// (unit name, exponent, span of the name)
    pub factors: Vec<(String, i32, Span)>,
    pub span: Span,
}

/// Binary operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
}

impl BinOp {
    /// The operator as written.
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Pow => "^",
        }
    }
}

/// A call argument, positional or named.
#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    pub name: Option<Ident>,
    pub value: Expr,
}

/// An expression.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

/// The forms of expression.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A number with an optional unit.
    Number {
        value: f64,
        unit: Option<UnitExpr>,
    },
    Str(String),
    /// ISO 8601 text, validated when evaluated.
    Date(String),
    Name(Ident),
    Member {
        base: Box<Expr>,
        field: Ident,
    },
    Call {
        callee: Box<Expr>,
        args: Vec<Arg>,
    },
    Neg(Box<Expr>),
    Binary {
        op: BinOp,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    /// Three or more operands joined by left-associative operators of one
    /// precedence (`a + b - c + d`, `a * b / c`), evaluated left to right
    /// like nested [`ExprKind::Binary`]s. Kept flat so that a long sum is one
    /// level deep: every walk over the tree is bounded by its depth.
    Chain {
        first: Box<Expr>,
        rest: Vec<(BinOp, Expr)>,
    },
    /// `( a, b, c )` with two or more elements: a vector.
    Tuple(Vec<Expr>),
    List(Vec<Expr>),
    /// `{ a = 1, b = 2 }`
    Record(Vec<(Ident, Expr)>),
    /// `camera { .. }`
    TypedRecord {
        kind: Ident,
        body: Body,
    },
    /// `a .. b step c`
    Range {
        start: Box<Expr>,
        end: Box<Expr>,
        step: Option<Box<Expr>>,
    },
    /// `256 x 256`
    Pair(Box<Expr>, Box<Expr>),
    /// `(λ, z) => expr`
    Lambda {
        vars: Vec<Ident>,
        body: Box<Expr>,
    },
}

impl Expr {
    /// The direct sub-expressions, including those in a typed record's body.
    /// One list serves the depth check and the iterative drop of refused trees.
    pub fn children_mut(&mut self) -> Vec<&mut Expr> {
        match &mut self.kind {
            ExprKind::Number { .. } | ExprKind::Str(_) | ExprKind::Date(_) | ExprKind::Name(_) => {
                Vec::new()
            }
            ExprKind::Member { base, .. } | ExprKind::Neg(base) => vec![&mut **base],
            ExprKind::Call { callee, args } => std::iter::once(&mut **callee)
                .chain(args.iter_mut().map(|a| &mut a.value))
                .collect(),
            ExprKind::Binary { lhs, rhs, .. } | ExprKind::Pair(lhs, rhs) => {
                vec![&mut **lhs, &mut **rhs]
            }
            ExprKind::Chain { first, rest } => std::iter::once(&mut **first)
                .chain(rest.iter_mut().map(|(_, x)| x))
                .collect(),
            ExprKind::Tuple(xs) | ExprKind::List(xs) => xs.iter_mut().collect(),
            ExprKind::Record(fs) => fs.iter_mut().map(|(_, x)| x).collect(),
            ExprKind::TypedRecord { body, .. } => body.exprs_mut(),
            ExprKind::Range { start, end, step } => {
                let mut v = vec![&mut **start, &mut **end];
                v.extend(step.as_deref_mut());
                v
            }
            ExprKind::Lambda { body, .. } => vec![&mut **body],
        }
    }
}

impl Body {
    /// The expressions of the body's statements (not recursing into them).
    pub fn exprs_mut(&mut self) -> Vec<&mut Expr> {
        let mut out = Vec::new();
        for s in &mut self.stmts {
            match s {
                Stmt::Field { value, .. } | Stmt::Constituent { value, .. } => out.push(value),
                Stmt::Layer { range, body, .. } => {
                    out.push(range);
                    out.extend(body.exprs_mut());
                }
            }
        }
        out
    }
}

impl Item {
    /// The item's own expressions (a function's body, defaults and domain
    /// ends; a block's value and statements). A function already shared
    /// (never the case while parsing) yields nothing.
    pub fn exprs_mut(&mut self) -> Vec<&mut Expr> {
        match self {
            Item::Param { value, .. } | Item::Let { value, .. } => vec![value],
            Item::Fn(def) => match Arc::get_mut(def) {
                Some(def) => {
                    let mut out = vec![&mut def.body];
                    for p in &mut def.params {
                        out.extend(p.default.as_mut());
                        if let Some((lo, hi)) = &mut p.domain {
                            out.push(lo);
                            out.extend(hi.as_mut());
                        }
                    }
                    out
                }
                None => Vec::new(),
            },
            Item::Import { .. } | Item::Table(_) => Vec::new(),
            Item::Block(b) => {
                let mut out: Vec<&mut Expr> = b.value.as_mut().into_iter().collect();
                if let Some(body) = &mut b.body {
                    out.extend(body.exprs_mut());
                }
                out
            }
        }
    }
}
