//! The experiment subcommands as the command line runs them (`shoal sweep`,
//! `shoal merge`, `shoal photons`): each returns the exit code (0 ok, 1 user
//! error, 2 internal) after printing to stdout/stderr.

use crate::experiment::sweep::{SweepError, SweepOptions};
use std::path::{Path, PathBuf};

/// Batch schedulers `--emit` writes for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scheduler {
    Slurm,
    K8s,
}

/// `shoal sweep`: check every combination, then run (or emit a job for) them.
pub fn sweep(
    opts: &SweepOptions,
    emit: Option<Scheduler>,
    shards: Option<usize>,
    resources: &crate::experiment::shard::JobResources,
) -> u8 {
    if emit.is_none()
        && let Err(e) = crate::output::destination::check_out_dir(&opts.out)
    {
        eprintln!("error: {e}");
        return 1;
    }
    let plan = match crate::experiment::sweep::plan(opts, &mut |l| eprintln!("{l}")) {
        Ok(p) => p,
        Err(SweepError::User(t)) => {
            eprint!("{t}");
            return 1;
        }
        Err(SweepError::Internal(t)) => {
            eprintln!("internal error: {t}");
            return 2;
        }
    };
    let total = plan.runs.len();
    if let Some(s) = emit {
        let n = shards.unwrap_or(total).clamp(1, total.max(1));
        let local = s == Scheduler::Slurm;
        let args = crate::experiment::sweep::command_args(opts, local);
        let out = if local {
            crate::experiment::sweep::absolute(&opts.out)
        } else {
            opts.out.to_string_lossy().into_owned()
        };
        // A line break in a path or value would end the job's command line
        // and run the rest as a command of its own (or break the YAML).
        if let Some(bad) = std::iter::once(&out)
            .chain(&args)
            .find(|a| a.chars().any(char::is_control))
        {
            eprintln!(
                "error: cannot write a batch job with {bad:?}: it holds a control character (a line break, tab or escape) that the job's shell or YAML would not read as text; rename the path or rewrite the value"
            );
            return 1;
        }
        let text = match s {
            Scheduler::Slurm => {
                let wd = crate::experiment::sweep::absolute(std::path::Path::new("."));
                crate::experiment::shard::slurm_script(&args, n, total, &out, &wd, resources)
            }
            Scheduler::K8s => crate::experiment::shard::k8s_job(&args, n, total, &out, resources),
        };
        print!("{text}");
        eprintln!("{total} run(s) checked; {n} shard(s)");
        return 0;
    }
    if shards.is_some() {
        eprintln!(
            "error: --shards N only sizes the job --emit writes; to run one shard give --shard K/N"
        );
        return 1;
    }
    eprintln!(
        "{total} run(s) checked{}",
        opts.shard
            .map(|(k, n)| format!("; shard {k}/{n} runs those with index mod {n} = {k}"))
            .unwrap_or_default()
    );
    let mine = plan
        .runs
        .iter()
        .filter(|r| crate::experiment::shard::in_shard(r.index, opts.shard))
        .count();
    let bar = crate::output::progress::runs_bar(mine as u64);
    let mut log = |l: &str| match &bar {
        Some(b) => {
            b.println(l);
            b.inc(1);
        }
        None => eprintln!("{l}"),
    };
    let done = crate::experiment::sweep::execute(&plan, opts, &mut log);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    match done {
        Ok(m) => {
            let (j, c) = crate::experiment::manifest::manifest_names(m.shard);
            let failed = m.rows.iter().filter(|r| r.status == "failed").count();
            eprintln!(
                "manifest: {} and {}",
                opts.out.join(j).display(),
                opts.out.join(c).display()
            );
            if failed > 0 {
                eprintln!("error: {failed} run(s) failed");
                2
            } else {
                0
            }
        }
        Err(SweepError::User(t)) => {
            eprint!("{t}");
            1
        }
        Err(SweepError::Internal(t)) => {
            eprintln!("error: {t}");
            2
        }
    }
}

/// `shoal merge INPUT… [-o OUT]`: shard manifests into one, or camera tiles
/// into whole images — whichever the inputs hold.
pub fn merge(inputs: &[PathBuf], out: Option<&Path>) -> u8 {
    if inputs.is_empty() {
        eprintln!("error: give the sweep folders (or manifest files) or tile folders to merge");
        return 1;
    }
    let tile_dirs: Vec<&PathBuf> = inputs
        .iter()
        .filter(|p| p.is_dir() && crate::experiment::tiles::is_tile_dir(p))
        .collect();
    if !tile_dirs.is_empty() {
        if tile_dirs.len() != inputs.len() {
            eprintln!(
                "error: mix of tile folders and other inputs: merge tiles and sweeps separately"
            );
            return 1;
        }
        let Some(out) = out else {
            eprintln!("error: merging tiles needs -o DIR for the stitched images");
            return 1;
        };
        if let Err(e) = crate::output::destination::check_out_dir(out) {
            eprintln!("error: {e}");
            return 1;
        }
        return match crate::experiment::tiles::merge_tiles(inputs, out) {
            Ok(msg) => {
                eprintln!("{msg}");
                0
            }
            Err(e) => {
                eprintln!("error: {e}");
                1
            }
        };
    }
    merge_manifests(inputs, out)
}

