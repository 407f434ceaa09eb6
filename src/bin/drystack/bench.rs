//! `drystack bench ...`: benchmarks that print a table.

use clap::Subcommand;
use drystack::bullet::{HullBody, PhysicsMode, PhysicsSettings, PlaceSettings, Pose, World};
use drystack::env::SPAWN_POSITION;
use drystack::plan::LookaheadConfig;
use drystack::rock::RockSet;
use std::path::Path;
use std::time::Instant;

/// PyBullet 3.2.7's mean `stepSimulation` time on a 2-core machine like this
/// one, inside StackEnv episodes with 1, 10 and 30 rocks in the scene
/// (the project's recorded reference, `fixtures/timing.json`), s.
const PYBULLET_STEP_S: [(usize, f64); 3] = [(1, 19.36e-6), (10, 0.3204e-3), (30, 1.346e-3)];

#[derive(Subcommand)]
pub enum BenchCommand {
    /// The environment: observer, environment step, physics share, VecStackEnv throughput.
    Env {
        /// Physics of the environments. With fast, the table ends with the
        /// environment step of both modes side by side (same episodes, one thread).
        #[arg(long, default_value = "exact")]
        physics: PhysicsMode,
        /// Episodes per mode of the side-by-side timing.
        #[arg(long, default_value_t = 4)]
        side_by_side_episodes: usize,
        /// Print one JSON object on the last line as well.
        #[arg(long)]
        json: bool,
    },
    /// The training loop of the cpu preset under each split of the cores:
    /// 1 or 2 collector threads beside a learner on 1 or 2 threads (each
    /// split a `drystack train` child with RAYON_NUM_THREADS set), timed
    /// over the learning rounds only.
    Train {
        /// Updates per split (after a 200-transition warm-up, no demonstrations).
        #[arg(long, default_value_t = 60)]
        updates: u64,
        /// Physics of the collectors.
        #[arg(long, default_value = "exact")]
        physics: PhysicsMode,
        /// Print one JSON object on the last line as well.
        #[arg(long)]
        json: bool,
    },
    /// The cpu preset's levers: the preset and, one at a time, each lever
    /// undone, trained for the same wall time (child `drystack train` runs
    /// under OUT/NAME) and evaluated on the same held-out episodes. A
    /// variant with a result in OUT is not run again.
    Levers {
        /// Training wall time per variant, min.
        #[arg(long, default_value_t = 10.0)]
        minutes: f64,
        /// Evaluation episodes per variant.
        #[arg(long, default_value_t = 100)]
        episodes: usize,
        /// Seed of the first evaluation episode.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Folder of the runs and the results (levers.md, levers.json).
        #[arg(long, default_value = "runs/levers")]
        out: std::path::PathBuf,
        /// Only these variants, comma-separated (cpu, margin-radius-2, no-demonstrations,
        /// one-step, thesis-filters, full-resolution, unscaled, thesis-epsilon).
        #[arg(long)]
        only: Option<String>,
    },
    /// How well a fork of the environment (StackEnv::fork, a world rebuilt from
    /// the resting rocks) predicts a step: cross-correlation's placements, each
    /// tried on a fork and then taken, the two outcomes compared.
    Fork {
        /// Episodes (in parallel).
        #[arg(long, default_value_t = 10)]
        episodes: usize,
        /// Rocks per episode.
        #[arg(long, default_value_t = 30)]
        rocks: usize,
        /// Seed of the first episode.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// The lookahead planner's quality against its decision time over a grid
    /// of k (proposals per yaw) and n (yaws), on the same held-out episodes,
    /// one episode after another, each decision on all cores. Resumable: a
    /// setting with a result in OUT/planner.json is not run again.
    Planner {
        /// Proposals per yaw, comma-separated.
        #[arg(long, default_value = "1,4,16,64")]
        candidates: String,
        /// Yaws, comma-separated.
        #[arg(long, default_value = "1,4,8")]
        yaws: String,
        /// Rocks placed after each proposal in its simulation.
        #[arg(long, default_value_t = LookaheadConfig::default().depth)]
        depth: usize,
        /// Rocks of the episode the planner sees, M.
        #[arg(long, default_value_t = LookaheadConfig::default().visible_rocks)]
        visible_rocks: usize,
        /// Weight of IoU_t in the score.
        #[arg(long, default_value_t = LookaheadConfig::default().iou_weight)]
        iou_weight: f64,
        /// Weight of DIoU_t in the score.
        #[arg(long, default_value_t = LookaheadConfig::default().diou_weight)]
        diou_weight: f64,
        /// Weight of AD_t in the score.
        #[arg(long, default_value_t = LookaheadConfig::default().ad_weight)]
        ad_weight: f64,
        /// Physics of the planner's trial placements (default: the episodes'
        /// exact physics). Settings measured in either mode are kept apart.
        #[arg(long)]
        planner_physics: Option<PhysicsMode>,
        /// Episodes per setting.
        #[arg(long, default_value_t = 10)]
        episodes: usize,
        /// Seed of the first episode.
        #[arg(long, default_value_t = 1000)]
        seed: u64,
        /// Folder of the results (planner.json, planner.md, planner.png).
        #[arg(long, default_value = "runs/planner")]
        out: std::path::PathBuf,
    },
    /// The C ABI's cost: the same seeded episodes through drystack_env_step and StackEnv::step.
    Capi {
        /// Episodes (each stepped both ways).
        #[arg(long, default_value_t = 20)]
        episodes: usize,
        /// Rocks per episode.
        #[arg(long, default_value_t = 10)]
        rocks: usize,
    },
    /// Decision time of each baseline policy on one core (observations of a 10-rock scene).
    Policy {
        /// Print one JSON object on the last line as well.
        #[arg(long)]
        json: bool,
    },
    /// The Q-network: forward at B = 1 and B = 32 and one double-DQN update at B = 32
    /// (medians after a warm-up), beside the machine's sgemm ceiling.
    Qnet {
        /// Overhead map side, px.
        #[arg(long, default_value_t = 128)]
        hw: usize,
        /// Object map side, px.
        #[arg(long, default_value_t = 32)]
        ow: usize,
        /// Filters of the first U-Net level.
        #[arg(long, default_value_t = 16)]
        f: usize,
        /// Timed repetitions (the forward at B = 1 runs 4× as many).
        #[arg(long, default_value_t = 5)]
        reps: usize,
        /// Device: cpu, or cuda in a build with the `cuda` feature.
        #[arg(long, default_value = "cpu")]
        device: String,
        /// Print one JSON object on the last line as well.
        #[arg(long)]
        json: bool,
    },
    /// Time to generate the standard 5500-rock set, on one thread and on all cores.
    Rocks {
        /// Print one JSON object on the last line as well.
        #[arg(long)]
        json: bool,
    },
    /// The fast physics mode's changes one at a time against the exact mode,
    /// timed in the same run (random-policy episodes, one thread), with the
    /// single drops' distance from the exact mode's rest poses.
    PhysicsModes {
        /// Episodes per variant.
        #[arg(long, default_value_t = 4)]
        episodes: usize,
        /// Rocks per episode.
        #[arg(long, default_value_t = 30)]
        rocks: usize,
        /// Single drops of held-out rocks per variant.
        #[arg(long, default_value_t = 24)]
        drops: usize,
        /// Only these variants (comma-separated) beside the exact mode.
        #[arg(long)]
        only: Option<String>,
    },
    /// Mean time of one physics step with 1, 10 and 30 resting rocks, beside PyBullet's.
    Physics {
        /// Steps timed per scene.
        #[arg(long, default_value_t = 100)]
        steps: usize,
        /// Solver iterations (default: the mode's own, 50 exact, 20 fast).
        #[arg(long)]
        solver_iterations: Option<i32>,
        /// Physics mode.
        #[arg(long, default_value = "exact")]
        physics: PhysicsMode,
        /// Rocks to pile: a folder of URDF + OBJ rocks (e.g. the original's). Default: rock-like shapes made in code.
        #[arg(long)]
        rocks: Option<std::path::PathBuf>,
        /// Print one JSON object on the last line as well.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(cmd: BenchCommand) -> Result<(), String> {
    match cmd {
        BenchCommand::Rocks { json } => rocks(json),
        BenchCommand::Env {
            physics,
            side_by_side_episodes,
            json,
        } => env(physics, side_by_side_episodes, json),
        BenchCommand::Policy { json } => policy(json),
        BenchCommand::Train {
            updates,
            physics,
            json,
        } => train_splits(updates, physics, json),
        BenchCommand::Fork {
            episodes,
            rocks,
            seed,
        } => super::fork::run(episodes, rocks, seed),
        BenchCommand::Levers {
            minutes,
            episodes,
            seed,
            out,
            only,
        } => super::levers::run(&super::levers::LeverOptions {
            minutes,
            episodes,
            seed,
            out,
            only: only.map(|s| s.split(',').map(|x| x.trim().to_string()).collect()),
        }),
        BenchCommand::Planner {
            candidates,
            yaws,
            depth,
            visible_rocks,
            iou_weight,
            diou_weight,
            ad_weight,
            planner_physics,
            episodes,
            seed,
            out,
        } => {
            let list = |s: &str, what: &str| -> Result<Vec<usize>, String> {
                s.split(',')
                    .map(|x| {
                        x.trim()
                            .parse::<usize>()
                            .map_err(|_| format!("--{what}: not a list of counts: {s}"))
                    })
                    .collect()
            };
            super::planner::run(&super::planner::PlannerOptions {
                candidates: list(&candidates, "candidates")?,
                yaws: list(&yaws, "yaws")?,
                base: LookaheadConfig {
                    depth,
                    visible_rocks,
                    iou_weight,
                    diou_weight,
                    ad_weight,
                    physics: planner_physics,
                    ..LookaheadConfig::default()
                },
                episodes,
                seed,
                out,
            })
        }
        BenchCommand::Capi { episodes, rocks } => {
            if episodes == 0 || rocks == 0 {
                return Err("--episodes and --rocks must be at least 1".into());
            }
            let (c, r, same) =
                drystack::capi::bench::step_cost(episodes, rocks).map_err(super::msg)?;
            println!("drystack bench capi: {episodes} episodes of {rocks} rocks, each stepped through both");
            println!("drystack_env_step   {:>8.2} ms per step", c * 1e3);
            println!("StackEnv::step      {:>8.2} ms per step", r * 1e3);
            println!(
                "ratio               {:>8.3}   (results {})",
                c / r,
                if same { "identical" } else { "DIFFER" }
            );
            Ok(())
        }
        BenchCommand::Qnet {
            hw,
            ow,
            f,
            reps,
            device,
            json,
        } => qnet(hw, ow, f, reps, &device, json),
        BenchCommand::PhysicsModes {
            episodes,
            rocks,
            drops,
            only,
        } => crate::modes::run(episodes, rocks, drops, only.as_deref()),
        BenchCommand::Physics {
            steps,
            solver_iterations,
            physics: mode,
            rocks,
            json,
        } => physics(steps, mode, solver_iterations, rocks.as_deref(), json),
    }
}

/// A small deterministic generator for bench shapes (xorshift64*).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A rock-sized convex point cloud: 45 points on a jittered ellipsoid with
/// semi-axes about 6 × 4 × 2.5 cm, rounded to single precision like OBJ input.
fn bench_rock(rng: &mut Rng) -> HullBody {
    let axes = [0.06, 0.04, 0.025].map(|a| a * (0.8 + 0.4 * rng.next()));
    let mut points = Vec::new();
    let mut sum = [0.0; 3];
    for _ in 0..45 {
        let u = 2.0 * rng.next() - 1.0;
        let t = std::f64::consts::TAU * rng.next();
        let r = (1.0 - u * u).sqrt();
        let s = 0.85 + 0.15 * rng.next();
        let p = [r * t.cos(), r * t.sin(), u]
            .iter()
            .zip(axes)
            .map(|(c, a)| f64::from((c * a * s) as f32))
            .collect::<Vec<_>>();
        for k in 0..3 {
            sum[k] += p[k] / 45.0;
        }
        points.push([p[0], p[1], p[2]]);
    }
    let volume = 4.0 / 3.0 * std::f64::consts::PI * axes[0] * axes[1] * axes[2] * 0.8;
    HullBody {
        points,
        mass: 2400.0 * volume,
        com: sum,
        friction: 0.6,
    }
}

/// Every URDF rock of `dir`, sorted by name, as physics bodies.
fn load_rocks(dir: &Path) -> Result<Vec<HullBody>, String> {
    let set = RockSet::from_dir(dir).map_err(|e| e.to_string())?;
    (0..set.len())
        .map(|k| {
            let rock = set.get(k).map_err(|e| e.to_string())?;
            rock.hull_body().map_err(|e| format!("{}: {e}", rock.name))
        })
        .collect()
}

/// Step times of one scene build: `placing[n]` holds the time of every step
/// taken while the n-th rock was placed (n rocks in the scene), `resting[n]`
/// the mean of `resting_steps` steps of the resting n-rock scene, s.
struct SceneTimes {
    placing: Vec<Vec<f64>>,
    resting: Vec<Option<f64>>,
}

/// Builds a scene of up to `n_max` rocks the way a random policy spreads
/// them: each is released above whatever lies within 10 cm of a pseudo-random
/// spot of the 0.375 m square of placements. After the rock counts in
/// `resting_at`, the resting scene is stepped `resting_steps` more times.
fn build_scene(
    seed: u64,
    n_max: usize,
    resting_at: &[usize],
    resting_steps: usize,
    settings: &PhysicsSettings,
    pool: Option<&[HullBody]>,
) -> Result<SceneTimes, String> {
    let err = |e: drystack::bullet::PhysicsError| e.to_string();
    let mut world = World::new(settings.clone()).map_err(err)?;
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ seed.wrapping_mul(0x1000_0000_01B3));
    let place = PlaceSettings::default();
    let mut times = SceneTimes {
        placing: vec![Vec::new(); n_max + 1],
        resting: vec![None; n_max + 1],
    };
    for n in 1..=n_max {
        let rock = match pool {
            Some(p) => p[(rng.next() * p.len() as f64) as usize % p.len()].clone(),
            None => bench_rock(&mut rng),
        };
        let body = world
            .add_hull(&rock, Pose::at(SPAWN_POSITION))
            .map_err(err)?;
        let x = 0.0625 + 0.375 * rng.next();
        let y = 0.0625 + 0.375 * rng.next();
        let mut top: f64 = 0.0;
        for &b in world.bodies() {
            if b == body {
                continue;
            }
            let p = world.pose(b).map_err(err)?.position;
            if (p[0] - x).hypot(p[1] - y) < 0.1 {
                top = top.max(p[2] + 0.03);
            }
        }
        // The observer runs after each step, so consecutive calls bracket one
        // step plus the procedure's own contact and speed checks.
        let mut last = Instant::now();
        let samples = &mut times.placing[n];
        world
            .place_observed(body, Pose::at([x, y, top + 0.05]), &place, |_, _| {
                let now = Instant::now();
                samples.push((now - last).as_secs_f64());
                last = now;
            })
            .map_err(err)?;
        if resting_at.contains(&n) {
            for _ in 0..10 {
                world.step().map_err(err)?;
            }
            let t0 = Instant::now();
            for _ in 0..resting_steps {
                world.step().map_err(err)?;
            }
            times.resting[n] = Some(t0.elapsed().as_secs_f64() / resting_steps as f64);
        }
    }
    Ok(times)
}

fn physics(
    steps: usize,
    mode: PhysicsMode,
    solver_iterations: Option<i32>,
    rocks: Option<&Path>,
    json: bool,
) -> Result<(), String> {
    if steps == 0 {
        return Err("--steps must be at least 1".into());
    }
    let settings = mode.settings_with_iterations(solver_iterations);
    let solver_iterations = settings.num_solver_iterations;
    let pool = rocks.map(load_rocks).transpose()?;
    const SCENES: u64 = 4;
    println!(
        "drystack bench physics: {} scenes of up to 30 rocks ({mode} physics, {} solver iterations; rocks: {})",
        SCENES,
        solver_iterations,
        rocks.map_or("made in code".to_string(), |p| p.display().to_string())
    );
    let counts: Vec<usize> = PYBULLET_STEP_S.iter().map(|(n, _)| *n).collect();
    let mut placing = vec![Vec::new(); 31];
    let mut resting = vec![Vec::new(); 31];
    for seed in 0..SCENES {
        let t = build_scene(seed, 30, &counts, steps, &settings, pool.as_deref())?;
        for n in 1..=30 {
            placing[n].extend_from_slice(&t.placing[n]);
            if let Some(r) = t.resting[n] {
                resting[n].push(r);
            }
        }
    }
    println!(
        "{:>6} {:>16} {:>18} {:>18} {:>8}",
        "rocks", "resting step", "step in placement", "PyBullet in-ep.", "ratio"
    );
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let mut rows = Vec::new();
    for (n, reference) in PYBULLET_STEP_S {
        let rest = mean(&resting[n]);
        let during = mean(&placing[n]);
        let ratio = during / reference;
        println!(
            "{:>6} {:>13.1} µs {:>15.1} µs {:>15.1} µs {:>7.2}×",
            n,
            rest * 1e6,
            during * 1e6,
            reference * 1e6,
            ratio
        );
        rows.push(serde_json::json!({
            "rocks": n,
            "resting_step_s": rest,
            "placing_step_s": during,
            "placing_steps_timed": placing[n].len(),
            "pybullet_step_s": reference,
            "ratio": ratio,
        }));
    }
    println!(
        "resting: mean of {steps} steps of the settled scene, averaged over scenes; in placement: every step while the\n\
         n-th rock is placed. ratio = in placement / PyBullet (below 1 is faster). PyBullet: mean stepSimulation time\n\
         in StackEnv episodes with n rocks in the scene, random policy (fixtures/timing.json). Scenes differ, so\n\
         the ratio is indicative; `--rocks DIR` with the original's rocks brings the shapes closer."
    );
    if json {
        println!(
            "{}",
            serde_json::json!({ "bench": "physics", "physics": mode.name(), "solver_iterations": solver_iterations, "scenes": SCENES, "resting_steps": steps, "rows": rows })
        );
    }
    Ok(())
}

fn rocks(json: bool) -> Result<(), String> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("drystack bench rocks: generating the standard set (5500 rocks, 3 subdivisions)");
    println!("{:>8} {:>10} {:>12}", "threads", "time s", "rocks/s");
    let mut rows = Vec::new();
    for threads in [1, cores] {
        let pool = pool_of(threads)?;
        let set = RockSet::standard();
        let t0 = Instant::now();
        pool.install(|| set.materialize())
            .map_err(|e| e.to_string())?;
        let secs = t0.elapsed().as_secs_f64();
        let rate = set.len() as f64 / secs;
        println!("{threads:>8} {secs:>10.2} {rate:>12.0}");
        rows.push(serde_json::json!({"threads": threads, "seconds": secs, "rocks_per_s": rate}));
        if threads == cores {
            break;
        }
    }
    if json {
        println!(
            "{}",
            serde_json::json!({"bench": "rocks", "rocks": 5500, "rows": rows})
        );
    }
    Ok(())
}

