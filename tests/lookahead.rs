//! The physics-checked planner: with one proposal and no look-ahead it is
//! the cross-correlation baseline; its plan does not depend on the thread
//! count; planning leaves the environment as it was; bad settings are errors.

use drystack::env::{Action, EnvConfig, StackEnv};
use drystack::policy::lookahead::{Lookahead, LookaheadConfig};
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

fn la_plan(la: &Lookahead, e: &StackEnv) -> drystack::policy::lookahead::Plan {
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
