//! Hostile and careless input: every class ends in a diagnostic (exit 1
//! from the CLI), never a crash, a hang or a silently wrong value. Each test
//! runs on the test harness's 2 MB thread, smaller than the CLI's main
//! thread, so "it fits the stack" is checked with margin.

use shoal::lang::syntax::MAX_DEPTH;

/// A one-band slab whose absorption is `a` (an expression in 1/m).
fn slab_with_a(a: &str) -> String {
    format!(
        "import std.water\nbands 550 nm\nsun {{ zenith = 20 deg irradiance = 1 W/m^2/nm }}\n\
         medium m {{ base = water.slab(a = {a}, b = 0.1 /m) }}\n\
         sensor p = radiometer {{ depths = [0 m, 1 m] measure = [Ed] }}\n"
    )
}

fn compile(text: &str) -> shoal::Compiled {
    shoal::compile_source("hostile.shoal", text, None, &shoal::NoFiles, &[])
}

/// The absorption the scene compiled to (one band, one slab).
fn absorption(text: &str) -> f64 {
    let c = compile(text);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    c.scene.unwrap().medium.slabs[0].a[0]
}

/// `text` fails with the diagnostic `code`, and the rendered report (what
/// the CLI prints) is short.
fn refused_with(text: &str, code: &str) {
    let c = compile(text);
    assert!(
        c.diagnostics.iter().any(|d| d.is_error() && d.code == code),
        "expected {code}, got: {}",
        c.render_diagnostics()
    );
    let shown = c.render_diagnostics();
    assert!(shown.len() < 4000, "{} bytes of diagnostics", shown.len());
}

#[test]
fn chains_deeper_than_the_limit_are_refused_not_overflowed() {
    let n = 50_000;
    let cases = [
        ("unary minus", format!("{}0.1 /m", "-".repeat(n))),
        ("power", format!("0.1 /m * {}1", "1^".repeat(n))),
        ("call", format!("water.slab{}", "()".repeat(n))),
        ("member", format!("water{}", ".slab".repeat(n))),
        ("formula", format!("{}0.1 /m", "(λ) => ".repeat(n))),
        (
            "brackets",
            format!("{}0.1 /m{}", "(".repeat(n), ")".repeat(n)),
        ),
    ];
    for (what, a) in cases {
        let c = compile(&slab_with_a(&a));
        assert!(
            c.diagnostics
                .iter()
                .any(|d| d.is_error() && d.code == "shoal::syntax::too_deep"),
            "{what}: {}",
            c.render_diagnostics()
        );
        assert!(c.render_diagnostics().len() < 4000, "{what}");
    }
}

#[test]
fn chains_at_the_limit_still_work() {
    // Depth counts from the definition's value: leave room for the call
    // `water.slab(a = …)` around it.
    let depth = MAX_DEPTH - 8;
    let even = depth - depth % 2;
    let negs = format!("{}0.25 /m", "-".repeat(even));
    assert_eq!(absorption(&slab_with_a(&negs)), 0.25);
    let brackets = format!("{}0.25 /m{}", "(".repeat(depth), ")".repeat(depth));
    assert_eq!(absorption(&slab_with_a(&brackets)), 0.25);
    let powers = format!("0.25 /m * {}1", "1^".repeat(depth));
    assert_eq!(absorption(&slab_with_a(&powers)), 0.25);
}

#[test]
fn flat_sums_and_products_of_any_length_are_one_level() {
    let n = 50_000;
    let terms = vec!["0.00001 /m"; n].join(" + ");
    let a = absorption(&slab_with_a(&terms));
    // The exact left fold, as the nested form evaluates it.
    let expected = (1..n).fold(0.00001, |s, _| s + 0.00001);
    assert_eq!(a, expected);
    // A sum of formulas is one formula looping over its terms.
    let formulas = vec!["0.00001 /m * (λ / 550 nm)"; n].join(" + ");
    let f = format!("import std.water\nlet k(λ) = {formulas}\n");
    let a = absorption(&(f + &slab_with_a("k").replacen("import std.water\n", "", 1)));
    assert!((a - 0.5).abs() < 1e-9, "{a}");
    let product = format!("0.5 /m * {}", vec!["1.0"; n].join(" * "));
    assert_eq!(absorption(&slab_with_a(&product)), 0.5);
    let mixed = vec!["0.00002 /m * 2 / 4"; n].join(" - ");
    let a = absorption(&slab_with_a(&format!("1 /m + {mixed}")));
    assert!((a - (1.0 - 0.00001 * (n as f64 - 2.0))).abs() < 1e-9, "{a}");
}

