//! Photon-map files: pass 1 and the photon map saved once (`shoal photons
//! FILE -o map.bin`) and loaded by later runs (`shoal render --photon-map`),
//! e.g. by every tile of a large camera render.
//!
//! Layout (all integers and floats little-endian):
//!
//! ```text
//! magic       8 bytes  "SHOALPHM"
//! version     u32      FORMAT_VERSION
//! header_len  u32      length of the JSON header
//! header      JSON     shoal version, scene hash, seed, photons, quality,
//!                      band and plane counts, photon count, warnings …
//! tallies     f64 ×    sum[q][plane][band], then sum_sq, q over the 5 quantities;
//!                      above_sum[above_rows][band], above_sq[above_rows][band]
//!                      (Eu(0⁺), then the water-leaving radiance per view)
//! budget      u64 ×    shot, escaped_up, absorbed_water, absorbed_bottom,
//!                      lost_below, lost_events, masked, interactions,
//!                      scattered, shot_per_band[band]
//! bottom_ed   f64 ×    band
//! photons     24 B ×   position f32×3, direction u32 (octahedral), flux f32,
//!                      band u16, order u16 — in storing order
//! checksum    32 bytes SHA-256 of everything before it
//! ```
//!
//! Loading checks the magic (a foreign file), the version (an older or
//! newer format), the checksum (a truncated or damaged file) and that the
//! scene, seed, photon count and quality are those the map was made with.

use crate::render::integrators::photon_pass::PassOne;
use crate::render::photon::{OctDir, StoredPhoton};
use crate::render::tally::{Budget, TALLIED, Tally};
use crate::render::{LightField, RenderOptions};
use crate::scene::ir;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::Path;

/// The file's first bytes.
pub const MAGIC: &[u8; 8] = b"SHOALPHM";
/// The layout version this build writes and reads.
pub const FORMAT_VERSION: u32 = 2;

/// The JSON header.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Header {
    pub shoal_version: String,
    pub scene_hash: String,
    pub seed: u64,
    pub photons: u64,
    pub quality: ir::Quality,
    pub stored_target: u64,
    pub map_shots: u64,
    pub bands: usize,
    pub depths: Vec<f64>,
    pub has_map: bool,
    pub n_photons: usize,
    pub origin: [f64; 3],
    pub warnings: Vec<String>,
    /// Rows of above-surface tallies (1 + radiometer views).
    pub above_rows: usize,
}

/// Why a photon-map file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum MapFileError {
    #[error("cannot read {path}: {err}")]
    Io { path: String, err: std::io::Error },
    #[error("{0} is not a Shoal photon map (no SHOALPHM header)")]
    Foreign(String),
    #[error(
        "{path} is a photon map in format version {found}, but this shoal ({ours}) reads version {FORMAT_VERSION}: regenerate it with `shoal photons`"
    )]
    Version {
        path: String,
        found: u32,
        ours: &'static str,
    },
    #[error("{0} is truncated or damaged (checksum mismatch): regenerate it with `shoal photons`")]
    Damaged(String),
    #[error(
        "{0} holds values out of range (a photon's band, position or power, or a tally): it was not written by `shoal photons`; regenerate it"
    )]
    OutOfRange(String),
    #[error(
        "{path} was made from a different scene (scene hash {found}…, this scene {want}…): the scene or its params changed since `shoal photons`; regenerate the map"
    )]
    SceneMismatch {
        path: String,
        found: String,
        want: String,
    },
    #[error(
        "{path} was made with {what} {found}, but this run asks for {want}: drop the option or regenerate the map"
    )]
    OptionMismatch {
        path: String,
        what: &'static str,
        found: String,
        want: String,
    },
    #[error("{0}")]
    Other(String),
}

impl MapFileError {
    /// The exit code: 1 for anything the user can fix, 2 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            MapFileError::Other(_) => 2,
            _ => 1,
        }
    }
}

fn put_f64s(out: &mut Vec<u8>, v: &[f64]) {
    for x in v {
        out.extend_from_slice(&x.to_le_bytes());
    }
}

