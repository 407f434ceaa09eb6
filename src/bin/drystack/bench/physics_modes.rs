//! `drystack bench physics-modes`: the fast mode's changes one by one, each
//! timed against the exact mode in the same run, with how far single drops
//! end from where the exact mode puts them.

use super::Table;
use drystack::bullet::{Engine, PhysicsMode, PhysicsSettings, PlaceSettings};
use drystack::env::observe::ACTION_SIDE;
use drystack::env::{Action, EnvConfig, StackEnv};
use drystack::plan::stats::quantile;
use drystack::rock::RockSet;
use drystack::single_drop::drop_on_ground;
use rand::{Rng, SeedableRng};
use std::fmt::Write;
use std::time::Instant;

/// One row of the ladder: a name, what it changes, its settings.
struct Variant {
    name: &'static str,
    change: &'static str,
    settings: PhysicsSettings,
}

/// The ladder: the exact mode, then each change of the fast mode added in
/// turn, then changes tried on top of the fast mode and left out.
fn variants() -> Vec<Variant> {
    let exact = PhysicsSettings::default();
    let fast = PhysicsMode::Fast.settings();
    let rigid = PhysicsSettings {
        engine: Engine::Rigid,
        solver_mode: fast.solver_mode,
        ..exact.clone()
    };
    let bare = PhysicsSettings {
        bare_shapes: true,
        ..rigid.clone()
    };
    let reuse = PhysicsSettings {
        contact_reuse: fast.contact_reuse,
        ..bare.clone()
    };
    vec![
        Variant {
            name: "exact",
            change: "PyBullet's multibody world, 50 iterations",
            settings: exact.clone(),
        },
        Variant {
            name: "multibody-20it",
            change: "exact with 20 solver iterations",
            settings: PhysicsSettings::with_solver_iterations(20),
        },
        Variant {
            name: "rigid",
            change: "rigid bodies, 2 fixed friction directions",
            settings: rigid,
        },
        Variant {
            name: "rigid-velocity-friction",
            change: "rigid bodies, PyBullet's solver flags",
            settings: PhysicsSettings {
                engine: Engine::Rigid,
                ..exact.clone()
            },
        },
        Variant {
            name: "rigid-bare",
            change: "+ hull without compound wrappers",
            settings: bare,
        },
        Variant {
            name: "rigid-bare-reuse",
            change: "+ resting pairs keep their contacts (10 µm)",
            settings: reuse,
        },
        Variant {
            name: "rigid-bare-reuse-friction",
            change: "+ friction x 0.89",
            settings: PhysicsSettings {
                aabb_padding: exact.aabb_padding,
                num_solver_iterations: exact.num_solver_iterations,
                ..fast.clone()
            },
        },
        Variant {
            name: "rigid-bare-reuse-friction-pad5",
            change: "+ 5 mm broadphase padding",
            settings: PhysicsSettings {
                num_solver_iterations: exact.num_solver_iterations,
                ..fast.clone()
            },
        },
        Variant {
            name: "fast",
            change: "+ 20 solver iterations: PhysicsSettings::fast()",
            settings: fast.clone(),
        },
        Variant {
            name: "fast-dt20",
            change: "fast with 0.02 s steps (left out)",
            settings: PhysicsSettings {
                time_step: 0.02,
                ..fast
            },
        },
    ]
}

/// Per-variant accumulators.
#[derive(Default)]
struct Tally {
    time: EpisodeTimes,
    drop_mm: Vec<f64>,
    drop_deg: Vec<f64>,
    failures: usize,
}

/// Where one variant's environment steps spent their time.
#[derive(Clone, Debug, Default)]
pub struct EpisodeTimes {
    /// Wall time inside `StackEnv::step`, s.
    pub wall_s: f64,
    /// Environment steps taken.
    pub env_steps: u64,
    /// Physics steps they took.
    pub physics_steps: u64,
    /// Wall time inside Bullet's stepping, s.
    pub stepping_s: f64,
    /// Episodes cut short by a physics error.
    pub failures: usize,
}

impl EpisodeTimes {
    /// Mean wall time of an environment step, s.
    pub fn env_step_s(&self) -> f64 {
        self.wall_s / self.env_steps.max(1) as f64
    }
}

/// Times `episodes` random-policy episodes of `rocks` held-out rocks under
/// each of `settings` on this thread, the settings interleaved episode by
/// episode (seeds 100, 101, ...) so that a change in the machine's load
/// falls on all of them alike.
pub fn time_episodes(
    settings: &[PhysicsSettings],
    episodes: usize,
    rocks: usize,
) -> Result<Vec<EpisodeTimes>, String> {
    let e = |x: drystack::env::EnvError| x.to_string();
    let mut out = vec![EpisodeTimes::default(); settings.len()];
    for ep in 0..episodes as u64 {
        for (physics, t) in settings.iter().zip(out.iter_mut()) {
            let cfg = EnvConfig {
                episode_length: rocks,
                physics: physics.clone(),
                ..EnvConfig::default()
            };
            let mut env = StackEnv::new(cfg).map_err(e)?;
            env.reset(Some(100 + ep)).map_err(e)?;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(100 + ep);
            loop {
                let before = env.world().stepping_time();
                let count = env.world().step_count();
                let t0 = Instant::now();
                let s = env.step(Action::Flat(rng.random_range(0..ACTION_SIDE * ACTION_SIDE)));
                t.wall_s += t0.elapsed().as_secs_f64();
                let s = match s {
                    Ok(s) => s,
                    Err(err) => {
                        t.failures += 1;
                        eprintln!("episode {ep}: {err}");
                        break;
                    }
                };
                t.env_steps += 1;
                t.physics_steps += env.world().step_count().saturating_sub(count);
                t.stepping_s += (env.world().stepping_time() - before).as_secs_f64();
                if s.terminated || s.truncated {
                    break;
                }
            }
        }
    }
    Ok(out)
}

