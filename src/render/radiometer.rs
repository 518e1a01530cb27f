//! Radiometer estimates from the pass-1 tallies: means and standard errors of
//! the plane-crossing estimators, in W m⁻² nm⁻¹ (irradiance) and
//! W m⁻² sr⁻¹ nm⁻¹ (radiance).
//!
//! With N photons shot, each carrying (per unit area) F/N of the total
//! horizontal flux F, the plane irradiance in band b is E = (F/Δλ_b)·mean(x)
//! where x is a photon's number of crossings (1/|μ| per crossing for scalar
//! irradiance). The standard error is (F/Δλ_b)·s(x)/√N from the sample
//! standard deviation s of the per-photon totals.

use crate::render::sources::Sources;
use crate::render::transport::{LU_CONE_DEG, PassOne, TALLIED};
use crate::scene::ir;
use serde::Serialize;
use std::collections::BTreeMap;

/// One radiometer's results, in the JSON schema of DESIGN.md §4.
#[derive(Clone, Debug, Serialize)]
pub struct RadiometerResult {
    pub sensor: String,
    pub bands_nm: Vec<f64>,
    pub depths_m: Vec<f64>,
    /// quantity → [depth][band]
    pub quantities: BTreeMap<String, Vec<Vec<f64>>>,
    pub stderr: BTreeMap<String, Vec<Vec<f64>>>,
    /// Ed, Eu, Lu just above the surface: quantity → [band]
    pub above_surface: BTreeMap<String, Vec<f64>>,
    pub above_surface_stderr: BTreeMap<String, Vec<f64>>,
    pub units: BTreeMap<String, String>,
    /// How each quantity was estimated.
    pub methods: BTreeMap<String, String>,
}

/// Mean and standard error of per-sample values from their sum and sum of
/// squares over `n` samples.
pub(crate) fn mean_err(sum: f64, sq: f64, n: f64) -> (f64, f64) {
    if n < 2.0 {
        return (sum / n.max(1.0), 0.0);
    }
    let m = sum / n;
    let var = ((sq / n - m * m) * n / (n - 1.0)).max(0.0);
    (m, (var / n).sqrt())
}

