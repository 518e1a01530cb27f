//! The sweep manifest: `runs.json` + `runs.csv` in the sweep folder, one row
//! per run with its overrides, hashes, seed, status, time and every
//! radiometer value flattened to a column — a ready look-up table.
//!
//! Column names: `SENSOR.QUANTITY.DEPTHm.BANDnm` for in-water values (e.g.
//! `profile.Ed.5m.550nm`) and `SENSOR.QUANTITY.above.BANDnm` just above the
//! surface. Numbers are written in Rust's shortest round-trip form, so the
//! CSV holds the radiometer JSON's values exactly.

use crate::output::atomic::write_atomic_bytes;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One run of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub index: usize,
    pub name: String,
    /// Run folder, relative to the sweep folder.
    pub dir: String,
    /// param → override expression, in axis order.
    pub overrides: Vec<(String, String)>,
    pub scene_hash: String,
    /// Content hash of everything the run's outputs depend on (resume key).
    pub input_hash: String,
    pub seed: u64,
    /// `ran`, `cached` (inputs and outputs unchanged, skipped) or `failed`.
    pub status: String,
    pub time_s: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Flattened radiometer values, in column order.
    pub values: Vec<(String, f64)>,
    /// Their standard errors (same columns).
    pub stderr: Vec<(String, f64)>,
}

/// A sweep's manifest (or one shard's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub shoal_version: String,
    /// The scene file as given on the command line.
    pub scene: String,
    /// Hash identifying the sweep: scene file contents, sets, axes, seed, quality.
    pub sweep_hash: String,
    pub axes: Vec<crate::experiment::vary::Axis>,
    pub sets: Vec<(String, String)>,
    pub runs_total: usize,
    /// [k, n] when this manifest holds only shard k of n.
    pub shard: Option<[usize; 2]>,
    pub rows: Vec<Row>,
}

