//! The command line's benchmarks that print a table and resume.

use crate::common::*;

/// `bench planner` measures a small grid, writes its table, JSON and plot,
/// and on a second run finds every setting measured already.
#[test]
fn bench_planner_measures_a_grid_and_resumes() {
    let dir = std::env::temp_dir().join(format!("drystack-bench-planner-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    let args = [
        "bench",
        "planner",
        "--candidates",
        "1,2",
        "--yaws",
        "1,2",
        "--depth",
        "0",
        "--episodes",
        "1",
        "--seed",
        "7",
        "--out",
        d,
    ];
    let out = drystack(&args);
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // k = 1, n = 1 without look-ahead is the baseline; the table has 4 rows.
    assert_eq!(text.matches(": IoU_30 ").count(), 4, "{text}");
    for f in ["planner.json", "planner.md", "planner.png"] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    let again = drystack(&args);
    let text = String::from_utf8_lossy(&again.stdout).to_string();
    assert_eq!(text.matches("measured already").count(), 4, "{text}");
    let bad = drystack(&["bench", "planner", "--yaws", "1,x", "--out", d]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--yaws"));
    std::fs::remove_dir_all(&dir).ok();
}

/// `bench physics-modes` times the exact mode beside the variants asked
/// for, one JSON row each, and refuses a variant it does not know.
#[test]
fn bench_physics_modes_compares_variants_with_the_exact_mode() {
    let out = drystack(&[
        "bench",
        "physics-modes",
        "--episodes",
        "1",
        "--rocks",
        "2",
        "--drops",
        "2",
        "--only",
        "fast,rigid",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value =
        serde_json::from_str(s.lines().rfind(|l| l.starts_with('{')).unwrap()).unwrap();
    let rows = v["rows"].as_array().unwrap();
    let names: Vec<&str> = rows
        .iter()
        .map(|r| r["variant"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["exact", "rigid", "fast"]);
    assert_eq!(rows[0]["speedup"], 1.0);
    assert_eq!(rows[0]["drop_mm_max"], 0.0);
    for r in rows {
        assert!(r["env_step_s"].as_f64().unwrap() > 0.0, "{r}");
        assert!(
            r["physics_steps_per_env_step"].as_f64().unwrap() >= 1.0,
            "{r}"
        );
        assert!(r["drop_mm_median"].as_f64().unwrap() < 5.0, "{r}");
        assert_eq!(r["failures"], 0);
    }
    let out = drystack(&["bench", "physics-modes", "--only", "warp"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("unknown variant"),
        "{err}"
    );
}
