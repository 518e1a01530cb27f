//! Camera pixels against closed forms that share no code with the renderer
//! (issue 18, items 1 and 2). The photon-map comparisons against the path
//! tracer (tests/camera_radiance.rs) run both sides through the same scene
//! optics, so a factor both apply (n² where radiance crosses the surface,
//! Fresnel, the per-nm band scaling) cancels there. Here each pixel is
//! compared with its value written out from the physics:
//!
//! * a pure absorber over a Lambertian floor under the sun and a uniform
//!   sky, seen from the air (L = ρE/π · e^{−aD/μ} · t/n² + R·L_sky), from
//!   under the water looking down, looking up inside Snell's window
//!   (L = n² t L_sky plus the floor's internal reflection) and beyond it
//!   (total internal reflection), by both integrators;
//! * single scattering of the sun below a flat surface, by next-event
//!   estimation and from the photon map's order-1 photons alone, seen from
//!   under the water and from the air.
//!
//! Every case runs on two band grids of unequal widths: 450, 500, 620 nm
//! (coarse: no spectral kernel) and 540, 546, 556, 562 nm (fine: the
//! default spectral kernel of the two-step collection is applied).
//! Tolerances are 3σ of two seeds' per-pixel differences plus a stated
//! allowance; a wrong factor of 1.05 anywhere fails.

mod common;

use shoal::optics::fresnel;
use shoal::render::RenderOptions;
use shoal::render::integrators::march::{KERNEL_MAX_STEP_NM, MarchSettings};
use shoal::scene::ir::Scene;
use std::f64::consts::PI;

const COARSE: &str = "[450 nm, 500 nm, 620 nm]";
const FINE: &str = "[540 nm, 546 nm, 556 nm, 562 nm]";
const SUN_ZENITH: f64 = 30.0;
const SKY: f64 = 0.05;

/// The water and floor of one case.
#[derive(Clone, Copy)]
struct Water {
    a: f64,
    b: f64,
    g: f64,
    depth: f64,
    rho: f64,
    sky: bool,
}

/// A camera: where it is, what it looks at, its up vector (all in m).
struct View {
    label: &'static str,
    at: [f64; 3],
    look: [f64; 3],
    up: [f64; 3],
}

fn source(bands: &str, w: Water, v: &View, integrator: &str) -> String {
    source_fov(bands, w, v, integrator, 2.0)
}

fn source_fov(bands: &str, w: Water, v: &View, integrator: &str, fov: f64) -> String {
    let sky = if w.sky {
        format!("sky {{ radiance = std.sky.uniform({SKY} W/m^2/sr/nm) }}\n")
    } else {
        String::new()
    };
    let p = |x: [f64; 3]| format!("({} m, {} m, {} m)", x[0], x[1], x[2]);
    format!(
        "import std.water\nimport std.solar\nbands {bands}\n\
         sun {{ zenith = {SUN_ZENITH} deg azimuth = 180 deg irradiance = std.solar.extraterrestrial }}\n\
         {sky}\
         medium m {{ base = water.slab(a = {} /m, b = {} /m, phase = hg({}), n = 1.34) }}\n\
         bottom {{ depth = {} m reflectance = {} }}\n\
         sensor cam = camera {{ position = {} look_at = {} up = ({}, {}, {}) fov = {fov} deg resolution = 8 x 8 }}\n\
         render {{ integrator = {integrator} seed = 1 }}\n",
        w.a,
        w.b,
        w.g,
        w.depth,
        w.rho,
        p(v.at),
        p(v.look),
        v.up[0],
        v.up[1],
        v.up[2],
    )
}

fn compile(text: &str) -> Scene {
    let c = shoal::compile_source("closed_form.shoal", text, None, &shoal::NoFiles, &[]);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    c.scene.unwrap()
}

/// cos of the refracted angle in water for a ray at cosine `mu` in air.
fn mu_water(mu: f64, n: f64) -> f64 {
    (1.0 - (1.0 - mu * mu) / (n * n)).sqrt()
}

