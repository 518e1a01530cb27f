//! The effects plan is obeyed: for each rule, a scene that triggers it, and a
//! check — on the renderer's counters and data, not on timing — that the
//! skipped pass did not run (and, beside it, a scene where it does run).

use shoal::render::{LightField, PassRecord, RenderOptions, RenderOutput, sense, trace_light};
use shoal::scene::ir::Scene;
use shoal::scene::plan::{Pass, plan};

const SUN: &str = "sun { zenith = 30 deg irradiance = 1 W/m^2/nm }\n";
const CAM: &str = "sensor c = camera { position = (0 m, 0 m, -1 m) look_at = (0 m, 0 m, -5 m) up = (0, 1, 0) fov = 30 deg resolution = 4 x 4 }\n";
const RAD: &str = "sensor p = radiometer { depths = [1 m, 2 m] measure = [Ed, Eu] }\n";
const SCATTER: &str = "medium m { base = water.slab(a = 0.1 /m, b = 0.3 /m) }\n";
const RENDER: &str = "render { photons = 4000 quality = draft seed = 1 }\n";

fn compile(body: &str) -> Scene {
    compile_bands("bands 550 nm", body)
}

fn compile_bands(bands: &str, body: &str) -> Scene {
    let src = format!("import std.water\n{bands}\n{body}{RENDER}");
    let c = shoal::compile_source("t.shoal", &src, None, &shoal::NoFiles, &[]);
    assert!(!c.has_errors(), "{}\n{src}", c.render_diagnostics());
    c.scene.unwrap()
}

fn opts() -> RenderOptions {
    RenderOptions {
        stored_photons: Some(5000),
        lu_marches: Some(4),
        ..Default::default()
    }
}

fn run(scene: &Scene) -> (LightField, RenderOutput) {
    let o = opts();
    let lf = trace_light(scene, &o).unwrap();
    let out = sense(scene, &lf, &o, &|_| true).unwrap();
    (lf, out)
}

fn rec(out: &RenderOutput, name: Pass) -> &PassRecord {
    out.passes
        .iter()
        .find(|p| p.name == name.name())
        .unwrap_or_else(|| panic!("no pass {name}"))
}

/// Planned off, recorded as not run, no time charged.
fn assert_skipped(scene: &Scene, out: &RenderOutput, name: Pass) {
    assert!(!plan(scene).enabled(name), "{name} planned on");
    let r = rec(out, name);
    assert!(!r.enabled && !r.ran && !r.reused, "{r:?}");
    assert_eq!(r.time_s, 0.0, "{r:?}");
}

#[test]
fn no_scattering_builds_no_photon_map() {
    let scene = compile(&format!(
        "{SUN}medium m {{ base = water.slab(a = 0.1 /m, b = 0 /m) }}\n{CAM}"
    ));
    let (lf, out) = run(&scene);
    assert_skipped(&scene, &out, Pass::VolumePhotonMap);
    assert_skipped(&scene, &out, Pass::BoundaryMap);
    assert!(lf.map.is_none());
    assert_eq!(
        (out.photons_stored, out.map_shots, out.map_bytes),
        (0, 0, 0)
    );
    assert_eq!(out.budget.scattered, 0);
    // The camera still renders (transmittance and boundary terms).
    assert_eq!(out.cameras.len(), 1);

    let scene = compile(&format!("{SUN}{SCATTER}{CAM}"));
    let (lf, out) = run(&scene);
    assert!(rec(&out, Pass::VolumePhotonMap).ran);
    assert!(lf.map.is_some() && out.photons_stored > 0 && out.map_shots > 0);
}

#[test]
fn no_waves_synthesises_no_height_field() {
    let scene = compile(&format!("{SUN}{SCATTER}{RAD}"));
    let (lf, out) = run(&scene);
    assert_skipped(&scene, &out, Pass::WaveSurface);
    assert_eq!(lf.column.surface.resolved_sigma2, 0.0);

    let scene = compile(&format!(
        "{SUN}surface {{ waves = jonswap(wind = 5 m/s, fetch = 10 km) extent = 20 m x 20 m grid = 32 x 32 }}\n{SCATTER}{RAD}"
    ));
    let (lf, out) = run(&scene);
    assert!(rec(&out, Pass::WaveSurface).ran);
    assert!(lf.column.surface.resolved_sigma2 > 0.0);
}

fn count_elements(lf: &LightField) -> (usize, usize) {
    lf.lights.element_counts()
}

