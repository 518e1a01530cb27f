//! The `shoal` command line.
use clap::{CommandFactory, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "shoal",
    version,
    about = "Spectral photon-map simulation of light in coastal waters"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

/// What a scene is compiled with: `--set NAME=EXPR` and `--allow-path DIR`, repeatable.
#[derive(clap::Args, Clone)]
struct Sets {
    /// Override a scene param with a Shoal expression, e.g. --set wind=8m/s
    #[arg(long = "set", value_name = "NAME=EXPR")]
    set: Vec<String>,
    /// Let the scene read files in DIR too (by default only its own folder tree)
    #[arg(long = "allow-path", value_name = "DIR")]
    allow_path: Vec<PathBuf>,
}

#[derive(Clone, Copy, ValueEnum)]
enum Emit {
    Ir,
    Plan,
}

/// How pass 1 estimates Eu and Eou.
#[derive(Clone, Copy, ValueEnum)]
enum UpwellingArg {
    Expected,
    Crossings,
}

/// A feature switched on or off from the command line.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Switch {
    On,
    Off,
}

#[derive(Clone, Copy, ValueEnum)]
enum IntegratorArg {
    /// Spectral photon map + ray march (the method)
    PhotonMap,
    /// Brute-force backward path tracer (the reference: slow, unbiased)
    Path,
}

#[derive(Clone, Copy, ValueEnum)]
enum SchedulerArg {
    Slurm,
    K8s,
}

#[derive(Clone, Copy, ValueEnum)]
enum QualityArg {
    Draft,
    Standard,
    Final,
}

impl QualityArg {
    fn ir(self) -> shoal::scene::ir::Quality {
        match self {
            QualityArg::Draft => shoal::scene::ir::Quality::Draft,
            QualityArg::Standard => shoal::scene::ir::Quality::Standard,
            QualityArg::Final => shoal::scene::ir::Quality::Final,
        }
    }
}