/// ∫₀¹ f(μ) dμ by the midpoint rule (f smooth; 20 000 nodes).
fn integral(f: impl Fn(f64) -> f64) -> f64 {
    let m = 20_000;
    (0..m).map(|i| f((i as f64 + 0.5) / m as f64)).sum::<f64>() / m as f64
}

/// Downward irradiance on the floor of a pure absorber, band `b`: the
/// sun's refracted beam and the uniform sky, each attenuated along its
/// refracted path, then the round trips floor → surface (internal Fresnel
/// reflection, total beyond the critical angle) → floor.
fn floor_irradiance(scene: &Scene, w: Water, b: usize) -> f64 {
    let n = scene.surface.n_water[b];
    let e_sun = scene.sun().unwrap().irradiance[b];
    let mu0 = SUN_ZENITH.to_radians().cos();
    let (a, d) = (w.a, w.depth);
    let direct =
        e_sun * mu0 * (1.0 - fresnel::reflectance(mu0, 1.0, n)) * (-a * d / mu_water(mu0, n)).exp();
    let sky = if w.sky {
        let ls = scene.sky().unwrap().radiance[b];
        2.0 * PI
            * ls
            * integral(|mu| {
                (1.0 - fresnel::reflectance(mu, 1.0, n)) * (-a * d / mu_water(mu, n)).exp() * mu
            })
    } else {
        0.0
    };
    let round_trip =
        integral(|mu| 2.0 * fresnel::reflectance(mu, n, 1.0) * (-2.0 * a * d / mu).exp() * mu);
    (direct + sky) / (1.0 - w.rho * round_trip)
}

/// The closed form of a pixel of a pure absorber (see the module doc), for
/// a camera at `v` looking along its axis (the 2° field changes it by
/// < 0.1 %).
fn pure_absorber_pixel(scene: &Scene, w: Water, v: &View, b: usize) -> f64 {
    let n = scene.surface.n_water[b];
    let ls = if w.sky {
        scene.sky().unwrap().radiance[b]
    } else {
        0.0
    };
    let floor = w.rho * floor_irradiance(scene, w, b) / PI;
    let dir: Vec<f64> = (0..3).map(|i| v.look[i] - v.at[i]).collect();
    let len = (dir[0].powi(2) + dir[1].powi(2) + dir[2].powi(2)).sqrt();
    let cos_nadir = -dir[2] / len;
    let z = v.at[2];
    let att = |path: f64| (-w.a * path).exp();
    if z > 0.0 {
        // From the air, through the surface to the floor and back.
        let mu_w = mu_water(cos_nadir, n);
        let t = 1.0 - fresnel::reflectance(cos_nadir, 1.0, n);
        floor * att(w.depth / mu_w) * t / (n * n) + fresnel::reflectance(cos_nadir, 1.0, n) * ls
    } else if cos_nadir > 0.0 {
        // Under the water, looking down at the floor.
        floor * att((w.depth + z) / cos_nadir)
    } else {
        // Looking up: the sky through the surface (n² t), and the floor by
        // internal reflection (total beyond the critical angle).
        let mu = -cos_nadir;
        let r = fresnel::reflectance(mu, n, 1.0);
        let up = -z / mu;
        let sky = if r < 1.0 {
            let mu_air = (1.0 - n * n * (1.0 - mu * mu)).sqrt();
            n * n * (1.0 - fresnel::reflectance(mu_air, 1.0, n)) * ls
        } else {
            0.0
        };
        att(up) * (sky + r * floor * att(w.depth / mu))
    }
}

/// The views of the pure absorber: from the air at nadir and at 40° off it
/// (away from the sun's glint), under the water looking down, looking up
/// 20° from the zenith inside Snell's window (away from the sun) and 60°
/// from it, beyond the critical angle.
fn views() -> Vec<View> {
    let r40 = 20.0 * 40f64.to_radians().tan();
    let up20 = 20f64.to_radians();
    let up60 = 60f64.to_radians();
    vec![
        View {
            label: "air, nadir",
            at: [0.0, 0.0, 20.0],
            look: [0.0, 0.0, 0.0],
            up: [0.0, 1.0, 0.0],
        },
        View {
            label: "air, 40°",
            at: [0.0, -r40, 20.0],
            look: [0.0, 0.0, 0.0],
            up: [0.0, 0.0, 1.0],
        },
        View {
            label: "water, down",
            at: [0.0, 0.0, -1.0],
            look: [0.0, 0.0, -2.0],
            up: [0.0, 1.0, 0.0],
        },
        View {
            label: "water, up 20°",
            at: [0.0, 0.0, -1.0],
            look: [0.0, up20.sin(), -1.0 + up20.cos()],
            up: [0.0, 0.0, 1.0],
        },
        View {
            label: "water, up 60° (total internal reflection)",
            at: [0.0, 0.0, -1.0],
            look: [0.0, up60.sin(), -1.0 + up60.cos()],
            up: [0.0, 0.0, 1.0],
        },
    ]
}

