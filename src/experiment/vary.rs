//! `--vary NAME=V1,V2,…`: one axis of a sweep.
//!
//! Rules (docs/experiments.md):
//! - values are split on commas at the top level only: commas inside `[…]`,
//!   `(…)`, `{…}` or quotes belong to the value, so
//!   `--vary 'depths=[1 m, 5 m],[2 m, 10 m]'` has two values;
//! - a trailing unit applies to bare numbers: when the last value is a
//!   number followed by a unit (`10m/s`, `10 mg/m^3`) and every other value
//!   is a bare number, the unit is appended to each of them, so
//!   `wind=2,5,10m/s` means `2 m/s, 5 m/s, 10 m/s`; values that already have
//!   a unit, or any non-numeric value, switch the rule off (`1 m, 2` stays
//!   as written and `2` is then type-checked as a plain number);
//! - each value is a Shoal expression, type-checked exactly like `--set`.

/// One axis: a param and the values it takes, in order.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Axis {
    pub name: String,
    pub values: Vec<String>,
    /// Where it came from (`--vary …` text, or `sweep block`), for messages.
    #[serde(skip)]
    pub origin: String,
}

/// Splits at top-level commas (outside brackets and quotes); values are trimmed.
pub fn split_top_level(s: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut depth = 0i32;
    let mut quote = false;
    let mut cur = String::new();
    for c in s.chars() {
        match c {
            '"' => quote = !quote,
            '[' | '(' | '{' if !quote => depth += 1,
            ']' | ')' | '}' if !quote => depth -= 1,
            ',' if !quote && depth == 0 => {
                out.push(cur.trim().to_string());
                cur.clear();
                continue;
            }
            _ => {}
        }
        cur.push(c);
    }
    out.push(cur.trim().to_string());
    out
}

/// Length of the numeric literal at the start of `s` (digits, `_`, one `.`,
/// an exponent), 0 when `s` does not start with a digit (after a sign).
fn number_prefix(s: &str) -> usize {
    let b = s.as_bytes();
    let mut i = 0;
    if i < b.len() && (b[i] == b'-' || b[i] == b'+') {
        i += 1;
    }
    let start = i;
    while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'_') {
        i += 1;
    }
    if i < b.len() && b[i] == b'.' {
        i += 1;
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
    }
    if i == start || !b[start].is_ascii_digit() {
        return 0;
    }
    // Exponent: e/E, optional sign, at least one digit (else `e` is a unit letter).
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        let mut j = i + 1;
        if j < b.len() && (b[j] == b'-' || b[j] == b'+') {
            j += 1;
        }
        let d0 = j;
        while j < b.len() && b[j].is_ascii_digit() {
            j += 1;
        }
        if j > d0 {
            i = j;
        }
    }
    i
}

fn is_bare_number(s: &str) -> bool {
    let n = number_prefix(s);
    n > 0 && n == s.len()
}

/// Applies the trailing-unit rule to split values.
pub fn apply_trailing_unit(values: &mut [String]) {
    let Some(last) = values.last() else { return };
    let n = number_prefix(last);
    if n == 0 {
        return;
    }
    let unit = last[n..].trim().to_string();
    let starts_like_unit = unit
        .chars()
        .next()
        .is_some_and(|c| c.is_alphabetic() || c == '/' || c == '%' || c == 'µ');
    if unit.is_empty() || !starts_like_unit {
        return;
    }
    let k = values.len() - 1;
    if values[..k].iter().all(|v| is_bare_number(v)) {
        for v in &mut values[..k] {
            *v = format!("{v} {unit}");
        }
        values[k] = format!("{} {unit}", &values[k][..n]);
    }
}

/// Parses `NAME=V1,V2,…`.
pub fn parse_vary(text: &str) -> Result<Axis, String> {
    let Some((name, rest)) = text.split_once('=') else {
        return Err(format!("--vary expects NAME=V1,V2,…, got `{text}`"));
    };
    let name = name.trim();
    if name.is_empty() || !name.chars().all(|c| c.is_alphanumeric() || c == '_') {
        return Err(format!("--vary `{text}`: `{name}` is not a param name"));
    }
    let mut values = split_top_level(rest);
    if let Some(i) = values.iter().position(String::is_empty) {
        return Err(format!(
            "--vary `{text}`: value {} of {} is empty",
            i + 1,
            values.len()
        ));
    }
    apply_trailing_unit(&mut values);
    Ok(Axis {
        name: name.to_string(),
        values,
        origin: format!("--vary {text}"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vals(s: &str) -> Vec<String> {
        parse_vary(s).unwrap().values
    }

    #[test]
    fn trailing_unit_applies_to_bare_numbers() {
        assert_eq!(vals("wind=2,5,10m/s"), ["2 m/s", "5 m/s", "10 m/s"]);
        assert_eq!(
            vals("chl=0.1,1,10 mg/m^3"),
            ["0.1 mg/m^3", "1 mg/m^3", "10 mg/m^3"]
        );
        assert_eq!(vals("x=1e-3,2e5 /m"), ["1e-3 /m", "2e5 /m"]);
    }

    #[test]
    fn no_unit_rule_when_values_carry_units_or_are_expressions() {
        assert_eq!(vals("wind=1 m/s,2"), ["1 m/s", "2"]);
        assert_eq!(vals("p=hg(0.9),rayleigh"), ["hg(0.9)", "rayleigh"]);
        assert_eq!(vals("n=1.33,1.34"), ["1.33", "1.34"]);
        assert_eq!(vals("s=2,sqrt(2)"), ["2", "sqrt(2)"]);
    }

    #[test]
    fn commas_inside_brackets_and_calls_stay() {
        assert_eq!(
            vals("depths=[1 m, 5 m],[2 m, 10 m]"),
            ["[1 m, 5 m]", "[2 m, 10 m]"]
        );
        assert_eq!(
            vals("phase=hg(0.9), fournier_forand(bb_ratio = 0.02, n = 1)").len(),
            2
        );
    }

    #[test]
    fn malformed_is_an_error() {
        assert!(parse_vary("wind").is_err());
        assert!(parse_vary("=1,2").is_err());
        assert!(parse_vary("wind=1,,2").is_err());
        assert!(parse_vary("wind=").is_err());
    }
}