#[derive(Subcommand)]
enum Cmd {
    /// Check scene files and print diagnostics (exit 0 clean, 1 on errors)
    Check {
        files: Vec<PathBuf>,
        #[command(flatten)]
        sets: Sets,
    },
    /// Compile a scene and print its scene graph (or effects plan) as JSON
    Compile {
        file: PathBuf,
        #[arg(long, value_enum, default_value = "ir")]
        emit: Emit,
        #[command(flatten)]
        sets: Sets,
    },
    /// Render a scene into DIR: radiometer profiles (NAME.json, NAME.csv, NAME.nc), camera
    /// images (NAME.exr spectral OpenEXR, NAME.hdr + NAME.img ENVI, NAME.nc NetCDF, NAME.png preview)
    /// and report.json
    Render {
        file: PathBuf,
        /// Output directory
        #[arg(short = 'o', long = "out", default_value = "out")]
        out: PathBuf,
        #[command(flatten)]
        sets: Sets,
        /// Random seed (overrides the scene's)
        #[arg(long)]
        seed: Option<u64>,
        /// Worker threads, 1 to 1024 (results are identical for any count)
        #[arg(long, value_parser = parse_threads)]
        threads: Option<usize>,
        /// Quality preset
        #[arg(long, value_enum)]
        quality: Option<QualityArg>,
        /// Pass-1 photons to shoot, 1 to 10^10, e.g. 2e6 (overrides the preset
        /// and the scene); the photon map's size is set by --map-photons
        #[arg(long, value_parser = parse_photons)]
        photons: Option<u64>,
        /// Photons stored in the volume photon map (overrides the quality
        /// preset's): its density sets camera images' noise; 1000 to 100 M
        #[arg(long, value_parser = parse_map_photons)]
        map_photons: Option<u64>,
        /// Camera rays per pixel, 1 to 4096 (overrides the quality preset's:
        /// draft 1, standard 2, final 8)
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
        spp: Option<u32>,
        /// Relative standard error every radiometer value must reach, e.g. 2% or 0.02
        /// (pass-1 photons chosen from a pilot run; instead of the preset's target)
        #[arg(long, value_parser = parse_fraction)]
        target_error: Option<f64>,
        /// Splitting and Russian roulette at depth planes in target-driven
        /// runs, so deep radiometer values reach the target (docs/accuracy.md)
        #[arg(long, value_enum, default_value = "on")]
        splitting: Switch,
        /// Eu and Eou from the expected upward crossings of each collision's
        /// next flight (`expected`), or from counted crossings alone
        #[arg(long, value_enum, default_value = "expected")]
        upwelling: UpwellingArg,
        /// Radiance integrator (overrides the scene's `render { integrator }`)
        #[arg(long, value_enum)]
        integrator: Option<IntegratorArg>,
        /// Read pass 1 and the photon map from a file `shoal photons` wrote
        #[arg(long, value_name = "FILE")]
        photon_map: Option<PathBuf>,
        /// Render only camera tile K of N (row bands, K from 0); `shoal merge` stitches them
        #[arg(long, value_name = "K/N")]
        tiles: Option<String>,
        /// No progress bars and no summary of passes (warnings and errors still print)
        #[arg(short, long)]
        quiet: bool,
        /// Progress and the result as JSON lines on stdout (docs/experiments.md); no bars
        #[arg(long)]
        json: bool,
    },
    /// Trace pass 1 and the photon map once and save them (for --photon-map)
    Photons {
        /// Scene file
        file: PathBuf,
        /// The map file to write
        #[arg(short = 'o', long = "out")]
        out: PathBuf,
        #[command(flatten)]
        sets: Sets,
        /// Random seed (overrides the scene's)
        #[arg(long)]
        seed: Option<u64>,
        /// Worker threads, 1 to 1024 (results are identical for any count)
        #[arg(long, value_parser = parse_threads)]
        threads: Option<usize>,
        /// Quality preset
        #[arg(long, value_enum)]
        quality: Option<QualityArg>,
        /// Photons to shoot, 1 to 10^10, e.g. 2e6 (overrides the preset and the scene)
        #[arg(long, value_parser = parse_photons)]
        photons: Option<u64>,
        /// No progress bars (warnings and errors still print)
        #[arg(short, long)]
        quiet: bool,
    },
    /// Watch a scene and everything it imports; re-render on save, reusing the
    /// photon map when only sensors changed (preview first, then refine)
    Watch {
        file: PathBuf,
        /// Output directory
        #[arg(short = 'o', long = "out", default_value = "out")]
        out: PathBuf,
        #[command(flatten)]
        sets: Sets,
        /// Random seed (overrides the scene's)
        #[arg(long)]
        seed: Option<u64>,
        /// Quality of the last stage
        #[arg(long, value_enum)]
        quality: Option<QualityArg>,
        /// Photons to shoot, 1 to 10^10, e.g. 2e6 (overrides the preset and the scene)
        #[arg(long, value_parser = parse_photons)]
        photons: Option<u64>,
        /// Worker threads, 1 to 1024 (results are identical for any count)
        #[arg(long, value_parser = parse_threads)]
        threads: Option<usize>,
        /// Render once (all stages) and exit
        #[arg(long)]
        once: bool,
    },
    /// Performance benchmarks: pass-1 throughput (1 and all threads), photon-map build
    /// and query rates, bytes per stored photon; `bench accuracy` for error against time
    #[command(args_conflicts_with_subcommands = true)]
    Bench {
        #[command(subcommand)]
        what: Option<BenchCmd>,
        /// Scene whose pass 1 is timed
        #[arg(default_value = "lang_examples/validation/slab.shoal")]
        file: PathBuf,
        /// Photons to shoot
        #[arg(long, default_value_t = 2_000_000)]
        photons: u64,
        #[command(flatten)]
        sets: Sets,
        /// Instead: what the effects plan saves — each skipped pass forced on,
        /// pass 1 timed both ways, on every example (or on FILE if given)
        #[arg(long)]
        skip: bool,
    },
    /// Print shell completions
    Completions { shell: clap_complete::Shell },
    /// Lay out scene files the house way (indentation, spaces around `=` and
    /// after `,`; comments and strings kept): rewrites them in place
    Fmt {
        files: Vec<PathBuf>,
        /// Write nothing: list the files that would change, exit 1 if any
        #[arg(long)]
        check: bool,
        /// Print the formatted text instead of rewriting the files
        #[arg(long, conflicts_with = "check")]
        stdout: bool,
    },
    /// Run the language server over stdio, for editors: live diagnostics,
    /// hover, go to definition, completion (docs/editors.md)
    Lsp,
    /// Run a parameter sweep: the cartesian product of --vary axes (and the scene's
    /// sweep block), each run in DIR/runs/NAME, a manifest DIR/runs.json + runs.csv
    Sweep {
        /// Scene file
        file: PathBuf,
        /// Sweep a param over values: NAME=V1,V2,… (a trailing unit applies to bare numbers)
        #[arg(long = "vary", value_name = "NAME=V1,V2,…")]
        vary: Vec<String>,
        /// Sweep folder
        #[arg(short = 'o', long = "out")]
        out: PathBuf,
        #[command(flatten)]
        sets: Sets,
        /// Random seed (overrides the scene's)
        #[arg(long)]
        seed: Option<u64>,
        /// Worker threads, 1 to 1024 (results are identical for any count)
        #[arg(long, value_parser = parse_threads)]
        threads: Option<usize>,
        /// Quality preset
        #[arg(long, value_enum)]
        quality: Option<QualityArg>,
        /// Photons to shoot, 1 to 10^10, e.g. 2e6 (overrides the preset and the scene)
        #[arg(long, value_parser = parse_photons)]
        photons: Option<u64>,
        /// Rerun every run, even those whose inputs and outputs are unchanged
        #[arg(long)]
        force: bool,
        /// Run only shard K of N (runs with index mod N = K; K from 0)
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
        /// Print a batch job (Slurm job array, Kubernetes Indexed Job) running the shards, instead of running
        #[arg(long, value_enum)]
        emit: Option<SchedulerArg>,
        /// Shards in the emitted job (default: one per run)
        #[arg(long, value_name = "N")]
        shards: Option<usize>,
        /// CPUs per task of the emitted job (its --threads)
        #[arg(long, value_name = "N", default_value_t = 2, value_parser = clap::value_parser!(u16).range(1..=1024))]
        job_cpus: u16,
        /// Memory per task of the emitted job, e.g. 4G
        #[arg(long, value_name = "MEM", default_value = "4G")]
        job_mem: String,
        /// Wall time per task of the emitted job, [D-]HH:MM:SS
        #[arg(long, value_name = "TIME", default_value = "12:00:00")]
        job_time: String,
        /// Refuse a sweep of more combinations than this (each is compiled before any runs)
        #[arg(long, value_name = "N", default_value_t = shoal::experiment::sweep::DEFAULT_MAX_RUNS)]
        max_runs: usize,
    },
    /// Merge sweep shard manifests (folders or runs*.json) into one, or stitch camera tiles
    Merge {
        /// Sweep folders (or runs*.json files), or camera tile folders
        inputs: Vec<PathBuf>,
        /// Output folder (default for manifests: the first input folder)
        #[arg(short = 'o', long = "out")]
        out: Option<PathBuf>,
    },
    /// Explain what differs between two runs' inputs (from their report.json)
    Diff {
        /// Run folder (or its report.json)
        run_a: PathBuf,
        /// Run folder (or its report.json)
        run_b: PathBuf,
    },
}

