//! Scenes that vary across the water: a bathymetry grid and mesh objects.
//! Each test compares with an independent result (a flat-bottom run, an
//! analytic pure-absorber solution, or an open-water reference) within
//! multiples of the estimators' standard errors. Fixed seeds.

mod common;

use shoal::render::geometry::glb_writer::{GltfBuilder, NodeTransform, TRIANGLES, box_mesh};
use shoal::render::{RenderOptions, RenderOutput, render};
use std::path::Path;

fn compile_in(dir: &Path, src: &str) -> shoal::scene::ir::Scene {
    let p = dir.join("scene.shoal");
    std::fs::write(&p, src).unwrap();
    let c = shoal::compile_file(&p, &[]);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    c.scene.unwrap()
}

fn run(scene: &shoal::scene::ir::Scene, photons: u64) -> RenderOutput {
    render(
        scene,
        &RenderOptions {
            photons: Some(photons),
            ..RenderOptions::default()
        },
    )
    .unwrap()
}

/// (value, stderr) of quantity `q` at depth index `d`, band 0, for sensor `name`.
fn get(out: &RenderOutput, name: &str, q: &str, d: usize) -> (f64, f64) {
    let r = out.radiometers.iter().find(|r| r.sensor == name).unwrap();
    (r.quantities[q][d][0], r.stderr[q][d][0])
}

/// An ESRI ASCII grid of `nx` × `ny` cells of `cell` m, lower-left corner at
/// (x0, y0), depth from `f(column, row-from-south)`.
fn grid(
    nx: usize,
    ny: usize,
    cell: f64,
    x0: f64,
    y0: f64,
    f: impl Fn(usize, usize) -> f64,
) -> String {
    let mut s =
        format!("ncols {nx}\nnrows {ny}\nxllcorner {x0}\nyllcorner {y0}\ncellsize {cell}\n");
    for j in (0..ny).rev() {
        let row: Vec<String> = (0..nx).map(|i| format!("{}", f(i, j))).collect();
        s.push_str(&row.join(" "));
        s.push('\n');
    }
    s
}

/// Writes `plate.glb` into `dir`: a 30 m × 30 m plate 0.2 m thick, 1.0–1.2 m
/// above the water (glTF is y-up).
fn write_plate(dir: &Path) {
    let mut b = GltfBuilder::new();
    let (p, i) = box_mesh([-15.0, 1.0, -15.0], [15.0, 1.2, 15.0]);
    let m = b.mesh("plate", &p, Some(&i), TRIANGLES);
    let n = b.node("plate", Some(m), NodeTransform::Identity, vec![]);
    b.root(n);
    std::fs::write(dir.join("plate.glb"), b.to_glb()).unwrap();
}

const WATER: &str =
    "import std.water\nbands 550 nm\nsun { zenith = SUNZ irradiance = 1 W/m^2/nm }\n";

/// A bathymetry grid that is flat everywhere gives the flat-bottom light
/// field: the footprint tallies over a 40 m area match the periodic 10 m
/// square's plane tallies.
#[test]
fn a_flat_grid_matches_a_flat_bottom() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("flat.asc"),
        grid(4, 4, 10.0, -20.0, -20.0, |_, _| 3.0),
    )
    .unwrap();
    let body = "medium m { base = water.slab(a = 0.2 /m, b = 0.3 /m, phase = hg(0.8)) }\n\
        sensor p = radiometer { at = (0 m, 0 m) footprint = 10 m depths = [0 m, 1 m, 2.5 m] measure = [Ed, Eu, Lu] }\n";
    let head = WATER.replace("SUNZ", "30 deg");
    let flat = compile_in(
        dir.path(),
        &format!("{head}{body}bottom {{ depth = 3 m reflectance = 0.5 }}\n"),
    );
    let shaped = compile_in(
        dir.path(),
        &format!("{head}{body}bottom {{ depth = bathymetry(\"flat.asc\") reflectance = 0.5 }}\n"),
    );
    let a = run(&flat, 100_000);
    let b = run(&shaped, 400_000);
    // Lu_march too: with no camera the march sees the floor only through
    // the floor photons' map (it read 3× too low when that was not built).
    let cases = [
        ("Ed", 0),
        ("Ed", 1),
        ("Ed", 2),
        ("Eu", 0),
        ("Eu", 2),
        ("Lu_march", 1),
        ("Lu_march", 2),
    ];
    for (q, d) in cases {
        let (va, ea) = get(&a, "p", q, d);
        let (vb, eb) = get(&b, "p", q, d);
        let sigma = (ea * ea + eb * eb).sqrt();
        assert!(
            vb > 0.0 && sigma > 0.0 && sigma < 0.1 * va,
            "{q}[{d}]: σ {sigma} vs {va}"
        );
        assert!(
            (va - vb).abs() < 4.0 * sigma,
            "{q}[{d}]: flat {va} ± {ea}, grid {vb} ± {eb}"
        );
    }
}

