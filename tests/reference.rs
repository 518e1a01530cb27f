//! The reference path tracer (`integrator = path`): checked against analytic
//! single scattering and against pass 1's independent forward estimators,
//! then used to measure the photon map (validation phase IV). Fixed seeds;
//! tolerances from the estimators' standard errors.

use glam::DVec3;
use shoal::optics::fresnel;
use shoal::render::integrators::path::{
    PathTracer, radiance_with_error, upwelling_irradiance, upwelling_scalar_irradiance,
};
use shoal::render::{RenderOptions, medium, render};
use shoal::scene::ir::{Integrator, Scene};

mod pass_one;
use pass_one::slab;

fn hg(g: f64, cos: f64) -> f64 {
    (1.0 - g * g) / (4.0 * std::f64::consts::PI * (1.0 + g * g - 2.0 * g * cos).powf(1.5))
}

/// b ≪ a: the nadir radiance is the single-scattering sum
/// Lu(z) = b β(ψ) E⊥(z) / (c (1 + 1/μw)), E⊥(z) the refracted beam's normal
/// irradiance; multiple scattering adds O(ω) = 0.4 %.
#[test]
fn single_scattering_limit_is_analytic() {
    let (a, b, zen) = (0.5, 0.002, 40.0f64);
    for (phase, g) in [("isotropic", 0.0), ("hg(0.9)", 0.9)] {
        let scene = slab(&[
            ("a", &format!("{a} /m")),
            ("b", &format!("{b} /m")),
            ("phase", phase),
            ("sun_zenith", &format!("{zen} deg")),
        ]);
        let column = medium::Column::new(&scene).unwrap();
        let tracer = PathTracer::new(&scene, &column);
        assert!(tracer.sun_by_next_event());
        for z in [0.0, 2.0] {
            let (l, se) = radiance_with_error(
                &tracer,
                DVec3::new(0.0, 0.0, -z - 1e-9),
                -DVec3::Z,
                20_000,
                3,
                z as u64,
            );
            let expect = single_scattered_nadir(&scene, (a, b, zen, g), z);
            assert!(
                (l[0] - expect).abs() <= 4.0 * se[0] + 0.01 * expect,
                "{phase} z={z}: path {} ± {} vs analytic {expect}",
                l[0],
                se[0]
            );
            assert!(se[0] < 0.02 * expect, "{phase}: stderr {} too large", se[0]);
        }
    }
}

/// Two independent Monte Carlo codes on one scene: the backward tracer's
/// Eu (π × mean radiance over cosine-distributed views) against pass 1's
/// forward plane-crossing tally, with sun and (in the last case) a rough
/// surface.
#[test]
fn path_tracer_eu_matches_forward_tally() {
    for (a, b, phase, bottom, wind) in [
        ("0.1", "0.3", "hg(0.8)", "0", "0 m/s"),
        ("0.2", "0.5", "isotropic", "0", "0 m/s"),
        ("0.05", "0.2", "hg(0.5)", "0.3", "0 m/s"),
        // Rough (issue 18 item 5): the tracer finds the sun through the
        // facets by next-event estimation, pass 1 by sampled facets.
        ("0.1", "0.3", "hg(0.8)", "0.3", "10 m/s"),
    ] {
        let scene = slab(&[
            ("a", &format!("{a} /m")),
            ("b", &format!("{b} /m")),
            ("phase", phase),
            ("depth", "6 m"),
            ("bottom_albedo", bottom),
            ("wind", wind),
            ("depths", "[1 m, 4 m]"),
            ("photons", "400000"),
        ]);
        let opts = RenderOptions::default();
        let lf = shoal::render::trace_light(&scene, &opts).unwrap();
        let out = shoal::render::sense(&scene, &lf, &opts, &|_| true).unwrap();
        let r = &out.radiometers[0];
        let tracer = PathTracer::new(&scene, &lf.column);
        for (i, z) in [1.0, 4.0].into_iter().enumerate() {
            let (eu, se) = upwelling_irradiance(&tracer, DVec3::new(0.0, 0.0, -z), 160_000, 11);
            let (fwd, fse) = (r.quantities["Eu"][i][0], r.stderr["Eu"][i][0]);
            let tol = 4.0 * (se[0] * se[0] + fse * fse).sqrt();
            assert!(
                (eu[0] - fwd).abs() <= tol,
                "a={a} b={b} {phase} ρ={bottom} wind {wind} z={z}: path Eu {} ± {} vs tally {fwd} ± {fse}",
                eu[0],
                se[0]
            );
            eprintln!(
                "a={a} b={b} {phase} ρ={bottom} wind {wind} z={z}: path Eu {:.5} ± {:.5}, tally {fwd:.5} ± {fse:.5}",
                eu[0], se[0]
            );
            assert!(se[0] < 0.05 * fwd, "stderr {} too large to test", se[0]);
        }
    }
}

