//! The stacking environment: maps of the scene, the goal, the placing
//! formula and the rewards.

pub mod config;
pub mod error;
pub mod goal;
pub mod ground;
pub mod metrics;
pub mod noise;
pub mod observe;
pub mod sensors;
pub mod site;
pub mod stack;
pub mod step;
pub mod tinyrender;
pub mod vec;

pub use noise::{NoiseError, PlacementError, PlacementNoise};
pub use site::{Site, SiteError};
pub use stack::{
    Action, EnvConfig, EnvError, Info, Observation, RewardMetric, Snapshot, StackEnv, Step,
    SPAWN_POSITION,
};
pub use vec::{StepRecord, VecStackEnv};
