//! Structured diagnostics: every user mistake is a [`Diagnostic`] with a code,
//! a plain message, labelled spans and, where a fix is known, a help line.
//!
//! Hosts get the structured form (see [`Diagnostic`]); the CLI renders it with
//! miette through [`Report`], which carries the source text of every file a
//! label points into.

use super::excerpt::{Shown, excerpt};
use super::span::{SourceMap, Span};
use miette::{LabeledSpan, SourceSpan};
use std::fmt;

/// How bad a diagnostic is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    Error,
    Warning,
}

/// A label: a span and what to say about it.
#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    pub span: Span,
    pub message: String,
}

/// One diagnostic.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    pub severity: Severity,
    /// Stable code, e.g. `shoal::unit::mismatch`.
    pub code: &'static str,
    /// One line a scientist understands.
    pub message: String,
    /// The first label is the primary one.
    pub labels: Vec<Label>,
    pub help: Option<String>,
}

impl Diagnostic {
    /// An error with a primary label.
    pub fn error(
        code: &'static str,
        message: impl Into<String>,
        span: Span,
        label: impl Into<String>,
    ) -> Self {
        Diagnostic {
            severity: Severity::Error,
            code,
            message: message.into(),
            labels: vec![Label {
                span,
                message: label.into(),
            }],
            help: None,
        }
    }
    /// A warning with a primary label.
    pub fn warning(
        code: &'static str,
        message: impl Into<String>,
        span: Span,
        label: impl Into<String>,
    ) -> Self {
        Diagnostic {
            severity: Severity::Warning,
            ..Diagnostic::error(code, message, span, label)
        }
    }
    /// Adds a secondary label.
    pub fn with_label(mut self, span: Span, message: impl Into<String>) -> Self {
        self.labels.push(Label {
            span,
            message: message.into(),
        });
        self
    }
    /// Sets the help line.
    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
    /// The primary span.
    pub fn span(&self) -> Span {
        self.labels.first().map(|l| l.span).unwrap_or_default()
    }
    /// True for errors.
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

/// The most diagnostics one compilation keeps. A file of three million
/// duplicate definitions made 2.8 GB of them; past this many the rest are
/// counted, and [`Diagnostics::finish`] says how many.
pub const MAX_DIAGNOSTICS: usize = 200;

/// A collection of diagnostics gathered during one compilation.
#[derive(Clone, Debug, Default)]
pub struct Diagnostics {
    pub items: Vec<Diagnostic>,
    /// (code, span, message) of every one kept, so a repeat is found at once.
    seen: std::collections::HashSet<(&'static str, Span, String)>,
    /// Errors and warnings past [`MAX_DIAGNOSTICS`], counted only.
    dropped_errors: usize,
    dropped_warnings: usize,
}

impl Diagnostics {
    /// Records one.
    pub fn push(&mut self, d: Diagnostic) {
        // The same mistake reached twice (e.g. through two uses) is reported
        // once. Past the cap nothing more is stored, not even for this check.
        let key = (d.code, d.span(), d.message.clone());
        if self.seen.contains(&key) {
            return;
        }
        if self.items.len() < MAX_DIAGNOSTICS {
            self.seen.insert(key);
            self.items.push(d);
        } else if d.is_error() {
            self.dropped_errors += 1;
        } else {
            self.dropped_warnings += 1;
        }
    }
    /// True when any error was recorded.
    pub fn has_errors(&self) -> bool {
        self.dropped_errors > 0 || self.items.iter().any(Diagnostic::is_error)
    }
    /// Errors only.
    pub fn errors(&self) -> impl Iterator<Item = &Diagnostic> {
        self.items.iter().filter(|d| d.is_error())
    }
    /// The diagnostics kept, and a last one saying how many more there were.
    pub fn finish(self) -> Vec<Diagnostic> {
        let mut items = self.items;
        let more = self.dropped_errors + self.dropped_warnings;
        if more > 0 {
            let at = items.last().map(Diagnostic::span).unwrap_or_default();
            let d = Diagnostic {
                severity: if self.dropped_errors > 0 {
                    Severity::Error
                } else {
                    Severity::Warning
                },
                code: "shoal::diagnostics::more",
                message: format!(
                    "… and {more} more ({} errors, {} warnings) not shown",
                    self.dropped_errors, self.dropped_warnings
                ),
                labels: vec![Label {
                    span: at,
                    message: format!("the first {MAX_DIAGNOSTICS} are above"),
                }],
                help: Some("fix these and check again".into()),
            };
            items.push(d);
        }
        items
    }
}

/// A diagnostic bound to its source texts, printable by miette.
#[derive(Debug)]
pub struct Report {
    diag: Diagnostic,
    source: Shown,
    labels: Vec<LabeledSpan>,
    related: Vec<Report>,
}

impl Report {
    /// Binds a diagnostic to the sources. Labels in files other than the
    /// primary one become related reports, so every label is shown in its own file.
    pub fn new(diag: &Diagnostic, sources: &SourceMap) -> Report {
        let primary = diag.span().file;
        let file = sources.get(primary);
        let here: Vec<&Label> = diag
            .labels
            .iter()
            .filter(|l| l.span.file == primary)
            .collect();
        let shown = excerpt(
            &file.text,
            &here
                .iter()
                .map(|l| (l.span.start, l.span.end))
                .collect::<Vec<_>>(),
        );
        let labels = here
            .iter()
            .zip(&shown.spans)
            .map(|(l, &(a, b))| {
                LabeledSpan::new_with_span(
                    Some(l.message.clone()),
                    SourceSpan::new(a.into(), b - a),
                )
            })
            .collect();
        let mut related = Vec::new();
        for l in &diag.labels {
            if l.span.file != primary {
                let note = Diagnostic {
                    severity: diag.severity,
                    code: diag.code,
                    message: format!("see {}", sources.get(l.span.file).name),
                    labels: vec![l.clone()],
                    help: None,
                };
                related.push(Report::new(&note, sources));
            }
        }
        Report {
            diag: diag.clone(),
            source: Shown {
                name: file.name.clone(),
                excerpt: shown,
            },
            labels,
            related,
        }
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.diag.message)
    }
}

impl std::error::Error for Report {}

impl miette::Diagnostic for Report {
    fn code<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        Some(Box::new(self.diag.code))
    }
    fn severity(&self) -> Option<miette::Severity> {
        Some(match self.diag.severity {
            Severity::Error => miette::Severity::Error,
            Severity::Warning => miette::Severity::Warning,
        })
    }
    fn help<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        self.diag
            .help
            .as_ref()
            .map(|h| Box::new(h) as Box<dyn fmt::Display>)
    }
    fn source_code(&self) -> Option<&dyn miette::SourceCode> {
        Some(&self.source)
    }
    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        Some(Box::new(self.labels.iter().cloned()))
    }
    fn related<'a>(&'a self) -> Option<Box<dyn Iterator<Item = &'a dyn miette::Diagnostic> + 'a>> {
        if self.related.is_empty() {
            None
        } else {
            Some(Box::new(
                self.related.iter().map(|r| r as &dyn miette::Diagnostic),
            ))
        }
    }
}

