//! Training: the agent solves a tiny task, the sum tree samples by
//! priority, the target network moves only at its period, checkpoints
//! resume exactly, byte storage round-trips, and a run is reproducible.

use candle_core::{Device, Tensor};
use drystack::env::Observation;
use drystack::learn::checkpoint::{self, Checkpoint};
use drystack::learn::dqn::{DqnConfig, DqnLearner};
use drystack::learn::replay::{ReplayConfig, ReplayMemory, SumTree, BYTE_STEP};
use drystack::learn::train::{train, TrainOptions};
use drystack::learn::{Linear, StoreError, TrainConfig, TrainError};
use drystack::policy::qnet::{QModel, QNetConfig};
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn tiny_net() -> QNetConfig {
    QNetConfig {
        overhead: 16,
        object: 4,
        filters: 4,
        left_levels: 2,
        right_levels: 1,
        correlation_channels: 4,
        post_filters: 4,
        post_convs: 1,
        dueling_units: 8,
        ..QNetConfig::default()
    }
}

fn replay(capacity: usize, alpha: f64, n_step: usize) -> ReplayConfig {
    ReplayConfig {
        capacity,
        alpha,
        priority_epsilon: 1e-3,
        n_step,
        gamma: 0.9,
    }
}

/// A state of the tiny task: a goal rectangle, an overhead map with a raised
/// patch over rows `patch` (all columns), and a small rock.
fn state(patch: std::ops::Range<usize>, level: f32) -> Observation {
    let mut overhead = Array2::<f32>::zeros((16, 16));
    for i in patch {
        for j in 0..16 {
            overhead[(i, j)] = level;
        }
    }
    let mut goal = Array2::<f32>::zeros((16, 16));
    for i in 4..12 {
        for j in 4..12 {
            goal[(i, j)] = 0.25;
        }
    }
    let mut object = Array2::<f32>::zeros((4, 4));
    for k in 1..3 {
        for l in 1..3 {
            object[(k, l)] = 0.05;
        }
    }
    Observation {
        overhead,
        goal,
        object,
        site: drystack::env::Site::THESIS,
    }
}

