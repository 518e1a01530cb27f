//! What users read: the radiometer CSV (units in the header, plain numbers,
//! the row above the surface), params echoed in the units they were
//! written in, and the spellings and defaults people write.

fn compile(text: &str) -> shoal::Compiled {
    shoal::compile_source("t.shoal", text, None, &shoal::NoFiles, &[])
}

/// Writes `text` to `dir/s.shoal` and renders it with the CLI into `out`
/// (quietly), which must succeed.
fn render_cli(dir: &std::path::Path, text: &str, out: &std::path::Path) {
    let path = dir.join("s.shoal");
    std::fs::write(&path, text).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(["render", path.to_str().unwrap(), "--quiet", "-o"])
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

const SLAB: &str = "import std.water\nbands [450 nm, 550 nm]\n\
    sun { zenith = 30 deg irradiance = 1 W/m^2/nm }\n\
    medium m { base = water.slab(a = A, b = 0.2 /m) }\n\
    sensor p = radiometer { depths = [0 m, 2 m] measure = [Ed, Eu, Kd, Rrs] }\n\
    render { photons = 20000 quality = draft seed = 1 }\n";

/// The CSV has a `where` column, each column's unit in its header, one
/// row per band just above the surface, and numbers that read back as the
/// JSON's values, in plain decimal near 1 and never as `1.5e0`.
#[test]
fn radiometer_csv_has_units_plain_numbers_and_the_surface_row() {
    let c = compile(&SLAB.replace("A", "0.1 /m"));
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    let scene = c.scene.unwrap();
    let out = shoal::render::render(&scene, &Default::default()).unwrap();
    let r = &out.radiometers[0];
    let csv = r.to_csv();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&head[..3], ["where", "depth_m [m]", "band_nm [nm]"]);
    for col in [
        "Ed [W m^-2 nm^-1]",
        "Kd [m^-1]",
        "Rrs [sr^-1]",
        "Ed_stderr [W m^-2 nm^-1]",
    ] {
        assert!(head.contains(&col), "{col} not in {head:?}");
    }
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2 * 2 + 2, "{csv}");
    let col = |name: &str| {
        head.iter()
            .position(|h| h.starts_with(&format!("{name} [")))
            .unwrap()
    };
    // In water: Ed at 2 m, 550 nm reads back exactly.
    let row = rows
        .iter()
        .find(|r| r[0] == "in_water" && r[1] == "2" && r[2] == "550")
        .unwrap();
    let ed: f64 = row[col("Ed")].parse().unwrap();
    assert_eq!(ed, r.quantities["Ed"][1][1]);
    // Above the surface: Rrs there, no depth, and no in-water-only value.
    let above = rows
        .iter()
        .find(|r| r[0] == "above_surface" && r[2] == "450")
        .unwrap();
    assert_eq!(above[1], "");
    let rrs: f64 = above[col("Rrs")].parse().unwrap();
    assert_eq!(rrs, r.above_surface["Rrs"][0]);
    assert_eq!(above[col("Kd")], "");
    assert!(!csv.contains("e0,") && !csv.contains("e0\n"), "{csv}");
    for x in [0.0123, 550.0, 1.5e-7, 2.5e9, 0.0] {
        let s = shoal::render::sensors::radiometer::csv_number(x);
        assert_eq!(s.parse::<f64>().unwrap(), x);
        assert!(!s.ends_with("e0"), "{s}");
    }
    assert_eq!(
        shoal::render::sensors::radiometer::csv_number(0.0123),
        "0.0123"
    );
}

/// A param is echoed in the report in the unit its default was written
/// in, whatever unit `--set` used.
#[test]
fn params_are_echoed_in_the_units_they_were_written_in() {
    let text = SLAB.replace("A", "0.1 /m") + "param chl = 2 mg/m^3\nparam t = 20 degC\n";
    let c = compile(&text);
    let params = &c.scene.as_ref().unwrap().params;
    assert_eq!(params["chl"], "2 mg/m^3");
    assert_eq!(params["t"], "20 degC");
    let c = shoal::compile_source(
        "t.shoal",
        &text,
        None,
        &shoal::NoFiles,
        &[("chl".into(), "0.003 g/m^3".into())],
    );
    assert_eq!(c.scene.unwrap().params["chl"], "3 mg/m^3");
}

