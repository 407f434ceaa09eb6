//! The physics-checked planner: with one proposal and no look-ahead it is
//! the cross-correlation baseline; its plan does not depend on the thread
//! count; planning leaves the environment as it was; bad settings are errors.

use drystack::bullet::PhysicsMode;
use drystack::env::{Action, EnvConfig, EnvError, StackEnv};
use drystack::plan::{Lookahead, LookaheadConfig, Proposer};
use drystack::policy::{Baseline, BaselineKind, Policy};
use drystack::rock::RockSet;

fn env(t: usize, seed: u64) -> StackEnv {
    let mut e = StackEnv::new(EnvConfig {
        episode_length: t,
        rocks: RockSet::standard().test(),
        ..EnvConfig::default()
    })
    .unwrap();
    e.reset(Some(seed)).unwrap();
    e
}

fn pool(n: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
}

#[test]
fn one_proposal_without_look_ahead_is_the_baseline() {
    let la = Lookahead::new(
        LookaheadConfig {
            candidates: 1,
            yaws: 1,
            depth: 0,
            ..LookaheadConfig::default()
        },
        1,
    )
    .unwrap();
    let mut e = env(4, 5);
    let mut cc = Baseline::new(BaselineKind::CrossCorrelation, 5);
    for _ in 0..4 {
        let plan = la.plan(&e).unwrap();
        assert_eq!(plan.proposals, 1);
        assert_eq!(plan.yaw, 0.0);
        let a = cc.act(&e.observation().unwrap()).unwrap();
        assert_eq!(plan.action.pixel(), a.pixel());
        e.step_with_yaw(plan.action, plan.yaw).unwrap();
    }
}

#[test]
fn plans_do_not_depend_on_the_thread_count_and_leave_the_scene_alone() {
    let mut e = env(4, 8);
    e.step(Action::Pixel(40, 40)).unwrap();
    let la = Lookahead::new(
        LookaheadConfig {
            candidates: 3,
            yaws: 2,
            depth: 1,
            ..LookaheadConfig::default()
        },
        3,
    )
    .unwrap();
    let before = e.observation().unwrap();
    let mut plans = Vec::new();
    for n in [1, 2] {
        let la = &la;
        let (plan, back) = pool(n).install(move || (la_plan(la, &e), e));
        e = back;
        plans.push(plan);
    }
    assert_eq!(plans[0], plans[1]);
    assert!(plans[0].proposals >= 2 && plans[0].proposals <= 6);
    assert!(plans[0].score.is_finite());
    assert_eq!(e.observation().unwrap(), before);
    assert_eq!(e.placed(), 1);
}

fn la_plan(la: &Lookahead, e: &StackEnv) -> drystack::plan::Plan {
    la.plan(e).unwrap()
}

#[test]
fn bad_settings_and_finished_episodes_are_errors() {
    for bad in [
        LookaheadConfig {
            candidates: 0,
            ..LookaheadConfig::default()
        },
        LookaheadConfig {
            yaws: 0,
            ..LookaheadConfig::default()
        },
        LookaheadConfig {
            ad_weight: f64::NAN,
            ..LookaheadConfig::default()
        },
    ] {
        assert!(Lookahead::new(bad, 0).is_err());
    }
    let la = Lookahead::new(LookaheadConfig::default(), 0).unwrap();
    let mut e = env(1, 2);
    e.step(Action::Pixel(48, 48)).unwrap();
    assert!(la.plan(&e).is_err());
}