fn median(v: &[f64]) -> f64 {
    quantile(v, 0.5)
}

fn max(v: &[f64]) -> f64 {
    quantile(v, 1.0)
}

/// Runs the bench: `episodes` random-policy episodes of `rocks` steps per
/// variant (interleaved, one thread), and `drops` single drops of held-out
/// rocks compared with the exact mode's.
pub fn run(episodes: usize, rocks: usize, drops: usize, only: Option<&str>) -> Result<(), String> {
    if episodes == 0 || rocks == 0 {
        return Err("--episodes and --rocks must be at least 1".into());
    }
    let mut list = variants();
    if let Some(only) = only {
        let wanted: Vec<&str> = only.split(',').map(str::trim).collect();
        for w in &wanted {
            if !list.iter().any(|v| v.name == *w) {
                return Err(format!(
                    "unknown variant {w:?}; variants: {}",
                    list.iter().map(|v| v.name).collect::<Vec<_>>().join(", ")
                ));
            }
        }
        list.retain(|v| v.name == "exact" || wanted.contains(&v.name));
    }
    println!(
        "drystack bench physics-modes: {episodes} random-policy episodes of {rocks} rocks per variant \
         (held-out rocks, interleaved, one thread) and {drops} single drops against the exact mode"
    );
    let settings: Vec<PhysicsSettings> = list.iter().map(|v| v.settings.clone()).collect();
    let mut tally: Vec<Tally> = time_episodes(&settings, episodes, rocks)?
        .into_iter()
        .map(|time| Tally {
            failures: time.failures,
            time,
            ..Tally::default()
        })
        .collect();
    // Single drops: each held-out rock released touching the ground.
    let set = RockSet::standard().test();
    let place = PlaceSettings::default();
    for k in 0..drops.min(set.len()) {
        let rock = set
            .get(k * (set.len() / drops.max(1)).max(1))
            .map_err(|x| x.to_string())?;
        let spec = rock;
        let reference = drop_on_ground(spec, 0.25, 0.25, None, &list[0].settings, &place)
            .map_err(|x| x.to_string())?
            .final_pose;
        for (v, t) in list.iter().zip(tally.iter_mut()) {
            match drop_on_ground(spec, 0.25, 0.25, None, &v.settings, &place) {
                Ok(d) => {
                    t.drop_mm.push(d.final_pose.distance_to(&reference) * 1e3);
                    t.drop_deg
                        .push(d.final_pose.angle_to(&reference).to_degrees());
                }
                Err(err) => {
                    t.failures += 1;
                    eprintln!("{} drop of {}: {err}", v.name, rock.name);
                }
            }
        }
    }
    let base = tally[0].time.env_step_s();
    let rows = list
        .iter()
        .zip(&tally)
        .map(|(v, t)| {
            let per_step = t.time.env_step_s();
            Row {
                variant: v.name,
                change: v.change,
                env_step_s: per_step,
                speedup: base / per_step,
                physics_steps_per_env_step: t.time.physics_steps as f64
                    / t.time.env_steps.max(1) as f64,
                physics_step_s: t.time.stepping_s / t.time.physics_steps.max(1) as f64,
                drop_mm_median: median(&t.drop_mm),
                drop_mm_max: max(&t.drop_mm),
                drop_deg_median: median(&t.drop_deg),
                drop_deg_max: max(&t.drop_deg),
                failures: t.failures,
            }
        })
        .collect();
    // Its JSON line is printed whatever the flags: the ladder is always kept.
    ModesBench {
        bench: "physics-modes",
        episodes,
        rocks,
        drops,
        rows,
    }
    .print(true)
}

/// One variant's line of the ladder.
#[derive(serde::Serialize)]
struct Row {
    variant: &'static str,
    change: &'static str,
    env_step_s: f64,
    speedup: f64,
    physics_steps_per_env_step: f64,
    physics_step_s: f64,
    drop_mm_median: f64,
    drop_mm_max: f64,
    drop_deg_median: f64,
    drop_deg_max: f64,
    failures: usize,
}

/// What `bench physics-modes` measures.
#[derive(serde::Serialize)]
struct ModesBench {
    bench: &'static str,
    episodes: usize,
    rocks: usize,
    drops: usize,
    rows: Vec<Row>,
}

impl Table for ModesBench {
    fn table(&self) -> String {
        let mut t = format!(
            "{:<31} {:>10} {:>9} {:>10} {:>11} {:>17} {:>15}  change\n",
            "variant",
            "env step",
            "speed-up",
            "steps/env",
            "µs/physics",
            "drops mm med/max",
            "deg med/max"
        );
        for r in &self.rows {
            let _ = writeln!(
                t,
                "{:<31} {:>7.1} ms {:>8.2}× {:>10.0} {:>11.0} {:>8.3}/{:<8.3} {:>7.2}/{:<7.2}  {}{}",
                r.variant,
                r.env_step_s * 1e3,
                r.speedup,
                r.physics_steps_per_env_step,
                r.physics_step_s * 1e6,
                r.drop_mm_median,
                r.drop_mm_max,
                r.drop_deg_median,
                r.drop_deg_max,
                r.change,
                if r.failures > 0 {
                    format!(" ({} failures)", r.failures)
                } else {
                    String::new()
                }
            );
        }
        t.push_str(
            "speed-up = the exact mode's mean environment step / this variant's (same seeds, same thread);\n\
             drops: final pose of each single drop against the exact mode's (position mm, rotation degrees).\n",
        );
        t
    }
}
