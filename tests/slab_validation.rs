//! Validation of pass 1 on `validation/slab.shoal` against analytic results.
//! Fixed seeds; tolerances are multiples of the estimators' standard errors.

use shoal::optics::fresnel;
use shoal::render::{RenderOptions, render};
use std::path::Path;

const SLAB: &str = "lang_examples/validation/slab.shoal";

fn sets(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
    pairs
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect()
}

/// cos of the refracted sun in water (index `n`) for a sun at cosine `mu0`.
fn mu_water(mu0: f64, n: f64) -> f64 {
    (1.0 - (1.0 - mu0 * mu0) / (n * n)).sqrt()
}

fn compile(pairs: &[(&str, &str)]) -> shoal::scene::ir::Scene {
    let c = shoal::compile_file(Path::new(SLAB), &sets(pairs));
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    c.scene.unwrap()
}

/// Pure absorber: Ed(z) = Ed(0⁺)·(1 − R(θs))·exp(−a z / μw), μw from Snell.
#[test]
fn pure_absorber_follows_beer_lambert_with_refraction() {
    for (zen, a) in [(0.0, 0.1), (30.0, 0.2), (60.0, 0.05)] {
        let scene = compile(&[
            ("a", &format!("{a} /m")),
            ("b", "0 /m"),
            ("sun_zenith", &format!("{zen} deg")),
            ("depths", "[0 m, 1 m, 3 m, 8 m]"),
            ("photons", "200000"),
        ]);
        let out = render(&scene, &RenderOptions::default()).unwrap();
        let r = &out.radiometers[0];
        let n = scene.surface.n_water[0];
        let mu0 = f64::to_radians(zen).cos();
        let ed_above = r.above_surface["Ed"][0];
        let e0 = scene.sun().unwrap().irradiance[0] * mu0;
        assert!(
            (ed_above - e0).abs() < 1e-12 * e0,
            "Ed(0+) {ed_above} vs {e0}"
        );
        let t = 1.0 - fresnel::reflectance(mu0, 1.0, n);
        let mu_w = mu_water(mu0, n);
        for (i, z) in r.depths_m.iter().enumerate() {
            let expect = ed_above * t * (-a * z / mu_w).exp();
            let got = r.quantities["Ed"][i][0];
            let se = r.stderr["Ed"][i][0];
            // The disk's finite size changes μw by < 1e-4 relative.
            let tol = 4.0 * se + 2e-4 * expect;
            assert!(
                (got - expect).abs() <= tol,
                "θ={zen} a={a} z={z}: {got} vs {expect} (se {se})"
            );
            // No scattering and a black bottom: nothing comes back up.
            assert_eq!(r.quantities["Eu"][i][0], 0.0);
        }
    }
}