/// A reflecting bottom (issue 18 item 4): pass 1's Eu, Eou and collision Lu
/// against the backward path tracer, over a dim (ρ = 0.1) and a white
/// (ρ = 1) Lambertian floor, in the water and on the bottom plane itself.
/// Eou is 2π × the mean radiance over uniform downward views, Lu the nadir
/// path: neither shares code with the forward tallies. A floor reflecting
/// ρ/π × the wrong irradiance, or an Eou weight off by a factor, fails.
#[test]
fn reflecting_bottom_matches_the_path_tracer() {
    for rho in ["0.1", "1"] {
        let scene = slab(&[
            ("a", "0.1 /m"),
            ("b", "0.4 /m"),
            ("phase", "hg(0.7)"),
            ("depth", "4 m"),
            ("bottom_albedo", rho),
            ("depths", "[1 m, 3.5 m, 4 m]"),
            ("photons", "400000"),
        ]);
        let opts = RenderOptions::default();
        let lf = shoal::render::trace_light(&scene, &opts).unwrap();
        let out = shoal::render::sense(&scene, &lf, &opts, &|_| true).unwrap();
        let r = &out.radiometers[0];
        let tracer = PathTracer::new(&scene, &lf.column);
        for (i, z) in [1.0, 3.5, 4.0].into_iter().enumerate() {
            // Just above the floor for the bottom plane (paths start in water).
            let pos = DVec3::new(0.0, 0.0, -(z - 1e-6f64).min(z));
            let seed = 20 + i as u64;
            let checks = [
                ("Eu", upwelling_irradiance(&tracer, pos, 200_000, seed), 0.0),
                (
                    "Eou",
                    upwelling_scalar_irradiance(&tracer, pos, 200_000, seed),
                    0.0,
                ),
                // The collision estimator weighs β̃ capped inside 20° of
                // forward (delta-M): ≤ 1.5 % on this slab.
                (
                    "Lu",
                    radiance_with_error(&tracer, pos, -DVec3::Z, 200_000, seed, 1),
                    0.015,
                ),
            ];
            for (k, (path, se), bias) in checks {
                let (fwd, fse) = (r.quantities[k][i][0], r.stderr[k][i][0]);
                let tol = 4.0 * (se[0] * se[0] + fse * fse).sqrt() + bias * fwd;
                eprintln!(
                    "ρ={rho} z={z} {k}: path {:.5} ± {:.5}, pass 1 {fwd:.5} ± {fse:.5}",
                    path[0], se[0]
                );
                assert!(
                    (path[0] - fwd).abs() <= tol && se[0] < 0.015 * fwd,
                    "ρ={rho} z={z} {k}: path {} ± {} vs pass 1 {fwd} ± {fse}",
                    path[0],
                    se[0]
                );
            }
        }
    }
}

