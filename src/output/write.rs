//! Writing a finished render into its output directory: radiometer JSON and
//! CSV, camera EXR/ENVI/PNG, and `report.json` — every file atomically, so an
//! interrupted or failed write leaves the previous outputs intact.

use crate::output::atomic::write_atomic_bytes;
use crate::render::RenderOutput;
use crate::render::sensors::camera::CameraImage;
use crate::scene::ir;
use std::path::Path;

/// Writes every output of `result` into `out` (created if missing);
/// `total_s` is the render's wall time for the report.
pub fn write_all(
    scene: &ir::Scene,
    files: &[(String, String)],
    result: &RenderOutput,
    out: &Path,
    total_s: f64,
) -> Result<(), String> {
    write_outputs(scene, files, result, out, total_s, None)
}

/// As [`write_all`], with `extra` = (key, value) added to `report.json`
/// (watch mode's `watch` section). The one place sensor outputs are written.
pub fn write_outputs(
    scene: &ir::Scene,
    files: &[(String, String)],
    result: &RenderOutput,
    out: &Path,
    total_s: f64,
    extra: Option<(&str, serde_json::Value)>,
) -> Result<(), String> {
    let mut set = OutputSet::begin(out)?;
    for r in &result.radiometers {
        let json = crate::output::json::pretty(r)?;
        set.write(&format!("{}.json", r.sensor), json.as_bytes())?;
        set.write(&format!("{}.csv", r.sensor), r.to_csv().as_bytes())?;
        let nc = format!("{}.nc", r.sensor);
        crate::output::netcdf::write_radiometer(&out.join(&nc), r, &scene.bands.width_nm)?;
        set.record(&nc)?;
    }
    for (name, img) in &result.cameras {
        for file in write_camera(out, name, img, scene)? {
            set.record(&file)?;
        }
        test_pause();
    }
    let report = crate::output::report::build(scene, files, result, total_s);
    let mut v = serde_json::to_value(&report).map_err(|e| e.to_string())?;
    if let (serde_json::Value::Object(m), Some((key, value))) = (&mut v, extra) {
        m.insert(key.into(), value);
    }
    set.finish(v)
}

/// One run's outputs in a folder, written so a reader can tell a complete
/// set. Each file is atomic, the set is not: the old report would vouch for
/// a mix of old and new files if the run were killed half-way. So the old
/// report goes first, and the new one, listing every file of the set with
/// its SHA-256 under `outputs`, is written last.
pub struct OutputSet<'a> {
    out: &'a Path,
    hashes: serde_json::Map<String, serde_json::Value>,
}

impl<'a> OutputSet<'a> {
    /// Creates `out` if missing, removes temporaries that dead writers left
    /// there and the old report.
    pub fn begin(out: &'a Path) -> Result<OutputSet<'a>, String> {
        std::fs::create_dir_all(out)
            .map_err(|e| format!("cannot create {}: {e}", out.display()))?;
        crate::output::atomic::clean_stale_temporaries(out);
        let report = out.join(REPORT);
        match std::fs::remove_file(&report) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(format!("cannot replace {}: {e}", report.display()));
            }
            _ => {}
        }
        Ok(OutputSet {
            out,
            hashes: serde_json::Map::new(),
        })
    }

    /// Writes `name` atomically and records its hash.
    pub fn write(&mut self, name: &str, bytes: &[u8]) -> Result<(), String> {
        let p = self.out.join(name);
        write_atomic_bytes(&p, bytes).map_err(|e| format!("cannot write {}: {e}", p.display()))?;
        self.hashes.insert(
            name.to_string(),
            crate::output::report::sha256_hex(bytes).into(),
        );
        test_pause();
        Ok(())
    }

    /// Records the hash of `name`, written by another writer (the image
    /// encoders write their own files).
    pub fn record(&mut self, name: &str) -> Result<(), String> {
        let p = self.out.join(name);
        let bytes =
            std::fs::read(&p).map_err(|e| format!("cannot read back {}: {e}", p.display()))?;
        self.hashes.insert(
            name.to_string(),
            crate::output::report::sha256_hex(&bytes).into(),
        );
        Ok(())
    }

    /// Writes `report` (a JSON object) with the set's `outputs` as
    /// `report.json`, last.
    pub fn finish(self, mut report: serde_json::Value) -> Result<(), String> {
        if let serde_json::Value::Object(m) = &mut report {
            m.insert("outputs".into(), self.hashes.into());
        }
        let json = crate::output::json::pretty(&report)?;
        let p = self.out.join(REPORT);
        write_atomic_bytes(&p, json.as_bytes())
            .map_err(|e| format!("cannot write {}: {e}", p.display()))
    }
}