/// Builds a radiometer's results. `plane_of[d]` maps the sensor's d-th depth
/// to the tallied plane index.
pub fn assemble(
    scene: &ir::Scene,
    sensor: &ir::Sensor,
    plane_of: &[usize],
    p1: &PassOne,
    sources: &Sources,
) -> Option<RadiometerResult> {
    let ir::Sensor::Radiometer {
        name,
        depths_m,
        measure,
        ..
    } = sensor
    else {
        return None;
    };
    let nb = scene.bands.len();
    let n = p1.budget.shot as f64;
    let cone = std::f64::consts::TAU * (1.0 - LU_CONE_DEG.to_radians().cos());
    let scale: Vec<f64> = scene
        .bands
        .width_nm
        .iter()
        .map(|w| sources.total_flux / w)
        .collect();
    let mut quantities = BTreeMap::new();
    let mut stderr = BTreeMap::new();
    for q in measure {
        let qi = TALLIED.iter().position(|t| t == q).unwrap_or(0);
        let mut vals = Vec::new();
        let mut errs = Vec::new();
        for &p in plane_of {
            let mut v = Vec::with_capacity(nb);
            let mut e = Vec::with_capacity(nb);
            for b in 0..nb {
                let (m, s) = mean_err(p1.tally.sum[qi][p][b], p1.tally.sum_sq[qi][p][b], n);
                v.push(scale[b] * m);
                e.push(scale[b] * s);
            }
            vals.push(v);
            errs.push(e);
        }
        quantities.insert(q.name().to_string(), vals);
        stderr.insert(q.name().to_string(), errs);
    }
    let mut above = BTreeMap::new();
    let mut above_err = BTreeMap::new();
    above.insert("Ed".to_string(), sources.ed_above.clone());
    above_err.insert("Ed".to_string(), vec![0.0; nb]);
    for (k, name, solid) in [(0usize, "Eu", 1.0), (1, "Lu", cone)] {
        let mut v = Vec::new();
        let mut e = Vec::new();
        for b in 0..nb {
            let (m, s) = mean_err(p1.above_sum[k][b], p1.above_sq[k][b], n);
            v.push(scale[b] * m / solid);
            e.push(scale[b] * s / solid);
        }
        above.insert(name.to_string(), v);
        above_err.insert(name.to_string(), e);
    }
    let mut units = BTreeMap::new();
    for q in ["Ed", "Eu", "Eod", "Eou"] {
        units.insert(q.to_string(), "W m^-2 nm^-1".to_string());
    }
    units.insert("Lu".to_string(), "W m^-2 sr^-1 nm^-1".to_string());
    units.insert(
        "depths_m".to_string(),
        "m, positive downward, 0 = just below the mean surface".to_string(),
    );
    let mut methods = BTreeMap::new();
    methods.insert(
        "Ed,Eu".to_string(),
        "exact Monte Carlo plane-crossing estimator".to_string(),
    );
    methods.insert(
        "Eod,Eou".to_string(),
        "plane-crossing estimator weighted by 1/|cos θ|".to_string(),
    );
    methods.insert(
        "Lu".to_string(),
        "collision estimator: every scattering event (and bottom arrival) below the depth adds its source strength toward the zenith, β̃(ψ)·Φ (or ρΦ/π), attenuated to the depth — the horizontally averaged nadir radiance of plane-parallel water; β̃ is capped inside 20° of forward with the extinction reduced to match (delta-M), as in the march".to_string(),
    );
    methods.insert(
        "above_surface.Lu".to_string(),
        format!("photons leaving the surface within {LU_CONE_DEG}° of the zenith, per unit solid angle (cone-averaged)"),
    );
    methods.insert(
        "above_surface.Ed".to_string(),
        "exact: the sources' horizontal irradiance".to_string(),
    );
    Some(RadiometerResult {
        sensor: name.clone(),
        bands_nm: scene.bands.center_nm.clone(),
        depths_m: depths_m.clone(),
        quantities,
        stderr,
        above_surface: above,
        above_surface_stderr: above_err,
        units,
        methods,
    })
}

impl RadiometerResult {
    /// CSV: one row per (depth, band), a value and a stderr column per quantity.
    pub fn to_csv(&self) -> String {
        let qs: Vec<&String> = self.quantities.keys().collect();
        let mut s = String::from("depth_m,band_nm");
        for q in &qs {
            s.push_str(&format!(",{q},{q}_stderr"));
        }
        s.push('\n');
        for (d, depth) in self.depths_m.iter().enumerate() {
            for (b, band) in self.bands_nm.iter().enumerate() {
                s.push_str(&format!("{depth},{band}"));
                for q in &qs {
                    s.push_str(&format!(
                        ",{:e},{:e}",
                        self.quantities[*q][d][b], self.stderr[*q][d][b]
                    ));
                }
                s.push('\n');
            }
        }
        s
    }
}

/// Marches averaged per radiometer depth for Lu.
pub const LU_MARCHES: usize = 256;