#[test]
fn runaway_recursion_is_a_diagnostic() {
    let text = format!("fn f(x) = f(x)\n{}", slab_with_a("f(1 /m)"));
    refused_with(&text, "shoal::eval::too_deep");
}

#[test]
fn a_ten_megabyte_line_is_not_printed_whole() {
    // A syntax error at the end of one huge line: the report shows a window.
    let long = format!("1 /m{} +", " + 0 /m".repeat(1_500_000));
    let text = slab_with_a(&long);
    assert!(text.len() > 10_000_000);
    refused_with(&text, "shoal::syntax::unexpected");
    let shown = compile(&text).render_diagnostics();
    // The column reported is the file's, not the excerpt's.
    let column = text.lines().nth(3).unwrap().find(", b = 0.1").unwrap() + 1;
    assert!(
        shown.contains(&format!(":4:{column}]")),
        "column {column}: {shown}"
    );
}

#[test]
fn constants_that_overflow_or_are_undefined_are_errors_where_they_arise() {
    for (a, label) in [
        ("(0 /m) / 0", "undefined"),
        ("exp(1000) * 1 /m", "overflows"),
        ("1e300 /m * 1e300 * 1e300", "overflows"),
        ("(1 /m - 1 /m) / (0 /m) * 1 /m", "undefined"),
    ] {
        let c = compile(&slab_with_a(a));
        let d = c
            .diagnostics
            .iter()
            .find(|d| d.code == "shoal::number::not_finite")
            .unwrap_or_else(|| panic!("{a}: {}", c.render_diagnostics()));
        // The label is in the user's file, on the value, not in the stdlib.
        assert_eq!(c.sources.get(d.span().file).name, "hostile.shoal", "{a}");
        assert!(d.labels[0].message.contains(label), "{a}: {:?}", d.labels);
    }
    // A formula that is constant NaN is caught when sampled on the bands.
    let text = format!("let k(λ) = (λ - λ) / (λ - λ) * 1 /m\n{}", slab_with_a("k"));
    refused_with(&text, "shoal::formula::not_finite");
}

#[test]
fn unit_exponents_cannot_run_away_or_wrap() {
    refused_with(&slab_with_a("0.1 m^99999999999"), "shoal::unit::exponent");
    refused_with(&slab_with_a("0.1 m^-99999999999"), "shoal::unit::exponent");
    // ((m^20)^5)^5 would wrap the exponent's byte back to a plausible unit.
    let text = format!(
        "let big = ((1 m^20)^5)^5\n{}",
        slab_with_a("0.1 /m * big / big")
    );
    refused_with(&text, "shoal::unit::exponent");
    // Within range, exponents still work.
    assert_eq!(absorption(&slab_with_a("0.1 m^12 / 1 m^13")), 0.1);
}

fn with_sensors(names: &[&str]) -> String {
    let mut s = slab_with_a("0.1 /m").replace("sensor p = ", "sensor keep = ");
    for n in names {
        s += &format!("sensor {n} = radiometer {{ depths = [1 m] measure = [Ed] }}\n");
    }
    s
}

#[test]
fn output_names_never_collide() {
    refused_with(&with_sensors(&["report"]), "shoal::name::reserved");
    refused_with(&with_sensors(&["Report"]), "shoal::name::reserved");
    refused_with(&with_sensors(&["tile"]), "shoal::name::reserved");
    // Case-insensitive file systems would write Probe.json over probe.json.
    refused_with(&with_sensors(&["probe", "Probe"]), "shoal::name::duplicate");
    let c = compile(&with_sensors(&["probe", "reports"]));
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
}

