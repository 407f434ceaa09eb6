//! The robust planner: each proposal over K sampled placement errors on
//! common random numbers, scored mean − λ·std, the weaker dropped after the
//! screening samples; the same plan on any thread count; no sight of the
//! environment's own draws; exact planning where there is no error model.

use drystack::bullet::PhysicsMode;
use drystack::env::{Action, EnvConfig, PlacementNoise, StackEnv};
use drystack::plan::{Lookahead, LookaheadConfig, Spread};
use drystack::policy::PolicyName;
use drystack::rock::RockSet;

fn env(noise: PlacementNoise, seed: u64) -> StackEnv {
    let mut e = StackEnv::new(EnvConfig {
        episode_length: 4,
        rocks: RockSet::standard().test(),
        placement_noise: noise,
        ..EnvConfig::default()
    })
    .unwrap();
    e.reset(Some(seed)).unwrap();
    e.step(Action::Pixel(44, 48)).unwrap();
    e
}

fn noise() -> PlacementNoise {
    PlacementNoise::parse("8mm,3deg,1deg").unwrap()
}

/// A small robust planner: 2 proposals at 2 yaws, K samples in fast physics.
fn small(samples: usize, screen: (usize, usize), risk: f64) -> LookaheadConfig {
    LookaheadConfig {
        candidates: 2,
        yaws: 2,
        physics: Some(PhysicsMode::Fast),
        noise_samples: samples,
        risk,
        screen_samples: screen.0,
        screen_keep: screen.1,
        ..LookaheadConfig::default()
    }
}

fn pool(n: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
}

#[test]
fn each_proposal_is_scored_by_mean_less_risk_times_spread_over_its_samples() {
    let e = env(noise(), 12);
    let plan = Lookahead::new(small(4, (0, 0), 0.5), 3)
        .unwrap()
        .plan(&e)
        .unwrap();
    let spread = plan.spread.expect("a robust plan carries its spread");
    assert_eq!(spread.samples, 4);
    assert!(spread.std > 0.0, "the errors changed nothing: {spread:?}");
    assert!((plan.score - (spread.mean - 0.5 * spread.std)).abs() < 1e-12);
    for c in &plan.candidates {
        let s = c.spread.unwrap();
        assert_eq!(s.samples, 4);
        assert!(c.score == s.score(0.5) && plan.score >= c.score);
    }
    // λ 0 ranks by the mean alone; the same samples (common random
    // numbers), so each candidate's mean is the same whatever λ.
    let neutral = Lookahead::new(small(4, (0, 0), 0.0), 3)
        .unwrap()
        .plan(&e)
        .unwrap();
    for (a, b) in plan.candidates.iter().zip(&neutral.candidates) {
        assert_eq!(a.spread.unwrap().mean, b.spread.unwrap().mean);
        assert_eq!(b.score, b.spread.unwrap().mean);
    }
    let best_mean = neutral
        .candidates
        .iter()
        .map(|c| c.score)
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(neutral.score, best_mean);
    assert_eq!(
        Spread::of(&[1.0, 3.0]),
        Spread {
            mean: 2.0,
            std: std::f64::consts::SQRT_2,
            samples: 2
        }
    );
    assert_eq!(
        Spread::of(&[1.0, f64::NEG_INFINITY]).score(1.0),
        f64::NEG_INFINITY
    );
}

#[test]
fn screening_drops_all_but_the_best_after_the_first_samples() {
    let e = env(noise(), 12);
    let plan = Lookahead::new(small(4, (1, 1), 0.0), 3)
        .unwrap()
        .plan(&e)
        .unwrap();
    assert!(plan.proposals >= 2, "{}", plan.proposals);
    let samples: Vec<usize> = plan
        .candidates
        .iter()
        .map(|c| c.spread.unwrap().samples)
        .collect();
    assert_eq!(
        samples.iter().filter(|&&s| s == 4).count(),
        1,
        "{samples:?}"
    );
    assert!(samples.iter().all(|&s| s == 1 || s == 4), "{samples:?}");
    // The kept one had the best first sample, and it is the plan.
    let full = Lookahead::new(small(4, (0, 0), 0.0), 3)
        .unwrap()
        .plan(&e)
        .unwrap();
    let kept = plan
        .candidates
        .iter()
        .position(|c| c.spread.unwrap().samples == 4)
        .unwrap();
    assert_eq!(plan.action, plan.candidates[kept].action);
    assert_eq!(plan.score, full.candidates[kept].score);
}

