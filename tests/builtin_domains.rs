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
                "position = ephemeris(2024-06-01T16:00Z, lat = {}, lon = {}, elevation = {})",
                arg("lat", "36.8 deg"),
                arg("lon", "-76.0 deg"),
                arg("elevation", "10 m")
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

/// `text` compiles without errors and renders finite, non-negative
/// radiometer values; `what` names the case in a failure.
fn compiles_and_renders(text: &str, what: &str) {
    let c = shoal::compile_source("domain.shoal", text, None, &shoal::NoFiles, &[]);
    assert!(
        !c.has_errors(),
        "{what}: {}\n{text}",
        c.render_diagnostics()
    );
    let opts = RenderOptions {
        photons: Some(3000),
        stored_photons: Some(2000),
        ..RenderOptions::default()
    };
    let out = render(&c.scene.unwrap(), &opts)
        .unwrap_or_else(|e| panic!("{what} checks clean but fails to render: {e}"));
    for (q, rows) in &out.radiometers[0].quantities {
        for x in rows.iter().flatten() {
            assert!(x.is_finite() && *x >= 0.0, "{what}: {q} = {x}");
        }
    }
}

/// `text` is a `shoal::range::value` error at compile time.
fn is_rejected(text: &str, what: &str) {
    let c = shoal::compile_source("domain.shoal", text, None, &shoal::NoFiles, &[]);
    assert!(
        c.diagnostics
            .iter()
            .any(|x| x.is_error() && x.code == "shoal::range::value"),
        "{what} was not rejected: {}",
        c.render_diagnostics()
    );
}

#[test]
fn values_inside_every_domain_render_and_values_outside_are_errors() {
    for d in DOMAINS {
        let (inside, outside) = probes(d);
        for v in inside {
            compiles_and_renders(
                &scene(d, &literal(d, v)),
                &format!("{}.{} = {v}", d.builtin, d.param),
            );
        }
        for v in outside {
            is_rejected(
                &scene(d, &literal(d, v)),
                &format!(
                    "{}.{} = {v} outside [{}, {}]",
                    d.builtin, d.param, d.lo, d.hi
                ),
            );
        }
    }
}

/// How a std-library function enters a scene, and its required arguments.
struct StdUse {
    module: &'static str,
    func: &'static str,
    /// `constituent`, `sky`, `bottom`, `base`, `lamp_spectrum` (a lamp's
    /// intensity times it) or `lamp_beam`: where the call goes.
    place: &'static str,
    args: &'static [(&'static str, &'static str)],
}

/// Every std-library function with parameters. A new one without a row
/// fails `every_std_function_is_walked`.
const STD_USES: &[StdUse] = &[
    StdUse {
        module: "std.particles",
        func: "chlorophyll",
        place: "constituent",
        args: &[("chl", "1 mg/m^3"), ("b550", "0.2 /m")],
    },
    StdUse {
        module: "std.particles",
        func: "particulate",
        place: "constituent",
        args: &[("chl", "1 mg/m^3"), ("b550", "0.2 /m")],
    },
    StdUse {
        module: "std.particles",
        func: "cdom",
        place: "constituent",
        args: &[("a_ref", "0.2 /m"), ("slope", "0.014 /nm")],
    },
    StdUse {
        module: "std.particles",
        func: "nap",
        place: "constituent",
        args: &[
            ("a_ref", "0.05 /m"),
            ("slope", "0.011 /nm"),
            ("b550", "0.5 /m"),
        ],
    },
    StdUse {
        module: "std.particles",
        func: "sediment",
        place: "constituent",
        args: &[("b550", "0.5 /m"), ("bb_ratio", "0.02")],
    },
    StdUse {
        module: "std.sky",
        func: "uniform",
        place: "sky",
        args: &[("radiance", "0.05 W/m^2/sr/nm")],
    },
    StdUse {
        module: "std.sky",
        func: "cardioidal",
        place: "sky",
        args: &[("radiance", "0.05 W/m^2/sr/nm")],
    },
    StdUse {
        module: "std.sky",
        func: "cie_clear",
        place: "sky",
        args: &[("radiance", "0.05 W/m^2/sr/nm")],
    },
    StdUse {
        module: "std.sky",
        func: "tabulated",
        place: "sky",
        args: &[("distribution", "dist.r"), ("radiance", "0.05 W/m^2/sr/nm")],
    },
    StdUse {
        module: "std.bottoms",
        func: "grey",
        place: "bottom",
        args: &[("albedo", "0.3")],
    },
    StdUse {
        module: "std.bottoms",
        func: "sand_like",
        place: "bottom",
        args: &[("r550", "0.3"), ("slope", "0.0005 /nm")],
    },
    StdUse {
        module: "std.lamps",
        func: "blackbody",
        place: "lamp_spectrum",
        args: &[("T", "3000 K")],
    },
    StdUse {
        module: "std.lamps",
        func: "spot",
        place: "lamp_beam",
        args: &[("cone", "20 deg"), ("falloff", "5 deg")],
    },
    StdUse {
        module: "std.lamps",
        func: "tabulated",
        place: "lamp_beam",
        args: &[("angle", "[0 deg, 30 deg]"), ("relative", "[1, 0]")],
    },
    StdUse {
        module: "std.water",
        func: "custom",
        place: "base",
        args: &[],
    },
    StdUse {
        module: "std.water",
        func: "slab",
        place: "base",
        args: &[("a", "0.1 /m"), ("b", "0.2 /m")],
    },
];

