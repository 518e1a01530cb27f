//! `shoal bench accuracy`: what accuracy costs in time.
//!
//! Renders a scene at each setting of each knob (one knob varied at a time
//! from the defaults), several times with different seeds, and measures the
//! wall time and the error against a reference: relative error per
//! observable (each radiometer value and each camera pixel, per band), its
//! RMS over observables, and that error split into bias (the mean over the
//! repeats against the reference) and noise (the spread over the repeats).
//!
//! The reference is the brute-force path tracer at a high sample count (its
//! own standard error is reported as the floor below which differences mean
//! nothing: from its paths' spread for radiometers, and for images from two
//! renders with different seeds), or a stored render directory.

use crate::render::integrators::march::MarchSettings;
use crate::render::sensors::radiometer::RadiometerResult;
use crate::render::{RenderOptions, RenderOutput, render};
use crate::scene::ir;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A knob and the values it takes.
#[derive(Clone, Debug)]
pub struct Sweep {
    pub knob: Knob,
    pub values: Vec<f64>,
}

/// The settings that trade time for error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Knob {
    /// Photons shot in pass 1 and stored in the map (both set to the value).
    Photons,
    /// Photons in the core k-nearest search.
    Search,
    /// Largest optical depth of a march segment.
    Step,
    /// Phase-function smoothing half-angle, degrees.
    Blur,
    /// Boundary-map correction of the search volume (0 off, 1 on).
    Boundary,
    /// Expanded / core radius of the two-step spectral collection (1 = core only).
    Expansion,
    /// Forward-peak truncation angle, degrees (0 = off): the radiometers'
    /// delta-M angle and the cameras' angle.
    Truncation,
    /// Cameras follow the truncated forward peak (1) or use delta-M at the
    /// radiometers' angle (0, the estimator before deflection).
    Deflection,
    /// Half-width in bands of the spectral-shape kernel.
    Kernel,
    /// The one-step alternative to the two-step spectral collection: a core
    /// of K photons *per band* (K × bands in all), the band estimates from
    /// that same ball (no expanded search, no kernel), as a per-band search
    /// keeping each band's variance would need.
    PerBand,
    /// The sun's single scattering by next-event estimation in the march
    /// (1 on, 0 off: every order from the photon map).
    Sun,
    /// Photons per disc of the cameras' beam radiance estimate (0 = the
    /// point estimate at every march segment).
    Beam,
    /// Photons (over all bands) the cameras' in-scatter cache kernel holds
    /// (0 = no cache: the beam estimate, as `beam` sets it).
    Cache,
    /// Photons the floor cache's horizontal ratio holds (0 = the k nearest
    /// on the floor too).
    FloorCache,
    /// The reference path tracer itself: paths per radiometer depth (and
    /// paths per pixel = value / 1024, at least 1).
    Paths,
    /// A target-driven run at this relative error (pass 1 sized by its
    /// pilot), with depth splitting and the expected upwelling crossings.
    Target,
    /// The same without them: analog photons, counted crossings (the
    /// estimators before the deep-value work, for the old-against-new curve).
    TargetAnalog,
    /// The expected upwelling crossings (1) or counted crossings (0).
    Upwelling,
    /// The water-leaving radiance follows the capped-off forward peak (1,
    /// exact) or drops it by delta-M (0, the estimator before).
    LwPeak,
    /// The water-leaving estimate's truncation cone, degrees.
    LwCone,
    /// Photons as `photons`, with the water-leaving estimate by delta-M
    /// (the estimator before the peak walk, for the old-against-new curve).
    PhotonsDeltaM,
}

