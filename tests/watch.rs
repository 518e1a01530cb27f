//! `shoal watch` end to end: the real binary on a real file system in a
//! temporary directory, with bounded waits (every wait polls with a timeout;
//! nothing sleeps unbounded). Scenes are tiny (a few thousand photons, an
//! 8 × 8 camera) so each test takes a few seconds.

use serde_json::Value;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const LIB: &str = "let absorb = 0.1 /m\n";

const SCENE: &str = r#"import std.water
import "lib.shoal" as lib
bands 450 nm .. 550 nm step 50 nm
sun { zenith = 30 deg irradiance = 1 W/m^2/nm }
medium m { base = water.slab(a = lib.absorb, b = SCATTER) }
sensor p = radiometer { depths = [1 m, 2 m] measure = [Ed, Eu] }
sensor c = camera { position = (0 m, 0 m, -1 m) look_at = (0 m, 0 m, -5 m) up = (0, 1, 0) fov = FOV resolution = 8 x 8 }
render { photons = PHOTONS quality = draft seed = 1 }
"#;

fn scene(scatter: &str, fov: &str, photons: &str) -> String {
    SCENE
        .replace("SCATTER", scatter)
        .replace("FOV", fov)
        .replace("PHOTONS", photons)
}

/// Writes like an editor that saves by rename (temp file, then rename over).
fn save(path: &Path, text: &str) {
    let tmp = path.with_extension("tmp~");
    std::fs::write(&tmp, text).unwrap();
    std::fs::rename(&tmp, path).unwrap();
}

const WAIT: Duration = Duration::from_secs(30);

struct Watch {
    child: Child,
    stderr: Arc<Mutex<String>>,
    dir: tempfile::TempDir,
}

impl Watch {
    fn start(text: &str, extra: &[&str]) -> Watch {
        Watch::start_with(text, extra, &[])
    }

