//! What can go wrong in training, typed, with the cause kept as the source.

use super::replay::ReplayError;
use super::store::StoreError;
use crate::env::EnvError;
use crate::plan::PlanError;
use crate::policy::qnet::QNetError;
use crate::policy::PolicyError;
use crate::rock::FileError;
use std::path::PathBuf;

/// Training settings that do not make a run.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// No preset of that name.
    #[error("unknown preset {0:?} (paper or cpu)")]
    UnknownPreset(String),
    /// A setting out of its range; the message names it.
    #[error("{0}")]
    Invalid(&'static str),
    /// The network's settings.
    #[error(transparent)]
    Network(#[from] QNetError),
    /// The network's input sizes do not divide the environment's maps.
    #[error(transparent)]
    Resolution(#[from] PolicyError),
}

/// A random stream's saved state that is not one.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("random stream state: {0}")]
pub struct RngStateError(pub &'static str);

/// Why a training run stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The settings.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A checkpoint, replay memory or result file.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// A file written through [`crate::rock::write_atomic`].
    #[error(transparent)]
    File(#[from] FileError),
    /// The run's folder could not be made.
    #[error("{}: cannot create", .path.display())]
    CreateDir {
        /// The folder.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A log file that could not be appended to.
    #[error("{}: cannot append", .path.display())]
    Append {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A saved random stream.
    #[error(transparent)]
    RngState(#[from] RngStateError),
    /// The replay memory refused a state or a sample.
    #[error(transparent)]
    Replay(#[from] ReplayError),
    /// The network could not be built, run or updated.
    #[error(transparent)]
    Network(#[from] QNetError),
    /// candle failed outside the network's own code (batches, weights).
    #[error("candle")]
    Tensor(#[from] candle_core::Error),
    /// A collector's environment failed.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// A collector's demonstrator failed.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// An evaluation failed.
    #[error(transparent)]
    Eval(#[from] PlanError),
    /// The loss became NaN or infinite: the breakdown guard restores the
    /// last healthy weights when it sees this.
    #[error("non-finite loss at update {update}")]
    Diverged {
        /// Updates done before the one that diverged.
        update: u64,
    },
    /// A collector thread panicked.
    #[error("collector {0} panicked")]
    CollectorPanicked(usize),
    /// `--resume` without a checkpoint to resume from.
    #[error("--resume: no checkpoint in {}", .0.display())]
    NoCheckpoint(PathBuf),
    /// A fresh run in a folder that holds another run's checkpoints.
    #[error(
        "{} already holds checkpoints: pass --resume to continue that run, or another --out",
        .0.display()
    )]
    CheckpointsExist(PathBuf),
    /// The caller's evaluation hook failed (e.g. drawing the curve).
    #[error("after an evaluation")]
    Hook(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// The progress bar's template.
    #[error("progress bar")]
    Progress(#[from] indicatif::style::TemplateError),
}
