//! Parsing: source text → [`crate::lang::ast::Module`], with syntax errors as diagnostics.
//!
//! The grammar lives in `grammar/shoal.pest`; this file turns pest's pairs into
//! the syntax tree and pest's errors into plain-language messages.

use super::ast::*;
use super::diagnostics::{Diagnostic, suggest};
use super::span::{FileId, Span};
use pest::Parser as _;
use pest::iterators::Pair;
use std::sync::Arc;

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/shoal.pest"]
struct ShoalParser;

/// The one nesting limit of the language: brackets, expression depth (a
/// chain of unary minuses, powers, calls `f()()`, members `a.b.c`, formulas
/// `(x) => (y) => …`) and evaluation depth (calls inside calls). It keeps every
/// recursive walk — pest's descent, evaluation, formula closures, drop — far
/// from the stack's end, even on a 2 MB worker thread. A flat sum or product
/// of any length is one level (see [`ExprKind::Chain`]).
pub const MAX_DEPTH: usize = 256;

/// The largest Shoal source file parsed, bytes. Parsing takes about 75
/// bytes of memory per byte of source (a file of 3 million one-line
/// definitions, 40 MB, took 3 GB), so the limit keeps a check under ~1 GB;
/// the std library's largest table is 43 kB.
pub const MAX_SOURCE_BYTES: usize = 16 << 20;

/// Parses a whole file.
pub fn parse_module(text: &str, file: FileId) -> Result<Module, Diagnostic> {
    if text.len() > MAX_SOURCE_BYTES {
        return Err(Diagnostic::error(
            "shoal::syntax::too_large",
            format!(
                "this file is {} MiB; a Shoal source may be at most {} MiB",
                text.len() >> 20,
                MAX_SOURCE_BYTES >> 20
            ),
            Span::new(file, 0, 0),
            "this file",
        )
        .with_help(
            "put large data in a bathymetry grid or a mesh file, or split the tables over imports",
        ));
    }
    check_nesting(text, file)?;
    let mut pairs =
        ShoalParser::parse(Rule::file, text).map_err(|e| syntax_error(e, text, file))?;
    let root = pairs.next().expect("file rule");
    let b = Builder { file };
    let mut items: Vec<Item> = root
        .into_inner()
        .filter(|p| p.as_rule() != Rule::EOI)
        .map(|p| b.item(p))
        .collect();
    if let Some(at) = refuse_too_deep(&mut items) {
        return Err(too_deep_error(one_char(text, file, at)));
    }
    Ok(Module { items })
}

/// The span of the character at byte `pos` (empty at the end): a label one
/// byte wide would end inside a `λ`.
fn one_char(text: &str, file: FileId, pos: usize) -> Span {
    let mut p = pos.min(text.len());
    while !text.is_char_boundary(p) {
        p -= 1;
    }
    let len = text[p..].chars().next().map_or(0, char::len_utf8);
    Span::new(file, p, p + len)
}

/// Where the items nest past [`MAX_DEPTH`] (a byte offset), with their
/// expressions taken apart so that dropping them is safe; None when they
/// are within the limit.
fn refuse_too_deep(items: &mut [Item]) -> Option<usize> {
    let at = too_deep(items.iter_mut().flat_map(Item::exprs_mut).collect())?;
    dismantle(items.iter_mut().flat_map(Item::exprs_mut).collect());
    Some(at.start)
}

/// The first point (in a depth-first walk, without recursion) that lies more
/// than [`MAX_DEPTH`] levels below the roots.
fn too_deep(roots: Vec<&mut Expr>) -> Option<Span> {
    let mut stack: Vec<(&mut Expr, usize)> = roots.into_iter().map(|e| (e, 1)).collect();
    while let Some((e, depth)) = stack.pop() {
        if depth > MAX_DEPTH {
            return Some(e.span);
        }
        stack.extend(e.children_mut().into_iter().map(|c| (c, depth + 1)));
    }
    None
}

/// Takes a refused tree apart level by level, so that dropping it cannot
/// recurse as deep as it is.
fn dismantle(roots: Vec<&mut Expr>) {
    let hollow = || Expr {
        kind: ExprKind::Number {
            value: 0.0,
            unit: None,
        },
        span: Span::default(),
    };
    let mut owned: Vec<Expr> = roots
        .into_iter()
        .map(|e| std::mem::replace(e, hollow()))
        .collect();
    while let Some(mut e) = owned.pop() {
        owned.extend(
            e.children_mut()
                .into_iter()
                .map(|c| std::mem::replace(c, hollow())),
        );
    }
}

fn too_deep_error(at: Span) -> Diagnostic {
    Diagnostic::error(
        "shoal::syntax::too_deep",
        format!("this expression is nested more than {MAX_DEPTH} levels deep"),
        at,
        "too deep from here on",
    )
    .with_help(
        "split it with `let` definitions; long sums and products are fine, \
         but chains of `-`, `^`, calls or `.` each add a level",
    )
}

