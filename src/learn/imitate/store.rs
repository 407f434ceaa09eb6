//! What a run keeps: its counters, its log rows, its checkpoints (written
//! atomically, pruned) and the log cut back to the checkpoint resumed from.

use super::batch::Losses;
use super::config::{ImitateConfig, CONFIG_KEY, FORMAT, STATE_KEY};
use crate::learn::checkpoint::{read_groups, write_groups, RngState};
use crate::learn::dqn::weights_of;
use crate::learn::error::TrainError;
use crate::learn::optim::AdamState;
use crate::learn::StoreError;
use crate::policy::qnet::QModel;
use candle_core::{Device, Tensor};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A run's counters, in every checkpoint.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImitateState {
    /// Updates done.
    pub updates: u64,
    /// Training wall time so far (every resumed run together), s.
    pub wall_s: f64,
    /// The sampling stream.
    pub rng: RngState,
    /// Best evaluation score so far (IoU_30 + 0.3·AD_30).
    pub best_score: Option<f64>,
}

/// One row of the run's `log.csv`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ImitateRow {
    /// Updates done.
    pub update: u64,
    /// Training wall time, s.
    pub wall_s: f64,
    /// Mean losses since the previous row.
    pub losses: Losses,
    /// The evaluation's IoU_30.
    pub eval_iou: f64,
    /// Its AD_30.
    pub eval_ad: f64,
    /// Its median decision time, s.
    pub decision_s: f64,
}

impl ImitateRow {
    /// The CSV header.
    pub const HEADER: &'static str =
        "update,wall_s,choice_loss,score_loss,value_loss,agreement,eval_iou,eval_ad,decision_s,rank_loss";

    pub(super) fn csv(&self) -> String {
        format!(
            "{},{:.1},{:.5},{:.6},{:.6},{:.4},{:.4},{:.4},{:.5},{:.5}",
            self.update,
            self.wall_s,
            self.losses.choice,
            self.losses.score,
            self.losses.value,
            self.losses.agreement,
            self.eval_iou,
            self.eval_ad,
            self.decision_s,
            self.losses.rank
        )
    }
}

/// The checkpoint file of update `u`.
pub fn checkpoint_path(out: &Path, u: u64) -> PathBuf {
    out.join("checkpoints")
        .join(crate::learn::checkpoint::file_name(u))
}

pub(super) fn save_checkpoint(
    path: &Path,
    config: &ImitateConfig,
    model: &QModel,
    adam: &AdamState,
    state: &ImitateState,
) -> Result<(), StoreError> {
    let bad = |e: serde_json::Error| StoreError::invalid(path, e);
    let w = weights_of(model).map_err(|e| StoreError::invalid(path, e))?;
    let (m, v) = adam.split();
    let meta = std::collections::HashMap::from([
        (
            CONFIG_KEY.to_string(),
            serde_json::to_string(config).map_err(bad)?,
        ),
        (
            STATE_KEY.to_string(),
            serde_json::to_string(&serde_json::json!({ "state": state, "adam_step": adam.step }))
                .map_err(bad)?,
        ),
    ]);
    write_groups(
        path,
        FORMAT,
        &[("online.", &w), ("adam.m.", &m), ("adam.v.", &v)],
        meta,
    )
}

/// Reads a checkpoint of `save_checkpoint`.
pub fn load_checkpoint(
    path: &Path,
    device: &Device,
) -> Result<(ImitateConfig, QModel, AdamState, ImitateState), TrainError> {
    let bad = |m: String| StoreError::invalid(path, m);
    let (meta, groups) = read_groups(
        path,
        device,
        FORMAT,
        "a drystack imitation checkpoint",
        &["online.", "adam.m.", "adam.v."],
    )?;
    let config: ImitateConfig = serde_json::from_str(
        meta.get(CONFIG_KEY)
            .ok_or_else(|| bad("no settings".into()))?,
    )
    .map_err(|e| bad(format!("bad settings: {e}")))?;
    let raw: serde_json::Value =
        serde_json::from_str(meta.get(STATE_KEY).ok_or_else(|| bad("no state".into()))?)
            .map_err(|e| bad(format!("bad state: {e}")))?;
    let state: ImitateState =
        serde_json::from_value(raw["state"].clone()).map_err(|e| bad(format!("bad state: {e}")))?;
    let step = raw["adam_step"]
        .as_u64()
        .ok_or_else(|| bad("no optimiser step".into()))?;
    let [online, m, v]: [BTreeMap<String, Tensor>; 3] =
        groups.try_into().map_err(|_| bad("incomplete".into()))?;
    let model = QModel::new(&config.net, config.seed, device)?;
    {
        let data = model
            .varmap
            .data()
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        if data.len() != online.len() {
            return Err(bad(format!(
                "{} weights, the network has {}",
                online.len(),
                data.len()
            ))
            .into());
        }
        for (k, var) in data.iter() {
            let t = online.get(k).ok_or_else(|| bad(format!("no weight {k}")))?;
            var.set(t).map_err(|e| bad(format!("weight {k}: {e}")))?;
        }
    }
    Ok((config, model, AdamState::join(path, step, m, v)?, state))
}

/// Drops the rows of `log` after update `updates` (a resumed run logs them again).
pub(super) fn truncate_log(log: &Path, updates: u64) -> Result<(), TrainError> {
    let Ok(text) = std::fs::read_to_string(log) else {
        return crate::learn::log::append(log, ImitateRow::HEADER);
    };
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| {
            l.split(',')
                .next()
                .and_then(|u| u.parse::<u64>().ok())
                .is_none_or(|u| u <= updates)
        })
        .collect();
    let mut body = kept.join("\n");
    body.push('\n');
    crate::rock::write_atomic(log, body.as_bytes())
        .map_err(|e| TrainError::Store(StoreError::write(log, e)))
}
