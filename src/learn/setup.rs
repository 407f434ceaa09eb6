//! What a training run starts from: the checkpoint it resumes, its
//! collectors, its memories, its log files and the baselines it is
//! measured against.

use super::checkpoint::{self, Checkpoint, TrainState};
use super::collect::Collector;
use super::error::TrainError;
use super::log::evaluate;
use super::log::{append, EvalResult, LogRow};
use super::replay::{ReplayConfig, ReplayMemory};
use super::TrainConfig;
use crate::bullet::PhysicsMode;
use crate::env::EnvConfig;
use crate::policy::{Baseline, BaselineKind};
use crate::rock::RockSet;
use candle_core::Device;
use indicatif::ProgressBar;
use std::path::Path;
use std::path::PathBuf;

/// Options of [`super::train::train`] beyond the settings.
pub struct TrainOptions {
    /// The run's folder.
    pub dir: PathBuf,
    /// The run's seed.
    pub seed: u64,
    /// Continue from the latest checkpoint in `dir/checkpoints`.
    pub resume: bool,
    /// Stop after this many updates in total (default: the preset's).
    pub updates: Option<u64>,
    /// Stop after this much wall time in this process, s.
    pub max_wall_s: Option<f64>,
    /// Print progress (a bar on a terminal).
    pub progress: bool,
    /// Where the networks run: "cpu", or "cuda" in a build with the `cuda` feature.
    pub device: String,
    /// Save the replay memories with every checkpoint (`replay.bin`,
    /// `demos.bin`), and on resume read them back instead of refilling.
    pub save_replay: bool,
    /// The collectors' physics, replacing the settings' (also on resume: a
    /// run may go on with other physics; the checkpoints record it).
    pub physics: Option<PhysicsMode>,
    /// Start a fresh run from the weights of this network file (for example
    /// an imitation network with the settings' `net`), both online and
    /// target, instead of He-normal weights: a DQN fine-tune. A file whose
    /// configuration differs from the settings' is an error naming it. On
    /// `resume` the checkpoint holds the weights and this is not read.
    pub init: Option<PathBuf>,
}

/// Prints a progress line when the run shows progress.
pub(crate) fn say(opts: &TrainOptions, s: &str) {
    if opts.progress {
        eprintln!("{s}");
    }
}

/// The checkpoint to resume from (`--resume`), or none for a fresh run in
/// a folder without checkpoints.
pub(crate) fn resume_point(
    opts: &TrainOptions,
    ckpt_dir: &Path,
    device: &Device,
) -> Result<Option<Checkpoint>, TrainError> {
    let list = checkpoint::list(ckpt_dir);
    if !opts.resume {
        if !list.is_empty() {
            return Err(TrainError::CheckpointsExist(ckpt_dir.to_path_buf()));
        }
        return Ok(None);
    }
    let (_, path) = list
        .last()
        .ok_or_else(|| TrainError::NoCheckpoint(ckpt_dir.to_path_buf()))?;
    let c = Checkpoint::load(path, device)?;
    say(
        opts,
        &format!(
            "resuming from {} ({} updates)",
            path.display(),
            c.state.updates
        ),
    );
    Ok(Some(c))
}

/// The collectors on the training rocks, with their counters and streams
/// on resume.
pub(crate) fn make_collectors(
    config: &TrainConfig,
    seed: u64,
    state: &TrainState,
) -> Result<Vec<Collector>, TrainError> {
    let factor = config.factor()?;
    let mut train_env = EnvConfig {
        rocks: RockSet::standard().train(),
        reward_metric: config.reward_metric,
        reward_scale: config.reward_scale,
        episode_length: config.episode_length,
        physics: config.physics.settings(),
        ..EnvConfig::default()
    };
    train_env.physics.time_step = config.time_step;
    (0..config.collectors)
        .map(|k| {
            let episodes = state.collectors.get(k).map_or(0, |c| c.episodes);
            let mut c = Collector::new(
                train_env.clone(),
                factor,
                seed.wrapping_mul(1000).wrapping_add(k as u64),
                episodes,
            )?;
            if let Some(s) = state.collectors.get(k) {
                let (seed, pos) = s.rng.parts()?;
                c.set_rng_state(seed, pos);
            }
            Ok(c)
        })
        .collect()
}