/// `mg m^-3` and `mg·m^-3` are `mg/m^3`; `m3` gets `m^3` as its fix.
#[test]
fn units_as_commonly_written() {
    let a = |unit: &str| {
        let c = compile(&SLAB.replace("A", &format!("0.1 /m * (4 {unit}) / (4 mg/m^3)")));
        assert!(!c.has_errors(), "{unit}: {}", c.render_diagnostics());
        c.scene.unwrap().medium.slabs[0].a[0]
    };
    assert_eq!(a("mg m^-3"), a("mg/m^3"));
    assert_eq!(a("mg·m^-3"), a("mg/m^3"));
    for wrong in ["4 mg/m3", "4 m3"] {
        let c = compile(&SLAB.replace("A", &format!("0.1 /m * ({wrong}) / (4 mg/m^3)")));
        let shown = c.render_diagnostics();
        assert!(
            c.has_errors() && shown.contains("`m^3`"),
            "{wrong}: {shown}"
        );
    }
    // A field after a quantity is not taken for a unit factor.
    let c = compile(&SLAB.replace("A", "0.1 /m").replace(
        "sun { zenith = 30 deg irradiance = 1 W/m^2/nm }",
        "sun { irradiance = 1 W/m^2/nm zenith = 30 deg }",
    ));
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
}

/// A camera looking straight down needs no `up`: north-up, and said so.
#[test]
fn a_nadir_camera_without_up_is_north_up() {
    let cam = "sensor c = camera { position = (0 m, 0 m, 100 m) look_at = (0 m, 0 m, 0 m) fov = 20 deg resolution = 4 x 4 }\n";
    let c = compile(&(SLAB.replace("A", "0.1 /m") + cam));
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    assert!(
        c.diagnostics
            .iter()
            .any(|d| d.code == "shoal::camera::north_up")
    );
    let scene = c.scene.unwrap();
    let shoal::scene::ir::Sensor::Camera { up, .. } = &scene.sensors[1] else {
        panic!("not a camera");
    };
    assert_eq!(*up, [0.0, 1.0, 0.0]);
    // With an `up` the camera takes it, and nothing is said.
    let c = compile(&(SLAB.replace("A", "0.1 /m") + &cam.replace("fov", "up = (1, 0, 0) fov")));
    assert!(
        !c.diagnostics
            .iter()
            .any(|d| d.code == "shoal::camera::north_up")
    );
}

