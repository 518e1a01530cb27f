//! Lamps against closed forms and the reference path tracer: a radiometer
//! under a spot lamp in a pure absorber (the photon count → W normalisation
//! of a point source), the single-scattering backscatter a camera beside a
//! narrow beam sees (next-event estimation against quadrature of the
//! single-scattering integral), and a torch-lit turbid scene with a floor
//! against `integrator = path`. Fixed seeds; tolerances from the
//! estimators' standard errors.

mod common;

use common::{paired_mean, seed_mean};
use glam::DVec3;
use shoal::render::integrators::march::MarchSettings;
use shoal::render::sensors::camera::Frame;
use shoal::render::{RenderOptions, render};
use shoal::scene::ir::{self, Integrator, Scene};

fn compile(text: &str) -> Scene {
    let c = shoal::compile_source("lamp_test.shoal", text, None, &shoal::NoFiles, &[]);
    assert!(
        c.diagnostics.iter().all(|d| !d.is_error()),
        "{:?}",
        c.diagnostics
    );
    c.scene.unwrap()
}

/// A spot lamp 2 m deep aiming straight down in water that only absorbs:
/// Ed averaged over a 1 m footprint at 4 m and 6 m is (1/A)∬ I h
/// e^{−a(r − R)}/r³ dA (h the height above the plane, r the distance, the
/// light leaving the lamp's surface at its radius R = 5 cm), by quadrature. The
/// spot's 30° cone covers the footprint, so nothing goes up to the surface
/// and nothing comes back: this is all the light there is. A photon power
/// that spread the lamp over the propagation area, or missed the cone's
/// solid angle, moves Ed by the area ratio or 4π/Ω.
#[test]
fn a_radiometer_under_a_lamp_reads_the_inverse_square_law() {
    let s = compile(
        "import std.water\nimport std.lamps\nbands [500 nm]\n\
         medium m { base = water.slab(a = 0.2 /m, b = 0 /m) }\n\
         lamp spot { position = (0 m, 0 m, -2 m) aim = (0, 0, -1)\n\
           beam = lamps.spot(cone = 30 deg) intensity = 0.5 W/sr/nm }\n\
         sensor p = radiometer { at = (0 m, 0 m) depths = [4 m, 6 m] footprint = 1 m measure = [Ed, Eu] }\n",
    );
    let out = render(
        &s,
        &RenderOptions {
            photons: Some(400_000),
            seed: Some(3),
            ..RenderOptions::default()
        },
    )
    .unwrap();
    let r = &out.radiometers[0];
    let (ed, se) = (&r.quantities["Ed"], &r.stderr["Ed"]);
    for (k, depth) in [4.0, 6.0].iter().enumerate() {
        let h = depth - 2.0;
        let n = 400;
        let mut sum = 0.0;
        for i in 0..n {
            for j in 0..n {
                let x = -0.5 + (i as f64 + 0.5) / n as f64;
                let y = -0.5 + (j as f64 + 0.5) / n as f64;
                let r = (x * x + y * y + h * h).sqrt();
                sum += 0.5 * h * (-0.2 * (r - 0.05)).exp() / r.powi(3);
            }
        }
        let want = sum / (n * n) as f64;
        let (got, err) = (ed[k][0], se[k][0]);
        eprintln!("Ed({depth} m) = {got:.5e} ± {err:.1e}, quadrature {want:.5e}");
        assert!(err < 0.01 * want, "too noisy: {err} of {want}");
        assert!(
            (got - want).abs() < 4.0 * err,
            "Ed({depth} m) {got} vs {want} ± {err}"
        );
        assert_eq!(r.quantities["Eu"][k][0], 0.0, "nothing comes back up");
    }
}

