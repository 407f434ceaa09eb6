//! Learning from the teacher's labels: a tiny labelled set is fitted (the
//! greedy choice becomes the teacher's, the regressions go to zero), the
//! n = 1 network learns from the unrotated candidates only, one DAgger round
//! runs end to end, and a run killed with SIGKILL resumes to the weights of
//! an unbroken one.

use crate::common::small_qnet;
use candle_core::Device;
use drystack::bullet::PhysicsMode;
use drystack::learn::imitate::{
    batch, batch_of_images, imitate, loss, Examples, ImitateConfig, ImitateOptions,
};
use drystack::learn::labels::{self, LabelSettings, MakeRollout};
use drystack::plan::LookaheadConfig;
use drystack::policy::qnet::{QModel, QNetConfig, QPolicy};
use drystack::policy::{Policy, PolicyError};
use std::path::{Path, PathBuf};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("drystack-imitate-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Labels of `episodes` 3-rock episodes (2 proposals × 2 yaws, fast physics).
fn tiny_labels(d: &Path, episodes: usize, rollout: Option<(&str, &MakeRollout)>) {
    let s = LabelSettings {
        rocks: "train".into(),
        episode_length: 3,
        physics: PhysicsMode::Fast,
        planner: LookaheadConfig {
            candidates: 2,
            yaws: 2,
            ..LookaheadConfig::default()
        },
        rollout: rollout.map_or("teacher".into(), |r| r.0.into()),
        teacher_share: if rollout.is_some() { 0.5 } else { 1.0 },
        seed: 31,
        teacher_network: None,
        placement_noise: None,
    };
    labels::label(d, &s, episodes, 2, rollout.map(|r| r.1), None, &()).unwrap();
}

fn tiny_config(yaws: usize) -> ImitateConfig {
    ImitateConfig {
        net: QNetConfig {
            yaws,
            input_scale: 4.0,
            ..small_qnet()
        },
        learning_rate: 1e-3,
        batch: 6,
        eval_every: 1_000_000,
        eval_episodes: 1,
        ..ImitateConfig::default()
    }
}

fn options(out: &Path, labels: &[PathBuf], updates: u64) -> ImitateOptions {
    ImitateOptions {
        out: out.to_path_buf(),
        labels: labels.to_vec(),
        updates,
        seconds: None,
        resume: false,
        init: None,
        threads: Some(2),
    }
}

#[test]
fn a_tiny_labelled_set_is_fitted() {
    let (labels_dir, out) = (dir("fit-labels"), dir("fit-run"));
    tiny_labels(&labels_dir, 2, None);
    let cfg = tiny_config(2);
    let data = Examples::read(std::slice::from_ref(&labels_dir), &cfg).unwrap();
    assert_eq!((data.examples.len(), data.skipped), (6, 0));
    let state = imitate(
        &cfg,
        &options(&out, std::slice::from_ref(&labels_dir), 600),
        &(),
    )
    .unwrap();
    assert_eq!(state.updates, 600);
    let model = QModel::load(&out.join("last.safetensors"), Some(&cfg.net), &Device::Cpu).unwrap();
    let all: Vec<_> = data.examples.iter().collect();
    let b = batch(&all, &cfg.net, &Device::Cpu).unwrap();
    let (_, l) = loss(&model.net, &cfg, &b).unwrap();
    eprintln!("after 600 updates: {l:?}");
    assert!(l.score < 1e-4 && l.value < 1e-3 && l.choice < 0.05, "{l:?}");
    // Matched over every action, the preference is matched over the
    // candidates alone too (the ranking's KL, renormalised on them).
    assert!(l.rank >= -1e-4 && l.rank < 0.05, "{l:?}");
    // The greedy action is a candidate, scored as well as the teacher's to
    // within the fit (near-ties among candidates may go either way).
    let q: Vec<Vec<f32>> = model.net.forward(&b.m, &b.n).unwrap().to_vec2().unwrap();
    for (e, q) in data.examples.iter().zip(&q) {
        let greedy = drystack::policy::qnet::argmax(q) as u32;
        let c = e.candidates.iter().find(|c| c.0 == greedy);
        assert!(
            c.is_some_and(|c| c.1 > -0.02),
            "greedy {greedy} of {:?}",
            e.candidates
        );
    }
    // The run logged its evaluation and kept the baselines for the curve.
    let log = std::fs::read_to_string(out.join("log.csv")).unwrap();
    assert_eq!(log.lines().count(), 2, "{log}");
    assert!(out.join("baselines.json").exists() && out.join("best.safetensors").exists());
    // Its policy acts with a yaw from the network's two.
    let mut p = QPolicy::load(&out.join("best.safetensors")).unwrap();
    let mut env = drystack::env::StackEnv::new(drystack::env::EnvConfig::default()).unwrap();
    let (obs, _) = env.reset(Some(3)).unwrap();
    let (_, yaw) = p.act_with_yaw(&obs).unwrap();
    assert!(yaw == 0.0 || (yaw - std::f64::consts::PI).abs() < 1e-12);
    // A network of one yaw learns from the unrotated candidates only.
    let one = Examples::read(std::slice::from_ref(&labels_dir), &tiny_config(1)).unwrap();
    assert_eq!(one.examples.len(), 6);
    let s = 25; // a 32/8 network's action side
    for e1 in &one.examples {
        let b = batch(&[e1], &tiny_config(1).net, &Device::Cpu).unwrap();
        let choice: Vec<u32> = b.choice.to_vec1().unwrap();
        assert!((choice[0] as usize) < s * s, "yaw 0's actions only");
    }
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&labels_dir);
}