/// Parses a lone expression (a `--set` override value).
pub fn parse_expr(text: &str, file: FileId) -> Result<Expr, Diagnostic> {
    check_nesting(text, file)?;
    // Parse as the value of a param so the same rules apply.
    let wrapped = format!("param __override = {text}");
    let offset = "param __override = ".len();
    let shifted = FileId(file.0);
    let mut pairs = ShoalParser::parse(Rule::file, &wrapped).map_err(|e| {
        let mut d = syntax_error(e, &wrapped, shifted);
        for l in &mut d.labels {
            l.span.start = l.span.start.saturating_sub(offset).min(text.len());
            l.span.end = l
                .span
                .end
                .saturating_sub(offset)
                .min(text.len())
                .max(l.span.start);
        }
        d
    })?;
    let root = pairs.next().expect("file rule");
    let b = Builder { file };
    let mut items: Vec<Item> = root
        .into_inner()
        .filter(|p| p.as_rule() != Rule::EOI)
        .map(|p| b.item(p))
        .collect();
    if let Some(at) = refuse_too_deep(&mut items) {
        return Err(too_deep_error(one_char(
            text,
            file,
            at.saturating_sub(offset),
        )));
    }
    match items.pop() {
        Some(Item::Param { mut value, .. }) if items.is_empty() => {
            shift_expr(&mut value, offset);
            Ok(value)
        }
        _ => Err(Diagnostic::error(
            "shoal::syntax::override",
            "an override value must be a single expression",
            Span::new(file, 0, text.len()),
            "not one expression",
        )),
    }
}

/// Rejects absurd bracket nesting before the recursive descent sees it.
fn check_nesting(text: &str, file: FileId) -> Result<(), Diagnostic> {
    match lexical(text).too_deep {
        None => Ok(()),
        Some(i) => Err(Diagnostic::error(
            "shoal::syntax::too_deep",
            format!("brackets nested more than {MAX_DEPTH} deep"),
            Span::new(file, i, i + 1),
            "too deep",
        )
        .with_help("flatten the expression with `let` definitions")),
    }
}

/// [`shift_expr`] for a block body (`detector { .. }` in an override).
fn shift_body(b: &mut Body, o: usize) {
    let sh = |s: &mut Span| {
        s.start = s.start.saturating_sub(o);
        s.end = s.end.saturating_sub(o);
    };
    sh(&mut b.span);
    for st in &mut b.stmts {
        match st {
            Stmt::Field {
                path,
                vars,
                value,
                span,
            } => {
                path.iter_mut()
                    .chain(vars.iter_mut())
                    .for_each(|i| sh(&mut i.span));
                shift_expr(value, o);
                sh(span);
            }
            Stmt::Constituent { name, value, span } => {
                sh(&mut name.span);
                shift_expr(value, o);
                sh(span);
            }
            Stmt::Layer { range, body, span } => {
                shift_expr(range, o);
                shift_body(body, o);
                sh(span);
            }
        }
    }
}

fn shift_expr(e: &mut Expr, offset: usize) {
    fn sh(s: &mut Span, o: usize) {
        s.start = s.start.saturating_sub(o);
        s.end = s.end.saturating_sub(o);
    }
    sh(&mut e.span, offset);
    match &mut e.kind {
        ExprKind::Number { unit: Some(u), .. } => {
            sh(&mut u.span, offset);
            for f in &mut u.factors {
                sh(&mut f.2, offset);
            }
        }
        ExprKind::Number { .. } | ExprKind::Str(_) | ExprKind::Date(_) => {}
        ExprKind::Name(i) => sh(&mut i.span, offset),
        ExprKind::Member { base, field } => {
            shift_expr(base, offset);
            sh(&mut field.span, offset);
        }
        ExprKind::Call { callee, args } => {
            shift_expr(callee, offset);
            for a in args {
                if let Some(n) = &mut a.name {
                    sh(&mut n.span, offset);
                }
                shift_expr(&mut a.value, offset);
            }
        }
        ExprKind::Neg(x) => shift_expr(x, offset),
        ExprKind::Binary { lhs, rhs, .. } => {
            shift_expr(lhs, offset);
            shift_expr(rhs, offset);
        }
        ExprKind::Chain { first, rest } => {
            shift_expr(first, offset);
            rest.iter_mut().for_each(|(_, x)| shift_expr(x, offset));
        }
        ExprKind::Tuple(xs) | ExprKind::List(xs) => {
            xs.iter_mut().for_each(|x| shift_expr(x, offset))
        }
        ExprKind::Record(fs) => {
            for (n, x) in fs {
                sh(&mut n.span, offset);
                shift_expr(x, offset);
            }
        }
        ExprKind::TypedRecord { kind, body } => {
            sh(&mut kind.span, offset);
            shift_body(body, offset);
        }
        ExprKind::Range { start, end, step } => {
            shift_expr(start, offset);
            shift_expr(end, offset);
            if let Some(s) = step {
                shift_expr(s, offset);
            }
        }
        ExprKind::Pair(a, b) => {
            shift_expr(a, offset);
            shift_expr(b, offset);
        }
        ExprKind::Lambda { vars, body } => {
            for v in vars {
                sh(&mut v.span, offset);
            }
            shift_expr(body, offset);
        }
    }
}

