//! What users read: the radiometer CSV (units in the header, plain numbers,
//! the row above the surface), params echoed in the units they were
//! written in, and the spellings and defaults people write.

fn compile(text: &str) -> shoal::Compiled {
    shoal::compile_source("t.shoal", text, None, &shoal::NoFiles, &[])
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
