//! `drystack generate`: files, CSV, and clear errors.

use crate::common::drystack;

#[test]
fn generate_writes_obj_urdf_and_csv() {
    let dir = std::env::temp_dir().join(format!("drystack-gen-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().unwrap();
    let out = drystack(&[
        "generate",
        "--irregularity",
        "0.5:0.6:0.05",
        "--count",
        "12",
        "--seed",
        "1",
        "--out",
        d,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for g in ["50", "55", "60"] {
        for i in ["00", "11"] {
            assert!(dir.join(format!("{g}_{i}.obj")).is_file());
            assert!(dir.join(format!("{g}_{i}.urdf")).is_file());
        }
    }
    let csv = std::fs::read_to_string(dir.join("rocks.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + 36);
    assert!(lines[0].starts_with("name,volume_m3,rectangularity,aspect_ratio,vertices,mass_kg"));
    // The same seed gives the same files.
    let again = dir.join("again");
    let a = again.to_str().unwrap();
    assert!(drystack(&[
        "generate",
        "--irregularity",
        "0.55",
        "--count",
        "12",
        "--seed",
        "1",
        "--out",
        a
    ])
    .status
    .success());
    assert_eq!(
        std::fs::read(dir.join("55_07.obj")).unwrap(),
        std::fs::read(again.join("55_07.obj")).unwrap()
    );
    // The files load back as rocks with the written mass.
    let rock = drystack::rock::Rock::from_urdf(dir.join("50_03.urdf"), true).unwrap();
    let row = lines.iter().find(|l| l.starts_with("50_03,")).unwrap();
    let mass: f64 = row.split(',').nth(5).unwrap().parse().unwrap();
    assert_eq!(rock.mass, mass);
}

#[test]
fn generate_rejects_bad_arguments_without_writing() {
    let dir = std::env::temp_dir().join(format!("drystack-gen-bad-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    for (args, expected) in [
        (
            vec!["--irregularity", "0", "--count", "3", "--out", d],
            "(0, 1]",
        ),
        (
            vec!["--irregularity", "1.5", "--count", "3", "--out", d],
            "(0, 1]",
        ),
        (
            vec!["--irregularity", "0.5", "--count", "0", "--out", d],
            "at least 1",
        ),
        (
            vec![
                "--irregularity",
                "0.5",
                "--count",
                "3",
                "--out",
                "/proc/drystack-cannot-write",
            ],
            "cannot",
        ),
    ] {
        let mut full = vec!["generate"];
        full.extend(args);
        let out = drystack(&full);
        assert!(!out.status.success(), "{full:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(expected), "{full:?}: {err}");
    }
    assert!(!dir.exists(), "nothing is written for bad arguments");
}

/// `--irregularity` takes one value, a list or a range start:end:step.
#[test]
fn generate_takes_irregularity_lists_and_ranges() {
    let dir = std::env::temp_dir().join(format!("drystack-gen-range-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    for (spec, groups) in [("0.75", 1), ("0.5,1", 2), ("0.5:1.0:0.05", 11)] {
        let out = drystack(&[
            "generate",
            "--irregularity",
            spec,
            "--count",
            "1",
            "--out",
            d,
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{spec}: {err}");
        assert!(
            err.contains(&format!(
                "wrote {groups} rocks ({groups} irregularities × 1)"
            )),
            "{spec}: {err}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
    for bad in ["0.5:0.4:0.1", "a"] {
        let out = drystack(&[
            "generate",
            "--irregularity",
            bad,
            "--count",
            "1",
            "--out",
            d,
        ]);
        assert!(!out.status.success(), "{bad}");
    }
    assert!(!dir.exists());
}
