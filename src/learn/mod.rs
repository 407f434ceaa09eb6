//! Training: the replay memory, collectors, the DQN training loop with its
//! schedules and checkpoints, and the presets.

pub mod checkpoint;
pub mod collect;
pub mod config;
pub mod dqn;
pub mod error;
pub mod imitate;
pub mod labels;
pub mod log;
pub mod optim;
pub mod replay;
mod round;
mod setup;
pub mod store;
pub mod train;

pub use config::{Linear, TrainConfig};
pub use error::{ConfigError, TrainError};
pub use store::StoreError;

/// Writes `value` as pretty JSON to `path` through a temporary file and a
/// rename (settings, results and baselines of runs).
pub fn write_json(path: &std::path::Path, value: &impl serde::Serialize) -> Result<(), StoreError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| StoreError::invalid(path, e))?;
    crate::rock::write_atomic(path, text.as_bytes()).map_err(|e| StoreError::write(path, e))
}