/// Radiometric balance of the whole column, from the reported irradiances
/// alone: what the sun brings down, Ed(0⁺), leaves again as Eu(0⁺) (the
/// Fresnel-reflected sun and the light escaping the water), is absorbed by
/// the water, ∫ a·E₀ dz with E₀ = Eod + Eou (Gershun's law integrated over
/// the column, Simpson's rule on a 0.25 m grid), or is absorbed by the
/// bottom, Ed(H) − Eu(H). Per-photon counters play no part: a scalar
/// irradiance off by its 1/|μ| weighting, a lost Fresnel reflection, a
/// transmittance applied twice or a bottom plane tallied on the wrong side
/// each leave a residual of a few per cent of Ed(0⁺). The residual's σ comes
/// from eight seeds; it is ~0.05 % of Ed(0⁺), so 4σ + 0.1 % catches a
/// factor 1.05 on E₀ (≈ 3 %) or on Eu(0⁺) (≈ 0.3 %). The Lambertian bottom
/// is also checked: Eu(H) = ρ·Ed(H).
#[test]
fn the_column_balances_incident_reflected_absorbed_and_transmitted() {
    const SEEDS: u64 = 8;
    let cases = [
        // (a, b, phase, bottom depth, bottom albedo)
        (0.2, 0.5, "hg(0.9)", 4.0, 0.5),
        (0.05, 1.0, "isotropic", 3.0, 0.2),
        (0.0, 0.5, "hg(0.9)", 2.0, 1.0),
    ];
    for (a, b, phase, h, rho) in cases {
        let steps = (h / 0.25_f64).round() as usize;
        let dz = h / steps as f64;
        let depths: Vec<String> = (0..=steps)
            .map(|i| format!("{} m", i as f64 * dz))
            .collect();
        let scene = compile(&[
            ("a", &format!("{a} /m")),
            ("b", &format!("{b} /m")),
            ("phase", phase),
            ("depth", &format!("{h} m")),
            ("bottom_albedo", &format!("{rho}")),
            ("depths", &format!("[{}]", depths.join(", "))),
            ("photons", "150000"),
        ]);
        let mut residuals = Vec::new();
        let mut ed_above = 0.0;
        for seed in 1..=SEEDS {
            let opts = RenderOptions {
                seed: Some(seed),
                ..Default::default()
            };
            let out = render(&scene, &opts).unwrap();
            let r = &out.radiometers[0];
            let q = |name: &str, i: usize| r.quantities[name][i][0];
            ed_above = r.above_surface["Ed"][0];
            let reflected = r.above_surface["Eu"][0];
            let e0: Vec<f64> = (0..=steps).map(|i| q("Eod", i) + q("Eou", i)).collect();
            let simpson: f64 = (0..=steps)
                .map(|i| {
                    let w = if i == 0 || i == steps {
                        1.0
                    } else if i % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    w * e0[i]
                })
                .sum::<f64>()
                * dz
                / 3.0;
            let absorbed_water = a * simpson;
            let absorbed_bottom = q("Ed", steps) - q("Eu", steps);
            let (ed_h, eu_h) = (q("Ed", steps), q("Eu", steps));
            let se = r.stderr["Eu"][steps][0].hypot(rho * r.stderr["Ed"][steps][0]);
            assert!(
                (eu_h - rho * ed_h).abs() <= 4.0 * se + 1e-9,
                "a={a} ρ={rho} seed {seed}: Eu(H) {eu_h} vs ρ·Ed(H) {}",
                rho * ed_h
            );
            residuals.push(ed_above - reflected - absorbed_water - absorbed_bottom);
        }
        let n = residuals.len() as f64;
        let mean = residuals.iter().sum::<f64>() / n;
        let var = residuals.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0);
        let sigma = (var / n).sqrt();
        eprintln!(
            "a={a} b={b} ρ={rho}: residual {:+.4} % of Ed(0+), σ {:.4} %",
            100.0 * mean / ed_above,
            100.0 * sigma / ed_above
        );
        assert!(
            sigma < 2e-3 * ed_above,
            "the residual's σ {sigma} is too wide to discriminate"
        );
        assert!(
            mean.abs() <= 4.0 * sigma + 1e-3 * ed_above,
            "a={a} b={b} ρ={rho}: Ed(0+) {ed_above} − reflected − absorbed − transmitted = {mean} (σ {sigma})"
        );
    }
}

/// Irradiance reflectance just below the surface against the Gordon-type
/// relation R ≈ 0.33 bb/a for small bb/a (isotropic phase: bb = b/2).
/// Validation phase III (an apparent against an inherent property): the
/// relation is a regression fitted to natural, forward-peaked phase
/// functions, and with isotropic scattering R sits 9 % below it (measured:
/// −9.2 %, σ 0.5 %); that gap is the regression's, not noise, so the band is
/// 15 % and this test pins the order and the bb/a scaling. The value of R
/// for exact slabs is tested against adding-doubling to 4σ
/// (tests/adding_doubling.rs).
#[test]
fn irradiance_reflectance_matches_small_bb_over_a() {
    let scene = compile(&[
        ("a", "1 /m"),
        ("b", "0.1 /m"),
        ("phase", "isotropic"),
        ("sun_zenith", "0 deg"),
        ("depths", "[0 m]"),
        ("photons", "400000"),
    ]);
    let out = render(&scene, &RenderOptions::default()).unwrap();
    let r = &out.radiometers[0];
    let ratio = r.quantities["Eu"][0][0] / r.quantities["Ed"][0][0];
    let expect = 0.33 * 0.05 / 1.0;
    eprintln!(
        "R/(0.33 bb/a) − 1 = {:+.2} %",
        100.0 * (ratio / expect - 1.0)
    );
    assert!(
        (ratio / expect - 1.0).abs() < 0.15,
        "R = {ratio}, 0.33 bb/a = {expect}"
    );
}

/// Same scene and seed give bit-identical results at any thread count.
#[test]
fn results_do_not_depend_on_thread_count() {
    let scene = compile(&[("photons", "30000")]);
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            serde_json::to_string(
                &render(&scene, &RenderOptions::default())
                    .unwrap()
                    .radiometers,
            )
            .unwrap()
        })
    };
    assert_eq!(run(1), run(3));
}