#[test]
fn a_long_unknown_name_gets_no_slow_suggestion() {
    let name = "x".repeat(300_000);
    let t0 = std::time::Instant::now();
    let c = compile(&slab_with_a(&format!("{name} * 1 /m")));
    assert!(c.has_errors());
    // Generous: the quadratic comparison took minutes; this takes milliseconds.
    assert!(t0.elapsed().as_secs() < 20, "{:?}", t0.elapsed());
}

/// A scene in a temporary folder, compiled from disk like the CLI does.
fn compile_in(dir: &std::path::Path, text: &str) -> shoal::Compiled {
    let p = dir.join("scene.shoal");
    std::fs::write(&p, text).unwrap();
    shoal::compile_file(&p, &[])
}

fn has_error(c: &shoal::Compiled, code: &str, says: &str) -> bool {
    c.diagnostics
        .iter()
        .any(|d| d.is_error() && d.code == code && d.message.contains(says))
}

#[test]
fn special_files_are_refused_before_they_are_read() {
    let t = tempfile::tempdir().unwrap();
    let fifo = t.path().join("pipe.shoal");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .arg(t.path().join("pipe.asc"))
        .status();
    let base = slab_with_a("0.1 /m");
    if made.is_ok_and(|s| s.success()) {
        // Reading a named pipe blocks until someone writes: it must never be opened.
        let c = compile_in(t.path(), &format!("import \"pipe.shoal\"\n{base}"));
        assert!(
            has_error(&c, "shoal::import::file", "named pipe"),
            "{}",
            c.render_diagnostics()
        );
        let grid = base.replace(
            "medium m",
            "bottom { depth = bathymetry(\"pipe.asc\") reflectance = 0.1 }\nmedium m",
        );
        let c = compile_in(t.path(), &grid);
        assert!(
            has_error(&c, "shoal::bathymetry::file", "named pipe"),
            "{}",
            c.render_diagnostics()
        );
    }
    let c = compile_in(t.path(), &format!("import \"/dev/zero.shoal\"\n{base}"));
    assert!(c.has_errors());
    // A device is refused as one even where its folder is allowed.
    let mesh = format!("{base}object o = mesh(\"/dev/zero\")\n");
    std::fs::write(t.path().join("scene.shoal"), &mesh).unwrap();
    let c = shoal::compile_file_allowing(&t.path().join("scene.shoal"), &[], &["/dev".into()]);
    assert!(
        c.diagnostics
            .iter()
            .any(|d| d.is_error() && d.message.contains("not a regular file")),
        "{}",
        c.render_diagnostics()
    );
}

#[test]
fn only_shoal_files_are_imported_so_no_other_file_is_echoed() {
    let t = tempfile::tempdir().unwrap();
    std::fs::write(
        t.path().join("secret.txt"),
        "root:x:0:0:root:/root:/bin/bash\n",
    )
    .unwrap();
    let c = compile_in(
        t.path(),
        &format!("import \"secret.txt\"\n{}", slab_with_a("0.1 /m")),
    );
    assert!(has_error(&c, "shoal::import::not_shoal", "secret.txt"));
    assert!(
        !c.render_diagnostics().contains("root:x"),
        "{}",
        c.render_diagnostics()
    );
}

#[test]
fn diagnostics_are_capped_with_a_count_of_the_rest() {
    use shoal::lang::diagnostics::MAX_DIAGNOSTICS;
    let dups = "let x = 1\n".repeat(5000);
    let c = compile(&format!("{dups}{}", slab_with_a("0.1 /m")));
    assert_eq!(c.diagnostics.len(), MAX_DIAGNOSTICS + 1);
    let last = c.diagnostics.last().unwrap();
    assert_eq!(last.code, "shoal::diagnostics::more");
    // 4 999 duplicates of the first `x`, 200 of them shown.
    let more = 4999 - MAX_DIAGNOSTICS;
    assert!(
        last.message.contains(&format!("and {more} more")),
        "{}",
        last.message
    );
    assert!(last.is_error());
}