#[test]
fn no_sky_shoots_no_sky_photons() {
    let scene = compile(&format!("{SUN}{SCATTER}{RAD}"));
    let (lf, out) = run(&scene);
    assert_skipped(&scene, &out, Pass::SkyPhotons);
    assert_eq!(count_elements(&lf), (1, 0));

    let scene = compile(&format!(
        "{SUN}sky {{ radiance = 0.01 W/m^2/sr/nm quads = 4 x 8 }}\n{SCATTER}{RAD}"
    ));
    let (lf, out) = run(&scene);
    assert!(rec(&out, Pass::SkyPhotons).ran);
    assert_eq!(count_elements(&lf), (1, 32));
}

#[test]
fn a_sun_below_the_horizon_shoots_no_sun_photons_and_warns() {
    let scene = compile(&format!(
        "sun {{ zenith = 95 deg irradiance = 1 W/m^2/nm }}\nsky {{ radiance = 0.01 W/m^2/sr/nm quads = 4 x 8 }}\n{SCATTER}{RAD}"
    ));
    let (lf, out) = run(&scene);
    assert_skipped(&scene, &out, Pass::SunPhotons);
    assert_eq!(count_elements(&lf).0, 0);
    assert!(
        scene
            .warnings
            .iter()
            .any(|w| w.contains("below the horizon")),
        "{:?}",
        scene.warnings
    );
    // Every photon came from the sky.
    assert!(out.budget.shot > 0 && rec(&out, Pass::SkyPhotons).ran);
}

#[test]
fn a_moon_below_the_horizon_shoots_no_moon_photons_and_warns() {
    let moon = |zenith: f64| {
        compile(&format!(
            "moon {{ zenith = {zenith} deg irradiance = 1e-6 W/m^2/nm }}\nsky {{ radiance = 1e-8 W/m^2/sr/nm quads = 4 x 8 }}\n{SCATTER}{RAD}"
        ))
    };
    let scene = moon(95.0);
    let (lf, out) = run(&scene);
    assert_skipped(&scene, &out, Pass::MoonPhotons);
    assert_eq!(count_elements(&lf), (0, 32));
    assert!(
        scene
            .warnings
            .iter()
            .any(|w| w.contains("moon is below the horizon")),
        "{:?}",
        scene.warnings
    );
    let scene = moon(40.0);
    let (lf, out) = run(&scene);
    assert!(rec(&out, Pass::MoonPhotons).ran);
    assert_eq!(count_elements(&lf), (1, 32));
}

#[test]
fn a_bottom_out_of_reach_is_not_tallied_or_lit() {
    let deep = "medium m { base = water.slab(a = 1 /m, b = 1 /m) }\nbottom { depth = 100 m reflectance = 0.3 }\n";
    let scene = compile(&format!("{SUN}{deep}{CAM}"));
    let (lf, out) = run(&scene);
    assert_skipped(&scene, &out, Pass::Bottom);
    assert!(!lf.depths.contains(&100.0), "{:?}", lf.depths);
    assert!(lf.bottom_ed.iter().all(|e| *e == 0.0));
    assert_eq!(out.budget.absorbed_bottom, 0);

    let near = "medium m { base = water.slab(a = 0.1 /m, b = 0.3 /m) }\nbottom { depth = 3 m reflectance = 0.3 }\n";
    let scene = compile(&format!("{SUN}{near}{CAM}"));
    let (lf, out) = run(&scene);
    assert!(rec(&out, Pass::Bottom).ran);
    assert!(lf.depths.contains(&3.0));
    assert!(lf.bottom_ed.iter().all(|e| *e > 0.0));
    assert!(out.budget.absorbed_bottom > 0);
}

#[test]
fn no_objects_builds_no_bvh() {
    let scene = compile(&format!("{SUN}{SCATTER}{RAD}"));
    let (_, out) = run(&scene);
    assert_skipped(&scene, &out, Pass::Objects);
    assert!(rec(&out, Pass::Objects).reason.contains("no BVH"));
}

#[test]
fn only_radiometers_run_no_camera_pass() {
    let scene = compile(&format!("{SUN}{SCATTER}{RAD}"));
    let (lf, out) = run(&scene);
    assert_skipped(&scene, &out, Pass::CameraMarch);
    assert!(out.cameras.is_empty());
    // Irradiances come from the plane-crossing tallies: no map either.
    assert_skipped(&scene, &out, Pass::VolumePhotonMap);
    assert!(lf.map.is_none() && out.photons_stored == 0);
    assert_eq!(out.radiometers.len(), 1);
    assert!(rec(&out, Pass::Radiometers).ran);
}