/// File names of a manifest: `runs.json`/`runs.csv`, or per shard
/// `runs.shard-K-of-N.json`/`.csv`.
pub fn manifest_names(shard: Option<[usize; 2]>) -> (String, String) {
    match shard {
        None => ("runs.json".into(), "runs.csv".into()),
        Some([k, n]) => (
            format!("runs.shard-{k}-of-{n}.json"),
            format!("runs.shard-{k}-of-{n}.csv"),
        ),
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Flattens one radiometer JSON (the DESIGN §4 schema) into columns.
pub fn flatten_radiometer(
    json: &serde_json::Value,
    values: &mut Vec<(String, f64)>,
    stderr: &mut Vec<(String, f64)>,
) -> Result<(), String> {
    let sensor = json["sensor"]
        .as_str()
        .ok_or("radiometer JSON without `sensor`")?;
    let nums = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .map(|a| a.iter().filter_map(|x| x.as_f64()).collect())
            .unwrap_or_default()
    };
    let bands = nums(&json["bands_nm"]);
    let depths = nums(&json["depths_m"]);
    let table = |key: &str, out: &mut Vec<(String, f64)>| {
        if let Some(qs) = json[key].as_object() {
            for (q, rows) in qs {
                for (d, row) in rows.as_array().into_iter().flatten().enumerate() {
                    // By position: an undefined product (null) leaves a gap,
                    // it does not shift the bands after it.
                    for (b, v) in row.as_array().into_iter().flatten().enumerate() {
                        if let (Some(z), Some(l), Some(v)) =
                            (depths.get(d), bands.get(b), v.as_f64())
                        {
                            out.push((format!("{sensor}.{q}.{z}m.{l}nm"), v));
                        }
                    }
                }
            }
        }
    };
    table("quantities", values);
    table("stderr", stderr);
    table("products", values);
    table("products_stderr", stderr);
    let above = |key: &str, out: &mut Vec<(String, f64)>| {
        if let Some(qs) = json[key].as_object() {
            for (q, row) in qs {
                for (b, v) in nums(row).iter().enumerate() {
                    if let Some(l) = bands.get(b) {
                        out.push((format!("{sensor}.{q}.above.{l}nm"), *v));
                    }
                }
            }
        }
    };
    above("above_surface", values);
    above("above_surface_stderr", stderr);
    Ok(())
}

impl Manifest {
    /// The value columns, in first-seen order over the rows.
    pub fn value_columns(&self) -> Vec<String> {
        let mut seen = std::collections::HashSet::new();
        let mut cols = Vec::new();
        for r in &self.rows {
            for (c, _) in &r.values {
                if seen.insert(c.clone()) {
                    cols.push(c.clone());
                }
            }
        }
        cols
    }

    /// The override columns: axis names, then any other override names.
    fn override_columns(&self) -> Vec<String> {
        let mut cols: Vec<String> = self.axes.iter().map(|a| a.name.clone()).collect();
        for r in &self.rows {
            for (n, _) in &r.overrides {
                if !cols.contains(n) {
                    cols.push(n.clone());
                }
            }
        }
        cols
    }

    /// The CSV: `index,name,dir,<axes>,status,seed,scene_hash,input_hash,time_s,<values>`.
    pub fn to_csv(&self) -> String {
        let ocols = self.override_columns();
        let vcols = self.value_columns();
        let mut s = String::from("index,name,dir");
        for c in &ocols {
            s.push(',');
            s.push_str(&csv_field(c));
        }
        s.push_str(",status,seed,scene_hash,input_hash,time_s");
        for c in &vcols {
            s.push(',');
            s.push_str(&csv_field(c));
        }
        s.push('\n');
        for r in &self.rows {
            let ov: BTreeMap<&str, &str> = r
                .overrides
                .iter()
                .map(|(a, b)| (a.as_str(), b.as_str()))
                .collect();
            let vals: BTreeMap<&str, f64> =
                r.values.iter().map(|(a, b)| (a.as_str(), *b)).collect();
            s.push_str(&format!(
                "{},{},{}",
                r.index,
                csv_field(&r.name),
                csv_field(&r.dir)
            ));
            for c in &ocols {
                s.push(',');
                s.push_str(&csv_field(ov.get(c.as_str()).copied().unwrap_or("")));
            }
            s.push_str(&format!(
                ",{},{},{},{},{:.3}",
                r.status, r.seed, r.scene_hash, r.input_hash, r.time_s
            ));
            for c in &vcols {
                s.push(',');
                if let Some(v) = vals.get(c.as_str()) {
                    s.push_str(&format!("{v}"));
                }
            }
            s.push('\n');
        }
        s
    }

    /// Writes `runs.json` and `runs.csv` (or the shard's names) into `dir`, atomically.
    pub fn write(&self, dir: &Path) -> Result<(PathBuf, PathBuf), String> {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        let (jn, cn) = manifest_names(self.shard);
        let (jp, cp) = (dir.join(jn), dir.join(cn));
        let json = serde_json::to_string_pretty(self).map_err(|e| e.to_string())?;
        write_atomic_bytes(&jp, json.as_bytes())
            .map_err(|e| format!("cannot write {}: {e}", jp.display()))?;
        write_atomic_bytes(&cp, self.to_csv().as_bytes())
            .map_err(|e| format!("cannot write {}: {e}", cp.display()))?;
        Ok((jp, cp))
    }

    /// Reads a manifest JSON file.
    pub fn read(path: &Path) -> Result<Manifest, String> {
        let text = crate::files::read_text(path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        serde_json::from_str(&text)
            .map_err(|e| format!("{} is not a Shoal sweep manifest: {e}", path.display()))
    }
}

/// Every manifest JSON in `dir` (`runs.json`, `runs.shard-*.json`), sorted.
pub fn manifests_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
                n == "runs.json" || (n.starts_with("runs.shard-") && n.ends_with(".json"))
            })
        })
        .collect();
    v.sort();
    v
}