/// A flat floor beside an object: no plane tallies its light (the object
/// shades it), so the march takes it from the floor's photons. Away from the
/// plate the marched Lu must match the flat floor's with no object, whose
/// floor light is the exact plane tally; under the plate it must be dark.
/// (The floor was black to the march beside any object: Lu_march read
/// 0.0097 against 0.053 at 2 m.) Measured: within 1.5 % at each depth; the
/// band is 4σ + 3 % (the march's own bias over a bright floor is ~1–2 %).
#[test]
fn a_flat_floor_beside_an_object_is_lit_for_the_march() {
    let dir = tempfile::tempdir().unwrap();
    write_plate(dir.path());
    let head = WATER.replace("SUNZ", "30 deg");
    let body = "medium m { base = water.slab(a = 0.2 /m, b = 0.3 /m, phase = hg(0.8)) }\n\
        bottom { depth = 3 m reflectance = 0.5 }\n\
        sensor p = radiometer { at = (0 m, 0 m) footprint = 10 m depths = [0 m, 1 m, 2 m] measure = [Ed, Lu] }\n";
    let alone = compile_in(dir.path(), &format!("{head}{body}"));
    let beside = compile_in(
        dir.path(),
        &format!(
            "{head}{body}object plate = mesh(\"plate.glb\", material = lambertian(0), position = (70 m, 0 m, 0 m))\n\
             sensor shade = radiometer {{ at = (70 m, 0 m) footprint = 10 m depths = [2 m] measure = [Lu] }}\n"
        ),
    );
    let a = run(&alone, 100_000);
    let b = run(&beside, 100_000);
    for d in 0..3 {
        let (va, ea) = get(&a, "p", "Lu_march", d);
        let (vb, eb) = get(&b, "p", "Lu_march", d);
        let sigma = (ea * ea + eb * eb).sqrt();
        assert!(
            (va - vb).abs() < 4.0 * sigma + 0.03 * va,
            "Lu_march[{d}]: alone {va} ± {ea}, beside the plate {vb} ± {eb}"
        );
    }
    let (open, _) = get(&b, "p", "Lu_march", 2);
    let (shade, _) = get(&b, "shade", "Lu_march", 0);
    assert!(shade < 0.3 * open, "under the plate {shade}, open {open}");
}

/// Twice 2 E₃(x) = 2 ∫₀¹ μ e^{−x/μ} dμ: the fraction of a Lambertian
/// bottom's exitance that crosses a plane x optical depths above it.
fn two_e3(x: f64) -> f64 {
    let n = 20_000;
    (0..n)
        .map(|i| {
            let mu = (i as f64 + 0.5) / n as f64;
            2.0 * mu * (-x / mu).exp() / n as f64
        })
        .sum()
}