/// PyBullet's recorded figures (fixtures/timing.json): overhead and object
/// depth images, one physics step with 10 rocks, the mean environment step, s.
const PYBULLET_OBSERVER_S: f64 = 4.4e-3 + 0.58e-3;
const PYBULLET_STEP10_S: f64 = 0.3204e-3;
const PYBULLET_ENV_STEP_S: f64 = 47.9e-3;
const PYBULLET_PHYSICS_SHARE: f64 = 0.83;

fn env(mode: PhysicsMode, side_by_side: usize, json: bool) -> Result<(), String> {
    use drystack::env::observe::{object_map, overhead_map};
    use drystack::env::{Action, EnvConfig, StackEnv, VecStackEnv};
    use rand::{Rng, SeedableRng};
    let e = |x: drystack::env::EnvError| x.to_string();
    let cfg = EnvConfig {
        physics: mode.settings(),
        ..EnvConfig::default()
    };
    println!("drystack bench env: thesis evaluation settings (T = 30, held-out standard rocks, {mode} physics)");

    // Observer and one physics step on a 10-rock resting scene.
    let mut env = StackEnv::new(cfg.clone()).map_err(e)?;
    env.reset(Some(7)).map_err(e)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for _ in 0..10 {
        env.step(Action::Flat(rng.random_range(0..9409)))
            .map_err(e)?;
    }
    let reps = 500;
    // Every rock rasterised afresh, as a renderer would: the figure compared
    // with PyBullet's depth rendering.
    let scene = env.scene().map_err(e)?;
    let next = env.next_rock().map_err(e)?.ok_or("episode over")?.clone();
    let t0 = Instant::now();
    for _ in 0..reps {
        std::hint::black_box(overhead_map(std::hint::black_box(&scene)));
        std::hint::black_box(object_map(&next.mesh));
    }
    let observer = t0.elapsed().as_secs_f64() / reps as f64;
    drop(scene);
    // The environment's whole observation (maps, goal map, f32 arrays) with
    // its incremental raster, on a scene that has not moved.
    let t0 = Instant::now();
    for _ in 0..reps {
        std::hint::black_box(env.observation().map_err(e)?);
    }
    let observation = t0.elapsed().as_secs_f64() / reps as f64;
    let t0 = Instant::now();
    for _ in 0..reps {
        env.world_mut().step().map_err(|x| x.to_string())?;
    }
    let step10 = t0.elapsed().as_secs_f64() / reps as f64;

    // Environment steps with random actions: 3 seeded episodes of 30 steps.
    let mut times = Vec::new();
    let (mut wall, mut physics) = (0.0, 0.0);
    for ep in 0..3u64 {
        let mut env = StackEnv::new(cfg.clone()).map_err(e)?;
        env.reset(Some(100 + ep)).map_err(e)?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(100 + ep);
        loop {
            let before = env.world().stepping_time();
            let t0 = Instant::now();
            let s = env
                .step(Action::Flat(rng.random_range(0..9409)))
                .map_err(e)?;
            let dt = t0.elapsed().as_secs_f64();
            times.push(dt);
            wall += dt;
            physics += (env.world().stepping_time() - before).as_secs_f64();
            if s.terminated || s.truncated {
                break;
            }
        }
    }
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let share = physics / wall;

    // VecStackEnv throughput on 1 and 2 threads, 1 and 2 environments per
    // thread, each environment a whole seeded episode (T = 30). Steps differ
    // in cost, and a vectorised step waits for its slowest environment.
    let t_len = cfg.episode_length;
    let table = |n: usize| -> Vec<Vec<Action>> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(500);
        (0..t_len)
            .map(|_| {
                (0..n)
                    .map(|_| Action::Flat(rng.random_range(0..9409)))
                    .collect()
            })
            .collect()
    };
    let throughput = |threads: usize, n: usize| -> Result<f64, String> {
        let pool = pool_of(threads)?;
        let actions = table(n);
        pool.install(|| {
            let mut v = VecStackEnv::new(cfg.clone(), n).map_err(e)?;
            v.reset(500).map_err(e)?;
            let t0 = Instant::now();
            let mut steps = 0;
            for a in &actions {
                let out = v.step(a).map_err(e)?;
                steps += out.len();
                if out.iter().any(|s| s.terminated || s.truncated) {
                    break;
                }
            }
            Ok(steps as f64 / t0.elapsed().as_secs_f64())
        })
    };
    // The same episodes with no step barrier (VecStackEnv::run_episodes).
    let independent = |threads: usize, n: usize| -> Result<f64, String> {
        let pool = pool_of(threads)?;
        let actions = table(n);
        pool.install(|| {
            let mut v = VecStackEnv::new(cfg.clone(), n).map_err(e)?;
            let t0 = Instant::now();
            let runs = v
                .run_episodes(500, |k, t, _| Ok(actions[t][k]))
                .map_err(e)?;
            let steps: usize = runs.iter().map(Vec::len).sum();
            Ok(steps as f64 / t0.elapsed().as_secs_f64())
        })
    };
    let t11 = throughput(1, 1)?;
    let t12 = throughput(1, 2)?;
    let t21 = throughput(2, 2)?;
    let t22 = throughput(2, 4)?;
    // The same four episodes on one thread: the speed-up on identical work.
    let t14 = throughput(1, 4)?;
    // The second core of a shared machine comes and goes: pair each 2-thread
    // run with a 1-thread run of the same work, three times, and take the
    // median ratio.
    let mut ratios = vec![t22 / t14];
    for _ in 0..2 {
        let one = throughput(1, 4)?;
        ratios.push(throughput(2, 4)? / one);
    }
    let mut sorted_ratios = ratios.clone();
    sorted_ratios.sort_by(f64::total_cmp);
    let speedup = sorted_ratios[1];
    let free1 = independent(1, 8)?;
    let free2 = independent(2, 8)?;

    println!(
        "{:<38} {:>12} {:>12} {:>8}",
        "", "drystack", "PyBullet", "ratio"
    );
    println!(
        "{:<38} {:>9.3} ms {:>9.3} ms {:>7.1}×",
        "observer (overhead + object map)",
        observer * 1e3,
        PYBULLET_OBSERVER_S * 1e3,
        PYBULLET_OBSERVER_S / observer
    );
    println!(
        "{:<38} {:>9.3} ms",
        "  StackEnv::observation, incremental",
        observation * 1e3
    );
    println!(
        "{:<38} {:>9.3} ms {:>9.3} ms {:>7.2}",
        "physics step, 10 resting rocks",
        step10 * 1e3,
        PYBULLET_STEP10_S * 1e3,
        step10 / PYBULLET_STEP10_S
    );
    println!(
        "{:<38} {:>9.2} ms {:>9.2} ms {:>7.2}",
        "environment step, mean (90 steps)",
        mean * 1e3,
        PYBULLET_ENV_STEP_S * 1e3,
        mean / PYBULLET_ENV_STEP_S
    );
    println!(
        "{:<38} {:>9.2} ms",
        "environment step, median",
        median * 1e3
    );
    println!(
        "{:<38} {:>11.1}% {:>11.1}%",
        "share of step time in Bullet stepping",
        share * 100.0,
        PYBULLET_PHYSICS_SHARE * 100.0
    );
    println!(
        "{:<38} {:>8.1} /s (1 env), {:.1} /s (2 envs), {:.1} /s (4 envs)",
        "VecStackEnv steps, 1 thread", t11, t12, t14
    );
    println!(
        "{:<38} {:>8.1} /s (2 envs), {:.1} /s (4 envs)",
        "VecStackEnv steps, 2 threads", t21, t22
    );
    println!(
        "{:<38} {:>9.2}×",
        "VecStackEnv speed-up, 2 cores over 1", speedup
    );
    println!(
        "  (the same 4 episodes on 2 threads and on 1, median of 3 pairs: {:.2} / {:.2} / {:.2}; {} cores here)",
        ratios[0],
        ratios[1],
        ratios[2],
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    println!(
        "{:<38} {:>8.1} /s (1 thread), {:.1} /s (2 threads): {:.2}×",
        "VecStackEnv::run_episodes, 8 episodes",
        free1,
        free2,
        free2 / free1
    );
    println!("ratios: observer = PyBullet / drystack (higher is faster); others = drystack / PyBullet. PyBullet: fixtures/timing.json.");
    // The mode against the exact mode: the same seeded random-policy
    // episodes on this one thread, interleaved.
    let versus = if mode != PhysicsMode::Exact && side_by_side > 0 {
        let t = crate::modes::time_episodes(
            &[PhysicsMode::Exact.settings(), mode.settings()],
            side_by_side,
            cfg.episode_length,
        )?;
        let (exact, this) = (t[0].env_step_s(), t[1].env_step_s());
        println!(
            "{:<38} {:>9.2} ms exact, {:.2} ms {mode}: {:.2}× per core ({} episodes each, one thread, interleaved)",
            "environment step, side by side",
            exact * 1e3,
            this * 1e3,
            exact / this,
            side_by_side
        );
        Some(
            serde_json::json!({"exact_env_step_ms": exact * 1e3, "env_step_ms": this * 1e3, "speedup": exact / this, "episodes": side_by_side}),
        )
    } else {
        None
    };
    if json {
        println!(
            "{}",
            serde_json::json!({
                "physics": mode.name(),
                "side_by_side": versus,
                "observer_ms": observer * 1e3,
                "observation_incremental_ms": observation * 1e3,
                "physics_step_ms_10": step10 * 1e3,
                "env_step_ms": mean * 1e3,
                "env_step_median_ms": median * 1e3,
                "physics_share": share,
                "vec_throughput_1core": [t11, t12, t14],
                "vec_throughput_2core": [t21, t22],
                "vec_speedup": speedup,
                "vec_speedup_pairs": ratios,
                "vec_run_episodes_speedup": free2 / free1,
            })
        );
    }
    Ok(())
}

