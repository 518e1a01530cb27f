//! `shoal lsp`: a language server over stdio, built on the compiler's own
//! front end, so an editor shows exactly the diagnostics `shoal check`
//! prints (same codes, messages and help).
//!
//! What it answers (docs/editors.md):
//! - diagnostics on open and on every change (full text sync);
//! - hover: a name's definition line, type (from evaluating it, as the
//!   compiler would), unit and `///` doc, stdlib names included; a block
//!   field's meaning, kind, range and example from the block schemas; a
//!   builtin's parameters and doc; a unit's dimension;
//! - go to definition of names defined in the file or in an imported file;
//! - completion of stdlib modules and their names after `.`, block fields
//!   (from the schemas) at the start of a field, units after a number, and
//!   the file's own names elsewhere;
//! - formatting: `shoal fmt`'s layout as one edit.
//!
//! JSON is written by hand with `serde_json` (the protocol's few shapes
//! used here), over `lsp-server`'s framing and handshake.

pub mod source;

use crate::lang::lower::schema::{self, BlockSchema, FieldSpec, Kind as FieldKind};
use lsp_server::{Connection, Message, Notification, Request, Response};
use serde_json::{Value, json};
use source::{Definition, Import};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Runs the server on stdin/stdout until the client shuts it down.
pub fn run_stdio() -> Result<(), String> {
    let (conn, io) = Connection::stdio();
    serve(&conn)?;
    drop(conn);
    io.join().map_err(|e| e.to_string())
}

/// What the server tells the client it can do.
fn capabilities() -> Value {
    json!({
        "positionEncoding": "utf-16",
        "textDocumentSync": { "openClose": true, "change": 1 },
        "hoverProvider": true,
        "definitionProvider": true,
        "completionProvider": { "triggerCharacters": ["."] },
        "documentFormattingProvider": true,
    })
}

/// An open document.
struct Doc {
    text: String,
    /// The file on disk (None for an untitled buffer): its folder is where
    /// imports and data files are read.
    path: Option<PathBuf>,
}

impl Doc {
    fn name(&self, uri: &str) -> String {
        self.path
            .as_ref()
            .map_or(uri.to_string(), |p| p.to_string_lossy().into_owned())
    }

    fn dir(&self) -> Option<PathBuf> {
        self.path
            .as_ref()
            .and_then(|p| p.parent())
            .map(Path::to_path_buf)
    }

    fn resolver(&self) -> crate::ConfinedResolver {
        crate::ConfinedResolver::new(self.dir())
    }
}

/// Serves one client on `conn` (the tests drive it over an in-memory
/// connection).
pub fn serve(conn: &Connection) -> Result<(), String> {
    conn.initialize(capabilities())
        .map_err(|e| format!("initialize: {e}"))?;
    let mut docs: HashMap<String, Doc> = HashMap::new();
    for msg in &conn.receiver {
        match msg {
            Message::Request(req) => {
                if conn.handle_shutdown(&req).map_err(|e| e.to_string())? {
                    return Ok(());
                }
                let resp = answer(&docs, &req);
                conn.sender
                    .send(Message::Response(resp))
                    .map_err(|e| e.to_string())?;
            }
            Message::Notification(n) => {
                if let Some(publish) = update(&mut docs, &n) {
                    conn.sender
                        .send(Message::Notification(publish))
                        .map_err(|e| e.to_string())?;
                }
            }
            Message::Response(_) => {}
        }
    }
    Ok(())
}

/// Applies a document notification; returns the diagnostics to publish.
fn update(docs: &mut HashMap<String, Doc>, n: &Notification) -> Option<Notification> {
    let uri = n.params["textDocument"]["uri"].as_str()?.to_string();
    match n.method.as_str() {
        "textDocument/didOpen" => {
            let text = n.params["textDocument"]["text"].as_str()?.to_string();
            let path = uri_to_path(&uri);
            docs.insert(uri.clone(), Doc { text, path });
        }
        "textDocument/didChange" => {
            // Full sync: the last change holds the whole text.
            let text = n.params["contentChanges"]
                .as_array()?
                .last()?
                .get("text")?
                .as_str()?;
            docs.get_mut(&uri)?.text = text.to_string();
        }
        "textDocument/didClose" => {
            docs.remove(&uri);
            return Some(publish(&uri, Vec::new()));
        }
        _ => return None,
    }
    let doc = docs.get(&uri)?;
    Some(publish(&uri, diagnostics(&uri, doc)))
}

