//! Hard cases (issue 6): each must give finite, non-negative results without
//! a panic, and agree with its limit where one is known. Fixed seeds, small
//! photon counts: these are for stability, the accuracy tests live elsewhere.

use shoal::render::{RenderOptions, RenderOutput, render};
use std::path::Path;

const SLAB: &str = "lang_examples/validation/slab.shoal";

fn slab(pairs: &[(&str, &str)]) -> shoal::scene::ir::Scene {
    let sets: Vec<(String, String)> = pairs
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    let c = shoal::compile_file(Path::new(SLAB), &sets);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    c.scene.unwrap()
}

fn source(src: &str) -> shoal::scene::ir::Scene {
    let c = shoal::compile_source("hard", src, None, &shoal::NoFiles, &[]);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    c.scene.unwrap()
}

fn run(scene: &shoal::scene::ir::Scene) -> RenderOutput {
    let out = render(
        scene,
        &RenderOptions {
            stored_photons: Some(20_000),
            ..RenderOptions::default()
        },
    )
    .unwrap();
    for r in &out.radiometers {
        for (q, v) in r.quantities.iter().chain(r.stderr.iter()) {
            for row in v {
                for x in row {
                    assert!(x.is_finite() && *x >= 0.0, "{q} = {x}");
                }
            }
        }
        for (q, v) in r.above_surface.iter() {
            assert!(
                v.iter().all(|x| x.is_finite() && *x >= 0.0),
                "above {q}: {v:?}"
            );
        }
    }
    for (name, img) in &out.cameras {
        assert!(
            img.data.iter().all(|x| x.is_finite() && *x >= 0.0),
            "camera {name}"
        );
    }
    out
}

fn ed(out: &RenderOutput, depth: usize) -> f64 {
    out.radiometers[0].quantities["Ed"][depth][0]
}

#[test]
fn sun_at_zenith_grazing_and_below_the_horizon() {
    let o = run(&slab(&[("sun_zenith", "0 deg"), ("photons", "20000")]));
    assert!(ed(&o, 0) > 0.0);
    let o = run(&slab(&[("sun_zenith", "89.9 deg"), ("photons", "20000")]));
    // Almost everything reflects at grazing incidence; what enters is finite.
    assert!(o.radiometers[0].above_surface["Eu"][0] > 0.0);
    let s = slab(&[("sun_zenith", "95 deg"), ("photons", "2000")]);
    let plan = s.plan();
    assert!(!plan.enabled(shoal::scene::plan::Pass::SunPhotons));
    let o = run(&s);
    assert_eq!(ed(&o, 0), 0.0, "no light at all");
}

#[test]
fn crystal_clear_and_opaque_water() {
    // c = 1e-6 /m: Ed(10 m)/Ed(0) = exp(−1e-5/μw) ≈ 1.
    let o = run(&slab(&[
        ("a", "1e-6 /m"),
        ("b", "0 /m"),
        ("photons", "20000"),
    ]));
    let r = ed(&o, 4) / ed(&o, 0);
    assert!((r - 1.0).abs() < 1e-4, "{r}");
    // c = 1e3 /m, optical depth > 500 at 1 m: nothing deeper, no NaN.
    let o = run(&slab(&[
        ("a", "1e3 /m"),
        ("b", "1 /m"),
        ("photons", "20000"),
    ]));
    assert_eq!(ed(&o, 1), 0.0);
    assert!(ed(&o, 0) > 0.0);
}

#[test]
fn single_scattering_albedo_0_1_and_nearly_1() {
    for (a, b) in [
        ("0.5 /m", "0 /m"),
        ("0 /m", "0.5 /m"),
        ("1e-9 /m", "0.999999999 /m"),
    ] {
        let o = run(&slab(&[
            ("a", a),
            ("b", b),
            ("depth", "20 m"),
            ("photons", "5000"),
        ]));
        let bud = &o.budget;
        assert_eq!(
            bud.escaped_up
                + bud.absorbed_water
                + bud.absorbed_bottom
                + bud.lost_below
                + bud.lost_events
                + bud.masked,
            bud.shot
        );
    }
}

#[test]
fn razor_sharp_and_backward_phase_functions() {
    for p in [
        "hg(0.9999)",
        "hg(-0.9999)",
        "std.particles.petzold",
        "fournier_forand(bb_ratio = 0.001)",
    ] {
        run(&slab(&[
            ("phase", p),
            ("photons", "5000"),
            ("depths", "[0 m, 1 m]"),
        ]));
    }
}