fn policy(json: bool) -> Result<(), String> {
    use drystack::env::{Action, EnvConfig, StackEnv};
    use drystack::policy::{Baseline, BaselineKind, Policy};
    use rand::{Rng, SeedableRng};
    let e = |x: drystack::env::EnvError| x.to_string();
    println!(
        "drystack bench policy: one decision on a 10-rock scene, one thread, median of 5 rounds"
    );
    // Ten observations, each after a further random placement.
    let mut env = StackEnv::new(EnvConfig::default()).map_err(e)?;
    let (mut obs, _) = env.reset(Some(7)).map_err(e)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut observations = vec![obs.clone()];
    for _ in 0..9 {
        obs = env
            .step(Action::Flat(rng.random_range(0..9409)))
            .map_err(e)?
            .observation;
        observations.push(obs.clone());
    }
    println!(
        "{:<20} {:>14} {:>14}",
        "policy", "ms/decision", "decisions/s"
    );
    let mut out = serde_json::Map::new();
    for kind in BaselineKind::ALL {
        let mut p = Baseline::new(kind, 1);
        let reps = if matches!(kind, BaselineKind::Height | BaselineKind::Difference) {
            2
        } else {
            10
        };
        let mut rounds = Vec::new();
        for _ in 0..6 {
            let t0 = Instant::now();
            for _ in 0..reps {
                for o in &observations {
                    std::hint::black_box(p.decide(o).map_err(|x| x.to_string())?);
                }
            }
            rounds.push(t0.elapsed().as_secs_f64() / (reps * observations.len()) as f64);
        }
        // The first round warms caches up.
        let mut timed = rounds[1..].to_vec();
        timed.sort_by(f64::total_cmp);
        let median = timed[timed.len() / 2];
        println!(
            "{:<20} {:>14.3} {:>14.0}",
            kind.name(),
            median * 1e3,
            1.0 / median
        );
        out.insert(
            format!("{}_ms", kind.name()),
            serde_json::json!(median * 1e3),
        );
    }
    if json {
        println!("{}", serde_json::Value::Object(out));
    }
    Ok(())
}

