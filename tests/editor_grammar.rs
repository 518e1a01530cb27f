//! The TextMate grammar (editors/vscode/syntaxes/shoal.tmLanguage.json):
//! valid JSON whose rules all compile and whose includes all resolve, and
//! which tokenises every example scene and stdlib module without an
//! `invalid` scope, while a character Shoal never uses is flagged. The
//! tokeniser here follows TextMate's rules (line by line; at each point the
//! earliest match wins, the first rule on a tie; a `begin` rule's `end` is
//! tried first), with fancy-regex standing in for Oniguruma.

use fancy_regex::Regex;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

const GRAMMAR: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/editors/vscode/syntaxes/shoal.tmLanguage.json"
);

enum Rule {
    Match {
        re: Regex,
        name: Option<String>,
        captures: BTreeMap<usize, String>,
    },
    Block {
        begin: Regex,
        end: Regex,
        name: Option<String>,
        patterns: Vec<Rule>,
    },
}

fn compile(src: &str) -> Regex {
    Regex::new(src).unwrap_or_else(|e| panic!("rule {src:?} does not compile: {e}"))
}

/// The rules of a `patterns` list, includes expanded.
fn rules(list: &Value, repo: &serde_json::Map<String, Value>, depth: usize) -> Vec<Rule> {
    assert!(depth < 16, "includes nest too deep");
    let mut out = Vec::new();
    for p in list.as_array().expect("patterns is a list") {
        if let Some(inc) = p.get("include").and_then(Value::as_str) {
            let key = inc.strip_prefix('#').expect("a repository include");
            let target = repo
                .get(key)
                .unwrap_or_else(|| panic!("include {inc} has no repository entry"));
            out.extend(rules(&target["patterns"], repo, depth + 1));
            continue;
        }
        let name = p.get("name").and_then(Value::as_str).map(String::from);
        if let Some(m) = p.get("match").and_then(Value::as_str) {
            let captures = p
                .get("captures")
                .and_then(Value::as_object)
                .map(|c| {
                    c.iter()
                        .map(|(k, v)| (k.parse().unwrap(), v["name"].as_str().unwrap().into()))
                        .collect()
                })
                .unwrap_or_default();
            out.push(Rule::Match {
                re: compile(m),
                name,
                captures,
            });
        } else {
            let begin = p["begin"].as_str().expect("a rule has match or begin");
            let end = p["end"].as_str().expect("a begin rule has an end");
            let patterns = p
                .get("patterns")
                .map_or_else(Vec::new, |ps| rules(ps, repo, depth + 1));
            out.push(Rule::Block {
                begin: compile(begin),
                end: compile(end),
                name,
                patterns,
            });
        }
    }
    out
}

fn grammar() -> Vec<Rule> {
    let g: Value = serde_json::from_str(&std::fs::read_to_string(GRAMMAR).unwrap())
        .expect("the grammar is valid JSON");
    assert_eq!(g["scopeName"], "source.shoal");
    let repo = g["repository"].as_object().unwrap().clone();
    // Every repository entry compiles, whether or not it is included.
    for v in repo.values() {
        rules(&v["patterns"], &repo, 0);
    }
    rules(&g["patterns"], &repo, 0)
}

/// (text, scope) of every token of `text`; text no rule covers has scope "".
fn tokenize(top: &[Rule], text: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut open: Vec<&Rule> = Vec::new();
    for line in text.split('\n') {
        let mut pos = 0;
        while pos < line.len() {
            let inside = open.last().copied();
            let scope_here = match inside {
                Some(Rule::Block { name, .. }) => name.clone().unwrap_or_default(),
                _ => String::new(),
            };
            // The open block's end first, then its (or the top's) rules.
            let mut best: Option<(usize, usize, Option<&Rule>, fancy_regex::Captures)> = None;
            if let Some(Rule::Block { end, .. }) = inside
                && let Some(c) = end.captures_from_pos(line, pos).unwrap()
            {
                let m = c.get(0).unwrap();
                best = Some((m.start(), m.end(), None, c));
            }
            let candidates = match inside {
                Some(Rule::Block { patterns, .. }) => patterns.as_slice(),
                _ => top,
            };
            for r in candidates {
                let re = match r {
                    Rule::Match { re, .. } => re,
                    Rule::Block { begin, .. } => begin,
                };
                if let Some(c) = re.captures_from_pos(line, pos).unwrap() {
                    let m = c.get(0).unwrap();
                    if best.as_ref().is_none_or(|b| m.start() < b.0) {
                        best = Some((m.start(), m.end(), Some(r), c));
                    }
                }
            }
            let Some((s, e, rule, caps)) = best else {
                out.push((line[pos..].to_string(), scope_here));
                break;
            };
            if s > pos {
                out.push((line[pos..s].to_string(), scope_here.clone()));
            }
            match rule {
                None => {
                    out.push((line[s..e].to_string(), scope_here));
                    open.pop();
                }
                Some(Rule::Block { name, .. }) => {
                    out.push((line[s..e].to_string(), name.clone().unwrap_or_default()));
                    open.push(rule.unwrap());
                }
                Some(Rule::Match { name, captures, .. }) => {
                    let whole = name.clone().unwrap_or_default();
                    let mut at = s;
                    for (k, scope) in captures {
                        if let Some(g) = caps.get(*k) {
                            if g.start() > at {
                                out.push((line[at..g.start()].to_string(), whole.clone()));
                            }
                            out.push((line[g.start()..g.end()].to_string(), scope.clone()));
                            at = g.end();
                        }
                    }
                    if e > at {
                        out.push((line[at..e].to_string(), whole));
                    }
                }
            }
            // A rule that matches nothing must not stall the line.
            pos = if e > pos {
                e
            } else {
                pos + line[pos..].chars().next().map_or(1, char::len_utf8)
            };
        }
    }
    out.retain(|(t, _)| !t.is_empty());
    out
}

