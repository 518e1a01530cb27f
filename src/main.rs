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

/// `--set NAME=EXPR`, repeatable.
#[derive(clap::Args, Clone)]
struct Sets {
    /// Override a scene param with a Shoal expression, e.g. --set wind=8m/s
    #[arg(long = "set", value_name = "NAME=EXPR")]
    set: Vec<String>,
}

#[derive(Clone, Copy, ValueEnum)]
enum Emit {
    Ir,
    Plan,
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
    /// Render a scene: radiometer profiles (JSON + CSV) and report.json into DIR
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
        /// Worker threads (results are identical for any count)
        #[arg(long)]
        threads: Option<usize>,
        /// Quality preset
        #[arg(long, value_enum)]
        quality: Option<QualityArg>,
        /// Photons to shoot (overrides the preset and the scene)
        #[arg(long)]
        photons: Option<u64>,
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
        /// Photons to shoot (overrides the preset and the scene)
        #[arg(long)]
        photons: Option<u64>,
        /// Render once (all stages) and exit
        #[arg(long)]
        once: bool,
    },
    /// Performance benchmarks: pass-1 throughput (1 and all threads), photon-map build
    /// and query rates, bytes per stored photon
    Bench {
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
    let c = shoal::compile_file(file, &overrides);
    print_diags(&c);
    if c.has_errors() {
        return Err(ExitCode::from(1));
    }
    Ok(c)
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
                    Emit::Plan => serde_json::to_string_pretty(&shoal::scene::plan::plan(&scene)),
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
        } => {
            if let Some(t) = threads {
                if t == 0 {
                    eprintln!("error: --threads must be at least 1");
                    return ExitCode::from(1);
                }
                let _ = rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build_global();
            }
            let c = match compile(&file, &sets) {
                Ok(c) => c,
                Err(code) => return code,
            };
            let scene = c.scene.as_ref().expect("scene without errors");
            let q = quality.map(|q| match q {
                QualityArg::Draft => shoal::scene::ir::Quality::Draft,
                QualityArg::Standard => shoal::scene::ir::Quality::Standard,
                QualityArg::Final => shoal::scene::ir::Quality::Final,
            });
            let opts = shoal::render::RenderOptions {
                photons,
                seed,
                quality: q,
                ..Default::default()
            };
            match render_to(scene, &c.files, &opts, &out) {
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
            once,
        } => {
            let overrides = match parse_sets(&sets) {
                Ok(o) => o,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(1);
                }
            };
            let opts = shoal::watch::session::WatchOptions {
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
            file,
            photons,
            sets,
            ..
        } => match compile(&file, &sets) {
            Ok(c) => {
                bench_perf(c.scene.as_ref().expect("scene"), photons);
                ExitCode::SUCCESS
            }
            Err(code) => code,
        },
        Cmd::Completions { shell } => {
            clap_complete::generate(shell, &mut Cli::command(), "shoal", &mut std::io::stdout());
            ExitCode::SUCCESS
        }
    }
}

/// Prints pass-1 and photon-map performance figures.
fn bench_perf(scene: &shoal::scene::ir::Scene, photons: u64) {
    use shoal::render::{sources::Sources, transport};
    let sources = Sources::new(scene);
    let column = match transport::Column::new(scene) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return;
        }
    };
    let plan = shoal::scene::plan::plan(scene);
    let set = transport::PassOneSettings {
        photons,
        seed: 1,
        planes: transport::Planes {
            depths: vec![1.0, 5.0],
        },
        store_photons: false,
        area_side: plan.propagation_area.side_m,
        area_center: plan.propagation_area.center_m,
    };
    let mut rates = Vec::new();
    for threads in [1, rayon::current_num_threads()] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        let t = std::time::Instant::now();
        let p1 = pool.install(|| transport::trace(scene, &sources, &column, &set));
        let s = t.elapsed().as_secs_f64();
        let rate = p1.budget.interactions as f64 / s;
        println!(
            "pass 1, {threads} thread(s): {photons} photons in {s:.2} s = {:.2} M photons/s, {:.2} M interactions/s",
            photons as f64 / s / 1e6,
            rate / 1e6
        );
        rates.push(rate);
    }
    if rates.len() == 2 {
        println!(
            "speed-up 1 → {} threads: {:.2}×",
            rayon::current_num_threads(),
            rates[1] / rates[0]
        );
    }
    let q = shoal::render::photon_map::bench_queries(1_000_000, 50, 20_000);
    println!(
        "photon map, 1 M photons: build {:.2} s, {:.0} k-NN (k = 50) estimates/s and {:.0} two-step spectral estimates/s per thread, {:.1} bytes/photon",
        q.build_s, q.queries_per_s, q.spectral_queries_per_s, q.bytes_per_photon
    );
}

/// Renders and writes every output, then prints the warnings and the passes.
fn render_to(
    scene: &shoal::scene::ir::Scene,
    files: &[(String, String)],
    opts: &shoal::render::RenderOptions,
    out: &std::path::Path,
) -> Result<(), String> {
    let t0 = std::time::Instant::now();
    let result = shoal::render::render(scene, opts)?;
    shoal::output::write::write_all(scene, files, &result, out, t0.elapsed().as_secs_f64())?;
    for w in &result.warnings {
        eprintln!("warning: {w}");
    }
    for p in &result.passes {
        let state = if p.ran {
            format!("ran ({:.2} s)", p.time_s)
        } else {
            "skipped".into()
        };
        eprintln!("  {:<22} {state:<14} {}", p.name, p.reason);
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