/// FFT waves end to end (issue 18 item 5): the validation slab under the
/// wavy camera's Pierson–Moskowitz height field (20 m period) plus its
/// sub-grid slopes, over a grey floor. Pass 1 refracts each photon at its
/// facet of the height field; the path tracer finds the sun through the
/// waves by next-event estimation and its paths leave through the same
/// surface. The light under waves varies across the period (focusing), so
/// the tracer's Eu and Eou are averaged over a 12 × 12 grid of points across
/// it (the error from the points' spread), against pass 1's tallies over the whole square. This test found pass
/// 1 shooting over a 10 m square of the 20 m period, 3–4 % low (the
/// waves' mean slope over half a period is not zero); the radiometers'
/// square is now a whole number of periods (scene::plan).
#[test]
fn fft_waves_path_tracer_matches_forward_tally() {
    let mut scene = slab(&[
        ("a", "0.1 /m"),
        ("b", "0.3 /m"),
        ("phase", "hg(0.8)"),
        ("depth", "6 m"),
        ("bottom_albedo", "0.3"),
        ("depths", "[1 m, 4 m]"),
        ("photons", "1600000"),
    ]);
    let c = shoal::compile_file(
        std::path::Path::new("lang_examples/validation/wavy_camera.shoal"),
        &[("band".to_string(), "[550 nm]".to_string())],
    );
    let waves = c.scene.unwrap().surface;
    assert!(waves.heightfield.is_some(), "the wavy scene has FFT waves");
    scene.surface = waves;
    let opts = RenderOptions::default();
    let lf = shoal::render::trace_light(&scene, &opts).unwrap();
    let out = shoal::render::sense(&scene, &lf, &opts, &|_| true).unwrap();
    let r = &out.radiometers[0];
    let tracer = PathTracer::new(&scene, &lf.column);
    for (i, z) in [1.0, 4.0].into_iter().enumerate() {
        for (k, f) in [
            (
                "Eu",
                upwelling_irradiance as fn(&PathTracer, DVec3, u64, u64) -> _,
            ),
            ("Eou", upwelling_scalar_irradiance),
        ] {
            // The spread of the 144 points' values holds both the paths'
            // noise and the light's variation across the waves.
            let vals: Vec<f64> = (0..144u64)
                .map(|p| {
                    let x = -10.0 + 20.0 * ((p % 12) as f64 + 0.5) / 12.0;
                    let y = -10.0 + 20.0 * ((p / 12) as f64 + 0.5) / 12.0;
                    f(&tracer, DVec3::new(x, y, -z), 3_000, 40 + p).0[0]
                })
                .collect();
            let n = vals.len() as f64;
            let sum = vals.iter().sum::<f64>() / n;
            let var = vals.iter().map(|v| (v - sum).powi(2)).sum::<f64>() / (n - 1.0);
            let se = (var / n).sqrt();
            let (fwd, fse) = (r.quantities[k][i][0], r.stderr[k][i][0]);
            eprintln!("FFT waves z={z} {k}: path {sum:.5} ± {se:.5}, pass 1 {fwd:.5} ± {fse:.5}");
            assert!(se < 0.015 * fwd, "{k}: stderr {se} too large to test");
            assert!(
                (sum - fwd).abs() <= 3.0 * se.hypot(fse),
                "FFT waves z={z} {k}: path {sum} ± {se} vs pass 1 {fwd} ± {fse}"
            );
        }
    }
}

/// Phase IV: the photon-map march (`Lu_march`) against the reference
/// (`Lu_path`) on the validation slab for several (a, b, phase function).
/// Allowed: 4 combined standard errors plus the photon map's bias bound of
/// 5 % (kernel and 5° phase smoothing; docs/validation.md gives the measured
/// bias per case).
#[test]
fn photon_map_matches_reference_on_the_slab() {
    for (a, b, phase) in [
        ("0.1", "0.2", "isotropic"),
        ("0.02", "0.3", "hg(0.7)"),
        ("0.3", "0.3", "rayleigh"),
    ] {
        let pairs = [
            ("a", format!("{a} /m")),
            ("b", format!("{b} /m")),
            ("phase", phase.to_string()),
            ("depths", "[0.5 m, 5 m]".to_string()),
            ("photons", "200000".to_string()),
        ];
        let pairs: Vec<(&str, &str)> = pairs.iter().map(|(k, v)| (*k, v.as_str())).collect();
        let mut scene = slab(&pairs);
        let pm = render(&scene, &RenderOptions::default()).unwrap();
        scene.render.integrator = Integrator::Path;
        let opts = RenderOptions {
            reference_paths: Some(160_000),
            ..RenderOptions::default()
        };
        let pt = render(&scene, &opts).unwrap();
        assert_eq!(
            pt.photons_stored, 0,
            "the reference must not build a photon map"
        );
        let (m, p) = (&pm.radiometers[0], &pt.radiometers[0]);
        for i in 0..2 {
            let (lm, sm) = (m.quantities["Lu_march"][i][0], m.stderr["Lu_march"][i][0]);
            let (lp, sp) = (p.quantities["Lu_path"][i][0], p.stderr["Lu_path"][i][0]);
            // 1.5 % for the photon map's kernel bias (the density is
            // blurred over the search radius; measured −1.0 … +1.1 % here,
            // σ 0.3–0.9 %): a march off by a factor 1.05 fails.
            let tol = 4.0 * (sm * sm + sp * sp).sqrt() + 0.015 * lp;
            eprintln!(
                "a={a} b={b} {phase} depth {i}: march/path − 1 = {:+.2} % (σ {:.2} %)",
                100.0 * (lm / lp - 1.0),
                100.0 * sm.hypot(sp) / lp
            );
            assert!(
                (lm - lp).abs() <= tol,
                "a={a} b={b} {phase} depth {i}: march {lm} ± {sm} vs path {lp} ± {sp}"
            );
        }
    }
}