#[derive(Subcommand)]
enum BenchCmd {
    /// Error against a reference and wall time at each setting of each knob:
    /// a CSV and an error-versus-time plot (PNG, SVG) in DIR
    Accuracy {
        file: PathBuf,
        /// KNOB=V1,V2,… with KNOB one of photons, search, step, blur,
        /// boundary, expansion, truncation, deflection, kernel, perband, sun, beam, cache,
        /// floor_cache, paths,
        /// target, target_analog, upwelling, lwpeak, lwcone, photons_deltam (repeatable; one curve per knob)
        #[arg(long = "sweep", value_name = "KNOB=VALUES")]
        sweeps: Vec<String>,
        /// `path` (the brute-force path tracer at high sample count) or a
        /// directory written by an earlier `shoal render`
        #[arg(long, default_value = "path")]
        reference: String,
        /// Paths per radiometer depth for the path reference
        #[arg(long, default_value_t = 1_000_000)]
        reference_paths: u64,
        /// Paths per pixel for the path reference
        #[arg(long, default_value_t = 256)]
        reference_spp: u32,
        /// Photons for the reference's irradiances (pass 1)
        #[arg(long, default_value_t = 20_000_000)]
        reference_photons: u64,
        /// Renders per setting, with different seeds (bias/noise split)
        #[arg(long, default_value_t = 3)]
        repeats: u32,
        /// Pass-1 photons of every run whose knob is not `photons`
        #[arg(long, default_value_t = 1_000_000)]
        photons: u64,
        /// Quality preset the knobs are varied from
        #[arg(long, value_enum, default_value = "standard")]
        quality: QualityArg,
        #[arg(short = 'o', long = "out", default_value = "out/accuracy")]
        out: PathBuf,
        #[command(flatten)]
        sets: Sets,
    },
}