#[test]
fn a_scene_rebuilt_from_resting_poses_is_the_episode_it_came_from() {
    let mut e = env(5, 6);
    for a in [Action::Pixel(40, 44), Action::Pixel(44, 50)] {
        e.step(a).unwrap();
    }
    let poses = e.poses().unwrap();
    let mut rebuilt = StackEnv::new(e.config().clone()).unwrap();
    let (obs, info) = rebuilt
        .reset_with_scene(e.episode_rocks().to_vec(), e.goal(), &poses)
        .unwrap();
    assert_eq!(info.t, 2);
    assert_eq!(rebuilt.placed(), 2);
    assert_eq!(obs, e.observation().unwrap());
    // The rebuilt scene plans the same placement. (Scores differ: the
    // scene counts its rocks as placed where they rest, the episode where
    // its controlled descents ended, so the discounts differ.)
    let la = Lookahead::new(LookaheadConfig::default(), 4).unwrap();
    let (p, q) = (la.plan(&rebuilt).unwrap(), la.plan(&e).unwrap());
    assert_eq!((p.action, p.yaw, p.rock), (q.action, q.yaw, q.rock));
    // Bad scenes are refused and change nothing.
    let mut bad = poses.clone();
    bad[1].orientation_xyzw[3] = 0.5;
    let err = rebuilt.reset_with_scene(e.episode_rocks().to_vec(), e.goal(), &bad);
    assert!(matches!(err, Err(EnvError::Scene(_))), "{err:?}");
    let too_many = vec![poses[0]; 6];
    let err = rebuilt.reset_with_scene(e.episode_rocks().to_vec(), e.goal(), &too_many);
    assert!(matches!(err, Err(EnvError::Scene(_))), "{err:?}");
    assert_eq!(rebuilt.observation().unwrap(), obs);
}

#[test]
fn choosing_the_rock_reorders_the_queue_and_the_planner_may_pick_any_visible_one() {
    let mut e = env(4, 9);
    let queue = e.episode_rocks().to_vec();
    e.choose_next(2).unwrap();
    assert_eq!(e.episode_rocks(), [queue[2], queue[1], queue[0], queue[3]]);
    assert!(matches!(e.choose_next(4), Err(EnvError::Choice { .. })));
    let choose = |choose_rock| {
        Lookahead::new(
            LookaheadConfig {
                candidates: 2,
                depth: 1,
                visible_rocks: 3,
                choose_rock,
                ..LookaheadConfig::default()
            },
            2,
        )
        .unwrap()
    };
    let fixed = choose(false).plan(&e).unwrap();
    let free = choose(true).plan(&e).unwrap();
    assert_eq!(fixed.rock, 0);
    assert!(free.rock < 3);
    assert!(free.proposals > fixed.proposals && free.proposals <= 3 * fixed.proposals);
    // Rock 0's proposals are among the free planner's: it scores no worse.
    assert!(free.score >= fixed.score, "{free:?} vs {fixed:?}");
    // plan_and_step places the chosen rock.
    let chosen = e.episode_rocks()[free.rock];
    let (plan, step) = choose(true).plan_and_step(&mut e).unwrap();
    assert_eq!(plan, free);
    assert_eq!(e.episode_rocks()[0], chosen);
    assert_eq!(step.info.t, 1);
}

