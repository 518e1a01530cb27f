//! Every example scene checks clean and compiles to the same IR bytes twice;
//! mutated examples and random bytes never panic the compiler.

use proptest::prelude::*;
use std::path::{Path, PathBuf};

fn examples() -> Vec<PathBuf> {
    let mut v = Vec::new();
    for d in ["lang_examples", "lang_examples/validation"] {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "shoal") {
                v.push(p);
            }
        }
    }
    v.sort();
    v
}

#[test]
fn every_example_checks_clean_and_compiles_deterministically() {
    let ex = examples();
    for name in [
        "harbor",
        "clear_ocean",
        "diver",
        "aerial_hyperspectral",
        "slab",
    ] {
        assert!(
            ex.iter().any(|p| p.file_stem().unwrap() == name),
            "missing example {name}"
        );
    }
    for p in &ex {
        let a = shoal::compile_file(p, &[]);
        assert!(
            !a.has_errors(),
            "{}:\n{}",
            p.display(),
            a.render_diagnostics()
        );
        let b = shoal::compile_file(p, &[]);
        let ja = serde_json::to_string(&a.scene.unwrap()).unwrap();
        let jb = serde_json::to_string(&b.scene.unwrap()).unwrap();
        assert_eq!(ja, jb, "{} IR is not deterministic", p.display());
    }
}

#[test]
fn slab_accepts_the_documented_overrides() {
    let slab = Path::new("lang_examples/validation/slab.shoal");
    for (n, v) in [
        ("phase", "std.particles.petzold"),
        ("phase", "rayleigh"),
        ("phase", "std.water.phase"),
        ("phase", "hg(-0.5)"),
        ("depths", "[1 m, 5 m, 10 m]"),
        ("wind", "8m/s"),
        ("a", "0.5 /m"),
        ("band", "[440 nm]"),
    ] {
        let c = shoal::compile_file(slab, &[(n.into(), v.into())]);
        assert!(
            !c.has_errors(),
            "--set {n}={v}:\n{}",
            c.render_diagnostics()
        );
    }
}

#[test]
fn a_host_can_serve_imports_from_memory_or_forbid_them() {
    struct Mem;
    impl shoal::FileResolver for Mem {
        fn read(&self, p: &Path) -> Result<String, String> {
            if p.ends_with("lib.shoal") {
                Ok("let k = 0.2 /m".into())
            } else {
                Err("not found".into())
            }
        }
    }
    let src = "import std.water\nimport \"lib.shoal\"\nbands 550 nm\nsun { zenith = 0 deg irradiance = 1 W/m^2/nm }\nmedium m { base = water.slab(a = lib.k, b = 0 /m) }";
    let c = shoal::compile_source("mem", src, None, &Mem, &[]);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    assert_eq!(c.scene.unwrap().medium.slabs[0].a, vec![0.2]);
    let c = shoal::compile_source("mem", src, None, &shoal::NoFiles, &[]);
    assert!(
        c.diagnostics
            .iter()
            .any(|d| d.code == "shoal::import::file")
    );
}

fn harbor() -> String {
    std::fs::read_to_string("lang_examples/harbor.shoal").unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn mutated_examples_never_panic(pos in 0usize..4000, len in 0usize..40, ins in "[ -~λ{}()\\[\\]=.,/^*-]{0,12}") {
        let src = harbor();
        let mut s: Vec<char> = src.chars().collect();
        let p = pos.min(s.len());
        let e = (p + len).min(s.len());
        s.splice(p..e, ins.chars());
        let text: String = s.into_iter().collect();
        let c = shoal::compile_source("fuzz", &text, None, &shoal::NoFiles, &[]);
        // Either a scene or at least one error, never both missing.
        prop_assert!(c.scene.is_some() || c.has_errors());
    }

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        let text = String::from_utf8_lossy(&bytes);
        let c = shoal::compile_source("fuzz", &text, None, &shoal::NoFiles, &[]);
        prop_assert!(c.scene.is_some() || c.has_errors());
    }
}

#[test]
fn deep_nesting_is_an_error_not_a_stack_overflow() {
    let s = format!(
        "param p = {}1{}\nbands 550 nm",
        "(".repeat(10_000),
        ")".repeat(10_000)
    );
    let c = shoal::compile_source("deep", &s, None, &shoal::NoFiles, &[]);
    assert!(c.has_errors());
    let s = format!("param p = {}1\nbands 550 nm", "-".repeat(5_000));
    let c = shoal::compile_source("deep", &s, None, &shoal::NoFiles, &[]);
    let _ = c.has_errors();
}

#[test]
fn a_mesh_object_is_loaded_at_compile_time_and_placed() {
    let src = "import std.water\nbands 550 nm\nsun { zenith = 0 deg irradiance = 1 W/m^2/nm }\nmedium m { base = water.sea }\nobject pier = mesh(\"pier.glb\", material = lambertian(0.3), position = (10 m, -5 m, 0.5 m), scale = 2, rotate = 30 deg)\nobject plain = mesh(\"pier.glb\")";
    let dir = Some(std::path::PathBuf::from("lang_examples"));
    let c = shoal::compile_source("mem", src, dir.clone(), &shoal::FsResolver, &[]);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    let scene = c.scene.unwrap();
    let (o, plain) = (&scene.objects[0], &scene.objects[1]);
    assert_eq!(o.mesh, "lang_examples/pier.glb");
    assert_eq!(o.placement.position_m, [10.0, -5.0, 0.5]);
    assert_eq!(o.placement.scale, 2.0);
    assert!((o.placement.rotate_z_deg - 30.0).abs() < 1e-12);
    assert_eq!(plain.placement, shoal::scene::ir::Placement::default());
    let bytes = std::fs::read("lang_examples/pier.glb").unwrap();
    assert_eq!(o.mesh_sha256, shoal::output::report::sha256_hex(&bytes));
    // The renderer's load from the IR: the placement moves the pier.
    let m =
        shoal::render::geometry::Mesh::load(Path::new(&o.mesh), &(&o.placement).into()).unwrap();
    let (lo, hi) = m.bounds();
    assert!((hi.z - (0.5 + 2.0 * 1.5)).abs() < 1e-9 && (lo.z - (0.5 - 14.0)).abs() < 1e-9);
    assert!(((lo + hi) / 2.0 - glam::DVec3::new(10.0, -5.0, (lo.z + hi.z) / 2.0)).length() < 1e-9);
    // IR written before placements existed still reads, with the defaults.
    let old = r#"{"name":"p","mesh":"pier.glb","material":{"kind":"lambertian","reflectance":[0.2]},"src":{"file":"x","start":0,"end":1}}"#;
    let o: shoal::scene::ir::Object = serde_json::from_str(old).unwrap();
    assert_eq!(o.placement, shoal::scene::ir::Placement::default());
    assert!(o.mesh_sha256.is_empty());
    // A host that serves no binary files gets a diagnostic, not a crash.
    let c = shoal::compile_source("mem", src, dir, &shoal::NoFiles, &[]);
    assert!(c.diagnostics.iter().any(|d| d.code == "shoal::mesh::read"));
}
