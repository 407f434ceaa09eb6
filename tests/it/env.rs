//! `StackEnv`: determinism, errors, and replays of the recorded sequences.

use crate::common::*;
use drystack::bullet::Pose;
use drystack::env::{Action, EnvConfig, EnvError, StackEnv};
use drystack::rock::{Rock, RockSet};
use rand::{Rng, SeedableRng};

fn small_config(rocks: RockSet, t: usize) -> EnvConfig {
    EnvConfig {
        episode_length: t,
        rocks,
        ..EnvConfig::default()
    }
}

fn pose_of(v: &serde_json::Value) -> Pose {
    Pose {
        position: vec3(&v["position"]),
        orientation_xyzw: vec4(&v["orientation_xyzw"]),
    }
}

#[test]
fn the_same_seed_gives_the_same_episode_bit_for_bit() {
    let run = || {
        let mut env = StackEnv::new(small_config(RockSet::standard().test(), 4)).unwrap();
        let (mut obs, _) = env.reset(Some(11)).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut out = vec![(obs.overhead.clone(), 0.0, env.goal())];
        loop {
            let step = env.step(Action::Flat(rng.random_range(0..9409))).unwrap();
            obs = step.observation;
            out.push((obs.overhead.clone(), step.reward, env.goal()));
            if step.terminated || step.truncated {
                assert!(step.terminated, "{:?}", step.info.truncation);
                assert_eq!(step.info.t, 4);
                break;
            }
        }
        out
    };
    let a = run();
    let b = run();
    assert_eq!(a.len(), 5);
    for (x, y) in a.iter().zip(&b) {
        assert!(x
            .0
            .iter()
            .zip(y.0.iter())
            .all(|(p, q)| p.to_bits() == q.to_bits()));
        assert_eq!(x.1.to_bits(), y.1.to_bits());
        assert_eq!(x.2, y.2);
    }
    // Something was stacked and rewarded.
    assert!(a.last().unwrap().0.iter().any(|&h| h > 0.01));
}

#[test]
fn bad_actions_and_steps_after_the_end_are_typed_errors() {
    let mut env = StackEnv::new(small_config(RockSet::standard().test(), 1)).unwrap();
    assert_eq!(
        env.step(Action::Flat(0)).unwrap_err(),
        EnvError::EpisodeOver
    );
    env.reset(Some(1)).unwrap();
    assert_eq!(
        env.step(Action::Flat(9409)).unwrap_err(),
        EnvError::Action(Action::Flat(9409))
    );
    assert_eq!(
        env.step(Action::Pixel(97, 0)).unwrap_err(),
        EnvError::Action(Action::Pixel(97, 0))
    );
    let s = env.step(Action::Pixel(48, 48)).unwrap();
    assert!(s.terminated && !s.truncated);
    assert!(
        s.observation.object.iter().all(|&v| v == 0.0),
        "no rock waits after the last"
    );
    assert_eq!(
        env.step(Action::Flat(0)).unwrap_err(),
        EnvError::EpisodeOver
    );
    // Usable again after reset.
    env.reset(Some(2)).unwrap();
    assert!(env.step(Action::Flat(4704)).is_ok());
    assert!(matches!(
        StackEnv::new(small_config(RockSet::from_rocks(vec![]), 3)),
        Err(EnvError::NoRocks)
    ));
}

#[test]
fn observations_have_the_thesis_shapes_and_a_byte_view() {
    let mut env = StackEnv::new(EnvConfig::default()).unwrap();
    let (obs, info) = env.reset(Some(3)).unwrap();
    assert_eq!(obs.overhead.dim(), (128, 128));
    assert_eq!(obs.goal.dim(), (128, 128));
    assert_eq!(obs.object.dim(), (32, 32));
    assert_eq!(
        obs.goal.iter().filter(|&&g| g > 0.0).count(),
        env.goal().area()
    );
    assert!(obs.object.iter().any(|&n| n > 0.0));
    assert_eq!(info.t, 0);
    let [_, g, _] = obs.to_u8();
    assert_eq!(
        g.iter().copied().max(),
        Some((0.25f32 * 255.0 / 0.375).round() as u8)
    );
}