impl Knob {
    /// Parses a knob name as written after `--sweep`.
    pub fn parse(s: &str) -> Result<Knob, String> {
        Ok(match s {
            "photons" => Knob::Photons,
            "search" | "k" => Knob::Search,
            "step" => Knob::Step,
            "blur" => Knob::Blur,
            "boundary" => Knob::Boundary,
            "expansion" | "spectral" => Knob::Expansion,
            "truncation" => Knob::Truncation,
            "deflection" => Knob::Deflection,
            "kernel" => Knob::Kernel,
            "perband" => Knob::PerBand,
            "sun" => Knob::Sun,
            "beam" => Knob::Beam,
            "cache" => Knob::Cache,
            "floor_cache" => Knob::FloorCache,
            "paths" => Knob::Paths,
            "target" => Knob::Target,
            "target_analog" => Knob::TargetAnalog,
            "upwelling" => Knob::Upwelling,
            "lwpeak" => Knob::LwPeak,
            "lwcone" => Knob::LwCone,
            "photons_deltam" => Knob::PhotonsDeltaM,
            _ => {
                return Err(format!(
                    "unknown knob `{s}`: expected photons, search, step, blur, boundary, expansion, truncation, deflection, kernel, perband, sun, beam, cache, floor_cache, paths, target, target_analog, upwelling, lwpeak, lwcone or photons_deltam"
                ));
            }
        })
    }

    /// The largest value a setting may take: counts as `--photons` and
    /// `--map-photons` allow, other knobs generously above any useful one.
    pub fn limit(self) -> f64 {
        match self {
            Knob::Photons | Knob::PhotonsDeltaM => 1e10,
            Knob::Paths => 1e9,
            _ => 1e6,
        }
    }

    /// The knob's name in the CSV, tables and plots.
    pub fn name(self) -> &'static str {
        match self {
            Knob::Photons => "photons",
            Knob::Search => "search",
            Knob::Step => "step",
            Knob::Blur => "blur",
            Knob::Boundary => "boundary",
            Knob::Expansion => "expansion",
            Knob::Truncation => "truncation",
            Knob::Deflection => "deflection",
            Knob::Kernel => "kernel",
            Knob::PerBand => "perband",
            Knob::Sun => "sun",
            Knob::Beam => "beam",
            Knob::Cache => "cache",
            Knob::FloorCache => "floor_cache",
            Knob::Paths => "paths",
            Knob::Target => "target",
            Knob::TargetAnalog => "target_analog",
            Knob::Upwelling => "upwelling",
            Knob::LwPeak => "lwpeak",
            Knob::LwCone => "lwcone",
            Knob::PhotonsDeltaM => "photons_deltam",
        }
    }
}

/// Parses `KNOB=V1,V2,…` (values may use e notation: `photons=1e4,1e5`).
pub fn parse_sweep(s: &str) -> Result<Sweep, String> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| format!("--sweep expects KNOB=V1,V2,…, got `{s}`"))?;
    let knob = Knob::parse(k.trim())?;
    let values = v
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v >= 0.0)
                .ok_or_else(|| format!("`{x}` is not a non-negative number (in --sweep {s})"))
        })
        .collect::<Result<Vec<_>, _>>()?;
    if values.is_empty() {
        return Err(format!("--sweep {s}: no values"));
    }
    let limit = knob.limit();
    if let Some(v) = values.iter().find(|v| **v > limit) {
        return Err(format!(
            "--sweep {s}: {v} is more than the {limit:e} a `{}` setting may be (counts from input are bounded before anything is allocated)",
            knob.name()
        ));
    }
    Ok(Sweep { knob, values })
}

/// Where the reference comes from.
#[derive(Clone, Debug)]
pub enum Reference {
    /// The path tracer with this many paths per radiometer depth and per
    /// pixel, and pass 1 (irradiances) with this many photons.
    Path { paths: u64, spp: u32, photons: u64 },
    /// A render directory written earlier (radiometer JSON and ENVI images).
    Stored(PathBuf),
}

