//! Coarse-resolution policies: block-max maps, the action mapping, the
//! demonstrator on the coarse grid, and the shipped learned policy.

use drystack::env::{Action, EnvConfig, StackEnv};
use drystack::policy::qnet::{q_values_at, q_values_symmetric, yaw_objects, QPolicy, Symmetries};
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

/// `m` turned by π (rows and columns reversed).
fn turned_by_pi(m: &Array2<f32>) -> Array2<f32> {
    let (r, c) = m.dim();
    Array2::from_shape_fn((r, c), |(i, j)| m[(r - 1 - i, c - 1 - j)])
}

#[test]
fn symmetric_q_is_the_mean_over_the_scenes_images() {
    let policy = QPolicy::learned().unwrap();
    let (net, dev) = (policy.net(), candle_core::Device::Cpu);
    let (s, yaws) = (net.config().action_side(), net.config().yaws);
    let mut env = StackEnv::new(EnvConfig {
        episode_length: 2,
        ..EnvConfig::default()
    })
    .unwrap();
    let (obs, _) = env.reset(Some(3)).unwrap();
    let coarse = downsample(&obs, 2);
    let objects = yaw_objects(&obs.object, yaws, 2);
    let (plain, _) = q_values_at(net, &coarse, &objects, &dev).unwrap();
    let none = q_values_symmetric(net, &coarse, &objects, Symmetries::None, &dev).unwrap();
    assert_eq!(none, plain, "no images is the plain network");

    // The scene turned by π, scored alone, read at the turned actions.
    let mut turned = coarse.clone();
    turned.overhead = turned_by_pi(&coarse.overhead);
    turned.goal = turned_by_pi(&coarse.goal);
    turned.object = turned_by_pi(&coarse.object);
    let turned_objects: Vec<Array2<f32>> = objects.iter().map(turned_by_pi).collect();
    let (image, _) = q_values_at(net, &turned, &turned_objects, &dev).unwrap();
    let mean = q_values_symmetric(net, &coarse, &objects, Symmetries::Turn, &dev).unwrap();
    let at = |y: usize, i: usize, j: usize| y * s * s + i * s + j;
    let (mut worst, mut moved) = (0f32, 0f32);
    for y in 0..yaws {
        for i in 0..s {
            for j in 0..s {
                let want = 0.5 * (plain[at(y, i, j)] + image[at(y, s - 1 - i, s - 1 - j)]);
                worst = worst.max((mean[at(y, i, j)] - want).abs());
                moved = moved.max((mean[at(y, i, j)] - plain[at(y, i, j)]).abs());
            }
        }
    }
    assert!(worst < 1e-4, "the mean is off by {worst}");
    // The network alone is not symmetric, so the images change its Q.
    assert!(moved > 1e-3, "the images changed Q by only {moved}");

    // Over all four images, Q is the same for the scene and its turn.
    let all = q_values_symmetric(net, &coarse, &objects, Symmetries::Mirrors, &dev).unwrap();
    let all_turned =
        q_values_symmetric(net, &turned, &turned_objects, Symmetries::Mirrors, &dev).unwrap();
    for y in 0..yaws {
        for i in 0..s {
            for j in 0..s {
                let d = all[at(y, i, j)] - all_turned[at(y, s - 1 - i, s - 1 - j)];
                assert!(d.abs() < 1e-4, "({y}, {i}, {j}) differs by {d}");
            }
        }
    }
    assert_eq!(Symmetries::from_count(4), Some(Symmetries::Mirrors));
    assert_eq!(Symmetries::from_count(3), None);
    assert_eq!(Symmetries::Turn.count(), 2);
}