/// Pure absorber, index-matched surface (n = 1: no reflection), sun at the
/// zenith over a floor 1 m deep in the west half and 4 m in the east:
/// above each half, Eu(0) = ρ Ed(0) e^{−aD} 2E₃(aD) with that half's depth.
#[test]
fn each_half_of_a_stepped_floor_reflects_like_its_own_depth() {
    let dir = tempfile::tempdir().unwrap();
    let asc = grid(
        8,
        2,
        10.0,
        -40.0,
        -10.0,
        |i, _| if i < 4 { 1.0 } else { 4.0 },
    );
    std::fs::write(dir.path().join("step.asc"), asc).unwrap();
    let (a, rho): (f64, f64) = (0.3, 0.8);
    let src = format!(
        "{}medium m {{ base = water.slab(a = {a} /m, b = 0 /m, n = 1) }}\n\
         bottom {{ depth = bathymetry(\"step.asc\") reflectance = {rho} }}\n\
         sensor west = radiometer {{ at = (-20 m, 0 m) footprint = 10 m depths = [0 m] measure = [Ed, Eu] }}\n\
         sensor east = radiometer {{ at = (20 m, 0 m) footprint = 10 m depths = [0 m] measure = [Ed, Eu] }}\n",
        WATER.replace("SUNZ", "0 deg")
    );
    let scene = compile_in(dir.path(), &src);
    // The radiometers' pass 1 shoots over their own square (footprints plus
    // 3 absorption lengths), not the whole 80 m area: this checks it too.
    let rad = scene
        .plan()
        .radiometer_area
        .clone()
        .expect("a radiometer square");
    assert!(rad.side_m < 80.0, "{}", rad.side_m);
    let out = run(&scene, 1_000_000);
    for (name, depth) in [("west", 1.0), ("east", 4.0)] {
        let (ed, _) = get(&out, name, "Ed", 0);
        let (eu, se) = get(&out, name, "Eu", 0);
        let want = rho * ed * (-a * depth).exp() * two_e3(a * depth);
        eprintln!("{name}: Eu {eu} ± {se}, analytic {want}");
        assert!(se < 0.05 * want, "{name}: stderr {se} vs {want}");
        assert!(
            (eu - want).abs() < 4.0 * se + 0.01 * want,
            "{name}: Eu {eu} ± {se}, analytic {want}"
        );
        // The water-leaving radiance averages the footprint too (it used to
        // average the whole area, both halves alike): the floor's ρE/π,
        // attenuated down and back up, n = 1.
        let r = out.radiometers.iter().find(|r| r.sensor == name).unwrap();
        let (lw, se) = (r.above_surface["Lw"][0], r.above_surface_stderr["Lw"][0]);
        let want = rho * ed * (-2.0 * a * depth).exp() / std::f64::consts::PI;
        eprintln!("{name}: Lw {lw} ± {se}, analytic {want}");
        assert!(se < 0.05 * want, "{name}: Lw stderr {se} vs {want}");
        assert!(
            (lw - want).abs() < 4.0 * se + 0.01 * want,
            "{name}: Lw {lw} ± {se}, analytic {want}"
        );
    }
}

/// A black plate 1 m above the water shades the radiometer under its
/// middle; one outside its shadow sees open water (Beer–Lambert).
#[test]
fn an_object_above_the_water_casts_a_shadow() {
    let dir = tempfile::tempdir().unwrap();
    write_plate(dir.path());
    let a: f64 = 0.1;
    let src = format!(
        "{}medium m {{ base = water.slab(a = {a} /m, b = 0 /m) }}\n\
         object plate = mesh(\"plate.glb\", material = lambertian(0))\n\
         sensor under = radiometer {{ at = (0 m, 0 m) footprint = 10 m depths = [0.5 m] measure = [Ed] }}\n\
         sensor open = radiometer {{ at = (33 m, 0 m) footprint = 10 m depths = [0.5 m] measure = [Ed] }}\n",
        WATER.replace("SUNZ", "0 deg")
    );
    let scene = compile_in(dir.path(), &src);
    let out = run(&scene, 300_000);
    let (shade, _) = get(&out, "under", "Ed", 0);
    let (open, se) = get(&out, "open", "Ed", 0);
    let n_w = scene.surface.n_water[0];
    let want = (1.0 - shoal::optics::fresnel::reflectance(1.0, 1.0, n_w)) * (-a * 0.5f64).exp();
    assert!(
        (open - want).abs() < 4.0 * se + 1e-3,
        "open water Ed {open} ± {se}, want {want}"
    );
    assert!(
        shade < 1e-3 * open,
        "under the plate Ed {shade} (open {open})"
    );
    assert!(out.budget.absorbed_objects > 0);
}