#[test]
fn a_source_file_too_large_to_parse_is_refused_unread() {
    let limit = shoal::lang::syntax::MAX_SOURCE_BYTES;
    let text = format!(
        "{}{}",
        slab_with_a("0.1 /m"),
        "// padding\n".repeat(limit / 11 + 1)
    );
    refused_with(&text, "shoal::syntax::too_large");
}

#[test]
fn scenes_read_only_inside_their_own_tree_unless_allowed() {
    let t = tempfile::tempdir().unwrap();
    let (home, elsewhere) = (t.path().join("scene"), t.path().join("elsewhere"));
    std::fs::create_dir_all(home.join("sub")).unwrap();
    std::fs::create_dir_all(&elsewhere).unwrap();
    let lib = "let k = 0.25 /m\n";
    std::fs::write(elsewhere.join("lib.shoal"), lib).unwrap();
    std::fs::write(home.join("sub/lib.shoal"), lib).unwrap();
    let scene = |import: &str| format!("import \"{import}\" as l\n{}", slab_with_a("l.k"));
    let path = home.join("scene.shoal");
    let outside = "shoal::import::file";
    // Inside the tree: fine.
    std::fs::write(&path, scene("sub/lib.shoal")).unwrap();
    assert!(!shoal::compile_file(&path, &[]).has_errors());
    // `..`, an absolute path and a symbolic link out are all refused.
    std::os::unix::fs::symlink(elsewhere.join("lib.shoal"), home.join("sub/link.shoal")).unwrap();
    for import in [
        "../elsewhere/lib.shoal",
        elsewhere.join("lib.shoal").to_str().unwrap(),
        "sub/link.shoal",
    ] {
        std::fs::write(&path, scene(import)).unwrap();
        let c = shoal::compile_file(&path, &[]);
        assert!(
            has_error(&c, outside, "outside the folders"),
            "{import}: {}",
            c.render_diagnostics()
        );
        assert!(c.render_diagnostics().contains("--allow-path"));
        let allowed = shoal::compile_file_allowing(&path, &[], std::slice::from_ref(&elsewhere));
        assert!(
            !allowed.has_errors(),
            "{import}: {}",
            allowed.render_diagnostics()
        );
    }
    // The CLI's --allow-path reaches the same resolver.
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_shoal"))
            .args(["check", path.to_str().unwrap()])
            .args(extra)
            .output()
            .unwrap()
            .status
            .code()
    };
    assert_eq!(run(&[]), Some(1));
    assert_eq!(run(&["--allow-path", elsewhere.to_str().unwrap()]), Some(0));
}

/// A mesh linked in from outside the scene's tree is refused with the way
/// to allow it, and not with a "did you mean" of its own name.
#[test]
fn a_mesh_linked_from_outside_is_refused_without_suggesting_itself() {
    let t = tempfile::tempdir().unwrap();
    let (home, elsewhere) = (t.path().join("scene"), t.path().join("assets"));
    std::fs::create_dir_all(&home).unwrap();
    std::fs::create_dir_all(&elsewhere).unwrap();
    let glb = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("lang_examples/pier.glb");
    std::fs::copy(glb, elsewhere.join("pier.glb")).unwrap();
    std::os::unix::fs::symlink(elsewhere.join("pier.glb"), home.join("pier.glb")).unwrap();
    let path = home.join("scene.shoal");
    let text = format!(
        "{}\nobject pier = mesh(\"pier.glb\", material = lambertian(0.25))\n",
        slab_with_a("0.1 /m")
    );
    std::fs::write(&path, text).unwrap();
    let c = shoal::compile_file(&path, &[]);
    let shown = c.render_diagnostics();
    assert!(
        has_error(&c, "shoal::mesh::read", "outside the folders"),
        "{shown}"
    );
    assert!(shown.contains("--allow-path"), "{shown}");
    assert!(!shown.contains("did you mean"), "{shown}");
    let allowed = shoal::compile_file_allowing(&path, &[], std::slice::from_ref(&elsewhere));
    assert!(!allowed.has_errors(), "{}", allowed.render_diagnostics());
}

