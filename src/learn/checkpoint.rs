//! Training checkpoints: one safetensors file holding the online and target
//! weights, Adam's moments, and (in the metadata) the run's settings, every
//! counter and the random streams. Written to a temporary file and renamed,
//! so that a kill leaves the previous checkpoint whole.

use super::error::RngStateError;
use super::optim::AdamState;
use super::store::StoreError;
use super::TrainConfig;
use candle_core::{Device, Tensor};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Metadata key naming the format.
pub const FORMAT_KEY: &str = "drystack.format";
/// This module's format.
pub const FORMAT: &str = "drystack-train-1";
const CONFIG_KEY: &str = "drystack.train.config";
const STATE_KEY: &str = "drystack.train.state";

/// A random stream's position: its seed and word position.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RngState {
    /// The ChaCha8 seed, hex.
    pub seed: String,
    /// The word position, decimal.
    pub word_pos: String,
}

impl RngState {
    /// From a seed and word position.
    pub fn new(seed: [u8; 32], word_pos: u128) -> RngState {
        RngState {
            seed: seed.iter().map(|b| format!("{b:02x}")).collect(),
            word_pos: word_pos.to_string(),
        }
    }

    /// Back to a seed and word position.
    pub fn parts(&self) -> Result<([u8; 32], u128), RngStateError> {
        if self.seed.len() != 64 || !self.seed.is_ascii() {
            return Err(RngStateError("the seed is not 32 bytes of hex"));
        }
        let mut seed = [0u8; 32];
        for (k, b) in seed.iter_mut().enumerate() {
            *b = u8::from_str_radix(&self.seed[2 * k..2 * k + 2], 16)
                .map_err(|_| RngStateError("the seed is not hex"))?;
        }
        let pos = self
            .word_pos
            .parse()
            .map_err(|_| RngStateError("the position is not a number"))?;
        Ok((seed, pos))
    }
}

/// A collector's counters.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CollectorState {
    /// Episodes begun.
    pub episodes: u64,
    /// Its random stream.
    pub rng: RngState,
}

/// Every counter of a run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainState {
    /// Updates done.
    pub updates: u64,
    /// Transitions collected (demonstrations included).
    pub transitions: u64,
    /// Wall time of the run so far, s.
    pub wall_s: f64,
    /// The learning rate in use (the guard lowers it).
    pub learning_rate: f64,
    /// The learner's sampling stream.
    pub rng: RngState,
    /// Each collector's counters.
    pub collectors: Vec<CollectorState>,
    /// Best evaluation score so far (IoU_30 + 0.3·AD_30); `None` before
    /// the first evaluation (JSON has no −∞).
    #[serde(default)]
    pub best_score: Option<f64>,
    /// Breakdowns detected and recovered from.
    pub breakdowns: u64,
    /// Update at which the target network was last synchronised.
    pub target_synced_at: u64,
}

impl TrainState {
    /// The same state with another wall time (to compare two runs' counters).
    pub fn clone_with_wall(&self, wall_s: f64) -> TrainState {
        TrainState {
            wall_s,
            ..self.clone()
        }
    }
}

/// A checkpoint's whole content.
pub struct Checkpoint {
    /// The run's settings.
    pub config: TrainConfig,
    /// Its counters.
    pub state: TrainState,
    /// Online weights by name.
    pub online: BTreeMap<String, Tensor>,
    /// Target weights by name.
    pub target: BTreeMap<String, Tensor>,
    /// Adam's state.
    pub optimizer: AdamState,
}

fn file_err(path: &Path, m: impl std::fmt::Display) -> StoreError {
    StoreError::invalid(path, m)
}

