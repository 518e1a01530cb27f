//! Camera pixels of the photon map against the reference path tracer
//! (`integrator = path`), which shares no in-scatter code with it: the
//! in-scatter cache (cameras above the water), the beam radiance estimate
//! and the point estimate, on the validation slab
//! camera (flat surface, HG(0.8), a ρ = 0.3 floor at 4 m, seen from the air
//! at 40°) in 3 bands of unequal width, so the n² and Fresnel factors at the
//! surface, the per-nm scaling and the two-step spectral collection are all
//! on the path. Compared per band on the image mean; the reference's error
//! comes from two seeds' per-pixel differences, the map's from the spread of
//! four seeds (its pixels share photons). Fixed seeds. And a wavy
//! variant (validation/wavy_camera.shoal): under FFT waves, looking up
//! toward the sun's forward-scattered glow, where the sun's single
//! scattering comes by next-event estimation through the waves and the
//! photons straight from the sun must be left out of the map's estimate.

use shoal::render::integrators::march::{CACHE_K, MarchSettings};
use shoal::render::{RenderOptions, render};
use shoal::scene::ir::Integrator;
use std::path::Path;

const BANDS: &str = "[450 nm, 500 nm, 620 nm]";

const SLAB: &str = "lang_examples/validation/slab_camera.shoal";
const WAVY: &str = "lang_examples/validation/wavy_camera.shoal";

fn scene(file: &str) -> shoal::scene::ir::Scene {
    let (file, wind) = file.split_once('@').unwrap_or((file, "0 m/s"));
    let sets = [
        ("band", BANDS),
        ("resolution", "16"),
        ("b", "0.3 /m"),
        ("a", "0.1 /m"),
    ]
    .map(|(a, b)| (a.to_string(), b.to_string()));
    let mut sets = sets.to_vec();
    if file == SLAB {
        sets.push(("wind".into(), wind.into()));
    }
    let c = shoal::compile_file(Path::new(file), &sets);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    c.scene.unwrap()
}

/// Per band: the image mean.
fn means(img: &shoal::render::sensors::camera::CameraImage) -> Vec<f64> {
    let n = (img.width * img.height) as f64;
    (0..img.bands)
        .map(|b| img.data.iter().skip(b).step_by(img.bands).sum::<f64>() / n)
        .collect()
}

/// The path tracer's image mean per band and its standard error, from two
/// seeds (the per-pixel differences give each pixel's variance).
fn reference(file: &str, spp: u32) -> (Vec<f64>, Vec<f64>) {
    let mut s = scene(file);
    s.render.integrator = Integrator::Path;
    let imgs: Vec<_> = [1u64, 2]
        .iter()
        .map(|seed| {
            let o = RenderOptions {
                seed: Some(*seed),
                reference_spp: Some(spp),
                ..RenderOptions::default()
            };
            render(&s, &o).unwrap().cameras.remove(0).1
        })
        .collect();
    let (a, b) = (&imgs[0], &imgs[1]);
    let nb = a.bands;
    let n = (a.width * a.height) as f64;
    let mean: Vec<f64> = means(a)
        .iter()
        .zip(means(b))
        .map(|(x, y)| 0.5 * (x + y))
        .collect();
    // Var(mean of the two) per pixel = (A − B)²/4; the image mean's variance
    // is the sum over pixels / n².
    let se = (0..nb)
        .map(|band| {
            let s2: f64 = a
                .data
                .iter()
                .zip(&b.data)
                .skip(band)
                .step_by(nb)
                .map(|(x, y)| (x - y).powi(2) / 4.0)
                .sum();
            s2.sqrt() / n
        })
        .collect();
    (mean, se)
}

/// Seeds of the photon map per comparison: its image mean is not one
/// number per pixel but one per neighbourhood of photons that the pixels
/// share, so its error comes from the spread between seeds (±3–4 % at one
/// seed on the wavy view), not from the pixels.
const MAP_SEEDS: u64 = 4;

