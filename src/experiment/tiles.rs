//! Camera tiles: one large camera render split into `N` deterministic row
//! bands (`shoal render --tiles K/N`, see [`crate::render::sensors::camera::tile_rows`]),
//! each rendered against the same photon map and written as
//! `NAME.tile-K-of-N.exr` plus `tile.json`; `shoal merge` stitches them into
//! `NAME.exr`, `NAME.hdr`/`.img` and `NAME.png` bit-identical to a single
//! render (every pixel keeps its own random stream).

use crate::output::exr;
use crate::output::image::SpectralImage;
use crate::render::RenderOutput;
use crate::render::sensors::camera::tile_rows;
use crate::scene::ir;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Name of the tile description in a tile folder.
pub const TILE_META: &str = "tile.json";

/// One camera's part in a tile.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct TileCamera {
    pub name: String,
    pub width: usize,
    pub height: usize,
    /// Rows `[y0, y1)` of the full image this tile holds.
    pub y0: usize,
    pub y1: usize,
    pub file: String,
    /// The full image's ENVI `map info` (a nadir camera, north up).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map_info: Option<crate::output::envi::MapInfo>,
    /// The camera's spectral response, for its per-band images.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub response: Option<ir::Response>,
    /// The camera's detector and field of view, for its SNR.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detector: Option<(ir::Detector, f64)>,
}

/// `tile.json`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct TileMeta {
    pub k: usize,
    pub n: usize,
    pub scene_hash: String,
    pub seed: u64,
    pub cameras: Vec<TileCamera>,
}

/// A camera's side is at most this many pixels (as the language allows),
/// and a render has at most one tile per row.
const MAX_SIDE: usize = 65_536;

/// What a `tile.json` claims, checked before anything is allocated from it
/// (a description claiming 10¹² pixels or tiles would abort the merge) or
/// read through it (a camera file must lie in its tile's folder).
fn check_meta(m: &TileMeta) -> Result<(), String> {
    if !(1..=MAX_SIDE).contains(&m.n) || m.k >= m.n {
        return Err(format!(
            "tile {} of {} is out of range (at most {MAX_SIDE} tiles)",
            m.k, m.n
        ));
    }
    for c in &m.cameras {
        let sides_ok = (1..=MAX_SIDE).contains(&c.width) && (1..=MAX_SIDE).contains(&c.height);
        if !sides_ok || c.y0 > c.y1 || c.y1 > c.height {
            return Err(format!(
                "camera `{}` claims {} × {} pixels, rows {}..{}: out of range",
                c.name, c.width, c.height, c.y0, c.y1
            ));
        }
        let plain = Path::new(&c.file)
            .file_name()
            .is_some_and(|f| f == c.file.as_str());
        if !plain {
            return Err(format!(
                "camera `{}` names `{}`, not a file in the tile's folder",
                c.name, c.file
            ));
        }
    }
    Ok(())
}

/// True when `dir` holds a camera tile.
pub fn is_tile_dir(dir: &Path) -> bool {
    dir.join(TILE_META).is_file()
}

/// Writes the tile a render produced (`result.tile` must be set) into `out`:
/// one EXR per camera, `tile.json` and `report.json`.
pub fn write_tile(
    out: &Path,
    scene: &ir::Scene,
    files: &[(String, String)],
    result: &RenderOutput,
    total_s: f64,
) -> Result<TileMeta, String> {
    let (k, n) = result.tile.ok_or("not a tile render")?;
    let mut set = crate::output::write::OutputSet::begin(out)?;
    let mut cameras = Vec::new();
    for (name, img) in &result.cameras {
        let full_h = scene
            .sensors
            .iter()
            .find_map(|s| match s {
                ir::Sensor::Camera {
                    name: n2,
                    resolution,
                    ..
                } if n2 == name => Some(resolution[1] as usize),
                _ => None,
            })
            .ok_or_else(|| format!("camera `{name}` not in the scene"))?;
        let (y0, y1) = tile_rows(full_h, k, n);
        let (w, h) = (img.width, img.height);
        if h != y1 - y0 {
            return Err(format!(
                "camera `{name}`: tile has {h} rows, expected {}",
                y1 - y0
            ));
        }
        let si = crate::output::write::camera_spectral_image(name, img, scene, y0)?;
        let file = format!("{name}.tile-{k}-of-{n}.exr");
        exr::write_exr(&out.join(&file), &si, "radiance", "W m^-2 sr^-1 nm^-1")
            .map_err(|e| format!("{e:?}"))?;
        set.record(&file)?;
        cameras.push(TileCamera {
            name: name.clone(),
            width: w,
            height: full_h,
            y0,
            y1,
            file,
            map_info: crate::output::write::nadir_map_info(scene, name),
            response: scene
                .sensors
                .iter()
                .find(|s| s.name() == name)
                .and_then(|s| s.response().cloned()),
            detector: crate::output::write::camera_detector(scene, name),
        });
    }
    let meta = TileMeta {
        k,
        n,
        scene_hash: crate::output::report::scene_hash(scene),
        seed: result.seed,
        cameras,
    };
    set.write(
        TILE_META,
        serde_json::to_string_pretty(&meta)
            .map_err(|e| e.to_string())?
            .as_bytes(),
    )?;
    let report = crate::output::report::build(scene, files, result, total_s);
    set.finish(serde_json::to_value(&report).map_err(|e| e.to_string())?)?;
    Ok(meta)
}

