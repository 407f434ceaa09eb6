//! `drystack bench env`: the observer, the environment step, the physics
//! share and VecStackEnv's throughput, beside PyBullet's recorded figures.

use super::{pool_of, Table};
use drystack::bullet::PhysicsMode;
use drystack::env::observe::{object_map, overhead_map};
use drystack::env::{Action, EnvConfig, EnvError, StackEnv, VecStackEnv};
use rand::{Rng, SeedableRng};
use std::fmt::Write;
use std::time::Instant;

/// PyBullet's recorded figures (fixtures/timing.json): overhead and object
/// depth images, one physics step with 10 rocks, the mean environment step, s.
const PYBULLET_OBSERVER_S: f64 = 4.4e-3 + 0.58e-3;
const PYBULLET_STEP10_S: f64 = 0.3204e-3;
const PYBULLET_ENV_STEP_S: f64 = 47.9e-3;
const PYBULLET_PHYSICS_SHARE: f64 = 0.83;

/// A flat action drawn uniformly from the 97 × 97 grid.
fn random_action(rng: &mut impl Rng) -> Action {
    use drystack::env::observe::ACTION_SIDE;
    Action::Flat(rng.random_range(0..ACTION_SIDE * ACTION_SIDE))
}

fn e(x: EnvError) -> String {
    drystack::report(&x)
}

/// The mode against the exact mode, side by side.
#[derive(serde::Serialize)]
struct SideBySide {
    exact_env_step_ms: f64,
    env_step_ms: f64,
    speedup: f64,
    episodes: usize,
}

/// What `bench env` measures (its JSON line has these fields).
#[derive(serde::Serialize)]
struct EnvBench {
    physics: &'static str,
    side_by_side: Option<SideBySide>,
    observer_ms: f64,
    observation_incremental_ms: f64,
    physics_step_ms_10: f64,
    env_step_ms: f64,
    env_step_median_ms: f64,
    physics_share: f64,
    /// Steps/s on 1 thread with 1, 2 and 4 environments.
    vec_throughput_1core: [f64; 3],
    /// Steps/s on 2 threads with 2 and 4 environments.
    vec_throughput_2core: [f64; 2],
    vec_speedup: f64,
    vec_speedup_pairs: Vec<f64>,
    /// run_episodes on 1 and 2 threads, 8 episodes: steps/s.
    #[serde(skip)]
    free: (f64, f64),
    vec_run_episodes_speedup: f64,
}

/// The observer (every rock rasterised afresh, as a renderer would), the
/// incremental observation and one physics step, on a 10-rock resting scene, s.
fn observer_times(cfg: &EnvConfig) -> Result<(f64, f64, f64), String> {
    let mut env = StackEnv::new(cfg.clone()).map_err(e)?;
    env.reset(Some(7)).map_err(e)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for _ in 0..10 {
        env.step(random_action(&mut rng)).map_err(e)?;
    }
    let reps = 500;
    let scene = env.scene().map_err(e)?;
    let next = env.next_rock().map_err(e)?.ok_or("episode over")?.clone();
    let t0 = Instant::now();
    for _ in 0..reps {
        std::hint::black_box(overhead_map(std::hint::black_box(&scene)));
        std::hint::black_box(object_map(next.shape()));
    }
    let observer = t0.elapsed().as_secs_f64() / reps as f64;
    drop(scene);
    let t0 = Instant::now();
    for _ in 0..reps {
        std::hint::black_box(env.observation().map_err(e)?);
    }
    let observation = t0.elapsed().as_secs_f64() / reps as f64;
    let t0 = Instant::now();
    for _ in 0..reps {
        env.world_mut().step().map_err(crate::msg)?;
    }
    let step10 = t0.elapsed().as_secs_f64() / reps as f64;
    Ok((observer, observation, step10))
}

