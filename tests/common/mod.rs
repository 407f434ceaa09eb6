//! Shared helpers of the integration tests: where the PyBullet fixtures live.
#![allow(dead_code)]

use std::path::PathBuf;

/// `../shared/fixtures` beside the checkout, or `$DRYSTACK_FIXTURES`.
/// In CI (`CI` set) the fixtures must exist; elsewhere a missing folder
/// skips the fixture tests with a message.
pub fn fixtures_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("DRYSTACK_FIXTURES")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/fixtures"));
    if dir.join("single_drop.json").is_file() {
        return Some(dir);
    }
    if std::env::var_os("CI").is_some() {
        panic!(
            "fixtures not found at {} (set DRYSTACK_FIXTURES)",
            dir.display()
        );
    }
    eprintln!("SKIPPED: PyBullet fixtures not found at {}", dir.display());
    None
}

pub fn load_json(name: &str) -> Option<serde_json::Value> {
    let dir = fixtures_dir()?;
    let text = std::fs::read_to_string(dir.join(name)).expect("read fixture");
    Some(serde_json::from_str(&text).expect("parse fixture"))
}

pub fn f64s(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

pub fn vec3(v: &serde_json::Value) -> [f64; 3] {
    let a = f64s(v);
    [a[0], a[1], a[2]]
}

pub fn vec4(v: &serde_json::Value) -> [f64; 4] {
    let a = f64s(v);
    [a[0], a[1], a[2], a[3]]
}

/// Runs the `drystack` binary with `args`.
pub fn drystack(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_drystack"))
        .args(args)
        .output()
        .expect("run drystack")
}
