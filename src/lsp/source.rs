//! What an editor needs to know about scene text without compiling it:
//! tokens, LSP positions, the dotted name under the cursor, the block the
//! cursor is in, and the definitions (with their `///` docs) and imports of
//! a module. Lexical on purpose: it must answer on half-typed text that
//! does not parse; types come from the compiler (`lang::query`).

use crate::lang::tokens::ident_char;
pub use crate::lang::tokens::{Kind, Token, tokens};

/// The LSP position (0-based line, UTF-16 column) of byte `offset`.
pub fn position(text: &str, offset: usize) -> (u32, u32) {
    let offset = floor_char(text, offset.min(text.len()));
    let before = &text[..offset];
    let line = before.matches('\n').count();
    let start = before.rfind('\n').map_or(0, |p| p + 1);
    let col: usize = before[start..].chars().map(char::len_utf16).sum();
    (line as u32, col as u32)
}

/// The byte offset of an LSP position (clamped to its line and the text).
pub fn offset(text: &str, line: u32, character: u32) -> usize {
    let mut start = 0;
    for _ in 0..line {
        match text[start..].find('\n') {
            Some(n) => start += n + 1,
            None => return text.len(),
        }
    }
    let end = text[start..].find('\n').map_or(text.len(), |n| start + n);
    let mut units = 0;
    for (j, c) in text[start..end].char_indices() {
        if units >= character as usize {
            return start + j;
        }
        units += c.len_utf16();
    }
    end
}

fn floor_char(text: &str, mut i: usize) -> usize {
    while i > 0 && !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn slice<'a>(text: &'a str, t: &Token) -> &'a str {
    &text[t.start..t.end]
}

/// The dotted name the cursor at `offset` is on or just after
/// (`water.se|` → `["water", "se"]`), up to the segment the cursor is in,
/// with the byte range of that last segment.
pub fn path_at(text: &str, offset: usize) -> Option<(Vec<String>, (usize, usize))> {
    let toks = tokens(text);
    let k = toks
        .iter()
        .position(|t| t.kind == Kind::Ident && t.start <= offset && offset <= t.end)?;
    let mut segs = vec![slice(text, &toks[k]).to_string()];
    let mut j = k;
    while j >= 2
        && slice(text, &toks[j - 1]) == "."
        && toks[j - 2].kind == Kind::Ident
        && toks[j - 1].start == toks[j - 2].end
    {
        segs.insert(0, slice(text, &toks[j - 2]).to_string());
        j -= 2;
    }
    Some((segs, (toks[k].start, toks[k].end)))
}

/// Bytes of the identifier characters that end `s`.
fn trailing_ident_len(s: &str) -> usize {
    s.chars()
        .rev()
        .take_while(|c| ident_char(*c))
        .map(char::len_utf8)
        .sum()
}

/// What precedes the cursor for completion: the dotted prefix before a
/// trailing `.` (`water.` → `["water"]`, `std.da` → `["std"]`) and the
/// partial word typed.
pub fn completion_context(text: &str, offset: usize) -> (Vec<String>, String) {
    let offset = floor_char(text, offset.min(text.len()));
    let before = &text[..offset];
    let word_len = trailing_ident_len(before);
    let word = before[before.len() - word_len..].to_string();
    let mut rest = &before[..before.len() - word_len];
    let mut prefix = Vec::new();
    while let Some(r) = rest.strip_suffix('.') {
        let n = trailing_ident_len(r);
        if n == 0 {
            break;
        }
        prefix.insert(0, r[r.len() - n..].to_string());
        rest = &r[..r.len() - n];
    }
    (prefix, word)
}

/// The token just before the partial word at `offset` (for "a number was
/// just written: offer units").
pub fn previous_token(text: &str, offset: usize) -> Option<(Kind, String)> {
    let (_, word) = completion_context(text, offset);
    let at = offset.saturating_sub(word.len());
    tokens(&text[..floor_char(text, at.min(text.len()))])
        .into_iter()
        .rfind(|t| !matches!(t.kind, Kind::Comment | Kind::Doc))
        .map(|t| (t.kind, slice(text, &t).to_string()))
}

/// Whether the identifier ending at `end` is followed by `=` (not `==`):
/// a field being written.
pub fn followed_by_assign(text: &str, end: usize) -> bool {
    let rest = text[end.min(text.len())..].trim_start();
    rest.starts_with('=') && !rest.starts_with("==")
}