/// The renderer builds meshes from the bytes the compiler read through the
/// resolver (it reads nothing again), and a scene rebuilt from JSON, which
/// has only the mesh's hash, refuses a file that changed since it compiled.
#[test]
fn the_renderer_renders_the_mesh_the_compiler_read() {
    use shoal::render::geometry::glb_writer::{GltfBuilder, NodeTransform, TRIANGLES, box_mesh};
    let t = tempfile::tempdir().unwrap();
    // A 30 m plate 1 m above the water, over the radiometer at the origin.
    let plate = |lo: f32, hi: f32| {
        let mut b = GltfBuilder::new();
        let (p, i) = box_mesh([lo, 1.0, lo], [hi, 1.2, hi]);
        let m = b.mesh("plate", &p, Some(&i), TRIANGLES);
        let n = b.node("plate", Some(m), NodeTransform::Identity, vec![]);
        b.root(n);
        b.to_glb()
    };
    let glb = t.path().join("plate.glb");
    std::fs::write(&glb, plate(-15.0, 15.0)).unwrap();
    let text = "import std.water\nbands 550 nm\nsun { zenith = 0 deg irradiance = 1 W/m^2/nm }\n\
         medium m { base = water.slab(a = 0.1 /m, b = 0 /m) }\n\
         object plate = mesh(\"plate.glb\", material = lambertian(0))\n\
         sensor under = radiometer { at = (0 m, 0 m) footprint = 10 m depths = [0.5 m] measure = [Ed] }\n";
    let c = compile_in(t.path(), text);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    let scene = c.scene.unwrap();
    let ed_under = |scene: &shoal::scene::ir::Scene| {
        let opts = shoal::render::RenderOptions {
            photons: Some(20_000),
            ..Default::default()
        };
        shoal::render::render(scene, &opts).map(|o| o.radiometers[0].quantities["Ed"][0][0])
    };
    let shaded = ed_under(&scene).unwrap();
    // The plate moved 100 m away after the compile: the render still sees
    // the plate that was checked (in the shade), not the file as it is now.
    std::fs::write(&glb, plate(85.0, 115.0)).unwrap();
    let again = ed_under(&scene).unwrap();
    assert_eq!(again, shaded, "the render read the mesh file again");
    assert!(shaded < 0.01, "Ed under the plate {shaded}");
    // From JSON the bytes are gone; the hash catches the changed file.
    let json = serde_json::to_string(&scene).unwrap();
    let rebuilt: shoal::scene::ir::Scene = serde_json::from_str(&json).unwrap();
    let e = ed_under(&rebuilt).unwrap_err();
    assert!(e.contains("changed since the scene was compiled"), "{e}");
    // The same file as compiled renders the same.
    std::fs::write(&glb, plate(-15.0, 15.0)).unwrap();
    assert_eq!(ed_under(&rebuilt).unwrap(), shaded);
}

/// `let b1 = b0 + b0`, `let b2 = b1 + b1`, …: n lines, 2ⁿ work. As
/// formulas (shared parts, exponential sampling) and as functions of
/// constants (exponential evaluation) both are refused in well under a
/// second or a few, with the diagnostic naming the line; a few levels pass.
#[test]
fn work_that_doubles_per_line_is_refused_not_run() {
    let lines = |n: usize, step: &dyn Fn(usize) -> String, first: &str, used: &str| {
        let mut s = String::from("import std.water\n") + first + "\n";
        for i in 1..=n {
            s += &step(i);
            s.push('\n');
        }
        s + &slab_with_a(&used.replace("N", &n.to_string())).replace("import std.water\n", "")
    };
    let formula = |n| {
        lines(
            n,
            &|i| format!("let b{i} = 0.5 * b{} + 0.5 * b{}", i - 1, i - 1),
            "let b0(λ) = 0.1 /m * (λ / 550 nm)",
            "bN",
        )
    };
    let function = |n| {
        lines(
            n,
            &|i| {
                format!(
                    "fn g{i}(x: 1/m) = 0.5 * g{}(x) + 0.5 * g{}(x)",
                    i - 1,
                    i - 1
                )
            },
            "fn g0(x: 1/m) = x",
            "gN(0.1 /m)",
        )
    };
    let t0 = std::time::Instant::now();
    refused_with(&formula(64), "shoal::formula::too_costly");
    refused_with(&function(64), "shoal::eval::too_long");
    assert!(t0.elapsed().as_secs() < 60, "{:?}", t0.elapsed());
    assert!((absorption(&formula(8)) - 0.1).abs() < 1e-12);
    assert!((absorption(&function(8)) - 0.1).abs() < 1e-12);
}

