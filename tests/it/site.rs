//! A workspace of any size: the thesis's site bit for bit, a site five times
//! larger with rocks five times larger seeing the same maps and making the
//! same decisions, a rectangular site, and a network refusing a site it was
//! not trained at.

use drystack::bullet::Pose;
use drystack::env::{Action, EnvConfig, EnvError, Observation, Site, StackEnv};
use drystack::policy::{by_name, Baseline, BaselineKind, Policy, PolicyError};
use drystack::rock::RockSet;

const K: f64 = 5.0;

fn scaled_pose(p: &Pose) -> Pose {
    Pose {
        position: p.position.map(|x| x * K),
        ..*p
    }
}

/// Largest |a/K − b| over two maps (m), and how many pixels differ by more than `tol`.
fn compare(big: &ndarray::Array2<f32>, small: &ndarray::Array2<f32>, tol: f32) -> (f32, usize) {
    assert_eq!(big.dim(), small.dim());
    let mut worst = 0.0f32;
    let mut off = 0;
    for (a, b) in big.iter().zip(small) {
        let d = (a / K as f32 - b).abs();
        worst = worst.max(d);
        off += usize::from(d > tol);
    }
    (worst, off)
}

#[test]
fn five_times_the_site_and_the_rocks_see_the_same_maps_and_make_the_same_decisions() {
    let rocks = RockSet::standard().test();
    let big_rocks = RockSet::from_rocks(
        (0..rocks.len())
            .map(|k| rocks.get(k).unwrap().scaled(K))
            .collect(),
    );
    let thesis = EnvConfig {
        episode_length: 6,
        // Exact heights on both sides: the original's renderer exists only at the thesis's scale.
        reference_heights: false,
        ..EnvConfig::default()
    };
    let big = EnvConfig {
        rocks: big_rocks,
        site: Site::scaled(K),
        ..thesis.clone()
    };
    let mut small_env = StackEnv::new(thesis).unwrap();
    let mut big_env = StackEnv::new(big).unwrap();
    let mut policy = Baseline::new(BaselineKind::CrossCorrelation, 0);
    let mut decisions = 0;
    for seed in [2u64, 11] {
        let (mut obs, _) = small_env.reset(Some(seed)).unwrap();
        let episode = small_env.episode_rocks().to_vec();
        let goal = small_env.goal();
        let mut resting: Vec<Pose> = Vec::new();
        for t in 0..episode.len() {
            // The large site rebuilt from the small one's scene, scaled.
            let (big_obs, _) = big_env
                .reset_with_scene(episode.clone(), goal, &resting)
                .unwrap();
            assert_eq!(big_obs.site, Site::scaled(K));
            for (name, b, s) in [
                ("overhead", &big_obs.overhead, &obs.overhead),
                ("goal", &big_obs.goal, &obs.goal),
                ("object", &big_obs.object, &obs.object),
            ] {
                let (worst, off) = compare(b, s, 1e-6);
                // A sample point exactly on a scaled edge may round to the other side.
                assert!(
                    off <= 3 && (off > 0 || worst <= 1e-6),
                    "seed {seed} step {t} {name}: {off} pixels off by more than 1 µm (worst {worst} m)"
                );
            }
            let a = policy.decide(&obs).unwrap();
            let b = policy.decide(&big_obs).unwrap();
            assert_eq!(a.action, b.action, "seed {seed} step {t}");
            decisions += 1;
            // The placing formula gives five times the pose.
            let step = small_env.step(a.action).unwrap();
            let big_step = big_env.step(b.action).unwrap();
            let (p, q) = (
                step.info.placing_pose.unwrap(),
                big_step.info.placing_pose.unwrap(),
            );
            for k in 0..3 {
                assert!(
                    (q.position[k] / K - p.position[k]).abs() < 1e-6,
                    "seed {seed} step {t}: placing pose {:?} against {:?} ×{K}",
                    q.position,
                    p.position
                );
            }
            if step.terminated || step.truncated {
                break;
            }
            resting = small_env.poses().unwrap().iter().map(scaled_pose).collect();
            obs = step.observation;
        }
    }
    assert_eq!(decisions, 12);
}

#[test]
fn a_rectangular_site_steps_and_scores_on_its_own_grid() {
    let site = Site::for_stones(1.0, 0.5, 0.125, 32).unwrap();
    assert_eq!((site.rows, site.cols), (256, 128));
    let config = EnvConfig {
        episode_length: 3,
        site,
        ..EnvConfig::default()
    };
    let mut env = StackEnv::new(config).unwrap();
    let (obs, _) = env.reset(Some(4)).unwrap();
    assert_eq!(obs.overhead.dim(), (256, 128));
    let g = env.goal();
    assert_eq!((g.rows, g.cols), (256, 128));
    assert!(g.u1 <= 256 && g.v1 <= 128 && g.u1 - g.u0 >= 32 && g.v1 - g.v0 >= 32);
    // A quarter of the site's area, as the thesis's goal ratio says.
    let area = (g.u1 - g.u0) * (g.v1 - g.v0);
    assert!((area as f64 - 0.25 * 256.0 * 128.0).abs() <= 256.0, "{g:?}");
    let mut policy = Baseline::new(BaselineKind::CrossCorrelation, 0);
    let d = policy.decide(&obs).unwrap();
    assert_eq!(d.values.as_ref().unwrap().dim(), (225, 97));
    let (i, j) = site.action_pixel(d.action).unwrap();
    let step = env.step(d.action).unwrap();
    let p = step.info.placing_pose.unwrap().position;
    assert_eq!(p[0], i as f64 * site.pixel + 0.0625);
    assert_eq!(p[1], j as f64 * site.pixel + 0.0625);
    assert!(step.info.iou > 0.0, "{:?}", step.info);
    // Off this site's grid: refused, nothing placed.
    assert!(matches!(
        env.step(Action::Pixel(225, 0)),
        Err(EnvError::Action(_))
    ));
    assert_eq!(env.placed(), 1);
}

#[test]
fn a_site_that_cannot_be_observed_is_refused() {
    let config = EnvConfig {
        site: Site {
            object_pixels: 200,
            ..Site::THESIS
        },
        ..EnvConfig::default()
    };
    let e = StackEnv::new(config).err().unwrap();
    assert!(matches!(e, EnvError::Site(_)), "{e}");
    let config = EnvConfig {
        site: Site {
            pixel: f64::NAN,
            ..Site::THESIS
        },
        ..EnvConfig::default()
    };
    assert!(matches!(StackEnv::new(config), Err(EnvError::Site(_))));
}

#[test]
fn a_network_trained_at_the_thesis_site_refuses_another() {
    let mut env = StackEnv::new(EnvConfig {
        site: Site::scaled(K),
        ..EnvConfig::default()
    })
    .unwrap();
    let (obs, _): (Observation, _) = env.reset(Some(1)).unwrap();
    let mut learned = by_name("learned", 0).unwrap();
    let e = learned.decide(&obs).unwrap_err();
    assert!(matches!(e, PolicyError::OtherSite { .. }), "{e}");
    let text = e.to_string();
    assert!(
        text.contains("0.00390625 m pixels") && text.contains("0.01953125 m pixels"),
        "{text}"
    );
    // The same maps, labelled as the thesis's, are accepted.
    let relabelled = Observation {
        site: Site::THESIS,
        ..obs
    };
    learned.decide(&relabelled).unwrap();
}