/// Whether only blanks separate the start of the line (or a `{`) from the
/// partial word at `offset`: a field name may start here.
pub fn at_field_start(text: &str, offset: usize) -> bool {
    let (prefix, word) = completion_context(text, offset);
    if !prefix.is_empty() {
        return false;
    }
    let offset = floor_char(text, offset.min(text.len()));
    let before = &text[..offset - word.len()];
    let line = before.rsplit('\n').next().unwrap_or("");
    let after_brace = line.rsplit('{').next().unwrap_or(line);
    // A field also starts after the previous field's value on the same
    // line (`{ zenith = 30 deg  ir|`): two spaces or a closing bracket.
    after_brace.trim().is_empty() || line.ends_with("  ")
}

/// The schema name of the innermost block or record the cursor is in
/// (`sun`, `camera`, `lamp`, `detector`, …), from the words before its `{`.
pub fn enclosing_block(text: &str, offset: usize) -> Option<String> {
    let toks = tokens(text);
    let mut stack: Vec<usize> = Vec::new();
    for (k, t) in toks.iter().enumerate() {
        if t.start >= offset {
            break;
        }
        match slice(text, t) {
            "{" => stack.push(k),
            "}" => {
                stack.pop();
            }
            _ => {}
        }
    }
    let open = *stack.last()?;
    let ident = |k: usize| {
        toks.get(k)
            .filter(|t| t.kind == Kind::Ident)
            .map(|t| slice(text, t).to_string())
    };
    let line_start = text[..toks[open].start].rfind('\n').map_or(0, |p| p + 1);
    let first_on_line = toks
        .iter()
        .find(|t| t.start >= line_start && t.kind == Kind::Ident)
        .map(|t| slice(text, t).to_string());
    let candidates = [
        open.checked_sub(1).and_then(ident),
        open.checked_sub(2).and_then(ident),
        first_on_line,
    ];
    candidates
        .into_iter()
        .flatten()
        .find(|n| crate::lang::lower::schema::ALL.iter().any(|s| s.name == n))
}

/// A top-level definition of a module.
#[derive(Clone, Debug, PartialEq)]
pub struct Definition {
    pub name: String,
    /// `param`, `let`, `fn` or `table`.
    pub kind: &'static str,
    /// Byte range of the name.
    pub span: (usize, usize),
    /// The definition's first line, as written.
    pub line: String,
    /// Its `///` comment, the slashes removed.
    pub doc: String,
}

/// An `import` of a module.
#[derive(Clone, Debug, PartialEq)]
pub struct Import {
    /// The name the module goes by here (`water`, or the `as` name).
    pub alias: String,
    /// `std.water`, or the file path as written.
    pub target: String,
    pub is_file: bool,
    /// Byte range of the target (the path string or the dotted name).
    pub span: (usize, usize),
}

/// The top-level definitions of `text`, with their doc comments.
pub fn definitions(text: &str) -> Vec<Definition> {
    let toks = tokens(text);
    let mut out = Vec::new();
    let mut depth = 0i32;
    for (k, t) in toks.iter().enumerate() {
        match slice(text, t) {
            "{" | "(" | "[" => depth += 1,
            "}" | ")" | "]" => depth -= 1,
            _ => {}
        }
        if depth != 0 || t.kind != Kind::Ident {
            continue;
        }
        let kind = match slice(text, t) {
            "param" => "param",
            "let" => "let",
            "fn" => "fn",
            "table" => "table",
            _ => continue,
        };
        let Some(name) = toks.get(k + 1).filter(|n| n.kind == Kind::Ident) else {
            continue;
        };
        let mut doc: Vec<&str> = Vec::new();
        let mut j = k;
        while j > 0 && toks[j - 1].kind == Kind::Doc {
            doc.insert(0, slice(text, &toks[j - 1])[3..].trim());
            j -= 1;
        }
        let line_end = text[t.start..]
            .find('\n')
            .map_or(text.len(), |n| t.start + n);
        out.push(Definition {
            name: slice(text, name).to_string(),
            kind,
            span: (name.start, name.end),
            line: text[t.start..line_end].trim_end().to_string(),
            doc: doc.join("\n"),
        });
    }
    out
}