/// The ENVI header of a nadir camera maps its pixels onto the sea surface:
/// a sunlit plate 30 m square, east and north of the camera, lights exactly
/// the pixels whose centres `map info` puts over it (dark, clear water
/// around it: a pure absorber, no sky). Pixels whose centre lies within
/// 1.75 m of its edge are not judged: half a 2.5 m pixel overlaps it, and
/// its top is 1.2 m up (1.2 % parallax from 100 m, 0.3 m at the edge). A
/// tilted camera gets no `map info`; every image names its default bands
/// and its ignore value.
#[test]
fn a_nadir_camera_has_map_info_that_puts_the_plate_where_it_is() {
    use shoal::render::geometry::glb_writer::{GltfBuilder, NodeTransform, TRIANGLES, box_mesh};
    let dir = tempfile::tempdir().unwrap();
    let mut b = GltfBuilder::new();
    let (p, i) = box_mesh([-15.0, 1.0, -15.0], [15.0, 1.2, 15.0]);
    let m = b.mesh("plate", &p, Some(&i), TRIANGLES);
    let n = b.node("plate", Some(m), NodeTransform::Identity, vec![]);
    b.root(n);
    std::fs::write(dir.path().join("plate.glb"), b.to_glb()).unwrap();
    let (cx, cy, plate) = (30.0, 10.0, [40.0, 20.0]);
    let scene = |look: &str| {
        format!(
            "import std.water\nbands [450 nm, 550 nm, 650 nm]\n\
             sun {{ zenith = 20 deg irradiance = 1 W/m^2/nm }}\n\
             medium m {{ base = water.slab(a = 0.5 /m, b = 0 /m) }}\n\
             object plate = mesh(\"plate.glb\", material = lambertian(0.8), position = ({} m, {} m, 0 m))\n\
             sensor c = camera {{ position = ({cx} m, {cy} m, 100 m) look_at = {look} up = (0, 1, 0) fov = 43.6028 deg resolution = 32 x 32 }}\n\
             render {{ photons = 20000 quality = draft seed = 1 }}\n",
            plate[0], plate[1]
        )
    };
    let run = |text: String, out: &str| {
        render_cli(dir.path(), &text, &dir.path().join(out));
        std::fs::read_to_string(dir.path().join(out).join("c.hdr")).unwrap()
    };
    let hdr = run(scene(&format!("({cx} m, {cy} m, 0 m)")), "nadir");
    let field = |key: &str| -> String {
        let at = hdr
            .find(&format!("{key} = {{"))
            .unwrap_or_else(|| panic!("no {key}:\n{hdr}"));
        let rest = &hdr[at + key.len() + 4..];
        rest[..rest.find('}').unwrap()].to_string()
    };
    assert_eq!(field("default bands"), "3, 2, 1");
    assert!(hdr.contains("data ignore value = -9999"), "{hdr}");
    let info: Vec<String> = field("map info")
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let num = |k: usize| info[k].parse::<f64>().unwrap();
    let (x0, y0, px, py) = (num(3), num(4), num(5), num(6));
    assert!(
        (px - 2.5).abs() < 1e-3 && (py - 2.5).abs() < 1e-3,
        "{info:?}"
    );
    // Band 2 (550 nm) of the BSQ float32 data.
    let img = std::fs::read(dir.path().join("nadir/c.img")).unwrap();
    let at = |x: usize, y: usize| {
        let k = (32 * 32 + y * 32 + x) * 4;
        f32::from_le_bytes(img[k..k + 4].try_into().unwrap())
    };
    let mask: String = (0..32)
        .map(|y| {
            (0..32)
                .map(|x| if at(x, y) > 0.1 { '#' } else { '.' })
                .collect::<String>()
                + "\n"
        })
        .collect();
    let (mut lit, mut dark) = (0, 0);
    for y in 0..32 {
        for x in 0..32 {
            let e = x0 + (x as f64 + 0.5) * px;
            let n = y0 - (y as f64 + 0.5) * py;
            let inside = ((e - plate[0]).abs() - 15.0).max((n - plate[1]).abs() - 15.0);
            if inside.abs() < 1.75 {
                continue;
            }
            let v = at(x, y);
            if inside < 0.0 {
                assert!(
                    v > 0.1,
                    "pixel ({x}, {y}) at ({e}, {n}) on the plate reads {v}:\n{mask}"
                );
                lit += 1;
            } else {
                assert!(
                    v < 0.01,
                    "pixel ({x}, {y}) at ({e}, {n}) off the plate reads {v}:\n{mask}"
                );
                dark += 1;
            }
        }
    }
    assert!(lit >= 100 && dark > 300, "{lit} lit, {dark} dark");
    let tilted = run(scene(&format!("({} m, {cy} m, 0 m)", cx + 20.0)), "tilted");
    assert!(!tilted.contains("map info"), "{tilted}");
}

