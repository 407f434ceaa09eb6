//! The teacher's labels: a shard round trip, the teacher's choice among its
//! candidates, refusal of corrupt, foreign and other-settings shards, a
//! mixed rollout, and a run killed with SIGKILL that resumes to the shards
//! an unbroken run makes.

use drystack::bullet::PhysicsMode;
use drystack::learn::labels::{self, LabelRunError, LabelSettings, MakeRollout, Shard};
use drystack::learn::StoreError;
use drystack::plan::LookaheadConfig;
use drystack::policy::{Baseline, BaselineKind, Policy, PolicyError};
use std::path::{Path, PathBuf};

fn settings(rollout: &str, share: f64) -> LabelSettings {
    LabelSettings {
        rocks: "train".into(),
        episode_length: 3,
        physics: PhysicsMode::Fast,
        planner: LookaheadConfig {
            candidates: 2,
            yaws: 2,
            ..LookaheadConfig::default()
        },
        rollout: rollout.into(),
        teacher_share: share,
        seed: 77,
        teacher_network: None,
        placement_noise: None,
    }
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("drystack-labels-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn names(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn shards_round_trip_and_label_the_teachers_choice() {
    let d = dir("round-trip");
    let s = settings("teacher", 1.0);
    let first = labels::label(&d, &s, 2, 2, None, None, &()).unwrap();
    assert_eq!((first.shards, first.made, first.states), (2, 2, 6));
    let (manifest, shards) = labels::read_all(&d).unwrap();
    assert_eq!(manifest.settings, s);
    assert_eq!(manifest.shards.len(), 2);
    for (e, shard) in shards.iter().enumerate() {
        assert_eq!(shard.header.episode, e as u64);
        assert_eq!(shard.header.seed, 77 + e as u64);
        for (t, st) in shard.states.iter().enumerate() {
            assert_eq!(st.t as usize, t);
            assert_eq!(st.candidates.len(), 4, "2 proposals × 2 yaws");
            // The teacher took the best-scoring candidate, and (its own
            // rollout) that is the step taken.
            let best = st
                .candidates
                .iter()
                .map(|c| c.score)
                .fold(f32::MIN, f32::max);
            assert_eq!(st.chosen().score, best);
            assert_eq!(st.taken_action, st.chosen().action);
            let yaw = std::f32::consts::TAU * st.chosen().yaw_index as f32 / 2.0;
            assert!((st.taken_yaw - yaw).abs() < 1e-6);
            // The state decodes to maps of the environment's sizes, with its goal.
            let obs = st.observation();
            assert_eq!(obs.overhead.dim(), (128, 128));
            assert_eq!(obs.object.dim(), (32, 32));
            assert!(obs.goal.iter().any(|&g| g > 0.0));
        }
        // What is read is what is written, byte for byte.
        let path = labels::shard_path(&d, e);
        assert_eq!(shard.to_bytes(), std::fs::read(&path).unwrap());
    }
    // A second run finds everything done.
    let again = labels::label(&d, &s, 2, 1, None, None, &()).unwrap();
    assert_eq!((again.shards, again.made, again.states), (2, 0, 6));
    // Other settings in the same folder are refused, naming the shard.
    let other = LabelSettings {
        seed: 78,
        ..s.clone()
    };
    let err = labels::label(&d, &other, 2, 1, None, None, &()).unwrap_err();
    assert!(
        matches!(&err, LabelRunError::OtherSettings { path, .. } if path.ends_with("shard-000000.dsl"))
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn corrupt_foreign_and_truncated_shards_are_refused_naming_the_file() {
    let d = dir("corrupt");
    let s = settings("teacher", 1.0);
    labels::label(&d, &s, 1, 1, None, None, &()).unwrap();
    let path = labels::shard_path(&d, 0);
    let good = std::fs::read(&path).unwrap();
    let refused = |bytes: &[u8], says: &str| {
        std::fs::write(&path, bytes).unwrap();
        let err = Shard::read(&path).unwrap_err();
        let text = drystack::report(&err);
        assert!(matches!(err, StoreError::Invalid { .. }), "{text}");
        assert!(
            text.contains("shard-000000.dsl") && text.contains(says),
            "{text}"
        );
        // A run resuming into the folder stops on it too, and keeps it.
        let run = labels::label(&d, &s, 1, 1, None, None, &()).unwrap_err();
        assert!(drystack::report(&run).contains("shard-000000.dsl"));
        assert_eq!(std::fs::read(&path).unwrap(), bytes);
    };
    let mut flipped = good.clone();
    flipped[5000] ^= 0x10;
    refused(&flipped, "checksum");
    refused(&good[..good.len() - 100], "checksum");
    refused(
        b"P3\n128 128\n255\n0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0",
        "not a drystack label shard",
    );
    let mut newer = good.clone();
    newer[8] = 9;
    refused(&newer, "format 9");
    // The manifest's checksum catches a shard swapped for another whole one.
    std::fs::write(&path, &good).unwrap();
    assert!(labels::read_all(&d).is_ok());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_mixed_rollout_takes_the_students_steps_and_the_teacher_labels_them() {
    let d = dir("mixed");
    let s = settings("random-goal", 0.0);
    let make: &MakeRollout = &|seed| {
        Ok::<Box<dyn Policy>, PolicyError>(Box::new(Baseline::new(BaselineKind::RandomGoal, seed)))
    };
    labels::label(&d, &s, 2, 2, Some(make), None, &()).unwrap();
    let (_, shards) = labels::read_all(&d).unwrap();
    let states: Vec<_> = shards.iter().flat_map(|s| &s.states).collect();
    assert_eq!(states.len(), 6);
    // The student's steps: its own actions at yaw 0, seldom the teacher's.
    assert!(states.iter().all(|st| st.taken_yaw == 0.0));
    let teachers = states
        .iter()
        .filter(|st| st.taken_action == st.chosen().action)
        .count();
    assert!(teachers < 3, "{teachers} of 6 steps were the teacher's");
    // A rollout named without its policy, or the teacher given one, is an error.
    assert!(labels::label(&d, &s, 2, 1, None, None, &()).is_err());
    let t = settings("teacher", 1.0);
    assert!(labels::label(&dir("mixed-2"), &t, 1, 1, Some(make), None, &()).is_err());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_killed_label_run_resumes_to_the_shards_of_an_unbroken_one() {
    let args = |out: &Path| -> Vec<String> {
        [
            "label",
            "--episodes",
            "8",
            "--episode-length",
            "6",
            "--physics",
            "fast",
            "--candidates",
            "2",
            "--yaws",
            "2",
            "--jobs",
            "1",
            "--seed",
            "5",
            "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([out.display().to_string()])
        .collect()
    };
    let whole = dir("unbroken");
    let out = crate::common::drystack(&args(&whole).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let killed = dir("killed");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_drystack"))
        .args(args(&killed))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Kill it once its second shard is written, mid-way through the third.
    let t0 = std::time::Instant::now();
    while !labels::shard_path(&killed, 1).exists() && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let left = names(&killed)
        .iter()
        .filter(|n| n.ends_with(".dsl"))
        .count();
    assert!(left < 8, "the run ended before it was killed");
    // Whatever it left is whole shards (and perhaps a temporary file).
    for name in names(&killed).iter().filter(|n| n.ends_with(".dsl")) {
        Shard::read(&killed.join(name)).unwrap();
    }
    let out =
        crate::common::drystack(&args(&killed).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for e in 0..8 {
        let a = std::fs::read(labels::shard_path(&whole, e)).unwrap();
        let b = std::fs::read(labels::shard_path(&killed, e)).unwrap();
        assert!(a == b, "shard {e} differs from the unbroken run's");
    }
    let manifest = |d: &Path| std::fs::read_to_string(d.join("manifest.json")).unwrap();
    assert_eq!(manifest(&whole), manifest(&killed));
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&killed);
}

#[test]
fn shards_made_apart_and_added_one_by_one_make_the_folder_a_run_makes() {
    // What a worker elsewhere (a Ray task) does: label one episode on its
    // own environment, and hand the bytes to the folder's owner.
    let s = settings("teacher", 1.0);
    let whole = dir("apart-whole");
    labels::label(&whole, &s, 3, 1, None, None, &()).unwrap();
    let apart = dir("apart-added");
    let mut folder = labels::LabelFolder::open(&apart, &s, 3).unwrap();
    assert_eq!(folder.todo(), &[0, 1, 2]);
    // Out of order, as tasks finish.
    for e in [2, 0, 1] {
        let shard = labels::label_one(&s, e, None, None).unwrap();
        let header = folder.add(&shard.to_bytes()).unwrap();
        assert_eq!(header.episode, e as u64);
    }
    assert!(folder.todo().is_empty());
    assert_eq!(folder.states(), 9);
    assert_eq!(names(&whole), names(&apart));
    for name in names(&whole) {
        assert_eq!(
            std::fs::read(whole.join(&name)).unwrap(),
            std::fs::read(apart.join(&name)).unwrap(),
            "{name}"
        );
    }
    // A reopened folder has nothing left to do; a shard of other settings,
    // or bytes that are no shard, are refused and change nothing.
    let mut reopened = labels::LabelFolder::open(&apart, &s, 3).unwrap();
    assert!(reopened.todo().is_empty());
    let other = LabelSettings {
        seed: 78,
        ..s.clone()
    };
    let foreign = labels::label_one(&other, 0, None, None).unwrap();
    assert!(matches!(
        reopened.add(&foreign.to_bytes()),
        Err(LabelRunError::OtherSettings { .. })
    ));
    assert!(matches!(
        reopened.add(b"not a shard"),
        Err(LabelRunError::Store(_))
    ));
    assert_eq!(
        std::fs::read(whole.join("shard-000000.dsl")).unwrap(),
        std::fs::read(apart.join("shard-000000.dsl")).unwrap()
    );
    // label_one checks its settings as label does.
    let bad = LabelSettings {
        teacher_share: 2.0,
        ..s.clone()
    };
    assert!(matches!(
        labels::label_one(&bad, 0, None, None),
        Err(LabelRunError::Config(_))
    ));
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&apart);
}