fn merge_manifests(inputs: &[PathBuf], out: Option<&Path>) -> u8 {
    use crate::experiment::manifest::{Manifest, manifests_in, merge};
    let mut files = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let found = manifests_in(p);
            if found.is_empty() {
                eprintln!(
                    "error: {} holds no sweep manifest (runs.json, runs.shard-K-of-N.json) and no camera tiles",
                    p.display()
                );
                return 1;
            }
            files.extend(found);
        } else {
            files.push(p.clone());
        }
    }
    let mut ms = Vec::new();
    for f in &files {
        match Manifest::read(f) {
            Ok(m) => ms.push(m),
            Err(e) => {
                eprintln!("error: {e}");
                return 1;
            }
        }
    }
    let (merged, missing) = match merge(&ms) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("error: {e}");
            return 1;
        }
    };
    let dir = out
        .map(Path::to_path_buf)
        .or_else(|| {
            inputs.first().map(|p| {
                if p.is_dir() {
                    p.clone()
                } else {
                    p.parent().map(Path::to_path_buf).unwrap_or_default()
                }
            })
        })
        .unwrap_or_default();
    match merged.write(&dir) {
        Ok((j, c)) => eprintln!(
            "merged {} manifest(s): {} of {} run(s) → {} and {}",
            ms.len(),
            merged.rows.len(),
            merged.runs_total,
            j.display(),
            c.display()
        ),
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    }
    let failed: Vec<String> = merged
        .rows
        .iter()
        .filter(|r| r.status == "failed")
        .map(|r| r.name.clone())
        .collect();
    if !missing.is_empty() {
        let list: Vec<String> = missing.iter().map(|i| i.to_string()).collect();
        eprintln!(
            "error: incomplete: no manifest holds run(s) {} (rerun their shards)",
            list.join(", ")
        );
        return 1;
    }
    // A merged table with failed rows is not a result a later step (the
    // merge job after a Slurm array) should take as one.
    if !failed.is_empty() {
        eprintln!(
            "error: {} run(s) failed: {} (rerun their shards)",
            failed.len(),
            failed.join(", ")
        );
        return 2;
    }
    0
}

/// `shoal photons FILE -o map.bin`: pass 1 and the photon map, saved.
pub fn photons(
    scene: &crate::scene::ir::Scene,
    opts: &crate::render::RenderOptions,
    out: &Path,
) -> u8 {
    if let Err(e) = crate::output::destination::check_out_file(out) {
        eprintln!("error: {e}");
        return 1;
    }
    if crate::render::inhomogeneous(scene) {
        // Refused before tracing: the file format has no room yet for
        // floor/object photons or footprint tallies.
        eprintln!(
            "error: photon-map files do not hold scenes with a bathymetry grid or objects yet (their floor photons and footprint tallies); render the scene directly"
        );
        return 1;
    }
    let t0 = std::time::Instant::now();
    let opts = crate::render::RenderOptions {
        keep_photons: true,
        ..opts.clone()
    };
    let lf = match crate::render::trace_light(scene, &opts) {
        Ok(lf) => lf,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    match crate::experiment::mapfile::save(out, scene, &lf) {
        Ok(bytes) => {
            eprintln!(
                "{} photons shot, {} stored in the map ({} shot for it), {:.1} MB in {:.2} s → {}",
                lf.photons,
                lf.stored.len(),
                lf.map_shots,
                bytes as f64 / 1e6,
                t0.elapsed().as_secs_f64(),
                out.display()
            );
            0
        }
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}

/// `shoal render … --photon-map map.bin [--tiles K/N]`: sensors against a
/// saved photon map (or, without one, a freshly traced one), whole or one
/// camera tile.
pub fn render_with_map(
    scene: &crate::scene::ir::Scene,
    files: &[(String, String)],
    opts: &crate::render::RenderOptions,
    map: Option<&Path>,
    tile: Option<(usize, usize)>,
    out: &Path,
) -> u8 {
    let t0 = std::time::Instant::now();
    let (lf, opts) = match map {
        Some(p) => {
            let loaded = crate::experiment::mapfile::read_checked(p)
                .and_then(|(h, _, _)| crate::experiment::mapfile::reconcile(p, &h, opts))
                .and_then(|o| crate::experiment::mapfile::load(p, scene).map(|(lf, _)| (lf, o)));
            match loaded {
                Ok(x) => x,
                Err(e) => {
                    eprintln!("error: {e}");
                    return e.exit_code();
                }
            }
        }
        None => match crate::render::trace_light(scene, opts) {
            Ok(lf) => (lf, opts.clone()),
            Err(e) => {
                eprintln!("error: {e}");
                return 2;
            }
        },
    };
    let opts = crate::render::RenderOptions { tile, ..opts };
    let result = match crate::render::sense(scene, &lf, &opts, &|_| true) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    let total = t0.elapsed().as_secs_f64();
    let written = match tile {
        Some(_) => crate::experiment::tiles::write_tile(out, scene, files, &result, total)
            .map(|m| format!("tile {}/{} of {} camera(s)", m.k, m.n, m.cameras.len())),
        None => crate::output::write::write_all(scene, files, &result, out, total)
            .map(|()| "all sensors".to_string()),
    };
    for w in &result.warnings {
        eprintln!("warning: {w}");
    }
    match written {
        Ok(what) => {
            eprintln!("rendered {what} in {total:.2} s → {}", out.display());
            0
        }
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}