/// The report of the tile in `dir`, once every file its `tile.json` names
/// has the hash its report lists: a tile folder whose render was killed
/// while writing has no report, or a report over other files.
fn complete_tile(dir: &Path, meta: &TileMeta) -> Result<serde_json::Value, String> {
    let p = dir.join(crate::output::write::REPORT);
    let text = crate::files::read_text(&p).map_err(|e| {
        format!(
            "{}: {e} (a tile whose render did not finish writing has no report)",
            p.display()
        )
    })?;
    let report: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| format!("{} is not a run report: {e}", p.display()))?;
    for c in &meta.cameras {
        let f = dir.join(&c.file);
        let bytes = crate::files::read_bytes(&f, crate::files::MAX_INPUT_BYTES)
            .map_err(|e| format!("cannot read {}: {e}", f.display()))?;
        let listed = report["outputs"][&c.file].as_str();
        if listed != Some(crate::output::report::sha256_hex(&bytes).as_str()) {
            return Err(format!(
                "{} is not the file its report lists (a render was interrupted, or the file changed since): render the tile again",
                f.display()
            ));
        }
    }
    Ok(report)
}

/// Stitches the tiles in `dirs` (all `N` of one render, each once) into
/// whole images in `out`.
pub fn merge_tiles(dirs: &[PathBuf], out: &Path) -> Result<String, String> {
    let mut metas = Vec::new();
    for d in dirs {
        let p = d.join(TILE_META);
        let text =
            crate::files::read_text(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))?;
        let m: TileMeta = serde_json::from_str(&text)
            .map_err(|e| format!("{} is not a tile description: {e}", p.display()))?;
        check_meta(&m).map_err(|e| format!("{}: {e}", p.display()))?;
        metas.push((d.clone(), m));
    }
    let (_, first) = metas.first().ok_or("no tiles")?;
    let n = first.n;
    for (d, m) in &metas {
        if m.n != n || m.scene_hash != first.scene_hash || m.seed != first.seed {
            return Err(format!(
                "{} is a tile of a different render (scene, seed or tile count differ)",
                d.display()
            ));
        }
    }
    let mut have = vec![0usize; n];
    for (d, m) in &metas {
        if m.k >= n {
            return Err(format!(
                "{}: tile {} of {n} does not exist",
                d.display(),
                m.k
            ));
        }
        have[m.k] += 1;
    }
    let missing: Vec<String> = (0..n)
        .filter(|k| have[*k] == 0)
        .map(|k| k.to_string())
        .collect();
    let twice: Vec<String> = (0..n)
        .filter(|k| have[*k] > 1)
        .map(|k| k.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(format!("missing tile(s) {} of {n}", missing.join(", ")));
    }
    if !twice.is_empty() {
        return Err(format!("tile(s) {} given twice", twice.join(", ")));
    }
    let mut reports = Vec::new();
    for (d, m) in &metas {
        reports.push(complete_tile(d, m)?);
    }
    let mut set = crate::output::write::OutputSet::begin(out)?;
    let mut done = Vec::new();
    for cam in &first.cameras {
        let (w, h) = (cam.width, cam.height);
        // (planar samples, band centres, band widths, band count)
        type Stitch = (Vec<f32>, Vec<f64>, Vec<f64>, usize);
        let mut full: Option<Stitch> = None;
        for (d, m) in &metas {
            let c = m
                .cameras
                .iter()
                .find(|c| c.name == cam.name)
                .ok_or_else(|| format!("{} has no camera `{}`", d.display(), cam.name))?;
            let (y0, y1) = tile_rows(h, m.k, n);
            if (c.y0, c.y1, c.width, c.height) != (y0, y1, w, h) {
                return Err(format!(
                    "{}: camera `{}` has the wrong rows",
                    d.display(),
                    cam.name
                ));
            }
            if y1 == y0 {
                continue;
            }
            let p = d.join(&c.file);
            let (img, _) = exr::read_exr(&p).map_err(|e| format!("{}: {e}", p.display()))?;
            if img.width() != w || img.height() != y1 - y0 {
                return Err(format!("{}: wrong size", p.display()));
            }
            let nb = img.bands();
            let slot = full.get_or_insert_with(|| {
                (
                    vec![0f32; w * h * nb],
                    img.center_nm().to_vec(),
                    img.width_nm().to_vec(),
                    nb,
                )
            });
            if slot.3 != nb || slot.1 != img.center_nm() || slot.2 != img.width_nm() {
                return Err(format!("{}: different bands", p.display()));
            }
            for b in 0..nb {
                let src = img.band(b);
                let dst = &mut slot.0[b * w * h + y0 * w..b * w * h + y1 * w];
                dst.copy_from_slice(src);
            }
        }
        let (planar, centers, widths, _) = full.ok_or("empty image")?;
        let si = SpectralImage::new(w, h, centers, widths, planar).map_err(|e| format!("{e:?}"))?;
        let files = crate::output::write::write_camera_files(
            out,
            &cam.name,
            &si,
            cam.map_info.as_ref(),
            cam.response.as_ref(),
            cam.detector.as_ref().map(|(d, f)| (d, *f)),
        )?;
        for file in files {
            set.record(&file)?;
        }
        done.push(cam.name.clone());
    }
    // The merged folder's report: the first tile's (the scene, inputs and
    // provenance are the same for all), with the stitched images' hashes.
    let mut report = reports.swap_remove(0);
    if let serde_json::Value::Object(m) = &mut report {
        m.insert("stitched_tiles".into(), n.into());
    }
    set.finish(report)?;
    Ok(format!(
        "stitched {n} tile(s) of {} → {}",
        done.join(", "),
        out.display()
    ))
}