/// nLw = Rrs·F0 with F0 the band mean of the stdlib's extraterrestrial
/// spectrum: F0 is what a sun given that spectrum gets for the same bands,
/// lies near the known 1.8–1.9 W m⁻² nm⁻¹ at 550 nm, and is absent for a
/// band beyond the table (1100 nm), where nLw is then not given.
#[test]
fn nlw_is_rrs_times_the_band_mean_solar_irradiance() {
    let text = SLAB
        .replace("A", "0.1 /m")
        .replace(
            "irradiance = 1 W/m^2/nm",
            "irradiance = std.solar.extraterrestrial",
        )
        .replace("import std.water", "import std.water\nimport std.solar");
    let c = compile(&text);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    let scene = c.scene.unwrap();
    let sun = scene.sun().unwrap();
    for (b, f0) in scene.bands.solar_f0.iter().enumerate() {
        let f0 = f0.expect("F0 inside 300–1000 nm");
        assert!(
            (f0 / sun.irradiance[b] - 1.0).abs() < 1e-12,
            "{f0} vs {}",
            sun.irradiance[b]
        );
    }
    let f550 = scene.bands.solar_f0[1].unwrap();
    assert!((1.8..1.95).contains(&f550), "F0(550 nm) = {f550}");
    let out = shoal::render::render(&scene, &Default::default()).unwrap();
    let a = &out.radiometers[0].above_surface;
    for (b, f0) in scene.bands.solar_f0.iter().enumerate() {
        let want = a["Rrs"][b] * f0.unwrap();
        assert!(a["Rrs"][b] > 0.0 && (a["nLw"][b] / want - 1.0).abs() < 1e-12);
    }
    let far = compile(
        &SLAB
            .replace("A", "0.1 /m")
            .replace("[450 nm, 550 nm]", "1100 nm"),
    );
    let scene = far.scene.unwrap();
    assert_eq!(scene.bands.solar_f0, [None]);
    let out = shoal::render::render(&scene, &Default::default()).unwrap();
    assert!(!out.radiometers[0].above_surface.contains_key("nLw"));
}

/// `render --json` writes only JSON lines on stdout: a `begin` for pass 1,
/// `end`s, and last the `result` with the run report (its outputs listed);
/// a scene that does not compile ends with an `error` line and exit 1.
#[test]
fn render_json_streams_progress_and_the_result() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.shoal");
    std::fs::write(&path, SLAB.replace("A", "0.1 /m")).unwrap();
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_shoal"))
            .args(["render", path.to_str().unwrap(), "--json", "-o"])
            .arg(dir.path().join("out"))
            .args(extra)
            .output()
            .unwrap()
    };
    let o = run(&[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let lines: Vec<serde_json::Value> = String::from_utf8(o.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l:?}: {e}")))
        .collect();
    assert!(
        lines
            .iter()
            .any(|l| l["event"] == "begin" && l["stage"] == "pass 1"),
        "{lines:?}"
    );
    assert!(lines.iter().any(|l| l["event"] == "end"));
    let last = lines.last().unwrap();
    assert_eq!(last["event"], "result", "{last}");
    assert!(
        last["report"]["outputs"]
            .as_object()
            .unwrap()
            .contains_key("p.json"),
        "{last}"
    );
    std::fs::write(&path, "bands 550 nm\nsun { zenith = oops }\n").unwrap();
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(1));
    let text = String::from_utf8(o.stdout).unwrap();
    let last: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert_eq!(
        (last["event"].as_str(), last["exit_code"].as_i64()),
        (Some("error"), Some(1))
    );
}