const BLOCK_WORDS: [&str; 16] = [
    "import", "param", "let", "fn", "table", "bands", "sun", "moon", "sky", "surface", "medium",
    "bottom", "object", "lamp", "sensor", "render",
];

/// How deeply formulas and brackets nest just before byte `pos`: each
/// open bracket is a level and so is each `=>` (a formula's body nests
/// inside it) until its bracket closes or, outside brackets, a new line
/// begins. Only for naming a failed parse: the parser's own recursion gives
/// out on formulas nested some 13 000 deep ("unexpected `x`"), long after
/// [`MAX_DEPTH`].
fn nesting_before(text: &str, pos: usize) -> usize {
    let mut arrows = vec![0usize];
    let b = text.as_bytes();
    for (i, c) in b[..pos.min(b.len())].iter().enumerate() {
        match c {
            b'(' | b'[' | b'{' => arrows.push(0),
            b')' | b']' | b'}' if arrows.len() > 1 => {
                arrows.pop();
            }
            b'\n' if arrows.len() == 1 => arrows[0] = 0,
            b'>' if i > 0 && b[i - 1] == b'=' => {
                if let Some(a) = arrows.last_mut() {
                    *a += 1;
                }
            }
            _ => {}
        }
    }
    arrows.len() - 1 + arrows.iter().sum::<usize>()
}

/// Turns a pest error into a diagnostic a scientist can act on.
fn syntax_error(e: pest::error::Error<Rule>, text: &str, file: FileId) -> Diagnostic {
    let pos = match e.location {
        pest::error::InputLocation::Pos(p) => p,
        pest::error::InputLocation::Span((s, _)) => s,
    };
    if nesting_before(text, pos) > MAX_DEPTH {
        return too_deep_error(one_char(text, file, pos));
    }
    let pos = match e.location {
        pest::error::InputLocation::Pos(p) => p,
        pest::error::InputLocation::Span((s, _)) => s,
    };
    let (expected, _unexpected) = match &e.variant {
        pest::error::ErrorVariant::ParsingError {
            positives,
            negatives,
        } => (positives.clone(), negatives.clone()),
        pest::error::ErrorVariant::CustomError { .. } => (vec![], vec![]),
    };
    let rest = &text[pos.min(text.len())..];
    let word: String = rest
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect();
    let found = describe_found(rest);
    let end = pos
        + rest.chars().next().map_or(0, |c| {
            if word.is_empty() {
                c.len_utf8()
            } else {
                word.len()
            }
        });
    let span = Span::new(file, pos, end.max(pos));

    // A top-level word that is not a block keyword: the commonest slip.
    let at_item_start = expected
        .iter()
        .any(|r| matches!(r, Rule::file | Rule::EOI | Rule::kw_import | Rule::kw_sun));
    if at_item_start && !word.is_empty() {
        let mut d = Diagnostic::error(
            "shoal::syntax::unknown_block",
            format!("`{word}` does not start a block"),
            span,
            "expected a block keyword",
        );
        d = match suggest(&word, BLOCK_WORDS) {
            Some(s) => d.with_help(format!("did you mean `{s}`?")),
            None => d.with_help(format!("a scene is made of: {}", BLOCK_WORDS.join(", "))),
        };
        return d;
    }
    let lex = lexical(text);
    if let Some(open) = lex.open_comment {
        return Diagnostic::error(
            "shoal::syntax::unclosed_comment",
            "this comment is never closed",
            Span::new(file, open, open + 2),
            "opened here",
        )
        .with_help("close it with `*/` (or use `//` for a comment to the end of the line)");
    }
    if let Some(open) = lex.open_string.filter(|&o| o <= pos) {
        return Diagnostic::error(
            "shoal::syntax::unclosed_string",
            "this string is never closed",
            Span::new(file, open, open + 1),
            "opened here",
        )
        .with_help("a string ends with `\"` on the same line");
    }
    if rest.is_empty()
        && let Some(open) = lex.open_bracket
    {
        return Diagnostic::error(
            "shoal::syntax::unclosed",
            format!("`{}` is never closed", &text[open..open + 1]),
            Span::new(file, open, open + 1),
            "opened here",
        )
        .with_label(span, "the file ends here");
    }
    let mut names: Vec<&str> = expected.iter().filter_map(|r| describe_rule(*r)).collect();
    names.sort();
    names.dedup();
    let message = if names.is_empty() {
        format!("unexpected {found}")
    } else {
        format!("expected {}, found {found}", join_or(&names))
    };
    let mut d = Diagnostic::error("shoal::syntax::unexpected", message, span, "here");
    if rest.starts_with('=') && names.contains(&"an expression") {
        d = d.with_help("a value is missing before `=`, or a statement above is incomplete");
    } else if rest.starts_with(',') && expected.contains(&Rule::field_stmt) {
        d = d.with_help("statements in a block are not separated by commas");
    }
    d
}