fn tempdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("drystack-learn-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Two steps with a known optimum. In s0, actions in rows 0..=3 lead to s1
/// with reward 0, every other action ends the episode with 0.3. In s1,
/// actions in rows 9..=12 end it with 1, others with 0. With γ = 0.9,
/// Q*(s0, top) = 0.9, Q*(s0, other) = 0.3, Q*(s1, bottom) = 1, Q*(s1, other) = 0.
#[test]
fn the_agent_solves_a_two_step_task_with_a_known_optimal_value() {
    let cfg = tiny_net();
    let side = cfg.action_side();
    let dev = Device::Cpu;
    let mut mem = ReplayMemory::new(replay(4096, 0.0, 1), 16, 4);
    let s0 = state(0..4, 0.02);
    let s1 = state(12..16, 0.06);
    for a in 0..side * side {
        let i = a / side;
        let id0 = mem.push_state(&s0).unwrap();
        if i <= 3 {
            let id1 = mem.push_state(&s1).unwrap();
            mem.record(id0, a as u32, 0.0, Some(id1)).unwrap();
        } else {
            mem.record(id0, a as u32, 0.3, None).unwrap();
        }
        let id1 = mem.push_state(&s1).unwrap();
        let r = if (9..=12).contains(&i) { 1.0 } else { 0.0 };
        mem.record(id1, a as u32, r, None).unwrap();
    }
    let config = DqnConfig {
        gamma: 0.9,
        learning_rate: 3e-3,
        beta1: 0.9,
        beta2: 0.999,
        adam_epsilon: 1e-8,
        ..DqnConfig::default()
    };
    let mut learner = DqnLearner::new(QModel::new(&cfg, 7, &dev).unwrap(), config, &dev).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for u in 0..600 {
        let s = mem.sample(32, 0.0, &mut rng).unwrap();
        let batch = mem.batch(&s.slots, false, &dev).unwrap();
        learner.update(&batch, None).unwrap();
        if (u + 1) % 50 == 0 {
            learner.sync_target(&dev).unwrap();
        }
    }
    let q_of = |obs: &Observation| -> Vec<f32> {
        let mut m: Vec<f32> = obs.overhead.iter().copied().collect();
        m.extend(obs.goal.iter());
        let m = Tensor::from_vec(m, (1, 2, 16, 16), &dev).unwrap();
        let n = Tensor::from_vec(
            obs.object.iter().copied().collect::<Vec<_>>(),
            (1, 1, 4, 4),
            &dev,
        )
        .unwrap();
        learner
            .online()
            .net
            .forward(&m, &n)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1()
            .unwrap()
    };
    let (q0, q1) = (q_of(&s0), q_of(&s1));
    let best = |q: &[f32]| drystack::policy::qnet::argmax(q);
    let (b0, b1) = (best(&q0), best(&q1));
    assert!(
        b0 / side <= 3,
        "greedy action in s0 is row {} (want 0..=3)",
        b0 / side
    );
    assert!(
        (9..=12).contains(&(b1 / side)),
        "greedy action in s1 is row {}",
        b1 / side
    );
    let (v0, v1) = (q0[b0], q1[b1]);
    println!("Q(s0, greedy) = {v0} (true 0.9), Q(s1, greedy) = {v1} (true 1)");
    assert!((v0 - 0.9).abs() < 0.09, "Q(s0) = {v0}, true 0.9");
    assert!((v1 - 1.0).abs() < 0.1, "Q(s1) = {v1}, true 1");
}

#[test]
fn sum_tree_samples_in_proportion_to_the_priorities() {
    let p = [1.0, 2.0, 0.0, 4.0, 0.5, 8.0, 3.0, 1.5];
    let mut t = SumTree::new(p.len());
    for (i, &x) in p.iter().enumerate() {
        t.set(i, x);
    }
    assert_eq!(t.total(), p.iter().sum::<f64>());
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let n = 100_000;
    let mut counts = [0usize; 8];
    for _ in 0..n {
        counts[t.find(rng.random::<f64>() * t.total())] += 1;
    }
    assert_eq!(counts[2], 0, "a zero priority is never drawn");
    let total = t.total();
    let chi2: f64 = p
        .iter()
        .zip(&counts)
        .filter(|(&x, _)| x > 0.0)
        .map(|(&x, &c)| {
            let e = n as f64 * x / total;
            (c as f64 - e).powi(2) / e
        })
        .sum();
    // 6 degrees of freedom: P(χ² > 22.46) = 0.001.
    assert!(chi2 < 22.46, "χ² = {chi2}, counts {counts:?}");
}

#[test]
fn prioritised_memory_samples_by_priority_to_the_alpha_and_weighs_by_beta() {
    let mut mem = ReplayMemory::new(replay(64, 0.5, 1), 16, 4);
    let s = state(0..2, 0.01);
    let mut slots = Vec::new();
    for a in 0..4u32 {
        let id = mem.push_state(&s).unwrap();
        mem.record(id, a, 0.0, None).unwrap();
        slots.push(id as usize);
    }
    // Priorities (|δ| + ε)^α with |δ| = 0, 3, 8, 15 and ε = 1e-3.
    mem.update_priorities(&slots, &[0.0, 3.0, 8.0, 15.0]);
    let want: Vec<f64> = [0.0f64, 3.0, 8.0, 15.0]
        .iter()
        .map(|d| (d + 1e-3).sqrt())
        .collect();
    let sum: f64 = want.iter().sum();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut counts = [0usize; 4];
    let draws = 4000;
    for _ in 0..draws / 8 {
        let smp = mem.sample(8, 1.0, &mut rng).unwrap();
        for (&k, &w) in smp.slots.iter().zip(&smp.weights) {
            counts[k] += 1;
            // β = 1: w ∝ 1 / P(i), normalised by the largest in the batch.
            assert!(w > 0.0 && w <= 1.0);
        }
    }
    for k in 1..4 {
        let f = counts[k] as f64 / draws as f64;
        assert!(
            (f - want[k] / sum).abs() < 0.03,
            "slot {k}: {f} vs {}",
            want[k] / sum
        );
    }
}

#[test]
fn byte_storage_round_trips_maps_within_one_quantisation_step() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut mem = ReplayMemory::new(replay(8, 0.0, 1), 16, 4);
    let mut obs = state(0..0, 0.0);
    obs.overhead
        .iter_mut()
        .for_each(|v| *v = rng.random::<f32>() * 0.375);
    obs.object
        .iter_mut()
        .for_each(|v| *v = rng.random::<f32>() * 0.125);
    let id = mem.push_state(&obs).unwrap();
    let back = mem.state(id as usize).unwrap();
    for (a, b) in obs
        .overhead
        .iter()
        .zip(back.overhead.iter())
        .chain(obs.object.iter().zip(back.object.iter()))
    {
        assert!((a - b).abs() <= BYTE_STEP / 2.0 + 1e-7, "{a} -> {b}");
    }
    // The goal is stored as its rectangle: 0.25 m is 170 bytes exactly.
    for (a, b) in obs.goal.iter().zip(back.goal.iter()) {
        assert!((a - b).abs() < 1e-6);
    }
    // A map of the wrong size or with NaN is refused and nothing is stored.
    let before = mem.states_pushed();
    let mut bad = obs.clone();
    bad.overhead[(3, 3)] = f32::NAN;
    assert!(mem.push_state(&bad).is_err());
    let small = state(0..0, 0.0);
    let small = Observation {
        object: Array2::zeros((3, 3)),
        ..small
    };
    assert!(mem.push_state(&small).is_err());
    assert_eq!(mem.states_pushed(), before);
}