/// Everything the bench needs.
pub struct AccuracyOptions {
    pub sweeps: Vec<Sweep>,
    pub reference: Reference,
    /// Runs per setting (different seeds) for the bias/noise split.
    pub repeats: u32,
    pub seed: u64,
    /// The base options each knob is varied from.
    pub base: RenderOptions,
}

/// Reference values: (observable key, band) → (value, standard error).
#[derive(Default, Debug)]
pub struct RefValues {
    pub irradiance: BTreeMap<(String, usize), (f64, f64)>,
    pub radiance: BTreeMap<(String, usize), (f64, f64)>,
    pub bands_nm: Vec<f64>,
    pub time_s: f64,
}

/// One row of the result table.
#[derive(Clone, Debug)]
pub struct Row {
    pub knob: &'static str,
    pub value: f64,
    pub time_s: f64,
    pub radiance: ErrorStats,
    pub irradiance: ErrorStats,
    /// RMS relative radiance error per band.
    pub per_band: Vec<f64>,
}

/// RMS relative error, bias and noise over a set of observables. `bias` is
/// net of the noise left in the mean of the repeats and of the reference's
/// own error (so an unbiased estimator reads ≈ 0, up to its noise).
#[derive(Clone, Copy, Debug, Default)]
pub struct ErrorStats {
    pub rms: f64,
    pub bias: f64,
    pub noise: f64,
    /// RMS relative standard error of the reference itself (the floor).
    pub reference_noise: f64,
    pub count: usize,
}

/// A radiometer profile: [depth][band].
type Profile = Vec<Vec<f64>>;

/// Observables of one render: (key, band) → value.
type Observed = BTreeMap<(String, usize), f64>;

fn observe(out: &RenderOutput) -> (Observed, Observed) {
    let mut irr = Observed::new();
    let mut rad = Observed::new();
    for r in &out.radiometers {
        for q in ["Ed", "Eu", "Eod", "Eou"] {
            put(&mut irr, r, q, q);
        }
        // The radiance the method computes: the march (or the path tracer).
        for (q, as_) in [("Lu_march", "Lu"), ("Lu_path", "Lu")] {
            put(&mut rad, r, q, as_);
        }
        // Above the surface: the path tracer's where it ran, else the
        // next-event estimate.
        if let Some((v, _)) = water_leaving(r) {
            for (b, x) in v.iter().enumerate() {
                rad.insert((format!("{}/Lw", r.sensor), b), *x);
            }
        }
    }
    for (name, img) in &out.cameras {
        for p in 0..img.width * img.height {
            for b in 0..img.bands {
                rad.insert((format!("{name}/{p}"), b), img.data[p * img.bands + b]);
            }
        }
    }
    (irr, rad)
}

fn put(map: &mut Observed, r: &RadiometerResult, q: &str, as_: &str) {
    if let Some(v) = r.quantities.get(q) {
        for (i, row) in v.iter().enumerate() {
            for (b, x) in row.iter().enumerate() {
                map.insert((format!("{}/{as_}/{}", r.sensor, r.depths_m[i]), b), *x);
            }
        }
    }
}

/// The water-leaving radiance and its standard error per band: `Lw_path`
/// where the path tracer ran, else `Lw`.
fn water_leaving(r: &RadiometerResult) -> Option<(&Vec<f64>, Option<&Vec<f64>>)> {
    ["Lw_path", "Lw"].iter().find_map(|q| {
        let v = r.above_surface.get(*q)?;
        Some((v, r.above_surface_stderr.get(*q)))
    })
}

fn errors_of<'a>(r: &'a RadiometerResult, q: &str) -> Option<&'a Vec<Vec<f64>>> {
    r.stderr.get(q)
}

