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

/// A pose from a fixture's `{"position", "orientation_xyzw"}` object.
pub fn pose(v: &serde_json::Value) -> drystack::bullet::Pose {
    drystack::bullet::Pose {
        position: vec3(&v["position"]),
        orientation_xyzw: vec4(&v["orientation_xyzw"]),
    }
}

/// A sequence's goal from its `goal_lims` ((u0, v0), (u1, v1)), on the 128 × 128 map.
pub fn goal_of(seq: &serde_json::Value) -> drystack::env::goal::Goal {
    let l = |a: usize, b: usize| seq["goal_lims"][a][b].as_u64().expect("goal limit") as usize;
    drystack::env::goal::Goal {
        u0: l(0, 0),
        v0: l(0, 1),
        u1: l(1, 0),
        v1: l(1, 1),
        rows: 128,
        cols: 128,
    }
}

/// A fixture rock by name, read from `fixtures/rocks`.
pub fn fixture_rock(name: &str) -> drystack::rock::Rock {
    let dir = fixtures_dir().expect("fixtures").join("rocks");
    drystack::rock::Rock::from_urdf(dir.join(format!("{name}.urdf")), true)
        .expect("read fixture rock")
}

/// Mean |a − b| (m) and the share of entries within 1 mm.
pub fn map_agreement(mine: &[f64], theirs: &[f64]) -> (f64, f64) {
    let diffs: Vec<f64> = mine
        .iter()
        .zip(theirs)
        .map(|(a, b)| (a - b).abs())
        .collect();
    let mean = diffs.iter().sum::<f64>() / diffs.len() as f64;
    let within = diffs.iter().filter(|d| **d <= 1e-3).count() as f64 / diffs.len() as f64;
    (mean, within)
}

/// A Q-network small enough for gradient checks: 32/8 maps, 4 filters,
/// 3 and 2 levels (every kind of layer the thesis's network has).
pub fn small_qnet() -> drystack::policy::qnet::QNetConfig {
    drystack::policy::qnet::QNetConfig {
        overhead: 32,
        object: 8,
        filters: 4,
        left_levels: 3,
        right_levels: 2,
        correlation_channels: 3,
        post_filters: 4,
        post_convs: 2,
        dueling_units: 8,
        ..drystack::policy::qnet::QNetConfig::default()
    }
}