/// Single scattering: with only first-order photons counted, Lu just below
/// the surface of a deep, black-bottomed slab lit by the sun equals
///   Lu_ss = b β̃(ψ) (E_d(0⁻)/μw) / (c (1 + 1/μw)),  cos ψ = −μw,
/// the integral of the attenuated beam's in-scatter along the nadir view.
#[test]
fn single_scattering_lu_matches_the_analytic_sum() {
    use shoal::render::integrators::march::MarchSettings;
    for (phase, beta) in [
        ("isotropic", 1.0 / (4.0 * std::f64::consts::PI)),
        ("rayleigh", f64::NAN),
    ] {
        let (a, b, zen) = (0.1, 0.2, 30.0f64);
        let scene = compile(&[
            ("a", &format!("{a} /m")),
            ("b", &format!("{b} /m")),
            ("phase", phase),
            ("sun_zenith", &format!("{zen} deg")),
            ("depths", "[0 m]"),
            ("photons", "100000"),
        ]);
        let opts = RenderOptions {
            march: Some(MarchSettings {
                max_order: Some(1),
                k: 400,
                max_radius: 3.0,
                // Single scattering alone has no smooth light field to
                // truncate the forward peak against: the exact estimator.
                truncation_deg: 0.0,
                ..MarchSettings::default()
            }),
            stored_photons: Some(1_000_000),
            ..RenderOptions::default()
        };
        let out = render(&scene, &opts).unwrap();
        let r = &out.radiometers[0];
        let n = scene.surface.n_water[0];
        let mu0 = zen.to_radians().cos();
        let mu_w = mu_water(mu0, n);
        let ed0 = r.above_surface["Ed"][0] * (1.0 - fresnel::reflectance(mu0, 1.0, n));
        // Rayleigh: 3/(16π)(1 + cos²ψ) with cos ψ = −μw.
        let beta = if beta.is_nan() {
            3.0 / (16.0 * std::f64::consts::PI) * (1.0 + mu_w * mu_w)
        } else {
            beta
        };
        let c = a + b;
        let expect = b * beta * (ed0 / mu_w) / (c * (1.0 + 1.0 / mu_w));
        let got = r.quantities["Lu_march"][0][0];
        let se = r.stderr["Lu_march"][0][0];
        // Tolerance: 4 standard errors plus the march's truncation at T = 1e-3.
        assert!(
            (got - expect).abs() <= 4.0 * se + 2e-3 * expect,
            "{phase}: Lu {got} vs {expect} (se {se})"
        );
        assert!(
            se < 0.05 * expect,
            "{phase}: stderr {se} too large for a meaningful test"
        );
    }
}

/// IOP ⇔ AOP (validation phase III): Kirk's relation
/// Kd = (1/μ0)·√(a² + (0.425 μ0 − 0.19)·a·b), μ0 the cosine of the refracted
/// solar zenith, is Kirk's fit to Monte Carlo runs with a Petzold phase
/// function of the *euphotic-zone mean* Kd: ln(100)/z_eu, z_eu the depth
/// where Ed falls to 1 % of Ed(0⁻). That is what is compared here (z_eu by
/// log-linear interpolation on a 1 m grid). An earlier version fitted Kd over
/// 2–10 m, where the light field is not yet asymptotic, and needed a 12 %
/// band (it read −10 % at a = 0.1, b = 0.5). The euphotic mean is within
/// 2.1 % in all four cases (docs/validation.md); the band is 4 % because
/// Kirk's fit is itself a regression, not a law: a Kd off by 5 % — a
/// scattering coefficient 1.2× too large, or a Petzold table read at the
/// wrong angle — fails.
#[test]
fn kd_follows_kirks_relation() {
    for (a, b, zen) in [
        (0.1, 0.2, 30.0f64),
        (0.1, 0.5, 0.0),
        (0.05, 0.5, 60.0),
        (0.2, 0.1, 30.0),
    ] {
        let grid: Vec<String> = (0..=80).map(|z| format!("{z} m")).collect();
        let scene = compile(&[
            ("a", &format!("{a} /m")),
            ("b", &format!("{b} /m")),
            ("phase", "std.particles.petzold"),
            ("sun_zenith", &format!("{zen} deg")),
            ("depths", &format!("[{}]", grid.join(", "))),
            ("photons", "300000"),
        ]);
        let mut scene = scene;
        // Irradiance only: no photon map needed.
        if let shoal::scene::ir::Sensor::Radiometer { measure, .. } = &mut scene.sensors[0] {
            measure.retain(|q| *q != shoal::scene::ir::Quantity::Lu);
        }
        let out = render(&scene, &RenderOptions::default()).unwrap();
        let r = &out.radiometers[0];
        let ed: Vec<f64> = r.quantities["Ed"].iter().map(|v| v[0]).collect();
        let below = ed
            .iter()
            .position(|e| *e < 0.01 * ed[0])
            .expect("Ed falls to 1 % within 80 m");
        let (z0, z1) = (r.depths_m[below - 1], r.depths_m[below]);
        let (l0, l1) = ((ed[below - 1] / ed[0]).ln(), (ed[below] / ed[0]).ln());
        let z_eu = z0 + (0.01f64.ln() - l0) / (l1 - l0) * (z1 - z0);
        let kd = 100f64.ln() / z_eu;
        let n = scene.surface.n_water[0];
        let mu0 = zen.to_radians().cos();
        let muw = mu_water(mu0, n);
        let kirk = (a * a + (0.425 * muw - 0.19) * a * b).sqrt() / muw;
        eprintln!(
            "a={a} b={b} θ={zen}: z_eu {z_eu:.2} m, Kd/Kirk − 1 = {:+.2} %",
            100.0 * (kd / kirk - 1.0)
        );
        assert!(
            (kd / kirk - 1.0).abs() < 0.04,
            "a={a} b={b} θ={zen}: euphotic Kd {kd} vs Kirk {kirk}"
        );
    }
}

