//! The moon: its place and phase from the ephemeris, its placeholder
//! brightness against the Sun–Moon magnitude difference, a moonlit night
//! against the sun's own (validated) disk, and moonlight beside the sun,
//! which comes by photons alone, against the two lights rendered apart.
//! Fixed seeds; tolerances from the estimators' standard errors.

use shoal::render::{RenderOptions, render};
use shoal::scene::ir::Scene;

fn compile(text: &str) -> (Scene, Vec<shoal::Diagnostic>) {
    let c = shoal::compile_source("moon_test.shoal", text, None, &shoal::NoFiles, &[]);
    assert!(
        c.diagnostics.iter().all(|d| !d.is_error()),
        "{:?}",
        c.diagnostics
    );
    (c.scene.unwrap(), c.diagnostics)
}

const WATER: &str = "import std.water\nimport std.solar\nbands [450 nm, 550 nm]\n\
    medium m { base = water.slab(a = 0.1 /m, b = 0.4 /m) }\n";

/// The ephemeris block puts the moon where `optics::moon` does (itself
/// checked against Meeus's worked example) and the placeholder's irradiance
/// is the sunlight times the Lambert-sphere factor at that phase and
/// distance, with a warning. The factor at full moon lies within a factor
/// of 1.6 of 10^(−0.4·14.0) = 2.5e-6, the ratio of the full moon's
/// brightness to the sun's (apparent magnitudes −12.7 and −26.7); it falls
/// with the phase and is zero at new moon.
#[test]
fn the_placeholder_moon_is_the_ephemeris_moon_lit_by_the_sunlight() {
    let (s, diags) = compile(&format!(
        "{WATER}moon {{ position = ephemeris(2026-12-24T23:00Z, lat = 43.27 deg, lon = -77.60 deg)\n\
         sunlight = std.solar.extraterrestrial }}\nsensor p = radiometer {{ depths = [1 m] }}\n"
    ));
    let m = s.moon().unwrap();
    let utc = shoal::optics::sun::UtcDateTime {
        year: 2026,
        month: 12,
        day: 24,
        hour: 23,
        minute: 0,
        second: 0.0,
    };
    let obs = shoal::optics::sun::Observer {
        latitude_deg: 43.27,
        longitude_deg: -77.60,
        elevation_m: 0.0,
        atmosphere: None,
    };
    let p = shoal::optics::moon::moon_position(&utc, &obs, None).unwrap();
    assert!((m.zenith_deg - p.zenith_deg).abs() < 1e-9);
    assert!((m.azimuth_deg - p.azimuth_deg).abs() < 1e-9);
    assert!((m.half_angle_deg - p.angular_radius_deg).abs() < 1e-12);
    assert!((m.phase_angle_deg - p.phase_angle_deg).abs() < 1e-12);
    assert!(m.placeholder);
    let k = shoal::optics::moon::lunar_irradiance_factor_placeholder(
        p.phase_angle_deg,
        p.distance_km,
        p.sun_distance_km,
    );
    let (sun, _) = compile(&format!(
        "{WATER}sun {{ zenith = 30 deg irradiance = std.solar.extraterrestrial }}\n\
         sensor p = radiometer {{ depths = [1 m] }}\n"
    ));
    for (e, e0) in m.irradiance.iter().zip(&sun.sun().unwrap().irradiance) {
        assert!((e - k * e0).abs() < 1e-12 * e, "{e} vs {k} × {e0}");
    }
    assert!(
        diags
            .iter()
            .any(|d| d.code == "shoal::moon::placeholder" && !d.is_error())
    );
    let full = |phase: f64| {
        shoal::optics::moon::lunar_irradiance_factor_placeholder(
            phase,
            shoal::optics::moon::MEAN_DISTANCE_KM,
            shoal::optics::moon::AU_KM,
        )
    };
    let magnitudes = 10f64.powf(-0.4 * 14.0);
    assert!(
        full(0.0) > magnitudes / 1.6 && full(0.0) < magnitudes * 1.6,
        "full moon {} vs {magnitudes}",
        full(0.0)
    );
    assert!(full(0.0) > full(45.0) && full(45.0) > full(90.0) && full(90.0) > full(135.0));
    assert!(full(180.0).abs() < 1e-20);
}

