//! Above-surface radiance: the water-leaving radiance Lw by next-event
//! estimation in pass 1, against a closed form (a pure absorber over a
//! Lambertian bottom) and against the reference path tracer traced from the
//! sensor (a different code path for Fresnel, n² and the view geometry);
//! the surface-reflected Lsr against the Fresnel mirror; Lt = Lw + Lsr.
//! Fixed seeds; tolerances from the estimators' standard errors.

use shoal::optics::fresnel;
use shoal::render::{RenderOptions, render};
use std::path::Path;

const SLAB: &str = "lang_examples/validation/slab.shoal";
const SLAB_CAMERA: &str = "lang_examples/validation/slab_camera.shoal";

fn compile(file: &str, pairs: &[(&str, &str)]) -> shoal::scene::ir::Scene {
    let sets: Vec<(String, String)> = pairs
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    let c = shoal::compile_file(Path::new(file), &sets);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    c.scene.unwrap()
}

/// cos of the in-water angle whose light leaves at view zenith `zen_deg`.
fn mu_water(zen_deg: f64, n: f64) -> f64 {
    let s = zen_deg.to_radians().sin() / n;
    (1.0 - s * s).sqrt()
}

/// A pure absorber over a Lambertian bottom of albedo ρ at depth D, lit by
/// the sun alone through a flat surface: the bottom's radiance is ρE/π with
/// E the direct beam plus what the surface reflects back down (each round
/// trip a factor ρ·2∫ r(μ) e^{−2aD/μ} μ dμ, r the internal Fresnel
/// reflectance, total beyond the critical angle), and
///   Lw(θv) = ρE/π · e^{−aD/μv} · (1 − r(μv)) / n².
/// Three bands of unequal width and two views; every factor (n², Fresnel,
/// the slant path, the per-nm scaling) is checked to < 1 %.
#[test]
fn water_leaving_radiance_of_a_pure_absorber_over_a_bright_floor() {
    let (a, d, rho, zen_sun) = (0.3, 2.0, 0.5, 30.0f64);
    for view in [(0.0, 0.0), (40.0, 90.0)] {
        let scene = compile(
            SLAB,
            &[
                ("a", &format!("{a} /m")),
                ("b", "0 /m"),
                ("depth", &format!("{d} m")),
                ("bottom_albedo", &format!("{rho}")),
                ("band", "[450 nm, 500 nm, 620 nm]"),
                ("depths", "[0 m]"),
                ("view", &format!("({} deg, {} deg)", view.0, view.1)),
                ("photons", "1000000"),
            ],
        );
        let widths = &scene.bands.width_nm;
        assert!(widths[0] != widths[2], "bands of unequal width: {widths:?}");
        let out = render(&scene, &RenderOptions::default()).unwrap();
        let r = &out.radiometers[0];
        for b in 0..3 {
            let n = scene.surface.n_water[b];
            let mu0 = zen_sun.to_radians().cos();
            let mu_s = mu_water(zen_sun, n);
            let e_bottom = r.above_surface["Ed"][b]
                * (1.0 - fresnel::reflectance(mu0, 1.0, n))
                * (-a * d / mu_s).exp();
            // 2∫ r(μ) e^{−2aD/μ} μ dμ by the midpoint rule.
            let m = 20_000;
            let round_trip: f64 = (0..m)
                .map(|i| {
                    let mu = (i as f64 + 0.5) / m as f64;
                    2.0 * fresnel::reflectance(mu, n, 1.0) * (-2.0 * a * d / mu).exp() * mu
                })
                .sum::<f64>()
                / m as f64;
            let e = e_bottom / (1.0 - rho * round_trip);
            let mu_v = mu_water(view.0, n);
            let t = 1.0 - fresnel::reflectance(mu_v, n, 1.0);
            let want = rho * e / std::f64::consts::PI * (-a * d / mu_v).exp() * t / (n * n);
            let got = r.above_surface["Lw"][b];
            let se = r.above_surface_stderr["Lw"][b];
            assert!(se < 0.004 * want, "σ {se} too large for {want}");
            assert!(
                (got - want).abs() < 4.0 * se + 1e-4 * want,
                "view {view:?} band {b}: Lw {got} vs {want} (σ {se})"
            );
            // No sky: nothing to reflect (the sun's mirror image is not in view).
            assert_eq!(r.above_surface["Lsr"][b], 0.0);
            assert_eq!(r.above_surface["Lt"][b], got);
        }
    }
}

