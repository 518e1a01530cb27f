//! `shoal fmt` (lang::format): idempotent on every example, stdlib module
//! and diagnostics golden; the examples and the stdlib are kept formatted;
//! formatting never changes what a scene compiles to (the scene graph,
//! less source positions) or what the compiler says about it; the command
//! line rewrites, checks and refuses as documented.

use serde_json::Value;
use shoal::lang::format::format;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn shoal_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "shoal") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

fn compile(path: &Path, text: &str) -> shoal::Compiled {
    let dir = path.parent().unwrap().to_path_buf();
    let resolver = shoal::ConfinedResolver::new([dir.clone()]);
    shoal::compile_source(&path.to_string_lossy(), text, Some(dir), &resolver, &[])
}

/// The scene graph without source positions (which move with layout).
fn without_spans(mut v: Value) -> Value {
    match &mut v {
        Value::Object(m) => {
            m.remove("src");
            for x in m.values_mut() {
                *x = without_spans(std::mem::take(x));
            }
        }
        Value::Array(a) => {
            for x in a.iter_mut() {
                *x = without_spans(std::mem::take(x));
            }
        }
        _ => {}
    }
    v
}

fn said(c: &shoal::Compiled) -> Vec<(String, String, Option<String>)> {
    c.diagnostics
        .iter()
        .map(|d| (d.code.to_string(), d.message.clone(), d.help.clone()))
        .collect()
}

#[test]
fn formatting_is_idempotent_everywhere() {
    let mut files = shoal_files(&root().join("lang_examples"));
    files.extend(shoal_files(&root().join("stdlib")));
    files.extend(shoal_files(&root().join("tests/diagnostics")));
    assert!(files.len() > 60, "{} files", files.len());
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let once = format(&text);
        assert_eq!(format(&once), once, "{} does not settle", f.display());
    }
}

#[test]
fn the_examples_and_the_stdlib_are_formatted() {
    let mut files = shoal_files(&root().join("lang_examples"));
    files.extend(shoal_files(&root().join("stdlib")));
    let unformatted: Vec<String> = files
        .iter()
        .filter(|f| {
            let t = std::fs::read_to_string(f).unwrap();
            format(&t) != t
        })
        .map(|f| f.display().to_string())
        .collect();
    assert!(
        unformatted.is_empty(),
        "run `shoal fmt` on: {unformatted:?}"
    );
}

#[test]
fn formatting_never_changes_what_a_scene_compiles_to() {
    for f in shoal_files(&root().join("lang_examples")) {
        // Made unformatted on purpose: indentation gone, `=` squeezed.
        let text = std::fs::read_to_string(&f).unwrap();
        let squeezed: String = text
            .lines()
            .map(|l| l.trim_start().replacen(" = ", "=", 1) + "\n")
            .collect();
        let a = compile(&f, &squeezed);
        let b = compile(&f, &format(&squeezed));
        assert_eq!(said(&a), said(&b), "{}", f.display());
        let ir = |c: &shoal::Compiled| {
            c.scene
                .as_ref()
                .map(|s| without_spans(serde_json::to_value(s).unwrap()))
        };
        assert!(ir(&a).is_some(), "{} does not compile", f.display());
        assert_eq!(ir(&a), ir(&b), "{}", f.display());
    }
}

#[test]
fn formatting_a_golden_keeps_its_diagnostics() {
    for f in shoal_files(&root().join("tests/diagnostics")) {
        let text = std::fs::read_to_string(&f).unwrap();
        let before = said(&compile(&f, &text));
        let after = said(&compile(&f, &format(&text)));
        assert_eq!(before, after, "{}", f.display());
    }
}

#[test]
fn the_command_rewrites_checks_and_refuses() {
    let bin = env!("CARGO_BIN_EXE_shoal");
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s.shoal");
    std::fs::write(&f, "sun {\nzenith=30 deg\n}\n").unwrap();
    let run = |args: &[&str]| Command::new(bin).args(args).output().unwrap();
    let f_str = f.to_str().unwrap();
    let check = run(&["fmt", "--check", f_str]);
    assert_eq!(check.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&check.stdout).contains("s.shoal"));
    assert_eq!(
        std::fs::read_to_string(&f).unwrap(),
        "sun {\nzenith=30 deg\n}\n",
        "--check writes nothing"
    );
    let printed = run(&["fmt", "--stdout", f_str]);
    assert_eq!(
        String::from_utf8_lossy(&printed.stdout),
        "sun {\n    zenith = 30 deg\n}\n"
    );
    assert_eq!(run(&["fmt", f_str]).status.code(), Some(0));
    assert_eq!(
        std::fs::read_to_string(&f).unwrap(),
        "sun {\n    zenith = 30 deg\n}\n"
    );
    assert_eq!(run(&["fmt", "--check", f_str]).status.code(), Some(0));
    let missing = run(&["fmt", dir.path().join("none.shoal").to_str().unwrap()]);
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("cannot read"));
}