#[test]
fn robust_plans_do_not_depend_on_threads_nor_see_the_environments_draws() {
    let la = Lookahead::new(small(3, (2, 2), 0.5), 5).unwrap();
    let mut e = env(noise(), 21);
    let mut plans = Vec::new();
    for n in [1, 2] {
        let la = &la;
        let (plan, back) = pool(n).install(move || (la.plan(&e).unwrap(), e));
        e = back;
        plans.push(plan);
    }
    assert_eq!(plans[0], plans[1]);
    // The same scene on two error streams: the same plan, bit for bit.
    let scene = |stream: u64| {
        let mut s = StackEnv::new(e.config().clone()).unwrap();
        s.reset(Some(stream)).unwrap();
        s.reset_with_scene(e.episode_rocks().to_vec(), e.goal(), &e.poses().unwrap())
            .unwrap();
        s
    };
    let (a, b) = (scene(5), scene(99));
    let mut probe = (scene(5), scene(99));
    let draws = (
        probe
            .0
            .step(Action::Pixel(48, 48))
            .unwrap()
            .info
            .placement_error,
        probe
            .1
            .step(Action::Pixel(48, 48))
            .unwrap()
            .info
            .placement_error,
    );
    assert_ne!(draws.0, draws.1, "the two streams draw different errors");
    assert_eq!(la.plan(&a).unwrap(), la.plan(&b).unwrap());
}

#[test]
fn without_an_error_model_the_robust_planner_simulates_each_proposal_once() {
    let exact = env(PlacementNoise::NONE, 12);
    let robust = Lookahead::new(small(4, (1, 1), 0.5), 3)
        .unwrap()
        .plan(&exact)
        .unwrap();
    let plain = Lookahead::new(small(0, (0, 0), 0.0), 3)
        .unwrap()
        .plan(&exact)
        .unwrap();
    assert_eq!(robust, plain);
    assert_eq!(robust.spread, None);
    // Its own model makes it sample where the environment places exactly.
    let own = LookaheadConfig {
        noise: Some(noise()),
        ..small(4, (0, 0), 0.5)
    };
    let planned = Lookahead::new(own, 3).unwrap().plan(&exact).unwrap();
    assert_eq!(planned.spread.map(|s| s.samples), Some(4));
}

#[test]
fn the_robust_preset_and_bad_robust_settings() {
    let preset = LookaheadConfig::preset(PolicyName::LookaheadRobust).unwrap();
    assert_eq!(preset, LookaheadConfig::robust());
    assert!(preset.noise_samples > 1 && preset.noise.is_none());
    assert!(matches!(
        PolicyName::LookaheadRobust.make(0),
        Err(drystack::policy::PolicyError::Planner("lookahead-robust"))
    ));
    let bad = [
        small(65, (0, 0), 0.0),
        small(4, (2, 0), 0.0),
        small(4, (0, 0), f64::NAN),
        LookaheadConfig {
            jitter: 2,
            ..small(4, (0, 0), 0.0)
        },
        LookaheadConfig {
            noise: Some(noise()),
            ..small(0, (0, 0), 0.0)
        },
        LookaheadConfig {
            noise: Some(PlacementNoise {
                position: -1.0,
                yaw: 0.0,
                tilt: 0.0,
            }),
            ..small(4, (0, 0), 0.0)
        },
    ];
    for cfg in bad {
        assert!(Lookahead::new(cfg.clone(), 0).is_err(), "{cfg:?}");
    }
    // A model too large for the site is refused where it meets the site.
    let huge = LookaheadConfig {
        noise: Some(PlacementNoise {
            position: 0.2,
            yaw: 0.0,
            tilt: 0.0,
        }),
        ..small(2, (0, 0), 0.0)
    };
    let e = env(PlacementNoise::NONE, 3);
    let err = Lookahead::new(huge, 0).unwrap().plan(&e).unwrap_err();
    assert!(err.to_string().contains("0.2"), "{err}");
}
