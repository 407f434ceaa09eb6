//! Baseline policies: decisions on real observations, the selection rules,
//! and errors on bad maps.

use drystack::env::observe::{ACTION_SIDE, OBJECT_PIXELS, OVERHEAD_PIXELS};
use drystack::env::{Action, EnvConfig, Observation, StackEnv};
use drystack::policy::baselines::goal_mask;
use drystack::policy::{Baseline, BaselineKind, Policy, PolicyError};
use ndarray::Array2;

fn first_observation(seed: u64) -> Observation {
    let mut env = StackEnv::new(EnvConfig::default()).unwrap();
    env.reset(Some(seed)).unwrap().0
}

fn flat(a: Action) -> usize {
    let (i, j) = a.pixel().unwrap();
    i * ACTION_SIDE + j
}

#[test]
fn every_baseline_acts_in_range_and_repeats_itself_with_the_same_seed() {
    let obs = first_observation(3);
    for kind in BaselineKind::ALL {
        let mut a = Baseline::new(kind, 9);
        let mut b = Baseline::new(kind, 9);
        assert_eq!(a.name(), kind.name());
        assert_eq!(BaselineKind::from_name(kind.name()).unwrap(), kind);
        for _ in 0..3 {
            let da = a.decide(&obs).unwrap();
            let db = b.decide(&obs).unwrap();
            assert_eq!(da, db, "{}", kind.name());
            assert!(flat(da.action) < ACTION_SIDE * ACTION_SIDE);
            if kind != BaselineKind::Random {
                let v = da.values.unwrap();
                assert_eq!(v.dim(), (ACTION_SIDE, ACTION_SIDE));
                // Outside the mask the map holds one value, below every value inside.
                let (i, j) = da.action.pixel().unwrap();
                let floor = v.iter().copied().fold(f32::INFINITY, f32::min);
                assert!(
                    v[[i, j]] > floor,
                    "{}: chose a masked-out action",
                    kind.name()
                );
            }
        }
    }
}

#[test]
fn goal_policies_place_inside_the_goal_mask() {
    for seed in 0..5 {
        let obs = first_observation(seed);
        let g_max = obs.goal.iter().copied().fold(0.0f32, f32::max);
        let norm = |a: &Array2<f32>| a.iter().map(|&v| v / g_max).collect::<Vec<f32>>();
        let mask = goal_mask(&norm(&obs.overhead), &norm(&obs.goal), &norm(&obs.object));
        for kind in [BaselineKind::RandomGoal, BaselineKind::CrossCorrelation] {
            let a = Baseline::new(kind, seed).act(&obs).unwrap();
            assert!(mask[flat(a)], "{} seed {seed}", kind.name());
        }
    }
}

#[test]
fn cross_correlation_fills_a_pit_in_the_goal() {
    let mut obs = first_observation(4);
    // A raised floor over the whole goal with one pit the rock fits.
    let goal = obs.goal.clone();
    let (mut u0, mut v0) = (usize::MAX, usize::MAX);
    for ((u, v), &g) in goal.indexed_iter() {
        if g > 0.0 {
            obs.overhead[[u, v]] = 0.05;
            u0 = u0.min(u);
            v0 = v0.min(v);
        }
    }
    let (pi, pj) = (u0 + 6, v0 + 6);
    for a in 0..OBJECT_PIXELS {
        for b in 0..OBJECT_PIXELS {
            obs.overhead[[pi + a, pj + b]] = 0.0;
        }
    }
    let a = Baseline::new(BaselineKind::CrossCorrelation, 0)
        .act(&obs)
        .unwrap();
    let (i, j) = a.pixel().unwrap();
    // The rock's footprint sits in the pit: the placement is within a few
    // pixels of the pit's corner (the footprint is smaller than the window).
    assert!(
        i.abs_diff(pi) <= 8 && j.abs_diff(pj) <= 8,
        "chose ({i}, {j}), pit at ({pi}, {pj})"
    );
}

#[test]
fn bad_maps_are_refused_with_a_clear_error() {
    let obs = first_observation(1);
    let mut p = Baseline::new(BaselineKind::CrossCorrelation, 0);
    let mut nan = obs.clone();
    nan.overhead[[3, 4]] = f32::NAN;
    assert!(matches!(
        p.act(&nan),
        Err(PolicyError::NonFinite {
            map: "overhead",
            row: 3,
            col: 4
        })
    ));
    let mut small = obs.clone();
    small.object = Array2::zeros((16, 16));
    assert!(matches!(
        p.act(&small),
        Err(PolicyError::Shape {
            map: "object",
            got: (16, 16),
            expected: (OBJECT_PIXELS, OBJECT_PIXELS)
        })
    ));
    let mut wide = obs.clone();
    wide.goal = Array2::zeros((OVERHEAD_PIXELS, 64));
    assert!(matches!(
        p.act(&wide),
        Err(PolicyError::Shape { map: "goal", .. })
    ));
    let mut no_goal = obs.clone();
    no_goal.goal.fill(0.0);
    assert!(matches!(p.act(&no_goal), Err(PolicyError::NoGoal)));
    // The random policy needs no goal, but still checks its input.
    let mut r = Baseline::new(BaselineKind::Random, 0);
    assert!(r.act(&no_goal).is_ok());
    assert!(r.act(&nan).is_err());
    assert!(matches!(
        BaselineKind::from_name("greedy"),
        Err(PolicyError::Unknown(_))
    ));
}
