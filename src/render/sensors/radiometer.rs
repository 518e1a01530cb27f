//! Radiometer estimates from the pass-1 tallies: means and standard errors of
//! the plane-crossing estimators, in W m⁻² nm⁻¹ (irradiance) and
//! W m⁻² sr⁻¹ nm⁻¹ (radiance).
//!
//! With N photons shot, each carrying (per unit area) F/N of the total
//! horizontal flux F, the plane irradiance in band b is E = (F/Δλ_b)·mean(x)
//! where x is a photon's number of crossings (1/|μ| per crossing for scalar
//! irradiance, 20 below |μ| = 0.1: see `tally::scalar_irradiance_weight`).
//! The standard error is (F/Δλ_b)·s(x)/√N from the sample standard
//! deviation s of the per-photon totals.

use crate::render::integrators::photon_pass::PassOne;
use crate::render::lights::Lights;
use crate::render::medium::Column;
use crate::render::tally::TALLIED;
use crate::scene::ir;
use serde::Serialize;
use std::collections::BTreeMap;

/// One radiometer's results, in the JSON schema of DESIGN.md §4.
#[derive(Clone, Debug, Serialize)]
pub struct RadiometerResult {
    pub sensor: String,
    pub bands_nm: Vec<f64>,
    pub depths_m: Vec<f64>,
    /// quantity → `[depth][band]`
    pub quantities: BTreeMap<String, Vec<Vec<f64>>>,
    pub stderr: BTreeMap<String, Vec<Vec<f64>>>,
    /// Derived products (R, mu_d, mu_u, rrs, Kd, Ku, KLu and their `_layer` forms; see
    /// `sensors::products`), product → `[depth][band]`; null where undefined.
    pub products: BTreeMap<String, Vec<Vec<Option<f64>>>>,
    pub products_stderr: BTreeMap<String, Vec<Vec<Option<f64>>>>,
    /// Just above the surface, quantity → `[band]`: Ed, Eu, and toward the
    /// radiometer's view Lw (water-leaving), Lsr (surface-reflected), Lt =
    /// Lw + Lsr and Lu (= Lt, the name older outputs used).
    pub above_surface: BTreeMap<String, Vec<f64>>,
    pub above_surface_stderr: BTreeMap<String, Vec<f64>>,
    /// (zenith, azimuth) in degrees of the sensor the above-surface
    /// radiances are viewed from, azimuth clockwise from north.
    pub view_deg: [f64; 2],
    pub units: BTreeMap<String, String>,
    /// How each quantity was estimated.
    pub methods: BTreeMap<String, String>,
    /// Every value per band of the sensor's spectral `response`, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensor_bands: Option<crate::render::sensors::response::SensorBands>,
}

impl RadiometerResult {
    /// Adds a depth profile `name` ([depth][band] values and standard
    /// errors) with its unit and how it was estimated.
    fn add_profile(&mut self, name: &str, (v, e): Profile, unit: &str, method: String) {
        self.quantities.insert(name.into(), v);
        self.stderr.insert(name.into(), e);
        self.units.insert(name.into(), unit.into());
        self.methods.insert(name.into(), method);
    }
}