/// Every quantity at the surface plane, at a layer edge and at the bottom
/// plane. The bottom plane reads the floor's upwelling light: over a
/// Lambertian bottom of albedo ρ, Eu = ρ Ed, Eou = 2ρ Ed and Lu = ρ Ed/π
/// (it once read Eu = Eou = 0, the reflected photons being nudged off the
/// floor past the plane). At each boundary plane every quantity equals its
/// value 0.1 mm to the side (the same photons: a value dropped or counted
/// twice at the boundary fails by far more than 4σ).
#[test]
fn boundary_planes_read_what_their_neighbours_read() {
    let rho = 0.5;
    let scene_text = format!(
        "import std.water\nbands [550 nm]\n\
         sun {{ zenith = 40 deg irradiance = 1 W/m^2/nm }}\n\
         medium m {{\n base = water.slab(a = 0.1 /m, b = 0.4 /m)\n\
         constituent silt {{ b(λ) = 0.6 /m  phase = hg(0.85) }}\n\
         layer 0 m .. 2 m {{ silt.b = 1.2 /m }}\n}}\n\
         bottom {{ depth = 5 m reflectance = {rho} }}\n\
         sensor p = radiometer {{ depths = [0 m, 0.0001 m, 1.9999 m, 2 m, 2.0001 m, 4.9999 m, 5 m] \
         measure = [Ed, Eu, Eod, Eou, Lu] }}\n\
         render {{ photons = 400000 seed = 3 }}\n"
    );
    let c = shoal::compile_source("t", &scene_text, None, &shoal::NoFiles, &[]);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    let scene = c.scene.unwrap();
    let out = render(&scene, &RenderOptions::default()).unwrap();
    let r = &out.radiometers[0];
    let q = |k: &str, i: usize| (r.quantities[k][i][0], r.stderr[k][i][0]);
    // Bottom: the floor's Lambertian light.
    let (ed, ed_se) = q("Ed", 6);
    for (k, factor) in [
        ("Eu", 1.0),
        ("Eou", 2.0),
        ("Lu", 1.0 / std::f64::consts::PI),
    ] {
        let (v, se) = q(k, 6);
        let want = factor * rho * ed;
        let sigma = se.hypot(factor * rho * ed_se);
        assert!(
            v > 0.0 && (v - want).abs() < 4.0 * sigma + 1e-3 * want,
            "bottom {k}: {v} ± {se} vs {want}"
        );
    }
    // Each boundary plane against its neighbour(s).
    for (plane, sides) in [(0, &[1][..]), (3, &[2, 4][..]), (6, &[5][..])] {
        for k in ["Ed", "Eu", "Eod", "Eou", "Lu"] {
            let (v, se) = q(k, plane);
            for &n in sides {
                let (w, se_w) = q(k, n);
                assert!(
                    v > 0.0 && (v - w).abs() < 4.0 * se.max(se_w) + 1e-3 * w,
                    "{k} at {} m: {v} ± {se}, at {} m: {w} ± {se_w}",
                    r.depths_m[plane],
                    r.depths_m[n]
                );
            }
        }
    }
}