#[test]
fn thin_layer_and_very_deep_column() {
    let src = "import std.water\nbands 550 nm\nsun { zenith = 20 deg irradiance = 1 W/m^2/nm }\n\
               medium m { base = water.slab(a = 0.1 /m, b = 0.1 /m)\n constituent c { a(λ) = 0 /m }\n layer 1 m .. 1.000001 m { c.a = 100 /m } }\n\
               bottom { depth = 10000 m reflectance = 0.5 }\n\
               sensor p = radiometer { depths = [0 m, 1 m, 2 m, 100 m] measure = [Ed, Eu] }\nrender { photons = 20000 }";
    let o = run(&source(src));
    // The 1 µm layer of a = 100 /m has optical depth 1e-4: nearly transparent.
    let r = ed(&o, 2) / ed(&o, 1);
    assert!(r > 0.8, "{r}");
}

#[test]
fn scene_far_from_the_origin() {
    let o = run(&slab(&[("photons", "5000")]));
    let mut s = slab(&[("photons", "5000")]);
    if let shoal::scene::ir::Sensor::Radiometer { at_m, .. } = &mut s.sensors[0] {
        *at_m = [1e6, -1e6];
    }
    let far = run(&s);
    // A horizontally homogeneous scene gives the same profile anywhere.
    assert_eq!(
        o.radiometers[0].quantities["Ed"],
        far.radiometers[0].quantities["Ed"]
    );
}

#[test]
fn a_band_with_zero_source_flux_and_300_bands() {
    let src = "import std.water\nbands [500 nm, 550 nm] { width = 10 nm }\nsun { zenith = 20 deg irradiance(λ) = max(0 W/m^2/nm, (λ - 520 nm) * 1 W/m^2/nm/nm) }\n\
               medium m { base = water.slab(a = 0.1 /m, b = 0.1 /m) }\nsensor p = radiometer { depths = [0 m, 1 m] }\nrender { photons = 5000 }";
    let o = run(&source(src));
    assert_eq!(o.radiometers[0].quantities["Ed"][0][0], 0.0);
    assert!(o.radiometers[0].quantities["Ed"][0][1] > 0.0);
    let src = "import std.water\nbands 401 nm .. 700 nm step 1 nm\nsun { zenith = 20 deg irradiance = std.solar.extraterrestrial }\n\
               medium m { base = water.sea }\nsensor p = radiometer { depths = [0 m, 5 m] measure = [Ed, Eu] }\nrender { photons = 20000 }";
    let s = source(src);
    assert_eq!(s.bands.len(), 300);
    run(&s);
}

#[test]
fn one_photon_and_searches_that_find_nothing() {
    run(&slab(&[("photons", "1")]));
    // A photon map with almost nothing in it: Lu from an empty neighbourhood is 0, not NaN.
    let s = slab(&[("a", "5 /m"), ("b", "0.001 /m"), ("photons", "10")]);
    let out = render(
        &s,
        &RenderOptions {
            stored_photons: Some(1),
            ..RenderOptions::default()
        },
    )
    .unwrap();
    assert!(
        out.radiometers[0].quantities["Lu"]
            .iter()
            .flatten()
            .all(|x| x.is_finite() && *x >= 0.0)
    );
}

#[test]
fn cameras_at_the_surface_under_water_beyond_the_critical_angle_and_horizontal() {
    let base = "import std.water\nbands [450 nm, 550 nm]\nsun { zenith = 30 deg irradiance = 1 W/m^2/nm }\nsky { radiance = 0.05 W/m^2/sr/nm }\n\
                medium m { base = water.slab(a = 0.1 /m, b = 0.2 /m) }\nbottom { depth = 10 m reflectance = 0.3 }\n";
    for cam in [
        // Under water looking up at 60° from the zenith: beyond the critical angle (48°), total internal reflection.
        "position = (0 m, 0 m, -3 m) look_at = (0 m, 1.732 m, -2 m) up = (0, 0, 1)",
        // Exactly at the surface, looking down.
        "position = (0 m, 0 m, 0 m) look_at = (0 m, 0 m, -1 m) up = (0, 1, 0)",
        // Looking exactly horizontal, above and below the water.
        "position = (0 m, 0 m, 2 m) look_at = (10 m, 0 m, 2 m) up = (0, 0, 1)",
        "position = (0 m, 0 m, -2 m) look_at = (10 m, 0 m, -2 m) up = (0, 0, 1)",
    ] {
        let src = format!(
            "{base}sensor c = camera {{ {cam} fov = 30 deg resolution = 6 x 4 }}\nrender {{ quality = draft }}"
        );
        let o = run(&source(&src));
        assert!(
            o.cameras[0].1.data.iter().any(|x| *x > 0.0),
            "{cam}: all black"
        );
    }
}

#[test]
fn boundary_constraint_in_all_six_directions() {
    // A search sphere larger than the slab and the area cuts all six faces.
    let v = shoal::render::boundary::effective_volume(1.0, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]);
    let boxv = (0.1 + 0.2) * (0.3 + 0.4) * (0.5 + 0.6);
    // Every corner of this box lies inside the unit ball, so the cut ball is the box.
    assert!((v - boxv).abs() < 1e-9 * boxv, "{v} vs {boxv}");
}
