//! Training: the replay memory, collectors, the DQN training loop with its
//! schedules and checkpoints, and the presets.

pub mod collect;
pub mod config;
pub mod replay;

pub use config::{Linear, TrainConfig};
pub mod checkpoint;
pub mod train;
