//! What accuracy costs: the target-error photon choice, the collision
//! estimator of nadir radiance, and `shoal bench accuracy`'s measurements.

use shoal::bench::accuracy::{self, AccuracyOptions, Reference};
use shoal::optics::fresnel;
use shoal::render::{RenderOptions, render};

mod pass_one;
use pass_one::slab;

/// `--target-error`: the pilot-chosen photon count brings every radiometer
/// value (where Ed ≥ 1e-3 Ed(0⁺)) to the target, and the report says so;
/// and the error it claims is the error it has. The claim is checked
/// against the backward path tracer, which shares no estimator with pass 1:
/// at each depth Eu, Eou and Lu must lie within 3 × hypot(claimed error,
/// the tracer's σ) of the tracer, and the six normalised deviations together
/// must pass a χ² test (Σz² ≤ 22.5, the 0.1 % point of χ² with 6 degrees of
/// freedom). With the tracer's σ about the claimed one, an error claim 4×
/// too small gives Σz² ≈ 50 on average and fails; so does a bias of a few
/// claimed σ. (With counted crossings the pilot's σ of Eou was heavy-tailed
/// and a 2 % target overshot to 0.6 %; with the expected upwelling crossings
/// the 50 000-photon pilot alone reaches 2 % here, so the target is 1 %.)
#[test]
fn target_error_is_reached_against_the_path_tracer() {
    use glam::DVec3;
    use shoal::render::integrators::path::{
        PathTracer, radiance_with_error, upwelling_irradiance, upwelling_scalar_irradiance,
    };
    const TARGET: f64 = 0.01;
    let depths = [1.0, 5.0];
    let scene = slab(&[
        ("b", "0.3 /m"),
        ("phase", "hg(0.5)"),
        ("depths", "[1 m, 5 m]"),
    ]);
    let opts = RenderOptions {
        target_error: Some(TARGET),
        stored_photons: Some(20_000),
        ..RenderOptions::default()
    };
    let lf = shoal::render::trace_light(&scene, &opts).unwrap();
    let out = shoal::render::sense(&scene, &lf, &opts, &|_| true).unwrap();
    let t = out.target.as_ref().expect("a target report");
    assert!(!t.capped);
    assert!(
        t.photons > t.pilot_photons,
        "the pilot alone was not enough here"
    );
    assert!(
        t.achieved <= TARGET * 1.15,
        "achieved {} for target {TARGET}",
        t.achieved
    );
    let r = &out.radiometers[0];
    for q in ["Ed", "Eu", "Eod", "Eou", "Lu"] {
        for (v, e) in r.quantities[q].iter().zip(&r.stderr[q]) {
            assert!(
                e[0] / v[0] <= t.achieved + 1e-12,
                "{q}: {} > achieved",
                e[0] / v[0]
            );
        }
    }
    let tracer = PathTracer::new(&scene, &lf.column);
    let mut chi2 = 0.0;
    for (i, z) in depths.into_iter().enumerate() {
        let pos = DVec3::new(0.0, 0.0, -z);
        let seed = 40 + i as u64;
        for (q, (path, se)) in [
            ("Eu", upwelling_irradiance(&tracer, pos, 800_000, seed)),
            (
                "Eou",
                upwelling_scalar_irradiance(&tracer, pos, 800_000, seed),
            ),
            (
                "Lu",
                radiance_with_error(&tracer, pos, -DVec3::Z, 800_000, seed, 1),
            ),
        ] {
            let v = r.quantities[q][i][0];
            let claimed = r.stderr[q][i][0];
            let dev = v - path[0];
            let sigma = claimed.hypot(se[0]);
            eprintln!(
                "z={z} {q}: {v:.5} (claimed ± {:.2} %) vs path {:.5} ± {:.2} %: {:+.2} %",
                100.0 * claimed / v,
                path[0],
                100.0 * se[0] / path[0],
                100.0 * dev / path[0]
            );
            assert!(
                se[0] < 0.5 * TARGET * path[0],
                "{q} z={z}: the tracer's σ {} is too wide to judge a {TARGET} target",
                se[0] / path[0]
            );
            assert!(
                dev.abs() <= 3.0 * sigma,
                "{q} z={z}: {v} is {:+.2} % off the path tracer's {} (claimed ± {:.2} %)",
                100.0 * dev / path[0],
                path[0],
                100.0 * claimed / v
            );
            chi2 += (dev / sigma).powi(2);
        }
    }
    assert!(
        chi2 <= 22.5,
        "Σz² = {chi2:.1} over 6 values: the claimed error is too small"
    );
    // A given photon count overrides the target.
    let fixed = RenderOptions {
        photons: Some(10_000),
        ..opts
    };
    let out = render(&scene, &fixed).unwrap();
    assert!(out.target.is_none());
    assert_eq!(out.budget.shot, 10_000);
}

