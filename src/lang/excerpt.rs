//! What a diagnostic shows of a file: the lines around its labels, each cut
//! to a window around the label. A 10 MB line, or a whole large file, never
//! reaches the terminal (and never reaches miette, whose underline padding
//! fails beyond 65 535 columns).

/// Bytes of one line shown at most; longer lines are cut around the label.
pub const MAX_LINE: usize = 160;

/// Lines kept on each side of a labelled line (miette shows one).
const CONTEXT: usize = 2;

/// A file's text as a diagnostic shows it, with the labels' byte ranges
/// moved into it. Line numbers are unchanged: lines far from every label
/// are kept as empty lines.
#[derive(Debug)]
pub struct Excerpt {
    pub text: String,
    pub spans: Vec<(usize, usize)>,
    /// For each line cut on its left: (line index, bytes hidden before the
    /// window), so the reported column (miette counts bytes) is the file's,
    /// not the excerpt's.
    hidden: Vec<(usize, usize)>,
}

/// Cuts `text` down to what labels at `spans` (byte ranges) need.
pub fn excerpt(text: &str, spans: &[(usize, usize)]) -> Excerpt {
    // On character boundaries (a label's end inside a `λ` would split it).
    let floor = |p: usize| {
        let mut p = p.min(text.len());
        while !text.is_char_boundary(p) {
            p -= 1;
        }
        p
    };
    let ends: Vec<usize> = spans
        .iter()
        .flat_map(|&(a, b)| [floor(a), floor(b)])
        .collect();
    let label_lines: Vec<usize> = ends
        .iter()
        .map(|&p| bytecount_newlines(&text[..p]))
        .collect();
    let mut out = String::new();
    let mut hidden = Vec::new();
    let mut moved = ends.clone();
    let mut start = 0;
    for (index, line) in text.split_inclusive('\n').enumerate() {
        let body = line.strip_suffix('\n').unwrap_or(line);
        let end = start + body.len();
        let near = label_lines.iter().any(|&l| l.abs_diff(index) <= CONTEXT);
        let (from, to) = if !near {
            (end, end)
        } else if body.len() <= MAX_LINE {
            (start, end)
        } else {
            let anchor = ends
                .iter()
                .copied()
                .find(|&p| (start..=end).contains(&p))
                .unwrap_or(start);
            window(text, start, end, anchor)
        };
        let line_out = out.len();
        if near && from > start {
            out.push('…');
            hidden.push((index, from - start));
        }
        let shown = out.len();
        out.push_str(&text[from..to]);
        if near && to < end {
            out.push('…');
        }
        for (i, &p) in ends.iter().enumerate() {
            if (start..=end).contains(&p) {
                moved[i] = if near {
                    shown + p.clamp(from, to) - from
                } else {
                    line_out
                };
            }
        }
        if line.ends_with('\n') {
            out.push('\n');
        }
        start += line.len();
    }
    Excerpt {
        text: out,
        spans: moved.chunks(2).map(|c| (c[0], c[1].max(c[0]))).collect(),
        hidden,
    }
}

/// An excerpt under its file's name, as miette reads it.
#[derive(Debug)]
pub struct Shown {
    pub name: String,
    pub excerpt: Excerpt,
}

impl miette::SourceCode for Shown {
    fn read_span<'a>(
        &'a self,
        span: &miette::SourceSpan,
        before: usize,
        after: usize,
    ) -> Result<Box<dyn miette::SpanContents<'a> + 'a>, miette::MietteError> {
        let c = self.excerpt.text.read_span(span, before, after)?;
        let column = match self.excerpt.hidden.iter().find(|h| h.0 == c.line()) {
            // The excerpt's column counts the `…` that stands for them.
            Some(&(_, bytes)) => c.column().saturating_sub('…'.len_utf8()) + bytes,
            None => c.column(),
        };
        Ok(Box::new(miette::MietteSpanContents::new_named(
            self.name.clone(),
            c.data(),
            *c.span(),
            c.line(),
            column,
            c.line_count(),
        )))
    }
}

/// A window of at most [`MAX_LINE`] bytes of the line `start..end` that
/// shows `anchor`, on character boundaries.
fn window(text: &str, start: usize, end: usize, anchor: usize) -> (usize, usize) {
    let mut from = anchor.saturating_sub(MAX_LINE / 3).max(start);
    while !text.is_char_boundary(from) {
        from -= 1;
    }
    let mut to = (from + MAX_LINE).min(end);
    while !text.is_char_boundary(to) {
        to -= 1;
    }
    (from, to)
}

fn bytecount_newlines(s: &str) -> usize {
    s.bytes().filter(|&b| b == b'\n').count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_line_is_cut_around_its_label() {
        let text = format!(
            "let a = 1\nlet x = {}oops{}\nlet b = 2\n",
            "1+".repeat(50_000),
            "+1".repeat(50_000)
        );
        let at = text.find("oops").unwrap();
        let e = excerpt(&text, &[(at, at + 4)]);
        assert!(e.text.len() < 3 * MAX_LINE, "{} bytes shown", e.text.len());
        let (a, b) = e.spans[0];
        assert_eq!(&e.text[a..b], "oops");
        assert_eq!(e.text.lines().count(), text.lines().count());
        assert!(e.text.starts_with("let a = 1\n"));
    }

    #[test]
    fn far_lines_are_blank_and_short_files_unchanged() {
        let text: String = (0..100).map(|i| format!("line {i}\n")).collect();
        let at = text.find("line 50").unwrap();
        let e = excerpt(&text, &[(at, at + 7)]);
        assert_eq!(e.text.lines().count(), 100);
        assert_eq!(e.text.lines().nth(50), Some("line 50"));
        assert_eq!(e.text.lines().nth(47), Some(""));
        assert_eq!(e.text.lines().nth(48), Some("line 48"));
        let (a, b) = e.spans[0];
        assert_eq!(&e.text[a..b], "line 50");
        let short = "sun { zenith = 30 deg }\n";
        assert_eq!(excerpt(short, &[(6, 12)]).text, short);
    }
}