/// A camera looking down at a shaped floor sees ρE/π with E from the floor
/// photons' density; over a grid that is flat it must see what it sees over
/// a flat bottom, whose E is the exact plane tally. Measured: +0.4 % and
/// −0.4 % in the two bands (the density's noise over 200 k photons; the
/// sun's part is by next-event estimation in both); the band is 1.5 %, so a
/// grid cell's area or a floor normal off by a factor 1.05 fails.
#[test]
fn a_camera_sees_a_flat_grid_like_a_flat_bottom() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("flat.asc"),
        grid(4, 4, 10.0, -20.0, -20.0, |_, _| 2.0),
    )
    .unwrap();
    let body = "import std.water\nbands [450 nm, 550 nm]\n\
        sun { zenith = 30 deg irradiance = 1 W/m^2/nm }\n\
        medium m { base = water.slab(a = 0.3 /m, b = 0 /m) }\n\
        sensor cam = camera { position = (0 m, 0 m, 100 m) look_at = (0 m, 0 m, 0 m) up = (0, 1, 0) fov = 10 deg resolution = 8 x 8 }\n";
    let mean = |out: &RenderOutput, band: usize| {
        let img = &out.cameras[0].1;
        let n = img.width * img.height;
        (0..n).map(|p| img.data[p * img.bands + band]).sum::<f64>() / n as f64
    };
    let flat = run(
        &compile_in(
            dir.path(),
            &format!("{body}bottom {{ depth = 2 m reflectance = 0.6 }}\n"),
        ),
        200_000,
    );
    let shaped = run(
        &compile_in(
            dir.path(),
            &format!("{body}bottom {{ depth = bathymetry(\"flat.asc\") reflectance = 0.6 }}\n"),
        ),
        200_000,
    );
    assert!(
        shaped
            .passes
            .iter()
            .any(|p| p.name == shoal::scene::plan::Pass::SurfacePhotonMap.name() && p.ran)
    );
    for band in 0..2 {
        let (a, b) = (mean(&flat, band), mean(&shaped, band));
        eprintln!("band {band}: flat {a}, grid {b}");
        assert!(
            a > 0.0 && (a - b).abs() < 0.015 * a,
            "band {band}: flat {a}, grid {b}"
        );
    }
}

/// A radiometer reaching below the floor where it stands gets a warning
/// naming the floor's depth there (its values below are 0, not garbage).
#[test]
fn a_radiometer_below_the_floor_is_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("g.asc"),
        grid(2, 2, 5.0, 0.0, 0.0, |i, _| 2.0 + i as f64),
    )
    .unwrap();
    let src = format!(
        "{}medium m {{ base = water.slab(a = 0.1 /m, b = 0 /m) }}\n\
         bottom {{ depth = bathymetry(\"g.asc\") reflectance = 0.2 }}\n\
         sensor p = radiometer {{ at = (2.5 m, 2.5 m) depths = [1 m, 4 m] measure = [Ed] }}\n",
        WATER.replace("SUNZ", "0 deg")
    );
    let scene = compile_in(dir.path(), &src);
    assert!(
        scene
            .warnings
            .iter()
            .any(|w| w.contains("below the sea floor, which is 2.000 m deep")),
        "{:?}",
        scene.warnings
    );
    let out = run(&scene, 20_000);
    let (deep, _) = get(&out, "p", "Ed", 1);
    assert_eq!(deep, 0.0);
    // Above the floor at its centre (2.9 m) but below it in part of its
    // 2 m footprint (2.7 m at its west edge): the footprint average would be
    // diluted by the part that reads 0, and a warning says where.
    let src = src.replace(
        "at = (2.5 m, 2.5 m) depths = [1 m, 4 m]",
        "at = (7 m, 5 m) footprint = 2 m depths = [2.8 m]",
    );
    let scene = compile_in(dir.path(), &src);
    assert!(
        scene.warnings.iter().any(|w| w.contains(
            "below the sea floor in part of the radiometer's footprint (the floor is 2.700 m deep at (6.0 m"
        )),
        "{:?}",
        scene.warnings
    );
}