/// Encodes a light field (which must hold its photons, see
/// [`RenderOptions::keep_photons`]) as file bytes.
pub fn encode(scene: &ir::Scene, lf: &LightField) -> Result<Vec<u8>, String> {
    if lf.map.is_some() && lf.stored.len() != lf.map.as_ref().map_or(0, |m| m.len()) {
        return Err("the light field does not hold its photons (keep_photons)".into());
    }
    if lf.surface_map.is_some() || lf.owners.iter().any(Option::is_some) {
        return Err("photon-map files do not hold scenes with a bathymetry grid or objects yet (their floor photons and footprint tallies)".into());
    }
    let nb = scene.bands.len();
    let area = &lf.plan.propagation_area;
    let header = Header {
        shoal_version: env!("CARGO_PKG_VERSION").into(),
        scene_hash: crate::output::report::scene_hash(scene),
        seed: lf.seed,
        photons: lf.photons,
        quality: lf.quality,
        stored_target: lf.stored_target,
        map_shots: lf.map_shots,
        bands: nb,
        depths: lf.depths.clone(),
        has_map: lf.map.is_some(),
        n_photons: lf.stored.len(),
        origin: [area.center_m[0], area.center_m[1], 0.0],
        warnings: lf.warnings.clone(),
        above_rows: lf.p1.above_sum.len(),
    };
    let hjson = serde_json::to_vec(&header).map_err(|e| e.to_string())?;
    let mut out = Vec::with_capacity(64 + hjson.len() + lf.stored.len() * 24);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(hjson.len() as u32).to_le_bytes());
    out.extend_from_slice(&hjson);
    let t = &lf.p1.tally;
    for table in [&t.sum, &t.sum_sq] {
        for q in table {
            for p in q {
                put_f64s(&mut out, p);
            }
        }
    }
    for v in lf.p1.above_sum.iter().chain(lf.p1.above_sq.iter()) {
        put_f64s(&mut out, v);
    }
    let b = &lf.p1.budget;
    for x in [
        b.shot,
        b.escaped_up,
        b.absorbed_water,
        b.absorbed_bottom,
        b.lost_below,
        b.lost_events,
        b.masked,
        b.interactions,
        b.scattered,
    ] {
        out.extend_from_slice(&x.to_le_bytes());
    }
    for k in 0..nb {
        let x = b.shot_per_band.get(k).copied().unwrap_or(0);
        out.extend_from_slice(&x.to_le_bytes());
    }
    put_f64s(&mut out, &lf.bottom_ed);
    for p in &lf.stored {
        for c in p.position {
            out.extend_from_slice(&c.to_le_bytes());
        }
        out.extend_from_slice(&p.direction.0.to_le_bytes());
        out.extend_from_slice(&p.flux.to_le_bytes());
        out.extend_from_slice(&p.band.to_le_bytes());
        out.extend_from_slice(&p.order.to_le_bytes());
    }
    let sum = Sha256::digest(&out);
    out.extend_from_slice(&sum);
    Ok(out)
}

/// Writes the light field to `path` atomically.
pub fn save(path: &Path, scene: &ir::Scene, lf: &LightField) -> Result<usize, String> {
    let bytes = encode(scene, lf)?;
    crate::output::atomic::write_atomic_bytes(path, &bytes)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(bytes.len())
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let b: &'a [u8] = self.b;
        let s = b.get(self.at..self.at.checked_add(n)?)?;
        self.at += n;
        Some(s)
    }
    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
    fn f64s(&mut self, n: usize) -> Option<Vec<f64>> {
        (0..n)
            .map(|_| Some(f64::from_le_bytes(self.take(8)?.try_into().ok()?)))
            .collect()
    }
}