/// Environment steps with random actions, 3 seeded episodes: mean and
/// median step (s) and the share of it in Bullet's stepping.
fn step_times(cfg: &EnvConfig) -> Result<(f64, f64, f64), String> {
    let mut times = Vec::new();
    let (mut wall, mut physics) = (0.0, 0.0);
    for ep in 0..3u64 {
        let mut env = StackEnv::new(cfg.clone()).map_err(e)?;
        env.reset(Some(100 + ep)).map_err(e)?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(100 + ep);
        loop {
            let before = env.world().stepping_time();
            let t0 = Instant::now();
            let s = env.step(random_action(&mut rng)).map_err(e)?;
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
    let median = drystack::plan::stats::quantile(&times, 0.5);
    Ok((mean, median, physics / wall))
}

/// VecStackEnv's steps/s on `threads` threads over `n` seeded episodes,
/// lock-step (`free` false) or free-running (`run_episodes`).
fn throughput(cfg: &EnvConfig, threads: usize, n: usize, free: bool) -> Result<f64, String> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(500);
    let actions: Vec<Vec<Action>> = (0..cfg.episode_length)
        .map(|_| (0..n).map(|_| random_action(&mut rng)).collect())
        .collect();
    let pool = pool_of(threads)?;
    pool.install(|| {
        let mut v = VecStackEnv::new(cfg.clone(), n).map_err(e)?;
        if free {
            let t0 = Instant::now();
            let runs = v
                .run_episodes(500, |k, t, _| Ok::<_, EnvError>(actions[t][k]))
                .map_err(e)?;
            let steps: usize = runs.iter().map(Vec::len).sum();
            return Ok(steps as f64 / t0.elapsed().as_secs_f64());
        }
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
}

/// Runs `bench env` and prints its table (and JSON line).
pub fn run(mode: PhysicsMode, side_by_side: usize, json: bool) -> Result<(), String> {
    let cfg = EnvConfig {
        physics: mode.settings(),
        ..EnvConfig::default()
    };
    println!("drystack bench env: thesis evaluation settings (T = 30, held-out standard rocks, {mode} physics)");
    let (observer, observation, step10) = observer_times(&cfg)?;
    let (mean, median, share) = step_times(&cfg)?;
    let (t11, t12, t14) = (
        throughput(&cfg, 1, 1, false)?,
        throughput(&cfg, 1, 2, false)?,
        throughput(&cfg, 1, 4, false)?,
    );
    let (t21, t22) = (
        throughput(&cfg, 2, 2, false)?,
        throughput(&cfg, 2, 4, false)?,
    );
    // The second core of a shared machine comes and goes: pair each 2-thread
    // run with a 1-thread run of the same work, three times, and take the
    // median ratio.
    let mut ratios = vec![t22 / t14];
    for _ in 0..2 {
        let one = throughput(&cfg, 1, 4, false)?;
        ratios.push(throughput(&cfg, 2, 4, false)? / one);
    }
    let free = (throughput(&cfg, 1, 8, true)?, throughput(&cfg, 2, 8, true)?);
    let versus = if mode != PhysicsMode::Exact && side_by_side > 0 {
        // The same seeded random-policy episodes on this one thread, interleaved.
        let t = super::physics_modes::time_episodes(
            &[PhysicsMode::Exact.settings(), mode.settings()],
            side_by_side,
            cfg.episode_length,
        )?;
        let (exact, this) = (t[0].env_step_s(), t[1].env_step_s());
        Some(SideBySide {
            exact_env_step_ms: exact * 1e3,
            env_step_ms: this * 1e3,
            speedup: exact / this,
            episodes: side_by_side,
        })
    } else {
        None
    };
    EnvBench {
        physics: mode.name(),
        side_by_side: versus,
        observer_ms: observer * 1e3,
        observation_incremental_ms: observation * 1e3,
        physics_step_ms_10: step10 * 1e3,
        env_step_ms: mean * 1e3,
        env_step_median_ms: median * 1e3,
        physics_share: share,
        vec_throughput_1core: [t11, t12, t14],
        vec_throughput_2core: [t21, t22],
        vec_speedup: drystack::plan::stats::quantile(&ratios, 0.5),
        vec_speedup_pairs: ratios,
        free,
        vec_run_episodes_speedup: free.1 / free.0,
    }
    .print(json)
}

impl Table for EnvBench {
    fn table(&self) -> String {
        let mut t = String::new();
        let mut line = |s: String| {
            let _ = writeln!(t, "{s}");
        };
        line(format!(
            "{:<38} {:>12} {:>12} {:>8}",
            "", "drystack", "PyBullet", "ratio"
        ));
        line(format!(
            "{:<38} {:>9.3} ms {:>9.3} ms {:>7.1}×",
            "observer (overhead + object map)",
            self.observer_ms,
            PYBULLET_OBSERVER_S * 1e3,
            PYBULLET_OBSERVER_S * 1e3 / self.observer_ms
        ));
        line(format!(
            "{:<38} {:>9.3} ms",
            "  StackEnv::observation, incremental", self.observation_incremental_ms
        ));
        line(format!(
            "{:<38} {:>9.3} ms {:>9.3} ms {:>7.2}",
            "physics step, 10 resting rocks",
            self.physics_step_ms_10,
            PYBULLET_STEP10_S * 1e3,
            self.physics_step_ms_10 / (PYBULLET_STEP10_S * 1e3)
        ));
        line(format!(
            "{:<38} {:>9.2} ms {:>9.2} ms {:>7.2}",
            "environment step, mean (90 steps)",
            self.env_step_ms,
            PYBULLET_ENV_STEP_S * 1e3,
            self.env_step_ms / (PYBULLET_ENV_STEP_S * 1e3)
        ));
        line(format!(
            "{:<38} {:>9.2} ms",
            "environment step, median", self.env_step_median_ms
        ));
        line(format!(
            "{:<38} {:>11.1}% {:>11.1}%",
            "share of step time in Bullet stepping",
            self.physics_share * 100.0,
            PYBULLET_PHYSICS_SHARE * 100.0
        ));
        let [t11, t12, t14] = self.vec_throughput_1core;
        let [t21, t22] = self.vec_throughput_2core;
        line(format!(
            "{:<38} {:>8.1} /s (1 env), {:.1} /s (2 envs), {:.1} /s (4 envs)",
            "VecStackEnv steps, 1 thread", t11, t12, t14
        ));
        line(format!(
            "{:<38} {:>8.1} /s (2 envs), {:.1} /s (4 envs)",
            "VecStackEnv steps, 2 threads", t21, t22
        ));
        line(format!(
            "{:<38} {:>9.2}×",
            "VecStackEnv speed-up, 2 cores over 1", self.vec_speedup
        ));
        let r = &self.vec_speedup_pairs;
        line(format!(
            "  (the same 4 episodes on 2 threads and on 1, median of 3 pairs: {:.2} / {:.2} / {:.2}; {} cores here)",
            r[0],
            r[1],
            r[2],
            std::thread::available_parallelism().map_or(0, |n| n.get())
        ));
        line(format!(
            "{:<38} {:>8.1} /s (1 thread), {:.1} /s (2 threads): {:.2}×",
            "VecStackEnv::run_episodes, 8 episodes",
            self.free.0,
            self.free.1,
            self.vec_run_episodes_speedup
        ));
        line("ratios: observer = PyBullet / drystack (higher is faster); others = drystack / PyBullet. PyBullet: fixtures/timing.json.".into());
        if let Some(s) = &self.side_by_side {
            line(format!(
                "{:<38} {:>9.2} ms exact, {:.2} ms {}: {:.2}× per core ({} episodes each, one thread, interleaved)",
                "environment step, side by side", s.exact_env_step_ms, s.env_step_ms, self.physics, s.speedup, s.episodes
            ));
        }
        t
    }
}