/// A depth profile: values and standard errors, [depth][band].
type Profile = (Vec<Vec<f64>>, Vec<Vec<f64>>);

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
/// to the tallied plane index. `seed` is the render's (`--seed`): on a rough
/// surface the facets of Lsr are drawn from it.
pub fn assemble(
    scene: &ir::Scene,
    sensor: &ir::Sensor,
    plane_of: &[usize],
    p1: &PassOne,
    lights: &Lights,
    column: &Column,
    seed: u64,
) -> Option<RadiometerResult> {
    let ir::Sensor::Radiometer {
        name,
        depths_m,
        measure,
        at_m,
        view_deg,
        footprint_m,
        ..
    } = sensor
    else {
        return None;
    };
    let nb = scene.bands.len();
    let n = p1.budget.shot as f64;
    let scale: Vec<f64> = (0..nb).map(|b| lights.per_nm(b, p1.area_side)).collect();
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
    above.insert("Ed".to_string(), lights.ed_above_at(*at_m));
    above_err.insert("Ed".to_string(), vec![0.0; nb]);
    let view = view_deg.unwrap_or([0.0, 0.0]);
    let row = crate::render::light_field::radiometer_view_row(scene, sensor)
        .map_or(usize::MAX, |i| i + 1);
    for (k, name) in [(0usize, "Eu"), (row, "Lw")] {
        let (v, e): (Vec<f64>, Vec<f64>) = (0..nb)
            .map(|b| match (p1.above_sum.get(k), p1.above_sq.get(k)) {
                (Some(s), Some(q)) => {
                    let (m, s) = mean_err(s[b], q[b], n);
                    (scale[b] * m, scale[b] * s)
                }
                _ => (0.0, 0.0),
            })
            .unzip();
        above.insert(name.to_string(), v);
        above_err.insert(name.to_string(), e);
    }
    let v = crate::render::water_leaving::view_vector(view[0], view[1]);
    let side = footprint_m.unwrap_or(crate::scene::plan::DEFAULT_FOOTPRINT_M);
    let (lsr, lsr_err) = crate::render::sensors::sky_reflection::surface_reflected(
        lights, column, v, *at_m, side, seed,
    );
    let lt: Vec<f64> = above["Lw"].iter().zip(&lsr).map(|(a, b)| a + b).collect();
    let lt_err: Vec<f64> = above_err["Lw"]
        .iter()
        .zip(&lsr_err)
        .map(|(a, b)| a.hypot(*b))
        .collect();
    above.insert("Lsr".into(), lsr);
    above_err.insert("Lsr".into(), lsr_err);
    above.insert("Lt".into(), lt.clone());
    above_err.insert("Lt".into(), lt_err.clone());
    above.insert("Lu".into(), lt);
    above_err.insert("Lu".into(), lt_err);

    let mut units = BTreeMap::new();
    for q in ["Ed", "Eu", "Eod", "Eou"] {
        units.insert(q.to_string(), "W m^-2 nm^-1".to_string());
    }
    for q in ["Lu", "Lw", "Lsr", "Lt"] {
        units.insert(q.to_string(), "W m^-2 sr^-1 nm^-1".to_string());
    }
    units.insert(
        "view_deg".to_string(),
        "(zenith, azimuth) of the sensor seen from the water, azimuth clockwise from north"
            .to_string(),
    );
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
        "plane-crossing estimator weighted by 1/|cos θ| (by 20 for |cos θ| < 0.1, the grazing-angle rule: bounded variance, bias L′μc²/6, ~1e-3)".to_string(),
    );
    methods.insert(
        "Lu".to_string(),
        "collision estimator: every scattering event (and bottom arrival) below the depth adds its source strength toward the zenith, β̃(ψ)·Φ (or ρΦ/π), attenuated to the depth — the horizontally averaged nadir radiance of plane-parallel water; β̃ is capped inside 20° of forward with the extinction reduced to match (delta-M), as in the march".to_string(),
    );
    methods.insert(
        "above_surface.Lw".to_string(),
        "next-event estimation: every scattering event and bottom arrival adds its strength toward the in-water direction that refracts into the view (β̃ or ρ cos/π), attenuated to the surface, × Fresnel transmittance / n² (rough surfaces: a sampled facet per event); β̃ capped inside 20° of forward with the extinction reduced to match (delta-M)".to_string(),
    );
    methods.insert(
        "above_surface.Lsr".to_string(),
        "sky and sun reflected by the surface toward the view: exact Fresnel mirror when flat; on a rough surface the sky averaged over sampled facets and the sun's glint by next-event estimation through the Cox–Munk facet density".to_string(),
    );
    methods.insert(
        "above_surface.Lt".to_string(),
        "Lw + Lsr (above_surface.Lu is the same value)".to_string(),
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
        products: BTreeMap::new(),
        products_stderr: BTreeMap::new(),
        above_surface: above,
        above_surface_stderr: above_err,
        view_deg: view,
        units,
        methods,
        sensor_bands: None,
    })
}