/// The photon map's image means against the path tracer's, per band, for
/// each (label, beam_k, cache_k): the mean of [`MAP_SEEDS`] seeds within 3 combined
/// σ (reference and map) plus `slack`.
fn compare(file: &str, estimators: &[(&str, usize, usize)], stored: Option<u64>, slack: f64) {
    let s = scene(file);
    let widths = &s.bands.width_nm;
    assert!(widths[0] != widths[2], "bands of unequal width: {widths:?}");
    let (want, se) = reference(file, 512);
    for &(label, beam_k, cache_k) in estimators {
        let runs: Vec<Vec<f64>> = (1..=MAP_SEEDS)
            .map(|seed| {
                let o = RenderOptions {
                    seed: Some(seed),
                    photons: Some(300_000),
                    stored_photons: stored,
                    march: Some(MarchSettings {
                        beam_k,
                        cache_k,
                        ..MarchSettings::default()
                    }),
                    ..RenderOptions::default()
                };
                means(&render(&s, &o).unwrap().cameras[0].1)
            })
            .collect();
        let k = MAP_SEEDS as f64;
        let got: Vec<f64> = (0..3)
            .map(|b| runs.iter().map(|r| r[b]).sum::<f64>() / k)
            .collect();
        let got_se: Vec<f64> = (0..3)
            .map(|b| {
                let v = runs.iter().map(|r| (r[b] - got[b]).powi(2)).sum::<f64>() / (k - 1.0);
                (v / k).sqrt()
            })
            .collect();
        eprintln!("{file} {label}: photon map {got:?} ± {got_se:?}, path {want:?} ± {se:?}");
        for b in 0..3 {
            assert!(
                se[b] < 0.01 * want[b] && got_se[b] < 0.02 * want[b],
                "too noisy to test: path {} ± {}, map {} ± {}",
                want[b],
                se[b],
                got[b],
                got_se[b]
            );
            let tol = 3.0 * se[b].hypot(got_se[b]) + slack * want[b];
            assert!(
                (got[b] - want[b]).abs() < tol,
                "{file} {label} band {b} ({} nm): photon map {} ± {} vs path {} ± {}",
                s.bands.center_nm[b],
                got[b],
                got_se[b],
                want[b],
                se[b]
            );
        }
    }
}

#[test]
fn photon_map_camera_matches_the_path_tracer_in_three_bands() {
    // 3σ of the reference (≈ 0.6 %) plus 2 % for the photon map's own
    // noise and its kernel and truncation bias (measured ±1 % for the
    // beam, −2 to +1 % for the point estimate, +0.0, −0.9, −1.3 % for the
    // cache, whose 6 × 2 × 2 direction bins were +1.5, +0.5, +0.1 %); a
    // wrong factor of 1.05 fails.
    compare(
        SLAB,
        &[("cache", 300, CACHE_K), ("beam", 300, 0), ("point", 0, 0)],
        None,
        0.02,
    );
}

/// The slab camera over a Cox–Munk surface (7 m/s) seen from the air: the
/// sky reflected by the sub-grid facets, the floor and the water through
/// them (16 surface rays a pixel, facets drawn per ray) against the path
/// tracer's own facet sampling. Same allowance as the flat case.
#[test]
fn photon_map_camera_over_a_rough_surface_matches_the_path_tracer() {
    compare(
        &format!("{SLAB}@7 m/s"),
        &[("cache", 300, CACHE_K), ("beam", 300, 0)],
        None,
        0.02,
    );
}

/// Under waves, looking 31° from the refracted sun: the map alone (direct
/// photons in its estimate, truncated phase function) was 11 % low here
/// (docs/accuracy.md); with the sun by next-event estimation through the
/// waves, the mean of four seeds is within 1 % + 3σ (measured +0.2 ± 0.9,
/// −0.7 ± 0.7, −0.5 ± 0.9 %). Counting the direct photons twice, or
/// dropping the facet weight or Fresnel factor of the crossing, fails.
/// 3 M photons in the map's 10 m square: the 450 nm band gets a sixth of
/// them, and one seed's image mean scatters ±2 %.
#[test]
fn photon_map_camera_under_waves_matches_the_path_tracer() {
    // The camera is in the water: the beam estimate (no cache).
    compare(WAVY, &[("beam", 300, CACHE_K)], Some(3_000_000), 0.01);
}
