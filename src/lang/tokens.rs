//! Scene text as tokens, without parsing: identifiers, numbers, strings,
//! comments (doc comments apart) and punctuation, with their byte ranges.
//! For tools that must work on text that does not parse (the language
//! server, the formatter); the compiler itself uses the pest grammar.

/// A token's kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Ident,
    Number,
    Str,
    /// `/// ...` (the text after the slashes).
    Doc,
    /// Any other comment.
    Comment,
    Punct,
}

/// A token: its kind and byte range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Token {
    pub kind: Kind,
    pub start: usize,
    pub end: usize,
}

fn ident_start(c: char) -> bool {
    c.is_alphabetic() || c == '_'
}

/// Whether `c` may continue an identifier.
pub fn ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The tokens of `text` (unknown characters become one-character
/// punctuation; an unterminated string or comment runs to the end).
pub fn tokens(text: &str) -> Vec<Token> {
    let mut out = Vec::new();
    let mut it = text.char_indices().peekable();
    while let Some((i, c)) = it.next() {
        let rest = &text[i..];
        let (kind, end) = if c.is_whitespace() {
            continue;
        } else if rest.starts_with("//") {
            let end = rest.find('\n').map_or(text.len(), |n| i + n);
            let doc = rest.starts_with("///") && !rest.starts_with("////");
            (if doc { Kind::Doc } else { Kind::Comment }, end)
        } else if let Some(body) = rest.strip_prefix("/*") {
            let end = body.find("*/").map_or(text.len(), |n| i + 2 + n + 2);
            (Kind::Comment, end)
        } else if c == '"' {
            let mut end = text.len();
            let mut escaped = false;
            for (j, d) in rest.char_indices().skip(1) {
                if escaped {
                    escaped = false;
                } else if d == '\\' {
                    escaped = true;
                } else if d == '"' {
                    end = i + j + 1;
                    break;
                }
            }
            (Kind::Str, end)
        } else if ident_start(c) {
            let len: usize = rest
                .chars()
                .take_while(|d| ident_char(*d))
                .map(char::len_utf8)
                .sum();
            (Kind::Ident, i + len)
        } else if c.is_ascii_digit() {
            let mut end = i;
            let mut prev = ' ';
            for (j, d) in rest.char_indices() {
                let exp_sign = (d == '-' || d == '+') && (prev == 'e' || prev == 'E');
                let dot = d == '.' && !rest[j..].starts_with("..");
                if d.is_ascii_digit() || d == '_' || dot || d == 'e' || d == 'E' || exp_sign {
                    end = i + j + d.len_utf8();
                    prev = d;
                } else {
                    break;
                }
            }
            (Kind::Number, end)
        } else {
            (Kind::Punct, i + c.len_utf8())
        };
        out.push(Token {
            kind,
            start: i,
            end,
        });
        while it.peek().is_some_and(|(j, _)| *j < end) {
            it.next();
        }
    }
    out
}