/// Values the target leaves out are named, not dropped: in ω₀ = 0.2 water
/// without splitting the light at 12 m is ~1e-5 of Ed(0⁺), below the 1e-3
/// the target counts,
/// so its values miss a 3 % target; report.json lists each with its error
/// and reason, a warning says how many, and the shallow values (which set
/// the photon count) are not listed.
#[test]
fn values_that_miss_the_target_are_named() {
    use shoal::render::target::MissReason;
    let scene = slab(&[("a", "0.8 /m"), ("b", "0.2 /m"), ("depths", "[1 m, 12 m]")]);
    // Analog photons: splitting would reach 12 m (tests/depth_splitting.rs).
    let opts = RenderOptions {
        target_error: Some(0.03),
        stored_photons: Some(20_000),
        splitting: Some(false),
        ..RenderOptions::default()
    };
    let out = render(&scene, &opts).unwrap();
    let t = out.target.as_ref().expect("a target report");
    assert!(!t.capped && t.achieved <= 0.03 * 1.15, "{t:?}");
    assert!(!t.missed.is_empty(), "{t:?}");
    let r = &out.radiometers[0];
    for m in &t.missed {
        assert_eq!(m.depth_m, 12.0, "{m:?}");
        let i = 1;
        let (v, e) = (r.quantities[&m.quantity][i][0], r.stderr[&m.quantity][i][0]);
        match m.reason {
            MissReason::Faint => {
                let rel = m.relative_error.unwrap();
                assert!((rel - e / v).abs() < 1e-9 * rel && rel > 0.03, "{m:?}");
            }
            MissReason::NoPhotons => assert_eq!(v, 0.0, "{m:?}"),
            MissReason::Capped => panic!("not capped: {m:?}"),
        }
    }
    // Every value at 12 m over the target is listed.
    for q in ["Ed", "Eu", "Eod", "Eou", "Lu"] {
        let (v, e) = (r.quantities[q][1][0], r.stderr[q][1][0]);
        if v > 0.0 && e / v > 0.03 {
            assert!(t.missed.iter().any(|m| m.quantity == q), "{q} missing");
        }
    }
    assert!(
        out.warnings.iter().any(|w| w.contains(&format!(
            "{} of 10 requested radiometer values miss it",
            t.missed.len()
        ))),
        "{:?}",
        out.warnings
    );
}

/// The collision estimator of Lu against single-scattering theory (b ≪ a):
/// Lu(z) = b β̃(ψ) E⊥(z) / (c (1 + 1/μw)); ω = 2 %, so multiple scattering
/// adds under 2 %.
#[test]
fn collision_lu_matches_single_scattering() {
    let (a, b, zen) = (0.5, 0.01, 20.0f64);
    let scene = slab(&[
        ("a", &format!("{a} /m")),
        ("b", &format!("{b} /m")),
        ("phase", "hg(0.5)"),
        ("sun_zenith", &format!("{zen} deg")),
        ("depths", "[0 m, 1 m]"),
        ("photons", "1000000"),
    ]);
    let out = render(
        &scene,
        &RenderOptions {
            stored_photons: Some(10_000),
            ..RenderOptions::default()
        },
    )
    .unwrap();
    let r = &out.radiometers[0];
    let n = scene.surface.n_water[0];
    let mu0 = zen.to_radians().cos();
    let mu_w = (1.0 - (1.0 - mu0 * mu0) / (n * n)).sqrt();
    let e0 = scene.sun().unwrap().irradiance[0];
    let e_perp0 = e0 * (1.0 - fresnel::reflectance(mu0, 1.0, n)) * mu0 / mu_w;
    // HG(0.5) at the angle between the refracted beam (down) and the zenith.
    let (g, cos) = (0.5f64, -mu_w);
    let beta =
        (1.0 - g * g) / (4.0 * std::f64::consts::PI * (1.0 + g * g - 2.0 * g * cos).powf(1.5));
    let c = a + b;
    for (i, z) in [0.0, 1.0].into_iter().enumerate() {
        let expect = b * beta * e_perp0 * (-c * z / mu_w).exp() / (c * (1.0 + 1.0 / mu_w));
        let (got, se) = (r.quantities["Lu"][i][0], r.stderr["Lu"][i][0]);
        assert!(
            (got - expect).abs() <= 4.0 * se + 0.02 * expect,
            "z={z}: Lu {got} ± {se} vs single scattering {expect}"
        );
        assert!(se < 0.02 * expect, "stderr {se} too large for a test");
    }
}