fn describe_found(rest: &str) -> String {
    match rest.chars().next() {
        None => "the end of the file".to_string(),
        Some(c) if c.is_alphanumeric() || c == '_' => {
            let w: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            format!("`{w}`")
        }
        Some('\n') => "the end of the line".to_string(),
        Some(c) => format!("`{c}`"),
    }
}

/// What a lexical pass sees that the grammar reports badly: the innermost
/// bracket still open at the end, brackets nested past [`MAX_DEPTH`], and a
/// comment or string never closed (pest says "found `/`"). Brackets inside
/// comments and strings do not count.
#[derive(Default)]
struct Lexical {
    open_bracket: Option<usize>,
    too_deep: Option<usize>,
    open_comment: Option<usize>,
    open_string: Option<usize>,
}

fn lexical(text: &str) -> Lexical {
    let mut out = Lexical::default();
    let mut stack = Vec::new();
    let bytes = text.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        let next = bytes.get(i + 1).copied();
        match c {
            b'/' if next == Some(b'/') => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if next == Some(b'*') => match text[i + 2..].find("*/") {
                Some(k) => i += k + 3,
                None => {
                    out.open_comment = Some(i);
                    break;
                }
            },
            b'"' => {
                let start = i;
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' && bytes[i] != b'\n' {
                    i += if bytes[i] == b'\\' { 2 } else { 1 };
                }
                if i >= bytes.len() || bytes[i] == b'\n' {
                    out.open_string.get_or_insert(start);
                }
            }
            b'(' | b'[' | b'{' => {
                stack.push(i);
                if stack.len() > MAX_DEPTH && out.too_deep.is_none() {
                    out.too_deep = Some(i);
                }
            }
            b')' | b']' | b'}' => {
                stack.pop();
            }
            _ => {}
        }
        i += 1;
    }
    out.open_bracket = stack.last().copied();
    out
}

fn join_or(names: &[&str]) -> String {
    match names {
        [] => String::new(),
        [a] => a.to_string(),
        [rest @ .., last] => format!("{} or {last}", rest.join(", ")),
    }
}

fn describe_rule(r: Rule) -> Option<&'static str> {
    Some(match r {
        Rule::expr | Rule::arith | Rule::postfix_expr | Rule::quantity | Rule::number_lit => {
            "an expression"
        }
        Rule::ident | Rule::name => "a name",
        Rule::string => "a string",
        Rule::body => "`{`",
        Rule::field_stmt | Rule::field_path | Rule::constituent_stmt | Rule::layer_stmt => {
            "a statement"
        }
        Rule::kw_import
        | Rule::kw_param
        | Rule::kw_let
        | Rule::kw_fn
        | Rule::kw_table
        | Rule::kw_bands => "a block keyword",
        Rule::kw_sun
        | Rule::kw_moon
        | Rule::kw_sky
        | Rule::kw_surface
        | Rule::kw_medium
        | Rule::kw_bottom => "a block keyword",
        Rule::kw_object | Rule::kw_lamp | Rule::kw_sensor | Rule::kw_render => "a block keyword",
        Rule::EOI => "the end of the file",
        Rule::table_cell => "a number",
        Rule::table_col => "a column `name: unit`",
        Rule::unit_ann | Rule::unit_atom | Rule::known_unit_atom => "a unit",
        Rule::fn_param => "a parameter",
        Rule::arg => "an argument",
        Rule::typed_record => "a record",
        Rule::module_path => "a module path",
        Rule::formula_vars => "`(`",
        Rule::call_args | Rule::tuple_or_paren => "`(`",
        Rule::range_tail => "`..`",
        Rule::kw_step => "`step`",
        Rule::kw_x => "`x`",
        Rule::kw_as => "`as`",
        _ => return None,
    })
}

struct Builder {
    file: FileId,
}

impl Builder {
    fn span(&self, p: &Pair<Rule>) -> Span {
        let s = p.as_span();
        Span::new(self.file, s.start(), s.end())
    }

    fn ident(&self, p: Pair<Rule>) -> Ident {
        Ident {
            name: p.as_str().to_string(),
            span: self.span(&p),
        }
    }