/// Numbers that only fail at render, or render wrong, are refused at
/// compile: sensors beyond 1e8 m (f64 loses the precision rays need) and
/// wave grids the synthesis cannot build.
#[test]
fn out_of_range_positions_and_wave_grids_are_refused_at_compile() {
    let base = slab_with_a("0.1 /m");
    let far = base.replace(
        "sensor p = radiometer {",
        "sensor p = radiometer { at = (1e20 m, 0 m)",
    );
    refused_with(&far, "shoal::range::value");
    let cam = format!(
        "{base}sensor c = camera {{ position = (1e20 m, 1e20 m, 10 m) look_at = (0 m, 0 m, 0 m) up = (0, 1, 0) fov = 10 deg resolution = 4 x 4 }}\n"
    );
    refused_with(&cam, "shoal::range::value");
    let near = base.replace(
        "sensor p = radiometer {",
        "sensor p = radiometer { at = (9e7 m, 0 m)",
    );
    assert!(!compile(&near).has_errors());
    for grid in ["1 x 1", "8192 x 8192"] {
        let waves =
            format!("{base}surface {{ waves = pierson_moskowitz(wind = 5 m/s) grid = {grid} }}\n");
        refused_with(&waves, "shoal::range::value");
    }
    // A mesh placed (or scaled) out there would reach the BVH as infinities.
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/lang_examples/pier.glb"),
        dir.path().join("pier.glb"),
    )
    .unwrap();
    let mesh = |how: &str| {
        format!("{base}object pier = mesh(\"pier.glb\", material = lambertian(0.2), {how})\n")
    };
    for (how, says) in [
        ("position = (1e300 m, 0 m, 0 m)", "as placed lies beyond"),
        (
            "position = (9e7 m, 0 m, 0 m), scale = 1e6",
            "as placed lies beyond",
        ),
        ("scale = 1e300", "`scale` must lie in"),
    ] {
        let c = compile_in(dir.path(), &mesh(how));
        assert!(
            has_error(&c, "shoal::range::value", says),
            "{how}: {}",
            c.render_diagnostics()
        );
    }
    let c = compile_in(dir.path(), &mesh("position = (1000 m, 0 m, 0 m)"));
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
}

/// A line break in a path or value never reaches an emitted batch job,
/// where it would run the rest of the line as a command.
#[test]
fn batch_jobs_refuse_control_characters() {
    let t = tempfile::tempdir().unwrap();
    let scene = t.path().join("s.shoal");
    std::fs::write(&scene, "param k = 0.1 /m\n".to_string() + &slab_with_a("k")).unwrap();
    for emit in ["slurm", "k8s"] {
        let out = t.path().join("x\ntouch pwned");
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_shoal"))
            .args([
                "sweep",
                scene.to_str().unwrap(),
                "--vary",
                "k=0.1,0.2 /m",
                "-o",
            ])
            .arg(&out)
            .args(["--emit", emit])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{emit}");
        assert!(o.stdout.is_empty(), "{emit}: a job was written");
        assert!(String::from_utf8_lossy(&o.stderr).contains("control character"));
    }
}