#[test]
fn n_step_returns_sum_discounted_rewards_and_stop_at_the_episode_end() {
    let dev = Device::Cpu;
    let mut mem = ReplayMemory::new(replay(16, 0.0, 3), 16, 4);
    let ids: Vec<u64> = (0..4)
        .map(|k| mem.push_state(&state(0..k, 0.01)).unwrap())
        .collect();
    mem.record(ids[0], 1, 1.0, Some(ids[1])).unwrap();
    mem.record(ids[1], 2, 2.0, Some(ids[2])).unwrap();
    mem.record(ids[2], 3, 4.0, Some(ids[3])).unwrap();
    mem.record(ids[3], 4, 8.0, None).unwrap();
    let b = mem.batch(&[0, 2], false, &dev).unwrap();
    let r: Vec<f32> = b.rewards.to_vec1().unwrap();
    let d: Vec<f32> = b.discounts.unwrap().to_vec1().unwrap();
    // Slot 0: 1 + 0.9·2 + 0.81·4, bootstrapped from slot 3 with 0.9³.
    assert!((r[0] - (1.0 + 1.8 + 3.24)).abs() < 1e-5 && (d[0] - 0.729).abs() < 1e-6);
    // Slot 2: 4 + 0.9·8, then the episode ends: no bootstrap.
    assert!((r[1] - 11.2).abs() < 1e-5 && d[1] == 0.0);
}

/// A run small enough for a test: the tiny network at 1/8 of the
/// resolution, 3-rock episodes, a few updates.
fn tiny_run() -> TrainConfig {
    let mut c = TrainConfig::cpu();
    c.net = QNetConfig {
        overhead: 16,
        object: 4,
        ..tiny_net()
    };
    c.replay.capacity = 512;
    c.demo_transitions = 6;
    c.pretrain_updates = 2;
    c.batch_size = 4;
    c.updates = 8;
    c.warmup_transitions = 6;
    c.transitions_per_update = 1;
    c.round_updates = 2;
    c.target_period = 4;
    c.epsilon = Linear {
        start: 0.5,
        end: 0.1,
        steps: 8,
    };
    c.eval_period = 2;
    c.eval_episodes = 1;
    c.collectors = 1;
    c.keep_checkpoints = 10;
    c.episode_length = 3;
    c
}

