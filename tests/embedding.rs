//! The curated embedding API (the crate's front page): compile → Scene and
//! diagnostics, `Scene::plan`, `shoal::render` with the call's own options
//! (threads, cancel) and typed errors, `shoal::write_all` as its own step.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

const SCENE: &str = "import std.water
bands 550 nm
sun { zenith = 30 deg  irradiance = 1 W/m^2/nm }
medium m { base = water.slab(a = 0.2 /m, b = 0.3 /m) }
sensor profile = radiometer { depths = [0 m, 3 m]  measure = [Ed, Eu] }
";

fn scene() -> shoal::Scene {
    let c = shoal::compile_source("embed.shoal", SCENE, None, &shoal::NoFiles, &[]);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    c.scene.unwrap()
}

#[test]
fn render_is_the_same_at_any_thread_count_and_writes_apart() {
    let scene = scene();
    let plan = scene.plan();
    assert!(plan.passes.iter().any(|p| p.enabled), "{plan:?}");
    let opts = |threads| shoal::RenderOptions {
        photons: Some(20_000),
        seed: Some(3),
        threads: Some(threads),
        ..Default::default()
    };
    let one = shoal::render(&scene, &opts(1)).unwrap();
    let two = shoal::render(&scene, &opts(2)).unwrap();
    let q = |o: &shoal::RenderOutput| o.radiometers[0].quantities.clone();
    assert_eq!(q(&one), q(&two));
    assert!(one.wall_s > 0.0);
    let dir = tempfile::tempdir().unwrap();
    shoal::write_all(&scene, &[], &one, dir.path()).unwrap();
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap())
            .unwrap();
    assert!(
        report["outputs"]
            .as_object()
            .unwrap()
            .contains_key("profile.json"),
        "{report}"
    );
}

#[test]
fn a_cancelled_render_is_a_typed_error() {
    let opts = shoal::RenderOptions {
        photons: Some(20_000),
        cancel: Some(Arc::new(AtomicBool::new(true))),
        ..Default::default()
    };
    match shoal::render(&scene(), &opts) {
        Err(e) => assert_eq!(e, shoal::RenderError::Cancelled),
        Ok(_) => panic!("a render with its cancel flag set returned results"),
    }
    let zero = shoal::RenderOptions {
        photons: Some(1_000),
        threads: Some(0),
        ..Default::default()
    };
    // 0 threads means one (the pool cannot be empty), not an error.
    assert!(shoal::render(&scene(), &zero).is_ok());
}