/// The top of a sunlit plate above the water, seen from above, has the
/// Lambertian radiance ρ E cos θs / π in both integrators. Both find the
/// sun on a surface by next-event estimation (the photon map adds only the
/// density of photons that did not come straight from the sun, and with no
/// sky nothing else reaches the top of the plate), so the result is exact
/// to rounding (measured: 3e-16 relative) and the band is 1e-9: a missing
/// cos θs, a ρ/π applied twice or a shadow ray that hits its own plate fails.
#[test]
fn a_sunlit_object_has_lambertian_radiance_in_both_integrators() {
    let dir = tempfile::tempdir().unwrap();
    write_plate(dir.path());
    let (rho, zen): (f64, f64) = (0.5, 30.0);
    let src = |integrator: &str| {
        format!(
            "{}medium m {{ base = water.slab(a = 0.1 /m, b = 0.1 /m) }}\n\
             object plate = mesh(\"plate.glb\", material = lambertian({rho}))\n\
             sensor cam = camera {{ position = (0 m, 0 m, 60 m) look_at = (0 m, 0 m, 0 m) up = (0, 1, 0) fov = 10 deg resolution = 4 x 4 }}\n\
             render {{ integrator = {integrator} }}\n",
            WATER.replace("SUNZ", &format!("{zen} deg"))
        )
    };
    let want = rho * zen.to_radians().cos() / std::f64::consts::PI;
    image_mean_in_both_integrators(dir.path(), src, want, 1e-9);
}

/// Renders the scene `src(integrator)` with the photon map and with the
/// reference tracer, and checks that each image's mean is `want` to
/// within the relative `tolerance`.
fn image_mean_in_both_integrators(
    dir: &Path,
    src: impl Fn(&str) -> String,
    want: f64,
    tolerance: f64,
) {
    for integrator in ["photon_map", "path"] {
        let out = run(&compile_in(dir, &src(integrator)), 200_000);
        let img = &out.cameras[0].1;
        let mean = img.data.iter().sum::<f64>() / img.data.len() as f64;
        eprintln!("{integrator}: {mean} vs {want}");
        assert!(
            (mean / want - 1.0).abs() < tolerance,
            "{integrator}: {mean} vs {want}"
        );
    }
}