/// A std-library parameter's declared domain, as source text.
struct StdDomain {
    module: &'static str,
    func: String,
    param: String,
    unit: String,
    lo: String,
    hi: Option<String>,
}

/// Every `fn` of every std module, with the domains its parameters declare.
fn std_functions() -> Vec<(&'static str, String, Vec<StdDomain>)> {
    use shoal::lang::ast::{Item, TypeAnn};
    let mut out = Vec::new();
    for (key, text) in shoal::lang::stdlib::MODULES {
        let m = shoal::lang::syntax::parse_module(text, shoal::lang::span::FileId(0))
            .unwrap_or_else(|d| panic!("{key}: {}", d.message));
        let slice = |s: shoal::lang::span::Span| text[s.start..s.end].to_string();
        for item in &m.items {
            let Item::Fn(f) = item else { continue };
            if f.params.is_empty() {
                continue;
            }
            let domains = f
                .params
                .iter()
                .filter_map(|p| {
                    let (lo, hi) = p.domain.as_ref()?;
                    let unit = match &p.ty {
                        Some(TypeAnn::Unit(u)) => slice(u.span),
                        _ => String::new(),
                    };
                    Some(StdDomain {
                        module: key,
                        func: f.name.name.clone(),
                        param: p.name.name.clone(),
                        unit,
                        lo: slice(lo.span),
                        hi: hi.as_ref().map(|h| slice(h.span)),
                    })
                })
                .collect();
            out.push((*key, f.name.name.clone(), domains));
        }
    }
    out
}

/// A scene calling `u`'s function with `param` set to the expression `value`.
fn std_scene(u: &StdUse, param: &str, value: &str) -> String {
    let mut args: Vec<String> = u
        .args
        .iter()
        .filter(|(n, _)| *n != param)
        .map(|(n, v)| format!("{n} = {v}"))
        .collect();
    args.push(format!("{param} = ({value})"));
    let call = format!("{}.{}({})", u.module, u.func, args.join(", "));
    let (mut base, mut extra, mut sky, mut bottom) = (
        "water.slab(a = 0.1 /m, b = 0.2 /m)".to_string(),
        String::new(),
        String::new(),
        String::new(),
    );
    match u.place {
        "constituent" => extra = format!("constituent c = {call}"),
        "sky" => sky = format!("sky {{ radiance = {call} }}"),
        "bottom" => bottom = format!("bottom {{ depth = 4 m reflectance = {call} }}"),
        "lamp_spectrum" => {
            sky = format!("lamp l {{ position = (0 m, 0 m, -1 m) intensity = 1 W/sr/nm * {call} }}")
        }
        "lamp_beam" => {
            sky = format!(
                "lamp l {{ position = (0 m, 0 m, -1 m) beam = {call} intensity = 1 W/sr/nm }}"
            )
        }
        _ => base = call,
    }
    format!(
        "import std.water\nimport std.particles\nimport std.sky\nimport std.bottoms\nimport std.lamps\n\
         table dist(zenith: deg) -> (r: 1) {{\n 0 1\n 90 0.4\n}}\n\
         bands [450 nm, 550 nm, 650 nm]\n\
         sun {{ zenith = 30 deg irradiance = 1 W/m^2/nm }}\n{sky}\n\
         medium m {{ base = {base}\n {extra} }}\n{bottom}\n\
         sensor p = radiometer {{ depths = [0 m, 2 m] measure = [Ed, Eu, Eod, Eou, Lu] }}\n"
    )
}

#[test]
fn every_std_function_is_walked() {
    let fns = std_functions();
    for (module, func, _) in &fns {
        assert!(
            STD_USES
                .iter()
                .any(|u| u.module == *module && u.func == *func),
            "{module}.{func} has parameters but no row in STD_USES"
        );
    }
    // Every physical quantity the std library takes has a domain.
    let n: usize = fns.iter().map(|f| f.2.len()).sum();
    assert!(n >= 18, "only {n} declared domains");
}

/// The issue's "checks clean must mean renders" for the std library: each
/// declared domain's ends compile and render finite, non-negative values;
/// a value just outside is a `shoal::range::value` error at the call.
#[test]
fn std_function_domains_render_inside_and_are_errors_outside() {
    for d in std_functions().into_iter().flat_map(|f| f.2) {
        let u = STD_USES
            .iter()
            .find(|u| u.module == d.module && u.func == d.func)
            .unwrap();
        // One of the parameter's unit, as a literal (`1/m` is written `1 /m`).
        let one = match d.unit.strip_prefix('1') {
            _ if d.unit.is_empty() => "1".to_string(),
            Some(rest) => format!("1 {rest}"),
            None => format!("1 {}", d.unit),
        };
        let mut inside = vec![d.lo.clone()];
        let mut outside = vec![format!("({}) - 0.001 * ({one})", d.lo)];
        match &d.hi {
            Some(hi) => {
                inside.push(hi.clone());
                outside.push(format!("({hi}) + 0.001 * ({one})"));
            }
            None => inside.push(format!("({}) + 10 * ({one})", d.lo)),
        }
        let what = format!("{}.{}({} = …)", d.module, d.func, d.param);
        for v in &inside {
            compiles_and_renders(&std_scene(u, &d.param, v), &format!("{what} {v}"));
        }
        for v in &outside {
            is_rejected(&std_scene(u, &d.param, v), &format!("{what} {v}"));
        }
    }
}
