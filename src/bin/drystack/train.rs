//! `drystack train`: DQN training with a preset, checkpoints and a learning curve.

use clap::Args;
use drystack::bullet::PhysicsMode;
use drystack::learn::train::{train, EvalEvent, TrainOptions};
use drystack::learn::TrainConfig;
use std::path::PathBuf;

/// Arguments of `drystack train`.
#[derive(Args, Debug, Clone)]
pub struct TrainArgs {
    /// `cpu` (learns within hours on 2 cores) or `paper` (the thesis's schedule exactly).
    #[arg(long, default_value = "cpu", conflicts_with = "config")]
    pub preset: String,
    /// The settings as JSON instead of a preset: a run's `config.json`, edited
    /// (every field of the `TrainConfig` of the library's documentation).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The run's folder: log.csv, learning_curve.png, checkpoints/, best.safetensors.
    #[arg(long)]
    pub out: PathBuf,
    /// Total updates (default: the preset's).
    #[arg(long)]
    pub updates: Option<u64>,
    /// The run's seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Continue from the latest checkpoint in OUT/checkpoints (settings come from it).
    #[arg(long)]
    pub resume: bool,
    /// Stop after this many hours of wall time (a checkpoint is kept at every evaluation).
    #[arg(long, allow_hyphen_values = true)]
    pub hours: Option<f64>,
    /// Collector threads (default: the preset's).
    #[arg(long)]
    pub collectors: Option<usize>,
    /// Evaluate and checkpoint every this many updates (default: the preset's).
    #[arg(long)]
    pub eval_period: Option<u64>,
    /// Evaluation episodes (default: the preset's).
    #[arg(long)]
    pub eval_episodes: Option<usize>,
    /// Demonstration transitions (default: the preset's; 0: none).
    #[arg(long)]
    pub demo_transitions: Option<usize>,
    /// Warm-up transitions before the first update (default: the preset's).
    #[arg(long)]
    pub warmup: Option<usize>,
    /// Where the networks run: cpu, or cuda in a build with the `cuda` feature.
    #[arg(long, default_value = "cpu")]
    pub device: String,
    /// Save the replay memories with each checkpoint and read them back on --resume
    /// (without it, --resume refills them: demonstrations, then a warm-up with the current policy).
    #[arg(long)]
    pub save_replay: bool,
    /// Physics of the collectors' environments: exact or fast (default: the
    /// preset's or the checkpoint's, exact; with --resume it switches the
    /// run's collectors). The periodic evaluation always runs exact physics.
    #[arg(long)]
    pub physics: Option<PhysicsMode>,
    /// Start from these weights instead of fresh ones (a DQN fine-tune): a
    /// network file whose configuration is the settings' `net`, for example
    /// an `imitate --yaws 1` network with the cpu preset. Not read on --resume.
    #[arg(long)]
    pub init: Option<PathBuf>,
}

/// Runs the training.
pub fn run(a: &TrainArgs) -> Result<(), String> {
    let mut config = match &a.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
            let c: TrainConfig = serde_json::from_str(&text)
                .map_err(|e| format!("{}: not a training configuration: {e}", path.display()))?;
            c.validate()
                .map_err(|e| format!("{}: {e}", path.display()))?;
            c
        }
        None => TrainConfig::preset(&a.preset).map_err(super::msg)?,
    };
    if let Some(c) = a.collectors {
        config.collectors = c;
    }
    if let Some(e) = a.eval_period {
        config.eval_period = e;
    }
    if let Some(e) = a.eval_episodes {
        config.eval_episodes = e;
    }
    if let Some(d) = a.demo_transitions {
        config.demo_transitions = d;
    }
    if let Some(w) = a.warmup {
        config.warmup_transitions = w;
    }
    if a.resume
        && (a.collectors.is_some()
            || a.config.is_some()
            || a.eval_period.is_some()
            || a.eval_episodes.is_some()
            || a.demo_transitions.is_some()
            || a.warmup.is_some())
    {
        return Err(
            "--resume takes the settings from the checkpoint; drop the options that change them"
                .into(),
        );
    }
    if let Some(h) = a.hours {
        if h.is_nan() || h <= 0.0 {
            return Err(format!("--hours must be positive, got {h}"));
        }
    }
    eprintln!(
        "drystack train: preset {}, {} updates, seed {}, into {}",
        config.preset,
        a.updates.unwrap_or(config.updates),
        a.seed,
        a.out.display()
    );
    let opts = TrainOptions {
        dir: a.out.clone(),
        seed: a.seed,
        resume: a.resume,
        updates: a.updates,
        max_wall_s: a.hours.map(|h| h * 3600.0),
        progress: true,
        save_replay: a.save_replay,
        device: a.device.clone(),
        physics: a.physics,
        init: a.init.clone(),
    };
    let mut on_eval = |ev: &EvalEvent| -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        let points: Vec<(f64, f64, f64)> = ev
            .rows
            .iter()
            .map(|r| (r.update as f64, r.eval_iou, r.eval_ad))
            .collect();
        let base: Vec<(&str, f64, f64)> = ev
            .baselines
            .iter()
            .map(|b| (b.policy.as_str(), b.iou, b.ad))
            .collect();
        super::plots::learning_curve(
            &ev.dir.join("learning_curve.png"),
            &points,
            &base,
            "updates",
        )?;
        let t = ev.times;
        let timing = serde_json::json!({
            "updates_per_s": ev.rates.1,
            "transitions_per_s": ev.rates.0,
            "seconds": {"env": t.env_s, "act": t.act_s, "replay": t.replay_s, "update": t.update_s, "eval": t.eval_s, "wall": t.wall_s, "learning": t.learning_s},
            "learning_rounds": {
                "updates_per_s": t.learning_updates as f64 / t.learning_s.max(1e-9),
                "transitions_per_s": t.learning_transitions as f64 / t.learning_s.max(1e-9),
            },
            "peak_memory_mb": drystack::learn::log::peak_memory_mb(),
        });
        drystack::rock::write_atomic(&ev.dir.join("timing.json"), timing.to_string().as_bytes())?;
        Ok(())
    };
    train(config, &opts, &mut on_eval).map_err(super::msg)
}