/// `shoal photons` refuses a scene with a bathymetry grid as a user error
/// (exit 1, a plain message) before tracing anything.
#[test]
fn photon_map_files_refuse_a_shaped_floor() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("g.asc"),
        grid(2, 2, 5.0, 0.0, 0.0, |_, _| 2.0),
    )
    .unwrap();
    let src = format!(
        "{}medium m {{ base = water.slab(a = 0.1 /m, b = 0.1 /m) }}\n\
         bottom {{ depth = bathymetry(\"g.asc\") reflectance = 0.2 }}\n\
         sensor p = radiometer {{ at = (2.5 m, 2.5 m) depths = [1 m] measure = [Ed] }}\n",
        WATER.replace("SUNZ", "0 deg")
    );
    let scene = dir.path().join("scene.shoal");
    std::fs::write(&scene, src).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_shoal"))
        .arg("photons")
        .arg(&scene)
        .arg("-o")
        .arg(dir.path().join("map.bin"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bathymetry grid or objects"));
    assert!(!dir.path().join("map.bin").exists());
}

/// Bathymetry in scattering water against the reference path tracer
/// (issue 18 item 6): a stepped floor (2 m west of x = 0, 5 m east) and a
/// sloping one (1.5 m to 5.5 m across 40 m), a = 0.2, b = 0.4 /m, HG(0.8),
/// ρ = 0.5, sun 30°. A radiometer's footprint tallies (Eu and Eou at three
/// depths, near the floor included) against the tracer's Eu and Eou
/// averaged over a 6 × 4 grid of points in the footprint. Each
/// depth's value differs from its neighbours' by far more than the
/// tolerance, so reading the tally of the wrong depth fails.
#[test]
fn bathymetry_in_scattering_water_matches_the_path_tracer() {
    use glam::DVec3;
    use shoal::render::integrators::path::{
        PathTracer, upwelling_irradiance, upwelling_scalar_irradiance,
    };
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("step.asc"),
        grid(
            8,
            8,
            5.0,
            -20.0,
            -20.0,
            |i, _| if i < 4 { 2.0 } else { 5.0 },
        ),
    )
    .unwrap();
    std::fs::write(
        dir.path().join("slope.asc"),
        grid(16, 16, 2.5, -20.0, -20.0, |i, _| {
            1.5 + 4.0 * (i as f64 + 0.5) / 16.0
        }),
    )
    .unwrap();
    let cases = [
        ("step.asc", [8.0, 0.0], [1.0, 3.0, 4.5]),
        ("slope.asc", [0.0, 0.0], [0.5, 1.5, 3.0]),
    ];
    for (file, at, depths) in cases {
        let depth_list: Vec<String> = depths.iter().map(|d| format!("{d} m")).collect();
        let src = format!(
            "{}medium m {{ base = water.slab(a = 0.2 /m, b = 0.4 /m, phase = hg(0.8)) }}\n\
             bottom {{ depth = bathymetry(\"{file}\") reflectance = 0.5 }}\n\
             sensor p = radiometer {{ at = ({} m, {} m) footprint = 6 m depths = [{}] measure = [Eu, Eou] }}\n",
            WATER.replace("SUNZ", "30 deg"),
            at[0],
            at[1],
            depth_list.join(", ")
        );
        let scene = compile_in(dir.path(), &src);
        let opts = RenderOptions {
            photons: Some(8_000_000),
            ..RenderOptions::default()
        };
        let lf = shoal::render::trace_light(&scene, &opts).unwrap();
        let out = shoal::render::sense(&scene, &lf, &opts, &|_| true).unwrap();
        let tracer = PathTracer::new(&scene, &lf.column);
        for (i, z) in depths.into_iter().enumerate() {
            for (q, f) in [
                (
                    "Eu",
                    upwelling_irradiance as fn(&PathTracer, DVec3, u64, u64) -> _,
                ),
                ("Eou", upwelling_scalar_irradiance),
            ] {
                // A 6 × 4 grid of points, one per cell of the footprint.
                let vals: Vec<f64> = (0..24u64)
                    .map(|p| {
                        let x = at[0] - 3.0 + 6.0 * ((p % 6) as f64 + 0.5) / 6.0;
                        let y = at[1] - 3.0 + 6.0 * ((p / 6) as f64 + 0.5) / 4.0;
                        f(&tracer, DVec3::new(x, y, -z), 16_000, 60 + p).0[0]
                    })
                    .collect();
                let n = vals.len() as f64;
                let path = vals.iter().sum::<f64>() / n;
                // Stratified: the error from neighbouring cells' differences
                // (paths' noise and what the light does within a cell pair),
                // not from the spread over the footprint.
                let pairs: f64 = vals.chunks(2).map(|c| (c[0] - c[1]).powi(2)).sum();
                let se = pairs.sqrt() / n;
                let (fwd, fse) = get(&out, "p", q, i);
                eprintln!("{file} z={z} {q}: path {path:.5} ± {se:.5}, pass 1 {fwd:.5} ± {fse:.5}");
                assert!(
                    se < 0.02 * path && fse < 0.02 * fwd,
                    "{file} z={z} {q}: too noisy"
                );
                assert!(
                    (path - fwd).abs() < 3.0 * se.hypot(fse),
                    "{file} z={z} {q}: path {path} ± {se} vs pass 1 {fwd} ± {fse}"
                );
            }
        }
    }
}