/// At night the moon is the disk that next-event estimation follows, and a
/// uniform disk's light does not depend on what makes it bright: a moon
/// given the sun's place, size and irradiance renders exactly what that
/// sun renders, radiometer and camera (whose view holds the disk's glint
/// and single scattering), to the bit.
#[test]
fn a_moonlit_night_renders_as_the_sun_with_the_moons_light() {
    let disk = "zenith = 35 deg azimuth = 200 deg half_angle = 0.26 deg irradiance = 3e-6 W/m^2/nm";
    let rest = "sensor p = radiometer { depths = [0 m, 2 m, 6 m] measure = [Ed, Eu, Lu] }\n\
        sensor c = camera { position = (0 m, 0 m, -2 m) look_at = (0 m, 4 m, 0 m) up = (0, 0, 1)\n\
        fov = 60 deg resolution = 8 x 8 }\n\
        surface { wind = 4 m/s }\n";
    let (moon, _) = compile(&format!("{WATER}moon {{ {disk} }}\n{rest}"));
    let (sun, _) = compile(&format!("{WATER}sun {{ {disk} }}\n{rest}"));
    let opts = RenderOptions {
        photons: Some(60_000),
        seed: Some(5),
        ..RenderOptions::default()
    };
    let (a, b) = (render(&moon, &opts).unwrap(), render(&sun, &opts).unwrap());
    assert_eq!(
        a.radiometers[0].quantities, b.radiometers[0].quantities,
        "radiometer"
    );
    assert_eq!(a.cameras[0].1.data, b.cameras[0].1.data, "camera");
    assert!(a.radiometers[0].quantities["Ed"][1][0] > 0.0);
    let plan = moon.plan();
    assert!(plan.enabled(shoal::scene::plan::Pass::MoonPhotons));
    assert!(!plan.enabled(shoal::scene::plan::Pass::SunPhotons));
}

/// Beside a risen sun the moon's light comes by its photons alone (the sun
/// keeps next-event estimation): the irradiance under a sun and a moon is
/// the sum of the two rendered apart, within 4σ of the three estimates'
/// combined error. A moon lost from the photons, or counted twice by a
/// disk radiance that next-event estimation already holds, moves it by
/// the moon's share (made a third here by an unphysically bright moon).
#[test]
fn moonlight_beside_the_sun_adds_to_the_sunlight() {
    let sun = "sun { zenith = 20 deg irradiance = 1 W/m^2/nm }";
    let moon = "moon { zenith = 60 deg azimuth = 90 deg irradiance = 1 W/m^2/nm }";
    let rest = "sensor p = radiometer { depths = [1 m, 4 m] measure = [Ed, Eu] }\n";
    let opts = RenderOptions {
        photons: Some(300_000),
        seed: Some(11),
        ..RenderOptions::default()
    };
    let run = |lights: &str| {
        let (s, _) = compile(&format!("{WATER}{lights}\n{rest}"));
        render(&s, &opts).unwrap().radiometers.remove(0)
    };
    let (both, alone_sun, alone_moon) = (run(&format!("{sun}\n{moon}")), run(sun), run(moon));
    for q in ["Ed", "Eu"] {
        for k in 0..2 {
            for b in 0..2 {
                let v = |r: &shoal::RadiometerResult| (r.quantities[q][k][b], r.stderr[q][k][b]);
                let ((x, sx), (y, sy), (z, sz)) = (v(&both), v(&alone_sun), v(&alone_moon));
                let sigma = (sx * sx + sy * sy + sz * sz).sqrt();
                eprintln!("{q}[{k}][{b}]: {x:.5} vs {y:.5} + {z:.5} ± {sigma:.1e}");
                assert!(sigma < 0.02 * x, "too noisy: {sigma} of {x}");
                assert!(
                    (x - (y + z)).abs() < 4.0 * sigma,
                    "{q}[{k}][{b}]: {x} vs {y} + {z} ± {sigma}"
                );
            }
        }
    }
}
