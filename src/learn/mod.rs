//! Training: the replay memory, collectors, the DQN training loop with its
//! schedules and checkpoints, and the presets.

pub mod collect;
pub mod config;
pub mod replay;

pub use config::{Linear, TrainConfig};
pub mod checkpoint;
pub mod train;

/// Writes `value` as pretty JSON to `path` through a temporary file and a
/// rename (settings, results and baselines of runs).
pub fn write_json(path: &std::path::Path, value: &impl serde::Serialize) -> Result<(), String> {
    let text = serde_json::to_string_pretty(value).map_err(|e| e.to_string())?;
    crate::rock::write_atomic(path, text.as_bytes()).map_err(|e| e.message)
}
