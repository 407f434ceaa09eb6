//! A robot's placement error in the environment: exact by default, the
//! executed pose the commanded one moved by the draw, the same seed the same
//! noisy episode, the error's σ as asked, a stream apart from the rocks' and
//! the goal's that no fork sees, and bad models refused by value.

use drystack::bullet::PhysicsMode;
use drystack::env::{
    Action, EnvConfig, EnvError, NoiseError, PlacementError, PlacementNoise, StackEnv,
};
use drystack::rock::RockSet;

fn config(t: usize, noise: PlacementNoise) -> EnvConfig {
    EnvConfig {
        episode_length: t,
        rocks: RockSet::standard().test(),
        placement_noise: noise,
        ..EnvConfig::default()
    }
}

fn noise(text: &str) -> PlacementNoise {
    PlacementNoise::parse(text).unwrap()
}

/// The yaw (rad) of a pose's orientation about z and its tilt (the angle
/// between the body's z axis and the vertical, rad).
fn yaw_and_tilt(q: [f64; 4]) -> (f64, f64) {
    let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        q[3], q[0], q[1], q[2],
    ));
    let z = q * nalgebra::Vector3::z();
    let tilt = z.z.clamp(-1.0, 1.0).acos();
    (q.euler_angles().2, tilt)
}

#[test]
fn placing_is_exact_by_default_and_reports_no_error() {
    let mut env = StackEnv::new(config(2, PlacementNoise::NONE)).unwrap();
    env.reset(Some(3)).unwrap();
    let step = env.step(Action::Pixel(48, 48)).unwrap();
    assert_eq!(step.info.placement_error, None);
    assert_eq!(EnvConfig::default().placement_noise, PlacementNoise::NONE);
}

#[test]
fn the_executed_pose_is_the_commanded_one_moved_by_the_error() {
    let exact = |yaw: f64| {
        let mut env = StackEnv::new(EnvConfig {
            reference_heights: false,
            ..config(1, PlacementNoise::NONE)
        })
        .unwrap();
        env.reset(Some(4)).unwrap();
        env.step_with_yaw(Action::Pixel(40, 50), yaw).unwrap()
    };
    let error = PlacementError {
        dx: 0.0061,
        dy: -0.0023,
        dyaw: 0.05,
        tilt: 0.0,
        tilt_axis: 0.0,
    };
    let mut env = StackEnv::new(config(1, PlacementNoise::NONE)).unwrap();
    env.reset(Some(4)).unwrap();
    let noisy = env
        .step_with_error(Action::Pixel(40, 50), 0.3, error)
        .unwrap();
    assert_eq!(noisy.info.placement_error, Some(error));
    let commanded = exact(0.3).info.placing_pose.unwrap();
    let executed = noisy.info.placing_pose.unwrap();
    assert!((executed.position[0] - commanded.position[0] - error.dx).abs() < 1e-12);
    assert!((executed.position[1] - commanded.position[1] - error.dy).abs() < 1e-12);
    let (yaw, tilt) = yaw_and_tilt(executed.orientation_xyzw);
    assert!((yaw - 0.35).abs() < 1e-9, "{yaw}");
    assert!(tilt < 1e-9);
    // On the empty ground a turned rock's release height is its own: the
    // error's turn gives the same height as a commanded turn by as much.
    let turned = exact(0.35).info.placing_pose.unwrap();
    assert!((executed.position[2] - turned.position[2]).abs() < 1e-9);

    // A zero error is the exact placing on the exact heights.
    let mut env = StackEnv::new(EnvConfig {
        reference_heights: false,
        ..config(1, PlacementNoise::NONE)
    })
    .unwrap();
    env.reset(Some(4)).unwrap();
    let zero = env
        .step_with_error(Action::Pixel(40, 50), 0.3, PlacementError::default())
        .unwrap();
    let a = zero.info.placing_pose.unwrap();
    for k in 0..3 {
        assert!((a.position[k] - commanded.position[k]).abs() < 1e-9);
    }

    // A tilt turns the body's vertical axis by the tilt.
    let mut env = StackEnv::new(config(1, PlacementNoise::NONE)).unwrap();
    env.reset(Some(4)).unwrap();
    let tilted = PlacementError {
        tilt: 0.1,
        tilt_axis: 1.0,
        ..PlacementError::default()
    };
    let step = env
        .step_with_error(Action::Pixel(40, 50), 0.0, tilted)
        .unwrap();
    let (_, tilt) = yaw_and_tilt(step.info.placing_pose.unwrap().orientation_xyzw);
    assert!((tilt - 0.1).abs() < 1e-9, "{tilt}");

    let mut env = StackEnv::new(config(1, PlacementNoise::NONE)).unwrap();
    env.reset(Some(4)).unwrap();
    let nan = PlacementError {
        dx: f64::NAN,
        ..PlacementError::default()
    };
    let e = env
        .step_with_error(Action::Pixel(40, 50), 0.0, nan)
        .unwrap_err();
    assert!(matches!(e, EnvError::PlacementError(_)), "{e}");
    assert_eq!(env.placed(), 0, "a refused step places nothing");
}