    /// [`Watch::start`] with more files beside the scene: (name, source path).
    fn start_with(text: &str, extra: &[&str], files: &[(&str, &Path)]) -> Watch {
        let dir = tempfile::tempdir().unwrap();
        for (name, from) in files {
            std::fs::copy(from, dir.path().join(name)).unwrap();
        }
        std::fs::write(dir.path().join("lib.shoal"), LIB).unwrap();
        std::fs::write(dir.path().join("scene.shoal"), text).unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_shoal"))
            .arg("watch")
            .arg(dir.path().join("scene.shoal"))
            .arg("-o")
            .arg(dir.path().join("out"))
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let stderr = Arc::new(Mutex::new(String::new()));
        let mut pipe = child.stderr.take().unwrap();
        let sink = stderr.clone();
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(n) = pipe.read(&mut buf) {
                if n == 0 {
                    break;
                }
                sink.lock()
                    .unwrap()
                    .push_str(&String::from_utf8_lossy(&buf[..n]));
            }
        });
        Watch { child, stderr, dir }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    fn log(&self) -> String {
        self.stderr.lock().unwrap().clone()
    }

    /// Polls report.json until `pred` holds.
    fn report_where(&mut self, what: &str, pred: impl Fn(&Value) -> bool) -> Value {
        let t = Instant::now();
        while t.elapsed() < WAIT {
            if let Ok(text) = std::fs::read_to_string(self.path("out/report.json"))
                && let Ok(v) = serde_json::from_str::<Value>(&text)
                && pred(&v)
            {
                return v;
            }
            if let Ok(Some(status)) = self.child.try_wait() {
                panic!(
                    "shoal watch exited ({status}) waiting for {what}:\n{}",
                    self.log()
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        panic!("timed out waiting for {what}; log:\n{}", self.log());
    }

    /// The final stage of render number `generation`.
    fn finished(&mut self, generation: u64) -> Value {
        self.report_where(&format!("generation {generation} finished"), |v| {
            v["watch"]["generation"] == generation && v["watch"]["final"] == true
        })
    }

    fn wait_log(&self, needle: &str) {
        let t = Instant::now();
        while t.elapsed() < WAIT {
            if self.log().contains(needle) {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        panic!(
            "timed out waiting for `{needle}` in the log:\n{}",
            self.log()
        );
    }

    /// Ctrl-C, then a bounded wait for a clean exit.
    fn stop(mut self) {
        let pid = self.child.id().to_string();
        let ok = Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .unwrap()
            .success();
        assert!(ok, "kill -INT failed");
        let t = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                assert!(
                    status.success(),
                    "exit {status} after Ctrl-C:\n{}",
                    self.log()
                );
                assert!(self.log().contains("stopped"), "{}", self.log());
                return;
            }
            if t.elapsed() > Duration::from_secs(10) {
                let _ = self.child.kill();
                panic!("no exit within 10 s of Ctrl-C:\n{}", self.log());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

fn pass<'a>(report: &'a Value, name: &str) -> &'a Value {
    report["passes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == name)
        .unwrap_or_else(|| panic!("no pass {name}"))
}

fn read(p: PathBuf) -> Vec<u8> {
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_sensor_edit_reuses_the_photon_map_and_renders_only_that_sensor() {
    let mut w = Watch::start(&scene("0.2 /m", "40 deg", "5000"), &[]);
    let first = w.finished(1);
    assert_eq!(first["watch"]["light_reused"], false);
    assert_eq!(pass(&first, "volume_photon_map")["ran"], true);
    let profile = read(w.path("out/p.json"));
    let image = read(w.path("out/c.exr"));

    save(&w.path("scene.shoal"), &scene("0.2 /m", "30 deg", "5000"));
    let r = w.finished(2);
    assert_eq!(r["watch"]["light_reused"], true, "{r:#}");
    assert_eq!(r["watch"]["sensors_rendered"], serde_json::json!(["c"]));
    for name in ["sun_photons", "volume_photon_map", "boundary_map"] {
        let p = pass(&r, name);
        assert_eq!(p["reused"], true, "{name}: {p}");
        assert_eq!(p["ran"], false, "{name}: {p}");
    }
    assert_eq!(pass(&r, "camera_march")["ran"], true);
    assert_eq!(pass(&r, "radiometers")["reused"], true);
    // The camera was re-rendered; the radiometer's outputs were not touched.
    assert_ne!(read(w.path("out/c.exr")), image);
    assert_eq!(read(w.path("out/p.json")), profile);
    w.wait_log("sensors changed: c");
    w.wait_log("pass 1 + photon map reused from memory");
    w.stop();
}

/// An edit of what only pass 1 tallies (a radiometer's place or depths)
/// re-runs pass 1 and keeps the photon map. Beside an object the camera
/// reads only the map, so its image is kept too; in open water it also
/// reads pass 1 (the flat bottom's irradiance), so it is re-marched.
#[test]
fn a_radiometer_edit_re_runs_pass_1_and_keeps_the_photon_map() {
    let pier = Path::new(env!("CARGO_MANIFEST_DIR")).join("lang_examples/pier.glb");
    let with_pier = |at: &str| {
        scene("0.2 /m", "40 deg", "5000")
            .replace(
                "sensor p = radiometer { depths",
                &format!("sensor p = radiometer {{ at = {at} footprint = 5 m depths"),
            )
            .replace(
                "render {",
                "object pier = mesh(\"pier.glb\", material = lambertian(0.2))\nrender {",
            )
    };
    let mut w = Watch::start_with(&with_pier("(5 m, 5 m)"), &[], &[("pier.glb", &pier)]);
    w.finished(1);
    let profile = read(w.path("out/p.json"));
    let image = read(w.path("out/c.exr"));
    save(&w.path("scene.shoal"), &with_pier("(-5 m, -5 m)"));
    let r = w.finished(2);
    assert_eq!(r["watch"]["light_reused"], false, "{r:#}");
    assert_eq!(r["watch"]["photon_map_reused"], true, "{r:#}");
    assert_eq!(pass(&r, "sun_photons")["ran"], true);
    for name in ["volume_photon_map", "surface_photon_map"] {
        let p = pass(&r, name);
        assert_eq!(
            (&p["reused"], &p["ran"]),
            (&Value::Bool(true), &Value::Bool(false)),
            "{name}: {p}"
        );
    }
    assert_eq!(r["watch"]["sensors_rendered"], serde_json::json!(["p"]));
    assert_ne!(read(w.path("out/p.json")), profile);
    assert_eq!(read(w.path("out/c.exr")), image);
    w.wait_log("photon map reused from memory");
    w.stop();

    let mut w = Watch::start(&scene("0.2 /m", "40 deg", "5000"), &[]);
    w.finished(1);
    let deeper = scene("0.2 /m", "40 deg", "5000").replace("[1 m, 2 m]", "[1 m, 3 m]");
    save(&w.path("scene.shoal"), &deeper);
    let r = w.finished(2);
    assert_eq!(r["watch"]["photon_map_reused"], true, "{r:#}");
    assert_eq!(pass(&r, "volume_photon_map")["reused"], true);
    assert_eq!(
        r["watch"]["sensors_rendered"],
        serde_json::json!(["c", "p"])
    );
    let p: Value = serde_json::from_slice(&read(w.path("out/p.json"))).unwrap();
    assert_eq!(p["depths_m"], serde_json::json!([1.0, 3.0]));
    w.stop();
}

#[test]
fn a_medium_edit_rebuilds_the_photon_map() {
    let mut w = Watch::start(&scene("0.2 /m", "40 deg", "5000"), &[]);
    w.finished(1);
    let profile = read(w.path("out/p.json"));
    save(&w.path("scene.shoal"), &scene("0.4 /m", "40 deg", "5000"));
    let r = w.finished(2);
    assert_eq!(r["watch"]["light_reused"], false, "{r:#}");
    for name in ["sun_photons", "volume_photon_map"] {
        let p = pass(&r, name);
        assert_eq!(p["ran"], true, "{name}: {p}");
        assert_eq!(p["reused"], false, "{name}: {p}");
    }
    assert_eq!(
        r["watch"]["sensors_rendered"],
        serde_json::json!(["c", "p"])
    );
    assert_ne!(read(w.path("out/p.json")), profile);
    w.wait_log("light inputs changed: medium");
    w.stop();
}

/// Every output file's bytes and modification time.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>, std::time::SystemTime)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let m = std::fs::metadata(&p).unwrap().modified().unwrap();
            (p.clone(), read(p), m)
        })
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

#[test]
fn a_broken_edit_prints_diagnostics_keeps_the_outputs_and_the_next_good_edit_renders() {
    let mut w = Watch::start(&scene("0.2 /m", "40 deg", "5000"), &[]);
    w.finished(1);
    let before = snapshot(&w.path("out"));
    assert!(before.len() >= 6, "{before:?}");

    let broken = scene("0.2 /m", "40 deg", "5000").replace("fov = 40 deg", "fov = 40 deg +");
    save(&w.path("scene.shoal"), &broken);
    w.wait_log("does not compile: keeping the last good outputs");
    // A diagnostic with its span: the file, line and column, and the source line.
    let log = w.log();
    assert!(log.contains("scene.shoal:7:"), "{log}");
    assert!(log.contains("fov = 40 deg +"), "{log}");
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(
        snapshot(&w.path("out")),
        before,
        "outputs changed after a broken edit"
    );

    save(&w.path("scene.shoal"), &scene("0.2 /m", "35 deg", "5000"));
    let r = w.finished(2);
    assert_eq!(r["watch"]["light_reused"], true);
    w.stop();
}

#[test]
fn an_edit_of_an_imported_file_re_renders() {
    let mut w = Watch::start(&scene("0.2 /m", "40 deg", "5000"), &[]);
    w.finished(1);
    w.wait_log("watching 2 file(s)");
    save(&w.path("lib.shoal"), "let absorb = 0.3 /m\n");
    let r = w.finished(2);
    assert_eq!(r["watch"]["light_reused"], false, "{r:#}");
    assert_eq!(pass(&r, "volume_photon_map")["ran"], true);
    w.wait_log("light inputs changed: medium");
    // The report hashes the imported file's new text.
    let hashes = r["input_hashes"].as_object().unwrap();
    assert!(
        hashes.keys().any(|k| k.ends_with("lib.shoal")),
        "{hashes:?}"
    );
    w.stop();
}

#[test]
fn an_edit_during_a_render_cancels_it_promptly_but_a_broken_one_does_not() {
    // Big enough that the draft stage takes seconds even on a fast machine.
    let mut w = Watch::start(&scene("0.2 /m", "40 deg", "20_000_000"), &[]);
    w.report_where("the preview", |v| v["watch"]["stage"] == "preview");
    // A broken edit, or one that changes nothing, does not stop the render.
    save(&w.path("scene.shoal"), "bands 500 nm\nsun {");
    w.wait_log("the render of the last good scene goes on");
    let mut same = scene("0.2 /m", "40 deg", "20_000_000");
    same.push_str("// a comment\n");
    save(&w.path("scene.shoal"), &same);
    w.wait_log("nothing the renderer reads changed: the render goes on");
    assert!(!w.log().contains("render cancelled"), "{}", w.log());
    save(&w.path("scene.shoal"), &scene("0.2 /m", "40 deg", "5000"));
    w.wait_log("render cancelled");
    let r = w.finished(2);
    assert_eq!(r["photons_shot"], 5000, "{r:#}");
    // Promptness is shown by events, not by a clock (a loaded 2-core machine
    // makes any wall-time bound flaky): the 20 M-photon draft was stopped
    // before it finished, so it wrote nothing and the only draft stage logged
    // is generation 2's (the stage's log line follows its report.json: wait
    // for the end of the render).
    w.wait_log("up to date");
    assert_eq!(w.log().matches("\n  draft ").count(), 1, "{}", w.log());
    w.stop();
}

#[test]
fn once_renders_every_stage_and_exits() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("lib.shoal"), LIB).unwrap();
    let f = dir.path().join("scene.shoal");
    std::fs::write(&f, scene("0.2 /m", "40 deg", "5000")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(["watch", "--once", "-o"])
        .arg(dir.path().join("out"))
        .arg(&f)
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{log}");
    assert!(log.contains("preview") && log.contains("draft"), "{log}");
    let r: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("out/report.json")).unwrap())
            .unwrap();
    assert_eq!(r["watch"]["stage"], "draft");
    assert_eq!(r["watch"]["final"], true);

    std::fs::write(&f, "bands 500 nm\nsun {").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(["watch", "--once"])
        .arg(&f)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
}

/// Benchmark (run with `cargo test --release --test watch -- --ignored --nocapture`):
/// seconds from a save to the first updated preview of `harbor.shoal` at
/// draft quality — cold start, a sensor edit and a medium edit.
#[test]
#[ignore]
fn bench_harbor_save_to_preview() {
    let harbor = std::fs::read_to_string("lang_examples/harbor.shoal").unwrap();
    let t = Instant::now();
    let mut w = Watch::start(&harbor, &["--quality", "draft"]);
    w.report_where("the first preview", |v| v["watch"]["stage"] == "preview");
    let cold = t.elapsed().as_secs_f64();
    let mut times = Vec::new();
    for (i, (what, from, to)) in [
        ("sensor edit (camera fov)", "fov = 8 deg", "fov = 9 deg"),
        ("sensor edit (camera fov)", "fov = 9 deg", "fov = 8 deg"),
        (
            "medium edit (chl)",
            "param chl = 2 mg/m^3",
            "param chl = 3 mg/m^3",
        ),
        (
            "medium edit (chl)",
            "param chl = 3 mg/m^3",
            "param chl = 2 mg/m^3",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let text = std::fs::read_to_string(w.path("scene.shoal")).unwrap();
        assert!(text.contains(from), "{from}");
        let t = Instant::now();
        save(&w.path("scene.shoal"), &text.replace(from, to));
        let g = i as u64 + 2;
        let r = w.report_where(what, |v| {
            v["watch"]["generation"] == g && v["watch"]["stage"] == "preview"
        });
        times.push((
            what,
            t.elapsed().as_secs_f64(),
            r["watch"]["light_reused"].clone(),
        ));
    }
    eprintln!("harbor.shoal, draft: process start to first preview {cold:.2} s");
    for (what, s, reused) in &times {
        eprintln!("  {what}: save to preview {s:.2} s (light field reused: {reused})");
    }
    let log = w.log();
    w.stop();
    eprintln!(
        "{}",
        log.lines()
            .filter(|l| l.contains("preview"))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

/// The harbour (a bathymetry grid and a pier) with its camera's `look_at`
/// and `fov` replaced and `extra` added to its `render` block, compiled from a copy of
/// lang_examples: its keys, propagation area side and warning codes.
fn harbor(
    dir: &Path,
    look_at: &str,
    fov: &str,
    extra: &str,
) -> (shoal::watch::keys::SceneKeys, f64, Vec<String>) {
    let ex = Path::new(env!("CARGO_MANIFEST_DIR")).join("lang_examples");
    for f in ["harbor_bathymetry.asc", "pier.glb"] {
        std::fs::copy(ex.join(f), dir.join(f)).unwrap();
    }
    let text = std::fs::read_to_string(ex.join("harbor.shoal"))
        .unwrap()
        .replace("look_at = (0 m, 0 m, 0 m)", &format!("look_at = {look_at}"))
        .replace("fov = 8 deg", &format!("fov = {fov}"));
    let path = dir.join("harbor.shoal");
    let text = text.replace("seed = 1 }", &format!("seed = 1 {extra}}}"));
    std::fs::write(&path, text).unwrap();
    let c = shoal::compile_file(&path, &[]);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    let codes = c.diagnostics.iter().map(|d| d.code.to_string()).collect();
    let scene = c.scene.unwrap();
    let plan = scene.plan();
    let side = plan.propagation_area.side_m;
    (shoal::watch::keys::keys(&scene, &plan), side, codes)
}

/// Moving or zooming the harbour's camera is a sensor edit: the
/// propagation area comes from the grid, the pier and the radiometer, not
/// from the cameras, so the light is reused. A view beyond the area is
/// warned about; `render { area = camera_views }` spreads pass 1 over it.
#[test]
fn moving_the_harbor_camera_reuses_the_light() {
    use shoal::watch::keys::{Change, classify};
    const BEYOND: &str = "shoal::camera::beyond_area";
    let d = tempfile::tempdir().unwrap();
    let (base, side, codes) = harbor(d.path(), "(0 m, 0 m, 0 m)", "8 deg", "");
    // The grid is 64 cells of 3.5 m: the area is the grid, as before.
    assert!((side - 224.0).abs() < 1e-9, "area side {side}");
    assert!(!codes.iter().any(|c| c == BEYOND), "{codes:?}");
    for (look_at, fov) in [
        ("(12 m, -9 m, 0 m)", "8 deg"),
        ("(0 m, 0 m, 0 m)", "6 deg"),
        ("(-20 m, 15 m, 0 m)", "8.5 deg"),
        ("(400 m, 0 m, 0 m)", "8 deg"),
    ] {
        let (k, s, _) = harbor(d.path(), look_at, fov, "");
        assert_eq!(s, side, "look_at {look_at} fov {fov}");
        match classify(Some(&base), &k) {
            Change::Sensors(names) => assert_eq!(names, vec!["aerial".to_string()]),
            other => panic!("look_at {look_at} fov {fov}: {other:?}"),
        }
    }
    let (_, _, codes) = harbor(d.path(), "(400 m, 0 m, 0 m)", "8 deg", "");
    assert!(codes.iter().any(|c| c == BEYOND), "{codes:?}");
    // Covering the views: the area grows to the far view, without a warning.
    let views = "area = camera_views ";
    let (_, s, codes) = harbor(d.path(), "(400 m, 0 m, 0 m)", "8 deg", views);
    assert!(s > 500.0, "area side {s}");
    assert!(!codes.iter().any(|c| c == BEYOND), "{codes:?}");
    let (_, s, _) = harbor(d.path(), "(0 m, 0 m, 0 m)", "8 deg", views);
    assert_eq!(s, side, "the base view lies inside the grid");
}