/// Renders the reference.
pub fn reference(scene: &ir::Scene, opts: &AccuracyOptions) -> Result<RefValues, String> {
    match &opts.reference {
        Reference::Path {
            paths,
            spp,
            photons,
        } => {
            let mut s = scene.clone();
            s.render.integrator = ir::Integrator::Path;
            let o = RenderOptions {
                photons: Some(*photons),
                seed: Some(opts.seed ^ 0xDEAD_BEEF),
                reference_paths: Some(*paths),
                reference_spp: Some(*spp),
                ..opts.base.clone()
            };
            let t = Instant::now();
            let out = render(&s, &o)?;
            // Camera pixels carry no standard error of their own: render the
            // images a second time with another seed, take the mean as the
            // reference and half the difference as its standard error.
            let second = if out.cameras.is_empty() {
                None
            } else {
                let o2 = RenderOptions {
                    seed: Some(opts.seed ^ 0xFEED_F00D),
                    ..o.clone()
                };
                Some(observe(&render(&s, &o2)?).1)
            };
            let time_s = t.elapsed().as_secs_f64();
            let (irr, mut rad) = observe(&out);
            let mut pixel_err = BTreeMap::new();
            if let Some(r2) = second {
                for (k, v) in rad.iter_mut() {
                    if k.0.contains("/Lu/") || k.0.ends_with("/Lw") {
                        continue;
                    }
                    if let Some(v2) = r2.get(k) {
                        pixel_err.insert(k.clone(), (*v - v2).abs() / 2.0);
                        *v = 0.5 * (*v + v2);
                    }
                }
            }
            let mut rv = RefValues {
                bands_nm: scene.bands.center_nm.clone(),
                time_s,
                ..RefValues::default()
            };
            let se = |key: &(String, usize), q: &str| -> f64 {
                out.radiometers
                    .iter()
                    .find_map(|r| {
                        let (sensor, rest) = key.0.split_once('/')?;
                        if sensor != r.sensor {
                            return None;
                        }
                        let depth: f64 = rest.rsplit('/').next()?.parse().ok()?;
                        let i = r.depths_m.iter().position(|d| *d == depth)?;
                        Some(errors_of(r, q)?[i][key.1])
                    })
                    .unwrap_or(0.0)
            };
            for (k, v) in irr {
                let q = k.0.split('/').nth(1).unwrap_or("").to_string();
                let e = se(&k, &q);
                rv.irradiance.insert(k, (v, e));
            }
            for (k, v) in rad {
                let e = if k.0.contains("/Lu/") {
                    se(&k, "Lu_path")
                } else if let Some(sensor) = k.0.strip_suffix("/Lw") {
                    out.radiometers
                        .iter()
                        .filter(|r| r.sensor == sensor)
                        .find_map(|r| water_leaving(r)?.1?.get(k.1).copied())
                        .unwrap_or(0.0)
                } else {
                    pixel_err.get(&k).copied().unwrap_or(0.0)
                };
                rv.radiance.insert(k, (v, e));
            }
            Ok(rv)
        }
        Reference::Stored(dir) => stored_reference(scene, dir),
    }
}

