//! Peer-to-peer validation (phase IV) against an independent slab solution:
//! total reflectance and transmittance from Prahl's adding-doubling code
//! (iadpython; the table and the script that made it are in
//! `validation/adding_doubling.csv` and `tools/adding_doubling_reference.py`).
//! Shoal's forward Monte Carlo counts photons leaving through the top (R) and
//! reaching the black bottom (T); the tolerance is 4 binomial standard errors
//! plus the adding-doubling quadrature uncertainty recorded in the table.

use shoal::render::{integrators::photon_pass, lights::Lights, medium, tally};
use shoal::scene::ir::Scene;
use std::path::Path;

const PHOTONS: u64 = 200_000;

struct Case {
    albedo: f64,
    tau: f64,
    g: f64,
    n: f64,
    /// (R, T) for collimated normal incidence and for diffuse incidence.
    collimated: (f64, f64),
    diffuse: (f64, f64),
    /// Adding-doubling quadrature uncertainty (8 vs 16 points).
    quad_err: f64,
}

fn cases() -> Vec<Case> {
    let text = std::fs::read_to_string("validation/adding_doubling.csv").unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("albedo"))
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            Case {
                albedo: v[0],
                tau: v[1],
                g: v[2],
                n: v[3],
                collimated: (v[4], v[5]),
                diffuse: (v[6], v[7]),
                quad_err: v[8],
            }
        })
        .collect()
}

/// R and T of pass 1 with a black bottom at 1 m (so c = τ per metre).
fn reflect_transmit(scene: &Scene) -> (f64, f64) {
    let lights = Lights::new(scene);
    let column = medium::Column::new(scene).unwrap();
    let set = photon_pass::PassOneSettings {
        photons: PHOTONS,
        seed: 7,
        planes: tally::Planes::default(),
        store_photons: false,
        store_surface: false,
        area_side: 10.0,
        area_center: [0.0, 0.0],
        views: Vec::new(),
        importance: None,
        expected_upwelling: true,
        follow_peak: true,
        lw_cone_deg: photon_pass::LW_TRUNCATION_DEG,
    };
    let b = photon_pass::trace(scene, &lights, &column, &set).budget;
    let n = b.shot as f64;
    (b.escaped_up as f64 / n, b.absorbed_bottom as f64 / n)
}

fn slab_scene(c: &Case) -> Scene {
    slab_over(c, 0.0)
}

/// The slab over a Lambertian bottom of albedo `rho` at its base.
fn slab_over(c: &Case, rho: f64) -> Scene {
    let sets: Vec<(String, String)> = [
        ("bottom_albedo", format!("{rho}")),
        ("a", format!("{} /m", (1.0 - c.albedo) * c.tau)),
        ("b", format!("{} /m", c.albedo * c.tau)),
        ("phase", format!("hg({})", c.g)),
        ("n", format!("{}", c.n)),
        ("depth", "1 m".to_string()),
        ("sun_zenith", "0 deg".to_string()),
        ("depths", "[0 m]".to_string()),
    ]
    .into_iter()
    .map(|(a, b)| (a.to_string(), b))
    .collect();
    let comp = shoal::compile_file(Path::new("lang_examples/validation/slab.shoal"), &sets);
    assert!(!comp.has_errors(), "{}", comp.render_diagnostics());
    comp.scene.unwrap()
}

/// The same slab lit only by a uniform sky.
fn diffuse_scene(c: &Case) -> Scene {
    let src = format!(
        "import std.water\nbands 550 nm\n\
         sky {{ radiance = std.sky.uniform(0.05 W/m^2/sr/nm)  quads = 32 x 8 }}\n\
         medium slab {{ base = water.slab(a = {a} /m, b = {b} /m, phase = hg({g}), n = {n}) }}\n\
         bottom {{ depth = 1 m  reflectance = 0 }}\n\
         sensor profile = radiometer {{ at = (0 m, 0 m)  depths = [0 m]  measure = [Ed] }}\n",
        a = (1.0 - c.albedo) * c.tau,
        b = c.albedo * c.tau,
        g = c.g,
        n = c.n
    );
    let comp = shoal::compile_source("diffuse", &src, None, &shoal::FsResolver, &[]);
    assert!(!comp.has_errors(), "{}", comp.render_diagnostics());
    comp.scene.unwrap()
}

fn check(label: &str, got: f64, expect: f64, quad_err: f64) {
    let se = (expect * (1.0 - expect) / PHOTONS as f64).sqrt();
    let tol = 4.0 * se + quad_err;
    eprintln!(
        "{label}: Shoal {got:.5}, adding-doubling {expect:.5}, diff {:+.5}, tolerance {tol:.5}",
        got - expect
    );
    assert!(
        (got - expect).abs() <= tol,
        "{label}: Shoal {got:.5} vs adding-doubling {expect:.5} (tolerance {tol:.5})"
    );
}

#[test]
fn collimated_slab_matches_adding_doubling() {
    for c in cases() {
        let (r, t) = reflect_transmit(&slab_scene(&c));
        let label = format!("ω={} τ={} g={} n={}", c.albedo, c.tau, c.g, c.n);
        check(&format!("{label} R"), r, c.collimated.0, c.quad_err);
        // With n ≠ 1 the adding-doubling slab has a water/air bottom, Shoal a
        // black one: only R of the optically thick cases is comparable.
        if c.n == 1.0 {
            check(&format!("{label} T"), t, c.collimated.1, c.quad_err);
        }
    }
}