/// A spectral response: each sensor band's weights over the simulated bands
/// sum to 1, so a flat spectrum reads its flat value in every sensor band
/// (Ed just above the surface is E cos θs in every simulated band here);
/// a Gaussian on a fine grid has its centre as its mean wavelength; curves
/// from a table keep the columns' names; a camera writes its sensor bands
/// as `NAME.response.*` with those names in the ENVI header.
#[test]
fn a_flat_spectrum_through_any_response_reads_flat() {
    let head = "import std.water\nbands 400 nm .. 700 nm step 2 nm\n\
        sun { zenith = 30 deg irradiance = 1 W/m^2/nm }\n\
        medium m { base = water.slab(a = 0.1 /m, b = 0.2 /m) }\n\
        table srf(wavelength: nm) -> (blue: 1, red: 1) { 400 0 0  440 1 0  480 0 0  600 0 0  640 0 2  680 0 0  699 0 0 }\n";
    let responses = [
        "gaussian { centres = [443 nm, 490 nm, 560 nm, 665 nm] fwhm = [20 nm, 65 nm, 35 nm, 30 nm] }",
        "gaussian { centres = [450 nm, 451 nm] fwhm = 3 nm }",
        "[srf.blue, srf.red]",
        "gaussian { centres = 410 nm .. 690 nm step 10 nm fwhm = 5 nm }",
        "std.sensors.sentinel2_msi_visible",
        "std.sensors.landsat8_oli_visible",
    ];
    for resp in responses {
        let text = format!(
            "{head}sensor p = radiometer {{ depths = [0 m, 2 m] measure = [Ed, Rrs] response = {resp} }}\n\
             render {{ photons = 20000 quality = draft seed = 1 }}\n"
        );
        let c = compile(&text);
        assert!(!c.has_errors(), "{resp}: {}", c.render_diagnostics());
        let scene = c.scene.unwrap();
        let r = scene.sensors[0].response().unwrap().clone();
        for b in &r.bands {
            let sum: f64 = b.weights.iter().sum();
            assert!(
                (sum - 1.0).abs() < 1e-12,
                "{resp}: {} sums to {sum}",
                b.name
            );
        }
        let out = shoal::render::render(&scene, &Default::default()).unwrap();
        let sb = out.radiometers[0].sensor_bands.as_ref().unwrap();
        let flat = 30f64.to_radians().cos();
        for (k, ed) in sb.above_surface["Ed"].iter().enumerate() {
            assert!((ed / flat - 1.0).abs() < 1e-12, "{resp}: band {k} Ed {ed}");
        }
        assert_eq!(sb.quantities["Ed"].len(), 2);
        assert!(sb.above_surface["Rrs"].iter().all(|x| *x > 0.0));
    }
    let c = compile(&format!(
        "{head}sensor p = radiometer {{ depths = [0 m] response = {} }}\n",
        responses[0]
    ));
    let scene = c.scene.unwrap();
    let r = scene.sensors[0].response().unwrap();
    assert_eq!(r.bands[2].name, "560nm");
    assert!(
        (r.bands[2].center_nm - 560.0).abs() < 0.05,
        "{}",
        r.bands[2].center_nm
    );
    assert_eq!(r.bands[1].width_nm, 65.0);
    // A hyperspectral imager by a range of centres; an instrument by name,
    // with its band names and a warning that it is an approximation.
    let c = compile(&format!(
        "{head}sensor p = radiometer {{ depths = [0 m] response = {} }}\n",
        responses[3]
    ));
    assert_eq!(
        c.scene.unwrap().sensors[0].response().unwrap().bands.len(),
        29
    );
    let c = compile(&format!(
        "{head}import std.sensors\nsensor p = radiometer {{ depths = [0 m] response = sensors.sentinel2_msi_visible }}\n"
    ));
    assert!(
        c.diagnostics.iter().any(|d| !d.is_error()
            && d.code == "shoal::response::approximation"
            && d.message.contains("Sentinel-2 MSI")),
        "{}",
        c.render_diagnostics()
    );
    let r = c.scene.unwrap().sensors[0].response().unwrap().clone();
    let names: Vec<&str> = r.bands.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["B1", "B2", "B3", "B4"]);
    assert_eq!(r.bands[1].width_nm, 65.0);
    let c = compile(&format!(
        "{head}sensor p = radiometer {{ depths = [0 m] response = [srf.blue, srf.red] }}\n"
    ));
    let r = c.scene.unwrap().sensors[0].response().unwrap().clone();
    assert_eq!(
        (r.bands[0].name.as_str(), r.bands[1].name.as_str()),
        ("blue", "red")
    );
    assert!(
        (r.bands[0].center_nm - 440.0).abs() < 0.5 && (r.bands[1].center_nm - 640.0).abs() < 0.5
    );
    // A triangle 80 nm wide at the base has an equivalent width of 40 nm.
    assert!(
        (r.bands[0].width_nm - 40.0).abs() < 1.0,
        "{}",
        r.bands[0].width_nm
    );
}