fn parse_sets(sets: &Sets) -> Result<Vec<(String, String)>, String> {
    sets.set
        .iter()
        .map(|s| match s.split_once('=') {
            Some((n, v)) if !n.trim().is_empty() => Ok((n.trim().to_string(), v.to_string())),
            _ => Err(format!("--set expects NAME=EXPR, got `{s}`")),
        })
        .collect()
}

fn print_diags(c: &shoal::Compiled) {
    let text = shoal::lang::diagnostics::render_terminal(&c.diagnostics, &c.sources);
    if !text.is_empty() {
        eprint!("{text}");
    }
}

fn compile(file: &std::path::Path, sets: &Sets) -> Result<shoal::Compiled, ExitCode> {
    let overrides = parse_sets(sets).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(1)
    })?;
    let c = shoal::compile_file_allowing(file, &overrides, &sets.allow_path);
    print_diags(&c);
    if c.has_errors() {
        return Err(ExitCode::from(1));
    }
    Ok(c)
}

/// Each value of the scene's `sweep` block compiled on its own, as `shoal
/// sweep` does before it runs anything: a scene that checks clean sweeps.
fn check_sweep_block(
    file: &std::path::Path,
    sets: &Sets,
    c: &shoal::Compiled,
) -> Result<(), String> {
    let Some(scene) = &c.scene else {
        return Ok(());
    };
    let axes = shoal::experiment::sweep::block_axes(scene);
    let overrides = parse_sets(sets).unwrap_or_default();
    shoal::experiment::sweep::check_values(file, &overrides, &sets.allow_path, &axes)
}

