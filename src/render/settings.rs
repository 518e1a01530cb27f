//! One resolved set of render settings.
//!
//! Why one place: the photon counts, samples per pixel, target error,
//! reference-tracer budgets and march knobs come from three layers — the
//! quality preset, the scene's `render { }` block, and the caller's overrides
//! (command line, API, a watch stage). Each integrator used to resolve the
//! layers it needed on its own; now [`Settings::resolve`] does it once and
//! everything reads the result, so two passes of one render cannot disagree
//! about which preset they run.

use crate::render::{RenderOptions, march, radiometer};
use crate::scene::ir;

/// What a quality preset sets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Preset {
    /// Pass-1 photons when no radiometer value sets a target.
    pub photons: u64,
    /// Photons stored in the volume photon map (before the factor for scenes
    /// that vary across the water).
    pub stored_photons: u64,
    /// Camera samples per pixel.
    pub samples_per_pixel: u32,
    /// Relative standard error every radiometer value must reach.
    pub target_error: f64,
    /// Most pass-1 photons a target-error run may shoot.
    pub photon_cap: u64,
    /// Reference path tracer: paths per radiometer depth and band.
    pub reference_paths: u64,
    /// Reference path tracer: paths per pixel.
    pub reference_spp: u32,
}

/// The preset of each quality.
pub fn preset(q: ir::Quality) -> Preset {
    match q {
        ir::Quality::Draft => Preset {
            photons: 200_000,
            stored_photons: 200_000,
            samples_per_pixel: 1,
            target_error: 0.05,
            photon_cap: 2_000_000,
            reference_paths: 4_096,
            reference_spp: 16,
        },
        ir::Quality::Standard => Preset {
            photons: 2_000_000,
            stored_photons: 1_000_000,
            samples_per_pixel: 2,
            target_error: 0.01,
            photon_cap: 50_000_000,
            reference_paths: 65_536,
            reference_spp: 64,
        },
        ir::Quality::Final => Preset {
            photons: 20_000_000,
            stored_photons: 4_000_000,
            samples_per_pixel: 8,
            target_error: 0.003,
            photon_cap: 500_000_000,
            reference_paths: 1_048_576,
            reference_spp: 256,
        },
    }
}

/// Photons stored, camera beam discs and the camera's core k are this many
/// times the preset's in scenes that vary across the water: the map spreads
/// over the whole area (hundreds of times the 10 m square of a homogeneous
/// one), and four times the photons is what the default harbour affords in
/// its minute.
pub const INHOMOGENEOUS_MAP_FACTOR: u64 = 4;

/// Every knob of one render, resolved.
#[derive(Clone, Debug)]
pub struct Settings {
    pub quality: ir::Quality,
    pub seed: u64,
    /// Pass-1 photons when fixed (`--photons`, `render { photons }`); None:
    /// chosen by the target error, or the preset's when nothing is targeted.
    pub photons: Option<u64>,
    /// Pass-1 photons of the preset (nothing to target, or the map's shots
    /// without a volume map).
    pub preset_photons: u64,
    /// Photons the volume map is sized to store.
    pub stored_photons: u64,
    /// Relative standard error of radiometer values, and the photon cap.
    pub target_error: f64,
    pub photon_cap: u64,
    pub samples_per_pixel: u32,
    pub reference_paths: u64,
    pub reference_spp: u32,
    /// Pass-2 knobs as given (the map's density may raise `max_radius`).
    pub march: march::MarchSettings,
    /// Photons per beam disc of the cameras' beam radiance estimate
    /// (0 = the point estimate).
    pub beam_k: usize,
    /// The cameras' core k of the point estimate.
    pub camera_k: usize,
    /// Marches averaged per radiometer depth for `Lu_march`.
    pub lu_marches: usize,
    /// Depth splitting in target-driven runs.
    pub splitting: bool,
    /// Eu and Eou by expected upward crossings.
    pub expected_upwelling: bool,
    /// Water-leaving radiance with the capped-off forward peak followed.
    pub lw_follow_peak: bool,
    /// The water-leaving estimate's truncation cone, degrees.
    pub lw_cone_deg: f64,
}