/// A sloping floor's colour (issue 18 item 6: the floor photons' spectral
/// shape is binned by depth, 0.25 m bins): a diver's camera under the water
/// looks down at a floor sloping from 2.5 to 3.5 m, lit by a uniform sky
/// alone (so all of the floor's light comes from its photons' density and
/// shape), through water whose absorption rises from 0.05 /m at 450 nm to
/// 0.5 /m at 620 nm. The photon map's image against the path tracer's, per
/// band: a shape read one bin off makes the red band ~10 % dark.
#[test]
fn a_sloping_floor_keeps_its_colour_under_a_sky() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("slope.asc"),
        grid(5, 2, 10.0, -25.0, -10.0, |i, _| 1.0 + i as f64),
    )
    .unwrap();
    let src = |integrator: &str| {
        format!(
            "import std.water\nimport std.sky\nbands [450 nm, 500 nm, 620 nm]\n\
             sky {{ radiance = std.sky.uniform(0.05 W/m^2/sr/nm) }}\n\
             medium m {{ base = water.slab(a = (λ) => 0.05 /m + 0.45 /m * ((λ - 450 nm) / 170 nm)^2, b = 0 /m) }}\n\
             bottom {{ depth = bathymetry(\"slope.asc\") reflectance = 0.5 }}\n\
             sensor cam = camera {{ position = (0 m, 0 m, -0.5 m) look_at = (0 m, 0 m, -3 m) up = (0, 1, 0) fov = 40 deg resolution = 8 x 8 }}\n\
             render {{ integrator = {integrator} }}\n"
        )
    };
    let map = compile_in(dir.path(), &src("photon_map"));
    let widths = &map.bands.width_nm;
    assert!(widths[0] != widths[2], "{widths:?}");
    let opts = RenderOptions {
        photons: Some(400_000),
        ..RenderOptions::default()
    };
    let (got, got_se) = common::seed_mean(&map, &opts, 4);
    // The path tracer's pixels are independent: σ of its image mean from
    // two seeds' per-pixel differences.
    let path = compile_in(dir.path(), &src("path"));
    let opts = RenderOptions {
        reference_spp: Some(8192),
        ..RenderOptions::default()
    };
    let (want, se) = common::paired_mean(&path, &opts);
    eprintln!("sloping floor: photon map {got:?} ± {got_se:?}, path {want:?} ± {se:?}");
    for b in 0..3 {
        assert!(
            se[b] < 0.015 * want[b] && got_se[b] < 0.015 * want[b],
            "band {b}: too noisy to test: path {} ± {}, map {} ± {}",
            want[b],
            se[b],
            got[b],
            got_se[b]
        );
        let tol = 3.0 * se[b].hypot(got_se[b]) + 0.015 * want[b];
        assert!(
            (got[b] - want[b]).abs() < tol,
            "band {b}: photon map {} ± {} vs path {} ± {}",
            got[b],
            got_se[b],
            want[b],
            se[b]
        );
    }
}

/// The top of a plate above the water lit only by a lamp 200 m overhead
/// (no sun, no sky), seen from above, has the Lambertian radiance
/// ρ I cos θ / (π r²) in both integrators: each adds a lamp's light on an
/// object in the air by next-event estimation, and nothing else reaches
/// the top. The view covers ±1 m of the plate, where I cos θ / r² varies by
/// 4e-5, so the band is 1e-4: a lamp left out (the reference tracer's
/// objects once saw only the sun), an inverse square missing its cosine or
/// a shadow ray stopped by its own plate fails.
#[test]
fn a_lamp_lit_object_has_lambertian_radiance_in_both_integrators() {
    let dir = tempfile::tempdir().unwrap();
    write_plate(dir.path());
    let (rho, intensity, height) = (0.5, 400.0, 200.0);
    let src = |integrator: &str| {
        format!(
            "import std.water\nbands 550 nm\n\
             medium m {{ base = water.slab(a = 0.1 /m, b = 0.1 /m) }}\n\
             object plate = mesh(\"plate.glb\", material = lambertian({rho}))\n\
             lamp l {{ position = (0 m, 0 m, {height} m) intensity = {intensity} W/sr/nm radius = 0.1 m }}\n\
             sensor cam = camera {{ position = (0 m, 0 m, 60 m) look_at = (0 m, 0 m, 0 m) up = (0, 1, 0) fov = 2 deg resolution = 4 x 4 }}\n\
             render {{ integrator = {integrator} }}\n"
        )
    };
    let r = height - 1.2;
    let want = rho * intensity / (r * r) / std::f64::consts::PI;
    image_mean_in_both_integrators(dir.path(), src, want, 1e-4);
}