fn run(cli: Cli) -> ExitCode {
    match cli.cmd {
        Cmd::Check { files, sets } => {
            if files.is_empty() {
                eprintln!("error: give at least one scene file");
                return ExitCode::from(1);
            }
            let mut bad = false;
            for f in &files {
                match compile(f, &sets) {
                    Ok(c) => {
                        if let Err(text) = check_sweep_block(f, &sets, &c) {
                            eprint!("{text}");
                            bad = true;
                            continue;
                        }
                        let warns = c.diagnostics.len();
                        eprintln!(
                            "{}: ok{}",
                            f.display(),
                            if warns > 0 {
                                format!(" ({warns} warning(s))")
                            } else {
                                String::new()
                            }
                        );
                    }
                    Err(_) => bad = true,
                }
            }
            ExitCode::from(u8::from(bad))
        }
        Cmd::Compile { file, emit, sets } => match compile(&file, &sets) {
            Ok(c) => {
                let scene = c.scene.expect("scene without errors");
                let json = match emit {
                    Emit::Ir => serde_json::to_string_pretty(&scene),
                    Emit::Plan => serde_json::to_string_pretty(&scene.plan()),
                };
                match json {
                    Ok(j) => {
                        println!("{j}");
                        ExitCode::SUCCESS
                    }
                    Err(e) => {
                        eprintln!("internal error: {e}");
                        ExitCode::from(2)
                    }
                }
            }
            Err(code) => code,
        },
        Cmd::Render {
            file,
            out,
            sets,
            seed,
            threads,
            quality,
            photons,
            map_photons,
            spp,
            integrator,
            target_error,
            splitting,
            upwelling,
            photon_map,
            tiles,
            quiet,
            json,
        } => {
            let quiet = quiet || json;
            if let Err(code) = init_threads(threads) {
                return code;
            }
            let c = match compile(&file, &sets) {
                Ok(c) => c,
                Err(code) => {
                    if json {
                        shoal::output::progress::json_line(&serde_json::json!({
                            "event": "error",
                            "message": "the scene does not compile (the diagnostics are on stderr)",
                            "exit_code": 1,
                        }));
                    }
                    return code;
                }
            };
            if let Err(e) = shoal::output::destination::check_out_dir(&out) {
                eprintln!("error: {e}");
                return ExitCode::from(1);
            }
            let mut scene = c.scene.clone().expect("scene without errors");
            match integrator {
                Some(IntegratorArg::Path) => {
                    scene.render.integrator = shoal::scene::ir::Integrator::Path
                }
                Some(IntegratorArg::PhotonMap) => {
                    scene.render.integrator = shoal::scene::ir::Integrator::PhotonMap
                }
                None => {}
            }
            let scene = &scene;
            let q = quality.map(QualityArg::ir);
            let opts = shoal::render::RenderOptions {
                photons,
                stored_photons: map_photons,
                samples_per_pixel: spp,
                seed,
                quality: q,
                target_error,
                splitting: Some(splitting == Switch::On),
                expected_upwelling: Some(matches!(upwelling, UpwellingArg::Expected)),
                progress: if json {
                    Some(shoal::render::control::ProgressSink(std::sync::Arc::new(
                        shoal::output::progress::JsonLines::new(),
                    )))
                } else {
                    progress_bars(quiet)
                },
                ..Default::default()
            };
            if photon_map.is_some() || tiles.is_some() {
                let tile = match tiles
                    .as_deref()
                    .map(shoal::experiment::shard::parse_shard)
                    .transpose()
                {
                    Ok(t) => t,
                    Err(e) => {
                        eprintln!("error: {e}");
                        return ExitCode::from(1);
                    }
                };
                let code = shoal::experiment::cli::render_with_map(
                    scene,
                    &c.files,
                    &opts,
                    photon_map.as_deref(),
                    tile,
                    &out,
                );
                if json {
                    let done = if code == 0 {
                        Ok(())
                    } else {
                        Err("the render failed (the message is on stderr)".to_string())
                    };
                    json_result(&done, &out, code);
                }
                return ExitCode::from(code);
            }
            let done = render_to(scene, &c.files, &opts, &out, quiet);
            if json {
                json_result(&done, &out, 2);
            }
            match done {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(2)
                }
            }
        }
        Cmd::Watch {
            file,
            out,
            sets,
            seed,
            quality,
            photons,
            threads,
            once,
        } => {
            if let Err(code) = init_threads(threads) {
                return code;
            }
            let overrides = match parse_sets(&sets) {
                Ok(o) => o,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(1);
                }
            };
            if let Err(e) = shoal::output::destination::check_out_dir(&out) {
                eprintln!("error: {e}");
                return ExitCode::from(1);
            }
            let opts = shoal::watch::session::WatchOptions {
                allow: sets.allow_path.clone(),
                out,
                photons,
                seed,
                quality: quality.map(QualityArg::ir),
            };
            let stop = shoal::watch::stop_on_signals();
            match shoal::watch::run(&file, &overrides, opts, once, stop) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("error: {}", e.message);
                    ExitCode::from(e.code)
                }
            }
        }
        Cmd::Bench {
            file,
            photons,
            skip: true,
            ..
        } => {
            let explicit = std::env::args_os().any(|a| a == file.as_os_str());
            let files = if explicit { vec![file] } else { Vec::new() };
            match shoal::bench::examples_rows(&files, photons.min(200_000)) {
                Ok(rows) => {
                    println!(
                        "pass 1 + photon map, best of 3, {} photons shot and stored per run",
                        photons.min(200_000)
                    );
                    print!("{}", shoal::bench::format_rows(&rows));
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(1)
                }
            }
        }
        Cmd::Bench {
            what:
                Some(BenchCmd::Accuracy {
                    file,
                    sweeps,
                    reference,
                    reference_paths,
                    reference_spp,
                    reference_photons,
                    repeats,
                    photons,
                    quality,
                    out,
                    sets,
                }),
            ..
        } => {
            let c = match compile(&file, &sets) {
                Ok(c) => c,
                Err(code) => return code,
            };
            let sweeps = match sweeps
                .iter()
                .map(|s| shoal::bench::accuracy::parse_sweep(s))
                .collect::<Result<Vec<_>, _>>()
            {
                Ok(v) if !v.is_empty() => v,
                Ok(_) => {
                    eprintln!(
                        "error: give at least one --sweep KNOB=V1,V2,… (e.g. --sweep photons=1e4,1e5,1e6)"
                    );
                    return ExitCode::from(1);
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(1);
                }
            };
            let reference = if reference == "path" {
                shoal::bench::accuracy::Reference::Path {
                    paths: reference_paths,
                    spp: reference_spp,
                    photons: reference_photons,
                }
            } else {
                let dir = PathBuf::from(&reference);
                if !dir.is_dir() {
                    eprintln!(
                        "error: --reference is `path` or a render directory; `{reference}` is neither"
                    );
                    return ExitCode::from(1);
                }
                shoal::bench::accuracy::Reference::Stored(dir)
            };
            let opts = shoal::bench::accuracy::AccuracyOptions {
                sweeps,
                reference,
                repeats,
                seed: 1,
                base: shoal::render::RenderOptions {
                    quality: Some(quality.ir()),
                    photons: Some(photons),
                    ..Default::default()
                },
            };
            let title = format!(
                "{}: error against time",
                file.file_name()
                    .map_or("scene".into(), |f| f.to_string_lossy())
            );
            let scene = c.scene.as_ref().expect("scene");
            match shoal::bench::accuracy::run_to_dir(scene, &opts, &out, &title, |l| {
                eprintln!("{l}")
            }) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(2)
                }
            }
        }
        Cmd::Bench {
            file,
            photons,
            sets,
            what: None,
            ..
        } => match compile(&file, &sets) {
            Ok(c) => {
                match shoal::bench::perf::run(c.scene.as_ref().expect("scene"), photons, |l| {
                    println!("{l}")
                }) {
                    Ok(()) => ExitCode::SUCCESS,
                    Err(e) => {
                        eprintln!("error: {e}");
                        ExitCode::from(2)
                    }
                }
            }
            Err(code) => code,
        },
        Cmd::Sweep {
            file,
            vary,
            out,
            sets,
            seed,
            threads,
            quality,
            photons,
            force,
            shard,
            emit,
            shards,
            max_runs,
            job_cpus,
            job_mem,
            job_time,
        } => {
            if let Err(code) = init_threads(threads) {
                return code;
            }
            let parsed = (|| -> Result<_, String> {
                let axes = vary
                    .iter()
                    .map(|v| shoal::experiment::vary::parse_vary(v))
                    .collect::<Result<Vec<_>, _>>()?;
                let shard = shard
                    .as_deref()
                    .map(shoal::experiment::shard::parse_shard)
                    .transpose()?;
                Ok((parse_sets(&sets)?, axes, shard))
            })();
            let sets_allow = sets.allow_path.clone();
            let (sets, axes, shard) = match parsed {
                Ok(x) => x,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(1);
                }
            };
            let opts = shoal::experiment::sweep::SweepOptions {
                file,
                sets,
                vary: axes,
                seed,
                quality: quality.map(QualityArg::ir),
                photons,
                out,
                force,
                shard,
                max_runs,
                allow: sets_allow,
            };
            let emit = emit.map(|e| match e {
                SchedulerArg::Slurm => shoal::experiment::cli::Scheduler::Slurm,
                SchedulerArg::K8s => shoal::experiment::cli::Scheduler::K8s,
            });
            let resources = shoal::experiment::shard::JobResources {
                cpus: usize::from(job_cpus),
                mem: job_mem,
                time: job_time,
            };
            if let Err(e) = resources.check() {
                eprintln!("error: {e}");
                return ExitCode::from(1);
            }
            ExitCode::from(shoal::experiment::cli::sweep(
                &opts, emit, shards, &resources,
            ))
        }
        Cmd::Photons {
            file,
            out,
            sets,
            seed,
            threads,
            quality,
            photons,
            quiet,
        } => {
            if let Err(code) = init_threads(threads) {
                return code;
            }
            let c = match compile(&file, &sets) {
                Ok(c) => c,
                Err(code) => return code,
            };
            let opts = shoal::render::RenderOptions {
                photons,
                seed,
                quality: quality.map(QualityArg::ir),
                progress: progress_bars(quiet),
                ..Default::default()
            };
            ExitCode::from(shoal::experiment::cli::photons(
                c.scene.as_ref().expect("scene without errors"),
                &opts,
                &out,
            ))
        }
        Cmd::Merge { inputs, out } => {
            ExitCode::from(shoal::experiment::cli::merge(&inputs, out.as_deref()))
        }
        Cmd::Diff { run_a, run_b } => match shoal::experiment::diff::explain(&run_a, &run_b) {
            Ok(text) => {
                print!("{text}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(1)
            }
        },
        Cmd::Completions { shell } => {
            clap_complete::generate(shell, &mut Cli::command(), "shoal", &mut std::io::stdout());
            ExitCode::SUCCESS
        }
        Cmd::Fmt {
            files,
            check,
            stdout,
        } => fmt_files(&files, check, stdout),
        Cmd::Lsp => match shoal::lsp::run_stdio() {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("shoal lsp: {e}");
                ExitCode::from(2)
            }
        },
    }
}