#[test]
fn diffusely_lit_slab_matches_adding_doubling() {
    for c in cases() {
        let (r, t) = reflect_transmit(&diffuse_scene(&c));
        let label = format!("diffuse ω={} τ={} g={} n={}", c.albedo, c.tau, c.g, c.n);
        check(&format!("{label} R"), r, c.diffuse.0, c.quad_err);
        if c.n == 1.0 {
            check(&format!("{label} T"), t, c.diffuse.1, c.quad_err);
        }
    }
}

/// A Lambertian bottom of albedo ρ under the slab (issue 18 item 4, issue
/// 13's adding-doubling extension), n = 1. The bottom turns whatever
/// reaches it into uniform radiance, which is the table's diffuse case seen
/// from below (the slab is symmetric at n = 1), so adding the bottom is
/// exact in total fluxes:
///   R(ρ) = R_c + T_c ρ T_d / (1 − ρ R_d),
/// the geometric series of the bottom's reflections. The tolerance is 4
/// binomial σ plus the table's quadrature error carried through the formula.
/// Against the black-bottom R this is 5–40 % more: a missing round trip or
/// a bottom that reflects ρ² fails.
#[test]
fn lambertian_bottom_under_the_slab_matches_adding_doubling() {
    // (The deep rows, for tests/depth_splitting.rs, have no light at the bottom.)
    for c in cases()
        .into_iter()
        .filter(|c| c.n == 1.0 && c.collimated.1 > 1e-3)
    {
        for rho in [0.3, 1.0] {
            let (r, _) = reflect_transmit(&slab_over(&c, rho));
            let ((rc, tc), (rd, td)) = (c.collimated, c.diffuse);
            let loop_gain = 1.0 / (1.0 - rho * rd);
            let expect = rc + tc * rho * td * loop_gain;
            // |∂R/∂x| summed over the four table values.
            let sens = 1.0
                + rho * td * loop_gain
                + tc * rho * loop_gain
                + tc * rho * td * rho * loop_gain * loop_gain;
            let label = format!("ω={} τ={} g={} ρ={rho}", c.albedo, c.tau, c.g);
            check(&format!("{label} R"), r, expect, sens * c.quad_err);
            assert!(
                expect > 1.05 * rc,
                "{label}: the bottom must matter here ({expect} vs {rc})"
            );
        }
    }
}

/// Two layers of 0.5 m each, n = 1, over the black bottom at 1 m
/// (issue 13: depth-layered IOPs against adding-doubling): the table adds
/// each layer's reflection and transmission matrices with iadpython's own
/// adding equations (validation/adding_doubling_layers.csv).
#[test]
fn layered_slab_matches_adding_doubling() {
    let text = std::fs::read_to_string("validation/adding_doubling_layers.csv").unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("top_albedo"))
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert!(rows.len() >= 3);
    for v in rows {
        let layer = |k: usize| {
            let (albedo, tau, g) = (v[k], v[k + 1], v[k + 2]);
            // c = τ / 0.5 m
            (2.0 * (1.0 - albedo) * tau, 2.0 * albedo * tau, g)
        };
        let ((at, bt, gt), (ab, bb, gb)) = (layer(0), layer(3));
        let light = |collimated: bool| {
            if collimated {
                "sun { zenith = 0 deg irradiance = 1 W/m^2/nm }".to_string()
            } else {
                "sky { radiance = std.sky.uniform(0.05 W/m^2/sr/nm)  quads = 32 x 8 }".to_string()
            }
        };
        let label = format!(
            "top ω={} τ={} g={} over ω={} τ={} g={}",
            v[0], v[1], v[2], v[3], v[4], v[5]
        );
        for (collimated, (r_ad, t_ad)) in [(true, (v[6], v[7])), (false, (v[8], v[9]))] {
            let src = format!(
                "import std.water\nbands 550 nm\n{}\n\
                 medium slab {{\n base = water.slab(a = 0 /m, b = 0 /m, n = 1)\n\
                 constituent top {{ a(λ) = 0 /m  b(λ) = 0 /m  phase = hg({gt}) }}\n\
                 constituent bot {{ a(λ) = 0 /m  b(λ) = 0 /m  phase = hg({gb}) }}\n\
                 layer 0 m .. 0.5 m {{ top.a = {at} /m  top.b = {bt} /m }}\n\
                 layer 0.5 m .. 1 m {{ bot.a = {ab} /m  bot.b = {bb} /m }}\n}}\n\
                 bottom {{ depth = 1 m  reflectance = 0 }}\n\
                 sensor profile = radiometer {{ depths = [0 m]  measure = [Ed] }}\n",
                light(collimated)
            );
            let comp = shoal::compile_source("layers", &src, None, &shoal::FsResolver, &[]);
            assert!(!comp.has_errors(), "{}", comp.render_diagnostics());
            let scene = comp.scene.unwrap();
            assert_eq!(scene.medium.slabs.len(), 2, "{label}: two slabs");
            let (r, t) = reflect_transmit(&scene);
            let kind = if collimated { "collimated" } else { "diffuse" };
            check(&format!("{label} {kind} R"), r, r_ad, v[10]);
            check(&format!("{label} {kind} T"), t, t_ad, v[10]);
        }
    }
}
