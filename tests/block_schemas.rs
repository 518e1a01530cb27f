//! The block schemas (`lang::lower::schema`) drive the lowering's
//! diagnostics and are what editors and the docs list. These tests walk them:
//! every field with a range is refused just outside it (naming the field and
//! the range) and accepted inside; every field a schema declares is
//! documented in docs/language.md.

use shoal::lang::lower::schema::{ALL, BlockSchema, Range, Shown};

/// A small scene with `field = value` written into the block the schema
/// describes (replacing the template's own value for that field).
fn scene(schema: &BlockSchema, field: &str, value: &str) -> String {
    let record = |fields: &[(&str, &str)]| -> String {
        let mut out: Vec<String> = fields
            .iter()
            .filter(|(n, _)| *n != field)
            .map(|(n, v)| format!("{n} = {v}"))
            .collect();
        out.push(format!("{field} = {value}"));
        out.join("  ")
    };
    let mut bands = "bands 550 nm".to_string();
    let mut sun = "sun { zenith = 30 deg  irradiance = 1 W/m^2/nm }".to_string();
    let mut surface = String::new();
    let mut sensor = "sensor r = radiometer { depths = [1 m] }".to_string();
    let mut render = String::new();
    let mut lamp = String::new();
    let mut moon = String::new();
    match schema.name {
        "bands" => bands = format!("bands [540 nm, 560 nm] {{ {} }}", record(&[])),
        "sun" => {
            sun = format!(
                "sun {{ {} }}",
                record(&[("zenith", "30 deg"), ("irradiance", "1 W/m^2/nm")])
            )
        }
        "moon" => {
            moon = format!(
                "moon {{ {} }}",
                record(&[("zenith", "40 deg"), ("irradiance", "1e-6 W/m^2/nm")])
            )
        }
        "surface" => surface = format!("surface {{ {} }}", record(&[])),
        "camera" => {
            sensor = format!(
                "sensor c = camera {{ {} }}",
                record(&[
                    ("position", "(0 m, 0 m, 100 m)"),
                    ("look_at", "(0 m, 0 m, 0 m)"),
                    ("up", "(0, 1, 0)"),
                    ("fov", "10 deg"),
                    ("resolution", "4 x 4"),
                ])
            )
        }
        "radiometer" => {
            sensor = format!(
                "sensor r = radiometer {{ {} }}",
                record(&[("depths", "[1 m]")])
            )
        }
        "render" => render = format!("render {{ {} }}", record(&[])),
        "lamp" => {
            lamp = format!(
                "lamp l {{ {} }}",
                record(&[
                    ("position", "(0 m, 0 m, -12 m)"),
                    ("intensity", "1 W/sr/nm"),
                ])
            )
        }
        other => panic!("no template for `{other}`: add one for its ranged fields"),
    }
    format!(
        "import std.water\n{bands}\n{sun}\n{moon}\n{surface}\nmedium m {{ base = water.sea }}\n\
         bottom {{ depth = 20 m  reflectance = 0.1 }}\n{sensor}\n{render}\n{lamp}\n"
    )
}

/// A value in the range's shown unit, as Shoal text.
fn text(x: f64, shown: Shown) -> String {
    let unit = match shown {
        Shown::Deg => " deg",
        Shown::Metre => " m",
        Shown::Nm => " nm",
        Shown::MetrePerSecond => " m/s",
        Shown::Plain => "",
    };
    format!("{x}{unit}")
}

/// Values just outside the range (its open ends included) and one inside.
fn probes(r: &Range) -> (Vec<f64>, f64) {
    let mut outside = Vec::new();
    if r.lo.is_finite() {
        outside.push(if r.lo_open { r.lo } else { r.lo - 1.0 });
    }
    if r.hi.is_finite() {
        outside.push(if r.hi_open { r.hi } else { r.hi + 1.0 });
    }
    let inside = if r.hi.is_finite() {
        0.5 * (r.lo + r.hi)
    } else {
        r.lo + 1.0
    };
    (outside, inside)
}

fn errors(text: &str) -> Vec<(String, String)> {
    let c = shoal::compile_source("schema.shoal", text, None, &shoal::NoFiles, &[]);
    c.diagnostics
        .iter()
        .filter(|d| d.is_error())
        .map(|d| (d.code.to_string(), d.message.clone()))
        .collect()
}