/// Asserts the rendered band means equal `want` within 3σ + `slack`.
fn check(label: &str, got: &[f64], se: &[f64], want: &[f64], slack: f64) {
    check_sigma(label, got, se, want, slack, 0.01)
}

/// As [`check`], with σ allowed up to `max_se` of the closed form.
fn check_sigma(label: &str, got: &[f64], se: &[f64], want: &[f64], slack: f64, max_se: f64) {
    for b in 0..want.len() {
        eprintln!(
            "{label} band {b}: {} ± {} vs closed form {}",
            got[b], se[b], want[b]
        );
        assert!(want[b] > 0.0, "{label}: nothing to compare in band {b}");
        assert!(
            se[b] < max_se * want[b],
            "{label} band {b}: σ {} too large",
            se[b]
        );
        assert!(
            (got[b] - want[b]).abs() < 3.0 * se[b] + slack * want[b],
            "{label} band {b}: {} ± {} vs closed form {}",
            got[b],
            se[b],
            want[b]
        );
    }
}

fn check_grid(scene: &Scene, fine: bool) {
    let w = &scene.bands.width_nm;
    assert!(
        w.iter().any(|x| (x - w[0]).abs() > 1e-9),
        "bands of unequal width: {w:?}"
    );
    let kernel = w.iter().all(|x| *x <= KERNEL_MAX_STEP_NM);
    assert_eq!(
        kernel, fine,
        "the spectral kernel applies on the fine grid only: {w:?}"
    );
}

/// A pure absorber (a = 0.3 /m) over a ρ = 0.5 floor at 2 m, under the sun
/// and a uniform sky, through a flat surface, from five views and by both
/// integrators. The photon map gets the floor's light from the sun by
/// next-event estimation and from the sky by the floor photons; the path
/// tracer from its own paths. 0.5 % allowance for the 2° field's spread of
/// angles and the floor tally's bins; dropping n², t or a band width fails.
#[test]
fn a_pure_absorber_over_a_floor_seen_from_the_air_and_from_the_water() {
    let w = Water {
        a: 0.3,
        b: 0.0,
        g: 0.0,
        depth: 2.0,
        rho: 0.5,
        sky: true,
    };
    for (bands, fine) in [(COARSE, false), (FINE, true)] {
        for v in views() {
            for integrator in ["photon_map", "path"] {
                let scene = compile(&source(bands, w, &v, integrator));
                check_grid(&scene, fine);
                let nb = scene.bands.center_nm.len();
                let want: Vec<f64> = (0..nb)
                    .map(|b| pure_absorber_pixel(&scene, w, &v, b))
                    .collect();
                let opts = RenderOptions {
                    photons: Some(200_000),
                    reference_spp: Some(8192),
                    ..RenderOptions::default()
                };
                let (got, se) = common::paired_mean(&scene, &opts);
                check(
                    &format!("{bands} {} {integrator}", v.label),
                    &got,
                    &se,
                    &want,
                    0.005,
                );
            }
        }
    }
}

/// The Henyey–Greenstein phase function (1/sr) at scattering cosine `cos`.
fn hg(g: f64, cos: f64) -> f64 {
    (1.0 - g * g) / (4.0 * PI * (1.0 + g * g - 2.0 * g * cos).powf(1.5))
}

