//! The cameras' forward-peak deflection (MarchSettings::peak_deflection)
//! against the reference path tracer, where delta-M is measurably biased: the
//! validation slab camera made turbid and sharply forward-peaked (b = 2 /m,
//! HG(0.9), a = 0.3 /m, floor at 3 m) in 3 bands, both estimators truncating
//! at a wide 90°. Delta-M treats the peak inside the cone as unscattered
//! light, exact only where the radiance is constant across it; here it was
//! measured 6 % low (−6.3, −6.2, −5.8 %), while the walk that follows the
//! peak as real scattering stays within 1 % plus 2σ of it (−1.8 ± 0.5,
//! −1.7 ± 0.7, −1.2 ± 0.7 % against a ±0.5 % reference). The camera is
//! above the water, so multiple scattering comes from the in-scatter cache,
//! whose 54 direction bins smooth this razor-sharp peak: with photon beams
//! instead the walk read −1.3, −1.2, −0.7 % and delta-M −5.3, −5.3, −4.9 %.
//! Fixed seeds.

mod common;

use common::{paired_mean, seed_mean};
use shoal::render::RenderOptions;
use shoal::render::integrators::march::MarchSettings;
use shoal::scene::ir::{Integrator, Scene};
use std::path::Path;

fn scene() -> Scene {
    let sets = [
        ("band", "[450 nm, 500 nm, 620 nm]"),
        ("resolution", "16"),
        ("a", "0.3 /m"),
        ("b", "2 /m"),
        ("phase", "hg(0.9)"),
        ("depth", "3 m"),
    ]
    .map(|(a, b)| (a.to_string(), b.to_string()));
    let c = shoal::compile_file(
        Path::new("lang_examples/validation/slab_camera.shoal"),
        &sets,
    );
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    c.scene.unwrap()
}

/// The photon map's image means (`seeds` seeds) with both estimators
/// truncating at `deg`, deflection on or off.
fn photon_map(s: &Scene, deflection: bool, deg: f64, seeds: u64) -> (Vec<f64>, Vec<f64>) {
    let opts = RenderOptions {
        photons: Some(300_000),
        march: Some(MarchSettings {
            peak_deflection: deflection,
            truncation_deg: deg,
            camera_truncation_deg: deg,
            ..MarchSettings::default()
        }),
        ..RenderOptions::default()
    };
    seed_mean(s, &opts, seeds)
}

#[test]
fn deflection_in_the_forward_peak_is_unbiased_where_delta_m_is_not() {
    let s = scene();
    let mut reference = s.clone();
    reference.render.integrator = Integrator::Path;
    let (want, se) = paired_mean(
        &reference,
        &RenderOptions {
            reference_spp: Some(8192),
            ..RenderOptions::default()
        },
    );
    // Six seeds: the in-scatter cache's kernel spans the whole image, so the
    // image mean is as noisy as one pixel's multiple scattering.
    let (walk, walk_se) = photon_map(&s, true, 90.0, 6);
    let (delta_m, _) = photon_map(&s, false, 90.0, 4);
    eprintln!("path {want:?} ± {se:?}\ndeflection {walk:?} ± {walk_se:?}\ndelta-M {delta_m:?}");
    for b in 0..3 {
        let nm = s.bands.center_nm[b];
        assert!(
            se[b] < 0.01 * want[b] && walk_se[b] < 0.01 * want[b],
            "too noisy to test at {nm} nm: path {} ± {}, walk ± {}",
            want[b],
            se[b],
            walk_se[b]
        );
        // 3 combined σ plus 1 % for the map's kernel and search bias.
        let tol = 3.0 * se[b].hypot(walk_se[b]) + 0.01 * want[b];
        assert!(
            (walk[b] - want[b]).abs() < tol,
            "{nm} nm: deflection {} ± {} vs path {} ± {}",
            walk[b],
            walk_se[b],
            want[b],
            se[b]
        );
        // The test's power: the bias it is there to catch fails it.
        assert!(
            (delta_m[b] - want[b]).abs() > tol,
            "{nm} nm: delta-M at 90° ({}) is within the tolerance ({tol}) of the path tracer ({}): the scene no longer tells the estimators apart",
            delta_m[b],
            want[b]
        );
    }
}
