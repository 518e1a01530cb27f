//! Embedding Shoal: compile a scene held in memory, serve its imports from a
//! map (no file access), override a param, render it in memory and read a
//! value, and read structured diagnostics.
//!
//! Run with `cargo run --release --example embed`.

use std::collections::BTreeMap;
use std::path::Path;

/// Serves imported files from memory; anything else is refused.
struct InMemory(BTreeMap<&'static str, &'static str>);

impl shoal::FileResolver for InMemory {
    fn read(&self, path: &Path) -> Result<String, String> {
        let key = path.to_string_lossy();
        self.0
            .get(key.as_ref())
            .map(|s| s.to_string())
            .ok_or_else(|| format!("{key} is not served by this host"))
    }
}

const SCENE: &str = r#"
import std.water
import "iops.shoal"

param a = 0.1 /m

bands 440 nm .. 560 nm step 60 nm
sun { zenith = 30 deg  irradiance = std.solar.extraterrestrial }
medium m { base = water.slab(a = a, b = iops.b_particles) }
sensor profile = radiometer { depths = [0 m, 5 m]  measure = [Ed, Eu] }
"#;

fn main() {
    let host = InMemory(BTreeMap::from([("iops.shoal", "let b_particles = 0.3 /m")]));

    // A good compile, with an override given as Shoal text.
    let ok = shoal::compile_source(
        "scene",
        SCENE,
        None,
        &host,
        &[("a".into(), "0.25 /m".into())],
    );
    let scene = ok.scene.expect("compiles");
    println!(
        "bands: {:?} nm, a = {:?} /m",
        scene.bands.center_nm, scene.medium.slabs[0].a
    );

    // Render it in memory, on this call's own two threads (the result is
    // the same at any count), and read Ed at 5 m.
    let opts = shoal::RenderOptions {
        photons: Some(20_000),
        seed: Some(1),
        threads: Some(2),
        ..Default::default()
    };
    let out = shoal::render(&scene, &opts).expect("renders");
    let profile = &out.radiometers[0];
    let at = profile.depths_m.iter().position(|z| *z == 5.0).unwrap();
    for (b, nm) in profile.bands_nm.iter().enumerate() {
        println!(
            "Ed(5 m, {nm} nm) = {:.4} ± {:.4} W/m^2/nm",
            profile.quantities["Ed"][at][b], profile.stderr["Ed"][at][b]
        );
    }

    // A bad override: the diagnostic is structured (code, message, spans) and
    // can also be rendered as text.
    let bad = shoal::compile_source("scene", SCENE, None, &host, &[("a".into(), "3 m/s".into())]);
    for d in &bad.diagnostics {
        let span = d.span();
        println!(
            "{} [{}] in {} at {}..{}",
            d.message,
            d.code,
            bad.sources.get(span.file).name,
            span.start,
            span.end
        );
    }
    print!("{}", bad.render_diagnostics());

    // The same scene with imports forbidden.
    let none = shoal::compile_source("scene", SCENE, None, &shoal::NoFiles, &[]);
    println!("without file access: {}", none.diagnostics[0].message);
}