#[test]
fn only_cameras_run_no_plane_crossing_tallies() {
    let scene = compile(&format!("{SUN}{SCATTER}{CAM}"));
    let (lf, out) = run(&scene);
    assert_skipped(&scene, &out, Pass::Radiometers);
    assert!(lf.depths.is_empty(), "{:?}", lf.depths);
    assert!(lf.p1.tally.sum.iter().all(|q| q.is_empty()));
    assert!(out.radiometers.is_empty());
    assert_eq!(out.cameras.len(), 1);

    let scene = compile(&format!("{SUN}{SCATTER}{CAM}{RAD}"));
    let (lf, _) = run(&scene);
    assert_eq!(lf.depths, vec![1.0, 2.0]);
}

#[test]
fn the_bands_simulated_are_the_bands_the_sensors_report() {
    // Every sensor reports every band of the grid (the language has no
    // per-sensor band selection yet), so all are simulated and no other.
    let scene = compile_bands(
        "bands 450 nm .. 550 nm step 50 nm",
        &format!("{SUN}{SCATTER}{RAD}"),
    );
    let p = plan(&scene);
    assert_eq!(p.bands_simulated, vec![0, 1, 2]);
    let (_, out) = run(&scene);
    assert_eq!(out.budget.shot_per_band.len(), 3);
    assert!(out.budget.shot_per_band.iter().all(|n| *n > 0));
    assert_eq!(out.radiometers[0].bands_nm.len(), 3);
}

#[test]
fn one_band_runs_no_spectral_collection() {
    let scene = compile(&format!("{SUN}{SCATTER}{CAM}"));
    let (_, out) = run(&scene);
    assert_skipped(&scene, &out, Pass::SpectralCollection);
    assert!(
        rec(&out, Pass::SpectralCollection)
            .reason
            .contains("one band")
    );

    let scene = compile_bands(
        "bands 450 nm .. 550 nm step 50 nm",
        &format!("{SUN}{SCATTER}{CAM}"),
    );
    let (_, out) = run(&scene);
    assert!(rec(&out, Pass::SpectralCollection).ran);
}

#[test]
fn the_propagation_area_is_centred_on_the_sensors() {
    let two = "sensor a = radiometer { at = (0 m, 0 m) depths = [1 m] measure = [Ed, Lu] }\nsensor b = radiometer { at = (4 m, 2 m) depths = [1 m] measure = [Ed, Lu] }\n";
    let scene = compile(&format!("{SUN}{SCATTER}{two}"));
    let p = plan(&scene);
    assert_eq!(p.propagation_area.center_m, [2.0, 1.0]);
    assert!(p.propagation_area.periodic);
    let (lf, _) = run(&scene);
    let origin = lf.map.as_ref().expect("Lu needs the map").origin();
    assert_eq!([origin.x, origin.y], [2.0, 1.0]);
}

#[test]
fn effects_not_asked_for_are_listed_off() {
    let scene = compile(&format!("{SUN}{SCATTER}{RAD}"));
    let (_, out) = run(&scene);
    for name in [
        Pass::InelasticScattering,
        Pass::Polarisation,
        Pass::Emission,
    ] {
        let r = rec(&out, name);
        assert!(
            !r.enabled && !r.ran && r.reason.starts_with("not asked for"),
            "{r:?}"
        );
    }
}

#[test]
fn without_a_cancel_flag_results_are_unchanged_by_one() {
    // The cancel checks must not perturb a render that is not cancelled.
    let scene = compile(&format!("{SUN}{SCATTER}{CAM}{RAD}"));
    let (_, a) = run(&scene);
    let o = RenderOptions {
        cancel: Some(Default::default()),
        ..opts()
    };
    let lf = trace_light(&scene, &o).unwrap();
    let b = sense(&scene, &lf, &o, &|_| true).unwrap();
    assert_eq!(a.cameras[0].1.data, b.cameras[0].1.data);
    assert_eq!(
        serde_json::to_string(&a.radiometers).unwrap(),
        serde_json::to_string(&b.radiometers).unwrap()
    );
    // And a set flag stops the render with the cancelled error, writing nothing.
    let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    let o = RenderOptions {
        cancel: Some(flag),
        ..opts()
    };
    assert_eq!(
        trace_light(&scene, &o).err().as_deref(),
        Some(shoal::render::CANCELLED)
    );
}

