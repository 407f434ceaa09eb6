//! The `drystack` command line: `drop` against the PyBullet fixtures, and its
//! errors.

use crate::common::*;
use drystack::bullet::PhysicsSettings;

#[test]
fn drop_of_a_reference_urdf_ends_where_pybullet_ends() {
    let Some(drops) = load_json("single_drop.json") else {
        return;
    };
    let dir = fixtures_dir().unwrap();
    for e in drops["rocks"].as_array().unwrap().iter().step_by(4) {
        let name = e["name"].as_str().unwrap();
        let urdf = dir.join("rocks").join(format!("{name}.urdf"));
        let out = drystack(&[
            "drop",
            "--urdf",
            urdf.to_str().unwrap(),
            "--x",
            "0.25",
            "--y",
            "0.25",
            "--json",
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
        // Without --z the height comes from the object map, within the original's quantisation.
        let z = v["placing_pose"]["position"][2].as_f64().unwrap();
        let z_ref = e["placing_pose"]["position"][2].as_f64().unwrap();
        assert!((z - z_ref).abs() <= 1e-4, "{name}: z {z} vs {z_ref}");
        // From the fixture's exact z, the end is PyBullet's, bit for bit.
        let zs = format!("{z_ref:?}");
        let out = drystack(&[
            "drop",
            "--urdf",
            urdf.to_str().unwrap(),
            "--x",
            "0.25",
            "--y",
            "0.25",
            "--z",
            &zs,
            "--json",
        ]);
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
        assert_eq!(
            v["final_pose"]["position"], e["final_pose"]["position"],
            "{name}"
        );
        assert_eq!(
            v["final_pose"]["orientation_xyzw"], e["final_pose"]["orientation_xyzw"],
            "{name}"
        );
        assert_eq!(v["steps_controlled"], e["steps_controlled"], "{name}");
        assert_eq!(v["steps_free"], e["steps_free"], "{name}");
        assert_eq!(
            v["pose_after_controlled"], e["pose_after_controlled"],
            "{name}"
        );
    }
}

#[test]
fn drop_of_an_obj_with_mass_and_com_matches_the_urdf_drop() {
    let Some(drops) = load_json("single_drop.json") else {
        return;
    };
    let dir = fixtures_dir().unwrap();
    let e = &drops["rocks"][3];
    let name = e["name"].as_str().unwrap();
    let obj = dir.join("rocks").join(format!("{name}.obj"));
    let urdf = dir.join("rocks").join(format!("{name}.urdf"));
    let c = vec3(&e["urdf"]["com_xyz"]);
    let com = format!("{:?},{:?},{:?}", c[0], c[1], c[2]);
    let mass = format!("{:?}", e["urdf"]["mass"].as_f64().unwrap());
    let a = drystack(&[
        "drop",
        "--obj",
        obj.to_str().unwrap(),
        "--mass",
        &mass,
        "--com",
        &com,
        "--x",
        "0.25",
        "--y",
        "0.25",
        "--json",
    ]);
    let b = drystack(&[
        "drop",
        "--urdf",
        urdf.to_str().unwrap(),
        "--x",
        "0.25",
        "--y",
        "0.25",
        "--json",
    ]);
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    assert_eq!(a.stdout, b.stdout);
}

/// Runs `drystack` with whitespace-separated arguments; returns success and stderr.
pub(crate) fn run_line(line: &str) -> (bool, String) {
    let args: Vec<&str> = line.split_whitespace().collect();
    let out = drystack(&args);
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn drop_errors_name_the_problem_and_exit_non_zero() {
    let dir = std::env::temp_dir().join(format!("drystack-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.obj");
    std::fs::write(&bad, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n").unwrap();
    let flat = dir.join("flat.obj");
    std::fs::write(
        &flat,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n",
    )
    .unwrap();
    // A closed 2 × 2 × 2 cm box, and the same inside out.
    let b = drystack::rock::Rock::from_mesh(
        "box",
        drystack::rock::TriMesh::cuboid([0.01; 3]),
        2500.0,
        0.6,
    )
    .unwrap();
    let boxed = dir.join("box.obj");
    std::fs::write(&boxed, b.obj_text()).unwrap();
    let inside_out = dir.join("inside_out.obj");
    let text: String = b
        .obj_text()
        .lines()
        .map(|l| match l.strip_prefix("f ") {
            Some(f) => {
                let v: Vec<&str> = f.split_whitespace().collect();
                format!("f {} {} {}\n", v[0], v[2], v[1])
            }
            None => format!("{l}\n"),
        })
        .collect();
    std::fs::write(&inside_out, text).unwrap();
    let (bad, flat, boxed, inside_out) = (
        bad.display(),
        flat.display(),
        boxed.display(),
        inside_out.display(),
    );
    let cases = [
        (
            "drop --urdf /nonexistent/rock.urdf --x 0.25 --y 0.25".to_string(),
            "/nonexistent/rock.urdf",
        ),
        (
            format!("drop --obj {bad} --mass 1 --com 0,0,0 --x 0 --y 0"),
            "bad.obj:4:",
        ),
        (
            format!("drop --obj {flat} --mass 1 --com 0,0,0 --x 0 --y 0 --z 0.1"),
            "not closed (4 boundary edges",
        ),
        (
            format!("drop --obj {inside_out} --mass 1 --com 0,0,0 --x 0 --y 0"),
            "no volume",
        ),
        (
            format!("drop --obj {boxed} --mass 0.02 --com 0,0,0.5 --x 0 --y 0"),
            "outside the mesh's bounding box",
        ),
        (
            format!("drop --obj {flat} --mass 1 --com 0,0 --x 0 --y 0"),
            "X,Y,Z",
        ),
        (format!("drop --obj {flat} --x 0 --y 0"), "--mass"),
        (
            format!("drop --obj {boxed} --mass -2 --com 0,0,0 --x 0 --y 0 --z 0.1"),
            "--mass must be positive",
        ),
        (
            format!("drop --obj {boxed} --mass 1 --com 0,0,0 --x nan --y 0"),
            "finite",
        ),
    ];
    for (line, expected) in cases {
        let (ok, err) = run_line(&line);
        assert!(!ok, "{line} should fail");
        assert!(err.contains(expected), "{line}: {err}");
    }
}

fn png_size(path: &std::path::Path) -> (u32, u32) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let reader = decoder.read_info().unwrap();
    let info = reader.info();
    (info.width, info.height)
}

#[test]
fn demo_runs_an_episode_prints_its_table_and_writes_its_pictures() {
    let dir = std::env::temp_dir().join(format!("drystack-demo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_drystack"))
        .arg("demo")
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = String::from_utf8_lossy(&out.stdout);
    // Three episodes of ten table rows (learned, cross-correlation, the
    // planner), each row with an IoU and AD column, their pictures, and a
    // summary.
    let rows: Vec<&str> = s
        .lines()
        .filter(|l| {
            l.split_whitespace()
                .next()
                .is_some_and(|t| t.parse::<usize>().is_ok())
        })
        .collect();
    assert_eq!(rows.len(), 30, "{s}");
    assert!(s.contains("IoU_t") && s.contains("AD_t"), "{s}");
    assert_eq!(s.matches("wrote 30 pictures").count(), 3, "{s}");
    let summary: Vec<&str> = s
        .lines()
        .filter(|l| {
            ["learned ", "cross-correlation ", "lookahead "]
                .iter()
                .any(|p| l.starts_with(p))
        })
        .collect();
    assert_eq!(summary.len(), 3, "{s}");
    for line in summary {
        let f: Vec<f64> = line
            .split_whitespace()
            .skip(1)
            .map(|x| x.parse().unwrap())
            .collect();
        assert_eq!(f[0], 10.0, "{line}");
        assert!(
            f[1] > 0.0 && f[1] <= 1.0 && f[2] > 0.0 && f[2] <= 1.0,
            "{line}"
        );
    }
    for policy in ["learned", "cross-correlation", "lookahead"] {
        for t in 1..=10 {
            assert_eq!(
                png_size(&dir.join(format!("demo-out/{policy}/{t:02}_overhead.png"))),
                (512, 512)
            );
            assert_eq!(
                png_size(&dir.join(format!("demo-out/{policy}/{t:02}_top.png"))),
                (512, 512)
            );
            assert_eq!(
                png_size(&dir.join(format!("demo-out/{policy}/{t:02}_object.png"))),
                (256, 256)
            );
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn render_checks_its_arguments_and_the_output_folder() {
    let dir = std::env::temp_dir().join(format!("drystack-render-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    let out = drystack(&[
        "render", "--steps", "2", "--seed", "3", "--scale", "2", "--out", d,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(png_size(&dir.join("02_overhead.png")), (256, 256));
    assert_eq!(png_size(&dir.join("02_top.png")), (256, 256));
    // The same seed draws the same pictures, byte for byte.
    let first = std::fs::read(dir.join("02_top.png")).unwrap();
    let out = drystack(&[
        "render", "--steps", "2", "--seed", "3", "--scale", "2", "--out", d,
    ]);
    assert!(out.status.success());
    assert_eq!(std::fs::read(dir.join("02_top.png")).unwrap(), first);
    std::fs::remove_dir_all(&dir).ok();
    for (args, expected) in [
        (vec!["render", "--steps", "0"], "--steps"),
        (vec!["render", "--scale", "0"], "--scale"),
        (vec!["render", "--policy", "greedy"], "unknown policy"),
        (
            vec!["render", "--rocks", "/nonexistent/rocks"],
            "/nonexistent/rocks",
        ),
        (
            vec!["render", "--out", "/proc/drystack-cannot-write"],
            "cannot create",
        ),
    ] {
        let out = drystack(&args);
        assert!(!out.status.success(), "{args:?} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(expected), "{args:?}: {err}");
    }
}

/// `compare` on `evaluate --out DIR`'s steps (`d` is DIR) against its
/// `objects`, and its refusals.
fn compare_reads_the_steps_back(d: &str, dir: &std::path::Path, objects: &[serde_json::Value]) {
    // compare reads the steps back: each policy's means, and the paired difference,
    // which over the same episodes is the difference of the means.
    let cmp = drystack(&["compare", d, "--json"]);
    assert!(
        cmp.status.success(),
        "{}",
        String::from_utf8_lossy(&cmp.stderr)
    );
    let c: serde_json::Value = serde_json::from_slice(&cmp.stdout).unwrap();
    assert_eq!(c["baseline"], "random");
    for (k, o) in objects.iter().enumerate() {
        assert_eq!(c["policies"][k]["policy"], o["policy"]);
        assert_eq!(c["policies"][k]["iou"]["mean"], o["iou"]["mean"]);
        assert_eq!(c["policies"][k]["ad"]["sem"], o["ad"]["sem"]);
    }
    let paired = &c["paired"][0];
    assert_eq!(paired["policy"], "cross-correlation");
    assert_eq!(paired["iou"]["n"], 2);
    let diff =
        objects[1]["iou"]["mean"].as_f64().unwrap() - objects[0]["iou"]["mean"].as_f64().unwrap();
    assert!(
        (paired["iou"]["mean"].as_f64().unwrap() - diff).abs() < 1e-12,
        "{c}"
    );
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "policy,episode,iou\nrandom,0,0.5\n").unwrap();
    let b = bad.to_str().unwrap();
    for (args, expected) in [
        (vec!["compare", b], "bad.csv: not a steps.csv"),
        (
            vec!["compare", d, "--baseline", "lookahead"],
            "--baseline lookahead: no such policy",
        ),
        (vec!["compare", d, d], "appears twice"),
    ] {
        let out = drystack(&args);
        assert!(!out.status.success(), "{args:?} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(expected), "{args:?}: {err}");
    }
}

#[test]
fn evaluate_prints_a_table_json_and_a_per_step_csv() {
    let dir = std::env::temp_dir().join(format!("drystack-eval-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    let args = [
        "evaluate",
        "--policy",
        "random,cross-correlation",
        "--episodes",
        "2",
        "--seed",
        "5",
        "--jobs",
        "2",
        "--json",
        "--out",
        d,
    ];
    let out = drystack(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // stderr is a pipe, not a terminal: each finished episode is a line.
    let err = String::from_utf8_lossy(&out.stderr);
    for name in ["random", "cross-correlation"] {
        for done in ["1/2", "2/2"] {
            let line = format!("{name}: {done} episodes done (episode ");
            assert_eq!(err.matches(&line).count(), 1, "{line} in {err}");
        }
    }
    let s = String::from_utf8_lossy(&out.stdout);
    let objects: Vec<serde_json::Value> = s
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(objects.len(), 2, "{s}");
    for (o, name) in objects.iter().zip(["random", "cross-correlation"]) {
        assert_eq!(o["policy"], name);
        assert_eq!(o["episodes"], 2);
        assert_eq!(o["seed"], 5);
        assert_eq!(o["rocks"], "test");
        let iou = o["iou"]["mean"].as_f64().unwrap();
        let ad = o["ad"]["mean"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&iou) && iou > 0.0, "{o}");
        assert!((0.0..=1.0).contains(&ad) && ad > 0.0, "{o}");
        assert!(o["iou"]["std"].as_f64().unwrap() >= 0.0);
        assert!(o["ms_per_step"].as_f64().unwrap() > 0.0);
    }
    let csv = std::fs::read_to_string(dir.join("steps.csv")).unwrap();
    assert_eq!(csv.lines().next(), Some("policy,episode,t,iou,ad"));
    assert_eq!(csv.lines().count(), 1 + 2 * 2 * 30);
    assert_eq!(png_size(&dir.join("iou.png")), (800, 500));
    assert_eq!(png_size(&dir.join("ad.png")), (800, 500));
    assert_eq!(png_size(&dir.join("final_random.png")), (512, 512));
    assert_eq!(
        png_size(&dir.join("final_cross-correlation.png")),
        (512, 512)
    );
    // No temporary file is left behind.
    assert!(std::fs::read_dir(&dir).unwrap().all(|e| !e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .contains(".tmp-")));
    // The table's IoU_30 is the mean of the episodes' last rows.
    let last: Vec<f64> = csv
        .lines()
        .filter(|l| l.starts_with("random,") && l.split(',').nth(2) == Some("30"))
        .map(|l| l.split(',').nth(3).unwrap().parse().unwrap())
        .collect();
    assert_eq!(last.len(), 2);
    let mean = (last[0] + last[1]) / 2.0;
    assert!((mean - objects[0]["iou"]["mean"].as_f64().unwrap()).abs() < 1e-12);
    // The same seed gives the same numbers whatever the thread count.
    let mut one = args.to_vec();
    one[8] = "1";
    let again = drystack(&one);
    let s2 = String::from_utf8_lossy(&again.stdout);
    let o2: serde_json::Value =
        serde_json::from_str(s2.lines().rfind(|l| l.starts_with('{')).unwrap()).unwrap();
    assert_eq!(o2["iou"], objects[1]["iou"]);
    assert_eq!(o2["ad"], objects[1]["ad"]);
    compare_reads_the_steps_back(d, &dir, &objects);
    std::fs::remove_dir_all(&dir).ok();
    for (args, expected) in [
        (vec!["evaluate", "--policy", "greedy"], "unknown policy"),
        (vec!["evaluate", "--episodes", "0"], "--episodes"),
        (vec!["evaluate", "--jobs", "0"], "--jobs"),
    ] {
        let out = drystack(&args);
        assert!(!out.status.success(), "{args:?} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(expected), "{args:?}: {err}");
    }
}

#[test]
fn evaluate_runs_the_greedy_policy_of_a_checkpoint() {
    use drystack::policy::qnet::{QModel, QNetConfig};
    let dir = std::env::temp_dir().join(format!("drystack-eval-q-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("net.safetensors");
    QModel::new(&QNetConfig::default(), 3, &candle_core::Device::Cpu)
        .unwrap()
        .save(&path)
        .unwrap();
    let p = path.to_str().unwrap();
    let out = drystack(&["evaluate", "--checkpoint", p, "--episodes", "1", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = String::from_utf8_lossy(&out.stdout);
    let o: serde_json::Value =
        serde_json::from_str(s.lines().rfind(|l| l.starts_with('{')).unwrap()).unwrap();
    assert_eq!(o["policy"], "q-network");
    assert_eq!(o["episodes"], 1);
    assert!(o["iou"]["mean"].as_f64().unwrap() >= 0.0);
    // A corrupt checkpoint is refused before any episode runs, naming the file.
    std::fs::write(&path, b"not a network").unwrap();
    let out = drystack(&["evaluate", "--checkpoint", p, "--episodes", "1"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("net.safetensors"));
    // --checkpoint and --policy exclude each other.
    let out = drystack(&["evaluate", "--checkpoint", p, "--policy", "random"]);
    assert!(!out.status.success());
    std::fs::remove_dir_all(&dir).ok();
}

/// `--physics fast` reaches the environment (other numbers, the same seed
/// repeating them) and says so; bad modes and settings files are refused.
#[test]
fn evaluate_and_render_take_a_physics_mode() {
    let json_of = |args: &[&str]| -> (serde_json::Value, String) {
        let out = drystack(args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let s = String::from_utf8_lossy(&out.stdout).to_string();
        let line = s.lines().rfind(|l| l.starts_with('{')).unwrap().to_string();
        (serde_json::from_str(&line).unwrap(), s)
    };
    let base = [
        "evaluate",
        "--policy",
        "random",
        "--episodes",
        "1",
        "--json",
    ];
    let (exact, _) = json_of(&base);
    let fast_args = [&base[..], &["--physics", "fast"]].concat();
    let (fast, text) = json_of(&fast_args);
    assert_eq!(exact["physics"], "exact");
    assert_eq!(fast["physics"], "fast");
    assert!(text.contains("fast physics"), "{text}");
    assert_ne!(exact["ad"], fast["ad"]);
    assert_eq!(json_of(&fast_args).0["ad"], fast["ad"]);
    // A settings file equal to the fast mode gives the fast mode's episode.
    let dir = std::env::temp_dir().join(format!("drystack-physics-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("physics.json");
    let f = file.to_str().unwrap();
    std::fs::write(
        &file,
        serde_json::to_string(&PhysicsSettings::fast()).unwrap(),
    )
    .unwrap();
    let (from_file, _) = json_of(&[&base[..], &["--physics-settings", f]].concat());
    assert_eq!(from_file["ad"], fast["ad"]);
    assert_eq!(from_file["physics"], f);
    for (contents, want) in [
        (
            "{\"engine\": \"rigid\", \"frction_scale\": 1}",
            "unknown field",
        ),
        ("{\"bare_shapes\": true}", "needs the rigid engine"),
    ] {
        std::fs::write(&file, contents).unwrap();
        let out = drystack(&[&base[..], &["--physics-settings", f]].concat());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(want),
            "{contents}: {err}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
    for args in [
        vec!["evaluate", "--physics", "quick"],
        vec!["render", "--physics", "quick"],
        vec!["bench", "env", "--physics", "quick"],
        vec!["train", "--out", "/nonexistent", "--physics", "quick"],
    ] {
        let out = drystack(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains("exact or fast"),
            "{args:?}: {err}"
        );
    }
    let render = std::env::temp_dir().join(format!("drystack-render-fast-{}", std::process::id()));
    let out = drystack(&[
        "render",
        "--steps",
        "2",
        "--physics",
        "fast",
        "--out",
        render.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("fast physics"));
    std::fs::remove_dir_all(&render).ok();
}

#[test]
fn train_checks_its_arguments() {
    let dir = std::env::temp_dir().join(format!("drystack-train-args-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    let fails_with = |args: &[&str], want: &str| {
        let out = drystack(args);
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(err.contains(want), "{args:?}: {err}");
    };
    fails_with(&["train", "--preset", "gpu", "--out", d], "unknown preset");
    fails_with(
        &["train", "--out", d, "--hours", "-1"],
        "--hours must be positive",
    );
    fails_with(&["train", "--out", d, "--resume"], "no checkpoint in");
    fails_with(
        &["train", "--out", d, "--resume", "--collectors", "3"],
        "takes the settings from the checkpoint",
    );
    fails_with(
        &["train", "--out", d, "--collectors", "0"],
        "collectors must be ≥ 1",
    );
    // --config: a missing file, a foreign one and bad settings name the file.
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("settings.json");
    let c = cfg.to_str().unwrap();
    fails_with(&["train", "--out", d, "--config", c], "cannot read");
    std::fs::write(&cfg, "{\"preset\": 3}").unwrap();
    fails_with(
        &["train", "--out", d, "--config", c],
        "not a training configuration",
    );
    let mut bad = drystack::learn::TrainConfig::cpu();
    bad.batch_size = 0;
    std::fs::write(&cfg, serde_json::to_string(&bad).unwrap()).unwrap();
    fails_with(
        &["train", "--out", d, "--config", c],
        "batch_size must be ≥ 1",
    );
    fails_with(
        &["train", "--out", d, "--config", c, "--preset", "cpu"],
        "cannot be used with",
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn evaluate_runs_the_shipped_learned_policy_beside_a_baseline() {
    let out = drystack(&[
        "evaluate",
        "--policy",
        "learned,random-goal",
        "--episodes",
        "2",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = String::from_utf8_lossy(&out.stdout);
    let rows: Vec<serde_json::Value> = s
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 2, "{s}");
    assert_eq!(rows[0]["policy"], "learned");
    assert_eq!(rows[1]["policy"], "random-goal");
    for r in &rows {
        let (iou, ad) = (
            r["iou"]["mean"].as_f64().unwrap(),
            r["ad"]["mean"].as_f64().unwrap(),
        );
        assert!(iou > 0.0 && iou < 1.0 && ad > 0.0 && ad <= 1.0, "{r}");
    }
}

/// The planner from the command line: render places with it; evaluate
/// refuses settings it cannot run.
#[test]
fn the_lookahead_planner_renders_and_checks_its_settings() {
    let dir = std::env::temp_dir().join(format!("drystack-render-la-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    let out = drystack(&[
        "render",
        "--policy",
        "lookahead",
        "--steps",
        "1",
        "--seed",
        "4",
        "--out",
        d,
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("policy lookahead"), "{text}");
    assert!(dir.join("01_top.png").exists());
    std::fs::remove_dir_all(&dir).ok();
    let out = drystack(&[
        "evaluate",
        "--policy",
        "lookahead",
        "--candidates",
        "0",
        "--episodes",
        "1",
    ]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("candidates, yaws and visible_rocks"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `drystack evaluate`'s peak resident memory, MB, over `episodes` random
/// episodes in the fast physics (as the command prints it).
fn evaluate_peak_mb(episodes: usize) -> f64 {
    let n = episodes.to_string();
    let out = drystack(&[
        "evaluate",
        "--policy",
        "random",
        "--physics",
        "fast",
        "--seed",
        "5",
        "--episodes",
        &n,
    ]);
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{s}");
    s.lines()
        .find_map(|l| l.strip_prefix("peak resident memory "))
        .and_then(|l| l.trim_end_matches(" MB").parse().ok())
        .unwrap_or_else(|| panic!("no peak memory line in {s}"))
}

/// An evaluation streams: its memory does not grow with its episodes
/// (about 4 minutes on 2 cores: `cargo test --release --test it
/// evaluation_memory -- --ignored --nocapture`).
#[test]
#[ignore]
fn evaluation_memory_does_not_grow_with_episodes() {
    let small = evaluate_peak_mb(20);
    let large = evaluate_peak_mb(1000);
    eprintln!("peak resident memory: 20 episodes {small:.0} MB, 1000 episodes {large:.0} MB");
    assert!(large <= 1.5 * small, "{large} MB against {small} MB");
}
