//! The renderer: pass 1 (photons) and the sensors it feeds.
//!
//! This build renders radiometers from pass-1 plane-crossing tallies; the
//! photon-map ray march for cameras (pass 2) is not in it yet, and the run
//! report says so.
pub mod boundary;
pub mod photon;
pub mod photon_map;
pub mod radiometer;
pub mod rng;
pub mod sampling;
pub mod sources;
pub mod transport;

use crate::scene::ir;
use radiometer::RadiometerResult;
use serde::Serialize;
use std::time::Instant;

/// Options the command line (or a host) adds to the scene's render settings.
#[derive(Clone, Debug, Default)]
pub struct RenderOptions {
    pub photons: Option<u64>,
    pub seed: Option<u64>,
    pub quality: Option<ir::Quality>,
}

/// A pass and whether it ran, with the reason.
#[derive(Clone, Debug, Serialize)]
pub struct PassRecord {
    pub name: String,
    pub enabled: bool,
    pub ran: bool,
    pub reused: bool,
    pub reason: String,
    pub time_s: f64,
}

/// Everything a render produced.
pub struct RenderOutput {
    pub radiometers: Vec<RadiometerResult>,
    pub passes: Vec<PassRecord>,
    pub budget: transport::Budget,
    pub photons_stored: usize,
    pub seed: u64,
    pub photons: u64,
    pub warnings: Vec<String>,
}

/// Photons shot for a quality preset.
pub fn preset_photons(q: ir::Quality) -> u64 {
    match q {
        ir::Quality::Draft => 200_000,
        ir::Quality::Standard => 2_000_000,
        ir::Quality::Final => 20_000_000,
    }
}

/// Renders a compiled scene.
pub fn render(scene: &ir::Scene, opts: &RenderOptions) -> Result<RenderOutput, String> {
    let quality = opts.quality.unwrap_or(scene.render.quality);
    let photons = opts
        .photons
        .or(scene.render.photons)
        .unwrap_or_else(|| preset_photons(quality));
    let seed = opts.seed.unwrap_or(scene.render.seed);
    let mut warnings = Vec::new();
    let mut passes: Vec<PassRecord> = Vec::new();
    let t0 = Instant::now();
    let sources = sources::Sources::new(scene);
    if matches!(
        scene.sky.as_ref().map(|s| &s.model),
        Some(ir::SkyModel::CieClear)
    ) {
        warnings.push(
            "the CIE clear sky is rendered with the cardioidal distribution in this build"
                .to_string(),
        );
    }
    if scene.surface.heightfield.is_some() || scene.surface.subgrid_wind_mps > 0.0 {
        warnings.push(
            "waves are not rendered yet in this build: the surface is treated as flat".to_string(),
        );
    }
    let plan = crate::scene::plan::plan(scene);
    let column = transport::Column::new(scene)?;
    // Planes: the union of all radiometer depths.
    let mut depths: Vec<f64> = scene
        .sensors
        .iter()
        .filter_map(|s| {
            if let ir::Sensor::Radiometer { depths_m, .. } = s {
                Some(depths_m.clone())
            } else {
                None
            }
        })
        .flatten()
        .collect();
    depths.sort_by(f64::total_cmp);
    depths.dedup();
    let set = transport::PassOneSettings {
        photons,
        seed,
        planes: transport::Planes {
            depths: depths.clone(),
        },
        store_photons: false,
        area_side: plan.propagation_area.side_m,
    };
    let t1 = Instant::now();
    let p1 = transport::trace(scene, &sources, &column, &set);
    let trace_s = t1.elapsed().as_secs_f64();
    let mut radiometers = Vec::new();
    for s in &scene.sensors {
        if let ir::Sensor::Radiometer { depths_m, .. } = s {
            let plane_of: Vec<usize> = depths_m
                .iter()
                .map(|d| depths.partition_point(|x| x < d))
                .collect();
            if let Some(r) = radiometer::assemble(scene, s, &plane_of, &p1, &sources) {
                radiometers.push(r);
            }
        }
    }
    if plan.enabled("camera_march") {
        warnings
            .push("cameras are not rendered yet in this build (pass 2 is not implemented)".into());
    }
    if plan.enabled("volume_photon_map") {
        warnings.push(
            "the photon map is not built yet in this build: Lu is the cone estimate from pass 1"
                .into(),
        );
    }
    // What ran: pass 1 (sources, surface, column, bottom, plane tallies).
    let ran_in_pass1 = ["sun_photons", "sky_photons", "bottom", "radiometers"];
    for p in &plan.passes {
        let ran = p.enabled && ran_in_pass1.contains(&p.name);
        passes.push(PassRecord {
            name: p.name.to_string(),
            enabled: p.enabled,
            ran,
            reused: false,
            reason: if p.enabled && !ran {
                format!("{} — NOT IMPLEMENTED in this build", p.reason)
            } else {
                p.reason.clone()
            },
            time_s: if ran { trace_s } else { 0.0 },
        });
    }
    let _ = t0;
    Ok(RenderOutput {
        radiometers,
        passes,
        budget: p1.budget,
        photons_stored: p1.stored.len(),
        seed,
        photons,
        warnings,
    })
}