/// Scattering water over a grey floor, an oblique view: the pass-1
/// next-event Lw against the reference tracer's Lw_path, which traces from
/// the sensor through the surface. Both use the same scene optics and
/// nothing else: a wrong factor in either path's Fresnel, n² or geometry
/// fails.
#[test]
fn water_leaving_radiance_agrees_with_the_path_tracer() {
    let scene = compile(
        SLAB,
        &[
            ("a", "0.1 /m"),
            ("b", "0.3 /m"),
            ("phase", "hg(0.8)"),
            ("depth", "5 m"),
            ("bottom_albedo", "0.3"),
            ("depths", "[0 m]"),
            ("view", "(35 deg, 60 deg)"),
            ("photons", "1000000"),
        ],
    );
    let nee = render(&scene, &RenderOptions::default()).unwrap();
    let mut reference = scene.clone();
    reference.render.integrator = shoal::scene::ir::Integrator::Path;
    let opts = RenderOptions {
        reference_paths: Some(200_000),
        ..RenderOptions::default()
    };
    let path = render(&reference, &opts).unwrap();
    let (a, sa) = (
        nee.radiometers[0].above_surface["Lw"][0],
        nee.radiometers[0].above_surface_stderr["Lw"][0],
    );
    let (b, sb) = (
        path.radiometers[0].above_surface["Lw_path"][0],
        path.radiometers[0].above_surface_stderr["Lw_path"][0],
    );
    let sigma = sa.hypot(sb);
    assert!(sigma < 0.02 * b, "σ {sigma} too large to discriminate");
    assert!(
        (a - b).abs() < 3.0 * sigma,
        "Lw {a} ± {sa} vs Lw_path {b} ± {sb}"
    );
}

/// A rough surface under a uniform sky and no sun: the next-event Lw
/// samples a facet per event, the path tracer one per path; they must agree.
/// And Lsr of a uniform sky is R averaged over the facets, between the flat
/// mirror's R(θv) and 1.
#[test]
fn rough_surface_water_leaving_and_reflected_sky() {
    let scene = compile(
        SLAB_CAMERA,
        &[
            ("sun_zenith", "100 deg"),
            ("resolution", "1"),
            ("depth", "3 m"),
        ],
    );
    let mut scene = scene;
    scene.surface.subgrid_wind_mps = 7.0;
    // A radiometer instead of the camera, viewing at 30° zenith.
    scene.sensors = compile(SLAB, &[("depths", "[0 m]"), ("view", "(30 deg, 0 deg)")]).sensors;
    scene.render.photons = Some(1_000_000);
    let nee = render(&scene, &RenderOptions::default()).unwrap();
    let mut reference = scene.clone();
    reference.render.integrator = shoal::scene::ir::Integrator::Path;
    let opts = RenderOptions {
        reference_paths: Some(100_000),
        ..RenderOptions::default()
    };
    let path = render(&reference, &opts).unwrap();
    let r = &nee.radiometers[0];
    let (a, sa) = (r.above_surface["Lw"][0], r.above_surface_stderr["Lw"][0]);
    let p = &path.radiometers[0];
    let (b, sb) = (
        p.above_surface["Lw_path"][0],
        p.above_surface_stderr["Lw_path"][0],
    );
    let sigma = sa.hypot(sb);
    assert!(sigma < 0.02 * b, "σ {sigma} too large to discriminate");
    assert!(
        (a - b).abs() < 3.0 * sigma,
        "rough Lw {a} ± {sa} vs Lw_path {b} ± {sb}"
    );
    let sky = scene.sky().unwrap().radiance[0];
    let n = scene.surface.n_water[0];
    let r_flat = fresnel::reflectance(30f64.to_radians().cos(), 1.0, n);
    let lsr = r.above_surface["Lsr"][0];
    assert!(
        lsr > 0.9 * r_flat * sky && lsr < 1.5 * r_flat * sky,
        "Lsr {lsr} vs flat mirror {}",
        r_flat * sky
    );
    assert!((r.above_surface["Lt"][0] - (a + lsr)).abs() < 1e-12 * (a + lsr));
}

