//! `shoal bench --skip`: what the effects plan saves. For each pass a scene
//! skips that can meaningfully be forced on, the scene is changed minimally
//! so the pass runs, and pass 1 (with the photon map) is timed both ways.
//!
//! Forcing is done on the scene, not inside the renderer (the renderer
//! runs exactly what the plan says): the photon map by asking a radiometer
//! for `Lu` (which needs in-scattered radiance), the plane-crossing tallies
//! by adding a 21-depth radiometer, the wave surface by adding the harbor's
//! JONSWAP height field. Passes whose forcing would only add work with no
//! input to do it on (a camera pass without a camera, sky photons without a
//! sky) are listed with the counters that show they did not run.

use crate::render::{RenderOptions, trace_light};
use crate::scene::ir;
use crate::scene::plan::Pass;
use std::time::Instant;

/// One row: a skipped pass and what running it anyway cost.
#[derive(Clone, Debug)]
pub struct SkipRow {
    pub scene: String,
    pub pass: String,
    /// Seconds for pass 1 + photon map as planned and with the pass forced on.
    pub planned_s: f64,
    pub forced_s: Option<f64>,
    /// Photon-map bytes as planned and forced.
    pub planned_bytes: usize,
    pub forced_bytes: Option<usize>,
    pub note: String,
}

/// Best of three runs (the machine may be shared), and the map's bytes.
fn time_light(scene: &ir::Scene, o: &RenderOptions) -> Result<(f64, usize), String> {
    let mut best = f64::INFINITY;
    let mut bytes = 0;
    for _ in 0..3 {
        let t = Instant::now();
        let lf = trace_light(scene, o)?;
        best = best.min(t.elapsed().as_secs_f64());
        bytes = lf.map.as_ref().map_or(0, |m| m.memory_bytes());
    }
    Ok((best, bytes))
}

/// The rows of one scene, shooting `photons` (and storing as many) per run.
pub fn skip_savings(name: &str, scene: &ir::Scene, photons: u64) -> Result<Vec<SkipRow>, String> {
    let o = RenderOptions {
        photons: Some(photons),
        stored_photons: Some(photons),
        quality: Some(ir::Quality::Draft),
        ..Default::default()
    };
    let plan = scene.plan();
    let (planned_s, planned_bytes) = time_light(scene, &o)?;
    let mut rows = Vec::new();
    let row = |pass: Pass, forced: Option<(f64, usize)>, note: String| SkipRow {
        scene: name.to_string(),
        pass: pass.name().to_string(),
        planned_s,
        forced_s: forced.map(|f| f.0),
        planned_bytes,
        forced_bytes: forced.map(|f| f.1),
        note,
    };
    for p in plan.passes.iter().filter(|p| !p.enabled) {
        match p.name {
            Pass::VolumePhotonMap if !p.reason.starts_with("no scattering") => {
                let mut s = scene.clone();
                for sen in &mut s.sensors {
                    if let ir::Sensor::Radiometer { measure, .. } = sen {
                        measure.push(ir::Quantity::Lu);
                    }
                }
                rows.push(row(
                    p.name,
                    Some(time_light(&s, &o)?),
                    "forced by asking the radiometers for Lu".into(),
                ));
            }
            Pass::Radiometers => {
                let mut s = scene.clone();
                s.sensors.push(ir::Sensor::Radiometer {
                    name: "forced".into(),
                    at_m: plan.propagation_area.center_m,
                    depths_m: (0..=20).map(|i| i as f64 * 0.5).collect(),
                    footprint_m: None,
                    view_deg: None,
                    measure: vec![ir::Quantity::Ed, ir::Quantity::Eu],
                    response: None,
                    src: Default::default(),
                });
                rows.push(row(
                    p.name,
                    Some(time_light(&s, &o)?),
                    "forced with a 21-depth Ed/Eu radiometer (plane-crossing tallies)".into(),
                ));
            }
            Pass::WaveSurface => {
                let mut s = scene.clone();
                s.surface.heightfield = Some(ir::HeightField {
                    spectrum: ir::WaveSpectrum::Jonswap {
                        wind_mps: 5.0,
                        fetch_m: 15_000.0,
                        gamma: 3.3,
                    },
                    wind_dir_deg: 0.0,
                    extent_m: [200.0, 200.0],
                    grid: [256, 256],
                    seed: 1,
                    depth_m: None,
                });
                rows.push(row(
                    p.name,
                    Some(time_light(&s, &o)?),
                    "forced with the harbor's waves (JONSWAP 5 m/s, 256² FFT)".into(),
                ));
            }
            _ => rows.push(row(p.name, None, format!("not forced: {}", p.reason))),
        }
    }
    Ok(rows)
}

/// The rows as a table.
pub fn format_rows(rows: &[SkipRow]) -> String {
    let mut s = format!(
        "{:<22} {:<20} {:>9} {:>9} {:>8} {:>10} {:>10}  note\n",
        "scene", "skipped pass", "plan s", "forced s", "saved", "map MB", "forced MB"
    );
    for r in rows {
        let mb = |b: usize| format!("{:.1}", b as f64 / 1e6);
        let (f, saved) = match r.forced_s {
            Some(f) => (
                format!("{f:.3}"),
                format!("{:.0}%", 100.0 * (1.0 - r.planned_s / f)),
            ),
            None => ("-".into(), "-".into()),
        };
        s.push_str(&format!(
            "{:<22} {:<20} {:>9.3} {:>9} {:>8} {:>10} {:>10}  {}\n",
            r.scene,
            r.pass,
            r.planned_s,
            f,
            saved,
            mb(r.planned_bytes),
            r.forced_bytes.map_or("-".into(), mb),
            r.note
        ));
    }
    s
}

/// The rows for every example scene (and the slab with irradiances only,
/// where the photon map is the pass skipped), or for the files given.
pub fn examples_rows(files: &[std::path::PathBuf], photons: u64) -> Result<Vec<SkipRow>, String> {
    let mut rows = Vec::new();
    let defaults = files.is_empty();
    let list: Vec<std::path::PathBuf> = if defaults {
        [
            "lang_examples/harbor.shoal",
            "lang_examples/clear_ocean.shoal",
            "lang_examples/diver.shoal",
            "lang_examples/aerial_hyperspectral.shoal",
            "lang_examples/validation/slab.shoal",
        ]
        .iter()
        .map(std::path::PathBuf::from)
        .collect()
    } else {
        files.to_vec()
    };
    for f in &list {
        let c = crate::compile_file(f, &[]);
        let Some(scene) = c.scene else {
            return Err(format!("{}:\n{}", f.display(), c.render_diagnostics()));
        };
        let name = f
            .file_stem()
            .map_or("?".into(), |s| s.to_string_lossy().to_string());
        if defaults && name == "slab" {
            let mut irr = scene.clone();
            for s in &mut irr.sensors {
                if let ir::Sensor::Radiometer { measure, .. } = s {
                    measure.retain(|q| *q != ir::Quantity::Lu);
                }
            }
            rows.extend(skip_savings("slab (no Lu)", &irr, photons)?);
        }
        rows.extend(skip_savings(&name, &scene, photons)?);
    }
    Ok(rows)
}
