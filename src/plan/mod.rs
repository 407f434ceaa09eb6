//! Episodes and planning: what runs a policy or the planner over whole
//! episodes, and what simulates candidate placements.
//!
//! - [`lookahead`]: the physics-checked planner, which tries proposals on
//!   forks of the environment and takes the best simulated outcome.
//! - [`mod@evaluate`]: one evaluation of a policy or the planner over episodes,
//!   streaming (as many environments as threads, reused), with the Table 1
//!   summary that the command line, training and the benches print.
//! - [`robust`]: robust planning's sampled executions, screening and score.
//! - [`settings`]: the planner's settings and presets.
//! - [`scene`]: a controller's own scene (its built rocks at measured poses,
//!   checked, and its goal), planned in by the look-ahead planner.
//! - [`stats`]: means, standard deviations, standard errors and quantiles.
//! - [`wall`]: a wall of given stones (scans), planned and placed one by one.
//!
//! This layer sits above [`crate::env`] and [`crate::policy`] and below
//! [`crate::learn`], which evaluates its networks here.

pub mod evaluate;
pub mod lookahead;
mod overlap;
pub mod pile;
pub mod robust;
pub mod scene;
pub mod settings;
pub mod stats;
pub mod wall;

pub use evaluate::{
    evaluate, EpisodeSummary, EvalObserver, EvalOptions, Evaluation, PolicySource, PredictionMiss,
    Report,
};
pub use lookahead::{
    Candidate, Lookahead, LookaheadConfig, Plan, Prediction, Proposer, MAX_NOISE_SAMPLES,
};
pub use robust::Spread;
pub use scene::{Scene, SceneError, ScenePlacement, SCENE_TOLERANCE};
pub use stats::Summary;
pub use wall::{build_pile, build_wall, WallError, WallOptions, WallStone};

use crate::env::EnvError;
use crate::policy::PolicyError;

/// Why a plan or an evaluation failed.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The planner's or the evaluation's settings are not usable.
    #[error("{0}")]
    Config(&'static str),
    /// No such proposer: only a policy with a value map over the goal
    /// can propose placements.
    #[error("unknown proposer {0:?} (cross-correlation or learned)")]
    Proposer(String),
    /// The learned proposer's network gave no value map.
    #[error("the network gave no value map to propose from")]
    NoValues,
    /// The episode has no rock left to plan for.
    #[error("the episode has no rock left to place")]
    NothingToPlace,
    /// A scene was asked for a plan before it had a goal.
    #[error("the scene has no goal to plan for")]
    NoGoal,
    /// The environment refused a step, a fork or a reset.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// A policy (a proposer, a follower or the one evaluated) failed.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// A worker thread of the evaluation could not be started.
    #[error("worker threads")]
    Threads(#[from] rayon::ThreadPoolBuildError),
}