impl RadiometerResult {
    /// The results as CSV, one row per depth and band, for spreadsheets
    /// and pandas: a `where` column (`in_water`, or `above_surface` for the
    /// row per band just above the surface, whose `depth_m` is empty), each
    /// column's unit in its header (`Ed [W m^-2 nm^-1]`), and numbers in
    /// plain decimal or, far from 1, scientific notation (round-trip
    /// exact). An undefined product (0/0) or a quantity not measured there
    /// is an empty cell.
    pub fn to_csv(&self) -> String {
        let mut cols: Vec<&String> = self.quantities.keys().chain(self.products.keys()).collect();
        for k in self.above_surface.keys() {
            if !cols.contains(&k) {
                cols.push(k);
            }
        }
        let unit = |q: &str| self.units.get(q).map_or("1", String::as_str);
        let mut s = String::from("where,depth_m [m],band_nm [nm]");
        for q in &cols {
            let u = unit(q);
            s.push_str(&format!(",{q} [{u}],{q}_stderr [{u}]"));
        }
        s.push('\n');
        let cell = |v: Option<f64>| v.map_or(String::new(), csv_number);
        let at = |m: &BTreeMap<String, Vec<Vec<f64>>>, q: &str, d: usize, b: usize| {
            m.get(q).map(|v| v[d][b])
        };
        let product = |m: &BTreeMap<String, Vec<Vec<Option<f64>>>>, q: &str, d: usize, b: usize| {
            m.get(q).and_then(|v| v[d][b])
        };
        for (d, depth) in self.depths_m.iter().enumerate() {
            for (b, band) in self.bands_nm.iter().enumerate() {
                s.push_str(&format!(
                    "in_water,{},{}",
                    csv_number(*depth),
                    csv_number(*band)
                ));
                for q in &cols {
                    let (v, e) = if self.quantities.contains_key(*q) {
                        (at(&self.quantities, q, d, b), at(&self.stderr, q, d, b))
                    } else {
                        (
                            product(&self.products, q, d, b),
                            product(&self.products_stderr, q, d, b),
                        )
                    };
                    s.push_str(&format!(",{},{}", cell(v), cell(e)));
                }
                s.push('\n');
            }
        }
        if !self.above_surface.is_empty() {
            for (b, band) in self.bands_nm.iter().enumerate() {
                s.push_str(&format!("above_surface,,{}", csv_number(*band)));
                for q in &cols {
                    let v = self.above_surface.get(*q).map(|v| v[b]);
                    let e = self.above_surface_stderr.get(*q).map(|v| v[b]);
                    s.push_str(&format!(",{},{}", cell(v), cell(e)));
                }
                s.push('\n');
            }
        }
        s
    }
}