/// A depth profile's light field does not depend on how deep the column
/// goes (issue 13, item 1): a Gaussian chlorophyll maximum at 17 m, 9 m
/// wide, IOPs as power laws of C(z), over a black bottom at 100 m, at
/// 1000 m, or none. With 64 uniform sub-slabs over 1000 m the maximum was
/// averaged into 15.6 m slabs and Ed at 5 m came out 27 % low; the cut is
/// now adaptive, its error bound recorded in the IR.
#[test]
fn a_depth_profile_does_not_depend_on_the_column_below() {
    let scene = |bottom: &str| {
        let text = format!(
            "import std.water\nbands [440 nm, 550 nm]\n\
             sun {{ zenith = 30 deg irradiance = 1 W/m^2/nm }}\n\
             let C(z) = 0.2 + 1.5 * exp(-(z - 17 m)^2 / (2 * (9 m)^2))\n\
             medium m {{\n base = water.sea\n constituent phyto {{\n\
             a(λ, z) = 0.06 /m * C(z)^0.65 * exp(-0.005 /nm * (λ - 440 nm))\n\
             b(λ, z) = 0.3 /m * C(z)^0.62 * (550 nm / λ)\n phase = hg(0.9)\n }}\n}}\n\
             {bottom}\n\
             sensor p = radiometer {{ depths = [5 m, 17 m, 30 m, 60 m] measure = [Ed, Eu] }}\n\
             render {{ photons = 300000 seed = 2 }}\n"
        );
        let c = shoal::compile_source("t", &text, None, &shoal::NoFiles, &[]);
        assert!(!c.has_errors(), "{}", c.render_diagnostics());
        c.scene.unwrap()
    };
    let runs: Vec<_> = [
        "bottom { depth = 100 m reflectance = 0 }",
        "bottom { depth = 1000 m reflectance = 0 }",
        "",
    ]
    .iter()
    .map(|b| {
        let s = scene(b);
        let cut = s.medium.profile.expect("a depth profile");
        assert!(
            cut.tau_error <= 0.01 && !cut.capped && cut.slabs <= 192,
            "{b}: {cut:?}"
        );
        render(&s, &RenderOptions::default())
            .unwrap()
            .radiometers
            .remove(0)
    })
    .collect();
    let base = &runs[2];
    for r in &runs[..2] {
        for (k, planes) in [("Ed", 0..4), ("Eu", 0..2)] {
            for i in planes {
                for b in 0..2 {
                    let (v, w) = (r.quantities[k][i][b], base.quantities[k][i][b]);
                    let se = r.stderr[k][i][b].max(base.stderr[k][i][b]);
                    assert!(
                        (v - w).abs() < 4.0 * se + 0.005 * w,
                        "{k} at {} m, band {b}: {v} vs {w} (no bottom) ± {se}",
                        r.depths_m[i]
                    );
                }
            }
        }
    }
}

/// A profile too steep to cut within the bound is still compiled, with its
/// achieved bound in the IR and a warning that says so and how to help.
#[test]
fn a_profile_too_steep_to_cut_is_compiled_with_a_warning() {
    let text = "import std.water\nbands [550 nm]\n\
                sun { zenith = 30 deg irradiance = 1 W/m^2/nm }\n\
                medium m {\n base = water.slab(a = 0.1 /m, b = 0.3 /m)\n\
                constituent spike { a(λ, z) = 40 /m * exp(-z / 0.02 m) }\n}\n\
                sensor p = radiometer { depths = [1 m] }\n";
    let c = shoal::compile_source("t", text, None, &shoal::NoFiles, &[]);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    let w = c
        .diagnostics
        .iter()
        .find(|d| d.code == "shoal::medium::profile_cap")
        .expect("a warning");
    assert!(
        w.message.contains("0.01 optical depths")
            && w.help.as_deref().is_some_and(|h| h.contains("layer"))
    );
    let cut = c.scene.unwrap().medium.profile.unwrap();
    assert!(cut.tau_error > 0.01 && cut.tau_error.is_finite(), "{cut:?}");
}

/// Gershun's law, exact for any light field: the net downward irradiance
/// falls by what the water absorbs, (Ed − Eu)(z1) − (Ed − Eu)(z2) =
/// a ∫ (Eod + Eou) dz over [z1, z2]. The scalar irradiances are checked by
/// value against the plane irradiances through it: a wrong 1/|cos θ|
/// weight, or Eou dropped, fails by far more than the tolerance (≈ 2 %).
#[test]
fn scalar_irradiances_obey_gershuns_law() {
    let (a, z1, z2, n) = (0.2, 0.5, 4.5, 16);
    let depths: Vec<String> = (0..=n)
        .map(|i| format!("{} m", z1 + (z2 - z1) * i as f64 / n as f64))
        .collect();
    let depths = format!("[{}]", depths.join(", "));
    for (phase, zen) in [("hg(0.9)", "40 deg"), ("hg(0.5)", "70 deg")] {
        let scene = compile(&[
            ("a", "0.2 /m"),
            ("b", "0.6 /m"),
            ("phase", phase),
            ("sun_zenith", zen),
            ("depth", "30 m"),
            ("bottom_albedo", "0.3"),
            ("depths", &depths),
            ("photons", "400000"),
        ]);
        let out = render(&scene, &RenderOptions::default()).unwrap();
        let r = &out.radiometers[0];
        let q = |k: &str, i: usize| r.quantities[k][i][0];
        let se = |k: &str, i: usize| r.stderr[k][i][0];
        let net = |i: usize| q("Ed", i) - q("Eu", i);
        let drop = net(0) - net(n);
        let drop_se = se("Ed", 0) + se("Eu", 0) + se("Ed", n) + se("Eu", n);
        // Simpson's rule over the 17 planes.
        let h = (z2 - z1) / n as f64;
        let (mut int, mut int_se) = (0.0, 0.0);
        for i in 0..=n {
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            int += w * (q("Eod", i) + q("Eou", i));
            int_se += w * (se("Eod", i) + se("Eou", i));
        }
        let (absorbed, absorbed_se) = (a * h / 3.0 * int, a * h / 3.0 * int_se);
        // Both error sums are upper bounds (the planes share photons).
        assert!(
            (drop - absorbed).abs() < 4.0 * (drop_se + absorbed_se) && drop_se < 0.01 * drop,
            "{phase}, sun {zen}: net irradiance falls by {drop} ± {drop_se}, a∫E0 = {absorbed} ± {absorbed_se}"
        );
        assert!(q("Eou", n) > 0.0 && q("Eod", 0) > q("Ed", 0));
    }
}