/// Single-scattered radiance in deep water, band `b`, seen from depth `z`
/// (m) along the downward unit direction `v`: b β(ψ) E⊥(z) / (c (1 + μv/μw)),
/// E⊥ the refracted beam's normal irradiance, μv and μw the cosines of the
/// view and of the beam from the nadir, ψ the angle between the beam and
/// the light's way back along −v. (The sun's azimuth sign does not matter:
/// the fields of view below are symmetric under a half turn.)
fn single_scattered(scene: &Scene, w: Water, z: f64, v: [f64; 3], b: usize) -> f64 {
    let n = scene.surface.n_water[b];
    let mu0 = SUN_ZENITH.to_radians().cos();
    let mu_w = mu_water(mu0, n);
    let e_sun = scene.sun().unwrap().irradiance[b];
    let e_perp = e_sun * (1.0 - fresnel::reflectance(mu0, 1.0, n)) * mu0 / mu_w;
    let c = w.a + w.b;
    let beam = [0.0, (1.0 - mu_w * mu_w).sqrt(), -mu_w];
    let cos_psi = -(beam[0] * v[0] + beam[1] * v[1] + beam[2] * v[2]);
    let mu_v = -v[2];
    w.b * hg(w.g, cos_psi) * e_perp * (-c * z / mu_w).exp() / (c * (1.0 + mu_v / mu_w))
}

/// The mean over a camera's square field (`fov` degrees, looking straight
/// down with `up` = +y) of `f(direction)`: each pixel averages its square
/// of the image plane, so the image mean is this integral (64² midpoints).
fn field_mean(fov_deg: f64, f: impl Fn([f64; 3]) -> f64) -> f64 {
    let t = (fov_deg.to_radians() / 2.0).tan();
    let m = 64;
    let mut sum = 0.0;
    for i in 0..m {
        for j in 0..m {
            let u = ((i as f64 + 0.5) / m as f64 * 2.0 - 1.0) * t;
            let v = ((j as f64 + 0.5) / m as f64 * 2.0 - 1.0) * t;
            let l = (1.0 + u * u + v * v).sqrt();
            sum += f([u / l, v / l, -1.0 / l]);
        }
    }
    sum / (m * m) as f64
}

/// A downward camera at height `z` (m) with a `fov`° field.
fn down(z: f64, fov: f64) -> (View, f64) {
    let label = if z > 0.0 { "air, down" } else { "water, down" };
    (
        View {
            label,
            at: [0.0, 0.0, z],
            look: [0.0, 0.0, z - 1.0],
            up: [0.0, 1.0, 0.0],
        },
        fov,
    )
}

/// The closed form of single scattering seen from `v` with a `fov`° field:
/// in the water directly; from the air through the surface, each view
/// direction refracted and scaled by t/n².
fn single_scattering_image(scene: &Scene, w: Water, v: &View, fov: f64, b: usize) -> f64 {
    let n = scene.surface.n_water[b];
    field_mean(fov, |d| {
        if v.at[2] < 0.0 {
            return single_scattered(scene, w, -v.at[2], d, b);
        }
        let mu = -d[2];
        let mw = mu_water(mu, n);
        let s = (1.0 - mw * mw).sqrt() / (1.0 - mu * mu).sqrt().max(1e-300);
        let dw = [d[0] * s, d[1] * s, -mw];
        let t = 1.0 - fresnel::reflectance(mu, 1.0, n);
        single_scattered(scene, w, 0.0, dw, b) * t / (n * n)
    })
}