#[test]
fn response_mistakes_are_diagnostics() {
    let head = "import std.water\nbands 400 nm .. 700 nm step 10 nm\n\
        sun { zenith = 30 deg irradiance = 1 W/m^2/nm }\n\
        medium m { base = water.slab(a = 0.1 /m, b = 0.2 /m) }\n";
    for (resp, says) in [
        (
            "gaussian { centres = [900 nm] fwhm = 10 nm }",
            "does not overlap the simulated bands",
        ),
        (
            "gaussian { centres = [712 nm] fwhm = 10 nm }",
            "lies mostly outside the simulated bands: 5.0 %",
        ),
        (
            "gaussian { centres = [443 nm, 560 nm] fwhm = [10 nm, 20 nm, 30 nm] }",
            "2 centres but 3 widths",
        ),
        (
            "gaussian { centres = [443 nm] }",
            "needs `centres` and `fwhm`",
        ),
        (
            "gaussian { centres = [443 nm] fwhm = 2 m/s }",
            "are wavelengths",
        ),
        ("42", "`response` is `gaussian { .. }` or a list"),
        (
            "gaussian { centres = [443 nm, 560 nm] fwhm = 10 nm names = [\"B1\"] }",
            "2 centres but 1 names",
        ),
        (
            "gaussian { centres = [443 nm, 560 nm] fwhm = 10 nm names = [\"B1\", \"B1\"] }",
            "`B1` is given twice",
        ),
        (
            "gaussian { centres = [443 nm] fwhm = 10 nm names = [1 m] }",
            "a list of texts",
        ),
        (
            "std.sensors.sentinel2_msi",
            "response band `B6` lies mostly outside the simulated bands",
        ),
        ("[1 m]", "a response curve is a spectrum"),
    ] {
        let c = compile(&format!(
            "{head}sensor p = radiometer {{ depths = [0 m] response = {resp} }}\n"
        ));
        assert!(
            c.diagnostics
                .iter()
                .any(|d| d.is_error() && d.message.contains(says)),
            "{resp}: {}",
            c.render_diagnostics()
        );
    }
    // Three quarters inside: a warning, and the band is kept.
    let c = compile(&format!(
        "{head}sensor p = radiometer {{ depths = [0 m] response = gaussian {{ centres = [702 nm] fwhm = 10 nm }} }}\n"
    ));
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    assert!(
        c.diagnostics
            .iter()
            .any(|d| d.code == "shoal::response::partial"
                && d.message.contains("only 76.0 % of response band `702nm`")),
        "{}",
        c.render_diagnostics()
    );
}

#[test]
fn a_camera_with_a_response_writes_its_sensor_bands() {
    let dir = tempfile::tempdir().unwrap();
    let text = "import std.water\nbands 400 nm .. 700 nm step 10 nm\n\
        sun { zenith = 30 deg irradiance = 1 W/m^2/nm }\n\
        medium m { base = water.slab(a = 0.1 /m, b = 0.2 /m) }\n\
        sensor c = camera { position = (0 m, 0 m, -1 m) look_at = (0 m, 0 m, -5 m) up = (0, 1, 0) fov = 30 deg resolution = 4 x 4 \
          response = gaussian { centres = [490 nm, 560 nm, 665 nm] fwhm = 30 nm } }\n\
        render { photons = 20000 quality = draft seed = 1 }\n";
    render_cli(dir.path(), text, &dir.path().join("out"));
    let hdr = std::fs::read_to_string(dir.path().join("out/c.response.hdr")).unwrap();
    assert!(hdr.contains("bands = 3"), "{hdr}");
    assert!(hdr.contains("band names = {490nm, 560nm, 665nm}"), "{hdr}");
    let img = std::fs::read(dir.path().join("out/c.response.img")).unwrap();
    assert_eq!(img.len(), 4 * 4 * 3 * 4);
    let (back, _) = shoal::output::exr::read_exr(&dir.path().join("out/c.response.exr")).unwrap();
    assert_eq!(back.bands(), 3);
    let full = shoal::output::exr::read_exr(&dir.path().join("out/c.exr"))
        .unwrap()
        .0;
    // The 560 nm band (FWHM 30 nm) is a weighted mean of the simulated
    // bands around it: within their range over 520–600 nm.
    let near: Vec<f32> = (12..=20).map(|b| full.band(b)[5]).collect();
    let lo = near.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = near.iter().copied().fold(0.0, f32::max);
    let v = back.band(1)[5];
    assert!(v > 0.0 && v >= lo && v <= hi, "{v} outside [{lo}, {hi}]");
    let report = std::fs::read_to_string(dir.path().join("out/report.json")).unwrap();
    assert!(report.contains("c.response.exr"), "{report}");
}