/// Above-surface Eu by value (issue 18 item 3): the interface absorbs
/// nothing, so the upwelling irradiance just above it is the sun's minus
/// what goes on into the water, Eu(0⁺) = Ed(0⁺) − (Ed(0⁻) − Eu(0⁻)), with
/// the in-water side from the 0 m plane's crossings. Flat and rough, over a
/// bright bottom so that much light comes back. A reflected photon dropped
/// from the above-surface tally, or counted twice, fails.
#[test]
fn above_surface_eu_is_what_the_water_does_not_keep() {
    for wind in ["0 m/s", "10 m/s"] {
        let scene = compile(&[
            ("a", "0.1 /m"),
            ("b", "0.5 /m"),
            ("depth", "5 m"),
            ("bottom_albedo", "0.6"),
            ("wind", wind),
            ("sun_zenith", "50 deg"),
            ("depths", "[0 m, 1 m]"),
            ("photons", "300000"),
        ]);
        let out = render(&scene, &RenderOptions::default()).unwrap();
        let r = &out.radiometers[0];
        let (ed_up, eu_up) = (r.above_surface["Ed"][0], r.above_surface["Eu"][0]);
        let eu_se = r.above_surface_stderr["Eu"][0];
        let (ed0, eu0) = (r.quantities["Ed"][0][0], r.quantities["Eu"][0][0]);
        let se = r.stderr["Ed"][0][0] + r.stderr["Eu"][0][0] + eu_se;
        let want = ed_up - (ed0 - eu0);
        assert!(
            eu_up > 0.0 && (eu_up - want).abs() < 4.0 * se && se < 0.02 * want,
            "wind {wind}: Eu(0+) {eu_up} ± {eu_se}, Ed(0+) − net(0−) = {want} (σ ≤ {se})"
        );
    }
}