#[test]
fn a_plan_predicts_the_step_it_proposes() {
    let la = Lookahead::new(
        LookaheadConfig {
            candidates: 2,
            yaws: 2,
            ..LookaheadConfig::default()
        },
        1,
    )
    .unwrap();
    let mut e = env(4, 12);
    for _ in 0..4 {
        let plan = la.plan(&e).unwrap();
        let p = plan.prediction.expect("the simulation did not blow up");
        // The prediction is the chosen proposal's simulation, bit for bit:
        // a fork that takes the same step ends the same way.
        let mut fork = e.fork().unwrap();
        let tried = fork.step_with_yaw(plan.action, plan.yaw).unwrap();
        assert_eq!(
            (p.iou, p.ad, p.rest.position),
            (
                tried.info.iou,
                tried.info.ad,
                fork.poses().unwrap().last().unwrap().position
            )
        );
        // With no look-ahead the score is the predicted step's.
        let scored = la.config().score(&tried.info);
        assert_eq!(plan.score, scored);
        // The step taken ends near it (the fork's contact caches start afresh).
        let step = e.step_with_yaw(plan.action, plan.yaw).unwrap();
        let rest = e.poses().unwrap().last().unwrap().position;
        let miss = (0..3)
            .map(|k| (p.rest.position[k] - rest[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(miss < 0.01, "the rock rests {miss} m from its prediction");
        assert!((p.iou - step.info.iou).abs() < 0.01);
    }
}

#[test]
fn the_learned_policy_can_propose_and_alone_it_is_that_policy() {
    let one = |yaws| {
        Lookahead::new(
            LookaheadConfig {
                candidates: 1,
                yaws,
                depth: 0,
                proposer: Proposer::Learned,
                ..LookaheadConfig::default()
            },
            1,
        )
        .unwrap()
    };
    let (at_zero, at_every_yaw) = (one(1), one(8));
    let mut e = env(3, 5);
    let q = drystack::policy::qnet::QPolicy::learned().unwrap();
    assert_eq!(q.net().config().yaws, 8);
    for _ in 0..3 {
        let obs = e.observation().unwrap();
        // One yaw, one proposal: the network's best action at yaw 0.
        let plan = at_zero.plan(&e).unwrap();
        assert_eq!(plan.proposals, 1);
        let map0 = &q.value_maps(&obs).unwrap()[0];
        let best = drystack::policy::qnet::argmax(&map0.iter().copied().collect::<Vec<_>>());
        assert_eq!(plan.action.pixel(), Some((best / 97, best % 97)));
        // Its yaws, one proposal each: the network's own decision is one of them.
        let d = q.clone().decide(&obs).unwrap();
        let plan = at_every_yaw.plan(&e).unwrap();
        assert_eq!(plan.proposals, 8);
        assert!(
            plan.candidates
                .iter()
                .any(|c| (c.action.pixel(), c.yaw) == (d.action.pixel(), d.yaw)),
            "{:?} at {} not proposed",
            d.action,
            d.yaw
        );
        e.step_with_yaw(plan.action, plan.yaw).unwrap();
    }
    // More proposals: the network's own choice and other maxima in the goal.
    let wide = Lookahead::new(
        LookaheadConfig {
            candidates: 4,
            yaws: 2,
            proposer: Proposer::Learned,
            ..LookaheadConfig::default()
        },
        1,
    )
    .unwrap();
    let plan = wide.plan(&env(3, 6)).unwrap();
    assert!(plan.proposals >= 2 && plan.proposals <= 8, "{plan:?}");
    assert!(Proposer::from_name("nope").is_err());
}

/// Trial placements in the fast mode: each plan's prediction is a fast-mode
/// fork's simulation of its step, and the exact episode still follows it.
#[test]
fn the_planner_can_simulate_with_the_fast_mode() {
    let la = Lookahead::new(
        LookaheadConfig {
            candidates: 2,
            yaws: 2,
            physics: Some(PhysicsMode::Fast),
            ..LookaheadConfig::default()
        },
        1,
    )
    .unwrap();
    let mut e = env(3, 12);
    for _ in 0..3 {
        let plan = la.plan(&e).unwrap();
        let p = plan.prediction.expect("the simulation did not blow up");
        let mut snapshot = e.snapshot().unwrap();
        snapshot.set_physics(PhysicsMode::Fast.settings());
        let mut fork = snapshot.fork().unwrap();
        assert_eq!(fork.config().physics, PhysicsMode::Fast.settings());
        let tried = fork.step_with_yaw(plan.action, plan.yaw).unwrap();
        assert_eq!((p.iou, p.ad), (tried.info.iou, tried.info.ad));
        let step = e.step_with_yaw(plan.action, plan.yaw).unwrap();
        assert_eq!(e.config().physics, PhysicsMode::Exact.settings());
        assert!(
            (p.iou - step.info.iou).abs() < 0.05,
            "{} vs {}",
            p.iou,
            step.info.iou
        );
    }
}

/// A small network of 8 yaws whose value stream gives `v` for every state
/// (its last layer's weights zeroed, its bias `v`).
fn constant_value_network(v: f32) -> drystack::policy::qnet::QPolicy {
    use candle_core::{Device, Tensor};
    let cfg = drystack::policy::qnet::QNetConfig {
        yaws: 8,
        ..crate::common::small_qnet()
    };
    let model = drystack::policy::qnet::QModel::new(&cfg, 5, &Device::Cpu).unwrap();
    {
        let data = model.varmap.data().lock().unwrap();
        let w = &data["value.fc2.weight"];
        w.set(&w.zeros_like().unwrap()).unwrap();
        data["value.fc2.bias"]
            .set(&Tensor::new(&[v], &Device::Cpu).unwrap())
            .unwrap();
    }
    drystack::policy::qnet::QPolicy::new(model.net, Device::Cpu)
}

#[test]
fn a_network_valued_zero_leaves_the_plan_and_a_network_proposes_at_its_yaws() {
    let base = LookaheadConfig {
        candidates: 2,
        yaws: 4,
        ..LookaheadConfig::default()
    };
    let plain = Lookahead::new(base.clone(), 9).unwrap();
    let valued = LookaheadConfig {
        value_weight: 1.0,
        ..base.clone()
    };
    let zero = Lookahead::with_network(valued.clone(), 9, constant_value_network(0.0)).unwrap();
    let half = Lookahead::with_network(valued.clone(), 9, constant_value_network(0.5)).unwrap();
    // A value network of its own values; the other one is not asked.
    let apart = Lookahead::with_network(valued, 9, constant_value_network(0.5))
        .unwrap()
        .with_value_network(constant_value_network(0.25));
    let mut e = env(3, 12);
    for _ in 0..3 {
        let (a, b, c, d) = (
            plain.plan(&e).unwrap(),
            zero.plan(&e).unwrap(),
            half.plan(&e).unwrap(),
            apart.plan(&e).unwrap(),
        );
        assert_eq!(a, b, "a value of 0 changes nothing");
        // A constant value shifts every score alike: the same choice, 0.5 higher.
        assert_eq!((c.action, c.yaw), (a.action, a.yaw));
        assert!((c.score - a.score - 0.5).abs() < 1e-6);
        assert_eq!((d.action, d.yaw), (a.action, a.yaw));
        assert!((d.score - a.score - 0.25).abs() < 1e-6);
        Lookahead::execute(&a, &mut e).unwrap();
    }
    // The network proposes: k per yaw from one pass over its 8 yaws, at the
    // planner's 4 (each one of the network's), each candidate at its yaw.
    let proposing = Lookahead::with_network(
        LookaheadConfig {
            proposer: Proposer::Learned,
            ..base
        },
        9,
        constant_value_network(0.0),
    )
    .unwrap();
    let e = env(3, 12);
    let plan = proposing.plan(&e).unwrap();
    assert!(
        plan.proposals >= 4 && plan.proposals <= 8,
        "{}",
        plan.proposals
    );
    for (k, yaw) in (0..4).map(|k| (k, std::f64::consts::TAU * k as f64 / 4.0)) {
        assert!(plan
            .candidates
            .iter()
            .any(|c| c.yaw_index == k && c.yaw == yaw));
    }
}

#[test]
fn seeing_the_next_rock_places_it_in_every_simulation() {
    let seeing = |depth| {
        Lookahead::new(
            LookaheadConfig {
                candidates: 2,
                yaws: 2,
                visible_rocks: 2,
                depth,
                ..LookaheadConfig::default()
            },
            4,
        )
        .unwrap()
    };
    let e = env(4, 21);
    // M = 2 alone simulates the visible next rock after each proposal, as
    // depth 1 does; M = 1 simulates the proposal only.
    assert_eq!(seeing(0).plan(&e).unwrap(), seeing(1).plan(&e).unwrap());
    assert_eq!(
        LookaheadConfig {
            visible_rocks: 3,
            ..LookaheadConfig::default()
        }
        .simulated_after(),
        2
    );
    assert_eq!(LookaheadConfig::default().simulated_after(), 0);
}

/// The planners are named like the policies but are not policies over
/// maps; each name has its settings, and `lookahead-learned`'s planner
/// holds a network and plans.
#[test]
fn the_planners_by_name_have_their_presets_and_are_not_map_policies() {
    use drystack::policy::{PolicyError, PolicyName};
    for name in ["lookahead", "lookahead-learned"] {
        let p = PolicyName::parse(name).unwrap();
        assert_eq!(p.name(), name);
        assert!(matches!(
            p.make(0).err(),
            Some(PolicyError::Planner(n)) if n == name
        ));
    }
    assert_eq!(
        LookaheadConfig::preset(PolicyName::Lookahead),
        Some(LookaheadConfig::default())
    );
    let learned = LookaheadConfig::preset(PolicyName::LookaheadLearned).unwrap();
    assert_eq!(learned, LookaheadConfig::learned());
    assert!(learned.proposer == Proposer::Learned || learned.value_weight != 0.0);
    assert_eq!(LookaheadConfig::preset(PolicyName::Learned), None);
    let small = LookaheadConfig {
        candidates: 1,
        yaws: 2,
        ..learned
    };
    // Both proposers: one position each at each of the 2 yaws.
    let plan = Lookahead::new(small, 0).unwrap().plan(&env(2, 4)).unwrap();
    assert!(
        plan.proposals >= 2 && plan.proposals <= 4,
        "{}",
        plan.proposals
    );
}

/// Both proposers: every placement cross-correlation proposes is simulated,
/// then the network's that it did not propose, each once; with no more than
/// k of each per yaw.
#[test]
fn both_proposers_simulate_the_baselines_placements_and_the_networks() {
    let (k, n) = (2, 4);
    let cc = LookaheadConfig {
        candidates: k,
        yaws: n,
        ..LookaheadConfig::default()
    };
    let both = LookaheadConfig {
        proposer: Proposer::Both,
        ..cc.clone()
    };
    assert_eq!(Proposer::from_name("both").unwrap(), Proposer::Both);
    assert_eq!(Proposer::Both.name(), "both");
    let e = env(2, 7);
    let plain = Lookahead::new(cc, 3).unwrap().plan(&e).unwrap();
    let net = constant_value_network(0.0);
    let mixed = Lookahead::with_network(both, 3, net)
        .unwrap()
        .plan(&e)
        .unwrap();
    let key = |c: &drystack::plan::Candidate| (c.yaw_index, c.action.pixel());
    for c in &plain.candidates {
        let m = mixed.candidates.iter().find(|m| key(m) == key(c));
        assert_eq!(m.map(|m| m.score), Some(c.score), "{c:?}");
    }
    for y in 0..n {
        let of_yaw: Vec<_> = mixed
            .candidates
            .iter()
            .filter(|c| c.yaw_index == y)
            .collect();
        assert!(of_yaw.len() <= 2 * k, "yaw {y}: {}", of_yaw.len());
        for (a, c) in of_yaw.iter().enumerate() {
            assert!(
                of_yaw[..a].iter().all(|d| key(d) != key(c)),
                "a placement twice"
            );
        }
    }
    assert!(mixed.proposals >= plain.proposals);
    assert!(mixed.score >= plain.score);
}

/// A jittered planner scores each proposal by the mean of its own outcome
/// and its perturbed copies' (one pixel in +i, then +j), each simulated on
/// its own fork; the prediction stays the proposal's own; more than 6
/// copies are refused.
#[test]
fn a_jittered_proposal_scores_the_mean_of_its_perturbed_copies() {
    let cfg = |jitter| LookaheadConfig {
        candidates: 1,
        yaws: 1,
        jitter,
        ..LookaheadConfig::default()
    };
    let e = env(3, 9);
    let plain = Lookahead::new(cfg(0), 1).unwrap().plan(&e).unwrap();
    let jittered = Lookahead::new(cfg(2), 1).unwrap().plan(&e).unwrap();
    assert_eq!(jittered.action, plain.action);
    assert_eq!(jittered.prediction, plain.prediction);
    let Action::Flat(a) = plain.action else {
        panic!("a flat action expected")
    };
    let (i, j) = (a / 97, a % 97);
    let outcome = |action: usize| {
        let mut fork = e.snapshot().unwrap().fork().unwrap();
        let step = fork.step_with_yaw(Action::Flat(action), 0.0).unwrap();
        cfg(0).score(&step.info)
    };
    let own = outcome(a);
    assert_eq!(own, plain.score);
    let mean = (own + outcome((i + 1) * 97 + j) + outcome(i * 97 + j + 1)) / 3.0;
    assert!(
        (jittered.score - mean).abs() < 1e-12,
        "{} against {mean}",
        jittered.score
    );
    assert!(jittered.score != own, "the copies changed nothing");
    assert!(Lookahead::new(cfg(7), 1).is_err());
}