impl Settings {
    /// The preset of the quality asked for (the caller's, else the scene's),
    /// then the scene's `render { }` values, then the caller's overrides.
    pub fn resolve(scene: &ir::Scene, opts: &RenderOptions) -> Settings {
        let quality = opts.quality.unwrap_or(scene.render.quality);
        let p = preset(quality);
        let varies = super::inhomogeneous(scene);
        let factor = if varies { INHOMOGENEOUS_MAP_FACTOR } else { 1 };
        // The scene's camera cone, unless the caller set the march settings.
        let march = opts
            .march
            .unwrap_or_else(|| march::MarchSettings::default().for_scene(scene));
        // A caller who set the march settings chose the camera's k too;
        // otherwise where the map is thin the camera gathers more photons.
        let (beam_k, camera_k) = match &opts.march {
            Some(m) => (m.beam_k, m.k_camera),
            None => (
                factor as usize * march.beam_k,
                factor as usize * march.k_camera,
            ),
        };
        let follow = opts.lw_follow_peak.unwrap_or(true);
        Settings {
            quality,
            seed: opts.seed.unwrap_or(scene.render.seed),
            // 0 means "the preset's", as `render { photons = 0 }` does in a
            // scene (a fixed run of 0 photons would size the map from no
            // photons at all).
            photons: opts.photons.or(scene.render.photons).filter(|n| *n > 0),
            preset_photons: p.photons,
            stored_photons: opts.stored_photons.unwrap_or(factor * p.stored_photons),
            target_error: opts.target_error.unwrap_or(p.target_error),
            photon_cap: p.photon_cap,
            samples_per_pixel: opts.samples_per_pixel.unwrap_or(p.samples_per_pixel),
            reference_paths: opts.reference_paths.unwrap_or(p.reference_paths),
            reference_spp: opts.reference_spp.unwrap_or(p.reference_spp),
            march,
            beam_k,
            camera_k,
            lu_marches: opts.lu_marches.unwrap_or(radiometer::LU_MARCHES),
            splitting: opts.splitting.unwrap_or(true),
            expected_upwelling: opts.expected_upwelling.unwrap_or(true),
            lw_follow_peak: follow,
            lw_cone_deg: opts.lw_cone_deg.unwrap_or(if follow {
                crate::render::integrators::photon_pass::LW_TRUNCATION_DEG
            } else {
                crate::render::integrators::photon_pass::LU_TRUNCATION_DEG
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::scene::compile_for_test as scene;

    const SLAB: &str = "import std.water\nbands 550 nm\nsun { zenith = 30 deg irradiance = 1 W/m^2/nm }\nmedium m { base = water.slab(a = 0.1 /m, b = 0.5 /m) }\nsensor p = radiometer { depths = [1 m] }\n";

    /// The layers apply in order: preset, then the scene's block, then the
    /// caller; a caller's quality picks the preset of every knob at once.
    #[test]
    fn overrides_beat_the_scene_which_beats_the_preset() {
        let s = scene(&format!(
            "{SLAB}render {{ quality = final seed = 5 photons = 1000 }}\n"
        ));
        let r = Settings::resolve(&s, &RenderOptions::default());
        assert_eq!(
            (r.quality, r.seed, r.photons),
            (ir::Quality::Final, 5, Some(1000))
        );
        assert_eq!(
            r.samples_per_pixel,
            preset(ir::Quality::Final).samples_per_pixel
        );
        let o = RenderOptions {
            quality: Some(ir::Quality::Draft),
            seed: Some(9),
            photons: Some(77),
            target_error: Some(0.2),
            ..Default::default()
        };
        let r = Settings::resolve(&s, &o);
        let d = preset(ir::Quality::Draft);
        assert_eq!(
            (r.quality, r.seed, r.photons),
            (ir::Quality::Draft, 9, Some(77))
        );
        assert_eq!(
            (r.samples_per_pixel, r.reference_spp),
            (d.samples_per_pixel, d.reference_spp)
        );
        assert_eq!(r.target_error, 0.2);
        assert_eq!(r.stored_photons, d.stored_photons);
        assert_eq!(r.beam_k, march::MarchSettings::default().beam_k);
    }

    /// The scene's `camera_truncation` sets the cameras' cone, unless the
    /// caller set the march settings; without it the default.
    #[test]
    fn the_scenes_camera_cone_reaches_the_march() {
        let s = scene(&format!("{SLAB}render {{ camera_truncation = 20 deg }}\n"));
        let r = Settings::resolve(&s, &RenderOptions::default());
        assert!((r.march.camera_truncation_deg - 20.0).abs() < 1e-9);
        let caller = RenderOptions {
            march: Some(march::MarchSettings::default()),
            ..Default::default()
        };
        let r = Settings::resolve(&s, &caller);
        assert_eq!(r.march.camera_truncation_deg, march::CAMERA_TRUNCATION_DEG);
        let r = Settings::resolve(&scene(SLAB), &RenderOptions::default());
        assert_eq!(r.march.camera_truncation_deg, march::CAMERA_TRUNCATION_DEG);
    }

    /// Zero photons, from the caller or the scene, means the preset's
    /// target-driven count, never a fixed run of none (which sized the map
    /// from an empty pass 1: 50 M photons).
    #[test]
    fn zero_photons_means_the_presets() {
        let s = scene(&format!("{SLAB}render {{ photons = 0 }}\n"));
        assert_eq!(
            Settings::resolve(&s, &RenderOptions::default()).photons,
            None
        );
        let o = RenderOptions {
            photons: Some(0),
            ..Default::default()
        };
        assert_eq!(Settings::resolve(&scene(SLAB), &o).photons, None);
    }

    /// Presets get strictly more expensive and more accurate with quality.
    #[test]
    fn presets_are_ordered() {
        let [d, s, f] = [
            ir::Quality::Draft,
            ir::Quality::Standard,
            ir::Quality::Final,
        ]
        .map(preset);
        for (a, b) in [(d, s), (s, f)] {
            assert!(a.photons < b.photons && a.stored_photons < b.stored_photons);
            assert!(a.samples_per_pixel < b.samples_per_pixel && a.photon_cap < b.photon_cap);
            assert!(a.target_error > b.target_error && a.reference_paths < b.reference_paths);
        }
    }
}
