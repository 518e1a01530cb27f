//! The `shoal` command line.
use clap::{CommandFactory, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "shoal", version, about = "Spectral photon-map simulation of light in coastal waters")]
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
                        eprintln!("{}: ok{}", f.display(), if warns > 0 { format!(" ({warns} warning(s))") } else { String::new() });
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
                    Emit::Plan => {
                        eprintln!("error: --emit plan is not implemented yet");
                        return ExitCode::from(2);
                    }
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
        Cmd::Completions { shell } => {
            clap_complete::generate(shell, &mut Cli::command(), "shoal", &mut std::io::stdout());
            ExitCode::SUCCESS
        }
    }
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
            eprintln!("internal error: shoal panicked; please report this with the scene that caused it");
            ExitCode::from(2)
        }
    }
}