/// A number as CSV readers and people expect it: plain decimal between
/// 10⁻⁴ and 10⁶ (`0.0123`, `550`), scientific outside (`1.5e-7`), never
/// Rust's `1.23e0`; the shortest text that reads back as the same `f64`.
pub fn csv_number(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 {
        // Also −0, which a sum of nothing can leave behind.
        "0".to_string()
    } else if (1e-4..1e6).contains(&a) || !x.is_finite() {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Marches averaged per radiometer depth for Lu.
pub const LU_MARCHES: usize = 256;
/// Marches for a whole radiometer profile: past 64 depths each gets fewer
/// than [`LU_MARCHES`] (a 1000-depth profile took minutes at 256 each).
pub const LU_MARCH_BUDGET: usize = 64 * LU_MARCHES;
/// The fewest marches a depth gets, however long the profile.
pub const LU_MARCHES_MIN: usize = 16;

/// The mean of `xs` and its standard error (from their spread).
fn mean_and_stderr(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) / n;
    (mean, var.sqrt())
}

/// Replaces the cone estimate of Lu by the ray-marched radiance (pass 2):
/// at each depth, the radiance arriving from below along the nadir, and just
/// above the surface the water-leaving part plus the reflected zenith sky.
/// `reps` marches are averaged per depth ([`LU_MARCHES`] in a normal render);
/// `cancel` is checked before each depth (a cancelled result is incomplete).
pub fn march_lu(
    r: &mut RadiometerResult,
    m: &crate::render::integrators::march::Marcher,
    at: [f64; 2],
    scene: &ir::Scene,
    seed: u64,
    reps: usize,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) {
    use glam::DVec3;
    // A long profile shares a budget of marches: its depths are close, so
    // fewer marches each still give a smooth, honestly-errored profile.
    let reps = reps
        .min((LU_MARCH_BUDGET / r.depths_m.len().max(1)).max(LU_MARCHES_MIN))
        .max(2);
    let nb = scene.bands.len();
    let varies = crate::render::inhomogeneous(scene);
    let footprint = scene.sensors.iter().find_map(|s| match s {
        ir::Sensor::Radiometer {
            name, footprint_m, ..
        } if *name == r.sensor => *footprint_m,
        _ => None,
    });
    let half = if varies {
        0.5 * footprint
            .unwrap_or(crate::scene::plan::DEFAULT_FOOTPRINT_M)
            .min(m.area_side)
    } else {
        m.area_side / 2.0
    };
    let over = if varies {
        format!(
            "its {} m footprint (the scene varies across the water)",
            2.0 * half
        )
    } else {
        "the propagation area (the scene is horizontally homogeneous)".to_string()
    };
    // Depths march in parallel, each from its own random streams, so the
    // result does not depend on the thread count.
    use rayon::prelude::*;
    let stopped = || cancel.is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed));
    let per_depth: Vec<Option<(Vec<f64>, Vec<f64>)>> = r
        .depths_m
        .par_iter()
        .enumerate()
        .map(|(i, d)| {
            if stopped() {
                return None;
            }
            // Where the scene is horizontally homogeneous the radiance at the
            // radiometer equals that anywhere at its depth: march at many
            // positions spread over the propagation area. Each draws on
            // different photons, so the spread of the results is an honest
            // standard error (one position alone would reuse the same few
            // photons every time). Where it varies across the water, over
            // the footprint the radiometer's other values average: not over
            // a harbour of depths.
            let mut acc = vec![Vec::with_capacity(reps); nb];
            for k in 0..reps {
                let mut rng = crate::render::rng::Rng::new(
                    seed ^ 0x1u64.rotate_left(40),
                    (i * reps + k) as u64,
                );
                let x = at[0] + (rng.next_f64() - 0.5) * 2.0 * half;
                let y = at[1] + (rng.next_f64() - 0.5) * 2.0 * half;
                let res = m.march(DVec3::new(x, y, -d.max(1e-9)), -DVec3::Z, &mut rng);
                for b in 0..nb {
                    acc[b].push(res.radiance[b]);
                }
            }
            Some(acc.iter().map(|a| mean_and_stderr(a)).unzip())
        })
        .collect();
    if stopped() || per_depth.iter().any(Option::is_none) {
        // The caller sees the flag and discards the result.
        return;
    }
    let (vals, errs): (Vec<Vec<f64>>, Vec<Vec<f64>>) = per_depth.into_iter().flatten().unzip();
    // The plane-crossing cone estimate stays as `Lu`: it is exact Monte
    // Carlo (cone-averaged) and, in forward-peaked water, far less noisy than
    // the photon-map march, whose nadir in-scatter is dominated by rare
    // near-forward upwelling photons. The march is reported beside it.
    r.add_profile(
        "Lu_march",
        (vals, errs),
        "W m^-2 sr^-1 nm^-1",
        format!("ray march along the nadir with in-scattered radiance from the photon map (k-nearest, boundary-corrected volume, two-step spectral collection), averaged over {reps} positions across {over}; stderr from their spread"),
    );
}

/// Adds `Lw_path`: the water-leaving radiance toward the radiometer's view
/// from the reference path tracer, `samples` paths per band.
pub fn path_water_leaving(
    r: &mut RadiometerResult,
    tracer: &crate::render::integrators::path::PathTracer,
    at: [f64; 2],
    samples: u64,
    seed: u64,
) {
    let (lw, lw_err) = path_lw(tracer, r.view_deg, at, samples, seed);
    r.above_surface.insert("Lw_path".into(), lw);
    r.above_surface_stderr.insert("Lw_path".into(), lw_err);
    r.units
        .insert("Lw_path".into(), "W m^-2 sr^-1 nm^-1".into());
    r.methods.insert(
        "above_surface.Lw_path".into(),
        format!("reference backward path tracer from the sensor's view: a facet sampled where the view meets the surface, the transmitted ray traced into the water ({samples} paths per band), × Fresnel transmittance / n²"),
    );
}