/// Median seconds of `reps` runs of `f` after `warm` untimed ones.
fn median_time(
    warm: usize,
    reps: usize,
    mut f: impl FnMut() -> Result<(), String>,
) -> Result<f64, String> {
    for _ in 0..warm {
        f()?;
    }
    let mut v = Vec::with_capacity(reps);
    for _ in 0..reps.max(1) {
        let t0 = Instant::now();
        f()?;
        v.push(t0.elapsed().as_secs_f64());
    }
    v.sort_by(f64::total_cmp);
    Ok(v[v.len() / 2])
}

fn qnet(
    hw: usize,
    ow: usize,
    f: usize,
    reps: usize,
    device: &str,
    json: bool,
) -> Result<(), String> {
    use candle_core::{DType, Tensor};
    use drystack::learn::dqn::{Batch, DqnConfig, DqnLearner};
    use drystack::policy::qnet::{QModel, QNetConfig};
    let e = |x: candle_core::Error| x.to_string();
    let dev = drystack::policy::qnet::device(device).map_err(|x| x.to_string())?;
    let cfg = QNetConfig {
        overhead: hw,
        object: ow,
        filters: f,
        ..QNetConfig::default()
    };
    cfg.validate().map_err(|x| x.to_string())?;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("drystack bench qnet: hw {hw}, ow {ow}, f {f}, candle 0.11 on {device}, {threads} CPU threads, medians of {reps}");
    let model = QModel::new(&cfg, 0, &dev).map_err(|x| x.to_string())?;
    let inputs = |b: usize| -> Result<(Tensor, Tensor), String> {
        Ok((
            Tensor::rand(0f32, 0.25, (b, 2, hw, hw), &dev).map_err(e)?,
            Tensor::rand(0f32, 0.125, (b, 1, ow, ow), &dev).map_err(e)?,
        ))
    };
    let (m1, n1) = inputs(1)?;
    let fwd1 = median_time(2, reps * 4, || {
        let q = model.net.forward(&m1, &n1).map_err(e)?;
        std::hint::black_box(q.argmax(1).map_err(e)?.to_vec1::<u32>().map_err(e)?);
        Ok(())
    })?;
    let (m32, n32) = inputs(32)?;
    let fwd32 = median_time(1, reps, || {
        std::hint::black_box(
            model
                .net
                .forward(&m32, &n32)
                .map_err(e)?
                .sum_all()
                .map_err(e)?
                .to_scalar::<f32>()
                .map_err(e)?,
        );
        Ok(())
    })?;
    let (m_next, n_next) = inputs(32)?;
    let actions: Vec<u32> = (0..32u32)
        .map(|k| (k * 2654435761u32) % (cfg.action_side() * cfg.action_side()) as u32)
        .collect();
    let batch = Batch {
        m: m32.clone(),
        n: n32.clone(),
        actions: Tensor::from_vec(actions, 32, &dev).map_err(e)?,
        rewards: Tensor::rand(0f32, 0.05, 32, &dev).map_err(e)?,
        dones: Tensor::zeros(32, DType::F32, &dev).map_err(e)?,
        m_next,
        n_next,
        discounts: None,
        demo: None,
    };
    let mut learner =
        DqnLearner::new(model, DqnConfig::default(), &dev).map_err(|x| x.to_string())?;
    let update = median_time(1, reps, || {
        learner.update(&batch, None).map_err(|x| x.to_string())?;
        Ok(())
    })?;
    // A ceiling: a large single-precision matrix product on all cores with the
    // gemm crate candle uses. (BLAS libraries with AVX-512 kernels reach more.)
    let k = 2048;
    let a = Tensor::rand(0f32, 1.0, (k, k), &dev).map_err(e)?;
    let b = Tensor::rand(0f32, 1.0, (k, k), &dev).map_err(e)?;
    let sgemm = median_time(1, 5, || {
        std::hint::black_box(a.matmul(&b).map_err(e)?);
        Ok(())
    })?;
    let ceiling = 2.0 * (k as f64).powi(3) / sgemm / 1e9;
    // Online forward + backward (about 3 forwards) on s, two forwards on s′.
    let update_gflop = 5.0 * cfg.forward_flops(32) / 1e9;
    let rate = |gflop: f64, s: f64| gflop / s;
    println!(
        "{:<26} {:>12} {:>12} {:>14}",
        "", "time", "GFLOP/s", "of ceiling"
    );
    for (label, s, gflop) in [
        ("forward, B = 1", fwd1, cfg.forward_flops(1) / 1e9),
        ("forward, B = 32", fwd32, cfg.forward_flops(32) / 1e9),
        ("double-DQN update, B = 32", update, update_gflop),
    ] {
        println!(
            "{:<26} {:>9.1} ms {:>12.1} {:>13.1}%",
            label,
            s * 1e3,
            rate(gflop, s),
            100.0 * rate(gflop, s) / ceiling
        );
    }
    println!(
        "{:<26} {:>9.1} ms {:>12.1}",
        "sgemm 2048², all cores",
        sgemm * 1e3,
        ceiling
    );
    println!("update ≈ {update_gflop:.0} GFLOP (5 forward passes' worth, from the layer sizes)");
    println!(
        "\"of ceiling\" is against this sgemm (the gemm crate candle uses); BLAS libraries with \
         AVX-512 kernels, e.g. numpy's OpenBLAS, reach more: measure one beside it for the machine's ceiling"
    );
    if json {
        println!(
            "{}",
            serde_json::json!({
                "hw": hw, "ow": ow, "f": f,
                "fwd1_ms": fwd1 * 1e3,
                "fwd32_ms": fwd32 * 1e3,
                "update_ms": update * 1e3,
                "update_gflop": update_gflop,
                "sgemm_gflops": ceiling,
                "threads": threads,
                "device": device,
            })
        );
    }
    Ok(())
}