impl Checkpoint {
    /// Writes the checkpoint atomically to `path`.
    pub fn save(&self, path: &Path) -> Result<(), StoreError> {
        let (m, v) = self.optimizer.split();
        let meta = std::collections::HashMap::from([
            (
                CONFIG_KEY.to_string(),
                serde_json::to_string(&self.config).map_err(|e| file_err(path, e))?,
            ),
            (
                STATE_KEY.to_string(),
                serde_json::to_string(&serde_json::json!({
                    "state": self.state,
                    "adam_step": self.optimizer.step,
                }))
                .map_err(|e| file_err(path, e))?,
            ),
        ]);
        write_groups(
            path,
            FORMAT,
            &[
                ("online.", &self.online),
                ("target.", &self.target),
                ("adam.m.", &m),
                ("adam.v.", &v),
            ],
            meta,
        )
    }

    /// Reads a checkpoint written by [`Checkpoint::save`]. A truncated,
    /// foreign or inconsistent file is an error naming it.
    pub fn load(path: &Path, device: &Device) -> Result<Checkpoint, StoreError> {
        let (meta, groups) = read_groups(
            path,
            device,
            FORMAT,
            "a drystack training checkpoint",
            &["online.", "target.", "adam.m.", "adam.v."],
        )?;
        let config: TrainConfig = serde_json::from_str(
            meta.get(CONFIG_KEY)
                .ok_or_else(|| file_err(path, "no training settings"))?,
        )
        .map_err(|e| file_err(path, format!("bad training settings: {e}")))?;
        let raw: serde_json::Value = serde_json::from_str(
            meta.get(STATE_KEY)
                .ok_or_else(|| file_err(path, "no training state"))?,
        )
        .map_err(|e| file_err(path, format!("bad training state: {e}")))?;
        let state: TrainState = serde_json::from_value(raw["state"].clone())
            .map_err(|e| file_err(path, format!("bad training state: {e}")))?;
        let adam_step = raw["adam_step"]
            .as_u64()
            .ok_or_else(|| file_err(path, "no optimiser step"))?;
        let [online, target, m, v]: [BTreeMap<String, Tensor>; 4] = groups
            .try_into()
            .map_err(|_| file_err(path, "incomplete"))?;
        if online.len() != target.len() {
            return Err(file_err(path, "incomplete: weights or target missing"));
        }
        Ok(Checkpoint {
            config,
            state,
            online,
            target,
            optimizer: AdamState::join(path, adam_step, m, v)?,
        })
    }
}

impl AdamState {
    /// The first and second moments as two maps by name.
    pub(crate) fn split(&self) -> (BTreeMap<String, Tensor>, BTreeMap<String, Tensor>) {
        let pick = |second: bool| {
            self.moments
                .iter()
                .map(|(k, (m, v))| (k.clone(), if second { v.clone() } else { m.clone() }))
                .collect()
        };
        (pick(false), pick(true))
    }

    /// The state of `step` from moments read off `path`; every first moment
    /// needs its second.
    pub(crate) fn join(
        path: &Path,
        step: u64,
        m: BTreeMap<String, Tensor>,
        v: BTreeMap<String, Tensor>,
    ) -> Result<AdamState, StoreError> {
        if m.len() != v.len() {
            return Err(file_err(path, "incomplete: optimiser moments missing"));
        }
        let mut moments = BTreeMap::new();
        for (k, mt) in m {
            let vt = v
                .get(&k)
                .ok_or_else(|| file_err(path, format!("no second moment for {k}")))?;
            moments.insert(k, (mt, vt.clone()));
        }
        Ok(AdamState { step, moments })
    }
}

/// A file's metadata and its tensors, one map per prefix.
pub(crate) type Groups = (
    std::collections::HashMap<String, String>,
    Vec<BTreeMap<String, Tensor>>,
);