/// A quiet run's options on the CPU with seed 11, into `dir`.
fn options(dir: &Path, resume: bool, updates: Option<u64>) -> TrainOptions {
    TrainOptions {
        dir: dir.to_path_buf(),
        seed: 11,
        resume,
        updates,
        max_wall_s: None,
        progress: false,
        save_replay: false,
        device: "cpu".into(),
        physics: None,
        init: None,
    }
}

fn run(config: TrainConfig, dir: &Path, resume: bool, updates: Option<u64>) {
    train(config, &options(dir, resume, updates), &mut |_| Ok(())).unwrap();
}

fn tensors_equal(a: &BTreeMap<String, Tensor>, b: &BTreeMap<String, Tensor>) -> bool {
    a.len() == b.len()
        && a.iter().all(|(k, t)| {
            let u = &b[k];
            let x: Vec<f32> = t.flatten_all().unwrap().to_vec1().unwrap();
            let y: Vec<f32> = u.flatten_all().unwrap().to_vec1().unwrap();
            x.iter().zip(&y).all(|(p, q)| p.to_bits() == q.to_bits())
        })
}

fn ckpt(dir: &Path, updates: u64) -> Checkpoint {
    Checkpoint::load(
        &dir.join("checkpoints").join(checkpoint::file_name(updates)),
        &Device::Cpu,
    )
    .unwrap()
}

/// A learner restored from checkpoint `c6` (update 6) holds exactly what was saved.
fn restoring_gives_back_what_was_saved(c6: &Checkpoint) {
    let mut l = DqnLearner::new(
        QModel::new(&c6.config.net, 0, &Device::Cpu).unwrap(),
        c6.config.dqn.clone(),
        &Device::Cpu,
    )
    .unwrap();
    l.restore(
        &c6.online,
        &c6.target,
        &c6.optimizer,
        c6.state.updates,
        &Device::Cpu,
    )
    .unwrap();
    assert!(tensors_equal(&l.online_weights().unwrap(), &c6.online));
    assert!(tensors_equal(l.target_weights(), &c6.target));
    let st = l.optimizer_state().unwrap();
    assert_eq!(st.step, c6.optimizer.step);
    let split = |s: &drystack::learn::dqn::AdamState, second: bool| -> BTreeMap<String, Tensor> {
        s.moments
            .iter()
            .map(|(k, (m, v))| (k.clone(), if second { v.clone() } else { m.clone() }))
            .collect()
    };
    assert!(tensors_equal(
        &split(&st, false),
        &split(&c6.optimizer, false)
    ));
    assert!(tensors_equal(
        &split(&st, true),
        &split(&c6.optimizer, true)
    ));
    assert_eq!(l.updates(), 6);
}