/// Single scattering of the sun (a = 0.5, b = 0.05 /m, HG(0.9), deep
/// water, no sky), the camera limited to scattering order 1 with the phase
/// function exact, looking down with a wide field (each pixel's directions
/// and scattering angles differ).
/// * By next-event estimation of the sun, from 1 m under the water and from
///   the air (each direction refracted, × t/n²): must match to 1 %.
/// * From the map's order-1 photons alone (the beam estimate with its
///   per-nm scaling and, on the fine grid, the spectral kernel), under the
///   water: four seeds of a 3 M-photon map, 3σ of their spread (σ up to
///   2 %: the map's noise) plus 2 % for the kernel's bias (measured
///   −0.9 ± 0.8 % on one band). This catches a wrong factor of 1.2, not
///   1.05; the next-event cases catch 1.05.
#[test]
fn single_scattering_seen_by_a_camera_is_analytic() {
    let w = Water {
        a: 0.5,
        b: 0.05,
        g: 0.9,
        depth: 1000.0,
        rho: 0.0,
        sky: false,
    };
    let order_one = |next_event: bool| MarchSettings {
        max_order: Some(1),
        truncation_deg: 0.0,
        sun_next_event: next_event,
        ..MarchSettings::default()
    };
    for (bands, fine) in [(COARSE, false), (FINE, true)] {
        // 40° from the air keeps the sun's glint (30° off the nadir) out.
        for (v, fov) in [down(-1.0, 60.0), down(20.0, 40.0)] {
            let scene = compile(&source_fov(bands, w, &v, "photon_map", fov));
            check_grid(&scene, fine);
            let nb = scene.bands.center_nm.len();
            let want: Vec<f64> = (0..nb)
                .map(|b| single_scattering_image(&scene, w, &v, fov, b))
                .collect();
            // The map is not read here (its order-1 photons are the ones
            // next-event estimation replaces): a small one.
            let opts = RenderOptions {
                photons: Some(20_000),
                stored_photons: Some(10_000),
                march: Some(order_one(true)),
                ..RenderOptions::default()
            };
            let (got, se) = common::paired_mean(&scene, &opts);
            check(
                &format!("{bands} {} next event", v.label),
                &got,
                &se,
                &want,
                0.01,
            );
            if v.at[2] < 0.0 {
                let opts = RenderOptions {
                    photons: Some(100_000),
                    stored_photons: Some(3_000_000),
                    march: Some(order_one(false)),
                    ..RenderOptions::default()
                };
                let (got, se) = common::seed_mean(&scene, &opts, 4);
                let label = format!("{bands} {} map order 1", v.label);
                check_sigma(&label, &got, &se, &want, 0.02, 0.02);
            }
        }
    }
}

/// Unpolarised Fresnel reflectance from air into water (index `n`) at
/// incidence cosine `mu`, from the textbook amplitudes (not the library's).
fn fresnel_textbook(mu: f64, n: f64) -> f64 {
    let mu_t = mu_water(mu, n);
    let rs = (mu - n * mu_t) / (mu + n * mu_t);
    let rp = (n * mu - mu_t) / (n * mu + mu_t);
    0.5 * (rs * rs + rp * rp)
}

/// The sky reflected by the surface, alone: over opaque water (a = 50 /m,
/// black floor) a camera in the air at 60° and 75° from nadir, looking away
/// from the sun's mirror image, sees L = R(θ)·L_sky, R the unpolarised
/// Fresnel reflectance (0.06 and 0.21 here: the reflected sky is the whole
/// pixel, where in the floor views above it is 2 % of it). Both
/// integrators, within 0.3 % (the 0.5° field's spread of R) + 3σ: a
/// reflected sky off by a factor 1.05 fails.
#[test]
fn the_sky_over_opaque_water_is_reflected_by_fresnel() {
    let w = Water {
        a: 50.0,
        b: 0.0,
        g: 0.0,
        depth: 2.0,
        rho: 0.0,
        sky: true,
    };
    for theta in [60.0f64, 75.0] {
        let (s, c) = theta.to_radians().sin_cos();
        let v = View {
            label: "air, grazing",
            at: [0.0, -20.0 * s, 20.0 * c],
            look: [0.0, 0.0, 0.0],
            up: [0.0, 0.0, 1.0],
        };
        for integrator in ["photon_map", "path"] {
            let scene = compile(&source_fov(COARSE, w, &v, integrator, 0.5));
            let nb = scene.bands.center_nm.len();
            let want: Vec<f64> = (0..nb)
                .map(|b| fresnel_textbook(c, scene.surface.n_water[b]) * SKY)
                .collect();
            let opts = RenderOptions {
                photons: Some(50_000),
                reference_spp: Some(1024),
                ..RenderOptions::default()
            };
            let (got, se) = common::paired_mean(&scene, &opts);
            check(
                &format!("sky reflected at {theta}° {integrator}"),
                &got,
                &se,
                &want,
                0.003,
            );
        }
    }
}
