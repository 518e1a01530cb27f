//! The expected-value estimator of Eu and Eou (src/render/upwelling.rs)
//! against counted plane crossings, with analog photons for both: the same
//! values within 4σ of the two runs together, in scenes that exercise what
//! it must get right — a reflecting bottom (its flights stay counted), a
//! rough surface (flights turned back down by the facets), a tabulated
//! Petzold phase function with its 10⁴ forward peak, a layered depth
//! profile in two bands — and a smaller error per photon where the counted
//! crossings are rare (absorbing water, a peaked phase function).

mod pass_one;

use pass_one::{slab, value};
use shoal::render::integrators::photon_pass::PassOne;
use shoal::scene::ir::Scene;

fn pass(scene: &Scene, photons: u64, seed: u64, expected: bool) -> PassOne {
    pass_one::pass(scene, photons, seed, None, expected)
}

/// Eu (1) and Eou (3) at every plane and band agree; returns the ratio of
/// the counted estimator's variance to the expected one's at the deepest
/// plane for Eu in band 0 (same photon count).
fn compare(label: &str, scene: &Scene, photons: u64) -> f64 {
    let counted = pass(scene, photons, 11, false);
    let expected = pass(scene, photons, 12, true);
    let planes = counted.tally.sum[0].len();
    let bands = scene.bands.len();
    for (q, name) in [(1, "Eu"), (3, "Eou")] {
        for plane in 0..planes {
            for band in 0..bands {
                let (c, sc) = value(&counted, q, plane, band);
                let (e, se) = value(&expected, q, plane, band);
                eprintln!(
                    "{label} {name} plane {plane} band {band}: expected {e:.4e} ± {:.2} %, counted {c:.4e} ± {:.2} %",
                    100.0 * se / e,
                    100.0 * sc / c
                );
                assert!(
                    (e - c).abs() <= 4.0 * sc.hypot(se),
                    "{label} {name} plane {plane} band {band}: expected {e} ± {se} vs counted {c} ± {sc}"
                );
            }
        }
    }
    let (_, sc) = value(&counted, 1, planes - 1, 0);
    let (_, se) = value(&expected, 1, planes - 1, 0);
    (sc / se).powi(2)
}

#[test]
fn over_a_reflecting_bottom_under_waves() {
    let scene = slab(&[
        ("a", "0.1 /m"),
        ("b", "0.9 /m"),
        ("wind", "7 m/s"),
        ("depth", "8 m"),
        ("bottom_albedo", "0.3"),
        ("depths", "[0 m, 2 m, 5 m, 8 m]"),
    ]);
    // The bottom plane's Eu is the floor's own reflection, counted: no gain
    // asked there.
    compare("bottom+waves", &scene, 400_000);
}

#[test]
fn with_a_petzold_phase_function_under_a_low_sun() {
    let scene = slab(&[
        ("a", "0.3 /m"),
        ("b", "0.5 /m"),
        ("phase", "std.particles.petzold"),
        ("sun_zenith", "60 deg"),
        ("depths", "[0 m, 1 m, 4 m]"),
    ]);
    let gain = compare("petzold", &scene, 400_000);
    assert!(gain > 2.0, "variance ratio {gain}");
}

#[test]
fn in_a_layered_profile_in_two_bands() {
    let text = "import std.water\nbands [440 nm, 550 nm]\n\
         sun { zenith = 30 deg irradiance = 1 W/m^2/nm }\n\
         let C(z) = 0.2 + 1.5 * exp(-(z - 17 m)^2 / (2 * (9 m)^2))\n\
         medium m {\n base = water.sea\n constituent phyto {\n\
         a(λ, z) = 0.06 /m * C(z)^0.65 * exp(-0.005 /nm * (λ - 440 nm))\n\
         b(λ, z) = 0.3 /m * C(z)^0.62 * (550 nm / λ)\n phase = hg(0.9)\n }\n}\n\
         bottom { depth = 1000 m reflectance = 0 }\n\
         sensor p = radiometer { depths = [0 m, 5 m, 17 m, 30 m] measure = [Ed, Eu] }\n";
    let c = shoal::compile_source("layered", text, None, &shoal::NoFiles, &[]);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    let scene = c.scene.unwrap();
    assert!(scene.medium.slabs.len() > 10, "a cut profile");
    // Clear, scattering water: upward crossings are common here and the
    // gain small; this case is about agreement across layers and bands.
    compare("layered", &scene, 300_000);
}

/// Where it is for: in ω₀ = 0.2 water a collision survives one time in five
/// and the photon goes up one time in fifty.
#[test]
fn in_absorbing_water_it_cuts_the_variance_tenfold() {
    let scene = slab(&[
        ("a", "0.8 /m"),
        ("b", "0.2 /m"),
        ("sun_zenith", "60 deg"),
        ("depths", "[0 m, 1 m, 3 m]"),
    ]);
    let gain = compare("absorbing", &scene, 400_000);
    assert!(gain > 10.0, "variance ratio {gain}");
}
