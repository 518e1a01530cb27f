//! Experiments as code (issue #7): provenance, `shoal diff`, sweeps (bad
//! values rejected before any run, manifest contents, resume after a killed
//! run, shards + merge), photon-map files and camera tiles. Each test runs
//! the `shoal` binary the way a user does, on small fast scenes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const SLAB: &str = "lang_examples/validation/slab.shoal";

fn shoal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .output()
        .expect("run shoal")
}

fn ok(args: &[&str]) -> Output {
    let o = shoal(args);
    assert!(
        o.status.success(),
        "shoal {args:?} failed ({:?}):\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(
        &std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())),
    )
    .unwrap()
}

/// Small, fast sweep settings on the slab scene.
const FAST: &[&str] = &[
    "--set",
    "photons=20000",
    "--set",
    "depths=[1 m, 4 m]",
    "--set",
    "b=0 /m",
    "--quality",
    "draft",
];

fn sweep_args<'a>(out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec![
        "sweep",
        SLAB,
        "--vary",
        "a=0.1,0.3 /m",
        "--vary",
        "sun_zenith=0,40deg",
        "-o",
        out,
    ];
    a.extend_from_slice(FAST);
    a.extend_from_slice(extra);
    a
}

/// CSV as header + rows of fields (no quoted commas in these tests' values).
fn csv(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (head, rows)
}

/// The CSV without its time column.
fn csv_without_time(p: &Path) -> Vec<Vec<String>> {
    let (head, rows) = csv(p);
    let t = head.iter().position(|h| h == "time_s").unwrap();
    std::iter::once(head)
        .chain(rows)
        .map(|mut r| {
            r.remove(t);
            r
        })
        .collect()
}

/// Two sweep folders hold the same table (but for `time_s`) and
/// byte-identical radiometer files in every run folder.
fn assert_same_sweep(a: &Path, b: &Path) {
    assert_eq!(
        csv_without_time(&a.join("runs.csv")),
        csv_without_time(&b.join("runs.csv"))
    );
    for r in json(&a.join("runs.json"))["rows"].as_array().unwrap() {
        let d = r["dir"].as_str().unwrap();
        assert_eq!(
            std::fs::read(a.join(d).join("profile.json")).unwrap(),
            std::fs::read(b.join(d).join("profile.json")).unwrap(),
            "{d}"
        );
    }
}