/// The run's report, written last: a folder holds a complete set of one
/// run's outputs when it has a report and every file the report's `outputs`
/// lists has the hash given there.
pub const REPORT: &str = "report.json";

/// What a camera writes, by extension.
pub const CAMERA_FILES: [&str; 5] = ["exr", "hdr", "img", "png", "nc"];

/// Test hook: `SHOAL_WRITE_PAUSE_MS` sleeps after each output file, so the
/// interrupted-write test can kill a run between two files on purpose.
fn test_pause() {
    if let Some(ms) = std::env::var("SHOAL_WRITE_PAUSE_MS")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
    {
        std::thread::sleep(std::time::Duration::from_millis(ms));
    }
}

/// Writes a camera as EXR, ENVI and an sRGB PNG preview (and its sensor
/// bands, see [`write_camera_files`]), after checking every sample (see
/// [`camera_spectral_image`]); returns the names of the files written.
pub fn write_camera(
    out: &Path,
    name: &str,
    img: &CameraImage,
    scene: &ir::Scene,
) -> Result<Vec<String>, String> {
    let si = camera_spectral_image(name, img, scene, 0)?;
    let camera = scene.sensors.iter().find(|s| s.name() == name);
    let response = camera.and_then(|s| s.response());
    let det = camera_detector(scene, name);
    let map = nadir_map_info(scene, name);
    write_camera_files(
        out,
        name,
        &si,
        map.as_ref(),
        response,
        det.as_ref().map(|(d, f)| (d, *f)),
    )
}

/// A camera's detector and horizontal field of view, if it has one.
pub fn camera_detector(scene: &ir::Scene, name: &str) -> Option<(ir::Detector, f64)> {
    scene.sensors.iter().find_map(|s| match s {
        ir::Sensor::Camera {
            name: n,
            detector: Some(d),
            fov_deg,
            ..
        } if n == name => Some((d.clone(), *fov_deg)),
        _ => None,
    })
}

/// Writes a camera's files ([`write_spectral`]) and, with a spectral
/// `response`, its image per sensor band as `NAME.response.exr` and
/// `NAME.response.hdr` + `.img` (ENVI band names = the sensor's band
/// names); returns the names of the files written.
pub fn write_camera_files(
    out: &Path,
    name: &str,
    si: &crate::output::image::SpectralImage,
    map: Option<&crate::output::envi::MapInfo>,
    response: Option<&ir::Response>,
    detector: Option<(&ir::Detector, f64)>,
) -> Result<Vec<String>, String> {
    write_spectral(out, name, si, map)?;
    crate::output::netcdf::write_camera(&out.join(format!("{name}.nc")), name, si, map)?;
    let mut files: Vec<String> = CAMERA_FILES.iter().map(|e| format!("{name}.{e}")).collect();
    if let Some((det, fov)) = detector {
        use crate::output::noise;
        let snr = noise::snr_image(si, det, fov);
        crate::output::envi::write_envi(
            &out.join(format!("{name}.snr.img")),
            &snr,
            &format!("Shoal camera {name}, signal-to-noise ratio per pixel and band (shot and read noise)"),
            map,
        )
        .map_err(|e| e.to_string())?;
        let summary = crate::output::json::pretty(&noise::summary(si, det, fov))?;
        crate::output::atomic::write_atomic_bytes(
            &out.join(format!("{name}.snr.json")),
            summary.as_bytes(),
        )
        .map_err(|e| e.to_string())?;
        files.extend(
            ["snr.hdr", "snr.img", "snr.json"]
                .iter()
                .map(|e| format!("{name}.{e}")),
        );
    }
    let Some(resp) = response else {
        return Ok(files);
    };
    use crate::output::image::SpectralImage;
    let (w, h) = (si.width(), si.height());
    let ns = resp.bands.len();
    let mut planar = vec![0f32; w * h * ns];
    for (s, band) in resp.bands.iter().enumerate() {
        for (b, wt) in band.weights.iter().enumerate().filter(|(_, wt)| **wt > 0.0) {
            for (o, v) in planar[s * w * h..(s + 1) * w * h]
                .iter_mut()
                .zip(si.band(b))
            {
                *o += (*wt * *v as f64) as f32;
            }
        }
    }
    let centers = resp.bands.iter().map(|b| b.center_nm).collect();
    let widths = resp.bands.iter().map(|b| b.width_nm).collect();
    let img = SpectralImage::new(w, h, centers, widths, planar).map_err(|e| format!("{e:?}"))?;
    let units = "W m^-2 sr^-1 nm^-1";
    let base = format!("{name}.response");
    crate::output::exr::write_exr(&out.join(format!("{base}.exr")), &img, "radiance", units)
        .map_err(|e| format!("{e:?}"))?;
    let names: Vec<String> = resp.bands.iter().map(|b| b.name.clone()).collect();
    // `NAME.response.img` as the base: ENVI's paths replace its extension.
    crate::output::envi::write_envi_named(
        &out.join(format!("{base}.img")),
        &img,
        &format!("Shoal camera {name} per band of its spectral response, radiance {units}"),
        map,
        Some(&names),
    )
    .map_err(|e| e.to_string())?;
    files.extend(["exr", "hdr", "img"].iter().map(|e| format!("{base}.{e}")));
    Ok(files)
}