    fn item(&self, p: Pair<Rule>) -> Item {
        let span = self.span(&p);
        let rule = p.as_rule();
        let mut inner = p.into_inner();
        let kw = inner.next().expect("keyword");
        let kw_span = self.span(&kw);
        match rule {
            Rule::import_item => {
                let t = inner.next().expect("import target");
                let target = match t.as_rule() {
                    Rule::string => {
                        ImportTarget::File(unescape(t.clone().into_inner().as_str()), self.span(&t))
                    }
                    _ => ImportTarget::Std(t.into_inner().map(|i| self.ident(i)).collect()),
                };
                let alias = inner
                    .find(|x| x.as_rule() == Rule::ident)
                    .map(|i| self.ident(i));
                Item::Import {
                    target,
                    alias,
                    span,
                }
            }
            Rule::param_item => {
                let name = self.ident(inner.next().unwrap());
                let value = self.expr(inner.next().unwrap());
                Item::Param { name, value, span }
            }
            Rule::let_item => {
                let name = self.ident(inner.next().unwrap());
                let mut vars = Vec::new();
                let mut next = inner.next().unwrap();
                if next.as_rule() == Rule::formula_vars {
                    vars = next.into_inner().map(|v| self.ident(v)).collect();
                    next = inner.next().unwrap();
                }
                Item::Let {
                    name,
                    vars,
                    value: self.rhs(next),
                    span,
                }
            }
            Rule::fn_item => {
                let name = self.ident(inner.next().unwrap());
                let mut params = Vec::new();
                let mut body = None;
                for x in inner {
                    match x.as_rule() {
                        Rule::fn_param => params.push(self.fn_param(x)),
                        _ => body = Some(self.rhs(x)),
                    }
                }
                Item::Fn(Arc::new(FnDef {
                    name,
                    params,
                    body: body.expect("fn body"),
                    span,
                }))
            }
            Rule::table_item => {
                let name = self.ident(inner.next().unwrap());
                let x = self.table_col(inner.next().unwrap());
                let mut columns = Vec::new();
                let mut cells = Vec::new();
                for c in inner {
                    match c.as_rule() {
                        Rule::table_col => columns.push(self.table_col(c)),
                        _ => {
                            let s = self.span(&c);
                            let v = c
                                .as_str()
                                .replace('_', "")
                                .parse::<f64>()
                                .unwrap_or(f64::NAN);
                            cells.push((v, s));
                        }
                    }
                }
                Item::Table(Arc::new(TableDef {
                    name,
                    x,
                    columns,
                    cells,
                    span,
                }))
            }
            _ => {
                let kind = match rule {
                    Rule::bands_item => BlockKind::Bands,
                    Rule::sun_item => BlockKind::Sun,
                    Rule::moon_item => BlockKind::Moon,
                    Rule::sky_item => BlockKind::Sky,
                    Rule::surface_item => BlockKind::Surface,
                    Rule::medium_item => BlockKind::Medium,
                    Rule::bottom_item => BlockKind::Bottom,
                    Rule::object_item => BlockKind::Object,
                    Rule::lamp_item => BlockKind::Lamp,
                    Rule::sensor_item => BlockKind::Sensor,
                    Rule::sweep_item => BlockKind::Sweep,
                    _ => BlockKind::Render,
                };
                let mut block = Block {
                    kind,
                    keyword_span: kw_span,
                    name: None,
                    value: None,
                    body: None,
                    span,
                };
                for x in inner {
                    match x.as_rule() {
                        Rule::ident => block.name = Some(self.ident(x)),
                        Rule::body => block.body = Some(self.body(x)),
                        _ => block.value = Some(self.rhs(x)),
                    }
                }
                Item::Block(block)
            }
        }
    }

    fn fn_param(&self, p: Pair<Rule>) -> FnParam {
        let mut inner = p.into_inner();
        let name = self.ident(inner.next().unwrap());
        let mut ty = None;
        let mut domain = None;
        let mut default = None;
        for x in inner {
            match x.as_rule() {
                Rule::kw_in => {}
                Rule::param_domain => {
                    let mut ends = x.into_inner();
                    let lo = self.arith(ends.next().unwrap());
                    let hi = ends.next().map(|h| self.arith(h));
                    domain = Some((lo, hi));
                }
                Rule::type_ann => {
                    let t = x.into_inner().next().unwrap();
                    ty = Some(match t.as_rule() {
                        Rule::unit_ann => TypeAnn::Unit(self.unit(t)),
                        _ => TypeAnn::Named(self.ident(t)),
                    });
                }
                _ => default = Some(self.expr(x)),
            }
        }
        FnParam {
            name,
            ty,
            domain,
            default,
        }
    }

    fn table_col(&self, p: Pair<Rule>) -> TableCol {
        let mut inner = p.into_inner();
        let name = self.ident(inner.next().unwrap());
        let unit = self.unit(inner.next().unwrap());
        TableCol { name, unit }
    }

    fn body(&self, p: Pair<Rule>) -> Body {
        let span = self.span(&p);
        Body {
            stmts: p.into_inner().map(|s| self.stmt(s)).collect(),
            span,
        }
    }

    fn stmt(&self, p: Pair<Rule>) -> Stmt {
        let span = self.span(&p);
        let rule = p.as_rule();
        let mut inner = p.into_inner();
        match rule {
            Rule::constituent_stmt => {
                inner.next(); // keyword
                let name = self.ident(inner.next().unwrap());
                let v = inner.next().unwrap();
                let value = if v.as_rule() == Rule::body {
                    let kind = Ident {
                        name: "constituent".into(),
                        span: name.span,
                    };
                    let bspan = self.span(&v);
                    Expr {
                        kind: ExprKind::TypedRecord {
                            kind,
                            body: self.body(v),
                        },
                        span: bspan,
                    }
                } else {
                    self.expr(v)
                };
                Stmt::Constituent { name, value, span }
            }
            Rule::layer_stmt => {
                inner.next();
                let range = self.expr(inner.next().unwrap());
                let body = self.body(inner.next().unwrap());
                Stmt::Layer { range, body, span }
            }
            _ => {
                let path = inner
                    .next()
                    .unwrap()
                    .into_inner()
                    .map(|i| self.ident(i))
                    .collect();
                let mut vars = Vec::new();
                let mut next = inner.next().unwrap();
                if next.as_rule() == Rule::formula_vars {
                    vars = next.into_inner().map(|v| self.ident(v)).collect();
                    next = inner.next().unwrap();
                }
                Stmt::Field {
                    path,
                    vars,
                    value: self.rhs(next),
                    span,
                }
            }
        }
    }