fn scope_of<'a>(toks: &'a [(String, String)], text: &str) -> &'a str {
    toks.iter()
        .find(|(t, _)| t == text)
        .map(|(_, s)| s.as_str())
        .unwrap_or_else(|| panic!("no token `{text}` in {toks:?}"))
}

fn shoal_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            shoal_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "shoal") {
            out.push(p);
        }
    }
}

#[test]
fn every_example_and_stdlib_module_tokenises_without_invalid_scopes() {
    let g = grammar();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    shoal_files(&root.join("lang_examples"), &mut files);
    shoal_files(&root.join("stdlib"), &mut files);
    assert!(files.len() >= 15, "only {} files", files.len());
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let bad: Vec<_> = tokenize(&g, &text)
            .into_iter()
            .filter(|(_, s)| s.contains("invalid"))
            .collect();
        assert!(bad.is_empty(), "{}: {bad:?}", f.display());
    }
}

#[test]
fn tokens_get_the_scopes_an_editor_colours() {
    let g = grammar();
    let text = "/// The wind.\nimport std.water as w\nparam wind = 5 m/s // gusty\nsun { zenith = 30 deg  irradiance = 0.4 /m * exp(-0.014 /nm * (λ - 440 nm)) }\nlet s = \"a \\\"b\\\"\" /* block\n comment */\n";
    let t = tokenize(&g, text);
    assert_eq!(
        scope_of(&t, "/// The wind."),
        "comment.line.documentation.shoal"
    );
    assert_eq!(scope_of(&t, "import"), "keyword.control.import.shoal");
    assert_eq!(scope_of(&t, "param"), "storage.type.shoal");
    assert_eq!(scope_of(&t, "wind"), "entity.name.variable.shoal");
    assert_eq!(scope_of(&t, "5"), "constant.numeric.shoal");
    assert_eq!(scope_of(&t, "m/s"), "support.constant.unit.shoal");
    assert_eq!(scope_of(&t, "// gusty"), "comment.line.double-slash.shoal");
    assert_eq!(scope_of(&t, "sun"), "keyword.other.block.shoal");
    assert_eq!(scope_of(&t, "zenith"), "variable.other.property.shoal");
    assert_eq!(scope_of(&t, "deg"), "support.constant.unit.shoal");
    assert_eq!(scope_of(&t, "exp"), "entity.name.function.shoal");
    assert_eq!(scope_of(&t, "λ"), "variable.language.shoal");
    assert_eq!(scope_of(&t, "\\\""), "constant.character.escape.shoal");
    assert_eq!(scope_of(&t, " comment "), "comment.block.shoal");
    assert_eq!(scope_of(&t, "*/"), "comment.block.shoal");
    // The unit after a bare `/`.
    assert!(
        t.iter()
            .any(|(x, s)| x == "m" && s == "support.constant.unit.shoal")
    );
}

#[test]
fn every_unit_is_coloured_as_one_and_stray_characters_are_invalid() {
    let g = grammar();
    for u in shoal::lang::units::names() {
        let t = tokenize(&g, &format!("x = 2 {u}\n"));
        assert_eq!(scope_of(&t, u), "support.constant.unit.shoal", "unit {u}");
    }
    for stray in ["$", "#", "@", ";", "?", "`", "!", "<", "&"] {
        let t = tokenize(&g, &format!("sun {{ zenith = 30 deg {stray} }}\n"));
        assert!(
            t.iter()
                .any(|(x, s)| x == stray && s.starts_with("invalid.")),
            "{stray}: {t:?}"
        );
    }
}