#[test]
fn the_same_seed_repeats_the_same_noisy_episode_bit_for_bit() {
    let run = |seed: u64| {
        let mut env = StackEnv::new(config(4, noise("8mm,3deg,1deg"))).unwrap();
        env.reset(Some(seed)).unwrap();
        let mut out = Vec::new();
        for k in 0..4 {
            let step = env
                .step_with_yaw(Action::Pixel(30 + 8 * k, 48), 0.2)
                .unwrap();
            out.push((
                step.info.placement_error.unwrap(),
                step.info.placing_pose,
                env.poses().unwrap(),
                step.info.iou,
                step.info.ad,
            ));
        }
        (out, env.goal(), env.episode_rocks().to_vec())
    };
    let (a, b) = (run(9), run(9));
    assert_eq!(a, b);
    let c = run(10);
    assert_ne!(a.0[0].0, c.0[0].0, "another seed draws another error");

    // The error has its own stream: the rocks and the goal are the exact
    // environment's.
    let mut exact = StackEnv::new(config(4, PlacementNoise::NONE)).unwrap();
    exact.reset(Some(9)).unwrap();
    assert_eq!(exact.goal(), a.1);
    assert_eq!(exact.episode_rocks(), &a.2[..]);
}

#[test]
fn a_refused_step_draws_nothing_and_a_fork_places_exactly() {
    let model = noise("8mm,3deg");
    let first_error = |refuse_first: bool| {
        let mut env = StackEnv::new(config(3, model)).unwrap();
        env.reset(Some(21)).unwrap();
        if refuse_first {
            let e = env.step(Action::Flat(1_000_000)).unwrap_err();
            assert!(matches!(e, EnvError::Action(_)));
        }
        env.step(Action::Pixel(48, 48))
            .unwrap()
            .info
            .placement_error
    };
    assert_eq!(first_error(false), first_error(true));

    let mut env = StackEnv::new(config(3, model)).unwrap();
    env.reset(Some(21)).unwrap();
    let mut fork = env.fork().unwrap();
    assert_eq!(fork.config().placement_noise, PlacementNoise::NONE);
    let on_fork = fork.step(Action::Pixel(48, 48)).unwrap();
    assert_eq!(on_fork.info.placement_error, None);
    let on_env = env.step(Action::Pixel(48, 48)).unwrap();
    assert!(on_env.info.placement_error.is_some());
}

#[test]
fn over_a_thousand_placements_the_error_has_the_sigma_asked() {
    let model = noise("8mm,3deg,2deg");
    let mut env = StackEnv::new(EnvConfig {
        physics: PhysicsMode::Fast.settings(),
        ..config(1, model)
    })
    .unwrap();
    let mut errors = Vec::new();
    for seed in 0..1000 {
        env.reset(Some(seed)).unwrap();
        let step = env.step(Action::Pixel(48, 48)).unwrap();
        errors.push(step.info.placement_error.unwrap());
    }
    let sigma = |f: fn(&PlacementError) -> f64| {
        let v: Vec<f64> = errors.iter().map(f).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    };
    for (what, got, asked) in [
        ("dx", sigma(|e| e.dx), model.position),
        ("dy", sigma(|e| e.dy), model.position),
        ("dyaw", sigma(|e| e.dyaw), model.yaw),
        ("tilt", sigma(|e| e.tilt), model.tilt),
    ] {
        assert!(
            (got / asked - 1.0).abs() < 0.1,
            "{what}: σ {got} against {asked} asked"
        );
    }
}

#[test]
fn bad_models_are_refused_naming_the_value() {
    let cases = [
        (
            PlacementNoise {
                position: f64::NAN,
                yaw: 0.0,
                tilt: 0.0,
            },
            "NaN",
        ),
        (
            PlacementNoise {
                position: 0.0,
                yaw: -0.01,
                tilt: 0.0,
            },
            "-0.01",
        ),
        (
            PlacementNoise {
                position: 0.06,
                yaw: 0.0,
                tilt: 0.0,
            },
            "0.06",
        ),
        (
            PlacementNoise {
                position: 0.0,
                yaw: 0.0,
                tilt: 1.0,
            },
            "tilt",
        ),
    ];
    for (model, named) in cases {
        let e = StackEnv::new(config(2, model)).err().unwrap();
        assert!(matches!(e, EnvError::Noise(_)), "{e}");
        assert!(e.to_string().contains(named), "{e} should name {named}");
    }
    assert!(matches!(
        PlacementNoise::parse("8 furlongs,3deg"),
        Err(NoiseError::Syntax(_))
    ));
}

#[test]
fn an_error_off_the_action_grid_is_clamped_to_it_and_reported_as_executed() {
    let mut env = StackEnv::new(config(1, PlacementNoise::NONE)).unwrap();
    env.reset(Some(2)).unwrap();
    let off = PlacementError {
        dx: -0.02,
        dy: 0.003,
        ..PlacementError::default()
    };
    // Row 0 is the action grid's first: nothing lies below it.
    let step = env.step_with_error(Action::Pixel(0, 48), 0.0, off).unwrap();
    let executed = step.info.placement_error.unwrap();
    assert_eq!(executed.dx, 0.0, "clamped to the grid's edge");
    assert_eq!(executed.dy, 0.003);
    let at = step.info.placing_pose.unwrap().position;
    let half = 32.0 / 256.0 / 2.0;
    assert!((at[0] - half).abs() < 1e-12, "{at:?}");
}
