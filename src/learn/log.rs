//! The run's records: the rows of `log.csv`, an evaluation's summary as
//! `baselines.json` keeps it, and where the time went.

use super::error::TrainError;
use crate::env::EnvConfig;
use crate::plan::{EvalOptions, Evaluation, PolicySource};
use crate::policy::Policy;
use std::path::Path;

/// One row of `log.csv`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LogRow {
    /// Updates done.
    pub update: u64,
    /// Transitions collected.
    pub transitions: u64,
    /// Wall time since the run began, s.
    pub wall_s: f64,
    /// Mean TD loss since the previous row.
    pub loss: f64,
    /// Mean large-margin loss since the previous row.
    pub margin_loss: f64,
    /// ε now.
    pub epsilon: f64,
    /// β now.
    pub beta: f64,
    /// Learning rate now.
    pub learning_rate: f64,
    /// Mean training return of the episodes finished since the previous row.
    pub train_return: f64,
    /// Evaluation IoU_30: mean and standard deviation.
    pub eval_iou: f64,
    /// Its standard deviation.
    pub eval_iou_std: f64,
    /// Evaluation AD_30: mean.
    pub eval_ad: f64,
    /// Its standard deviation.
    pub eval_ad_std: f64,
    /// Mean spread (std over actions) of the advantage map on the probe states.
    pub q_spread: f64,
}

impl LogRow {
    /// The CSV header.
    pub const HEADER: &'static str = "update,transitions,wall_s,loss,margin_loss,epsilon,beta,learning_rate,train_return,eval_iou,eval_iou_std,eval_ad,eval_ad_std,q_spread";

    /// The row as CSV.
    pub fn csv(&self) -> String {
        format!(
            "{},{},{:.1},{:.6},{:.6},{:.4},{:.4},{:.3e},{:.4},{:.4},{:.4},{:.4},{:.4},{:.5}",
            self.update,
            self.transitions,
            self.wall_s,
            self.loss,
            self.margin_loss,
            self.epsilon,
            self.beta,
            self.learning_rate,
            self.train_return,
            self.eval_iou,
            self.eval_iou_std,
            self.eval_ad,
            self.eval_ad_std,
            self.q_spread
        )
    }

    /// Parses a row written by [`LogRow::csv`].
    pub fn parse(line: &str) -> Option<LogRow> {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 14 {
            return None;
        }
        let n = |k: usize| f[k].parse::<f64>().ok();
        Some(LogRow {
            update: f[0].parse().ok()?,
            transitions: f[1].parse().ok()?,
            wall_s: n(2)?,
            loss: n(3)?,
            margin_loss: n(4)?,
            epsilon: n(5)?,
            beta: n(6)?,
            learning_rate: n(7)?,
            train_return: n(8)?,
            eval_iou: n(9)?,
            eval_iou_std: n(10)?,
            eval_ad: n(11)?,
            eval_ad_std: n(12)?,
            q_spread: n(13)?,
        })
    }

    /// The score that picks the best checkpoint: IoU_30 + 0.3·AD_30.
    pub fn score(&self) -> f64 {
        self.eval_iou + 0.3 * self.eval_ad
    }
}

/// A policy's evaluation: mean and standard deviation of IoU_30 and AD_30.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EvalResult {
    /// Policy name.
    pub policy: String,
    /// Mean IoU_T.
    pub iou: f64,
    /// Its standard deviation over episodes.
    pub iou_std: f64,
    /// Mean AD_T.
    pub ad: f64,
    /// Its standard deviation over episodes.
    pub ad_std: f64,
    /// Episodes.
    pub episodes: usize,
}

impl EvalResult {
    /// The Table 1 numbers of `evaluation` (population standard deviations).
    pub fn of(evaluation: &Evaluation) -> EvalResult {
        let (iou, iou_std) = crate::plan::stats::mean_std(&evaluation.final_iou());
        let (ad, ad_std) = crate::plan::stats::mean_std(&evaluation.final_ad());
        EvalResult {
            policy: evaluation.policy.clone(),
            iou,
            iou_std,
            ad,
            ad_std,
            episodes: evaluation.episodes.len(),
        }
    }
}

/// Seconds spent, by part, over the run (this process).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Times {
    /// Collectors in environment steps (summed over collectors).
    pub env_s: f64,
    /// Collectors choosing actions (network or demonstrator).
    pub act_s: f64,
    /// Learner: sampling and assembling minibatches, updating priorities.
    pub replay_s: f64,
    /// Learner: the updates.
    pub update_s: f64,
    /// Evaluations.
    pub eval_s: f64,
    /// Wall time of this process's part of the run.
    pub wall_s: f64,
    /// Wall time of the learning rounds (collecting while updating), s.
    pub learning_s: f64,
    /// Updates in those rounds.
    pub learning_updates: u64,
    /// Transitions collected in those rounds.
    pub learning_transitions: u64,
}

/// Appends `line` and a newline to the file at `path`, creating it.
pub(crate) fn append(path: &Path, line: &str) -> Result<(), TrainError> {
    use std::io::Write;
    let err = |source| TrainError::Append {
        path: path.to_path_buf(),
        source,
    };
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(err)?;
    writeln!(f, "{line}").map_err(err)
}

/// Peak resident memory of this process, MB (Linux; 0 elsewhere).
pub fn peak_memory_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// Runs `episodes` episodes from `seed` with a fresh policy per episode
/// (`make(seed of the episode)`) on the current rayon pool, and summarises
/// IoU_T and AD_T ([`mod@crate::plan::evaluate`]).
pub fn evaluate(
    config: &EnvConfig,
    episodes: usize,
    seed: u64,
    name: &str,
    make: &(dyn Fn(u64) -> Box<dyn Policy> + Sync),
) -> Result<EvalResult, TrainError> {
    let make = |s: u64| Ok(make(s));
    let source = PolicySource::Policy {
        name: name.to_string(),
        make: &make,
    };
    let opts = EvalOptions {
        episodes,
        seed,
        threads: None,
    };
    let evaluation = crate::plan::evaluate(config, &source, opts, &())?;
    Ok(EvalResult::of(&evaluation))
}