/// Renders diagnostics as text without colour (for tests and non-terminals).
pub fn render_plain(diags: &[Diagnostic], sources: &SourceMap) -> String {
    let handler =
        miette::GraphicalReportHandler::new_themed(miette::GraphicalTheme::unicode_nocolor());
    let mut out = String::new();
    for d in diags {
        let r = Report::new(d, sources);
        let _ = handler.render_report(&mut out, &r);
    }
    out
}

/// A diagnostic as structured data for hosts (the Python package, editors):
/// code, severity, message, help, and each label with its file, byte
/// offsets and 1-based line and column (in characters) at both ends, plus
/// the rendered text (what the CLI prints, without colour).
pub fn to_json(d: &Diagnostic, sources: &SourceMap) -> serde_json::Value {
    let labels: Vec<serde_json::Value> = d
        .labels
        .iter()
        .map(|l| {
            let s = l.span;
            let (line, column) = sources.line_col(s.file, s.start);
            let (end_line, end_column) = sources.line_col(s.file, s.end);
            serde_json::json!({
                "file": sources.get(s.file).name,
                "start": s.start,
                "end": s.end,
                "line": line,
                "column": column,
                "end_line": end_line,
                "end_column": end_column,
                "message": l.message,
            })
        })
        .collect();
    serde_json::json!({
        "code": d.code,
        "severity": d.severity,
        "message": d.message,
        "help": d.help,
        "labels": labels,
        "text": render_plain(std::slice::from_ref(d), sources),
    })
}

/// Renders diagnostics for a terminal (colour when stderr is a tty and
/// `NO_COLOR` is not set).
pub fn render_terminal(diags: &[Diagnostic], sources: &SourceMap) -> String {
    let theme = if colour() {
        miette::GraphicalTheme::unicode()
    } else {
        miette::GraphicalTheme::unicode_nocolor()
    };
    let handler = miette::GraphicalReportHandler::new_themed(theme);
    let mut out = String::new();
    for d in diags {
        let _ = handler.render_report(&mut out, &Report::new(d, sources));
    }
    out
}

/// Edit distance, for "did you mean" suggestions.
pub fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The longest name (in characters) that "did you mean" compares.
pub const SUGGEST_MAX_CHARS: usize = 64;

/// The closest candidate to `name`, if it is close enough to be a likely typo.
/// Names longer than [`SUGGEST_MAX_CHARS`] get no suggestion, and a candidate
/// whose length alone rules it out is not compared: the edit distance costs
/// the product of the lengths, which a 300 000-character name made minutes.
pub fn suggest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let n = name.chars().count();
    if n > SUGGEST_MAX_CHARS {
        return None;
    }
    let lower = name.to_lowercase();
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let m = c.chars().count();
        let limit = (n.max(m) / 3).max(1);
        if m > SUGGEST_MAX_CHARS || n.abs_diff(m) > limit {
            continue;
        }
        let d = levenshtein(&lower, &c.to_lowercase());
        if d <= limit && best.is_none_or(|(bd, bc)| d < bd || (d == bd && c < bc)) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

/// Whether diagnostics may be coloured: stderr is a terminal and `NO_COLOR`
/// is unset or empty (<https://no-color.org>).
fn colour() -> bool {
    use std::io::IsTerminal;
    std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggestions_find_typos_not_strangers() {
        assert_eq!(suggest("Edd", ["Ed", "Eu", "Lu"]), Some("Ed"));
        assert_eq!(
            suggest("positon", ["position", "look_at"]),
            Some("position")
        );
        assert_eq!(suggest("zzzzzz", ["position", "look_at"]), None);
        assert_eq!(levenshtein("kitten", "sitting"), 3);
    }
}
