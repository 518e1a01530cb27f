//! Every builtin's documented numeric domain, walked (issue 13 item 7):
//! "checks clean" must mean "renders". For each row of
//! `lang::builtins::DOMAINS`, the values at (or just inside) both ends
//! compile without errors and render with finite, non-negative radiometer
//! values, and values just outside are a `shoal::range::value` error at
//! compile time. A domain wider than its model fails the first half (tried:
//! a Fournier–Forand ratio of 0.47, past the slope table, checks clean and
//! fails to render); a missing check fails the second.

use shoal::lang::builtins::{BUILTINS, DOMAINS, Domain};
use shoal::render::{RenderOptions, render};

/// A scene that uses `builtin` with `param` written as `value`.
fn scene(d: &Domain, value: &str) -> String {
    let arg = |p: &str, default: &str| {
        if p == d.param {
            value.to_string()
        } else {
            default.to_string()
        }
    };
    let (phase, sun, surface, n) = (
        "hg(0.9)".to_string(),
        "zenith = 30 deg".to_string(),
        String::new(),
        "1.34".to_string(),
    );
    let (phase, sun, surface, n) = match d.builtin {
        "hg" => (format!("hg({value})"), sun, surface, n),
        "two_term_hg" => (
            format!(
                "two_term_hg(alpha = {}, g1 = {}, g2 = {})",
                arg("alpha", "0.9"),
                arg("g1", "0.9"),
                arg("g2", "-0.5")
            ),
            sun,
            surface,
            n,
        ),
        "fournier_forand" => (
            format!("fournier_forand(bb_ratio = {value})"),
            sun,
            surface,
            n,
        ),
        "ephemeris" => (
            phase,
            format!(
                "position = ephemeris(2024-06-01T16:00Z, lat = {}, lon = {})",
                arg("lat", "36.8 deg"),
                arg("lon", "-76.0 deg")
            ),
            surface,
            n,
        ),
        "jonswap" => (
            phase,
            sun,
            format!(
                "surface {{ waves = jonswap(wind = {}, fetch = {}, gamma = {}) extent = 20 m x 20 m grid = 32 x 32 }}\n",
                arg("wind", "7 m/s"),
                arg("fetch", "15 km"),
                arg("gamma", "3.3")
            ),
            n,
        ),
        "pierson_moskowitz" => (
            phase,
            sun,
            format!(
                "surface {{ waves = pierson_moskowitz(wind = {value}) extent = 20 m x 20 m grid = 32 x 32 }}\n"
            ),
            n,
        ),
        "quan_fry_index" => (
            phase,
            sun,
            surface,
            format!(
                "quan_fry_index(temperature = {}, salinity = {})",
                arg("temperature", "20 degC"),
                arg("salinity", "35 psu")
            ),
        ),
        other => panic!("no test scene for the builtin `{other}`: add one here"),
    };
    format!(
        "import std.water\nbands [450 nm, 550 nm]\n\
         sun {{ {sun} irradiance = 1 W/m^2/nm }}\n{surface}\
         medium m {{ base = water.slab(a = 0.1 /m, b = 0.2 /m, phase = {phase}, n = {n}) }}\n\
         sensor p = radiometer {{ depths = [0 m, 2 m] measure = [Ed, Eu, Eod, Eou, Lu] }}\n"
    )
}

fn literal(d: &Domain, v: f64) -> String {
    if d.unit.is_empty() {
        format!("{v}")
    } else {
        format!("{v} {}", d.unit)
    }
}

/// Values at (inclusive) or just inside (exclusive) both ends, and just
/// outside them.
fn probes(d: &Domain) -> ([f64; 2], [f64; 2]) {
    let span = d.hi - d.lo;
    let eps = 1e-6 * span;
    let inside = if d.inclusive {
        [d.lo, d.hi]
    } else {
        [d.lo + eps, d.hi - eps]
    };
    let outside = if d.inclusive {
        [d.lo - 0.01 * span, d.hi + 0.01 * span]
    } else {
        [d.lo, d.hi]
    };
    (inside, outside)
}

#[test]
fn every_domain_row_names_a_builtin_parameter() {
    for d in DOMAINS {
        let b = BUILTINS
            .iter()
            .find(|b| b.name == d.builtin)
            .unwrap_or_else(|| panic!("{} is not a builtin", d.builtin));
        assert!(
            b.params.iter().any(|p| p.0 == d.param),
            "{} has no parameter {}",
            d.builtin,
            d.param
        );
        assert!(d.lo < d.hi, "{d:?}");
    }
}

#[test]
fn values_inside_every_domain_render_and_values_outside_are_errors() {
    for d in DOMAINS {
        let (inside, outside) = probes(d);
        for v in inside {
            let text = scene(d, &literal(d, v));
            let c = shoal::compile_source("domain.shoal", &text, None, &shoal::NoFiles, &[]);
            assert!(
                !c.has_errors(),
                "{}.{} = {v}: {}\n{text}",
                d.builtin,
                d.param,
                c.render_diagnostics()
            );
            let scene = c.scene.unwrap();
            let opts = RenderOptions {
                photons: Some(3000),
                stored_photons: Some(2000),
                ..RenderOptions::default()
            };
            let out = render(&scene, &opts).unwrap_or_else(|e| {
                panic!(
                    "{}.{} = {v} checks clean but fails to render: {e}",
                    d.builtin, d.param
                )
            });
            for (q, rows) in &out.radiometers[0].quantities {
                for x in rows.iter().flatten() {
                    assert!(
                        x.is_finite() && *x >= 0.0,
                        "{}.{} = {v}: {q} = {x}",
                        d.builtin,
                        d.param
                    );
                }
            }
        }
        for v in outside {
            let text = scene(d, &literal(d, v));
            let c = shoal::compile_source("domain.shoal", &text, None, &shoal::NoFiles, &[]);
            assert!(
                c.diagnostics
                    .iter()
                    .any(|x| x.is_error() && x.code == "shoal::range::value"),
                "{}.{} = {v} outside [{}, {}] was not rejected: {}",
                d.builtin,
                d.param,
                d.lo,
                d.hi,
                c.render_diagnostics()
            );
        }
    }
}