/// Replays the 5 recorded sequences: forcing the recorded placing poses the
/// environment reproduces every pose and step count and the AD increments;
/// without forcing, it reports how long it stays with the recording.
#[test]
fn recorded_sequences_replay_through_the_environment() {
    let Some(seqs) = load_json("stack_sequence.json") else {
        return;
    };
    let dir = fixtures_dir().unwrap().join("rocks");
    for (si, seq) in seqs["sequences"].as_array().unwrap().iter().enumerate() {
        let rocks: Vec<Rock> = seq["rocks"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| {
                Rock::from_urdf(dir.join(format!("{}.urdf", n.as_str().unwrap())), true).unwrap()
            })
            .collect();
        let goal = goal_of(seq);
        let steps = seq["steps"].as_array().unwrap();
        for forced in [true, false] {
            let mut env =
                StackEnv::new(small_config(RockSet::from_rocks(rocks.clone()), 10)).unwrap();
            env.reset_with((0..10).collect(), goal).unwrap();
            let mut prev_ad = 0.0;
            let mut agree = 0;
            for st in steps {
                let a = f64s(&st["action"]);
                let action = Action::Pixel(a[0] as usize, a[1] as usize);
                let pose = forced.then(|| pose_of(&st["placing_pose"]));
                let s = env.step_with_pose(action, pose).unwrap();
                let same_counts = s.info.steps_controlled
                    == st["steps_controlled"].as_u64().unwrap()
                    && s.info.steps_free == st["steps_free"].as_u64().unwrap();
                let placed_ok = s.info.placed_pose == Some(pose_of(&st["pose_after_controlled"]));
                if forced {
                    assert!(
                        same_counts && placed_ok,
                        "sequence {si} step {}",
                        st["step"]
                    );
                    let dad = s.info.ad - prev_ad;
                    assert!(
                        (dad - st["info"]["AD"].as_f64().unwrap()).abs() <= 1e-9,
                        "AD increment"
                    );
                    assert!(
                        (s.reward - st["info"]["IoU"].as_f64().unwrap()).abs() <= 2e-3,
                        "IoU increment"
                    );
                } else if agree == st["step"].as_u64().unwrap() as usize - 1 {
                    // Unforced, the placing pose comes from the environment's own
                    // maps; with the original's arithmetic it is the recorded one,
                    // and so is everything after it.
                    let finals: Vec<Pose> = st["final_poses"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(pose_of)
                        .collect();
                    let current: Vec<Pose> = env.scene().unwrap().iter().map(|m| m.pose).collect();
                    if s.info.placing_pose == Some(pose_of(&st["placing_pose"]))
                        && placed_ok
                        && same_counts
                        && current == finals
                    {
                        agree += 1;
                    }
                }
                prev_ad = s.info.ad;
            }
            if !forced {
                eprintln!(
                    "sequence {si}: without forcing, every pose and step count is the recorded one \
                     for the first {agree} of 10 steps"
                );
                assert_eq!(agree, 10, "sequence {si} departs after step {agree}");
            }
        }
    }
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

#[test]
fn vectorised_environments_are_deterministic_whatever_the_thread_count() {
    use drystack::env::VecStackEnv;
    let run = |threads: usize| {
        pool(threads).install(|| {
            let mut v = VecStackEnv::new(small_config(RockSet::standard().test(), 3), 3).unwrap();
            v.reset(100).unwrap();
            let mut rewards = Vec::new();
            for t in 0..3 {
                let actions: Vec<Action> = (0..3)
                    .map(|k| Action::Flat((1234 * (k + 1) + 777 * t) % 9409))
                    .collect();
                rewards.extend(
                    v.step(&actions)
                        .unwrap()
                        .into_iter()
                        .map(|s| (s.reward.to_bits(), s.info)),
                );
            }
            rewards
        })
    };
    let lockstep = run(1);
    assert_eq!(lockstep, run(2));
    // Free-running episodes with the same actions give the same rewards, on any thread count.
    let free = |threads: usize| {
        pool(threads).install(|| {
            let mut v = VecStackEnv::new(small_config(RockSet::standard().test(), 3), 3).unwrap();
            let runs = v
                .run_episodes(100, |k, t, _| {
                    Ok::<_, EnvError>(Action::Flat((1234 * (k + 1) + 777 * t) % 9409))
                })
                .unwrap();
            assert!(runs.iter().all(|r| r.len() == 3 && r[2].terminated));
            // Reorder env-major records into the lock-step order (step-major).
            (0..3)
                .flat_map(|t| {
                    runs.iter()
                        .map(move |r| (r[t].reward.to_bits(), r[t].info.clone()))
                })
                .collect::<Vec<_>>()
        })
    };
    assert_eq!(free(1), lockstep);
    assert_eq!(free(2), lockstep);
    // A failing policy ends the run with its own error.
    #[derive(Debug, PartialEq)]
    enum Refusal {
        NoIdea(usize),
        Env,
    }
    impl From<EnvError> for Refusal {
        fn from(_: EnvError) -> Self {
            Refusal::Env
        }
    }
    let mut v = VecStackEnv::new(small_config(RockSet::standard().test(), 3), 2).unwrap();
    let err = v
        .run_episodes(0, |k, t, _| {
            if k == 1 && t == 1 {
                Err(Refusal::NoIdea(k))
            } else {
                Ok(Action::Flat(4800))
            }
        })
        .unwrap_err();
    assert_eq!(err, Refusal::NoIdea(1));
    let mut v = VecStackEnv::new(small_config(RockSet::standard().test(), 3), 2).unwrap();
    v.reset(0).unwrap();
    assert!(matches!(
        v.step(&[Action::Flat(0)]),
        Err(EnvError::ActionCount {
            expected: 2,
            got: 1
        })
    ));
    // A bad action in one environment moves none of them.
    assert_eq!(
        v.step(&[Action::Flat(100), Action::Flat(9409)]),
        Err(EnvError::InEnv(
            1,
            Box::new(EnvError::Action(Action::Flat(9409)))
        ))
    );
    assert!(v.envs().iter().all(|e| e.scene().unwrap().is_empty()));
    let after_refusal = v.step(&[Action::Flat(100), Action::Flat(200)]).unwrap();
    let mut fresh = VecStackEnv::new(small_config(RockSet::standard().test(), 3), 2).unwrap();
    fresh.reset(0).unwrap();
    assert_eq!(
        after_refusal,
        fresh.step(&[Action::Flat(100), Action::Flat(200)]).unwrap()
    );
    // Environment k with seed s + k equals a lone environment with that seed.
    let mut lone = StackEnv::new(small_config(RockSet::standard().test(), 3)).unwrap();
    lone.reset(Some(1)).unwrap();
    assert_eq!(lone.goal(), v.envs()[1].goal());
}

#[test]
fn episodes_draw_rocks_uniformly_without_replacement() {
    let rocks = RockSet::standard().test();
    let n = rocks.len();
    let mut env = StackEnv::new(small_config(rocks, 30)).unwrap();
    let mut seen = vec![0usize; n];
    let mut groups = std::collections::BTreeSet::new();
    for seed in 0..40 {
        env.reset(Some(seed)).unwrap();
        let drawn = env.episode_rocks().to_vec();
        assert_eq!(drawn.len(), 30);
        let mut sorted = drawn.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), 30, "seed {seed}: a rock drawn twice");
        for &k in &drawn {
            seen[k] += 1;
            groups.insert(k / 50);
        }
    }
    // 1200 draws from 550 rocks: every one of the 11 groups of 50, and
    // about 1200/11 ≈ 109 draws per group, not a run of neighbours.
    assert_eq!(groups.len(), 11);
    for g in 0..11 {
        let c: usize = seen[g * 50..(g + 1) * 50].iter().sum();
        assert!((60..170).contains(&c), "group {g}: {c} draws of 1200");
    }
    // With fewer rocks than T, rocks repeat.
    let few = RockSet::from_rocks(
        (0..3)
            .map(|k| {
                Rock::generate(format!("{k}"), &drystack::rock::RockParams::thesis(0.5, k)).unwrap()
            })
            .collect(),
    );
    let mut env = StackEnv::new(small_config(few, 5)).unwrap();
    env.reset(Some(1)).unwrap();
    assert_eq!(env.episode_rocks().len(), 5);
    assert!(env.episode_rocks().iter().all(|&k| k < 3));
}

