//! Hostile and careless input: every class ends in a diagnostic (exit 1
//! from the CLI), never a crash, a hang or a silently wrong value. Each test
//! runs on the test harness's 2 MB thread, smaller than the CLI's main
//! thread, so "it fits the stack" is checked with margin.

use shoal::lang::syntax::MAX_DEPTH;

/// A one-band slab whose absorption is `a` (an expression in 1/m).
fn slab_with_a(a: &str) -> String {
    format!(
        "import std.water\nbands 550 nm\nsun {{ zenith = 20 deg irradiance = 1 W/m^2/nm }}\n\
         medium m {{ base = water.slab(a = {a}, b = 0.1 /m) }}\n\
         sensor p = radiometer {{ depths = [0 m, 1 m] measure = [Ed] }}\n"
    )
}

fn compile(text: &str) -> shoal::Compiled {
    shoal::compile_source("hostile.shoal", text, None, &shoal::NoFiles, &[])
}

/// The absorption the scene compiled to (one band, one slab).
fn absorption(text: &str) -> f64 {
    let c = compile(text);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    c.scene.unwrap().medium.slabs[0].a[0]
}

/// `text` fails with the diagnostic `code`, and the rendered report (what
/// the CLI prints) is short.
fn refused_with(text: &str, code: &str) {
    let c = compile(text);
    assert!(
        c.diagnostics.iter().any(|d| d.is_error() && d.code == code),
        "expected {code}, got: {}",
        c.render_diagnostics()
    );
    let shown = c.render_diagnostics();
    assert!(shown.len() < 4000, "{} bytes of diagnostics", shown.len());
}

#[test]
fn chains_deeper_than_the_limit_are_refused_not_overflowed() {
    let n = 50_000;
    let cases = [
        ("unary minus", format!("{}0.1 /m", "-".repeat(n))),
        ("power", format!("0.1 /m * {}1", "1^".repeat(n))),
        ("call", format!("water.slab{}", "()".repeat(n))),
        ("member", format!("water{}", ".slab".repeat(n))),
        ("formula", format!("{}0.1 /m", "(λ) => ".repeat(n))),
        (
            "brackets",
            format!("{}0.1 /m{}", "(".repeat(n), ")".repeat(n)),
        ),
    ];
    for (what, a) in cases {
        let c = compile(&slab_with_a(&a));
        assert!(
            c.diagnostics
                .iter()
                .any(|d| d.is_error() && d.code.starts_with("shoal::syntax::")),
            "{what}: {}",
            c.render_diagnostics()
        );
        assert!(c.render_diagnostics().len() < 4000, "{what}");
    }
}

#[test]
fn chains_at_the_limit_still_work() {
    // Depth counts from the definition's value: leave room for the call
    // `water.slab(a = …)` around it.
    let depth = MAX_DEPTH - 8;
    let even = depth - depth % 2;
    let negs = format!("{}0.25 /m", "-".repeat(even));
    assert_eq!(absorption(&slab_with_a(&negs)), 0.25);
    let brackets = format!("{}0.25 /m{}", "(".repeat(depth), ")".repeat(depth));
    assert_eq!(absorption(&slab_with_a(&brackets)), 0.25);
    let powers = format!("0.25 /m * {}1", "1^".repeat(depth));
    assert_eq!(absorption(&slab_with_a(&powers)), 0.25);
}

#[test]
fn flat_sums_and_products_of_any_length_are_one_level() {
    let n = 50_000;
    let terms = vec!["0.00001 /m"; n].join(" + ");
    let a = absorption(&slab_with_a(&terms));
    // The exact left fold, as the nested form evaluates it.
    let expected = (1..n).fold(0.00001, |s, _| s + 0.00001);
    assert_eq!(a, expected);
    // A sum of formulas is one formula looping over its terms.
    let formulas = vec!["0.00001 /m * (λ / 550 nm)"; n].join(" + ");
    let f = format!("import std.water\nlet k(λ) = {formulas}\n");
    let a = absorption(&(f + &slab_with_a("k").replacen("import std.water\n", "", 1)));
    assert!((a - 0.5).abs() < 1e-9, "{a}");
    let product = format!("0.5 /m * {}", vec!["1.0"; n].join(" * "));
    assert_eq!(absorption(&slab_with_a(&product)), 0.5);
    let mixed = vec!["0.00002 /m * 2 / 4"; n].join(" - ");
    let a = absorption(&slab_with_a(&format!("1 /m + {mixed}")));
    assert!((a - (1.0 - 0.00001 * (n as f64 - 2.0))).abs() < 1e-9, "{a}");
}

#[test]
fn runaway_recursion_is_a_diagnostic() {
    let text = format!("fn f(x) = f(x)\n{}", slab_with_a("f(1 /m)"));
    refused_with(&text, "shoal::eval::too_deep");
}

#[test]
fn a_ten_megabyte_line_is_not_printed_whole() {
    // A syntax error at the end of one huge line: the report shows a window.
    let long = format!("1 /m{} +", " + 0 /m".repeat(1_500_000));
    let text = slab_with_a(&long);
    assert!(text.len() > 10_000_000);
    refused_with(&text, "shoal::syntax::unexpected");
    let shown = compile(&text).render_diagnostics();
    // The column reported is the file's, not the excerpt's.
    let column = text.lines().nth(3).unwrap().find(", b = 0.1").unwrap() + 1;
    assert!(
        shown.contains(&format!(":4:{column}]")),
        "column {column}: {shown}"
    );
}