    fn rhs(&self, p: Pair<Rule>) -> Expr {
        if p.as_rule() == Rule::typed_record {
            let span = self.span(&p);
            let mut inner = p.into_inner();
            let kind = self.ident(inner.next().unwrap());
            let body = self.body(inner.next().unwrap());
            return Expr {
                kind: ExprKind::TypedRecord { kind, body },
                span,
            };
        }
        self.expr(p)
    }

    fn expr(&self, p: Pair<Rule>) -> Expr {
        let span = self.span(&p);
        let mut inner = p.into_inner();
        let first = self.arith(inner.next().unwrap());
        match inner.next() {
            None => first,
            Some(tail) if tail.as_rule() == Rule::range_tail => {
                let mut t = tail.into_inner();
                let end = self.arith(t.next().unwrap());
                let step = t
                    .find(|x| x.as_rule() == Rule::arith)
                    .map(|s| Box::new(self.arith(s)));
                Expr {
                    kind: ExprKind::Range {
                        start: Box::new(first),
                        end: Box::new(end),
                        step,
                    },
                    span,
                }
            }
            Some(tail) => {
                let second = self.arith(tail.into_inner().nth(1).unwrap());
                Expr {
                    kind: ExprKind::Pair(Box::new(first), Box::new(second)),
                    span,
                }
            }
        }
    }

    /// Operator precedence: `^` (right-assoc.) > unary `-` > `* /` > `+ -`,
    /// so `-2^2` is −4 as in mathematics.
    fn arith(&self, p: Pair<Rule>) -> Expr {
        let mut operands: Vec<Operand> = Vec::new();
        let mut ops: Vec<BinOp> = Vec::new();
        let mut negs: Vec<usize> = Vec::new();
        for x in p.into_inner() {
            match x.as_rule() {
                Rule::neg => negs.push(x.as_span().start()),
                Rule::postfix_expr => operands.push(Operand {
                    expr: self.postfix(x),
                    negs: std::mem::take(&mut negs),
                }),
                Rule::add => ops.push(BinOp::Add),
                Rule::sub => ops.push(BinOp::Sub),
                Rule::mul => ops.push(BinOp::Mul),
                Rule::div => ops.push(BinOp::Div),
                Rule::pow => ops.push(BinOp::Pow),
                _ => {}
            }
        }
        climb(operands, ops, self.file)
    }

    fn postfix(&self, p: Pair<Rule>) -> Expr {
        let mut inner = p.into_inner();
        let mut e = self.primary(inner.next().unwrap());
        for x in inner {
            let end = x.as_span().end();
            let span = Span::new(self.file, e.span.start, end);
            e = match x.as_rule() {
                Rule::member => {
                    let field = self.ident(x.into_inner().next().unwrap());
                    Expr {
                        kind: ExprKind::Member {
                            base: Box::new(e),
                            field,
                        },
                        span,
                    }
                }
                _ => {
                    let args = x.into_inner().map(|a| self.arg(a)).collect();
                    Expr {
                        kind: ExprKind::Call {
                            callee: Box::new(e),
                            args,
                        },
                        span,
                    }
                }
            };
        }
        e
    }

    fn arg(&self, p: Pair<Rule>) -> Arg {
        let mut inner: Vec<Pair<Rule>> = p.into_inner().collect();
        let value = self.expr(inner.pop().unwrap());
        let name = inner.pop().map(|n| self.ident(n));
        Arg { name, value }
    }

    fn primary(&self, p: Pair<Rule>) -> Expr {
        let span = self.span(&p);
        let kind = match p.as_rule() {
            Rule::quantity => {
                let mut inner = p.into_inner();
                let num = inner.next().unwrap();
                let value = num
                    .as_str()
                    .replace('_', "")
                    .parse::<f64>()
                    .unwrap_or(f64::NAN);
                let unit = inner.next().map(|u| self.unit(u));
                ExprKind::Number { value, unit }
            }
            Rule::string => ExprKind::Str(unescape(p.into_inner().as_str())),
            Rule::date_lit => ExprKind::Date(p.as_str().to_string()),
            Rule::ident => ExprKind::Name(self.ident(p)),
            Rule::list => ExprKind::List(p.into_inner().map(|x| self.expr(x)).collect()),
            Rule::lambda => {
                let mut i = p.into_inner();
                let vars = i
                    .next()
                    .unwrap()
                    .into_inner()
                    .map(|v| self.ident(v))
                    .collect();
                ExprKind::Lambda {
                    vars,
                    body: Box::new(self.expr(i.next().unwrap())),
                }
            }
            Rule::tuple_or_paren => {
                let mut xs: Vec<Expr> = p.into_inner().map(|x| self.expr(x)).collect();
                if xs.len() == 1 {
                    let mut e = xs.pop().unwrap();
                    e.span = span;
                    return e;
                }
                ExprKind::Tuple(xs)
            }
            Rule::record_lit => ExprKind::Record(
                p.into_inner()
                    .map(|f| {
                        let mut i = f.into_inner();
                        let n = self.ident(i.next().unwrap());
                        (n, self.expr(i.next().unwrap()))
                    })
                    .collect(),
            ),
            r => unreachable!("primary {r:?}"),
        };
        Expr { kind, span }
    }