/// Where a camera's image lies on the sea surface, when it is an exact
/// linear map of it: a pinhole above the water looking straight down with
/// north up (image right = east) sees the plane z = 0 through a similarity.
/// Otherwise (tilted, turned, under water) None.
pub fn nadir_map_info(scene: &ir::Scene, name: &str) -> Option<crate::output::envi::MapInfo> {
    use glam::DVec3;
    let camera = scene.sensors.iter().find(|s| s.name() == name)?;
    let f = crate::render::sensors::camera::Frame::of(camera)?;
    let close = |a: DVec3, b: DVec3| (a - b).length() < 1e-9;
    if f.eye.z <= 0.0 || !close(f.fwd, -DVec3::Z) || !close(f.right, DVec3::X) {
        return None;
    }
    // The image's corner on the plane z = 0, eye.z below the eye.
    let (u, v) = f.plane(0.0, 0.0);
    let pixel = f.eye.z * 2.0 * f.tan_half / f.width as f64;
    Some(crate::output::envi::MapInfo {
        upper_left_m: [f.eye.x + f.eye.z * u, f.eye.y + f.eye.z * v],
        pixel_m: [pixel, pixel],
    })
}

/// Writes a spectral radiance image as `NAME.exr`, `NAME.hdr` + `NAME.img`
/// (ENVI) and `NAME.png` (preview) in `out`.
pub fn write_spectral(
    out: &Path,
    name: &str,
    si: &crate::output::image::SpectralImage,
    map: Option<&crate::output::envi::MapInfo>,
) -> Result<(), String> {
    use crate::output::{envi, exr, preview};
    let units = "W m^-2 sr^-1 nm^-1";
    exr::write_exr(&out.join(format!("{name}.exr")), si, "radiance", units)
        .map_err(|e| format!("{e:?}"))?;
    envi::write_envi(
        &out.join(name),
        si,
        &format!("Shoal camera {name}, spectral radiance {units}"),
        map,
    )
    .map_err(|e| e.to_string())?;
    preview::write_preview_png(
        &out.join(format!("{name}.png")),
        si,
        &preview::PreviewOptions::default(),
    )
    .map_err(|e| format!("{e:?}"))?;
    Ok(())
}

/// A camera image as a band-sequential spectral image, after checking every
/// sample: the first NaN, infinite or negative one is reported with its pixel
/// (rows counted from `row0`, the first row of a tile) and band instead of
/// being written.
pub fn camera_spectral_image(
    name: &str,
    img: &CameraImage,
    scene: &ir::Scene,
    row0: usize,
) -> Result<crate::output::image::SpectralImage, String> {
    let (w, h, nb) = (img.width, img.height, img.bands);
    let mut planar = vec![0f32; w * h * nb];
    for p in 0..w * h {
        for b in 0..nb {
            planar[b * w * h + p] = img.data[p * nb + b] as f32;
        }
    }
    if let Some(bad) = planar.iter().position(|v| !v.is_finite() || *v < 0.0) {
        let (b, p) = (bad / (w * h), bad % (w * h));
        return Err(format!(
            "camera `{name}`: pixel ({}, {}) band {} nm is {} — not written",
            p % w,
            row0 + p / w,
            scene.bands.center_nm[b],
            planar[bad]
        ));
    }
    crate::output::image::SpectralImage::new(
        w,
        h,
        scene.bands.center_nm.clone(),
        scene.bands.width_nm.clone(),
        planar,
    )
    .map_err(|e| format!("{e:?}"))
}