fn statuses(dir: &Path) -> Vec<String> {
    json(&dir.join("runs.json"))["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["status"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn report_records_provenance_and_diff_explains_differences() {
    let t = tempfile::tempdir().unwrap();
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    let (sa, sb) = (a.to_str().unwrap(), b.to_str().unwrap());
    let base = ["render", SLAB, "--set", "photons=5000", "--set", "b=0 /m"];
    ok(&[&base[..], &["-o", sa]].concat());
    ok(&[
        &base[..],
        &[
            "-o",
            sb,
            "--set",
            "wind=3 m/s",
            "--seed",
            "9",
            "--threads",
            "1",
        ],
    ]
    .concat());
    let r = json(&a.join("report.json"));
    for k in [
        "shoal_version",
        "scene_hash",
        "input_hashes",
        "stdlib_hash",
        "params",
        "seed",
        "threads",
        "quality",
        "machine",
    ] {
        assert!(!r[k].is_null(), "report.json lacks `{k}`: {r}");
    }
    // The scene file's hash is that of its bytes.
    let text = std::fs::read(SLAB).unwrap();
    assert_eq!(
        r["input_hashes"][SLAB].as_str().unwrap(),
        shoal::output::report::sha256_hex(&text)
    );
    assert_eq!(r["params"]["photons"], "5000");
    assert_eq!(r["params"]["b"], "0 /m");
    assert_eq!(r["quality"]["preset"], "standard");
    assert_eq!(r["quality"]["photons"], 5000);
    assert!(r["machine"]["logical_cpus"].as_u64().unwrap() >= 1);
    assert_eq!(json(&b.join("report.json"))["threads"], 1);

    let d = ok(&["diff", sa, sb]);
    let out = String::from_utf8_lossy(&d.stdout);
    assert!(out.contains("params.wind: 0 m/s → 3 m/s"), "{out}");
    assert!(out.contains("seed: 1 → 9"), "{out}");
    assert!(out.contains("scene_hash:"), "{out}");
    assert!(out.contains("environment difference"), "{out}");
    assert!(!out.contains("params.photons"), "{out}");
    let same = ok(&["diff", sa, &a.join("report.json").to_string_lossy()]);
    assert!(String::from_utf8_lossy(&same.stdout).contains("inputs identical"));
    let bad = shoal(&["diff", sa, &t.path().join("nope").to_string_lossy()]);
    assert_eq!(bad.status.code(), Some(1));
}

#[test]
fn sweep_rejects_a_bad_value_before_running_anything() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("sw");
    let o = shoal(&[
        "sweep",
        SLAB,
        "--vary",
        "a=0.1 /m,2 m,0.3 /m",
        "--vary",
        "wind=1,2,banana",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    // Both bad values are reported, with the offending text.
    assert!(e.contains("value 2 of 3 (`2 m`)"), "{e}");
    assert!(e.contains("`banana`"), "{e}");
    assert!(e.contains("nothing was run"), "{e}");
    assert!(!out.exists(), "a rejected sweep created its folder");
    // An unknown param and malformed --vary are user errors too.
    let o = shoal(&[
        "sweep",
        SLAB,
        "--vary",
        "nope=1,2",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("no param `nope`"), "{}", stderr(&o));
    let o = shoal(&["sweep", SLAB, "--vary", "a", "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(!out.exists());
}

#[test]
fn sweep_manifest_is_a_lookup_table_of_the_runs() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("sw");
    let so = out.to_str().unwrap();
    ok(&sweep_args(so, &[]));
    let m = json(&out.join("runs.json"));
    let rows = m["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    assert_eq!(m["runs_total"], 4);
    // Cartesian product, first axis slowest; the trailing unit applies to bare numbers.
    let ov: Vec<(String, String)> = rows
        .iter()
        .map(|r| {
            let o = r["overrides"].as_array().unwrap();
            (
                o[0][1].as_str().unwrap().to_string(),
                o[1][1].as_str().unwrap().to_string(),
            )
        })
        .collect();
    let want = [
        ("0.1 /m", "0 deg"),
        ("0.1 /m", "40 deg"),
        ("0.3 /m", "0 deg"),
        ("0.3 /m", "40 deg"),
    ];
    for (g, w) in ov.iter().zip(want) {
        assert_eq!((g.0.as_str(), g.1.as_str()), w);
    }
    let (head, csv_rows) = csv(&out.join("runs.csv"));
    assert_eq!(csv_rows.len(), 4);
    for col in [
        "index",
        "a",
        "sun_zenith",
        "status",
        "seed",
        "scene_hash",
        "time_s",
    ] {
        assert!(
            head.contains(&col.to_string()),
            "runs.csv lacks {col}: {head:?}"
        );
    }
    let col = |name: &str| {
        head.iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {head:?}"))
    };
    let ed4 = col("profile.Ed.4m.550nm");
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r["status"], "ran");
        let dir = out.join(r["dir"].as_str().unwrap());
        // Each run has its own folder with the usual outputs; its report's
        // params show the overrides took effect.
        let rep = json(&dir.join("report.json"));
        assert_eq!(rep["params"]["a"].as_str().unwrap(), ov[i].0);
        assert_eq!(rep["params"]["sun_zenith"].as_str().unwrap(), ov[i].1);
        assert_eq!(rep["scene_hash"], r["scene_hash"]);
        // The manifest holds the radiometer file's values exactly.
        let prof = json(&dir.join("profile.json"));
        let ed = prof["quantities"]["Ed"][1][0].as_f64().unwrap();
        assert_eq!(csv_rows[i][ed4].parse::<f64>().unwrap(), ed);
        let eu_above = prof["above_surface"]["Eu"][0].as_f64().unwrap();
        assert_eq!(
            csv_rows[i][col("profile.Eu.above.550nm")]
                .parse::<f64>()
                .unwrap(),
            eu_above
        );
    }
    // Physics sanity: more absorption, less light at 4 m.
    let v = |i: usize| csv_rows[i][ed4].parse::<f64>().unwrap();
    assert!(
        v(2) < v(0) && v(3) < v(1),
        "{} {} {} {}",
        v(0),
        v(1),
        v(2),
        v(3)
    );
}

#[test]
fn sweep_resumes_after_a_killed_run_and_force_reruns() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("sw");
    let so = out.to_str().unwrap();
    // Runs that scatter (and so build a photon map) take long enough to be
    // killed in the middle of the sweep.
    const SLOW: &[&str] = &["--set", "b=0.05 /m"];
    // Kill a sweep while it runs: wait for the first run's stamp, then kill.
    let mut child = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(sweep_args(so, SLOW))
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    let stamped = || {
        std::fs::read_dir(out.join("runs"))
            .map(|rd| {
                rd.flatten()
                    .filter(|e| e.path().join("run.json").exists())
                    .count()
            })
            .unwrap_or(0)
    };
    while stamped() == 0 && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    let done_before = stamped();
    assert!(
        (1..4).contains(&done_before),
        "killed after {done_before} runs"
    );
    // Resume: finished runs are skipped, the rest run.
    ok(&sweep_args(so, SLOW));
    let st = statuses(&out);
    assert_eq!(
        st.iter().filter(|s| *s == "cached").count(),
        done_before,
        "{st:?}"
    );
    assert_eq!(st.iter().filter(|s| *s == "ran").count(), 4 - done_before);
    let full = csv_without_time(&out.join("runs.csv"));

    // Everything unchanged: all cached, same table.
    ok(&sweep_args(so, SLOW));
    assert!(statuses(&out).iter().all(|s| s == "cached"));
    // A damaged output or a missing stamp (a run killed mid-write) reruns that run only.
    let rows = json(&out.join("runs.json"))["rows"].clone();
    let d1 = out.join(rows[1]["dir"].as_str().unwrap());
    let d2 = out.join(rows[2]["dir"].as_str().unwrap());
    std::fs::write(d1.join("profile.json"), "{ torn").unwrap();
    std::fs::remove_file(d2.join("run.json")).unwrap();
    ok(&sweep_args(so, SLOW));
    assert_eq!(statuses(&out), ["cached", "ran", "ran", "cached"]);
    // Reruns reproduce the same numbers.
    let mut again = csv_without_time(&out.join("runs.csv"));
    let s = again[0].iter().position(|h| h == "status").unwrap();
    let mut full2 = full.clone();
    for r in again.iter_mut().chain(full2.iter_mut()) {
        r.remove(s);
    }
    assert_eq!(again, full2);
    // A changed input (seed) reruns everything; so does --force.
    ok(&sweep_args(so, &[SLOW, &["--seed", "5"]].concat()));
    assert!(statuses(&out).iter().all(|s| s == "ran"));
    ok(&sweep_args(
        so,
        &[SLOW, &["--seed", "5", "--force"]].concat(),
    ));
    assert!(statuses(&out).iter().all(|s| s == "ran"));
}

#[test]
fn shards_and_merge_equal_the_single_machine_sweep() {
    let t = tempfile::tempdir().unwrap();
    let one = t.path().join("one");
    let many = t.path().join("many");
    let (s1, sm) = (one.to_str().unwrap(), many.to_str().unwrap());
    ok(&sweep_args(s1, &[]));
    for k in ["0/3", "1/3", "2/3"] {
        ok(&sweep_args(sm, &["--shard", k, "--threads", "1"]));
    }
    assert!(!many.join("runs.json").exists());
    let m0 = json(&many.join("runs.shard-0-of-3.json"));
    let idx: Vec<u64> = m0["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["index"].as_u64().unwrap())
        .collect();
    assert_eq!(idx, [0, 3]);
    // Incomplete merge: an error naming the missing runs.
    let part = t.path().join("part");
    std::fs::create_dir_all(&part).unwrap();
    std::fs::copy(
        many.join("runs.shard-0-of-3.json"),
        part.join("runs.shard-0-of-3.json"),
    )
    .unwrap();
    let o = shoal(&["merge", part.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("run(s) 1, 2"), "{}", stderr(&o));
    ok(&["merge", sm]);
    assert_same_sweep(&one, &many);
    // Manifests of a different sweep do not merge.
    let other = t.path().join("other");
    ok(&[
        "sweep",
        SLAB,
        "--vary",
        "a=0.2,0.4 /m",
        "-o",
        other.to_str().unwrap(),
        "--set",
        "photons=2000",
        "--set",
        "b=0 /m",
    ]);
    let o = shoal(&[
        "merge",
        sm,
        other.to_str().unwrap(),
        "-o",
        t.path().join("x").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("different sweeps"), "{}", stderr(&o));
}

#[test]
fn emit_writes_batch_jobs_that_call_the_shards() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("sw");
    let so = out.to_str().unwrap();
    let o = ok(&sweep_args(so, &["--emit", "slurm", "--shards", "2"]));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.starts_with("#!/bin/bash"), "{s}");
    assert!(s.contains("#SBATCH --array=0-1"), "{s}");
    assert!(s.contains("--shard \"${SLURM_ARRAY_TASK_ID}/2\""), "{s}");
    assert!(
        s.contains("'--set' ") || s.contains("--set 'depths=[1 m, 4 m]'"),
        "{s}"
    );
    assert!(!out.exists(), "--emit must not run anything");
    let o = ok(&sweep_args(so, &["--emit", "k8s"]));
    let k = String::from_utf8_lossy(&o.stdout);
    assert!(
        k.contains("completionMode: Indexed") && k.contains("completions: 4"),
        "{k}"
    );
    assert!(k.contains("--shard \"${JOB_COMPLETION_INDEX}/4\""), "{k}");
    // Resources from flags (the defaults fit a 2-CPU node), the directory
    // to start in, and the binary that emitted the job, not `shoal` on PATH.
    for line in [
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --mem=4G",
        "#SBATCH --time=12:00:00",
    ] {
        assert!(s.contains(line), "{line}: {s}");
    }
    assert!(s.contains("#SBATCH --chdir=/"), "{s}");
    assert!(s.contains("--dependency=afterany"), "{s}");
    assert!(
        k.contains("--threads 2") && k.contains("memory: \"4G\""),
        "{k}"
    );
    let o = ok(&sweep_args(
        so,
        &[
            "--emit",
            "slurm",
            "--job-cpus",
            "1",
            "--job-mem",
            "512M",
            "--job-time",
            "1-00:30:00",
        ],
    ));
    let s1 = String::from_utf8_lossy(&o.stdout);
    assert!(
        s1.contains("--cpus-per-task=1")
            && s1.contains("--mem=512M")
            && s1.contains("--time=1-00:30:00")
    );
    for bad in [
        ["--job-time", "5h"],
        ["--job-mem", "lots"],
        ["--job-cpus", "0"],
    ] {
        let o = shoal(&sweep_args(
            so,
            &[&["--emit", "slurm"][..], &bad[..]].concat(),
        ));
        assert_eq!(o.status.code(), Some(1), "{bad:?}");
    }
    // The emitted command, run by hand for one shard from another folder
    // (every path in it is absolute), works.
    let exe = env!("CARGO_BIN_EXE_shoal");
    let line = s
        .lines()
        .find(|l| l.starts_with(&format!("{exe} sweep")))
        .unwrap();
    let line = line
        .replace("${SLURM_ARRAY_TASK_ID}", "1")
        .replace("${SLURM_CPUS_PER_TASK:-2}", "1");
    let st = Command::new("sh")
        .arg("-c")
        .arg(&line)
        .current_dir("/")
        .output()
        .unwrap();
    assert!(st.status.success(), "{line}\n{}", stderr(&st));
    assert!(out.join("runs.shard-1-of-2.json").exists());
}

#[test]
fn sweep_block_in_the_scene_is_the_experiment_and_vary_extends_it() {
    let t = tempfile::tempdir().unwrap();
    let scene = t.path().join("lut.shoal");
    let text = std::fs::read_to_string(SLAB).unwrap()
        + "\nsweep {\n    a = [0.1 /m, 0.3 /m]\n    sun_zenith = [0 deg, 40 deg]\n}\n";
    std::fs::write(&scene, &text).unwrap();
    let sc = scene.to_str().unwrap();
    ok(&["check", sc]);
    let (blk, cli) = (t.path().join("blk"), t.path().join("cli"));
    let mut a = vec!["sweep", sc, "-o", blk.to_str().unwrap()];
    a.extend_from_slice(FAST);
    ok(&a);
    ok(&sweep_args(cli.to_str().unwrap(), &[]));
    // Same runs, same numbers as the same sweep given on the command line.
    let strip = |p: &Path| -> Vec<Vec<String>> {
        let (h, rows) = csv(p);
        let keep: Vec<usize> = (0..h.len())
            .filter(|&i| h[i].starts_with("profile.") || h[i] == "a" || h[i] == "sun_zenith")
            .collect();
        std::iter::once(h)
            .chain(rows)
            .map(|r| keep.iter().map(|&i| r[i].clone()).collect())
            .collect()
    };
    assert_eq!(strip(&blk.join("runs.csv")), strip(&cli.join("runs.csv")));
    // --vary replaces the block's axis of the same name.
    let one = t.path().join("one");
    let mut a = vec![
        "sweep",
        sc,
        "--vary",
        "a=0.2 /m",
        "-o",
        one.to_str().unwrap(),
    ];
    a.extend_from_slice(FAST);
    ok(&a);
    let rows = json(&one.join("runs.json"))["rows"]
        .as_array()
        .unwrap()
        .clone();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["overrides"][0], serde_json::json!(["a", "0.2 /m"]));
    // A bad value in the block is a compile error: nothing runs.
    std::fs::write(&scene, text.replace("0.3 /m]", "0.3 m]")).unwrap();
    let o = shoal(&["sweep", sc, "-o", t.path().join("bad").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("shoal::sweep::type"), "{}", stderr(&o));
    assert!(!t.path().join("bad").exists());
}

/// The slab scene with a tiny under-water camera (7 rows: uneven tiles).
fn camera_scene(dir: &Path) -> PathBuf {
    let p = dir.join("cam.shoal");
    let text = std::fs::read_to_string(SLAB).unwrap()
        + "\nsensor cam = camera {\n    position = (0 m, 0 m, -3 m)\n    look_at = (0 m, 0 m, 0 m)\n    up = (0, 1, 0)\n    fov = 100 deg\n    resolution = 8 x 7\n}\n";
    std::fs::write(&p, text).unwrap();
    p
}

const CAM: &[&str] = &["--set", "photons=20000", "--set", "depths=[1 m, 4 m]"];

#[test]
fn photon_map_round_trip_and_tiles_merge_bit_identical_to_one_render() {
    let t = tempfile::tempdir().unwrap();
    let scene = camera_scene(t.path());
    let sc = scene.to_str().unwrap();
    let d = |n: &str| t.path().join(n).to_string_lossy().into_owned();
    ok(&[&["render", sc, "-o", &d("one"), "--quality", "draft"], CAM].concat());
    let map = d("map.bin");
    ok(&[&["photons", sc, "-o", &map, "--quality", "draft"], CAM].concat());
    let bytes = std::fs::read(&map).unwrap();
    assert_eq!(&bytes[..8], b"SHOALPHM");
    // Loaded map: every output identical to the render that traced its own.
    ok(&[
        &["render", sc, "--photon-map", &map, "-o", &d("loaded")],
        CAM,
    ]
    .concat());
    let same = |a: &str, b: &str, f: &str| {
        let (x, y) = (Path::new(a).join(f), Path::new(b).join(f));
        assert!(
            std::fs::read(&x).unwrap() == std::fs::read(&y).unwrap(),
            "{} and {} differ",
            x.display(),
            y.display()
        );
    };
    for f in [
        "cam.exr",
        "cam.img",
        "cam.png",
        "profile.json",
        "profile.csv",
    ] {
        same(&d("one"), &d("loaded"), f);
    }
    // Three tiles (rows 3 + 2 + 2), one at another thread count, then stitched.
    let mut tiles = Vec::new();
    for k in 0..3 {
        let dir = d(&format!("tile{k}"));
        let spec = format!("{k}/3");
        let th = if k == 1 { "1" } else { "2" };
        ok(&[
            &[
                "render",
                sc,
                "--photon-map",
                &map,
                "--tiles",
                &spec,
                "--threads",
                th,
                "-o",
                &dir,
            ],
            CAM,
        ]
        .concat());
        let meta = json(&Path::new(&dir).join("tile.json"));
        assert_eq!(
            meta["cameras"][0]["y1"].as_u64().unwrap() - meta["cameras"][0]["y0"].as_u64().unwrap(),
            [3, 2, 2][k]
        );
        assert!(!Path::new(&dir).join("cam.exr").exists());
        tiles.push(dir);
    }
    // A missing tile is an error, not a partial image.
    let o = shoal(&["merge", &tiles[0], &tiles[2], "-o", &d("bad")]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("missing tile(s) 1 of 3"),
        "{}",
        stderr(&o)
    );
    ok(&[
        "merge",
        &tiles[2],
        &tiles[0],
        &tiles[1],
        "-o",
        &d("stitched"),
    ]);
    for f in ["cam.exr", "cam.hdr", "cam.img", "cam.png"] {
        same(&d("one"), &d("stitched"), f);
    }
    // Each tile's report, written last, lists its files; the stitched
    // folder's lists the stitched images.
    let r = json(&Path::new(&tiles[1]).join("report.json"));
    assert!(r["outputs"]["cam.tile-1-of-3.exr"].is_string(), "{r}");
    assert!(r["outputs"]["tile.json"].is_string(), "{r}");
    let r = json(&t.path().join("stitched/report.json"));
    let digest = |f: &str| {
        shoal::output::report::sha256_hex(
            &std::fs::read(t.path().join("stitched").join(f)).unwrap(),
        )
    };
    assert_eq!(
        r["outputs"]["cam.exr"].as_str(),
        Some(digest("cam.exr").as_str())
    );
    assert_eq!(r["stitched_tiles"], 3);
    // A tile whose image is not the one its report lists (an interrupted
    // re-render), or that has no report, is refused, not stitched.
    let tile1 = Path::new(&tiles[1]);
    let exr = tile1.join("cam.tile-1-of-3.exr");
    let good = std::fs::read(&exr).unwrap();
    let mut other = good.clone();
    *other.last_mut().unwrap() ^= 1;
    std::fs::write(&exr, &other).unwrap();
    let o = shoal(&["merge", &tiles[0], &tiles[1], &tiles[2], "-o", &d("bad2")]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("not the file its report lists"),
        "{}",
        stderr(&o)
    );
    std::fs::write(&exr, &good).unwrap();
    std::fs::remove_file(tile1.join("report.json")).unwrap();
    let o = shoal(&["merge", &tiles[0], &tiles[1], &tiles[2], "-o", &d("bad3")]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("has no report"), "{}", stderr(&o));
    // The pixels are real data, not all zeros.
    let (img, _) = shoal::output::exr::read_exr(&t.path().join("stitched/cam.exr")).unwrap();
    assert!(img.data().iter().any(|v| *v > 0.0));
}

#[test]
fn photon_map_files_that_are_foreign_old_damaged_or_for_another_scene_are_refused() {
    let t = tempfile::tempdir().unwrap();
    let scene = camera_scene(t.path());
    let sc = scene.to_str().unwrap();
    let p = |n: &str| t.path().join(n).to_string_lossy().into_owned();
    let b0 = ["--set", "b=0 /m"];
    ok(&[&["photons", sc, "-o", &p("map.bin")], CAM, &b0].concat());
    let good = std::fs::read(p("map.bin")).unwrap();
    let mut old = good.clone();
    old[8..12].copy_from_slice(&0u32.to_le_bytes());
    std::fs::write(p("old.bin"), &old).unwrap();
    std::fs::write(p("short.bin"), &good[..good.len() / 2]).unwrap();
    let mut flipped = good.clone();
    let mid = flipped.len() - 40;
    flipped[mid] ^= 1;
    std::fs::write(p("flipped.bin"), &flipped).unwrap();
    std::fs::write(p("foreign.bin"), b"P6\n8 8\n255\n just some other file").unwrap();
    // A band index past the scene's, with the checksum made to match (in a
    // map that stores photons: the b = 0 one stores none).
    ok(&[&["photons", sc, "-o", &p("scattering.bin")], CAM].concat());
    let mut forged = std::fs::read(p("scattering.bin")).unwrap();
    let last = forged.len() - 32 - 24;
    forged[last + 20..last + 22].copy_from_slice(&999u16.to_le_bytes());
    let n = forged.len() - 32;
    let sum = <sha2::Sha256 as sha2::Digest>::digest(&forged[..n]);
    forged[n..].copy_from_slice(&sum);
    std::fs::write(p("forged.bin"), &forged).unwrap();
    let cases: &[(&str, &[&str], &str)] = &[
        ("foreign.bin", &[], "not a Shoal photon map"),
        ("old.bin", &[], "format version 0"),
        ("short.bin", &[], "truncated or damaged"),
        ("flipped.bin", &[], "truncated or damaged"),
        ("map.bin", &["--set", "a=0.3 /m"], "different scene"),
        (
            "map.bin",
            &["--seed", "7"],
            "seed 1, but this run asks for 7",
        ),
        ("missing.bin", &[], "cannot read"),
        ("/dev/zero", &[], "not a regular file"),
    ];
    for (file, extra, msg) in cases {
        let o = shoal(
            &[
                &["render", sc, "--photon-map", &p(file), "-o", &p("out")],
                CAM,
                &b0,
                extra,
            ]
            .concat(),
        );
        assert_eq!(o.status.code(), Some(1), "{file}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(msg),
            "{file}: expected `{msg}` in {}",
            stderr(&o)
        );
        assert!(!stderr(&o).contains("panicked"));
    }
    let o = shoal(
        &[
            &[
                "render",
                sc,
                "--photon-map",
                &p("forged.bin"),
                "-o",
                &p("out"),
            ],
            CAM,
        ]
        .concat(),
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("values out of range"), "{}", stderr(&o));
    assert!(!t.path().join("out").exists());
    // The good file still works.
    ok(&[
        &["render", sc, "--photon-map", &p("map.bin"), "-o", &p("out")],
        CAM,
        &b0,
    ]
    .concat());
}

/// `--photons` and `--threads` out of their stated ranges are refused
/// before anything runs (`--photons 0` used to size a 50 M-photon map from
/// an empty pass 1; `--threads 100000` ignored the pool's error).
#[test]
fn bad_photon_and_thread_counts_are_refused() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("counts");
    for (flag, bad) in [
        ("--photons", "0"),
        ("--photons", "1e15"),
        ("--photons", "2.5"),
        ("--threads", "0"),
        ("--threads", "100000"),
    ] {
        let o = shoal(&[
            "render",
            "lang_examples/validation/slab.shoal",
            flag,
            bad,
            "-o",
            dir.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(1), "{flag} {bad}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("takes a whole number from 1 to"),
            "{flag} {bad}: {err}"
        );
        assert!(!dir.join("report.json").exists());
    }
}

/// Each bad value of `flag` is refused as a user error (exit 1) before
/// anything is written to `dir`.
fn refused(flag: &str, bad: &[&str], dir: &std::path::Path) {
    for v in bad {
        let o = shoal(&[
            "render",
            "lang_examples/validation/slab_camera.shoal",
            flag,
            v,
            "-o",
            dir.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(1), "{flag} {v}");
        assert!(!dir.join("report.json").exists());
    }
}

/// `--map-photons` sizes the photon map (the preset's size otherwise), and
/// a count it cannot hold is refused before anything is allocated.
#[test]
fn map_photons_sizes_the_map_and_bad_counts_are_refused() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("map_photons");
    refused("--map-photons", &["0", "1e12", "abc"], &dir);
    let o = ok(&[
        "render",
        "lang_examples/validation/slab_camera.shoal",
        "--set",
        "resolution=8",
        "--photons",
        "20000",
        "--map-photons",
        "30000",
        "-o",
        dir.to_str().unwrap(),
    ]);
    drop(o);
    let stored = json(&dir.join("report.json"))["photons_stored"]
        .as_u64()
        .unwrap();
    assert!((25_000..40_000).contains(&stored), "stored {stored}");
}

/// `--spp` sets the camera rays per pixel (the preset's otherwise), as the
/// report records, and a count out of 1..=4096 is refused.
#[test]
fn spp_sets_the_camera_rays_and_bad_counts_are_refused() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("spp");
    refused("--spp", &["0", "5000", "two"], &dir);
    let spp = |args: &[&str]| {
        let mut a = vec![
            "render",
            "lang_examples/validation/slab_camera.shoal",
            "--set",
            "resolution=8",
            "--photons",
            "20000",
            "-o",
            dir.to_str().unwrap(),
        ];
        a.extend_from_slice(args);
        drop(ok(&a));
        json(&dir.join("report.json"))["quality"]["samples_per_pixel"]
            .as_u64()
            .unwrap()
    };
    assert_eq!(spp(&["--spp", "3"]), 3);
    assert_eq!(spp(&["--quality", "draft"]), 1);
}

/// A sweep's size is counted before anything is compiled, without overflow,
/// and refused over `--max-runs` (16 values on 64 axes wrapped the count to
/// 0 and "succeeded"; 10⁶ combinations were compiled one by one, silently).
#[test]
fn sweeps_too_large_to_run_are_refused_before_compiling() {
    let t = tempfile::tempdir().unwrap();
    let mut text = std::fs::read_to_string(SLAB).unwrap();
    for k in 0..64 {
        text += &format!("param p{k} = 1\n");
    }
    let scene = t.path().join("many.shoal");
    std::fs::write(&scene, text).unwrap();
    let values: String = (1..=16)
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join(",");
    let mut args = vec!["sweep".to_string(), scene.to_string_lossy().into_owned()];
    for k in 0..64 {
        args.push("--vary".into());
        args.push(format!("p{k}={values}"));
    }
    args.extend([
        "-o".into(),
        t.path().join("out").to_string_lossy().into_owned(),
    ]);
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = shoal(&argv);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("more than 10^19 combinations"),
        "{}",
        stderr(&o)
    );
    // Within the count, the limit is the flag's.
    let out = t.path().join("out");
    let small = [
        "sweep",
        scene.to_str().unwrap(),
        "--vary",
        "p0=1,2",
        "--vary",
        "p1=1,2",
        "--max-runs",
        "3",
        "-o",
        out.to_str().unwrap(),
    ];
    let o = shoal(&small);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("4 combinations (2 × 2), more than the 3 allowed"),
        "{}",
        stderr(&o)
    );
    assert!(!t.path().join("out").exists());
}