fn publish(uri: &str, diagnostics: Vec<Value>) -> Notification {
    Notification::new(
        "textDocument/publishDiagnostics".into(),
        json!({ "uri": uri, "diagnostics": diagnostics }),
    )
}

fn range(text: &str, start: usize, end: usize) -> Value {
    let (l0, c0) = source::position(text, start);
    let (l1, c1) = source::position(text, end);
    json!({ "start": { "line": l0, "character": c0 }, "end": { "line": l1, "character": c1 } })
}

/// The compiler's diagnostics of the document, as LSP diagnostics: the
/// primary label's range (the start of the file when it points into
/// another file, which the message then names), the other labels as
/// related information, the help line after the message.
fn diagnostics(uri: &str, doc: &Doc) -> Vec<Value> {
    let name = doc.name(uri);
    let c = crate::compile_source(&name, &doc.text, doc.dir(), &doc.resolver(), &[]);
    c.diagnostics
        .iter()
        .map(|d| {
            let here = |s: crate::lang::span::Span| c.sources.get(s.file).name == name;
            let primary = d.labels.first();
            let (r, elsewhere) = match primary {
                Some(l) if here(l.span) => (range(&doc.text, l.span.start, l.span.end), None),
                Some(l) => (
                    range(&doc.text, 0, 0),
                    Some(c.sources.get(l.span.file).name.clone()),
                ),
                None => (range(&doc.text, 0, 0), None),
            };
            let mut message = d.message.clone();
            if let Some(f) = elsewhere {
                message = format!("{message} (in {f})");
            }
            if let Some(h) = &d.help {
                message = format!("{message}\nhelp: {h}");
            }
            let related: Vec<Value> = d
                .labels
                .iter()
                .skip(1)
                .filter(|l| here(l.span))
                .map(|l| {
                    json!({
                        "location": { "uri": uri, "range": range(&doc.text, l.span.start, l.span.end) },
                        "message": l.message,
                    })
                })
                .collect();
            json!({
                "range": r,
                "severity": if d.is_error() { 1 } else { 2 },
                "code": d.code,
                "source": "shoal",
                "message": message,
                "relatedInformation": related,
            })
        })
        .collect()
}

/// Answers one request.
fn answer(docs: &HashMap<String, Doc>, req: &Request) -> Response {
    let uri = req.params["textDocument"]["uri"].as_str().unwrap_or("");
    let pos = &req.params["position"];
    let doc = docs.get(uri);
    let at = |d: &Doc| {
        source::offset(
            &d.text,
            pos["line"].as_u64().unwrap_or(0) as u32,
            pos["character"].as_u64().unwrap_or(0) as u32,
        )
    };
    let result = match (req.method.as_str(), doc) {
        ("textDocument/hover", Some(d)) => hover(uri, d, at(d)),
        ("textDocument/definition", Some(d)) => definition(uri, d, at(d)),
        ("textDocument/completion", Some(d)) => completion(d, at(d)),
        ("textDocument/formatting", Some(d)) => formatting(d),
        (
            "textDocument/hover"
            | "textDocument/definition"
            | "textDocument/completion"
            | "textDocument/formatting",
            None,
        ) => Value::Null,
        (m, _) => {
            return Response::new_err(
                req.id.clone(),
                lsp_server::ErrorCode::MethodNotFound as i32,
                format!("shoal lsp does not answer {m}"),
            );
        }
    };
    Response::new_ok(req.id.clone(), result)
}

