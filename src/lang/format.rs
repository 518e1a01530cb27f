//! `shoal fmt`: the house layout of scene text.
//!
//! Why token-based and conservative: scenes are experiment definitions kept
//! in git, so a formatter must never change what a scene means, must keep
//! every comment where it is, and must work on text that does not parse
//! (a half-edited file in an editor). It only decides whitespace:
//!
//! - each line is indented four spaces per open `{`, `[` or `(` (a line
//!   that starts with closers is indented to the level they close);
//! - `=` (not `==`, `=>`) has one space on each side, `,` one space after
//!   and none before;
//! - trailing blanks go, runs of blank lines become one, the file starts
//!   with its first line and ends with one newline.
//!
//! Everything else — the spacing between fields on one line, line breaks,
//! the inside of strings and of comments (a block comment's lines are kept
//! as written) — is left alone. Formatting is idempotent: `format(format(t))
//! == format(t)` (tested on every example and diagnostics golden).

use super::tokens::{Kind, Token, tokens};

/// Spaces per level of nesting.
pub const INDENT: usize = 4;

/// `text` in the house layout.
pub fn format(text: &str) -> String {
    let toks = tokens(text);
    let mut out = String::with_capacity(text.len());
    let mut depth: i64 = 0;
    let mut k = 0; // first token not yet passed
    let mut blank_run = 0;
    let mut line_start = 0;
    let mut first = true;
    for raw in text.split_inclusive('\n') {
        let line_end = line_start + raw.len();
        let body = raw.trim_end_matches(['\n', '\r']);
        // Tokens that begin on this line; one that began earlier and runs
        // into it (a block comment, a string) keeps the line as written.
        while k < toks.len() && toks[k].end <= line_start {
            k += 1;
        }
        let inside = k < toks.len() && toks[k].start < line_start;
        let mine: Vec<Token> = toks[k..]
            .iter()
            .take_while(|t| t.start < line_end)
            .copied()
            .collect();
        let line = if inside {
            body.to_string()
        } else if body.trim().is_empty() {
            String::new()
        } else {
            let closers = mine
                .iter()
                .take_while(|t| is(text, t, &["}", "]", ")"]))
                .count() as i64;
            let level = (depth - closers).max(0) as usize;
            format!(
                "{}{}",
                " ".repeat(level * INDENT),
                respace(text, &mine, line_end)
            )
        };
        // A string (or comment) that runs on past this line keeps its
        // trailing blanks: in a string they are part of the value.
        let body_end = line_start + body.len();
        let open_at_end = toks[k..]
            .iter()
            .take_while(|t| t.start < body_end)
            .any(|t| t.end > body_end)
            || (inside && toks[k].end > body_end);
        for t in &mine {
            if is(text, t, &["{", "[", "("]) {
                depth += 1;
            } else if is(text, t, &["}", "]", ")"]) {
                depth -= 1;
            }
        }
        line_start = line_end;
        if line.is_empty() && !inside {
            blank_run += 1;
            continue;
        }
        if blank_run > 0 && !first {
            out.push('\n');
        }
        blank_run = 0;
        first = false;
        if open_at_end {
            out.push_str(&line);
        } else {
            out.push_str(line.trim_end_matches([' ', '\t']));
        }
        out.push('\n');
    }
    out
}

fn is(text: &str, t: &Token, any: &[&str]) -> bool {
    t.kind == Kind::Punct && any.contains(&&text[t.start..t.end])
}

/// One line's tokens with the spacing rules applied; a token that runs past
/// the line (a string or comment opened here) is cut at the line's end.
fn respace(text: &str, toks: &[Token], line_end: usize) -> String {
    let body_end = text[..line_end].trim_end_matches(['\n', '\r']).len();
    let mut out = String::new();
    for (i, t) in toks.iter().enumerate() {
        if i > 0 {
            let gap = &text[toks[i - 1].end.min(body_end)..t.start];
            out.push_str(&gap_between(text, toks, i, gap));
        }
        out.push_str(&text[t.start..t.end.min(body_end)]);
    }
    out
}

/// The whitespace between token `i - 1` and token `i`, written `gap`.
fn gap_between(text: &str, toks: &[Token], i: usize, gap: &str) -> String {
    let (prev, t) = (&toks[i - 1], &toks[i]);
    let assign = |k: usize| is_assign(text, toks, k);
    if is(text, t, &[","]) {
        return String::new();
    }
    if is(text, prev, &[","]) {
        return " ".into();
    }
    if assign(i) || assign(i - 1) {
        return " ".into();
    }
    // A comment after code keeps at least one space.
    if matches!(t.kind, Kind::Comment | Kind::Doc) && gap.is_empty() {
        return " ".into();
    }
    gap.to_string()
}

/// Whether token `k` is an `=` that assigns (not part of `==`, `=>`, `<=`,
/// `>=`, `!=`).
fn is_assign(text: &str, toks: &[Token], k: usize) -> bool {
    let t = &toks[k];
    if !is(text, t, &["="]) {
        return false;
    }
    let touching =
        |o: &Token, chars: &[&str]| (o.end == t.start || o.start == t.end) && is(text, o, chars);
    let before = k.checked_sub(1).map(|j| &toks[j]);
    let after = toks.get(k + 1);
    !(before.is_some_and(|b| b.end == t.start && touching(b, &["=", "<", ">", "!"]))
        || after.is_some_and(|a| a.start == t.end && touching(a, &["=", ">"])))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indents_by_nesting_and_spaces_assignments() {
        let text = "\n\nsun {\nzenith=30 deg\n      irradiance =   1 W/m^2/nm   \n}\n\n\n\nsensor c = camera {\n  look_at = (0 m,0 m , 0 m)\n  }\n";
        let want = "sun {\n    zenith = 30 deg\n    irradiance = 1 W/m^2/nm\n}\n\nsensor c = camera {\n    look_at = (0 m, 0 m, 0 m)\n}\n";
        assert_eq!(format(text), want);
        assert_eq!(format(want), want);
    }

    #[test]
    fn comments_strings_and_arrows_are_kept() {
        let text = "/* a\n      block */\nlet s = \"x=1 ,  y\"   // note,=\nmedium m {\n    // inside\n    base = water.sea   /// doc\n}\n";
        let got = format(text);
        assert!(got.contains("      block */"), "{got}");
        assert!(got.contains("\"x=1 ,  y\"   // note,=\n"), "{got}");
        assert!(got.contains("    // inside\n"), "{got}");
        assert_eq!(format(&got), got);
        // `=>` and `==` are not assignments.
        assert_eq!(format("a=>b\n"), "a=>b\n");
        assert_eq!(format("a==b\n"), "a==b\n");
    }

    #[test]
    fn a_string_across_lines_keeps_its_lines() {
        let text = "let s = \"one\n   two  \n\"\n";
        assert_eq!(format(text), text);
    }

    #[test]
    fn unbalanced_text_still_formats_and_settles() {
        for text in ["}}} x = 1\n", "sun {\n{\n(\n", "\"open\n", "/* open\n"] {
            let once = format(text);
            assert_eq!(format(&once), once, "{text:?}");
        }
    }
}