    /// A unit as written: `W/m^2/sr/nm`, `/nm`, `mg/m^3`, `1/m`.
    fn unit(&self, p: Pair<Rule>) -> UnitExpr {
        let span = self.span(&p);
        let mut factors = Vec::new();
        let mut sign = 1;
        for x in p.into_inner().flat_map(|x| {
            // unit_first / unit_rest wrap an atom; unwrap one level.
            match x.as_rule() {
                Rule::unit_first | Rule::unit_rest => x.into_inner().collect::<Vec<_>>(),
                _ => vec![x],
            }
        }) {
            match x.as_rule() {
                Rule::unit_div => sign = -1,
                Rule::unit_mul => sign = 1,
                Rule::unit_atom | Rule::known_unit_atom => {
                    let mut i = x.into_inner();
                    let n = i.next().unwrap();
                    // An exponent too long for i32 saturates; the evaluator
                    // refuses anything beyond units::MAX_EXPONENT.
                    let exp: i32 = i.next().map_or(1, |e| {
                        let digits = &e.as_str()[1..];
                        digits.parse().unwrap_or(if digits.starts_with('-') {
                            i32::MIN
                        } else {
                            i32::MAX
                        })
                    });
                    factors.push((
                        n.as_str().to_string(),
                        exp.saturating_mul(sign),
                        self.span(&n),
                    ));
                    sign = 1;
                }
                _ => {}
            }
        }
        if factors.is_empty() {
            // `1/...` spelt with the digit one: no factor.
            factors.push(("1".into(), 1, span));
        }
        UnitExpr { factors, span }
    }
}

/// An operand with the start offsets of the unary minuses written before it.
struct Operand {
    expr: Expr,
    negs: Vec<usize>,
}

impl Operand {
    /// Applies the pending negations.
    fn finish(self, file: FileId) -> Expr {
        let end = self.expr.span.end;
        self.negs.iter().rev().fold(self.expr, |acc, &start| Expr {
            kind: ExprKind::Neg(Box::new(acc)),
            span: Span::new(file, start, end),
        })
    }
}

/// How tightly an operator binds: `^` over `* /` over `+ -`.
fn precedence(op: BinOp) -> u8 {
    match op {
        BinOp::Add | BinOp::Sub => 1,
        BinOp::Mul | BinOp::Div => 2,
        BinOp::Pow => 3,
    }
}

/// Shunting-yard over the flat operand/operator list.
fn climb(operands: Vec<Operand>, ops: Vec<BinOp>, file: FileId) -> Expr {
    let apply = |out: &mut Vec<Operand>, op: BinOp| {
        let rhs = out.pop().unwrap().finish(file);
        let lhs = out.pop().unwrap();
        // A power binds tighter than the minus written before its base.
        let (lhs, negs) = if op == BinOp::Pow {
            (lhs.expr, lhs.negs)
        } else {
            (lhs.finish(file), Vec::new())
        };
        let expr = join(op, lhs, rhs);
        out.push(Operand { expr, negs });
    };
    let mut out: Vec<Operand> = Vec::new();
    let mut stack: Vec<BinOp> = Vec::new();
    let mut it = operands.into_iter();
    out.push(it.next().expect("operand"));
    for op in ops {
        while let Some(&top) = stack.last() {
            if precedence(top) > precedence(op)
                || (precedence(top) == precedence(op) && op != BinOp::Pow)
            {
                stack.pop();
                apply(&mut out, top);
            } else {
                break;
            }
        }
        stack.push(op);
        out.push(it.next().expect("operand"));
    }
    while let Some(op) = stack.pop() {
        apply(&mut out, op);
    }
    out.pop().unwrap().finish(file)
}

/// `lhs op rhs`, extending `lhs` when it is already a run of operators of
/// the same precedence: `a + b - c` becomes one [`ExprKind::Chain`], which
/// evaluates left to right exactly as the nested form would (even where
/// `lhs` was bracketed: `(a + b) + c` is the same left fold).
fn join(op: BinOp, lhs: Expr, rhs: Expr) -> Expr {
    let span = lhs.span.to(rhs.span);
    let kind = match lhs.kind {
        _ if op == BinOp::Pow => ExprKind::Binary {
            op,
            lhs: Box::new(lhs),
            rhs: Box::new(rhs),
        },
        ExprKind::Chain { first, mut rest } if precedence(rest[0].0) == precedence(op) => {
            rest.push((op, rhs));
            ExprKind::Chain { first, rest }
        }
        ExprKind::Binary {
            op: o,
            lhs: a,
            rhs: b,
        } if precedence(o) == precedence(op) => ExprKind::Chain {
            first: a,
            rest: vec![(o, *b), (op, rhs)],
        },
        kind => ExprKind::Binary {
            op,
            lhs: Box::new(Expr {
                kind,
                span: lhs.span,
            }),
            rhs: Box::new(rhs),
        },
    };
    Expr { kind, span }
}