/// `shoal fmt`: formats each file (atomically rewritten when it changes),
/// or lists those that would change (`--check`, exit 1 if any), or prints
/// them (`--stdout`). An unreadable file is a user error (exit 1).
fn fmt_files(files: &[PathBuf], check: bool, stdout: bool) -> ExitCode {
    let mut failed = false;
    let mut changed = 0;
    for f in files {
        let text = match shoal::files::read_text(f) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("error: cannot read {}: {e}", f.display());
                failed = true;
                continue;
            }
        };
        let out = shoal::lang::format::format(&text);
        if stdout {
            print!("{out}");
        } else if out != text {
            changed += 1;
            if check {
                println!("{}", f.display());
            } else if let Err(e) = shoal::output::atomic::write_atomic_bytes(f, out.as_bytes()) {
                eprintln!("error: cannot write {}: {e}", f.display());
                failed = true;
            }
        }
    }
    if failed || (check && changed > 0) {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

/// Parses `2%` or `0.02` as a fraction in (0, 1).
/// `--map-photons`: a count the map can hold (28 bytes a photon, plus the
/// beam index's 36), checked before anything is allocated.
/// Most pass-1 photons a command line may ask for (≈ 11 minutes of pass 1
/// at 15 M interactions/s on 2 cores per 10^9 interactions; nothing is
/// allocated per photon).
const MAX_PHOTONS: f64 = 1e10;
/// Most worker threads.
const MAX_THREADS: usize = 1024;

/// `--photons`: a whole count from 1 to [`MAX_PHOTONS`], in plain or e
/// notation (`2000000`, `2_000_000`, `2e6`). 0 is refused: in a scene's
/// `render { photons = 0 }` it means "the preset's", which is what leaving
/// the flag out says.
fn parse_photons(v: &str) -> Result<u64, String> {
    photon_count(v, 1.0, MAX_PHOTONS, || {
        format!(
            "--photons takes a whole number from 1 to 10^10 (leave it out for the preset's count); got {v}"
        )
    })
}

/// A photon count written plainly or in e notation (`_` separators
/// allowed), whole and within [lo, hi]; `out_of_range` says why not.
fn photon_count(
    v: &str,
    lo: f64,
    hi: f64,
    out_of_range: impl FnOnce() -> String,
) -> Result<u64, String> {
    let x: f64 = v
        .replace('_', "")
        .parse()
        .map_err(|_| format!("`{v}` is not a number of photons"))?;
    if !(lo..=hi).contains(&x) || x.fract() != 0.0 {
        return Err(out_of_range());
    }
    Ok(x as u64)
}

/// `--threads`: 1 to [`MAX_THREADS`].
fn parse_threads(v: &str) -> Result<usize, String> {
    match v.parse::<usize>() {
        Ok(t) if (1..=MAX_THREADS).contains(&t) => Ok(t),
        _ => Err(format!(
            "--threads takes a whole number from 1 to {MAX_THREADS}; got {v}"
        )),
    }
}

/// Sizes rayon's global pool; a pool that cannot be built is an internal
/// error (exit 2), reported, not ignored.
fn init_threads(threads: Option<usize>) -> Result<(), ExitCode> {
    let Some(t) = threads else { return Ok(()) };
    rayon::ThreadPoolBuilder::new()
        .num_threads(t)
        .build_global()
        .map_err(|e| {
            eprintln!("error: could not start {t} worker threads: {e}");
            ExitCode::from(2)
        })
}

fn parse_map_photons(v: &str) -> Result<u64, String> {
    photon_count(v, 1e3, 1e8, || {
        format!("the photon map holds 1000 to 100000000 photons (about 64 bytes each); got {v}")
    })
}

fn parse_fraction(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let v = match t.strip_suffix('%') {
        Some(p) => p.trim().parse::<f64>().map(|x| x / 100.0),
        None => t.parse::<f64>(),
    }
    .map_err(|_| format!("`{s}` is not a number or a percentage (e.g. 2% or 0.02)"))?;
    if v > 0.0 && v < 1.0 {
        Ok(v)
    } else {
        Err(format!(
            "`{s}`: the target error must be between 0 and 100 %"
        ))
    }
}

/// Runs the accuracy bench and writes accuracy.csv, accuracy.png and accuracy.svg.
/// The last JSON line of `render --json`: the run report as written, or
/// the error with the exit code `failed` the command ends with.
fn json_result(done: &Result<(), String>, out: &std::path::Path, failed: u8) {
    use shoal::output::progress::json_line;
    let line = match done {
        Ok(()) => {
            let report = std::fs::read_to_string(out.join("report.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
                .unwrap_or(serde_json::Value::Null);
            serde_json::json!({"event": "result", "out": out.display().to_string(), "report": report})
        }
        Err(e) => serde_json::json!({"event": "error", "message": e, "exit_code": failed}),
    };
    json_line(&line);
}

/// Progress bars on stderr unless `quiet` or stderr is not a terminal.
fn progress_bars(quiet: bool) -> Option<shoal::render::control::ProgressSink> {
    shoal::output::progress::Bars::for_stderr(quiet)
        .map(|b| shoal::render::control::ProgressSink(std::sync::Arc::new(b)))
}

/// Renders and writes every output, then prints the warnings and (unless
/// `quiet`) the passes.
fn render_to(
    scene: &shoal::scene::ir::Scene,
    files: &[(String, String)],
    opts: &shoal::render::RenderOptions,
    out: &std::path::Path,
    quiet: bool,
) -> Result<(), String> {
    let t0 = std::time::Instant::now();
    let result = shoal::render::render(scene, opts)?;
    shoal::output::write::write_all(scene, files, &result, out, t0.elapsed().as_secs_f64())?;
    for w in &result.warnings {
        eprintln!("warning: {w}");
    }
    if quiet {
        return Ok(());
    }
    for p in &result.passes {
        let state = if p.ran {
            format!("ran ({:.2} s)", p.time_s)
        } else {
            "skipped".into()
        };
        eprintln!("  {:<22} {state:<14} {}", p.name, p.reason);
    }
    if let Some(t) = &result.target {
        eprintln!(
            "  target error {:.2} %: pilot {} photons → {:.2} %; chose {} photons → achieved {:.2} %{}",
            t.target * 100.0,
            t.pilot_photons,
            t.pilot_error * 100.0,
            t.photons,
            t.achieved * 100.0,
            if t.capped { " (capped)" } else { "" }
        );
        if let Some(s) = &t.splitting {
            eprintln!(
                "  splitting at {} depth planes (the light asked for falls to {:.1e} of the incident): {} copies, {} lost at roulette",
                s.planes, s.deepest_target_weight, s.copies, s.rouletted
            );
        }
    }
    eprintln!(
        "rendered {} photons in {:.2} s → {}",
        result.budget.shot,
        t0.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 1 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match std::panic::catch_unwind(|| run(cli)) {
        Ok(c) => c,
        Err(_) => {
            eprintln!(
                "internal error: shoal panicked; please report this with the scene that caused it"
            );
            ExitCode::from(2)
        }
    }
}