/// A rayon pool of `threads` threads, for timing at a chosen thread count.
fn pool_of(threads: usize) -> Result<rayon::ThreadPool, String> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|x| x.to_string())
}

/// `bench train`: updates/s and transitions/s of the cpu preset's learning
/// rounds for each split of the cores.
fn train_splits(updates: u64, physics: PhysicsMode, json: bool) -> Result<(), String> {
    if updates == 0 {
        return Err("--updates must be at least 1".into());
    }
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let base = std::env::temp_dir().join(format!("drystack-bench-train-{}", std::process::id()));
    println!(
        "drystack bench train: cpu preset, {updates} updates per split after a 200-transition warm-up, collectors on {physics} physics"
    );
    println!(
        "{:>10} {:>15} {:>10} {:>14} {:>18}",
        "collectors", "learner threads", "updates/s", "transitions/s", "s per 1000 updates"
    );
    let mut rows = Vec::new();
    for (collectors, threads) in [(1usize, 2usize), (2, 2), (1, 1), (2, 1)] {
        let dir = base.join(format!("c{collectors}-t{threads}"));
        let _ = std::fs::remove_dir_all(&dir);
        let out = std::process::Command::new(&exe)
            .env("RAYON_NUM_THREADS", threads.to_string())
            .args(["train", "--preset", "cpu", "--out"])
            .arg(&dir)
            .args([
                "--updates",
                &updates.to_string(),
                "--eval-period",
                &updates.to_string(),
            ])
            .args([
                "--eval-episodes",
                "1",
                "--demo-transitions",
                "0",
                "--warmup",
                "200",
            ])
            .args(["--collectors", &collectors.to_string()])
            .args(["--physics", physics.name()])
            .output()
            .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
        if !out.status.success() {
            return Err(format!(
                "train with {collectors} collectors and {threads} learner threads failed: {}",
                String::from_utf8_lossy(&out.stderr)
            ));
        }
        let timing: serde_json::Value = std::fs::read_to_string(dir.join("timing.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .ok_or("the training run wrote no timing.json")?;
        let u = timing["learning_rounds"]["updates_per_s"]
            .as_f64()
            .unwrap_or(f64::NAN);
        let t = timing["learning_rounds"]["transitions_per_s"]
            .as_f64()
            .unwrap_or(f64::NAN);
        println!(
            "{collectors:>10} {threads:>15} {u:>10.3} {t:>14.2} {:>18.0}",
            1000.0 / u
        );
        rows.push(serde_json::json!({"collectors": collectors, "learner_threads": threads, "updates_per_s": u, "transitions_per_s": t}));
        let _ = std::fs::remove_dir_all(&dir);
    }
    let _ = std::fs::remove_dir_all(&base);
    println!(
        "the cpu preset collects 4 transitions per update, so a faster split also gathers more"
    );
    if json {
        println!(
            "{}",
            serde_json::json!({ "physics": physics.name(), "splits": rows })
        );
    }
    Ok(())
}