/// The imports of `text`.
pub fn imports(text: &str) -> Vec<Import> {
    let toks = tokens(text);
    let mut out = Vec::new();
    for (k, t) in toks.iter().enumerate() {
        if t.kind != Kind::Ident || slice(text, t) != "import" {
            continue;
        }
        let Some(first) = toks.get(k + 1) else {
            continue;
        };
        let (target, is_file, span, mut next) = if first.kind == Kind::Str {
            let s = slice(text, first);
            let path = s.trim_matches('"').to_string();
            (path, true, (first.start, first.end), k + 2)
        } else {
            let mut segs = Vec::new();
            let mut j = k + 1;
            while let Some(seg) = toks.get(j).filter(|t| t.kind == Kind::Ident) {
                segs.push(slice(text, seg));
                if toks.get(j + 1).is_some_and(|d| slice(text, d) == ".") {
                    j += 2;
                } else {
                    j += 1;
                    break;
                }
            }
            if segs.is_empty() {
                continue;
            }
            (segs.join("."), false, (first.start, toks[j - 1].end), j)
        };
        let mut alias = if is_file {
            std::path::Path::new(&target)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        } else {
            target.rsplit('.').next().unwrap_or(&target).to_string()
        };
        if toks.get(next).is_some_and(|a| slice(text, a) == "as")
            && let Some(a) = toks.get(next + 1).filter(|a| a.kind == Kind::Ident)
        {
            alias = slice(text, a).to_string();
            next += 2;
        }
        let _ = next;
        out.push(Import {
            alias,
            target,
            is_file,
            span,
        });
    }
    out
}

/// A module's own `//!` comment.
pub fn module_doc(text: &str) -> String {
    text.lines()
        .map_while(|l| l.strip_prefix("//!"))
        .map(str::trim)
        .collect::<Vec<_>>()
        .join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "//! A test.\nimport std.water\nimport \"iops.shoal\" as io\n\n/// Depth of\n/// the floor.\nparam depth = 10 m\nsun { zenith = 30 deg  irradiance = water.sea.a }\nsensor c = camera {\n    fov = 1 deg\n    \n}\n";

    #[test]
    fn positions_round_trip_in_utf16() {
        let text = "let λ2 = 1\n  𝜆 = 2\n";
        for off in [0, 4, 6, 11, 13, text.len()] {
            let (l, c) = position(text, off);
            assert_eq!(offset(text, l, c), off, "{off}");
        }
        // 𝜆 is two UTF-16 units.
        assert_eq!(position(text, text.find(" = 2").unwrap()), (1, 4));
    }

    #[test]
    fn definitions_carry_their_docs_and_imports_their_aliases() {
        let defs = definitions(TEXT);
        assert_eq!(defs.len(), 1);
        assert_eq!(defs[0].name, "depth");
        assert_eq!(defs[0].doc, "Depth of\nthe floor.");
        assert_eq!(defs[0].line, "param depth = 10 m");
        let imps = imports(TEXT);
        assert_eq!(imps[0].alias, "water");
        assert_eq!(imps[0].target, "std.water");
        assert_eq!((imps[1].alias.as_str(), imps[1].is_file), ("io", true));
        assert_eq!(module_doc(TEXT), "A test.");
    }

    #[test]
    fn the_cursor_knows_its_name_and_block() {
        let at = TEXT.find("sea.a").unwrap() + 1;
        let (path, _) = path_at(TEXT, at).unwrap();
        assert_eq!(path, ["water", "sea"]);
        let z = TEXT.find("zenith").unwrap() + 2;
        assert_eq!(enclosing_block(TEXT, z).as_deref(), Some("sun"));
        let blank = TEXT.find("    \n}").unwrap() + 4;
        assert_eq!(enclosing_block(TEXT, blank).as_deref(), Some("camera"));
        assert!(at_field_start(TEXT, blank));
        assert_eq!(enclosing_block(TEXT, TEXT.len()), None);
        let (prefix, word) = completion_context("x = std.da", 10);
        assert_eq!((prefix, word.as_str()), (vec!["std".to_string()], "da"));
        assert_eq!(
            previous_token("depth = 10 ", 11),
            Some((Kind::Number, "10".into()))
        );
    }
}