/// Radiometer and camera NetCDF files read back (with the crate's own
/// reader) as what the JSON and the EXR hold, with CF attributes; where
/// Python's xarray is installed it opens them too (CI installs it and sets
/// SHOAL_REQUIRE_XARRAY, so there the check cannot be skipped).
#[test]
fn netcdf_files_round_trip_and_open_in_xarray() {
    let dir = tempfile::tempdir().unwrap();
    let cam = "sensor c = camera { position = (0 m, 0 m, -1 m) look_at = (0 m, 0 m, -5 m) up = (0, 1, 0) fov = 30 deg resolution = 5 x 3 }\n";
    let out = dir.path().join("out");
    render_cli(dir.path(), &(SLAB.replace("A", "0.1 /m") + cam), &out);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("p.json")).unwrap()).unwrap();
    let mut nc = netcdf3::FileReader::open(out.join("p.nc")).unwrap();
    {
        let ds = nc.data_set();
        assert_eq!(
            ds.get_global_attr_as_string("Conventions").as_deref(),
            Some("CF-1.8")
        );
        assert_eq!(
            (ds.dim_size("depth"), ds.dim_size("wavelength")),
            (Some(2), Some(2))
        );
        assert_eq!(
            ds.get_var_attr_as_string("Ed", "units").as_deref(),
            Some("W m-2 nm-1")
        );
        assert_eq!(
            ds.get_var_attr_as_string("depth", "positive").as_deref(),
            Some("down")
        );
    }
    let ed = nc.read_var("Ed").unwrap().get_f64_into().unwrap();
    let want: Vec<f64> = json["quantities"]["Ed"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|row| row.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()))
        .collect();
    // serde_json reads decimals to within an ulp, not exactly.
    assert_eq!(ed.len(), want.len());
    for (a, b) in ed.iter().zip(&want) {
        assert!((a - b).abs() <= 1e-15 * b.abs(), "{a} vs {b}");
    }
    let rrs = nc
        .read_var("Rrs_above_surface")
        .unwrap()
        .get_f64_into()
        .unwrap();
    let want_rrs = json["above_surface"]["Rrs"][1].as_f64().unwrap();
    assert!((rrs[1] - want_rrs).abs() <= 1e-15 * want_rrs);
    let mut cnc = netcdf3::FileReader::open(out.join("c.nc")).unwrap();
    let rad = cnc.read_var("radiance").unwrap().get_f32_into().unwrap();
    let (img, _) = shoal::output::exr::read_exr(&out.join("c.exr")).unwrap();
    assert_eq!(rad, img.data());
    let report = std::fs::read_to_string(out.join("report.json")).unwrap();
    assert!(
        report.contains("\"p.nc\"") && report.contains("\"c.nc\""),
        "{report}"
    );

    let script = format!(
        "import xarray as xr\nd = xr.open_dataset({:?})\nprint(float(d.Ed.isel(depth=1, wavelength=0)), d.Ed.attrs['units'])\nc = xr.open_dataset({:?})\nprint(c.radiance.shape)\n",
        out.join("p.nc").display().to_string(),
        out.join("c.nc").display().to_string()
    );
    let py = std::process::Command::new("python3")
        .args(["-c", &script])
        .output();
    let required = std::env::var_os("SHOAL_REQUIRE_XARRAY").is_some();
    match py {
        Ok(o) if o.status.success() => {
            let text = String::from_utf8_lossy(&o.stdout);
            let mut lines = text.lines();
            let first = lines.next().unwrap();
            let v: f64 = first.split_whitespace().next().unwrap().parse().unwrap();
            assert!((v - want[2]).abs() <= 1e-12 * want[2], "{text}");
            assert!(first.ends_with("W m-2 nm-1"), "{text}");
            assert_eq!(lines.next(), Some("(2, 3, 5)"), "{text}");
        }
        other => {
            let why = match other {
                Ok(o) => String::from_utf8_lossy(&o.stderr).into_owned(),
                Err(e) => e.to_string(),
            };
            assert!(!required, "xarray is required here but failed: {why}");
            eprintln!(
                "skipped: xarray check (python3 with xarray not available: {})",
                why.lines().last().unwrap_or("")
            );
        }
    }
}