/// Reads and checks a file's header (magic, version, checksum); returns the
/// header, the bytes and where the body starts.
pub fn read_checked(path: &Path) -> Result<(Header, Vec<u8>, usize), MapFileError> {
    let name = path.display().to_string();
    // A map of 10⁹ photons is 24 GB; the limit only guards against a device
    // or a sparse file posing as a map.
    let bytes = crate::files::read_bytes(path, 1 << 36).map_err(|e| MapFileError::Io {
        path: name.clone(),
        err: std::io::Error::other(e),
    })?;
    if bytes.len() < 16 || &bytes[..8] != MAGIC {
        return Err(MapFileError::Foreign(name));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != FORMAT_VERSION {
        return Err(MapFileError::Version {
            path: name,
            found: version,
            ours: env!("CARGO_PKG_VERSION"),
        });
    }
    if bytes.len() < 16 + 32 {
        return Err(MapFileError::Damaged(name));
    }
    let (body, sum) = bytes.split_at(bytes.len() - 32);
    if Sha256::digest(body).as_slice() != sum {
        return Err(MapFileError::Damaged(name));
    }
    let hlen = u32::from_le_bytes(bytes[12..16].try_into().expect("4 bytes")) as usize;
    let hjson = bytes
        .get(16..16usize.saturating_add(hlen))
        .ok_or_else(|| MapFileError::Damaged(name.clone()))?;
    let header: Header =
        serde_json::from_slice(hjson).map_err(|_| MapFileError::Damaged(name.clone()))?;
    Ok((header, bytes, 16 + hlen))
}

/// The options a run must use with this map: the map's seed, photons and
/// quality unless `opts` asks for others (an error).
pub fn reconcile(
    path: &Path,
    h: &Header,
    opts: &RenderOptions,
) -> Result<RenderOptions, MapFileError> {
    let name = path.display().to_string();
    let mism = |what, found: String, want: String| MapFileError::OptionMismatch {
        path: name.clone(),
        what,
        found,
        want,
    };
    if let Some(s) = opts.seed
        && s != h.seed
    {
        return Err(mism("seed", h.seed.to_string(), s.to_string()));
    }
    if let Some(p) = opts.photons
        && p != h.photons
    {
        return Err(mism("photons", h.photons.to_string(), p.to_string()));
    }
    if let Some(q) = opts.quality
        && q != h.quality
    {
        return Err(mism(
            "quality",
            format!("{:?}", h.quality),
            format!("{q:?}"),
        ));
    }
    Ok(RenderOptions {
        seed: Some(h.seed),
        photons: Some(h.photons),
        quality: Some(h.quality),
        ..opts.clone()
    })
}

/// Loads a light field for `scene`, checking it was made from this scene.
pub fn load(path: &Path, scene: &ir::Scene) -> Result<(LightField, Header), MapFileError> {
    let name = path.display().to_string();
    let (h, bytes, start) = read_checked(path)?;
    let want = crate::output::report::scene_hash(scene);
    if h.scene_hash != want {
        return Err(MapFileError::SceneMismatch {
            path: name,
            found: h.scene_hash.chars().take(12).collect(),
            want: want.chars().take(12).collect(),
        });
    }
    let damaged = || MapFileError::Damaged(name.clone());
    let nb = scene.bands.len();
    if h.bands != nb {
        return Err(damaged());
    }
    let np = h.depths.len();
    let mut r = Reader {
        b: &bytes[..bytes.len() - 32],
        at: start,
    };
    let mut table = || -> Option<Vec<Vec<Vec<f64>>>> {
        (0..TALLIED.len())
            .map(|_| (0..np).map(|_| r.f64s(nb)).collect())
            .collect()
    };
    let sum = table().ok_or_else(damaged)?;
    let sum_sq = table().ok_or_else(damaged)?;
    // Bounded by the scene's own views (a crafted header cannot make it allocate).
    if h.above_rows != 1 + crate::render::radiometer_views(scene).len() {
        return Err(damaged());
    }
    let mut above = Vec::new();
    for _ in 0..2 * h.above_rows {
        above.push(r.f64s(nb).ok_or_else(damaged)?);
    }
    let mut c = [0u64; 9];
    for x in &mut c {
        *x = r.u64().ok_or_else(damaged)?;
    }
    let shot_per_band: Vec<u64> = (0..nb)
        .map(|_| r.u64())
        .collect::<Option<_>>()
        .ok_or_else(damaged)?;
    let budget = Budget {
        absorbed_objects: 0,
        shot: c[0],
        escaped_up: c[1],
        absorbed_water: c[2],
        absorbed_bottom: c[3],
        lost_below: c[4],
        lost_events: c[5],
        masked: c[6],
        interactions: c[7],
        scattered: c[8],
        split: 0,
        rouletted: 0,
        shot_per_band,
    };
    let bottom_ed = r.f64s(nb).ok_or_else(damaged)?;
    let need = h.n_photons.checked_mul(24).ok_or_else(damaged)?;
    let raw = r.take(need).ok_or_else(damaged)?;
    if r.at != r.b.len() {
        return Err(damaged());
    }
    let f32_at = |s: &[u8], i: usize| f32::from_le_bytes(s[i..i + 4].try_into().expect("4"));
    let stored: Vec<StoredPhoton> = raw
        .chunks_exact(24)
        .map(|s| StoredPhoton {
            position: [f32_at(s, 0), f32_at(s, 4), f32_at(s, 8)],
            direction: OctDir(u32::from_le_bytes(s[12..16].try_into().expect("4"))),
            flux: f32_at(s, 16),
            band: u16::from_le_bytes([s[20], s[21]]),
            order: u16::from_le_bytes([s[22], s[23]]),
        })
        .collect();
    // The checksum only says the bytes are those written; a file written by
    // another program (or another version) can still hold values that would
    // index past the bands or poison the estimates. Checked once, here.
    let photon_ok = |p: &StoredPhoton| {
        usize::from(p.band) < nb
            && p.position.iter().all(|x| x.is_finite())
            && p.flux.is_finite()
            && p.flux >= 0.0
    };
    let tallies_ok = [&sum, &sum_sq]
        .iter()
        .flat_map(|t| t.iter().flatten().flatten())
        .chain(above.iter().flatten())
        .chain(&bottom_ed)
        .all(|x| x.is_finite());
    if !stored.iter().all(photon_ok) || !tallies_ok || !h.origin.iter().all(|x| x.is_finite()) {
        return Err(MapFileError::OutOfRange(name));
    }
    let plan = scene.plan();
    let origin = glam::DVec3::from_array(h.origin);
    let max_radius_m = crate::render::search_radius_for(
        &stored,
        origin,
        plan.propagation_area.side_m,
        crate::render::integrators::march::MarchSettings::default().k,
    );
    let map = if h.has_map {
        Some(
            crate::render::photon_map::PhotonMap::build(&stored, origin)
                .map_err(|e| MapFileError::Other(format!("{name}: {e}")))?,
        )
    } else {
        None
    };
    let column = crate::render::medium::Column::new(scene).map_err(MapFileError::Other)?;
    let lights = crate::render::lights::Lights::new(scene);
    let settings = crate::render::settings::Settings::resolve(scene, &Default::default());
    let (beams, cache) = match &map {
        Some(m) => {
            crate::render::camera_sources(scene, &plan, &column, &lights, &stored, m, &settings)
        }
        None => (None, None),
    };
    let above_sq = above.split_off(h.above_rows);
    let p1 = PassOne {
        tally: Tally { sum, sum_sq },
        above_sum: above,
        above_sq,
        budget,
        stored: Vec::new(),
        surface: Vec::new(),
        importance: None,
        // Pass 1 tallies over the radiometers' square where there is one.
        area_side: plan
            .radiometer_area
            .as_ref()
            .unwrap_or(&plan.propagation_area)
            .side_m,
    };
    let mut warnings = h.warnings.clone();
    warnings.push(format!("pass 1 and the photon map were loaded from {name}"));
    let lf = LightField {
        column,
        lights,
        plan,
        depths: h.depths.clone(),
        owners: vec![None; h.depths.len()],
        p1,
        bottom_ed,
        map: map.map(std::sync::Arc::new),
        surface_map: None,
        max_radius_m,
        beams: beams.map(std::sync::Arc::new),
        cache: cache.map(std::sync::Arc::new),
        maps_reused: false,
        stored: Vec::new(),
        map_shots: h.map_shots,
        seed: h.seed,
        photons: h.photons,
        quality: h.quality,
        stored_target: h.stored_target,
        warnings,
        times: Default::default(),
        // The target report belongs to the run that traced the map.
        target: None,
    };
    Ok((lf, h))
}