/// Adds `Lu_path` and `Eu_path`: the nadir radiance and upwelling irradiance from the reference path tracer at each
/// depth, the mean of `samples` independent paths per band with its
/// standard error. (Just above the surface the water-leaving radiance is not
/// separated: the value is the in-water radiance at the shallowest depth.)
pub fn path_lu(
    r: &mut RadiometerResult,
    tracer: &crate::render::integrators::path::PathTracer,
    at: [f64; 2],
    samples: u64,
    seed: u64,
) {
    use glam::DVec3;
    let mut vals = Vec::new();
    let mut errs = Vec::new();
    for (i, d) in r.depths_m.iter().enumerate() {
        let pos = DVec3::new(at[0], at[1], -d.max(1e-9));
        let (v, e) = crate::render::integrators::path::radiance_with_error(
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
        let (v, e) = crate::render::integrators::path::upwelling_irradiance(
            tracer,
            pos,
            samples,
            seed ^ 0xE0,
        );
        eu.push(v);
        eu_err.push(e);
    }
    r.add_profile(
        "Eu_path",
        (eu, eu_err),
        "W m^-2 nm^-1",
        format!("reference backward path tracer: π × mean radiance over {samples} cosine-distributed downward views per band and depth (an independent check on the plane-crossing Eu)"),
    );
    r.add_profile(
        "Lu_path",
        (vals, errs),
        "W m^-2 sr^-1 nm^-1",
        format!("reference backward path tracer along the nadir: {samples} independent paths per band and depth (sun by next-event estimation through the surface), stderr from their spread"),
    );
}

/// The water-leaving radiance toward `view_deg` from the reference tracer:
/// per path a ray from the sensor meets the surface at `at` (a facet
/// sampled on a rough surface), and the in-water radiance along the
/// transmitted ray, times the facet weight, the Fresnel transmittance and
/// 1/n², is one sample. Independent of the pass-1 next-event estimate.
pub fn path_lw(
    tracer: &crate::render::integrators::path::PathTracer,
    view_deg: [f64; 2],
    at: [f64; 2],
    samples: u64,
    seed: u64,
) -> (Vec<f64>, Vec<f64>) {
    use glam::DVec3;
    use rayon::prelude::*;
    let col = tracer.column;
    let nb = col.n.len();
    let down = -crate::render::water_leaving::view_vector(view_deg[0], view_deg[1]);
    const CH: u64 = 256;
    let parts: Vec<(Vec<f64>, Vec<f64>)> = (0..samples.div_ceil(CH))
        .into_par_iter()
        .map(|c| {
            let (mut s, mut s2) = (vec![0.0; nb], vec![0.0; nb]);
            for k in c * CH..((c + 1) * CH).min(samples) {
                let mut rng = crate::render::rng::Rng::new(seed ^ 0x1A7E_0000_0000, k);
                for b in 0..nb {
                    let n = col.n[b];
                    let x = col.surface.cross(at[0], at[1], down, n, rng.next_2d());
                    let v = match x.transmitted {
                        Some(t) if x.weight > 0.0 => {
                            let under = DVec3::new(at[0], at[1], -1e-9);
                            x.weight * (1.0 - x.reflectance) / (n * n)
                                * tracer.path(under, t, b, &mut rng)
                        }
                        _ => 0.0,
                    };
                    s[b] += v;
                    s2[b] += v * v;
                }
            }
            (s, s2)
        })
        .collect();
    let (mut s, mut s2) = (vec![0.0; nb], vec![0.0; nb]);
    for (a, a2) in parts {
        for b in 0..nb {
            s[b] += a[b];
            s2[b] += a2[b];
        }
    }
    (0..nb)
        .map(|b| mean_err(s[b], s2[b], samples as f64))
        .unzip()
}