/// The detector model: photoelectrons N = L Δλ A Ω t QE λ/(hc) at the
/// image centre (a hand calculation for 1 W m⁻² sr⁻¹ nm⁻¹ at 500 nm), the
/// cos³ fall-off off axis, SNR = N/√(N + σ²) with its shot- and
/// read-noise limits; a camera with a `detector` writes `NAME.snr.*`.
#[test]
fn detector_noise_follows_the_photon_count() {
    use shoal::output::image::SpectralImage;
    use shoal::output::noise::{electrons, snr};
    use shoal::scene::ir::Detector;
    let mut si = SpectralImage::zeros(101, 101, vec![500.0], vec![10.0]).unwrap();
    for y in 0..101 {
        for x in 0..101 {
            si.set(x, y, 0, 1.0);
        }
    }
    let det = Detector {
        aperture_m: 0.01,
        exposure_s: 1e-3,
        qe: vec![0.5],
        read_noise_e: 20.0,
    };
    let fov: f64 = 20.0;
    let n = electrons(&si, &det, fov);
    // By hand: photons per joule at 500 nm, pupil area, pixel solid angle.
    let per_joule = 500e-9 / (6.62607015e-34 * 2.99792458e8);
    let pixel = 2.0 * (fov.to_radians() / 2.0).tan() / 101.0;
    let want = 1.0
        * 10.0
        * (std::f64::consts::PI * 0.01f64.powi(2) / 4.0)
        * pixel
        * pixel
        * 1e-3
        * 0.5
        * per_joule;
    let centre = n[50 * 101 + 50];
    assert!((centre / want - 1.0).abs() < 1e-9, "{centre} vs {want}");
    // A corner pixel sees less: cos³ of its off-axis angle.
    let t = (fov.to_radians() / 2.0).tan() * (100.0 / 101.0);
    let cos = 1.0 / (1.0 + 2.0 * t * t).sqrt();
    assert!(
        (n[0] / centre - cos.powi(3)).abs() < 1e-9,
        "{} vs {}",
        n[0] / centre,
        cos.powi(3)
    );
    // Limits: shot-noise bound √N, read-noise bound N/σ.
    assert!((snr(1e8, 20.0) / 1e4 - 1.0).abs() < 1e-5);
    assert!((snr(2.0, 1000.0) - 2.0 / 1000.0).abs() < 1e-8);
    assert_eq!(snr(0.0, 5.0), 0.0);

    let dir = tempfile::tempdir().unwrap();
    let cam = "sensor c = camera { position = (0 m, 0 m, -1 m) look_at = (0 m, 0 m, -5 m) up = (0, 1, 0) fov = 30 deg resolution = 4 x 4 \
        detector = detector { aperture = 2 cm exposure = 5 ms qe = 0.6 read_noise = 12 } }\n";
    render_cli(
        dir.path(),
        &(SLAB.replace("A", "0.1 /m") + cam),
        &dir.path().join("out"),
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/c.snr.json")).unwrap())
            .unwrap();
    let bands = s["bands"].as_array().unwrap();
    assert_eq!(bands.len(), 2);
    for b in bands {
        let (e, q) = (
            b["median_electrons"].as_f64().unwrap(),
            b["median_snr"].as_f64().unwrap(),
        );
        assert!(
            e > 0.0 && (q - e / (e + 144.0).sqrt()).abs() < 1e-9 * q,
            "{b}"
        );
    }
    assert!(dir.path().join("out/c.snr.hdr").exists() && dir.path().join("out/c.snr.img").exists());
    let bad = SLAB.replace("A", "0.1 /m") + &cam.replace("qe = 0.6", "qe = 1.5");
    let c = compile(&bad);
    assert!(
        c.diagnostics
            .iter()
            .any(|d| d.is_error() && d.message.contains("quantum efficiency")),
        "{}",
        c.render_diagnostics()
    );
}