/// A flat mirror reflects a uniform sky exactly: Lsr = R(θv)·L_sky.
#[test]
fn flat_surface_reflects_the_sky_by_fresnel() {
    let mut scene = compile(SLAB_CAMERA, &[("resolution", "1")]);
    scene.sensors = compile(SLAB, &[("depths", "[0 m]"), ("view", "(50 deg, 270 deg)")]).sensors;
    scene.render.photons = Some(20_000);
    let out = render(&scene, &RenderOptions::default()).unwrap();
    let sky = scene.sky().unwrap().radiance[0];
    let n = scene.surface.n_water[0];
    let want = fresnel::reflectance(50f64.to_radians().cos(), 1.0, n) * sky;
    let got = out.radiometers[0].above_surface["Lsr"][0];
    assert!((got - want).abs() < 1e-9 * want, "Lsr {got} vs {want}");
}

/// On a rough surface Lsr is a Monte Carlo average over facets: its stream
/// must come from the render's seed (`--seed`), like every other estimate,
/// so two seeds give two independent estimates that agree within their
/// errors, and one seed repeats bit for bit.
#[test]
fn rough_surface_reflected_sky_follows_the_render_seed() {
    // The camera scene has a sky (the facets sample it); a radiometer replaces the camera.
    let mut scene = compile(SLAB_CAMERA, &[("resolution", "1"), ("depth", "3 m")]);
    scene.surface.subgrid_wind_mps = 7.0;
    scene.sensors = compile(SLAB, &[("depths", "[0 m]"), ("view", "(30 deg, 0 deg)")]).sensors;
    scene.render.photons = Some(20_000);
    let lsr = |seed: u64| {
        let opts = RenderOptions {
            seed: Some(seed),
            ..RenderOptions::default()
        };
        let out = render(&scene, &opts).unwrap();
        let r = &out.radiometers[0];
        (r.above_surface["Lsr"][0], r.above_surface_stderr["Lsr"][0])
    };
    let ((a, sa), (b, sb), (a2, _)) = (lsr(1), lsr(2), lsr(1));
    assert_eq!(a, a2, "one seed, one Lsr");
    assert!(sa > 0.0 && a != b, "Lsr {a} did not change with --seed");
    assert!(
        (a - b).abs() < 4.0 * sa.hypot(sb),
        "{a} ± {sa} vs {b} ± {sb}"
    );
}

/// Followed as real scattering, the forward peak the estimate caps off
/// leaves Lw the same whatever the cap's cone; dropped from the extinction
/// (delta-M) it does not, and this water (a long path of HG(0.95) peaks
/// under a bright field) shows it: delta-M at 20° and 40° lie many standard
/// errors apart, which the test also checks so that it keeps the power to
/// see a peak walk that fails.
#[test]
fn water_leaving_radiance_does_not_depend_on_the_cap_when_the_peak_is_followed() {
    let scene = compile(
        SLAB,
        &[
            ("a", "0.1 /m"),
            ("b", "1.5 /m"),
            ("phase", "hg(0.95)"),
            ("depth", "10 m"),
            ("depths", "[0 m]"),
            ("photons", "1000000"),
        ],
    );
    let lw = |follow: bool, cone: f64, seed: u64| {
        let opts = RenderOptions {
            lw_follow_peak: Some(follow),
            lw_cone_deg: Some(cone),
            seed: Some(seed),
            ..RenderOptions::default()
        };
        let r = render(&scene, &opts).unwrap();
        let r = &r.radiometers[0];
        (r.above_surface["Lw"][0], r.above_surface_stderr["Lw"][0])
    };
    let ((a, sa), (b, sb)) = (lw(true, 20.0, 1), lw(true, 40.0, 2));
    let sigma = sa.hypot(sb);
    assert!(sigma < 0.006 * b, "σ {sigma} too large to discriminate");
    assert!(
        (a - b).abs() < 4.0 * sigma,
        "peak followed: Lw {a} ± {sa} (20°) vs {b} ± {sb} (40°)"
    );
    let ((c, sc), (d, sd)) = (lw(false, 20.0, 1), lw(false, 40.0, 2));
    assert!(
        (c - d).abs() > 8.0 * sc.hypot(sd),
        "delta-M: Lw {c} ± {sc} (20°) vs {d} ± {sd} (40°): the case no longer tells"
    );
}