/// Reads a reference render directory: every radiometer JSON (irradiances,
/// and `Lu_path`, else `Lu_march`, else `Lu`) and every camera's ENVI image.
fn stored_reference(scene: &ir::Scene, dir: &Path) -> Result<RefValues, String> {
    let mut rv = RefValues {
        bands_nm: scene.bands.center_nm.clone(),
        ..RefValues::default()
    };
    for s in &scene.sensors {
        let name = s.name();
        match s {
            ir::Sensor::Radiometer { .. } => {
                let p = dir.join(format!("{name}.json"));
                let text = std::fs::read_to_string(&p)
                    .map_err(|e| format!("reference {}: {e}", p.display()))?;
                let j: serde_json::Value = serde_json::from_str(&text)
                    .map_err(|e| format!("reference {}: {e}", p.display()))?;
                let depths: Vec<f64> = serde_json::from_value(j["depths_m"].clone())
                    .map_err(|e| format!("reference {}: depths_m: {e}", p.display()))?;
                let get = |q: &str| -> Option<(Profile, Profile)> {
                    let v = serde_json::from_value(j["quantities"][q].clone()).ok()?;
                    let e = serde_json::from_value(j["stderr"][q].clone()).ok()?;
                    Some((v, e))
                };
                for q in ["Ed", "Eu", "Eod", "Eou"] {
                    if let Some((v, e)) = get(q) {
                        insert_profile(&mut rv.irradiance, name, q, &depths, &v, &e);
                    }
                }
                if let Some((v, e)) = get("Lu_path")
                    .or_else(|| get("Lu_march"))
                    .or_else(|| get("Lu"))
                {
                    insert_profile(&mut rv.radiance, name, "Lu", &depths, &v, &e);
                }
                for q in ["Lw_path", "Lw"] {
                    let v: Option<Vec<f64>> =
                        serde_json::from_value(j["above_surface"][q].clone()).ok();
                    let e: Option<Vec<f64>> =
                        serde_json::from_value(j["above_surface_stderr"][q].clone()).ok();
                    if let Some(v) = v {
                        for (b, x) in v.iter().enumerate() {
                            let se = e.as_ref().and_then(|e| e.get(b)).copied().unwrap_or(0.0);
                            rv.radiance.insert((format!("{name}/Lw"), b), (*x, se));
                        }
                        break;
                    }
                }
            }
            ir::Sensor::Camera { .. } => {
                let (w, h, nb, data) = read_envi(&dir.join(name))?;
                for p in 0..w * h {
                    for b in 0..nb {
                        rv.radiance.insert(
                            (format!("{name}/{p}"), b),
                            (data[b * w * h + p] as f64, 0.0),
                        );
                    }
                }
            }
        }
    }
    Ok(rv)
}

fn insert_profile(
    map: &mut BTreeMap<(String, usize), (f64, f64)>,
    sensor: &str,
    q: &str,
    depths: &[f64],
    v: &[Vec<f64>],
    e: &[Vec<f64>],
) {
    for (i, d) in depths.iter().enumerate() {
        for (b, x) in v[i].iter().enumerate() {
            map.insert((format!("{sensor}/{q}/{d}"), b), (*x, e[i][b]));
        }
    }
}

/// Reads a BSQ little-endian f32 ENVI image written by `shoal render`.
fn read_envi(base: &Path) -> Result<(usize, usize, usize, Vec<f32>), String> {
    let (hdr, img) = crate::output::envi::envi_paths(base);
    let text =
        std::fs::read_to_string(&hdr).map_err(|e| format!("reference {}: {e}", hdr.display()))?;
    let field = |k: &str| -> Result<usize, String> {
        text.lines()
            .find_map(|l| {
                let (a, b) = l.split_once('=')?;
                (a.trim() == k).then(|| b.trim().parse().ok()).flatten()
            })
            .ok_or_else(|| format!("reference {}: no `{k}`", hdr.display()))
    };
    let (w, h, nb) = (field("samples")?, field("lines")?, field("bands")?);
    let bytes = std::fs::read(&img).map_err(|e| format!("reference {}: {e}", img.display()))?;
    if bytes.len() != w * h * nb * 4 {
        return Err(format!(
            "reference {}: {} bytes, expected {}",
            img.display(),
            bytes.len(),
            w * h * nb * 4
        ));
    }
    let data = bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ok((w, h, nb, data))
}

