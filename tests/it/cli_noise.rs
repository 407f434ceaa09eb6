//! The command line under a robot's placement error: `--placement-noise`
//! on evaluate (the same seed the same table, other than exact placing),
//! its refusals by value, `bench noise` (its table, files and resume) and a
//! robust teacher's labels.

use crate::common::drystack;

fn json_line(stdout: &[u8]) -> serde_json::Value {
    let text = String::from_utf8_lossy(stdout);
    let line = text
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .expect("a JSON line");
    serde_json::from_str(line).unwrap()
}

#[test]
fn evaluate_under_placement_error_repeats_its_seed_and_refuses_bad_models() {
    let run = |noise: Option<&str>| {
        let mut args = vec![
            "evaluate",
            "--policy",
            "cross-correlation",
            "--episodes",
            "2",
            "--physics",
            "fast",
            "--json",
        ];
        if let Some(n) = noise {
            args.extend(["--placement-noise", n]);
        }
        let out = drystack(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        out
    };
    let (a, b, exact) = (run(Some("8mm,3deg")), run(Some("0.008,3deg")), run(None));
    assert!(String::from_utf8_lossy(&a.stdout).contains("placement error σ 8mm,3deg,0deg"));
    assert!(String::from_utf8_lossy(&exact.stdout).contains("exact placing"));
    let (ja, jb, je) = (
        json_line(&a.stdout),
        json_line(&b.stdout),
        json_line(&exact.stdout),
    );
    assert_eq!(
        ja["iou"], jb["iou"],
        "the same model in other units, the same episodes"
    );
    assert_ne!(ja["iou"], je["iou"]);
    assert!((ja["placement_noise"]["position"].as_f64().unwrap() - 0.008).abs() < 1e-12);
    assert!(je.get("placement_noise").is_none());
    for (bad, named) in [
        ("nan,0", "NaN"),
        ("8mm,-1deg", "-0.01745"),
        ("6cm,0", "tenth of the site"),
        ("0,50deg", "45°"),
        ("8 furlongs,3deg", "POSITION,YAW"),
    ] {
        let out = drystack(&[
            "evaluate",
            "--policy",
            "cross-correlation",
            "--episodes",
            "1",
            "--placement-noise",
            bad,
        ]);
        assert!(!out.status.success(), "{bad} accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(named), "{bad}: {err}");
    }
}

#[test]
fn bench_noise_measures_each_level_writes_its_table_and_resumes() {
    let dir = std::env::temp_dir().join(format!("drystack-bench-noise-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    let args = [
        "bench",
        "noise",
        "--policies",
        "random,cross-correlation",
        "--levels",
        "0mm,0deg;16mm,6deg",
        "--episodes",
        "1",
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
    assert_eq!(text.matches(": IoU_30 ").count(), 4, "{text}");
    assert!(
        text.contains("| 16mm, 6deg | cross-correlation |"),
        "{text}"
    );
    for f in [
        "noise.json",
        "noise.md",
        "noise.png",
        "16mm-6deg/random/steps.csv",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    let again = drystack(&args);
    let text = String::from_utf8_lossy(&again.stdout).to_string();
    assert_eq!(text.matches("measured already").count(), 4, "{text}");
    let bad = drystack(&["bench", "noise", "--levels", "8mm", "--out", d]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("POSITION,YAW"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_robust_teacher_labels_under_placement_error() {
    let dir = std::env::temp_dir().join(format!("drystack-label-noise-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    let out = drystack(&[
        "label",
        "--out",
        d,
        "--episodes",
        "1",
        "--episode-length",
        "2",
        "--physics",
        "fast",
        "--teacher",
        "lookahead-robust",
        "--placement-noise",
        "8mm,3deg",
        "--candidates",
        "1",
        "--yaws",
        "2",
        "--noise-samples",
        "2",
        "--screen-samples",
        "0",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let manifest = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
    assert!(manifest.contains("placement_noise"), "{manifest}");
    assert!(manifest.contains("\"noise_samples\": 2"), "{manifest}");
    let bad = drystack(&["label", "--out", d, "--teacher", "learned"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("lookahead-robust"));
    std::fs::remove_dir_all(&dir).ok();
}