/// Writes groups of F32 tensors (each name under its prefix) and `meta`
/// (with the format named under [`FORMAT_KEY`]) as one safetensors file,
/// atomically.
pub(crate) fn write_groups(
    path: &Path,
    format: &str,
    groups: &[(&str, &BTreeMap<String, Tensor>)],
    mut meta: std::collections::HashMap<String, String>,
) -> Result<(), StoreError> {
    let mut owned: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    for (prefix, map) in groups {
        for (k, t) in *map {
            let v: Vec<f32> = t
                .flatten_all()
                .and_then(|t| t.to_vec1())
                .map_err(|e| file_err(path, e))?;
            owned.push((
                format!("{prefix}{k}"),
                t.dims().to_vec(),
                v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ));
        }
    }
    let views = owned
        .iter()
        .map(|(n, s, b)| {
            safetensors::tensor::TensorView::new(safetensors::Dtype::F32, s.clone(), b)
                .map(|v| (n.clone(), v))
                .map_err(|e| file_err(path, e))
        })
        .collect::<Result<Vec<_>, _>>()?;
    meta.insert(FORMAT_KEY.to_string(), format.to_string());
    let bytes = safetensors::serialize(views, Some(meta)).map_err(|e| file_err(path, e))?;
    crate::rock::write_atomic(path, &bytes).map_err(|e| StoreError::write(path, e))
}

/// Reads a file of [`write_groups`]: its metadata and one map per prefix
/// (none empty). A truncated file, another format (`what` names the one
/// expected), a tensor under no prefix, or a non-finite value is an error
/// naming the file.
pub(crate) fn read_groups(
    path: &Path,
    device: &Device,
    format: &str,
    what: &str,
    prefixes: &[&str],
) -> Result<Groups, StoreError> {
    let buf = std::fs::read(path).map_err(|e| StoreError::read(path, e))?;
    let st = safetensors::SafeTensors::deserialize(&buf)
        .map_err(|e| file_err(path, format!("not a safetensors file (or truncated): {e}")))?;
    let (_, header) = safetensors::SafeTensors::read_metadata(&buf)
        .map_err(|e| file_err(path, format!("unreadable header: {e}")))?;
    let meta = header.metadata().clone().unwrap_or_default();
    match meta.get(FORMAT_KEY) {
        Some(f) if f == format => {}
        Some(f) => return Err(file_err(path, format!("format {f:?}, expected {format:?}"))),
        None => return Err(file_err(path, format!("not {what}"))),
    }
    let mut groups: Vec<BTreeMap<String, Tensor>> = vec![BTreeMap::new(); prefixes.len()];
    for (name, view) in st.tensors() {
        let Some(g) = prefixes.iter().position(|p| name.starts_with(p)) else {
            return Err(file_err(path, format!("unexpected tensor {name}")));
        };
        if view.dtype() != safetensors::Dtype::F32 {
            return Err(file_err(path, format!("tensor {name} is not F32")));
        }
        let values: Vec<f32> = view
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        if values.iter().any(|v| !v.is_finite()) {
            return Err(file_err(
                path,
                format!("tensor {name} holds a non-finite value"),
            ));
        }
        let t = Tensor::from_vec(values, view.shape(), device).map_err(|e| file_err(path, e))?;
        groups[g].insert(name[prefixes[g].len()..].to_string(), t);
    }
    if groups.iter().any(BTreeMap::is_empty) {
        return Err(file_err(
            path,
            "incomplete: weights, target or optimiser moments missing",
        ));
    }
    Ok((meta, groups))
}

/// The checkpoint files in `dir` (named `ckpt-UPDATES.safetensors`), oldest first.
pub fn list(dir: &Path) -> Vec<(u64, PathBuf)> {
    let mut out: Vec<(u64, PathBuf)> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().to_string();
            let n = name.strip_prefix("ckpt-")?.strip_suffix(".safetensors")?;
            Some((n.parse().ok()?, e.path()))
        })
        .collect();
    out.sort();
    out
}

/// Removes all but the newest `keep` (at least one) checkpoints of `dir`:
/// what DQN and imitation runs keep after each save.
pub fn prune(dir: &Path, keep: usize) {
    let all = list(dir);
    for (_, old) in all.iter().take(all.len().saturating_sub(keep.max(1))) {
        let _ = std::fs::remove_file(old);
    }
}

/// The file name of the checkpoint after `updates` updates.
pub fn file_name(updates: u64) -> String {
    format!("ckpt-{updates:08}.safetensors")
}