/// The bench measures what it should: more photons, less irradiance error
/// (noise ∝ 1/√N), against a reference whose own noise is reported; and
/// the CSV has one row per setting.
#[test]
fn accuracy_bench_measures_error_falling_with_photons() {
    let scene = slab(&[("depths", "[1 m, 5 m]")]);
    let opts = AccuracyOptions {
        sweeps: vec![accuracy::parse_sweep("photons=2e3,2e5").unwrap()],
        reference: Reference::Path {
            paths: 16_000,
            spp: 1,
            photons: 2_000_000,
        },
        repeats: 2,
        seed: 3,
        base: RenderOptions::default(),
    };
    let reference = accuracy::reference(&scene, &opts).unwrap();
    assert_eq!(
        reference.irradiance.len(),
        2 * 5 - 2,
        "Ed, Eu, Eod, Eou at two depths"
    );
    let rows = accuracy::run(&scene, &opts, &reference, |_| {}).unwrap();
    assert_eq!(rows.len(), 2);
    let (lo, hi) = (&rows[0].irradiance, &rows[1].irradiance);
    assert!(
        hi.rms < lo.rms / 2.0,
        "100× the photons should cut the error well over 2×: {} → {}",
        lo.rms,
        hi.rms
    );
    assert!(lo.noise > 0.0 && lo.reference_noise > 0.0);
    let csv = accuracy::to_csv(&rows, &reference.bands_nm);
    assert_eq!(csv.lines().count(), 3);
    assert!(csv.starts_with("knob,value,time_s,radiance_rms_rel_err"));
}

/// In forward-peaked water the truncated march (the default) agrees with
/// pass 1's collision estimate of Lu — density estimation in pass 2 against
/// per-event tallies in pass 1 — to a few per cent, with ~1 % standard error
/// (before truncation the march was +12–16 % ± 5–8 % here).
#[test]
fn truncated_march_agrees_with_the_exact_lu_in_forward_peaked_water() {
    for (a, b, phase) in [
        ("0.1", "0.2", "hg(0.9)"),
        ("0.2", "0.1", "std.particles.petzold"),
    ] {
        let scene = slab(&[
            ("a", &format!("{a} /m")),
            ("b", &format!("{b} /m")),
            ("phase", phase),
            ("depths", "[0.5 m, 5 m]"),
            ("photons", "2000000"),
        ]);
        let out = render(&scene, &RenderOptions::default()).unwrap();
        let r = &out.radiometers[0];
        for i in 0..2 {
            let (m, sm) = (r.quantities["Lu_march"][i][0], r.stderr["Lu_march"][i][0]);
            let (l, sl) = (r.quantities["Lu"][i][0], r.stderr["Lu"][i][0]);
            // 2 % for what truncation leaves between the two estimators
            // (measured at worst +2.8 ± 1.2 %, HG(0.9) at 0.5 m; the others
            // within 0.3 %): a march off by a factor 1.05 fails.
            let tol = 4.0 * (sm * sm + sl * sl).sqrt() + 0.02 * l;
            eprintln!(
                "{phase} depth {i}: march/collision − 1 = {:+.2} % (σ {:.2} %)",
                100.0 * (m / l - 1.0),
                100.0 * sm.hypot(sl) / l
            );
            assert!(
                (m - l).abs() <= tol,
                "{phase} depth {i}: march {m} ± {sm} vs collision {l} ± {sl}"
            );
            assert!(sm < 0.03 * m, "{phase}: march stderr {sm} too large");
        }
    }
}

/// A profile with many depths (more than any fixed-size buffer) keeps the
/// collision estimate of Lu at every depth, identical to a short profile's
/// at the depths they share (the tallies do not interact).
#[test]
fn long_profiles_keep_lu_at_every_depth() {
    let long = slab(&[("depths", "0 m .. 40 m step 1 m"), ("photons", "20000")]);
    let short = slab(&[("depths", "[0 m, 1 m]"), ("photons", "20000")]);
    let opts = RenderOptions {
        stored_photons: Some(10_000),
        ..RenderOptions::default()
    };
    let l = render(&long, &opts).unwrap();
    let s = render(&short, &opts).unwrap();
    let lu = &l.radiometers[0].quantities["Lu"];
    assert_eq!(lu.len(), 41);
    assert!(lu.iter().take(20).all(|v| v[0] > 0.0 && v[0].is_finite()));
    for (a, b) in lu.iter().zip(&s.radiometers[0].quantities["Lu"]) {
        assert_eq!(a[0], b[0]);
    }
}