#[test]
fn a_mirrored_example_is_its_image_maps_and_actions_alike() {
    let labels_dir = dir("mirror-labels");
    tiny_labels(&labels_dir, 1, None);
    let cfg = tiny_config(2);
    let data = Examples::read(std::slice::from_ref(&labels_dir), &cfg).unwrap();
    let e = &data.examples[1];
    let (o, k, s) = (cfg.net.overhead, cfg.net.object, cfg.net.action_side());
    let dev = Device::Cpu;
    let plain = batch(&[e], &cfg.net, &dev).unwrap();
    let flat =
        |t: &candle_core::Tensor| -> Vec<f32> { t.flatten_all().unwrap().to_vec1().unwrap() };
    let (m0, n0) = (flat(&plain.m), flat(&plain.n));
    let acts0: Vec<u32> = plain.cand_actions.flatten_all().unwrap().to_vec1().unwrap();
    let choice0: Vec<u32> = plain.choice.to_vec1().unwrap();
    for image in [(true, false), (false, true), (true, true)] {
        let b = batch_of_images(&[e], &[image], &cfg.net, &dev).unwrap();
        let back = |i: usize, side: usize| if image.0 { side - 1 - i } else { i };
        let back_j = |j: usize, side: usize| if image.1 { side - 1 - j } else { j };
        // Overhead and goal (2 planes of o × o), the object at each yaw (k × k).
        let m = flat(&b.m);
        for p in 0..2 {
            for i in 0..o {
                for j in 0..o {
                    let want = m0[p * o * o + back(i, o) * o + back_j(j, o)];
                    assert_eq!(
                        m[p * o * o + i * o + j],
                        want,
                        "{image:?} plane {p} ({i}, {j})"
                    );
                }
            }
        }
        let n = flat(&b.n);
        for y in 0..cfg.net.yaws {
            for i in 0..k {
                for j in 0..k {
                    let want = n0[y * k * k + back(i, k) * k + back_j(j, k)];
                    assert_eq!(n[y * k * k + i * k + j], want);
                }
            }
        }
        // The teacher's choice and each candidate move with the maps; their targets do not.
        let mirrored = |a: u32| {
            let a = a as usize;
            (a / (s * s) * s * s + back(a / s % s, s) * s + back_j(a % s, s)) as u32
        };
        let choice: Vec<u32> = b.choice.to_vec1().unwrap();
        assert_eq!(choice, vec![mirrored(choice0[0])]);
        assert_ne!(choice, choice0, "{image:?} moves the choice");
        let acts: Vec<u32> = b.cand_actions.flatten_all().unwrap().to_vec1().unwrap();
        let want: Vec<u32> = acts0
            .iter()
            .zip(e.candidates.iter().map(Some).chain(std::iter::repeat(None)))
            .map(|(&a, c)| if c.is_some() { mirrored(a) } else { a })
            .collect();
        assert_eq!(acts, want);
        assert_eq!(flat(&b.cand_targets), flat(&plain.cand_targets));
        assert_eq!(flat(&b.value), flat(&plain.value));
    }
    assert!(batch_of_images(&[e], &[], &cfg.net, &dev).is_err());
    // A run learning from the images goes as a plain one does.
    let out = dir("mirror-run");
    let mirrored_cfg = ImitateConfig {
        mirrors: true,
        ..cfg.clone()
    };
    let state = imitate(
        &mirrored_cfg,
        &options(&out, std::slice::from_ref(&labels_dir), 40),
        &(),
    )
    .unwrap();
    assert_eq!(state.updates, 40);
    let run: ImitateConfig =
        serde_json::from_str(&std::fs::read_to_string(out.join("config.json")).unwrap()).unwrap();
    assert!(run.mirrors, "the run records its setting");
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&labels_dir);
}