/// Merges shard manifests of one sweep into the whole: rows by index.
/// Errors when the manifests belong to different sweeps or disagree about
/// a run; `missing` lists run indices no manifest holds.
pub fn merge(manifests: &[Manifest]) -> Result<(Manifest, Vec<usize>), String> {
    let first = manifests.first().ok_or("no manifest to merge")?;
    let mut rows: BTreeMap<usize, Row> = BTreeMap::new();
    for m in manifests {
        if m.sweep_hash != first.sweep_hash {
            let short = |h: &str| h.chars().take(12).collect::<String>();
            return Err(format!(
                "manifests of different sweeps: {} (sweep {}) and {} (sweep {})",
                first.scene,
                short(&first.sweep_hash),
                m.scene,
                short(&m.sweep_hash)
            ));
        }
        for r in &m.rows {
            match rows.get(&r.index) {
                Some(old) if old.input_hash != r.input_hash => {
                    return Err(format!(
                        "run {} appears twice with different inputs ({} vs {})",
                        r.index, old.input_hash, r.input_hash
                    ));
                }
                // A successful row wins over a failed one.
                Some(old) if old.status != "failed" => {}
                _ => {
                    rows.insert(r.index, r.clone());
                }
            }
        }
    }
    // (At most 1000 listed: a manifest is data, and data can be wrong.)
    let missing = (0..first.runs_total)
        .filter(|i| !rows.contains_key(i))
        .take(1000)
        .collect();
    Ok((
        Manifest {
            shard: None,
            rows: rows.into_values().collect(),
            ..first.clone()
        },
        missing,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(index: usize, hash: &str, status: &str) -> Row {
        Row {
            index,
            name: format!("{index:03}"),
            dir: format!("runs/{index:03}"),
            overrides: vec![("a".into(), format!("{index} /m"))],
            scene_hash: "s".into(),
            input_hash: hash.into(),
            seed: 1,
            status: status.into(),
            time_s: 0.5,
            error: None,
            values: vec![("p.Ed.1m.550nm".into(), index as f64 + 0.125)],
            stderr: vec![],
        }
    }

    fn manifest(sweep: &str, shard: Option<[usize; 2]>, rows: Vec<Row>) -> Manifest {
        Manifest {
            shoal_version: "x".into(),
            scene: "s.shoal".into(),
            sweep_hash: sweep.into(),
            axes: vec![],
            sets: vec![],
            runs_total: 3,
            shard,
            rows,
        }
    }

    #[test]
    fn merge_orders_rows_and_reports_gaps_and_conflicts() {
        let a = manifest(
            "h",
            Some([0, 2]),
            vec![row(0, "x0", "ran"), row(2, "x2", "ran")],
        );
        let b = manifest("h", Some([1, 2]), vec![row(1, "x1", "ran")]);
        let (m, missing) = merge(&[b.clone(), a.clone()]).unwrap();
        assert!(missing.is_empty());
        assert_eq!(m.shard, None);
        assert_eq!(
            m.rows.iter().map(|r| r.index).collect::<Vec<_>>(),
            [0, 1, 2]
        );
        let (_, missing) = merge(std::slice::from_ref(&a)).unwrap();
        assert_eq!(missing, [1]);
        let other = manifest("other", None, vec![]);
        assert!(
            merge(&[a.clone(), other])
                .unwrap_err()
                .contains("different sweeps")
        );
        let clash = manifest("h", None, vec![row(0, "changed", "ran")]);
        assert!(
            merge(&[a.clone(), clash])
                .unwrap_err()
                .contains("different inputs")
        );
        // A failed row is replaced by a successful one of the same run.
        let failed = manifest("h", None, vec![row(0, "x0", "failed")]);
        let (m, _) = merge(&[failed, a]).unwrap();
        assert_eq!(m.rows[0].status, "ran");
        assert!(merge(&[]).is_err());
    }

    #[test]
    fn csv_quotes_fields_and_keeps_exact_values() {
        let mut r = row(0, "x", "ran");
        r.overrides = vec![("depths".into(), "[1 m, 5 m]".into())];
        r.values = vec![("p.Ed.1m.550nm".into(), 0.1 + 0.2)];
        let m = manifest("h", None, vec![r]);
        let csv = m.to_csv();
        assert!(csv.contains(",\"[1 m, 5 m]\","), "{csv}");
        let last = csv.lines().nth(1).unwrap().rsplit(',').next().unwrap();
        assert_eq!(last.parse::<f64>().unwrap(), 0.1 + 0.2);
    }

    #[test]
    fn radiometer_json_flattens_to_named_columns() {
        let j = serde_json::json!({
            "sensor": "prof", "bands_nm": [440.0, 550.0], "depths_m": [0.0, 2.5],
            "quantities": {"Ed": [[1.0, 2.0], [3.0, 4.0]]},
            "stderr": {"Ed": [[0.1, 0.2], [0.3, 0.4]]},
            "above_surface": {"Eu": [5.0, 6.0]}, "above_surface_stderr": {"Eu": [0.0, 0.0]}
        });
        let (mut v, mut e) = (vec![], vec![]);
        flatten_radiometer(&j, &mut v, &mut e).unwrap();
        let names: Vec<&str> = v.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "prof.Ed.0m.440nm",
                "prof.Ed.0m.550nm",
                "prof.Ed.2.5m.440nm",
                "prof.Ed.2.5m.550nm",
                "prof.Eu.above.440nm",
                "prof.Eu.above.550nm"
            ]
        );
        assert_eq!(v[2].1, 3.0);
        assert_eq!(e[3].1, 0.4);
        assert!(flatten_radiometer(&serde_json::json!({}), &mut v, &mut e).is_err());
    }
}