/// Every ranged field: just outside is a range error that names the field
/// and prints the range; inside compiles.
#[test]
fn every_ranged_field_is_refused_outside_its_range() {
    let mut walked = 0;
    for schema in ALL {
        for spec in schema.fields {
            let Some(r) = spec.range else { continue };
            let (outside, inside) = probes(&r);
            for x in outside {
                let src = scene(schema, spec.name, &text(x, r.shown));
                let errs = errors(&src);
                assert!(
                    errs.iter().any(|(code, msg)| code == "shoal::range::value"
                        && msg.contains(&format!("`{}`", spec.name))
                        && msg.contains(&r.text())),
                    "{}.{} = {x}: {errs:?}\n{src}",
                    schema.name,
                    spec.name
                );
            }
            let src = scene(schema, spec.name, &text(inside, r.shown));
            let errs = errors(&src);
            assert!(
                errs.is_empty(),
                "{}.{} = {inside}: {errs:?}\n{src}",
                schema.name,
                spec.name
            );
            walked += 1;
        }
    }
    assert!(walked >= 8, "only {walked} ranged fields walked");
}

/// A required field left out is a missing-field error naming it, with the
/// schema's example as help (every required field of the blocks with a
/// template here).
#[test]
fn required_fields_are_asked_for_with_their_example() {
    let mut walked = 0;
    for schema in ALL
        .iter()
        .filter(|s| ["sun", "camera", "radiometer"].contains(&s.name))
    {
        for spec in schema.fields {
            let Some(example) = spec.required else {
                continue;
            };
            let src = scene(schema, spec.name, "0").replace(&format!("{} = 0", spec.name), "");
            let c = shoal::compile_source("schema.shoal", &src, None, &shoal::NoFiles, &[]);
            let d = c
                .diagnostics
                .iter()
                .find(|d| {
                    d.code == "shoal::field::missing"
                        && d.message.contains(&format!("`{}`", spec.name))
                })
                .unwrap_or_else(|| {
                    panic!(
                        "{}.{}: no missing-field error\n{src}",
                        schema.name, spec.name
                    )
                });
            assert_eq!(
                d.help.as_deref(),
                Some(example),
                "{}.{}",
                schema.name,
                spec.name
            );
            walked += 1;
        }
    }
    assert!(walked >= 6, "only {walked} required fields walked");
}

/// A misspelt field is reported as unknown with the right name suggested,
/// even where the block then lacks a field it needs (the misspelling is
/// the mistake to point at): every field of every block with a template.
#[test]
fn a_misspelt_field_is_named_with_a_suggestion() {
    let mut walked = 0;
    for schema in ALL.iter().filter(|s| {
        [
            "sun",
            "moon",
            "camera",
            "radiometer",
            "render",
            "lamp",
            "surface",
            "bands",
        ]
        .contains(&s.name)
    }) {
        for spec in schema.fields {
            let typo: String = spec
                .name
                .chars()
                .take(spec.name.chars().count() - 1)
                .collect();
            if typo.len() < 3 || schema.field(&typo).is_some() {
                continue;
            }
            // The template's own value for the field is left out, so a
            // required field is missing too.
            let src = scene(schema, spec.name, "1")
                .replace(&format!("{} = 1", spec.name), &format!("{typo} = 1"));
            let c = shoal::compile_source("schema.shoal", &src, None, &shoal::NoFiles, &[]);
            let want = format!("did you mean `{}`?", spec.name);
            assert!(
                c.diagnostics
                    .iter()
                    .any(|d| d.code == "shoal::field::unknown"
                        && d.message.contains(&format!("`{typo}`"))
                        && d.help.as_deref() == Some(want.as_str())),
                "{}.{typo}: {:?}\n{src}",
                schema.name,
                c.diagnostics
                    .iter()
                    .map(|d| (d.code, &d.message))
                    .collect::<Vec<_>>()
            );
            walked += 1;
        }
    }
    assert!(walked >= 20, "only {walked} misspellings walked");
}

/// docs/language.md names every field of every block (as `name`), so the
/// language reference cannot fall behind the schemas.
#[test]
fn the_language_reference_names_every_field() {
    let doc =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/language.md")).unwrap();
    let mut absent = Vec::new();
    for schema in ALL {
        for name in schema.names() {
            if !doc.contains(&format!("`{name}`")) && !doc.contains(&format!("{name} =")) {
                absent.push(format!("{}.{name}", schema.name));
            }
        }
    }
    assert!(absent.is_empty(), "not in docs/language.md: {absent:?}");
}
