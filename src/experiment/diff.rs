//! `shoal diff RUN_A RUN_B`: what differs between the inputs of two runs, from
//! their `report.json` provenance. Differences are grouped: those that change
//! results (version, scene, files, params, seed, quality) and those that do
//! not (threads, machine — results are identical at any thread count).

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One differing field: dotted path, value in A, value in B (`None` = absent).
#[derive(Clone, Debug, PartialEq)]
pub struct Difference {
    pub field: String,
    pub a: Option<String>,
    pub b: Option<String>,
    /// True when the field can change the results.
    pub affects_results: bool,
}

/// The report of a run: a `report.json` path or a folder holding one.
pub fn report_path(run: &Path) -> PathBuf {
    if run.is_dir() {
        run.join(crate::output::write::REPORT)
    } else {
        run.to_path_buf()
    }
}

/// Reads a run's report as JSON.
pub fn read_report(run: &Path) -> Result<Value, String> {
    let p = report_path(run);
    let text =
        crate::files::read_text(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))?;
    let v: Value = serde_json::from_str(&text)
        .map_err(|e| format!("{} is not a Shoal report (invalid JSON: {e})", p.display()))?;
    if v.get("shoal_version").is_none() || v.get("scene_hash").is_none() {
        return Err(format!(
            "{} is not a Shoal report (no shoal_version / scene_hash)",
            p.display()
        ));
    }
    Ok(v)
}

/// Fields compared, and whether they can change results.
const FIELDS: &[(&str, bool)] = &[
    ("shoal_version", true),
    ("stdlib_hash", true),
    ("scene_hash", true),
    ("input_hashes", true),
    ("params", true),
    ("seed", true),
    ("quality", true),
    ("threads", false),
    ("machine", false),
];

fn flatten(prefix: &str, v: &Value, out: &mut BTreeMap<String, String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                flatten(&format!("{prefix}.{k}"), x, out);
            }
        }
        Value::String(s) => {
            out.insert(prefix.to_string(), s.clone());
        }
        other => {
            out.insert(prefix.to_string(), other.to_string());
        }
    }
}

/// The differences between two reports' inputs, in field order.
pub fn diff_reports(a: &Value, b: &Value) -> Vec<Difference> {
    let mut out = Vec::new();
    for (field, affects) in FIELDS {
        let (mut fa, mut fb) = (BTreeMap::new(), BTreeMap::new());
        if let Some(v) = a.get(field) {
            flatten(field, v, &mut fa);
        }
        if let Some(v) = b.get(field) {
            flatten(field, v, &mut fb);
        }
        let keys: std::collections::BTreeSet<&String> = fa.keys().chain(fb.keys()).collect();
        for k in keys {
            let (x, y) = (fa.get(k), fb.get(k));
            if x != y {
                out.push(Difference {
                    field: k.clone(),
                    a: x.cloned(),
                    b: y.cloned(),
                    affects_results: *affects,
                });
            }
        }
    }
    out
}

/// Human-readable explanation of the differences between runs `a` and `b`.
pub fn explain(a: &Path, b: &Path) -> Result<String, String> {
    let (ra, rb) = (read_report(a)?, read_report(b)?);
    let d = diff_reports(&ra, &rb);
    let show = |v: &Option<String>| v.clone().unwrap_or_else(|| "(absent)".to_string());
    let mut s = format!("A = {}\nB = {}\n", a.display(), b.display());
    let (res, env): (Vec<&Difference>, Vec<&Difference>) =
        d.iter().partition(|x| x.affects_results);
    if res.is_empty() {
        s.push_str("inputs identical: same version, scene, files, params, seed and quality\n");
    } else {
        s.push_str(&format!("{} input difference(s):\n", res.len()));
        for x in &res {
            s.push_str(&format!("  {}: {} → {}\n", x.field, show(&x.a), show(&x.b)));
        }
    }
    if !env.is_empty() {
        s.push_str(&format!(
            "{} environment difference(s) (do not change results):\n",
            env.len()
        ));
        for x in &env {
            s.push_str(&format!("  {}: {} → {}\n", x.field, show(&x.a), show(&x.b)));
        }
    }
    Ok(s)
}