/// Values that were accepted and quietly did something odd: a negative or
/// huge sun half angle, an import of no file, a camera under the floor,
/// grid cells so fine that a render hangs, a sweep block value `shoal
/// check` passed but `shoal sweep` refused.
#[test]
fn odd_values_found_late_are_refused_up_front() {
    for half in ["-1 deg", "90 deg"] {
        let text = slab_with_a("0.1 /m").replace(
            "sun { zenith = 20 deg",
            &format!("sun {{ half_angle = {half} zenith = 20 deg"),
        );
        refused_with(&text, "shoal::range::value");
    }
    // An import with no file name was dropped without a word.
    for path in ["", "."] {
        let text = format!("import \"{path}\"\n") + &slab_with_a("0.1 /m");
        refused_with(&text, "shoal::import::not_shoal");
    }
    // A camera under the floor is warned about, as a radiometer is.
    let under = slab_with_a("0.1 /m")
        + "bottom { depth = 5 m reflectance = 0.1 }\n\
           sensor c = camera { position = (0 m, 0 m, -40 m) look_at = (0 m, 1 m, -40 m) fov = 20 deg resolution = 4 x 4 }\n";
    let c = compile(&under);
    assert!(
        c.diagnostics
            .iter()
            .any(|d| d.code == "shoal::camera::below_floor"),
        "{}",
        c.render_diagnostics()
    );
    let t = tempfile::tempdir().unwrap();
    let grid = "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1e-6\n1 2\n1 2\n";
    std::fs::write(t.path().join("fine.asc"), grid).unwrap();
    let c = compile_in(
        t.path(),
        &(slab_with_a("0.1 /m")
            + "bottom { depth = bathymetry(\"fine.asc\") reflectance = 0.1 }\n"),
    );
    assert!(
        c.render_diagnostics().contains("finer than"),
        "{}",
        c.render_diagnostics()
    );
    let scene = t.path().join("sweep.shoal");
    let text =
        "param k = 0.1 /m\n".to_string() + &slab_with_a("k") + "sweep { k = [0.1 /m, -1 /m] }\n";
    std::fs::write(&scene, text).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_shoal"))
        .arg("check")
        .arg(&scene)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("value 2 of 2"));
}

/// Water that scatters thousands of times per history does not fill
/// memory with its photon map: the map's histories are cut so it stores
/// at most about 10× its size (10 000 histories stored 3.4 GB before).
#[test]
fn a_map_in_very_turbid_water_stays_near_its_size() {
    let text = slab_with_a("0.1 /m")
        .replace("b = 0.1 /m", "b = 1000 /m")
        .replace("measure = [Ed]", "measure = [Ed, Lu]")
        + "render { photons = 500 quality = draft seed = 1 }\n";
    let c = compile(&text);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    let opts = shoal::render::RenderOptions {
        stored_photons: Some(5000),
        lu_marches: Some(2),
        ..Default::default()
    };
    let out = shoal::render::render(&c.scene.unwrap(), &opts).unwrap();
    assert!(
        out.photons_stored <= 20 * 5000,
        "{} photons stored for a map of 5000",
        out.photons_stored
    );
    assert!(out.photons_stored > 0);
}

/// A radiometer's depths are tally planes that every collision adds to, so
/// their number is bounded before anything runs: listed or as a range, one
/// past the limit is refused with the limit named; the limit itself compiles.
#[test]
fn a_radiometer_has_a_stated_limit_on_its_depths() {
    use shoal::lang::lower::MAX_RADIOMETER_DEPTHS as MAX;
    let with = |depths: String| {
        slab_with_a("0.1 /m").replace("depths = [0 m, 1 m]", &format!("depths = {depths}"))
    };
    let list = |n: usize| {
        let d: Vec<String> = (0..n).map(|i| format!("{} mm", i)).collect();
        format!("[{}]", d.join(", "))
    };
    let range = |n: usize| format!("0 mm .. {} mm step 1 mm", n - 1);
    for over in [with(list(MAX + 1)), with(range(MAX + 1))] {
        let c = compile(&over);
        let says = format!("more than {MAX} depths");
        assert!(
            has_error(&c, "shoal::range::value", &says),
            "{}",
            c.render_diagnostics()
        );
    }
    for at in [with(list(MAX)), with(range(MAX))] {
        let c = compile(&at);
        assert!(!c.has_errors(), "{}", c.render_diagnostics());
        assert_eq!(c.scene.unwrap().sensors.len(), 1);
    }
}