/// The render options for one knob setting.
fn options_for(base: &RenderOptions, knob: Knob, v: f64, seed: u64, bands: usize) -> RenderOptions {
    let mut o = base.clone();
    o.seed = Some(seed);
    let mut m: MarchSettings = o.march.unwrap_or_default();
    match knob {
        Knob::Photons | Knob::PhotonsDeltaM => {
            o.photons = Some(v as u64);
            o.stored_photons = Some(v as u64);
            if knob == Knob::PhotonsDeltaM {
                o.lw_follow_peak = Some(false);
            }
        }
        Knob::Search => {
            m.k = (v as usize).max(1);
            m.k_camera = m.k;
        }
        Knob::Step => m.tau_step = v.max(1e-3),
        Knob::Blur => m.phase_blur_deg = v,
        Knob::Boundary => m.boundary_correction = v != 0.0,
        Knob::Expansion => m.expansion = v.max(1.0),
        Knob::Truncation => {
            m.truncation_deg = v;
            m.camera_truncation_deg = v;
        }
        Knob::Deflection => m.peak_deflection = v != 0.0,
        Knob::Kernel => m.band_kernel = v.max(0.0) as usize,
        Knob::Sun => m.sun_next_event = v != 0.0,
        Knob::Beam => m.beam_k = v.max(0.0) as usize,
        Knob::Cache => m.cache_k = v.max(0.0) as usize,
        Knob::FloorCache => m.floor_cache_k = v.max(0.0) as usize,
        Knob::PerBand => {
            m.k = (v as usize).max(1) * bands.max(1);
            m.k_camera = m.k;
            m.expansion = 1.0;
            m.band_kernel = 0;
        }
        Knob::Paths => {
            o.reference_paths = Some((v as u64).max(2));
            o.reference_spp = Some(((v / 1024.0) as u32).max(1));
        }
        Knob::Target | Knob::TargetAnalog => {
            o.photons = None;
            o.target_error = Some(v.max(1e-4));
            let new = knob == Knob::Target;
            o.splitting = Some(new);
            o.expected_upwelling = Some(new);
        }
        Knob::Upwelling => o.expected_upwelling = Some(v != 0.0),
        Knob::LwPeak => o.lw_follow_peak = Some(v != 0.0),
        Knob::LwCone => o.lw_cone_deg = Some(v.clamp(0.0, 90.0)),
    }
    o.march = Some(m);
    o
}

/// Error statistics of repeated observations against the reference.
fn stats(
    runs: &[Observed],
    reference: &BTreeMap<(String, usize), (f64, f64)>,
    band: Option<usize>,
) -> ErrorStats {
    // Observables whose reference is too small to divide by are skipped:
    // below 1e-3 of the largest reference value of the group.
    let largest = reference.values().map(|v| v.0.abs()).fold(0.0, f64::max);
    let floor = 1e-3 * largest;
    let (mut sq, mut b2, mut n2, mut r2, mut count, mut samples) = (0.0, 0.0, 0.0, 0.0, 0, 0);
    for (key, (rv, re)) in reference {
        if band.is_some_and(|b| b != key.1) || rv.abs() <= floor {
            continue;
        }
        let vals: Vec<f64> = runs.iter().filter_map(|r| r.get(key).copied()).collect();
        if vals.is_empty() {
            continue;
        }
        let rel: Vec<f64> = vals.iter().map(|v| (v - rv) / rv).collect();
        let mean = rel.iter().sum::<f64>() / rel.len() as f64;
        sq += rel.iter().map(|x| x * x).sum::<f64>();
        samples += rel.len();
        let var = if rel.len() > 1 {
            rel.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (rel.len() - 1) as f64
        } else {
            0.0
        };
        n2 += var;
        // Squared bias, unbiased: the mean of R runs carries var/R of noise,
        // and the reference its own squared relative error.
        b2 += mean * mean - var / rel.len() as f64 - (re / rv).powi(2);
        r2 += (re / rv).powi(2);
        count += 1;
    }
    if count == 0 {
        return ErrorStats::default();
    }
    ErrorStats {
        rms: (sq / samples as f64).sqrt(),
        bias: (b2 / count as f64).max(0.0).sqrt(),
        noise: (n2 / count as f64).sqrt(),
        reference_noise: (r2 / count as f64).sqrt(),
        count,
    }
}

