//! Coarse-resolution policies: block-max maps, the action mapping, the
//! demonstrator on the coarse grid, and the shipped learned policy.

use drystack::env::{Action, EnvConfig, StackEnv};
use drystack::policy::qnet::{q_values_at, yaw_objects, QPolicy};
use drystack::policy::resolution::{
    action_side, downsample, downsample_max, factor_for, to_env_action,
};
use drystack::policy::{Baseline, BaselineKind, Policy};
use ndarray::Array2;

#[test]
fn factors_follow_the_network_inputs() {
    assert_eq!(factor_for(128, 32).unwrap(), 1);
    assert_eq!(factor_for(64, 16).unwrap(), 2);
    assert_eq!(factor_for(16, 4).unwrap(), 8);
    assert!(factor_for(64, 32).is_err());
    assert!(factor_for(100, 25).is_err());
    assert!(factor_for(0, 0).is_err());
    assert_eq!(
        (action_side(1), action_side(2), action_side(8)),
        (97, 49, 13)
    );
    // The last coarse action is the last fine one.
    assert_eq!(to_env_action(48, 48, 2), Action::Pixel(96, 96));
}

#[test]
fn downsampling_keeps_the_highest_surface_of_each_block() {
    let fine = Array2::from_shape_fn((8, 8), |(i, j)| (i * 8 + j) as f32);
    let coarse = downsample_max(&fine, 2);
    assert_eq!(coarse.dim(), (4, 4));
    for ((a, b), &v) in coarse.indexed_iter() {
        assert_eq!(v, ((2 * a + 1) * 8 + 2 * b + 1) as f32);
    }
    assert_eq!(downsample_max(&fine, 1), fine);
}

#[test]
fn the_demonstrator_on_the_full_grid_is_the_baseline_and_on_a_coarse_grid_stays_on_it() {
    let mut env = StackEnv::new(EnvConfig::default()).unwrap();
    let (obs, _) = env.reset(Some(4)).unwrap();
    let mut full = Baseline::new(BaselineKind::CrossCorrelation, 0);
    let Action::Flat(k) = full.act(&obs).unwrap() else {
        panic!("flat action expected")
    };
    let mut grid = Baseline::new(BaselineKind::CrossCorrelation, 0);
    assert_eq!(grid.decide_on_grid(&obs, 1).unwrap(), (k / 97, k % 97));
    let (i, j) = grid.decide_on_grid(&obs, 2).unwrap();
    assert!(i < 49 && j < 49);
    // The coarse choice is the best coarse local minimum: it is placed in the goal.
    let step = env.step(to_env_action(i, j, 2)).unwrap();
    assert_eq!(
        step.info.rocks_in_goal, 1,
        "coarse cross-correlation placed outside the goal"
    );
}

#[test]
fn the_shipped_learned_policy_acts_on_full_resolution_maps() {
    let mut policy = QPolicy::learned().unwrap();
    assert_eq!(policy.name(), "learned");
    assert_eq!(policy.net().config().overhead, 64);
    let mut env = StackEnv::new(EnvConfig {
        episode_length: 3,
        ..EnvConfig::default()
    })
    .unwrap();
    let yaws = policy.net().config().yaws;
    assert_eq!(yaws, 8, "the shipped network places with yaw");
    let (mut obs, _) = env.reset(Some(2)).unwrap();
    for _ in 0..3 {
        let d = policy.decide(&obs).unwrap();
        let (i, j) = d.action.pixel().unwrap();
        assert!(
            i % 2 == 0 && j % 2 == 0,
            "({i}, {j}) is off the policy's grid"
        );
        // The values are those of the chosen yaw, and the action is their maximum.
        let values = d.values.unwrap();
        assert_eq!(values.dim(), (97, 97));
        assert!(values.iter().all(|&v| v <= values[(i, j)]));
        // The coarse observation decides: the same maps give the same action.
        let again = policy.decide(&obs).unwrap();
        assert_eq!((again.action, again.yaw), (d.action, d.yaw));
        let coarse = downsample(&obs, 2);
        let objects = yaw_objects(&obs.object, yaws, 2);
        let (_, best) =
            q_values_at(policy.net(), &coarse, &objects, &candle_core::Device::Cpu).unwrap();
        let (yaw, cell) = (best / (49 * 49), best % (49 * 49));
        assert_eq!((cell / 49 * 2, cell % 49 * 2), (i, j));
        assert_eq!(policy.net().config().yaw(yaw), d.yaw);
        let step = env.step_with_yaw(d.action, d.yaw).unwrap();
        obs = step.observation;
    }
    // Wrong map sizes are refused, not guessed.
    let mut small = obs.clone();
    small.overhead = Array2::zeros((64, 64));
    assert!(policy.decide(&small).is_err());
    let by_name = drystack::policy::by_name("learned", 0).unwrap();
    assert_eq!(by_name.name(), "learned");
    assert!(drystack::policy::by_name("greedy", 0).is_err());
}