/// A placing yaw: 0 is the thesis's step bit for bit; a quarter turn puts
/// the rock down turned by a quarter turn where the placing formula says,
/// its object map turned with it; a non-finite yaw is refused with nothing
/// changed.
#[test]
fn a_placing_yaw_turns_the_rock_and_yaw_zero_is_the_thesis_step() {
    let cfg = small_config(RockSet::standard().test(), 2);
    let mut plain = StackEnv::new(cfg.clone()).unwrap();
    let mut zero = StackEnv::new(cfg.clone()).unwrap();
    let mut turned = StackEnv::new(cfg).unwrap();
    for e in [&mut plain, &mut zero, &mut turned] {
        e.reset(Some(21)).unwrap();
    }
    let a = Action::Pixel(48, 48);
    let s0 = plain.step(a).unwrap();
    let s1 = zero.step_with_yaw(a, 0.0).unwrap();
    assert_eq!(s0.info, s1.info);
    assert_eq!(s0.reward.to_bits(), s1.reward.to_bits());
    assert_eq!(s0.observation.overhead, s1.observation.overhead);

    // The object map at a full turn is the map at 0; at a quarter turn it
    // covers about as many pixels, elsewhere.
    let m0 = turned.object_map_at(0.0).unwrap().unwrap();
    assert_eq!(m0, turned.observation().unwrap().object);
    let full = turned
        .object_map_at(2.0 * std::f64::consts::PI)
        .unwrap()
        .unwrap();
    let covered = |m: &ndarray::Array2<f32>| m.iter().filter(|&&v| v > 0.0).count() as f64;
    assert!((covered(&full) - covered(&m0)).abs() <= 0.02 * covered(&m0));
    let quarter = turned
        .object_map_at(std::f64::consts::FRAC_PI_2)
        .unwrap()
        .unwrap();
    assert!((covered(&quarter) - covered(&m0)).abs() <= 0.1 * covered(&m0));
    assert_ne!(quarter, m0);

    assert!(matches!(
        turned.step_with_yaw(a, f64::NAN),
        Err(EnvError::Yaw(_))
    ));
    assert!(matches!(
        turned.object_map_at(f64::INFINITY),
        Err(EnvError::Yaw(_))
    ));
    assert_eq!(turned.episode_rocks().len(), 2);
    let s = turned
        .step_with_yaw(a, std::f64::consts::FRAC_PI_2)
        .unwrap();
    assert_eq!(s.info.t, 1, "the refused steps did not count");
    let placing = s.info.placing_pose.unwrap();
    let q = placing.orientation_xyzw;
    let yaw_of = |q: [f64; 4]| 2.0 * q[2].atan2(q[3]);
    assert!((yaw_of(q) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    let placed = s.info.placed_pose.unwrap();
    let dx = placed.position[0] - placing.position[0];
    let dy = placed.position[1] - placing.position[1];
    assert!(dx.hypot(dy) < 0.02, "the rock slid {} m", dx.hypot(dy));
    assert!(
        (yaw_of(placed.orientation_xyzw) - std::f64::consts::FRAC_PI_2).abs() < 0.3,
        "{:?}",
        placed.orientation_xyzw
    );
}

/// A fork sees the scene as it is, steps without touching the original,
/// places where the original would (the same placing pose), and predicts
/// where the rock comes to rest.
#[test]
fn a_fork_tries_a_placement_without_touching_the_environment() {
    let mut env = StackEnv::new(small_config(RockSet::standard().test(), 4)).unwrap();
    env.reset(Some(3)).unwrap();
    for a in [Action::Pixel(40, 44), Action::Pixel(44, 50)] {
        env.step(a).unwrap();
    }
    let before = env.observation().unwrap();
    let mut fork = env.fork().unwrap();
    assert_eq!(fork.observation().unwrap(), before);
    assert_eq!(fork.goal(), env.goal());
    let a = Action::Pixel(42, 47);
    let tried = fork.step(a).unwrap();
    assert_eq!(tried.info.t, 3);
    // The original has not moved.
    assert_eq!(env.observation().unwrap(), before);
    let done = env.step(a).unwrap();
    assert_eq!(done.info.placing_pose, tried.info.placing_pose);
    let (p, q) = (
        done.info.placed_pose.unwrap().position,
        tried.info.placed_pose.unwrap().position,
    );
    let err = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
    assert!(
        err < 0.01,
        "the fork's rock rests {err} m from the real one"
    );
    assert!((done.info.iou - tried.info.iou).abs() < 0.02);
    // Forking an episode that is over gives an environment that is over too.
    while !env.step(Action::Pixel(48, 48)).unwrap().terminated {}
    assert!(matches!(
        env.fork().unwrap().step(a),
        Err(EnvError::EpisodeOver)
    ));
}

#[test]
fn a_vector_step_that_skips_some_environments_leaves_them_and_steps_the_rest_alike() {
    use drystack::env::VecStackEnv;
    let config = small_config(RockSet::standard().test(), 3);
    let mut v = VecStackEnv::new(config.clone(), 3).unwrap();
    v.reset(40).unwrap();
    let before = v.envs()[1].observation().unwrap();
    let out = v
        .step_some(&[Some(Action::Flat(4800)), None, Some(Action::Flat(3000))])
        .unwrap();
    assert!(out[1].is_none());
    assert_eq!(v.envs()[1].observation().unwrap(), before);
    assert!(v.envs()[1].scene().unwrap().is_empty());
    // The stepped ones are what single environments give.
    for (k, a) in [(0usize, 4800usize), (2, 3000)] {
        let mut single = StackEnv::new(config.clone()).unwrap();
        single.reset(Some(40 + k as u64)).unwrap();
        let step = single.step(Action::Flat(a)).unwrap();
        assert_eq!(out[k].as_ref(), Some(&step));
    }
    // An environment reset alone starts its own episode again.
    let env = v.env_mut(0).unwrap();
    let (obs, info) = env.reset(Some(40)).unwrap();
    assert_eq!(info.t, 0);
    let mut single = StackEnv::new(config).unwrap();
    assert_eq!(obs, single.reset(Some(40)).unwrap().0);
    assert!(v.env_mut(3).is_none());
    // A refused action in one moves none, skipped or not.
    assert!(v
        .step_some(&[None, Some(Action::Flat(9409)), Some(Action::Flat(1))])
        .is_err());
    assert!(v.envs()[0].scene().unwrap().is_empty());
}