fn unescape(s: &str) -> String {
    let mut out = String::new();
    let mut chars = s.chars();
    while let Some(c) = chars.next() {
        if c == '\\' {
            match chars.next() {
                Some('n') => out.push('\n'),
                Some('t') => out.push('\t'),
                Some(o) => out.push(o),
                None => {}
            }
        } else {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Module {
        parse_module(s, FileId(0)).unwrap_or_else(|d| panic!("{}: {:?}", d.message, d.labels))
    }

    fn value_of(s: &str) -> Expr {
        match parse(&format!("param p = {s}")).items.pop().unwrap() {
            Item::Param { value, .. } => value,
            _ => unreachable!(),
        }
    }

    #[test]
    fn units_bind_to_numbers() {
        let e = value_of("0.4 /m * exp(-0.014 /nm * (λ - 440 nm))");
        let ExprKind::Binary {
            op: BinOp::Mul,
            lhs,
            ..
        } = e.kind
        else {
            panic!("{e:?}")
        };
        let ExprKind::Number {
            value,
            unit: Some(u),
        } = lhs.kind
        else {
            panic!("{lhs:?}")
        };
        assert_eq!(value, 0.4);
        assert_eq!(u.factors[0].0, "m");
        assert_eq!(u.factors[0].1, -1);
        let e = value_of("1.5e-3 W/m^2/sr/nm");
        let ExprKind::Number { unit: Some(u), .. } = e.kind else {
            panic!("{e:?}")
        };
        let f: Vec<_> = u.factors.iter().map(|f| (f.0.as_str(), f.1)).collect();
        assert_eq!(f, vec![("W", 1), ("m", -2), ("sr", -1), ("nm", -1)]);
    }

    #[test]
    fn spaced_slash_divides() {
        let e = value_of("1 / g");
        assert!(matches!(e.kind, ExprKind::Binary { op: BinOp::Div, .. }));
        let e = value_of("1 /g");
        assert!(matches!(e.kind, ExprKind::Number { unit: Some(_), .. }));
    }

    #[test]
    fn ranges_pairs_and_precedence() {
        assert!(matches!(
            value_of("400 nm .. 700 nm step 10 nm").kind,
            ExprKind::Range { step: Some(_), .. }
        ));
        assert!(matches!(value_of("256 x 256").kind, ExprKind::Pair(..)));
        let e = value_of("1 + 2 * 3 ^ 2");
        let ExprKind::Binary {
            op: BinOp::Add,
            rhs,
            ..
        } = e.kind
        else {
            panic!()
        };
        assert!(matches!(rhs.kind, ExprKind::Binary { op: BinOp::Mul, .. }));
        let e = value_of("-2 ^ 2");
        assert!(matches!(e.kind, ExprKind::Neg(_)));
    }

    #[test]
    fn blocks_and_statements() {
        let m = parse(
            "bands 400 nm .. 700 nm step 10 nm\n\
             sun { position = ephemeris(2006-07-15T14:30Z, lat = 43.27 deg, lon = -77.60 deg) }\n\
             medium harbor {\n base = water.pure\n constituent cdom { a(λ) = 0.4 /m }\n layer 0 m .. 2 m { cdom.a = 1 /m }\n}\n\
             sensor cam = camera { fov = 8 deg  resolution = 256 x 256 }\n",
        );
        assert_eq!(m.items.len(), 4);
    }

    #[test]
    fn syntax_errors_are_plain() {
        let d = parse_module("sensr cam = camera {}", FileId(0)).unwrap_err();
        assert_eq!(d.code, "shoal::syntax::unknown_block");
        assert_eq!(d.help.as_deref(), Some("did you mean `sensor`?"));
        let d = parse_module("sun { zenith = }", FileId(0)).unwrap_err();
        assert_eq!(d.code, "shoal::syntax::unexpected");
        let d = parse_module("sun { zenith = (1 ", FileId(0)).unwrap_err();
        assert_eq!(d.code, "shoal::syntax::unclosed");
    }

    #[test]
    fn deep_nesting_is_refused() {
        let s = format!("param p = {}1{}", "(".repeat(500), ")".repeat(500));
        assert_eq!(
            parse_module(&s, FileId(0)).unwrap_err().code,
            "shoal::syntax::too_deep"
        );
    }

    #[test]
    fn override_expression_spans_point_into_the_override() {
        let e = parse_expr("8 m/s", FileId(3)).unwrap();
        assert_eq!((e.span.start, e.span.end), (0, 5));
        let d = parse_expr("8 m/s +", FileId(3)).unwrap_err();
        assert!(d.span().start <= 7);
    }
}