#[test]
fn one_dagger_round_on_a_tiny_task() {
    let (round0, run0, round1, run1) = (dir("d-l0"), dir("d-r0"), dir("d-l1"), dir("d-r1"));
    tiny_labels(&round0, 2, None);
    let cfg = tiny_config(2);
    imitate(
        &cfg,
        &options(&run0, std::slice::from_ref(&round0), 30),
        &(),
    )
    .unwrap();
    // The student rolls out (half the steps), the teacher labels its states.
    let student = QPolicy::load(&run0.join("best.safetensors")).unwrap();
    let make: &MakeRollout =
        &move |_| Ok::<Box<dyn Policy>, PolicyError>(Box::new(student.clone()));
    tiny_labels(&round1, 2, Some(("round-0 student", make)));
    let (_, shards) = labels::read_all(&round1).unwrap();
    assert_eq!(shards.iter().map(|s| s.states.len()).sum::<usize>(), 6);
    // The next round learns from both rounds, starting from the last weights.
    let mut opts = options(&run1, &[round0.clone(), round1.clone()], 30);
    opts.init = Some(run0.join("best.safetensors"));
    let data = Examples::read(&opts.labels, &cfg).unwrap();
    assert_eq!(data.examples.len(), 12);
    let state = imitate(&cfg, &opts, &()).unwrap();
    assert_eq!(state.updates, 30);
    for d in [round0, run0, round1, run1] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_killed_imitation_run_resumes_to_the_weights_of_an_unbroken_one() {
    let labels_dir = dir("kill-labels");
    tiny_labels(&labels_dir, 2, None);
    let config = dir("kill-config");
    std::fs::create_dir_all(&config).unwrap();
    let cfg_path = config.join("config.json");
    let cfg = ImitateConfig {
        eval_every: 10,
        keep_checkpoints: 10,
        ..tiny_config(2)
    };
    std::fs::write(&cfg_path, serde_json::to_string(&cfg).unwrap()).unwrap();
    let args = |out: &Path, resume: bool| -> Vec<String> {
        let mut a: Vec<String> = ["imitate", "--updates", "60", "--jobs", "2", "--labels"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        a.push(labels_dir.display().to_string());
        a.push("--out".into());
        a.push(out.display().to_string());
        if resume {
            a.push("--resume".into());
        } else {
            a.push("--config".into());
            a.push(cfg_path.display().to_string());
        }
        a
    };
    let run = |a: Vec<String>| {
        let out = crate::common::drystack(&a.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let whole = dir("kill-whole");
    run(args(&whole, false));
    let killed = dir("kill-killed");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_drystack"))
        .args(args(&killed, false))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let second = drystack::learn::imitate::checkpoint_path(&killed, 20);
    let t0 = std::time::Instant::now();
    while !second.exists() && t0.elapsed().as_secs() < 300 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(
        !drystack::learn::imitate::checkpoint_path(&killed, 60).exists(),
        "the run ended before it was killed"
    );
    run(args(&killed, true));
    // The same weights, bit for bit (the files' metadata may list its keys
    // in another order: safetensors writes them from a hash map).
    let weights = |d: &Path| -> Vec<(String, Vec<u32>)> {
        let m = QModel::load(&d.join("last.safetensors"), None, &Device::Cpu).unwrap();
        let data = m.varmap.data().lock().unwrap();
        let mut names: Vec<&String> = data.keys().collect();
        names.sort();
        names
            .into_iter()
            .map(|n| {
                let v: Vec<f32> = data[n]
                    .as_tensor()
                    .flatten_all()
                    .unwrap()
                    .to_vec1()
                    .unwrap();
                (n.clone(), v.iter().map(|x| x.to_bits()).collect())
            })
            .collect()
    };
    assert!(
        weights(&whole) == weights(&killed),
        "the resumed run's weights differ"
    );
    let log = |d: &Path| -> Vec<String> {
        std::fs::read_to_string(d.join("log.csv"))
            .unwrap()
            .lines()
            .map(|l| {
                // Columns 1 and 8: wall_s and decision_s.
                let f: Vec<&str> = l.split(',').collect();
                [&f[..1], &f[2..8], &f[9..]].concat().join(",")
            })
            .collect()
    };
    // The same rows, but for the wall and decision times.
    assert_eq!(log(&whole), log(&killed));
    for d in [labels_dir, config, whole, killed] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn value_targets_are_the_final_score_or_what_the_next_k_steps_add() {
    use drystack::learn::imitate::value_targets;
    use drystack::learn::labels::LabeledState;
    let state = |t: u16, iou: f32, ad: f32| LabeledState {
        overhead: Vec::new(),
        object: Vec::new(),
        goal: [0; 4],
        goal_byte: 0,
        t,
        teacher: 0,
        taken_yaw: 0.0,
        taken_action: 0,
        iou_after: iou,
        ad_after: ad,
        candidates: Vec::new(),
    };
    // S after each step, with weights (1, 0.5): 0.6, 0.7, 0.9 (before the first: 0.5).
    let states = [
        state(0, 0.125, 0.95),
        state(1, 0.25, 0.9),
        state(2, 0.5, 0.8),
    ];
    let w = (1.0, 0.5);
    let close = |a: Vec<f32>, b: [f64; 3]| {
        assert_eq!(a.len(), 3);
        for (x, y) in a.iter().zip(b) {
            assert!((*x as f64 - y).abs() < 1e-6, "{a:?} against {b:?}");
        }
    };
    close(value_targets(&states, w, None), [0.9, 0.9, 0.9]);
    close(value_targets(&states, w, Some(1)), [0.1, 0.1, 0.2]);
    close(value_targets(&states, w, Some(2)), [0.2, 0.3, 0.2]);
    close(value_targets(&states, w, Some(30)), [0.4, 0.3, 0.2]);
    assert!(value_targets(&[], w, Some(1)).is_empty());
    let cfg = ImitateConfig {
        value_steps: Some(0),
        ..ImitateConfig::default()
    };
    assert!(cfg.validate().is_err());
}

/// `scripts/train-v2.sh ARGS` at the smallest sizes, with its run, snapshot
/// and models folders; its output (it must succeed).
fn train_v2(args: &[&str], run: &Path, saved: &Path, models: &Path) -> String {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/train-v2.sh");
    let out = std::process::Command::new("bash")
        .arg(&script)
        .args(args)
        .env("DRYSTACK", env!("CARGO_BIN_EXE_drystack"))
        .env("V2_DIR", run)
        .env("V2_SAVED", saved)
        .env("V2_MODELS", models)
        .envs(
            [
                ("V2_LABEL_EPISODES", "1"),
                ("V2_UPDATES0", "2"),
                ("V2_DAGGER_EPISODES", "1"),
                ("V2_UPDATES1", "2"),
                ("V2_VALUE_EPISODES", "1"),
                ("V2_VALUE_UPDATES", "2"),
                ("V2_EVAL_EPISODES", "1"),
            ]
            .iter()
            .copied(),
        )
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{text}");
    text
}

/// The (stage, outcome) rows of a stages.csv, each of five fields with its seconds a count.
fn stages(path: &Path) -> Vec<(String, String)> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 5, "{l}");
            assert!(f[1].parse::<u64>().is_ok(), "{l}");
            (f[0].to_string(), f[2].to_string())
        })
        .collect()
}

/// The stages of `rows`, each of which must be done.
fn names(rows: &[(String, String)]) -> Vec<String> {
    rows.iter()
        .inspect(|(_, outcome)| assert_eq!(outcome, "done"))
        .map(|(s, _)| s.clone())
        .collect()
}

/// `make train-v2` at the smallest sizes, end to end: every stage recorded
/// done, then, on a "fresh machine" (run folder gone) that has only the
/// committed snapshot of rounds 0 and its labels' manifest, round 0 is not
/// trained again and the same network is shipped, bit for bit (about 4
/// minutes on 2 cores: `cargo test --release --test it train_v2 --
/// --ignored`).
#[test]
#[ignore]
fn train_v2_records_its_stages_and_goes_on_from_a_snapshot() {
    let root = dir("train-v2");
    let (run, saved, models) = (root.join("run"), root.join("saved"), root.join("models"));
    std::fs::create_dir_all(&models).unwrap();
    let pipeline = |args: &[&str]| train_v2(args, &run, &saved, &models);
    let all = [
        "labels",
        "round0",
        "dagger1",
        "round1",
        "ship",
        "value-labels",
        "value",
    ];
    pipeline(&[]);
    assert_eq!(names(&stages(&run.join("stages.csv"))), all);
    let shipped = std::fs::read(models.join("cpu-v2.safetensors")).unwrap();
    let value = std::fs::read(models.join("cpu-v2-value.safetensors")).unwrap();
    assert_eq!(
        value,
        std::fs::read(run.join("value/last.safetensors")).unwrap()
    );
    // Done again: nothing runs.
    let again = pipeline(&[]);
    assert!(!again.contains("1/7"), "{again}");
    assert_eq!(stages(&run.join("stages.csv")).len(), all.len());

    pipeline(&["snapshot"]);
    for round in ["round0", "round1", "value"] {
        assert!(saved.join(round).join("log.csv").exists(), "{round}");
        // A round done is never resumed: no checkpoint is committed.
        assert!(!saved.join(round).join("checkpoints").exists(), "{round}");
    }
    // A fresh machine with the snapshot taken after round 0: the label set
    // is made again for round 1, round 0 is not trained again.
    std::fs::remove_dir_all(&run).unwrap();
    for gone in [
        "round1",
        "value",
        "value-labels",
        "dagger1",
        "cpu-v2.safetensors",
    ] {
        let p = saved.join(gone);
        if p.is_dir() {
            std::fs::remove_dir_all(p).unwrap();
        } else {
            std::fs::remove_file(p).unwrap();
        }
    }
    std::fs::remove_file(models.join("cpu-v2.safetensors")).unwrap();
    let record = saved.join("stages.csv");
    let kept: Vec<String> = std::fs::read_to_string(&record)
        .unwrap()
        .lines()
        .take(3) // the header, labels and round 0
        .map(String::from)
        .collect();
    std::fs::write(&record, kept.join("\n") + "\n").unwrap();
    let resumed = pipeline(&[]);
    assert!(resumed.contains("restoring round0"), "{resumed}");
    assert!(!resumed.contains("2/7"), "{resumed}");
    let rows = names(&stages(&run.join("stages.csv")));
    assert_eq!(rows[..2], all[..2]);
    assert_eq!(
        rows[2..],
        [
            "labels",
            "dagger1",
            "round1",
            "ship",
            "value-labels",
            "value"
        ]
    );
    assert!(
        std::fs::read(models.join("cpu-v2.safetensors")).unwrap() == shipped,
        "the resumed pipeline shipped another network"
    );
    let _ = std::fs::remove_dir_all(root);
}