/// What a name refers to.
enum Target {
    /// Defined in this file.
    Local(Definition),
    /// Defined in a module: its text, its file (None for the stdlib) and the definition.
    Member(String, Option<PathBuf>, Definition),
    /// An imported module (the alias itself).
    Module(Import, Option<PathBuf>),
    /// A field of the block being written.
    Field(&'static BlockSchema, &'static FieldSpec),
    Block(&'static BlockSchema),
    Builtin(&'static crate::lang::builtins::Builtin),
    Unit(&'static str),
}

/// The text and file of module `target` imported by `doc`.
fn module_text(doc: &Doc, imp: &Import) -> Option<(String, Option<PathBuf>)> {
    if imp.is_file {
        let path = doc.dir()?.join(&imp.target);
        let text = crate::files::read_text(&path).ok()?;
        Some((text, Some(path)))
    } else {
        crate::lang::stdlib::source(&imp.target).map(|t| (t.to_string(), None))
    }
}

fn resolve(doc: &Doc, path: &[String], at: usize, seg_end: usize) -> Option<Target> {
    let first = path.first()?;
    if path.len() == 1 {
        if source::followed_by_assign(&doc.text, seg_end)
            && let Some(block) = source::enclosing_block(&doc.text, at)
            && let Some(s) = schema::ALL.iter().find(|s| s.name == block)
            && let Some(f) = s.field(first)
        {
            return Some(Target::Field(s, f));
        }
        if let Some(d) = source::definitions(&doc.text)
            .into_iter()
            .find(|d| d.name == *first)
        {
            return Some(Target::Local(d));
        }
        if let Some(imp) = source::imports(&doc.text)
            .into_iter()
            .find(|i| i.alias == *first)
        {
            let file = imp
                .is_file
                .then(|| doc.dir().map(|d| d.join(&imp.target)))
                .flatten();
            return Some(Target::Module(imp, file));
        }
        if let Some(b) = crate::lang::builtins::BUILTINS
            .iter()
            .find(|b| b.name == first)
        {
            return Some(Target::Builtin(b));
        }
        if let Some(s) = schema::ALL.iter().find(|s| s.name == first) {
            return Some(Target::Block(s));
        }
        return crate::lang::units::names()
            .find(|u| u == first)
            .map(Target::Unit);
    }
    // A dotted name: an alias (or `std.…`) and a definition in that module.
    let (imp, rest) = if first == "std" {
        let key = (2..=path.len())
            .rev()
            .map(|n| path[..n].join("."))
            .find(|k| crate::lang::stdlib::source(k).is_some())?;
        let used = key.split('.').count();
        let imp = Import {
            alias: key.clone(),
            target: key,
            is_file: false,
            span: (0, 0),
        };
        (imp, &path[used..])
    } else {
        let imp = source::imports(&doc.text)
            .into_iter()
            .find(|i| i.alias == *first)?;
        (imp, &path[1..])
    };
    let (text, file) = module_text(doc, &imp)?;
    let Some(name) = rest.first() else {
        return Some(Target::Module(imp, file));
    };
    let def = source::definitions(&text)
        .into_iter()
        .find(|d| d.name == *name)?;
    Some(Target::Member(text, file, def))
}

fn markdown(value: String) -> Value {
    json!({ "kind": "markdown", "value": value })
}

fn describe_field(s: &BlockSchema, f: &FieldSpec) -> String {
    // Dimensions print as units (`m`) or as words (`an angle (deg or rad)`).
    let of = |d: crate::lang::units::Dim| {
        let t = d.to_string();
        if t.starts_with("a ") || t.starts_with("an ") {
            t
        } else {
            format!("a quantity in {t}")
        }
    };
    let kind = match f.kind {
        FieldKind::Quantity(d) => of(d),
        FieldKind::Spectrum(d) => format!("{} per band (constant, formula of λ or table)", of(d)),
        FieldKind::Count => "a whole number".into(),
        FieldKind::Counts => "two whole numbers, `a x b`".into(),
        FieldKind::Lengths => "two lengths, `a m x b m`".into(),
        FieldKind::Vector(n, d) => format!("{n} values in {d}"),
        FieldKind::Keyword(g) => {
            let opts: Vec<&str> = crate::lang::builtins::KEYWORDS
                .iter()
                .filter(|k| k.1 == g)
                .map(|k| k.0)
                .collect();
            format!("one of {}", opts.join(", "))
        }
        FieldKind::Text => "text".into(),
        FieldKind::Value => "a value (see docs/language.md)".into(),
    };
    let mut md = format!("**`{}`** of `{}` — {}\n\n*{kind}*", f.name, s.name, f.doc);
    if let Some(r) = f.range {
        md += &format!(", in {}", r.text());
    }
    if let Some(example) = f.required {
        md += &format!("\n\nrequired: {example}");
    }
    if !f.hint.is_empty() {
        md += &format!("\n\n{}", f.hint);
    }
    md
}

fn hover(uri: &str, doc: &Doc, at: usize) -> Value {
    let Some((path, (s, e))) = source::path_at(&doc.text, at) else {
        return Value::Null;
    };
    let Some(target) = resolve(doc, &path, at, e) else {
        return Value::Null;
    };
    let type_of = || {
        let p: Vec<&str> = path.iter().map(String::as_str).collect();
        crate::lang::query::type_of(&doc.name(uri), &doc.text, doc.dir(), &doc.resolver(), &p)
    };
    let defined = |d: &Definition, ty: Option<String>| {
        let mut md = format!("```shoal\n{}\n```", d.line);
        if let Some(t) = ty {
            md += &format!("\n*{t}*");
        }
        if !d.doc.is_empty() {
            md += &format!("\n\n{}", d.doc);
        }
        md
    };
    let md = match &target {
        Target::Local(d) | Target::Member(_, _, d) => defined(d, type_of()),
        Target::Module(imp, _) => {
            let doc_text = module_text(doc, imp).map(|(t, _)| source::module_doc(&t));
            format!(
                "module `{}`\n\n{}",
                imp.target,
                doc_text.unwrap_or_default()
            )
        }
        Target::Field(s, f) => describe_field(s, f),
        Target::Block(s) => {
            let names: Vec<String> = s.names().map(|n| format!("`{n}`")).collect();
            format!("**`{}`** takes {}", s.name, names.join(", "))
        }
        Target::Builtin(b) => format!(
            "```shoal\n{}({})\n```\n{}",
            b.name,
            crate::lang::builtins::names(b.params),
            b.doc
        ),
        Target::Unit(u) => match crate::lang::units::lookup(u) {
            Some(unit) => format!("unit `{u}`: {} (× {:e} in SI)", unit.dim, unit.scale),
            None => return Value::Null,
        },
    };
    json!({ "contents": markdown(md), "range": range(&doc.text, s, e) })
}

fn location(uri: &str, text: &str, (s, e): (usize, usize)) -> Value {
    json!({ "uri": uri, "range": range(text, s, e) })
}

fn definition(uri: &str, doc: &Doc, at: usize) -> Value {
    // On an import's file name: that file.
    if let Some(imp) = source::imports(&doc.text)
        .into_iter()
        .find(|i| i.is_file && i.span.0 <= at && at <= i.span.1)
    {
        return match doc.dir().map(|d| d.join(&imp.target)) {
            Some(p) => location(&path_to_uri(&p), "", (0, 0)),
            None => Value::Null,
        };
    }
    let Some((path, (_, e))) = source::path_at(&doc.text, at) else {
        return Value::Null;
    };
    match resolve(doc, &path, at, e) {
        Some(Target::Local(d)) => location(uri, &doc.text, d.span),
        Some(Target::Member(text, Some(file), d)) => location(&path_to_uri(&file), &text, d.span),
        Some(Target::Module(_, Some(file))) => location(&path_to_uri(&file), "", (0, 0)),
        _ => Value::Null,
    }
}

fn item(label: &str, kind: u32, detail: &str, doc: &str) -> Value {
    let mut v = json!({ "label": label, "kind": kind, "detail": detail });
    if !doc.is_empty() {
        v["documentation"] = markdown(doc.to_string());
    }
    v
}

/// LSP completion item kinds used here.
const FUNCTION: u32 = 3;
const FIELD: u32 = 5;
const VARIABLE: u32 = 6;
const MODULE: u32 = 9;
const UNIT: u32 = 11;
const KEYWORD: u32 = 14;

fn definition_items(defs: &[Definition]) -> Vec<Value> {
    defs.iter()
        .map(|d| {
            let kind = if d.line.contains(&format!("{}(", d.name)) {
                FUNCTION
            } else {
                VARIABLE
            };
            item(&d.name, kind, &d.line, &d.doc)
        })
        .collect()
}

fn completion(doc: &Doc, at: usize) -> Value {
    let (prefix, _) = source::completion_context(&doc.text, at);
    let line_start = doc.text[..at.min(doc.text.len())]
        .rfind('\n')
        .map_or(0, |p| p + 1);
    let line = &doc.text[line_start..at.min(doc.text.len())];
    let items: Vec<Value> = if !prefix.is_empty() {
        let ns = prefix.join(".");
        if crate::lang::stdlib::is_namespace(&ns) {
            crate::lang::stdlib::children(&ns)
                .into_iter()
                .map(|c| item(&c, MODULE, &format!("{ns}.{c}"), ""))
                .collect()
        } else {
            match resolve(doc, &prefix, at, at) {
                Some(Target::Module(imp, _)) => module_text(doc, &imp)
                    .map(|(t, _)| definition_items(&source::definitions(&t)))
                    .unwrap_or_default(),
                _ => Vec::new(),
            }
        }
    } else if line.trim_start().starts_with("import") {
        crate::lang::stdlib::MODULES
            .iter()
            .map(|(k, t)| item(k, MODULE, "standard library", &source::module_doc(t)))
            .collect()
    } else if let Some(s) = source::enclosing_block(&doc.text, at)
        .filter(|_| source::at_field_start(&doc.text, at))
        .and_then(|b| schema::ALL.iter().find(|s| s.name == b))
    {
        s.fields
            .iter()
            .map(|f| item(f.name, FIELD, f.doc, &describe_field(s, f)))
            .collect()
    } else if matches!(
        source::previous_token(&doc.text, at),
        Some((source::Kind::Number, _))
    ) {
        crate::lang::units::names()
            .map(|u| {
                let d = crate::lang::units::lookup(u).map_or(String::new(), |x| x.dim.to_string());
                item(u, UNIT, &d, "")
            })
            .collect()
    } else {
        let mut v = definition_items(&source::definitions(&doc.text));
        v.extend(
            source::imports(&doc.text)
                .iter()
                .map(|i| item(&i.alias, MODULE, &i.target, "")),
        );
        v.extend(
            crate::lang::builtins::BUILTINS
                .iter()
                .map(|b| item(b.name, FUNCTION, b.doc, "")),
        );
        v.extend(
            schema::ALL
                .iter()
                .map(|s| item(s.name, KEYWORD, "block or record", "")),
        );
        v
    };
    Value::Array(items)
}

/// `shoal fmt` as an edit: the whole text replaced, or no edit when it is
/// already formatted.
fn formatting(doc: &Doc) -> Value {
    let out = crate::lang::format::format(&doc.text);
    if out == doc.text {
        return json!([]);
    }
    json!([{ "range": range(&doc.text, 0, doc.text.len()), "newText": out }])
}

/// The path of a `file://` URI (percent-escapes decoded).
pub fn uri_to_path(uri: &str) -> Option<PathBuf> {
    let rest = uri.strip_prefix("file://")?;
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = bytes
            .get(i + 1..i + 3)
            .and_then(|h| std::str::from_utf8(h).ok())
            .and_then(|h| u8::from_str_radix(h, 16).ok());
        if bytes[i] == b'%'
            && let Some(b) = hex
        {
            out.push(b);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    Some(PathBuf::from(String::from_utf8(out).ok()?))
}

/// The `file://` URI of a path (characters outside the unreserved set escaped).
pub fn path_to_uri(path: &Path) -> String {
    let mut out = String::from("file://");
    for b in path.to_string_lossy().bytes() {
        if b.is_ascii_alphanumeric() || b"/-._~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uris_and_paths_round_trip() {
        let p = Path::new("/tmp/a dir/scène #1.shoal");
        let u = path_to_uri(p);
        assert!(u.starts_with("file:///tmp/a%20dir/"), "{u}");
        assert_eq!(uri_to_path(&u).as_deref(), Some(p));
        assert_eq!(uri_to_path("untitled:1"), None);
    }
}