/// The slab of the march's single-scattering checks: (a, b, sun zenith, g)
/// with HG(g).
const SINGLE: (f64, f64, f64, f64) = (0.5, 0.05, 40.0, 0.9);

/// That slab with `photons` shot.
fn single_scattering_slab(photons: &str) -> Scene {
    let (a, b, zen, g) = SINGLE;
    slab(&[
        ("a", &format!("{a} /m")),
        ("b", &format!("{b} /m")),
        ("phase", &format!("hg({g})")),
        ("sun_zenith", &format!("{zen} deg")),
        ("photons", photons),
    ])
}

/// The closed form of the single-scattered radiance looking straight down
/// at depth `z` in that slab: b β(ψ) E⊥(z) / (c (1 + 1/μw)), E⊥ the
/// refracted beam's normal irradiance.
fn nadir_single_scattering(scene: &Scene, z: f64) -> f64 {
    single_scattered_nadir(scene, SINGLE, z)
}

/// As [`nadir_single_scattering`] for a slab of absorption `a`, scattering
/// `b` (1/m), HG asymmetry `g`, under a sun at `zen` degrees.
fn single_scattered_nadir(scene: &Scene, (a, b, zen, g): (f64, f64, f64, f64), z: f64) -> f64 {
    let n = scene.surface.n_water[0];
    let mu0 = zen.to_radians().cos();
    let mu_w = (1.0 - (1.0 - mu0 * mu0) / (n * n)).sqrt();
    let e_sun = scene.sun().unwrap().irradiance[0];
    let e_perp0 = e_sun * (1.0 - fresnel::reflectance(mu0, 1.0, n)) * mu0 / mu_w;
    let c = a + b;
    b * hg(g, -mu_w) * e_perp0 * (-c * z / mu_w).exp() / (c * (1.0 + 1.0 / mu_w))
}

/// Mean and standard error of `reps` downward marches from depth `z` at
/// points spread over the slab's 8 m square, from random stream `seed`.
fn mean_of_marches(
    m: &shoal::render::integrators::march::Marcher,
    z: f64,
    seed: u64,
    reps: u64,
) -> (f64, f64) {
    let mut vals = Vec::new();
    for k in 0..reps {
        let mut rng = shoal::render::rng::Rng::new(seed, k);
        let x = (rng.next_f64() - 0.5) * 8.0;
        let y = (rng.next_f64() - 0.5) * 8.0;
        vals.push(m.march(DVec3::new(x, y, -z), -DVec3::Z, &mut rng).radiance[0]);
    }
    let mean = vals.iter().sum::<f64>() / reps as f64;
    let var = vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (reps as f64 - 1.0);
    (mean, (var / reps as f64).sqrt())
}

