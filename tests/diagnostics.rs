//! Golden diagnostics: each `tests/diagnostics/*.shoal` file carries its
//! expected diagnostics inline, in the style of typst's test suite:
//!
//! ```text
//! //! set NAME=EXPR                       (an override, optional)
//! //~ [warning] CODE [@set] "message fragment" [help "help fragment"]
//! ```
//!
//! A `//~` line expects an error (or, with `warning`, a warning) whose
//! primary label starts on the nearest line above it that is not a `//~`
//! line (or, with `@set`, in the override text). Every error must be
//! expected, and every expectation met; a file that expects a warning must
//! expect all of its warnings (elsewhere warnings are not the case's point,
//! e.g. a placeholder the scene uses on the way to its error).

use std::path::Path;

struct Expect {
    warning: bool,
    code: String,
    line: Option<usize>,
    message: String,
    help: Option<String>,
}

fn quoted(s: &str) -> Vec<String> {
    s.split('"')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

fn expectations(text: &str) -> (Vec<(String, String)>, Vec<Expect>) {
    let mut sets = Vec::new();
    let mut out = Vec::new();
    let mut last_code_line = 0;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if let Some(s) = t.strip_prefix("//! set ") {
            let (n, v) = s.split_once('=').expect("set NAME=EXPR");
            sets.push((n.to_string(), v.to_string()));
        } else if let Some(rest) = t.strip_prefix("//~ ") {
            let (warning, rest) = match rest.strip_prefix("warning ") {
                Some(r) => (true, r),
                None => (false, rest),
            };
            let code = rest.split_whitespace().next().unwrap().to_string();
            let q = quoted(rest);
            out.push(Expect {
                warning,
                code,
                line: if rest.contains("@set") {
                    None
                } else {
                    Some(last_code_line)
                },
                message: q[0].clone(),
                help: if rest.contains(" help ") {
                    q.get(1).cloned()
                } else {
                    None
                },
            });
        } else {
            last_code_line = i + 1;
        }
    }
    (sets, out)
}

#[test]
fn every_mistake_gets_its_diagnostic() {
    let dir = Path::new("tests/diagnostics");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "shoal"))
        .collect();
    files.sort();
    assert!(files.len() >= 25, "only {} golden cases", files.len());
    let mut failures = Vec::new();
    for path in &files {
        let text = std::fs::read_to_string(path).unwrap();
        let (sets, expects) = expectations(&text);
        assert!(!expects.is_empty(), "{} has no expectation", path.display());
        let c = shoal::compile_file(path, &sets);
        let strict_warnings = expects.iter().any(|e| e.warning);
        let errors: Vec<_> = c
            .diagnostics
            .iter()
            .filter(|d| d.is_error() || strict_warnings)
            .collect();
        let mut matched = vec![false; errors.len()];
        for e in &expects {
            let hit = errors.iter().position(|d| {
                let span = d.span();
                let file = &c.sources.get(span.file).name;
                let place_ok = match e.line {
                    Some(l) => d.labels.iter().any(|lab| {
                        c.sources.get(lab.span.file).name == path.to_string_lossy()
                            && c.sources.line_col(lab.span.file, lab.span.start).0 == l
                    }),
                    None => file.starts_with("--set"),
                };
                d.is_error() != e.warning
                    && d.code == e.code
                    && d.message.contains(&e.message)
                    && place_ok
                    && e.help
                        .as_ref()
                        .is_none_or(|h| d.help.as_deref().is_some_and(|x| x.contains(h.as_str())))
            });
            match hit {
                Some(i) => matched[i] = true,
                None => failures.push(format!(
                    "{}: expected {} {:?} at line {:?}; got:\n{}",
                    path.display(),
                    e.code,
                    e.message,
                    e.line,
                    c.render_diagnostics()
                )),
            }
        }
        for (i, d) in errors.iter().enumerate() {
            if !matched[i] {
                failures.push(format!(
                    "{}: unexpected {} {} {:?}\n{}",
                    path.display(),
                    if d.is_error() { "error" } else { "warning" },
                    d.code,
                    d.message,
                    c.render_diagnostics()
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n----\n"));
}

#[test]
fn distinct_codes_cover_at_least_25_mistakes() {
    let dir = Path::new("tests/diagnostics");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "shoal") {
            n += expectations(&std::fs::read_to_string(&p).unwrap()).1.len();
        }
    }
    assert!(n >= 25, "{n}");
}