/// A `tile.json` is checked before anything is allocated or read through it.
#[test]
fn forged_tile_descriptions_are_refused() {
    let t = tempfile::tempdir().unwrap();
    let cases = [
        (
            r#""k": 0, "n": 1000000000000, "cameras": []"#,
            "out of range",
        ),
        (
            r#""k": 0, "n": 1, "cameras": [{"name": "cam", "width": 1000000, "height": 1000000, "y0": 0, "y1": 1000000, "file": "cam.exr"}]"#,
            "out of range",
        ),
        (
            r#""k": 0, "n": 1, "cameras": [{"name": "cam", "width": 8, "height": 8, "y0": 0, "y1": 8, "file": "../../secret.exr"}]"#,
            "not a file in the tile's folder",
        ),
    ];
    for (i, (body, says)) in cases.iter().enumerate() {
        let dir = t.path().join(format!("tile{i}"));
        std::fs::create_dir_all(&dir).unwrap();
        let meta = format!(r#"{{"scene_hash": "x", "seed": 1, {body}}}"#);
        std::fs::write(dir.join("tile.json"), meta).unwrap();
        let out = t.path().join(format!("out{i}"));
        let o = shoal(&["merge", dir.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{body}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{body}: {}", stderr(&o));
    }
}

/// An output path that cannot be written is the user's mistake, found
/// before any work: exit 1 at once, not exit 2 after the render.
#[test]
fn unwritable_outputs_are_refused_before_any_work() {
    let t = tempfile::tempdir().unwrap();
    let file = t.path().join("taken");
    std::fs::write(&file, "not a folder").unwrap();
    let f = file.to_str().unwrap();
    let below = file.join("out");
    let b = below.to_str().unwrap();
    let slab = "lang_examples/validation/slab.shoal";
    let runs: [&[&str]; 5] = [
        &["render", slab, "-o", f],
        &["render", slab, "-o", b],
        &["sweep", slab, "--vary", "a=0.1,0.2 /m", "-o", f],
        &["photons", slab, "-o", t.path().to_str().unwrap()],
        &["watch", slab, "--once", "-o", f],
    ];
    for args in runs {
        let o = shoal(args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("not a folder") || stderr(&o).contains("is a folder"),
            "{args:?}: {}",
            stderr(&o)
        );
        assert!(
            !stderr(&o).contains("rendered"),
            "{args:?} ran: {}",
            stderr(&o)
        );
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "not a folder");
}

/// Whether `dir` holds one run's complete set of outputs: a report, and
/// every file it lists with the hash it gives. None when there is no report.
fn complete_set(dir: &Path) -> Option<Result<(), String>> {
    let text = std::fs::read_to_string(dir.join("report.json")).ok()?;
    let report: serde_json::Value = serde_json::from_str(&text).ok()?;
    let outputs = report["outputs"].as_object().cloned().unwrap_or_default();
    Some((|| {
        if outputs.is_empty() {
            return Err("the report lists no outputs".to_string());
        }
        for (name, hash) in &outputs {
            let bytes = std::fs::read(dir.join(name)).map_err(|e| format!("{name}: {e}"))?;
            let have = <sha2::Sha256 as sha2::Digest>::digest(&bytes);
            let have: String = have.iter().map(|b| format!("{b:02x}")).collect();
            if hash.as_str() != Some(have.as_str()) {
                return Err(format!("{name} is not the file the report lists"));
            }
        }
        Ok(())
    })())
}

/// A run killed while writing its outputs never leaves a report beside
/// files of another run: the old report goes first, the new one (listing
/// every file and its hash) comes last, and the next run removes the dead
/// run's temporary files.
#[test]
fn a_run_killed_while_writing_leaves_no_report_over_a_mixed_set() {
    let t = tempfile::tempdir().unwrap();
    let scene = camera_scene(t.path());
    let sc = scene.to_str().unwrap();
    let out = t.path().join("out");
    let o = out.to_str().unwrap();
    let args = [&["render", sc, "-o", o], CAM].concat();
    ok(&args);
    assert_eq!(complete_set(&out), Some(Ok(())));
    let mut interrupted = 0;
    for (k, offset_ms) in [0u64, 37, 81, 133, 190, 251, 317, 420]
        .into_iter()
        .enumerate()
    {
        // Another seed each time, so every run's files differ from the last.
        let seed = (k + 2).to_string();
        let mut child = Command::new(env!("CARGO_BIN_EXE_shoal"))
            .args([&args[..], &["--seed", &seed]].concat())
            .env("SHOAL_WRITE_PAUSE_MS", "60")
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // Writing starts when the old report goes.
        let t0 = std::time::Instant::now();
        while out.join("report.json").exists() && t0.elapsed().as_secs() < 60 {
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        std::thread::sleep(std::time::Duration::from_millis(offset_ms));
        child.kill().unwrap();
        child.wait().unwrap();
        match complete_set(&out) {
            None => interrupted += 1,
            Some(r) => assert!(r.is_ok(), "kill at +{offset_ms} ms: {r:?}"),
        }
    }
    // The pauses make the writing last ~300 ms: most kills land inside it.
    assert!(
        interrupted >= 4,
        "only {interrupted} kills landed while writing"
    );
    ok(&args);
    assert_eq!(complete_set(&out), Some(Ok(())));
    let stale: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(stale.is_empty(), "{stale:?}");
}

/// The scene's path spelt another way is the same scene: a resumed sweep
/// reuses every run (the hashes held the path as written).
#[test]
fn a_sweep_resumed_from_another_spelling_of_the_path_reuses_its_runs() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("sw");
    let so = out.to_str().unwrap();
    ok(&sweep_args(so, &[]));
    assert!(statuses(&out).iter().all(|s| s == "ran"));
    let other = format!("./lang_examples/../{SLAB}");
    let mut args = sweep_args(so, &[]);
    args[1] = &other;
    ok(&args);
    assert!(
        statuses(&out).iter().all(|s| s == "cached"),
        "{:?}",
        statuses(&out)
    );
}

/// Whether a tool this test needs is there; without it the test is skipped
/// with a message, unless `require` (an environment variable `.ci/run`
/// sets once it has installed the tool) says it must run.
fn have(tool: &str, probe: &[&str], require: &str) -> bool {
    let ok = Command::new(tool)
        .args(probe)
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var_os(require).is_none(),
            "{require} is set but `{tool}` does not answer"
        );
        eprintln!(
            "skipped: `{tool}` is not installed or does not answer here (tools/slurm_single_node.sh starts Slurm; `pip install kubernetes-validate` validates manifests (python3 -m kubernetes_validate); .ci/run does both)"
        );
    }
    ok
}

/// Polls `squeue` until none of `jobs` is queued or running (at most 5 min).
fn wait_for_slurm(jobs: &[&str]) {
    let t0 = std::time::Instant::now();
    while t0.elapsed().as_secs() < 300 {
        let q = Command::new("squeue")
            .args(["-h", "-o", "%i", "-j", &jobs.join(",")])
            .output()
            .unwrap();
        if String::from_utf8_lossy(&q.stdout).trim().is_empty() {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(500));
    }
    panic!("Slurm jobs {jobs:?} still queued after 5 min");
}

/// `scontrol`'s `JobState` and `ExitCode` of every task of a job.
fn slurm_states(job: &str) -> Vec<String> {
    let o = Command::new("scontrol")
        .args(["show", "job", job, "-o"])
        .output()
        .unwrap();
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| {
            l.split_whitespace()
                .filter(|w| w.starts_with("JobState=") || w.starts_with("ExitCode="))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect()
}

/// The emitted job array and the documented merge recipe, submitted as
/// they are to a real (one-node) Slurm from another folder, give the local
/// sweep's table and byte-identical run outputs. Skipped where Slurm does
/// not run (`.ci/run` starts it with tools/slurm_single_node.sh).
#[test]
fn slurm_runs_the_emitted_array_and_merge_like_a_local_sweep() {
    if !have("sinfo", &["-h"], "SHOAL_REQUIRE_SLURM") {
        return;
    }
    let t = tempfile::tempdir().unwrap();
    let (local, cluster) = (t.path().join("local"), t.path().join("cluster"));
    ok(&sweep_args(local.to_str().unwrap(), &[]));
    // Tasks ask for what the test node has (1 CPU, 200 MB of its 1 GB).
    let limits = [
        "--emit",
        "slurm",
        "--shards",
        "3",
        "--job-cpus",
        "1",
        "--job-mem",
        "200M",
        "--job-time",
        "0:10:00",
    ];
    // Emitted from a folder of the test's own (the job starts there and
    // leaves its logs there), with the scene given by its absolute path.
    let slab = Path::new(env!("CARGO_MANIFEST_DIR")).join(SLAB);
    let args: Vec<&str> = sweep_args(cluster.to_str().unwrap(), &limits)
        .into_iter()
        .map(|a| if a == SLAB { slab.to_str().unwrap() } else { a })
        .collect();
    let o = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(&args)
        .current_dir(t.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let script = t.path().join("sweep.sbatch");
    std::fs::write(&script, &o.stdout).unwrap();
    let recipe = String::from_utf8_lossy(&o.stdout)
        .lines()
        .find_map(|l| l.strip_prefix("#   sbatch --dependency=afterany:$jobid "))
        .expect("the merge recipe")
        .to_string();
    // Submitted from elsewhere: the job must not depend on the folder.
    let elsewhere = tempfile::tempdir().unwrap();
    let sbatch = |args: &str| {
        let o = Command::new("sh")
            .arg("-c")
            .arg(format!("sbatch --parsable {args}"))
            .current_dir(elsewhere.path())
            .output()
            .unwrap();
        assert!(o.status.success(), "sbatch {args}: {}", stderr(&o));
        String::from_utf8_lossy(&o.stdout).trim().to_string()
    };
    let array = sbatch(&script.display().to_string());
    let merge = sbatch(&format!("--dependency=afterany:{array} {recipe}"));
    wait_for_slurm(&[&array, &merge]);
    let tasks = slurm_states(&array);
    assert_eq!(tasks.len(), 3, "{tasks:?}");
    for s in tasks.iter().chain(&slurm_states(&merge)) {
        assert_eq!(s, "JobState=COMPLETED ExitCode=0:0", "array {tasks:?}");
    }
    assert_same_sweep(&local, &cluster);
}

/// The emitted Kubernetes Indexed Job is valid against the Kubernetes API
/// schema (strict: no unknown fields), checked offline by the
/// `kubernetes-validate` package. Skipped where it is not installed.
#[test]
fn the_kubernetes_job_passes_the_api_schema() {
    let validator = ["-m", "kubernetes_validate"];
    let probe = [&validator[..], &["--version"]].concat();
    if !have("python3", &probe, "SHOAL_REQUIRE_K8S_VALIDATE") {
        return;
    }
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("sw");
    let o = ok(&sweep_args(
        out.to_str().unwrap(),
        &["--emit", "k8s", "--shards", "3", "--job-mem", "1G"],
    ));
    let manifest = t.path().join("job.yaml");
    std::fs::write(&manifest, &o.stdout).unwrap();
    let v = Command::new("python3")
        .args(validator)
        .arg("--strict")
        .arg(&manifest)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&v.stdout).into_owned() + &stderr(&v);
    assert!(v.status.success() && said.contains("passed"), "{said}");
    // And the validator does catch a broken manifest.
    let broken = String::from_utf8_lossy(&o.stdout).replace("completions: 3", "completions: three");
    std::fs::write(&manifest, broken).unwrap();
    let v = Command::new("python3")
        .args(validator)
        .arg("--strict")
        .arg(&manifest)
        .output()
        .unwrap();
    assert!(!v.status.success(), "a string completion count passed");
}