/// The march's single scattering of the sun by next-event estimation
/// against the same analytic sum: with scattering order ≤ 1 and the photons
/// straight from the sun left out of the map, the estimate is the
/// next-event term alone and must match to 1 %; counted twice (the flagged
/// photons kept as well) it would be 2×, and the photon map's own order-1
/// estimate (next-event off) must agree with it within its noise.
#[test]
fn march_single_scattering_by_next_event_is_analytic() {
    use shoal::render::integrators::march::{MarchSettings, Marcher};
    use shoal::render::lights::sun::SunBeam;
    let scene = single_scattering_slab("20000");
    let lf = shoal::render::trace_light(&scene, &RenderOptions::default()).unwrap();
    let map = lf.map.as_ref().expect("a photon map");
    let sun = SunBeam::new(lf.lights.disk().expect("sun up"), &lf.column).expect("flat surface");
    let z = 1.0;
    let expect = nadir_single_scattering(&scene, z);
    let mean_march = |next_event: bool| {
        let settings = MarchSettings {
            max_order: Some(1),
            truncation_deg: 0.0,
            sun_next_event: next_event,
            ..MarchSettings::default()
        };
        let mut m = Marcher::new(
            &lf.column,
            map,
            &scene.bands.width_nm,
            lf.bottom_ed.clone(),
            &lf.plan.propagation_area,
            settings,
        );
        m.sun = Some(&sun);
        mean_of_marches(&m, z, 11, 200)
    };
    let (nee, nee_se) = mean_march(true);
    assert!(
        (nee - expect).abs() < 0.01 * expect + 3.0 * nee_se,
        "next-event single scattering {nee} ± {nee_se} vs analytic {expect}"
    );
    assert!(nee_se < 0.005 * expect, "next-event noise {nee_se}");
    let (map_only, map_se) = mean_march(false);
    eprintln!(
        "order 1: next-event {:+.2} % (σ {:.2} %), map only {:+.2} % (σ {:.2} %)",
        100.0 * (nee / expect - 1.0),
        100.0 * nee_se / expect,
        100.0 * (map_only / expect - 1.0),
        100.0 * map_se / expect
    );
    assert!(
        // Measured −0.2 ± 0.5 %; 1 % covers the kernel's blur.
        (map_only - expect).abs() < 0.01 * expect + 4.0 * map_se,
        "photon map's order 1 {map_only} ± {map_se} vs analytic {expect}"
    );
}

/// The beam radiance estimate (photons gathered along the whole ray, see
/// src/render/integrators/beams) against the same analytic single-scattering sum: the
/// map's order-1 photons only, next-event off, exact HG(0.9) (no
/// truncation), looking down from 1 m so the ray crosses the whole slab.
/// A wrong kernel normalisation, a missing per-nm division or a wrong
/// transmittance would each miss by far more than the 1.5 % + 4σ allowed
/// (measured −0.8 ± 0.3 %: the beam kernel's blur across the ray).
#[test]
fn beam_estimate_of_single_scattering_is_analytic() {
    use shoal::render::integrators::beams::BeamIndex;
    use shoal::render::integrators::march::{MarchSettings, Marcher};
    let scene = single_scattering_slab("40000");
    let opts = RenderOptions {
        keep_photons: true,
        ..RenderOptions::default()
    };
    let lf = shoal::render::trace_light(&scene, &opts).unwrap();
    let map = lf.map.as_ref().expect("a photon map");
    let area = &lf.plan.propagation_area;
    let beams = BeamIndex::build(&lf.stored, map, area.center_m, area.side_m, 100, 2.0);
    let z = 1.0;
    let expect = nadir_single_scattering(&scene, z);
    let settings = MarchSettings {
        max_order: Some(1),
        truncation_deg: 0.0,
        sun_next_event: false,
        beam_k: 100,
        ..MarchSettings::default()
    };
    let m = Marcher::new(
        &lf.column,
        map,
        &scene.bands.width_nm,
        lf.bottom_ed.clone(),
        area,
        settings,
    )
    .with_beams(&beams);
    let (mean, se) = mean_of_marches(&m, z, 13, 400);
    eprintln!(
        "beam order 1: {:+.2} % (σ {:.2} %)",
        100.0 * (mean / expect - 1.0),
        100.0 * se / expect
    );
    assert!(
        se < 0.02 * expect,
        "beam estimate too noisy to test: ± {se}"
    );
    assert!(
        (mean - expect).abs() < 0.015 * expect + 4.0 * se,
        "beam single scattering {mean} ± {se} vs analytic {expect}"
    );
}