/// Runs every sweep; `progress` is told each finished row.
pub fn run(
    scene: &ir::Scene,
    opts: &AccuracyOptions,
    reference: &RefValues,
    mut progress: impl FnMut(&Row),
) -> Result<Vec<Row>, String> {
    let mut rows = Vec::new();
    for sw in &opts.sweeps {
        for &v in &sw.values {
            let mut s = scene.clone();
            if sw.knob == Knob::Paths {
                s.render.integrator = ir::Integrator::Path;
            }
            let mut observed_irr = Vec::new();
            let mut observed_rad = Vec::new();
            let mut time = 0.0;
            for r in 0..opts.repeats.max(1) {
                let o = options_for(
                    &opts.base,
                    sw.knob,
                    v,
                    opts.seed.wrapping_add(r as u64),
                    scene.bands.len(),
                );
                let t = Instant::now();
                let out = render(&s, &o)?;
                time += t.elapsed().as_secs_f64();
                let (irr, rad) = observe(&out);
                observed_irr.push(irr);
                observed_rad.push(rad);
            }
            let nb = reference.bands_nm.len();
            let row = Row {
                knob: sw.knob.name(),
                value: v,
                time_s: time / opts.repeats.max(1) as f64,
                radiance: stats(&observed_rad, &reference.radiance, None),
                irradiance: stats(&observed_irr, &reference.irradiance, None),
                per_band: (0..nb)
                    .map(|b| stats(&observed_rad, &reference.radiance, Some(b)).rms)
                    .collect(),
            };
            progress(&row);
            rows.push(row);
        }
    }
    Ok(rows)
}