#[test]
fn one_band_does_no_expanded_search() {
    use glam::DVec3;
    use shoal::render::photon::StoredPhoton;
    use shoal::render::photon_map::{PhotonMap, SpectralQuery, ball_volume};
    let photons = |bands: u16| -> Vec<StoredPhoton> {
        (0..2000)
            .map(|i| {
                let f = i as f64;
                let p = DVec3::new(
                    (f * 0.618).fract(),
                    (f * 0.414).fract(),
                    -(f * 0.732).fract(),
                );
                StoredPhoton::new(p, DVec3::ZERO, -DVec3::Z, 1e-3, (i % bands as usize) as u16)
            })
            .collect()
    };
    let q = DVec3::new(0.5, 0.5, -0.5);
    let sq = SpectralQuery {
        k_core: 50,
        max_radius: 1.0,
        expansion: 1.5,
        band_kernel: 0,
    };
    let one = PhotonMap::build(&photons(1), DVec3::ZERO).unwrap();
    let mut out = [0.0];
    let st = one.estimate_spectral(q, &sq, |_| 1.0, ball_volume, &mut out);
    assert_eq!(st.n_expanded, 0, "one band ran the expanded search");
    assert!(out[0] > 0.0 && out[0] == st.core.value);
    let three = PhotonMap::build(&photons(3), DVec3::ZERO).unwrap();
    let mut out = [0.0; 3];
    let st = three.estimate_spectral(q, &sq, |_| 1.0, ball_volume, &mut out);
    assert!(st.n_expanded > 50, "{}", st.n_expanded);
}

/// Counts what a render reports to its progress sink, per stage.
#[derive(Default)]
struct Counted {
    stages: std::sync::Mutex<Vec<(String, u64, u64)>>,
}

impl shoal::render::control::Progress for Counted {
    fn begin(&self, what: &str, total: u64) {
        self.stages
            .lock()
            .unwrap()
            .push((what.to_string(), total, 0));
    }
    fn advance(&self, n: u64) {
        self.stages.lock().unwrap().last_mut().unwrap().2 += n;
    }
    fn end(&self) {}
}

/// Progress covers pass 1, the map pass and build, and each camera's rows,
/// counting exactly the work done; watching it changes no result.
#[test]
fn progress_counts_the_work_and_changes_nothing() {
    let scene = compile(&format!("{SUN}{SCATTER}{RAD}{CAM}"));
    let sink = std::sync::Arc::new(Counted::default());
    let watched = RenderOptions {
        progress: Some(shoal::render::control::ProgressSink(sink.clone())),
        ..opts()
    };
    let plain = shoal::render::render(&scene, &opts()).unwrap();
    let seen = shoal::render::render(&scene, &watched).unwrap();
    assert_eq!(
        serde_json::to_string(&plain.radiometers).unwrap(),
        serde_json::to_string(&seen.radiometers).unwrap()
    );
    assert_eq!(plain.cameras[0].1.data, seen.cameras[0].1.data);
    let stages = sink.stages.lock().unwrap().clone();
    let names: Vec<&str> = stages.iter().map(|s| s.0.as_str()).collect();
    assert_eq!(
        names,
        ["pass 1", "photon map pass", "photon map build", "camera c"],
        "{stages:?}"
    );
    for (what, total, done) in &stages {
        assert_eq!(done, total, "{what}");
    }
    assert_eq!(stages[0].1, 4000);
    assert_eq!(stages[3].1, 4);
}

/// `--quiet` leaves warnings and errors but no pass table or summary, and
/// where stderr is not a terminal no progress bar is drawn.
#[test]
fn quiet_renders_say_nothing_but_warnings() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.shoal");
    std::fs::write(
        &scene,
        format!("import std.water\nbands 550 nm\n{SUN}{SCATTER}{RAD}{RENDER}"),
    )
    .unwrap();
    let run = |extra: &[&str]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_shoal"))
            .arg("render")
            .arg(&scene)
            .arg("-o")
            .arg(dir.path().join("out"))
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let loud = run(&[]);
    assert!(loud.contains("rendered 4000 photons"), "{loud}");
    assert!(!loud.contains("ETA"), "a progress bar in a pipe: {loud}");
    let quiet = run(&["--quiet"]);
    assert!(
        !quiet.contains("rendered") && !quiet.contains("ran ("),
        "{quiet}"
    );
}