/// The replay memory and the demonstrations' memory: empty, or read back
/// on resume with `save_replay` when they are the checkpoint's.
pub(crate) fn memories(
    config: &TrainConfig,
    opts: &TrainOptions,
    resumed: Option<&Checkpoint>,
) -> Result<(ReplayMemory, ReplayMemory), TrainError> {
    let (o, k) = (config.net.overhead, config.net.object);
    let mut memory = ReplayMemory::new(config.replay.clone(), o, k);
    let demo_config = ReplayConfig {
        capacity: config.demo_transitions.max(2) + 64,
        ..config.replay.clone()
    };
    let mut demos = ReplayMemory::new(demo_config, o, k);
    if let (Some(c), true) = (resumed, opts.save_replay) {
        let (rp, dp) = (opts.dir.join("replay.bin"), opts.dir.join("demos.bin"));
        match (ReplayMemory::load(&rp), ReplayMemory::load(&dp)) {
            (Ok((m, t1)), Ok((d, t2))) if t1 == c.state.updates && t2 == c.state.updates => {
                say(
                    opts,
                    &format!(
                        "replay memories read back ({} + {} transitions)",
                        m.len(),
                        d.len()
                    ),
                );
                memory = m;
                demos = d;
            }
            (Ok(_), Ok(_)) => say(
                opts,
                "the saved replay memories are not the checkpoint's: refilling",
            ),
            (Err(e), _) | (_, Err(e)) => say(
                opts,
                &format!("no saved replay memory ({}): refilling", crate::report(&e)),
            ),
        }
    } else if resumed.is_some() {
        say(
            opts,
            "the replay memory is refilled (pass --save-replay to keep it across runs)",
        );
    }
    say(opts, &memory.describe("replay memory"));
    if config.demo_transitions > 0 {
        say(opts, &demos.describe("demonstrations"));
    }
    Ok((memory, demos))
}

/// Rewrites `log.csv` with the rows up to `updates` (all of a resumed
/// run's rows that its checkpoint covers; none for a fresh run), creates
/// `events.csv`, and returns the rows kept.
pub(crate) fn open_logs(
    dir: &Path,
    resumed: bool,
    updates: u64,
) -> Result<Vec<LogRow>, TrainError> {
    let log_path = dir.join("log.csv");
    let mut rows: Vec<LogRow> = Vec::new();
    if resumed {
        if let Ok(text) = std::fs::read_to_string(&log_path) {
            rows = text
                .lines()
                .skip(1)
                .filter_map(LogRow::parse)
                .filter(|r| r.update <= updates)
                .collect();
        }
    }
    let mut log = String::from(LogRow::HEADER);
    log.push('\n');
    for r in &rows {
        log.push_str(&r.csv());
        log.push('\n');
    }
    crate::rock::write_atomic(&log_path, log.as_bytes())?;
    let events_path = dir.join("events.csv");
    if !events_path.exists() {
        append(&events_path, "update,wall_s,event")?;
    }
    Ok(rows)
}

/// The baselines on the evaluation episodes, once per run
/// (`baselines.json`).
pub(crate) fn measure_baselines(
    opts: &TrainOptions,
    config: &TrainConfig,
    eval_env: &EnvConfig,
) -> Result<Vec<EvalResult>, TrainError> {
    let path = opts.dir.join("baselines.json");
    let saved: Option<Vec<EvalResult>> = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let baselines = match saved {
        Some(b) => b,
        None => {
            let mut out = Vec::new();
            for kind in [
                BaselineKind::Random,
                BaselineKind::RandomGoal,
                BaselineKind::CrossCorrelation,
            ] {
                say(
                    opts,
                    &format!(
                        "measuring {} on the {} evaluation episodes",
                        kind.name(),
                        config.eval_episodes
                    ),
                );
                out.push(evaluate(
                    eval_env,
                    config.eval_episodes,
                    config.eval_seed,
                    kind.name(),
                    &|s| Box::new(Baseline::new(kind, s)),
                )?);
            }
            super::write_json(&path, &out)?;
            out
        }
    };
    for b in &baselines {
        say(
            opts,
            &format!(
                "  {:<18} IoU_30 {:.3} ± {:.3}  AD_30 {:.3} ± {:.3}",
                b.policy, b.iou, b.iou_std, b.ad, b.ad_std
            ),
        );
    }
    Ok(baselines)
}

pub(crate) fn progress_bar(
    opts: &TrainOptions,
    total: u64,
    at: u64,
) -> Result<ProgressBar, TrainError> {
    if !opts.progress {
        return Ok(ProgressBar::hidden());
    }
    let b = ProgressBar::new(total);
    b.set_style(indicatif::ProgressStyle::with_template(
        "{bar:30} {pos}/{len} updates {msg}",
    )?);
    b.set_position(at);
    Ok(b)
}