/// `shoal bench accuracy`: the reference, then every setting of every
/// sweep, each result line handed to `line` as it is measured; writes
/// `accuracy.csv` and the error-against-time plot (`accuracy.png`, `.svg`,
/// titled `title`) into `out`.
pub fn run_to_dir(
    scene: &ir::Scene,
    opts: &AccuracyOptions,
    out: &Path,
    title: &str,
    mut line: impl FnMut(&str),
) -> Result<(), String> {
    use crate::output::atomic::write_atomic_bytes;
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    line("reference …");
    let r = reference(scene, opts)?;
    if r.radiance.is_empty() && r.irradiance.is_empty() {
        return Err("the reference has no values to compare with (no sensors?)".into());
    }
    line(&format!(
        "reference: {} radiance and {} irradiance values in {:.1} s",
        r.radiance.len(),
        r.irradiance.len(),
        r.time_s
    ));
    line(&format!(
        "{:<10} {:>10} {:>9} {:>10} {:>9} {:>9} {:>10}",
        "knob", "value", "time_s", "L rms err", "L bias", "L noise", "E rms err"
    ));
    let rows = run(scene, opts, &r, |row| {
        line(&format!(
            "{:<10} {:>10} {:>9.3} {:>10.4} {:>9.4} {:>9.4} {:>10.4}",
            row.knob,
            row.value,
            row.time_s,
            row.radiance.rms,
            row.radiance.bias,
            row.radiance.noise,
            row.irradiance.rms
        ))
    })?;
    let csv = to_csv(&rows, &r.bands_nm);
    let p = out.join("accuracy.csv");
    write_atomic_bytes(&p, csv.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    let chart = plot(&rows, title);
    chart
        .write_png(&out.join("accuracy.png"), 900, 600)
        .map_err(|e| format!("plot: {e:?}"))?;
    chart
        .write_svg(&out.join("accuracy.svg"), 900, 600)
        .map_err(|e| format!("plot: {e:?}"))?;
    line(&format!("→ {}", out.display()));
    Ok(())
}

/// The table as CSV: one row per run setting.
pub fn to_csv(rows: &[Row], bands_nm: &[f64]) -> String {
    let mut s = String::from(
        "knob,value,time_s,radiance_rms_rel_err,radiance_bias,radiance_noise,radiance_reference_noise,radiance_count,irradiance_rms_rel_err,irradiance_bias,irradiance_noise,irradiance_reference_noise,irradiance_count",
    );
    for b in bands_nm {
        s.push_str(&format!(",radiance_rms_rel_err_{b}nm"));
    }
    s.push('\n');
    for r in rows {
        let (a, i) = (&r.radiance, &r.irradiance);
        s.push_str(&format!(
            "{},{},{:.4},{:.6},{:.6},{:.6},{:.6},{},{:.6},{:.6},{:.6},{:.6},{}",
            r.knob,
            r.value,
            r.time_s,
            a.rms,
            a.bias,
            a.noise,
            a.reference_noise,
            a.count,
            i.rms,
            i.bias,
            i.noise,
            i.reference_noise,
            i.count
        ));
        for e in &r.per_band {
            s.push_str(&format!(",{e:.6}"));
        }
        s.push('\n');
    }
    s
}

/// Error against time, log–log, one curve per knob (radiance error where the
/// scene has radiance sensors, else irradiance error; irradiance when only
/// pass-1 knobs are swept, which the march's radiance does not follow).
pub fn plot(rows: &[Row], title: &str) -> crate::output::plot::LinePlot {
    let pass_one_only = rows
        .iter()
        .all(|r| matches!(r.knob, "target" | "target_analog" | "upwelling"));
    let use_rad = !pass_one_only && rows.iter().any(|r| r.radiance.count > 0);
    let mut p = crate::output::plot::LinePlot::new(
        title,
        "wall time per render (s)",
        if use_rad {
            "RMS relative error of radiance"
        } else {
            "RMS relative error of irradiance"
        },
    )
    .log_log(true, true);
    let mut knobs: Vec<&str> = rows.iter().map(|r| r.knob).collect();
    knobs.dedup();
    for k in knobs {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.knob == k)
            .map(|r| {
                let e = if use_rad {
                    r.radiance.rms
                } else {
                    r.irradiance.rms
                };
                (r.time_s.max(1e-4), e.max(1e-6))
            })
            .collect();
        let label = if k == "paths" {
            "paths (reference path tracer)".to_string()
        } else {
            k.to_string()
        };
        p = p.with_series(&label, pts);
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweeps_parse_and_reject_bad_values() {
        let s = parse_sweep("photons=1e4,1e5").unwrap();
        assert_eq!(s.knob, Knob::Photons);
        assert_eq!(s.values, vec![1e4, 1e5]);
        assert!(
            parse_sweep("photon=1")
                .unwrap_err()
                .contains("unknown knob")
        );
        assert!(
            parse_sweep("search=ten")
                .unwrap_err()
                .contains("not a non-negative")
        );
        assert!(parse_sweep("step").is_err());
        // Counts are bounded before anything is allocated (1e30 aborted).
        assert!(
            parse_sweep("photons=1e30")
                .unwrap_err()
                .contains("more than")
        );
        assert!(parse_sweep("paths=1e30").is_err());
        assert!(parse_sweep("photons=1e10").is_ok());
    }

    #[test]
    fn stats_split_bias_and_noise() {
        let mut reference = BTreeMap::new();
        reference.insert(("x".to_string(), 0), (1.0, 0.0));
        // Two runs: 1.1 and 1.3 → mean rel. error 0.2, spread √0.02; the
        // squared bias is 0.2² less the mean's noise 0.02/2.
        let runs: Vec<Observed> = [1.1, 1.3]
            .iter()
            .map(|v| {
                let mut m = Observed::new();
                m.insert(("x".to_string(), 0), *v);
                m
            })
            .collect();
        let s = stats(&runs, &reference, None);
        assert!((s.bias - 0.03f64.sqrt()).abs() < 1e-12);
        assert!((s.noise - 0.02f64.sqrt()).abs() < 1e-12);
        assert!((s.rms - ((0.01 + 0.09) / 2.0f64).sqrt()).abs() < 1e-12);
    }
}