/// Replaces the cone estimate of Lu by the ray-marched radiance (pass 2):
/// at each depth, the radiance arriving from below along the nadir, and just
/// above the surface the water-leaving part plus the reflected zenith sky.
/// `reps` marches are averaged per depth ([`LU_MARCHES`] in a normal render);
/// `cancel` is checked before each depth (a cancelled result is incomplete).
pub fn march_lu(
    r: &mut RadiometerResult,
    m: &crate::render::march::Marcher,
    at: [f64; 2],
    scene: &ir::Scene,
    seed: u64,
    reps: usize,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) {
    use glam::DVec3;
    let reps = reps.max(2);
    let nb = scene.bands.len();
    let mut vals = Vec::new();
    let mut errs = Vec::new();
    for (i, d) in r.depths_m.iter().enumerate() {
        if cancel.is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed)) {
            // The caller sees the flag and discards the result.
            return;
        }
        // The scene is horizontally homogeneous, so the radiance at the
        // radiometer equals that anywhere at its depth: march at many
        // positions spread over the propagation area. Each draws on different
        // photons, so the spread of the results is an honest standard error
        // (one position alone would reuse the same few photons every time).
        let mut acc = vec![Vec::new(); nb];
        for k in 0..reps {
            let mut rng =
                crate::render::rng::Rng::new(seed ^ 0x1u64.rotate_left(40), (i * reps + k) as u64);
            let half = m.area_side / 2.0;
            let x = at[0] + (rng.next_f64() - 0.5) * 2.0 * half;
            let y = at[1] + (rng.next_f64() - 0.5) * 2.0 * half;
            let res = m.march(DVec3::new(x, y, -d.max(1e-9)), -DVec3::Z, &mut rng);
            for b in 0..nb {
                acc[b].push(res.radiance[b]);
            }
        }
        let mut v = Vec::with_capacity(nb);
        let mut e = Vec::with_capacity(nb);
        for b in 0..nb {
            let n = acc[b].len() as f64;
            let mean = acc[b].iter().sum::<f64>() / n;
            let var = acc[b].iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) / n;
            v.push(mean);
            e.push(var.sqrt());
        }
        vals.push(v);
        errs.push(e);
    }
    // The plane-crossing cone estimate stays as `Lu`: it is exact Monte
    // Carlo (cone-averaged) and, in forward-peaked water, far less noisy than
    // the photon-map march, whose nadir in-scatter is dominated by rare
    // near-forward upwelling photons. The march is reported beside it.
    r.quantities.insert("Lu_march".into(), vals);
    r.stderr.insert("Lu_march".into(), errs);
    r.units
        .insert("Lu_march".into(), "W m^-2 sr^-1 nm^-1".into());
    r.methods.insert(
        "Lu_march".into(),
        format!("ray march along the nadir with in-scattered radiance from the photon map (k-nearest, boundary-corrected volume, two-step spectral collection), averaged over {reps} positions across the propagation area (the scene is horizontally homogeneous); stderr from their spread"),
    );
}

/// Adds `Lu_path` and `Eu_path`: the nadir radiance and upwelling irradiance from the reference path tracer at each
/// depth, the mean of `samples` independent paths per band with its
/// standard error. (Just above the surface the water-leaving radiance is not
/// separated: the value is the in-water radiance at the shallowest depth.)
pub fn path_lu(
    r: &mut RadiometerResult,
    tracer: &crate::render::reference::PathTracer,
    at: [f64; 2],
    samples: u64,
    seed: u64,
) {
    use glam::DVec3;
    let mut vals = Vec::new();
    let mut errs = Vec::new();
    for (i, d) in r.depths_m.iter().enumerate() {
        let pos = DVec3::new(at[0], at[1], -d.max(1e-9));
        let (v, e) = crate::render::reference::radiance_with_error(
            tracer,
            pos,
            -DVec3::Z,
            samples,
            seed ^ 0x5EF0_0000,
            i as u64,
        );
        vals.push(v);
        errs.push(e);
    }
    let mut eu = Vec::new();
    let mut eu_err = Vec::new();
    for d in &r.depths_m {
        let pos = DVec3::new(at[0], at[1], -d.max(1e-9));
        let (v, e) =
            crate::render::reference::upwelling_irradiance(tracer, pos, samples, seed ^ 0xE0);
        eu.push(v);
        eu_err.push(e);
    }
    r.quantities.insert("Eu_path".into(), eu);
    r.stderr.insert("Eu_path".into(), eu_err);
    r.units.insert("Eu_path".into(), "W m^-2 nm^-1".into());
    r.methods.insert(
        "Eu_path".into(),
        format!("reference backward path tracer: π × mean radiance over {samples} cosine-distributed downward views per band and depth (an independent check on the plane-crossing Eu)"),
    );
    r.quantities.insert("Lu_path".into(), vals);
    r.stderr.insert("Lu_path".into(), errs);
    r.units
        .insert("Lu_path".into(), "W m^-2 sr^-1 nm^-1".into());
    r.methods.insert(
        "Lu_path".into(),
        format!("reference backward path tracer along the nadir: {samples} independent paths per band and depth (sun by next-event estimation through a flat surface), stderr from their spread"),
    );
}