#[test]
fn training_runs_are_reproducible_move_the_target_at_its_period_and_resume_exactly() {
    let a = tempdir("a");
    let b = tempdir("b");
    run(tiny_run(), &a, false, None);
    run(tiny_run(), &b, false, None);
    // Bit for bit from the seed with one collector: every checkpoint.
    for u in [2, 4, 6, 8] {
        let (x, y) = (ckpt(&a, u), ckpt(&b, u));
        assert!(
            tensors_equal(&x.online, &y.online),
            "online weights differ at {u}"
        );
        assert!(tensors_equal(&x.target, &y.target));
        assert_eq!(x.state, y.state.clone_with_wall(x.state.wall_s));
    }
    let strip = |d: &Path| -> Vec<String> {
        std::fs::read_to_string(d.join("log.csv"))
            .unwrap()
            .lines()
            .map(|l| {
                let mut f: Vec<&str> = l.split(',').collect();
                f.remove(2); // wall time
                f.join(",")
            })
            .collect()
    };
    assert_eq!(strip(&a), strip(&b));
    assert_eq!(strip(&a).len(), 5, "a header and 4 evaluations");
    // The target moves only at its period (4): at 2 it is still the initial
    // network, at 6 it is the online network of update 4.
    let (c2, c4, c6, c8) = (ckpt(&a, 2), ckpt(&a, 4), ckpt(&a, 6), ckpt(&a, 8));
    let init = QModel::new(&c2.config.net, 11, &Device::Cpu).unwrap();
    let init = DqnLearner::new(init, DqnConfig::default(), &Device::Cpu).unwrap();
    assert!(tensors_equal(&c2.target, &init.online_weights().unwrap()));
    assert!(!tensors_equal(&c2.online, &c2.target));
    assert!(tensors_equal(&c6.target, &c4.online));
    assert!(tensors_equal(&c8.target, &c8.online));
    assert_eq!(
        (c4.state.target_synced_at, c6.state.target_synced_at),
        (4, 4)
    );
    restoring_gives_back_what_was_saved(&c6);
    // --resume continues the counters from the latest checkpoint and keeps the log.
    run(tiny_run(), &a, true, Some(10));
    let c10 = ckpt(&a, 10);
    assert_eq!(c10.state.updates, 10);
    assert!(c10.state.transitions > c8.state.transitions);
    assert!(c10.state.collectors[0].episodes > c8.state.collectors[0].episodes);
    assert_eq!(strip(&a).len(), 6);
    // A fresh run into a folder with checkpoints is refused; so is a corrupt checkpoint.
    let opts = options(&a, false, None);
    let err = train(tiny_run(), &opts, &mut |_| Ok(())).unwrap_err();
    assert!(matches!(err, TrainError::CheckpointsExist(_)), "{err:?}");
    assert!(err.to_string().contains("--resume"), "{err}");
    let bad = a.join("checkpoints").join(checkpoint::file_name(12));
    let good = std::fs::read(a.join("checkpoints").join(checkpoint::file_name(10))).unwrap();
    std::fs::write(&bad, &good[..good.len() / 2]).unwrap();
    let err = Checkpoint::load(&bad, &Device::Cpu).err().unwrap();
    assert!(
        matches!(&err, StoreError::Invalid { path, .. } if *path == bad),
        "{err:?}"
    );
    let opts = TrainOptions {
        resume: true,
        ..opts
    };
    let err = train(tiny_run(), &opts, &mut |_| Ok(())).unwrap_err();
    assert!(
        matches!(&err, TrainError::Store(StoreError::Invalid { path, .. }) if *path == bad),
        "{err:?}"
    );
    assert!(drystack::report(&err).contains("ckpt-00000012"), "{err}");
    // A network file is not a training checkpoint.
    let foreign = a.join("net.safetensors");
    QModel::new(&tiny_net(), 1, &Device::Cpu)
        .unwrap()
        .save(&foreign)
        .unwrap();
    let err = Checkpoint::load(&foreign, &Device::Cpu)
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("net.safetensors") && err.contains("format"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

/// A run with `init`: fresh weights are the file's, online and target;
/// `resume` goes on from the checkpoint; a network of another configuration
/// is refused by name.
#[test]
fn a_fine_tune_starts_from_the_given_network_and_refuses_a_foreign_one() {
    let dir = tempdir("init");
    let start = dir.join("start.safetensors");
    QModel::new(&tiny_run().net, 99, &Device::Cpu)
        .unwrap()
        .save(&start)
        .unwrap();
    let start_weights = DqnLearner::new(
        QModel::load(&start, None, &Device::Cpu).unwrap(),
        DqnConfig::default(),
        &Device::Cpu,
    )
    .unwrap()
    .online_weights()
    .unwrap();
    let opts = |run: &str, resume: bool, init: &Path| TrainOptions {
        init: Some(init.to_path_buf()),
        ..options(&dir.join(run), resume, None)
    };
    train(tiny_run(), &opts("tuned", false, &start), &mut |_| Ok(())).unwrap();
    let plain = dir.join("plain");
    run(tiny_run(), &plain, false, None);
    let (tuned2, plain2) = (ckpt(&dir.join("tuned"), 2), ckpt(&plain, 2));
    // The target network still holds the starting weights at update 2 (its period is 4).
    assert!(tensors_equal(&tuned2.target, &start_weights));
    assert!(!tensors_equal(&plain2.target, &start_weights));
    assert!(!tensors_equal(&tuned2.online, &plain2.online));
    // On resume the checkpoint's weights go on; the file is not read again.
    let mut gone = opts("tuned", true, &dir.join("no-such.safetensors"));
    gone.updates = Some(10);
    train(tiny_run(), &gone, &mut |_| Ok(())).unwrap();
    assert_eq!(ckpt(&dir.join("tuned"), 10).state.updates, 10);
    // A network the settings do not describe is an error naming its file.
    let foreign = dir.join("foreign.safetensors");
    let other = QNetConfig {
        dueling_units: 4,
        ..tiny_run().net
    };
    QModel::new(&other, 1, &Device::Cpu)
        .unwrap()
        .save(&foreign)
        .unwrap();
    let err = train(tiny_run(), &opts("foreign", false, &foreign), &mut |_| {
        Ok(())
    })
    .unwrap_err();
    assert!(matches!(err, TrainError::Network(_)), "{err:?}");
    let text = drystack::report(&err);
    assert!(
        text.contains("foreign.safetensors") && text.contains("differs"),
        "{text}"
    );
    let missing = dir.join("missing.safetensors");
    let err = train(tiny_run(), &opts("missing", false, &missing), &mut |_| {
        Ok(())
    })
    .unwrap_err();
    assert!(
        drystack::report(&err).contains("missing.safetensors"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_saved_replay_memory_reads_back_whole_and_a_cut_one_is_refused() {
    let dev = Device::Cpu;
    let mut mem = ReplayMemory::new(replay(32, 0.6, 2), 16, 4);
    let mut prev = None;
    for k in 0..40usize {
        let id = mem
            .push_state(&state(0..(k % 16), 0.01 * (k % 5) as f32))
            .unwrap();
        if let Some(p) = prev {
            mem.record(p, (k % 7) as u32, k as f32 * 0.1, Some(id))
                .unwrap();
        }
        prev = Some(id);
    }
    mem.update_priorities(&[3, 5, 9], &[2.0, 0.5, 7.0]);
    let dir = tempdir("replay");
    let path = dir.join("replay.bin");
    mem.save(&path, 77).unwrap();
    let (back, tag) = ReplayMemory::load(&path).unwrap();
    assert_eq!(tag, 77);
    assert_eq!(
        (back.len(), back.states_pushed()),
        (mem.len(), mem.states_pushed())
    );
    let mut r1 = ChaCha8Rng::seed_from_u64(4);
    let mut r2 = ChaCha8Rng::seed_from_u64(4);
    let (s1, s2) = (
        mem.sample(16, 0.5, &mut r1).unwrap(),
        back.sample(16, 0.5, &mut r2).unwrap(),
    );
    assert_eq!(s1, s2);
    let (b1, b2) = (
        mem.batch(&s1.slots, false, &dev).unwrap(),
        back.batch(&s2.slots, false, &dev).unwrap(),
    );
    for (x, y) in [
        (&b1.m, &b2.m),
        (&b1.rewards, &b2.rewards),
        (&b1.m_next, &b2.m_next),
    ] {
        let (x, y): (Vec<f32>, Vec<f32>) = (
            x.flatten_all().unwrap().to_vec1().unwrap(),
            y.flatten_all().unwrap().to_vec1().unwrap(),
        );
        assert_eq!(x, y);
    }
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() - 10]).unwrap();
    let err = ReplayMemory::load(&path).err().unwrap().to_string();
    assert!(
        err.contains("replay.bin") && err.contains("truncated"),
        "{err}"
    );
    std::fs::write(&path, b"not a memory at all").unwrap();
    assert!(ReplayMemory::load(&path)
        .err()
        .unwrap()
        .to_string()
        .contains("not a drystack replay memory"));
    assert!(matches!(
        ReplayMemory::load(&dir.join("absent.bin")),
        Err(StoreError::Read { .. })
    ));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn resume_with_save_replay_continues_the_saved_memory() {
    let d = tempdir("keep");
    let opts = |resume: bool, updates: u64| TrainOptions {
        seed: 5,
        save_replay: true,
        ..options(&d, resume, Some(updates))
    };
    train(tiny_run(), &opts(false, 4), &mut |_| Ok(())).unwrap();
    let (m4, t4) = ReplayMemory::load(&d.join("replay.bin")).unwrap();
    assert_eq!(t4, 4);
    train(tiny_run(), &opts(true, 6), &mut |_| Ok(())).unwrap();
    let (m6, t6) = ReplayMemory::load(&d.join("replay.bin")).unwrap();
    let (demos, _) = ReplayMemory::load(&d.join("demos.bin")).unwrap();
    assert_eq!(t6, 6);
    // Read back, not refilled: the ids go on from the saved memory, and no
    // second round of demonstrations was gathered.
    assert!(m6.states_pushed() > m4.states_pushed() && m6.len() > m4.len());
    assert_eq!(demos.states_pushed(), tiny_run().demo_transitions as u64);
    let _ = std::fs::remove_dir_all(&d);
}

/// The lever study's variants: the preset first, each other valid, named
/// once, and different from the preset.
#[test]
fn lever_variants_are_valid_and_each_differs_from_the_preset() {
    let levers = drystack::learn::TrainConfig::cpu_levers();
    let cpu = drystack::learn::TrainConfig::cpu();
    assert_eq!(levers[0].2, cpu);
    let mut names = std::collections::HashSet::new();
    for (name, _, c) in &levers {
        assert!(names.insert(*name), "{name} twice");
        c.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
        if *name != "cpu" {
            let mut same = c.clone();
            same.preset = cpu.preset.clone();
            assert_ne!(same, cpu, "{name} is the preset");
        }
    }
    assert!(levers.len() >= 7);
}

/// The collectors in the fast physics mode: the run trains, its checkpoint
/// records the mode (a resumed run keeps it), and it learned from other
/// transitions than the exact run; a configuration from before the mode
/// existed reads as exact.
#[test]
fn training_collectors_can_run_the_fast_physics_mode() {
    use drystack::bullet::PhysicsMode;
    let exact = tempdir("physics-exact");
    let fast = tempdir("physics-fast");
    run(tiny_run(), &exact, false, Some(4));
    let mut c = tiny_run();
    c.physics = PhysicsMode::Fast;
    run(c, &fast, false, Some(4));
    let (e, f) = (ckpt(&exact, 4), ckpt(&fast, 4));
    assert_eq!(e.config.physics, PhysicsMode::Exact);
    assert_eq!(f.config.physics, PhysicsMode::Fast);
    assert!(!tensors_equal(&e.online, &f.online));
    // Going on with fast collectors: the run's later checkpoints say so.
    let opts = TrainOptions {
        physics: Some(PhysicsMode::Fast),
        ..options(&exact, true, Some(6))
    };
    train(tiny_run(), &opts, &mut |_| Ok(())).unwrap();
    assert_eq!(ckpt(&exact, 6).config.physics, PhysicsMode::Fast);
    let mut json = serde_json::to_value(TrainConfig::cpu()).unwrap();
    json.as_object_mut().unwrap().remove("physics");
    let old: TrainConfig = serde_json::from_value(json).unwrap();
    assert_eq!(old.physics, PhysicsMode::Exact);
    std::fs::remove_dir_all(&exact).ok();
    std::fs::remove_dir_all(&fast).ok();
}