/// The sun's direct beam under Cox–Munk facets against an independent facet
/// integral (issue 18 item 5): a pure absorber under a 10 m/s wind, no sky.
/// Each facet of slope (zx, zy) (isotropic Gaussian, σ² from Cox & Munk)
/// takes the share (n·s)/(n_z μ0) of the beam, transmits 1 − R(n·s) and
/// refracts it to the cosine μt, so
///   Ed(z) / Ed(0⁺) = ∫∫ P(zx, zy) (n·s)/(n_z μ0) (1 − R) e^{−a z/μt} dzx dzy
/// (masking is below 10⁻³ at these angles). A facet whose reflection goes
/// down meets a second one (the walk on the microsurface): the ray along r
/// takes from each facet n₂ the share (n₂·(−r)) G₁(r)/(n₂z |r_z|), G₁ the
/// Smith masking of the Gaussian slopes, and transmits 1 − R there — one
/// more level of the same integral (+0.6 % of Ed at 60°; further bounces
/// are below 10⁻⁴). At 60° the facets' value differs from the flat
/// surface's by more than the tolerance (the test asserts it), so pass 1
/// ignoring the slopes fails.
#[test]
fn the_direct_beam_under_cox_munk_facets_is_the_facet_integral() {
    let (a, wind) = (0.1f64, 10.0);
    let sigma2 = shoal::optics::waves::cox_munk::cox_munk_slope_variance(wind);
    for zen in [30.0f64, 60.0] {
        let scene = compile(&[
            ("a", &format!("{a} /m")),
            ("b", "0 /m"),
            ("wind", &format!("{wind} m/s")),
            ("sun_zenith", &format!("{zen} deg")),
            ("depths", "[0.5 m, 3 m, 8 m]"),
            ("photons", "1000000"),
        ]);
        let n = scene.surface.n_water[0];
        let out = render(&scene, &RenderOptions::default()).unwrap();
        let r = &out.radiometers[0];
        let ed_top = r.above_surface["Ed"][0];
        let (st, ct) = (zen.to_radians().sin(), zen.to_radians().cos());
        let d = [st, 0.0, -ct]; // the beam's direction (its azimuth is irrelevant)
        // Smith's G₁ for Gaussian slopes of mean square σ² (Beckmann α² = σ²)
        // seen along a direction with cosine μ to the vertical.
        let g1 = |mu: f64| -> f64 {
            let tan = (1.0 - mu * mu).max(0.0).sqrt() / mu.abs();
            if tan == 0.0 {
                return 1.0;
            }
            let x = 1.0 / (sigma2.sqrt() * tan);
            let erf = |x: f64| shoal::optics::special::erf(x);
            let lambda =
                (erf(x) - 1.0) / 2.0 + (-x * x).exp() / (2.0 * x * std::f64::consts::PI.sqrt());
            1.0 / (1.0 + lambda)
        };
        // Σ over facets (midpoint rule over ±6σ, m² cells) of `f(normal, p·h²)`.
        let over_facets = |m: usize, f: &mut dyn FnMut([f64; 3], f64)| {
            let lim = 6.0 * sigma2.sqrt();
            let h = 2.0 * lim / m as f64;
            for i in 0..m {
                for j in 0..m {
                    let (zx, zy) = (-lim + h * (i as f64 + 0.5), -lim + h * (j as f64 + 0.5));
                    let p = (-(zx * zx + zy * zy) / sigma2).exp() / (std::f64::consts::PI * sigma2);
                    let norm = (1.0 + zx * zx + zy * zy).sqrt();
                    f([-zx / norm, -zy / norm, 1.0 / norm], p * h * h);
                }
            }
        };
        let dot = |u: [f64; 3], v: [f64; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
        let depths = [0.5, 3.0, 8.0];
        // A ray along `dir` (down, in air) meeting facet `nv`: its share of
        // the ray (over its |dir_z|), and what the facet transmits, weighted
        // by e^(−a z/μt), at each of the depths.
        let transmit = |dir: [f64; 3], nv: [f64; 3]| -> (f64, [f64; 3]) {
            let cos_i = -dot(nv, dir);
            if cos_i <= 0.0 {
                return (0.0, [0.0; 3]);
            }
            let share = cos_i / (nv[2] * -dir[2]);
            let eta = 1.0 / n;
            let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
            let c = eta * cos_i - k.sqrt();
            let tz = eta * dir[2] + c * nv[2];
            let r = shoal::optics::fresnel::reflectance(cos_i, 1.0, n);
            let t = |z: f64| {
                if tz < 0.0 {
                    share * (1.0 - r) * (-a * z / -tz).exp()
                } else {
                    0.0
                }
            };
            (share, depths.map(t))
        };
        let facet = {
            let mut sum = [0.0; 3];
            over_facets(400, &mut |nv, w| {
                let (share, t) = transmit(d, nv);
                for k in 0..3 {
                    sum[k] += w * t[k];
                }
                // The reflection, if it goes down, meets a second facet.
                let cos_i = -dot(nv, d);
                let refl = [
                    d[0] + 2.0 * cos_i * nv[0],
                    d[1] + 2.0 * cos_i * nv[1],
                    d[2] + 2.0 * cos_i * nv[2],
                ];
                if share > 0.0 && refl[2] < 0.0 {
                    let r = shoal::optics::fresnel::reflectance(cos_i, 1.0, n);
                    let mut second = [0.0; 3];
                    over_facets(40, &mut |n2, w2| {
                        let t2 = transmit(refl, n2).1;
                        for k in 0..3 {
                            second[k] += w2 * t2[k];
                        }
                    });
                    for k in 0..3 {
                        sum[k] += w * share * r * g1(refl[2]) * second[k];
                    }
                }
            });
            sum
        };
        for (k, z) in depths.into_iter().enumerate() {
            let want = facet[k];
            let (got, se) = (
                r.quantities["Ed"][k][0] / ed_top,
                r.stderr["Ed"][k][0] / ed_top,
            );
            let mu_w = (1.0 - st * st / (n * n)).sqrt();
            let flat =
                (1.0 - shoal::optics::fresnel::reflectance(ct, 1.0, n)) * (-a * z / mu_w).exp();
            let tol = 4.0 * se + 2e-3 * want;
            eprintln!(
                "θ={zen} z={z}: Ed/Ed(0+) {got:.5} ± {se:.5}, facet integral {want:.5}, flat {flat:.5}"
            );
            assert!(se < 2e-3 * want, "σ {se} too large");
            assert!(
                (got - want).abs() < tol,
                "θ={zen} z={z}: {got} ± {se} vs facet integral {want}"
            );
            if zen == 60.0 {
                assert!(
                    (flat - want).abs() > tol,
                    "the facets must matter at 60°: flat {flat} vs {want}"
                );
            }
        }
    }
}

/// Products (issue 15 item 3): the diffuse attenuation of a pure absorber's
/// Ed is a/μw exactly, at every depth and by both the local and the layer
/// form (the sun's disk changes μw by < 1e-4); and the mean cosine of its
/// downwelling light is μw (Ed/Eod of a collimated beam).
#[test]
fn a_pure_absorbers_kd_is_a_over_mu_w() {
    for (zen, a) in [(0.0, 0.1), (30.0, 0.3), (60.0, 0.05)] {
        let scene = compile(&[
            ("a", &format!("{a} /m")),
            ("b", "0 /m"),
            ("sun_zenith", &format!("{zen} deg")),
            ("depths", "[0 m, 1 m, 3 m, 8 m]"),
            ("photons", "100000"),
        ]);
        let out = render(&scene, &RenderOptions::default()).unwrap();
        let r = &out.radiometers[0];
        let n = scene.surface.n_water[0];
        let mu0 = f64::to_radians(zen).cos();
        let mu_w = mu_water(mu0, n);
        for i in 0..r.depths_m.len() {
            for (name, skip_first) in [("Kd", false), ("Kd_layer", true)] {
                if skip_first && i == 0 {
                    assert_eq!(r.products[name][0][0], None);
                    continue;
                }
                let k = r.products[name][i][0].unwrap();
                let se = r.products_stderr[name][i][0].unwrap();
                assert!(
                    (k - a / mu_w).abs() <= 4.0 * se + 2e-4 * a / mu_w,
                    "θ={zen} a={a} z={}: {name} {k} ± {se} vs a/μw {}",
                    r.depths_m[i],
                    a / mu_w
                );
            }
            let mu_d = r.products["mu_d"][i][0].unwrap();
            assert!((mu_d - mu_w).abs() < 2e-4, "μd {mu_d} vs μw {mu_w}");
        }
    }
}

/// Products against a field relation (issue 15 item 3): the subsurface
/// remote-sensing ratio rrs = Lu(0⁻)/Ed(0⁻) against Gordon et al. (1988),
/// rrs ≈ 0.0949 u + 0.0794 u², u = bb/(a + bb), for the sun at the zenith,
/// over deep water with the Petzold phase function, from clear (u ≈ 0.01)
/// to turbid (u ≈ 0.15) water. The relation is a regression on Monte Carlo
/// runs with natural phase functions, so the band is wide (15 %); the
/// measured ratios are in docs/validation.md. The Rrs above the surface is
/// Lw/Ed(0⁺) exactly.
#[test]
fn subsurface_rrs_follows_gordon_1988() {
    for (a, b) in [(0.5, 0.3), (0.2, 0.5), (0.1, 1.0), (0.05, 2.0)] {
        let scene = compile(&[
            ("a", &format!("{a} /m")),
            ("b", &format!("{b} /m")),
            ("phase", "std.particles.petzold"),
            ("sun_zenith", "0 deg"),
            ("depths", "[0 m]"),
            ("photons", "400000"),
        ]);
        let column = shoal::render::medium::Column::new(&scene).unwrap();
        let bb = b * column.slabs[0].phase.backscatter_fraction(0);
        let u = bb / (a + bb);
        let gordon = 0.0949 * u + 0.0794 * u * u;
        let out = render(&scene, &RenderOptions::default()).unwrap();
        let r = &out.radiometers[0];
        let rrs = r.products["rrs"][0][0].unwrap();
        eprintln!(
            "a={a} b={b} u={u:.4}: rrs {rrs:.5} ± {:.5}, Gordon {gordon:.5}, ratio {:.3}",
            r.products_stderr["rrs"][0][0].unwrap(),
            rrs / gordon
        );
        assert!(
            (rrs / gordon - 1.0).abs() < 0.15,
            "a={a} b={b}: rrs {rrs} vs Gordon {gordon}"
        );
        let above = r.above_surface["Rrs"][0];
        let want = r.above_surface["Lw"][0] / r.above_surface["Ed"][0];
        assert!(
            (above - want).abs() <= 1e-12 * want,
            "Rrs {above} vs {want}"
        );
    }
}

/// `measure` takes products: each brings the quantities it is computed
/// from, and the outputs carry it; Rrs needs no tally at all.
#[test]
fn measure_names_products() {
    let text = "import std.water\nbands 550 nm\n\
        sun { zenith = 30 deg irradiance = 1 W/m^2/nm }\n\
        medium m { base = water.slab(a = 0.1 /m, b = 0.2 /m) }\n\
        sensor p = radiometer { depths = [1 m, 2 m] measure = [Kd, mu_u] }\n\
        sensor q = radiometer { depths = [1 m] measure = [Rrs] }\n\
        render { photons = 20000 }\n";
    let c = shoal::compile_source("products.shoal", text, None, &shoal::NoFiles, &[]);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    let scene = c.scene.unwrap();
    use shoal::scene::ir::{Quantity, Sensor};
    let Sensor::Radiometer { measure, .. } = &scene.sensors[0] else {
        panic!("a radiometer")
    };
    assert_eq!(measure, &[Quantity::Ed, Quantity::Eu, Quantity::Eou]);
    let out = render(&scene, &RenderOptions::default()).unwrap();
    let p = &out.radiometers[0];
    assert!(p.products["Kd"][0][0].unwrap() > 0.0);
    assert!(p.products["mu_u"][1][0].unwrap() > 0.0);
    let q = &out.radiometers[1];
    assert!(q.quantities.is_empty());
    assert!(q.above_surface["Rrs"][0] > 0.0);
}