/// The camera's single scattering of a narrow beam beside it, against the
/// single-scattering integral L = ∫ e^{−ct} b β̃ I(θ) e^{−c(r − R)}/r² dt along
/// each pixel's rays (isotropic scattering, so nothing is truncated),
/// averaged over each pixel by 6 × 6 rays. The march's in-scatter comes
/// from next-event estimation alone (`max_order = 0` leaves every photon
/// out). The image's total must agree within 4 standard errors (from the
/// pixels' spread), known to better than 1 %.
#[test]
fn a_camera_beside_a_narrow_beam_sees_its_single_scattering() {
    let s = compile(
        "import std.water\nimport std.lamps\nbands [500 nm]\n\
         medium m { base = water.slab(a = 0.1 /m, b = 0.4 /m, phase = isotropic) }\n\
         lamp beam { position = (0 m, 0 m, -20 m) aim = (0, 1, 0)\n\
           beam = lamps.spot(cone = 6 deg, falloff = 6 deg) intensity = 1 W/sr/nm }\n\
         sensor eye = camera { position = (0.3 m, 0 m, -20 m) look_at = (0 m, 6 m, -20 m)\n\
           up = (0, 0, 1) fov = 12 deg resolution = 12 x 12 }\n",
    );
    let opts = RenderOptions {
        photons: Some(20_000),
        stored_photons: Some(20_000),
        seed: Some(5),
        quality: Some(ir::Quality::Final),
        march: Some(MarchSettings {
            max_order: Some(0),
            truncation_deg: 0.0,
            camera_truncation_deg: 0.0,
            ..MarchSettings::default()
        }),
        ..RenderOptions::default()
    };
    let img = render(&s, &opts).unwrap().cameras.remove(0).1;
    let frame = Frame::of(&s.sensors[0]).unwrap();
    let lamp = s.lamps().next().unwrap();
    let (pos, aim) = (
        DVec3::from_array(lamp.position_m),
        DVec3::from_array(lamp.aim),
    );
    let (c, b) = (0.5, 0.4);
    let beta = 1.0 / (4.0 * std::f64::consts::PI);
    let single = |d: DVec3| {
        // Simpson over 0..80 m (e^{−40} beyond).
        let n = 8000;
        let h = 80.0 / n as f64;
        let f = |t: f64| {
            let q = frame.eye + d * t;
            let v = q - pos;
            let r = v.length();
            let theta = (v.dot(aim) / r).clamp(-1.0, 1.0).acos().to_degrees();
            let to_lamp = (-c * (r - lamp.radius_m)).exp();
            (-c * t).exp() * b * beta * lamp.beam.relative(theta) * to_lamp / (r * r)
        };
        let mut sum = f(0.0) + f(80.0);
        for i in 1..n {
            sum += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        sum * h / 3.0
    };
    let mut pixels = Vec::new();
    for y in 0..12 {
        for x in 0..12 {
            let mut want = 0.0;
            for sy in 0..6 {
                for sx in 0..6 {
                    let d = frame.ray(
                        x as f64 + (sx as f64 + 0.5) / 6.0,
                        y as f64 + (sy as f64 + 0.5) / 6.0,
                    );
                    want += single(d) / 36.0;
                }
            }
            let got = img.data[(y * 12 + x) * img.bands];
            pixels.push((got, want));
        }
    }
    // The image's total: a pixel's few jittered rays sample its footprint,
    // which across the beam's edge varies by orders of magnitude, so pixels
    // are compared in sum (each pixel's error is independent of the others').
    let n = pixels.len() as f64;
    let total: f64 = pixels.iter().map(|p| p.1).sum();
    let diff: Vec<f64> = pixels.iter().map(|(g, w)| g - w).collect();
    let mean = diff.iter().sum::<f64>() / n;
    let var = diff.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let (rel, se) = (mean * n / total, (var * n).sqrt() / total);
    eprintln!(
        "march − integral: {:.3} % ± {:.3} % of the image's total",
        100.0 * rel,
        100.0 * se
    );
    assert!(se < 0.01, "too noisy to test: ± {se}");
    assert!(rel.abs() < 4.0 * se, "{rel} ± {se}");
}

/// A diver's view of a torch-lit turbid scene (HG 0.8, b = 1 /m, floor at
/// 5 m): the photon-map camera (single scattering and the floor's direct
/// light by next-event estimation, the rest from the photons) against the
/// reference path tracer, which adds the lamp at every vertex.
#[test]
fn a_torch_lit_view_is_unbiased_against_the_path_tracer() {
    let s = compile(
        "import std.water\nimport std.lamps\nbands [450 nm, 550 nm]\n\
         medium m { base = water.slab(a = 0.2 /m, b = 1 /m, phase = hg(0.8)) }\n\
         bottom { depth = 5 m reflectance = 0.3 }\n\
         sensor diver = camera { position = (0 m, 0 m, -2 m) look_at = (0 m, 3 m, -4 m)\n\
           up = (0, 0, 1) fov = 50 deg resolution = 8 x 8 }\n\
         lamp torch { on = \"diver\" offset = (0.6 m, 0 m, 0 m) radius = 0.25 m\n\
           beam = lamps.spot(cone = 20 deg, falloff = 10 deg) intensity = 1 W/sr/nm }\n",
    );
    let mut reference = s.clone();
    reference.render.integrator = Integrator::Path;
    let (want, se) = paired_mean(
        &reference,
        &RenderOptions {
            reference_spp: Some(4096),
            ..RenderOptions::default()
        },
    );
    let (got, got_se) = seed_mean(
        &s,
        &RenderOptions {
            photons: Some(200_000),
            quality: Some(ir::Quality::Standard),
            ..RenderOptions::default()
        },
        4,
    );
    eprintln!("path {want:?} ± {se:?}\nphoton map {got:?} ± {got_se:?}");
    for b in 0..2 {
        // A lamp beside the view makes the reference's next-event
        // estimates heavy-tailed: ±3 % costs it 10 s.
        assert!(
            se[b] < 0.04 * want[b],
            "reference too noisy: {} ± {}",
            want[b],
            se[b]
        );
        let tol = 3.0 * se[b].hypot(got_se[b]) + 0.02 * want[b];
        assert!(
            (got[b] - want[b]).abs() < tol,
            "band {b}: photon map {} vs path {} (tolerance {tol})",
            got[b],
            want[b]
        );
    }
}

/// Hard cases stay finite and non-negative: water with no scattering (no
/// photon map), nearly opaque water, a camera inside its own lamp, a scene
/// a million metres from the origin, a razor-thin measured beam, and a
/// floodlight in the air over waves with the sun below the horizon.
#[test]
fn hard_lamp_cases_stay_finite_and_non_negative() {
    let cases = [
        (
            "clear",
            "a = 0.05 /m, b = 0 /m",
            "0 m",
            "(0 m, 0 m, -3 m)",
            "lamps.spot(cone = 20 deg)",
            "",
        ),
        (
            "opaque",
            "a = 500 /m, b = 50 /m",
            "0 m",
            "(0 m, 0 m, -3 m)",
            "lamps.isotropic",
            "",
        ),
        (
            "inside",
            "a = 0.1 /m, b = 0.5 /m",
            "0 m",
            "(0 m, 0.1 m, -3 m)",
            "lamps.isotropic",
            "radius = 0.5 m",
        ),
        (
            "far",
            "a = 0.1 /m, b = 0.5 /m",
            "1000000 m",
            "(1000000 m, 0.5 m, -3 m)",
            "lamps.spot(cone = 10 deg)",
            "",
        ),
        (
            "razor",
            "a = 0.1 /m, b = 0.5 /m",
            "0 m",
            "(0.2 m, 0 m, -3 m)",
            "lamps.tabulated(angle = [0 deg, 0.01 deg], relative = [1, 0])",
            "",
        ),
        (
            "air",
            "a = 0.1 /m, b = 0.5 /m",
            "0 m",
            "(0 m, 2 m, 5 m)",
            "lamps.spot(cone = 30 deg)",
            "",
        ),
        // Just above the waves: its light meets the surface at grazing
        // incidence a metre away, where the facet search is steepest.
        (
            "air, grazing",
            "a = 0.1 /m, b = 0.5 /m",
            "0 m",
            "(0 m, 2 m, 0.2 m)",
            "lamps.isotropic",
            "radius = 0.1 m",
        ),
    ];
    for (what, iops, x0, at, beam, extra) in cases {
        let waves = if what.starts_with("air") {
            "surface { wind = 6 m/s }\nsun { zenith = 100 deg irradiance = 1 W/m^2/nm }\n"
        } else {
            ""
        };
        let s = compile(&format!(
            "import std.water\nimport std.lamps\nbands [450 nm, 550 nm]\n{waves}\
             medium m {{ base = water.slab({iops}, phase = hg(0.9)) }}\n\
             bottom {{ depth = 6 m reflectance = 0.3 }}\n\
             sensor eye = camera {{ position = ({x0}, 0 m, -3 m) look_at = ({x0}, 4 m, -5 m)\n\
               up = (0, 0, 1) fov = 60 deg resolution = 6 x 6 }}\n\
             sensor p = radiometer {{ at = ({x0}, 1 m) depths = [1 m, 4 m] footprint = 2 m measure = [Ed, Eu, Lu] }}\n\
             lamp l {{ position = {at} aim = (0, 1, -0.5) beam = {beam} intensity = 1 W/sr/nm {extra} }}\n"
        ));
        let out = render(
            &s,
            &RenderOptions {
                photons: Some(20_000),
                stored_photons: Some(20_000),
                seed: Some(1),
                ..RenderOptions::default()
            },
        )
        .unwrap_or_else(|e| panic!("{what}: {e}"));
        let img = &out.cameras[0].1;
        assert!(
            img.data.iter().all(|v| v.is_finite() && *v >= 0.0),
            "{what}: camera {:?}",
            img.data
        );
        for (q, v) in &out.radiometers[0].quantities {
            assert!(
                v.iter().flatten().all(|x| x.is_finite() && *x >= 0.0),
                "{what}: {q} {v:?}"
            );
        }
    }
}

/// A floodlight above a flat surface: its refracted light in the water by
/// next-event estimation (Snell's path, Fresnel, the refracted beam's
/// spreading) against the same light from the photons alone, which the
/// surface model refracts one by one. Water that only absorbs, so the
/// image (the pool on the floor 4 m down, seen from above at up to 60°
/// from the lamp's axis) is the floor's light: with the estimate that is
/// exact but for the light the floor sends back after total internal
/// reflection, without it the floor's photons. The image means must agree
/// within 3 combined standard errors and 1 % (measured +0.2 % and +0.3 %,
/// ±0.8 %; leaving out the refracted beam's 1/cos θw moved them −10 %).
#[test]
fn a_floodlight_through_a_flat_surface_matches_its_photons() {
    floodlight_matches_its_photons("");
}

/// The floodlight over sub-grid waves (Cox–Munk facets at 5 m/s), where
/// its light in the water comes through the entry point whose facet
/// refracts it onto the point, spread as that surface spreads it
/// (`Lamp::rough_refracted_at`), against its photons refracted facet by
/// facet (measured −0.1 %, 0.0 %, ±0.5 %); and over a resolved JONSWAP field, where the photons carry it
/// alone: the photons straight from the lamp must then count in the map's
/// estimate, or its image would fall by its direct light. Same tolerance.
#[test]
fn a_floodlight_over_waves_matches_its_photons() {
    floodlight_matches_its_photons("surface { wind = 5 m/s }\n");
    floodlight_matches_its_photons(
        "surface { waves = jonswap(wind = 5 m/s, fetch = 5 km) extent = 20 m x 20 m grid = 64 x 64 }\n",
    );
}

fn floodlight_matches_its_photons(surface: &str) {
    let s = compile(&format!(
        "import std.water\nimport std.lamps\nbands [450 nm, 600 nm]\n\
         medium m {{ base = water.slab(a = 0.1 /m, b = 0 /m) }}\n\
         bottom {{ depth = 4 m reflectance = 0.5 }}\n{surface}\
         sensor eye = camera {{ position = (0 m, -3 m, 6 m) look_at = (0 m, 2 m, -4 m)\n\
           up = (0, 0, 1) fov = 50 deg resolution = 12 x 12 }}\n\
         lamp flood {{ position = (0 m, 0 m, 1 m) aim = (0, 0, -1)\n\
           beam = lamps.spot(cone = 60 deg, falloff = 10 deg) intensity = 1 W/sr/nm }}\n"
    ));
    let run = |nee: bool| {
        seed_mean(
            &s,
            &RenderOptions {
                photons: Some(100_000),
                stored_photons: Some(400_000),
                march: Some(MarchSettings {
                    sun_next_event: nee,
                    ..MarchSettings::default()
                }),
                ..RenderOptions::default()
            },
            4,
        )
    };
    let ((with, se_with), (without, se_without)) = (run(true), run(false));
    eprintln!("{surface}next-event {with:?} ± {se_with:?}\nphotons {without:?} ± {se_without:?}");
    for b in 0..2 {
        let tol = 3.0 * se_with[b].hypot(se_without[b]) + 0.01 * without[b];
        assert!(
            (with[b] - without[b]).abs() < tol,
            "band {b}: {} vs {} (tolerance {tol})",
            with[b],
            without[b]
        );
    }
}

/// Mean of a camera's image in its one band.
/// The scene `rest` under a sun at `zenith_deg` (azimuth 180°, 1 W m⁻² nm⁻¹
/// normal to its beam) and under, instead, a lamp 2 km away in the sun's
/// direction with I = E·d², which lights the surface near the origin as
/// that sun does.
fn sun_and_distant_lamp(zenith_deg: f64, rest: &str) -> (Scene, Scene) {
    let sun = compile(&format!(
        "import std.water\nbands [500 nm]\n\
         sun {{ zenith = {zenith_deg} deg azimuth = 180 deg irradiance = 1 W/m^2/nm }}\n{rest}"
    ));
    let d: f64 = 2000.0;
    let (y, z) = (
        -d * zenith_deg.to_radians().sin(),
        d * zenith_deg.to_radians().cos(),
    );
    let lamp = compile(&format!(
        "import std.water\nbands [500 nm]\n\
         lamp far {{ position = (0 m, {y} m, {z} m) intensity = {} W/sr/nm radius = 1 m }}\n{rest}",
        d * d
    ));
    (sun, lamp)
}

/// A radiometer's above-surface Lsr (first band) and its standard error.
fn lsr_of(s: &Scene) -> (f64, f64) {
    let out = render(
        s,
        &RenderOptions {
            photons: Some(20_000),
            ..RenderOptions::default()
        },
    )
    .unwrap();
    let r = &out.radiometers[0];
    (r.above_surface["Lsr"][0], r.above_surface_stderr["Lsr"][0])
}

fn image_mean(s: &Scene, photons: u64) -> f64 {
    let out = render(
        s,
        &RenderOptions {
            photons: Some(photons),
            seed: Some(2),
            ..RenderOptions::default()
        },
    )
    .unwrap();
    let d = &out.cameras[0].1.data;
    d.iter().sum::<f64>() / d.len() as f64
}

/// A floodlight seen mirrored in flat water: every pixel of a narrow view
/// onto its image is the lamp's radiance I/(πr²) times the Fresnel
/// reflectance at 45°, written out here from Fresnel's equations (a view
/// that missed the lamp reads 0, one that added the sky's formula for it
/// or forgot Fresnel reads 35× too much). The water
/// absorbs and does not scatter, so nothing else reaches the camera.
#[test]
fn a_lamp_is_mirrored_in_flat_water() {
    let s = compile(
        "import std.water\nbands [500 nm]\n\
         medium m { base = water.slab(a = 5 /m, b = 0 /m) }\n\
         lamp flood { position = (0 m, 10 m, 5 m) intensity = 1 W/sr/nm radius = 0.5 m }\n\
         sensor c = camera { position = (0 m, 0 m, 5 m) look_at = (0 m, 10 m, -5 m) up = (0, 0, 1)\n\
           fov = 0.05 deg resolution = 3 x 3 }\n",
    );
    let n = s.surface.n_water[0];
    let ci = std::f64::consts::FRAC_1_SQRT_2;
    let ct = (1.0 - (1.0 - ci * ci) / (n * n)).sqrt();
    let rs = (ci - n * ct) / (ci + n * ct);
    let rp = (n * ci - ct) / (n * ci + ct);
    let fresnel = 0.5 * (rs * rs + rp * rp);
    let want = fresnel / (std::f64::consts::PI * 0.25);
    let got = image_mean(&s, 20_000);
    eprintln!("mirrored lamp: {got:.6e}, Fresnel × I/(πr²) = {want:.6e}");
    // The view's ±0.025° about 45° moves the mean reflectance by ~1e-5.
    assert!((got - want).abs() < 1e-4 * want, "{got} vs {want}");
}

/// On rough water a lamp's glint comes by next-event estimation, as the
/// sun's does: a lamp 2 km away in the sun's direction with intensity
/// E·d² glints as that sun of irradiance E (the direction to it changes by
/// under 0.3° across the view, its distance by under 0.5 %).
#[test]
fn a_distant_lamp_glints_as_the_sun() {
    let view = "medium m { base = water.slab(a = 5 /m, b = 0 /m) }\nsurface { wind = 5 m/s }\n\
        sensor c = camera { position = (0 m, 6.428 m, 7.660 m) look_at = (0 m, 0 m, 0 m) up = (0, 0, 1)\n\
        fov = 10 deg resolution = 8 x 8 }\n";
    let (sun, lamp) = sun_and_distant_lamp(40.0, view);
    let (a, b) = (image_mean(&sun, 20_000), image_mean(&lamp, 20_000));
    eprintln!(
        "glint: sun {a:.5e}, lamp {b:.5e} ({:+.2} %)",
        100.0 * (b / a - 1.0)
    );
    assert!(a > 0.0);
    assert!((b / a - 1.0).abs() < 0.02, "sun {a} vs lamp {b}");
}

/// A radiometer above flat water sees a lamp in the air mirrored: averaged
/// over its footprint (side w, as Lw is) the sphere fills the ellipse where
/// the reflected view meets it, area πR²/μ, at radiance I/(πR²), so
/// Lsr = R(θv)·I/(μ w²) — written out here from Fresnel's law. A footprint
/// too small to hold that ellipse sees nothing.
#[test]
fn a_radiometer_sees_a_lamp_mirrored_in_flat_water() {
    let scene = |footprint: f64| {
        compile(&format!(
            "import std.water\nbands [500 nm]\n\
             medium m {{ base = water.slab(a = 0.5 /m, b = 0 /m) }}\n\
             lamp pole {{ position = (0 m, 0 m, 5 m) intensity = 2 W/sr/nm radius = 0.1 m }}\n\
             sensor p = radiometer {{ at = (0 m, 0 m) depths = [1 m] footprint = {footprint} m\n\
               measure = [Ed] view = (30 deg, 90 deg) }}\n"
        ))
    };
    let lsr = |s: &Scene| lsr_of(s).0;
    let s = scene(10.0);
    let mu = 30f64.to_radians().cos();
    let n = s.surface.n_water[0];
    let r0 =
        ((mu - (n * n - 1.0 + mu * mu).sqrt()) / (mu + (n * n - 1.0 + mu * mu).sqrt())).powi(2);
    let cos_t = (1.0 - (1.0 - mu * mu) / (n * n)).sqrt();
    let rp = ((n * mu - cos_t) / (n * mu + cos_t)).powi(2);
    let want = 0.5 * (r0 + rp) * 2.0 / (mu * 100.0);
    let got = lsr(&s);
    assert!((got - want).abs() < 1e-9 * want, "Lsr {got} vs {want}");
    // The ellipse's centre lies 5 m · tan 30° = 2.9 m from the footprint's.
    assert_eq!(lsr(&scene(4.0)), 0.0);
}

/// On rough water a radiometer's Lsr holds each air lamp's glint by
/// next-event estimation; a lamp 2 km away along the sun's direction with
/// I = E·d² lights the surface as the sun does, so its glint is the sun's.
#[test]
fn a_radiometer_sees_a_distant_lamp_glint_as_the_sun() {
    let view = "medium m { base = water.slab(a = 5 /m, b = 0 /m) }\nsurface { wind = 5 m/s }\n\
        sensor p = radiometer { at = (0 m, 0 m) depths = [1 m] measure = [Ed] view = (30 deg, 0 deg) }\n";
    let (sun, lamp) = sun_and_distant_lamp(30.0, view);
    let ((a, sa), (b, sb)) = (lsr_of(&sun), lsr_of(&lamp));
    eprintln!(
        "Lsr: sun {a:.5e} ± {sa:.1e}, lamp {b:.5e} ± {sb:.1e} ({:+.2} %)",
        100.0 * (b / a - 1.0)
    );
    assert!(a > 0.0);
    assert!(
        (b - a).abs() < 4.0 * sa.hypot(sb) + 0.002 * a,
        "sun {a} vs lamp {b}"
    );
}
