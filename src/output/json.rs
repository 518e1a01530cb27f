//! JSON as Shoal writes it: pretty, in the serialised field order, and with
//! no negative zero. A sum of nothing or a product with −0 can leave `-0.0`
//! in a tally; readers take it for a sign that means something.

use serde::Serialize;

/// `value` as pretty JSON with every `-0.0` number written `0.0`.
pub fn pretty<T: Serialize + ?Sized>(value: &T) -> Result<String, String> {
    serde_json::to_string_pretty(value)
        .map(|s| without_negative_zero(&s))
        .map_err(|e| e.to_string())
}

/// Rewrites the number tokens `-0.0` (and `-0`) of JSON text as positive
/// zero, leaving strings untouched.
fn without_negative_zero(json: &str) -> String {
    let b = json.as_bytes();
    let mut out = String::with_capacity(json.len());
    let mut in_string = false;
    let mut escaped = false;
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if in_string {
            if escaped {
                escaped = false;
            } else if c == b'\\' {
                escaped = true;
            } else if c == b'"' {
                in_string = false;
            }
        } else if c == b'"' {
            in_string = true;
        } else if c == b'-' {
            let end = b[i + 1..]
                .iter()
                .position(|c| {
                    !(c.is_ascii_digit() || matches!(c, b'.' | b'e' | b'E' | b'+' | b'-'))
                })
                .map_or(b.len(), |k| i + 1 + k);
            let token = &json[i..end];
            if token.parse::<f64>().is_ok_and(|x| x == 0.0) {
                out.push_str(&token[1..]);
                i = end;
                continue;
            }
        }
        // Copy whole UTF-8 characters: only ASCII bytes are inspected.
        let len = utf8_len(c);
        out.push_str(&json[i..i + len]);
        i += len;
    }
    out
}

fn utf8_len(first: u8) -> usize {
    match first {
        0x00..=0x7f => 1,
        0xc0..=0xdf => 2,
        0xe0..=0xef => 3,
        _ => 4,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_zero_becomes_zero_and_nothing_else_changes() {
        let v = serde_json::json!({
            "x": [-0.0, 0.0, -1.5, -0.001, 1e-300],
            "name": "a -0.0 \"quoted -0.0\" µ",
        });
        let s = pretty(&v).unwrap();
        let back: serde_json::Value = serde_json::from_str(&s).unwrap();
        let xs = back["x"].as_array().unwrap();
        assert!(xs[0].as_f64().unwrap().is_sign_positive());
        assert_eq!(xs[2].as_f64(), Some(-1.5));
        assert_eq!(xs[3].as_f64(), Some(-0.001));
        assert_eq!(back["name"], v["name"]);
    }
}
