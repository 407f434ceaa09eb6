//! The environment's settings: everything `StackEnv::new` takes.

use super::noise::PlacementNoise;
use super::site::Site;
use crate::bullet::{PhysicsSettings, PlaceSettings};
use crate::rock::RockSet;

/// Where a new rock waits before it is placed at the thesis's site:
/// stackrl's spawn position (0, 0, max_z + 0.125) m with identity
/// orientation, for the mesh frame ([`Site::spawn_position`] elsewhere).
pub const SPAWN_POSITION: [f64; 3] = [0.0, 0.0, 0.5];

/// Which metric the reward is the increment of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum RewardMetric {
    /// Intersection over union with the goal.
    Iou,
    /// Occupancy ratio of the goal.
    Or,
    /// Discounted IoU.
    Diou,
    /// Discounted occupancy ratio.
    Dor,
}

/// Every parameter of the environment. `EnvConfig::default()` is the
/// thesis's evaluation setting.
#[derive(Clone, Debug)]
pub struct EnvConfig {
    /// Rocks per episode, T.
    pub episode_length: usize,
    /// Area of the goal over the map's area.
    pub goal_ratio: f64,
    /// The reward's metric.
    pub reward_metric: RewardMetric,
    /// Reward scale: 1 for evaluation, T for training.
    pub reward_scale: f64,
    /// The rocks episodes draw from (the thesis evaluates on the held-out standard rocks).
    pub rocks: RockSet,
    /// Engine settings (time step 0.01 s by default).
    pub physics: PhysicsSettings,
    /// Placing procedure settings.
    pub place: PlaceSettings,
    /// The site's scale: the maps' pixel size and extent, the object map's
    /// side and the highest height ([`Site::THESIS`] by default). The goal,
    /// spawn height and AD metric scale with it.
    pub site: Site,
    /// A scanned ground (world frame, m; [`super::ground`]): a static mesh
    /// under the stones, in the physics and the maps; `None`: the flat
    /// ground alone, as in the thesis.
    pub ground: Option<super::ground::Ground>,
    /// Compute the placing formula's heights as the original does, bit for
    /// bit ([`super::tinyrender`]: PyBullet's TinyRenderer and stackrl's
    /// float32 conversion, over the 32 × 32 window the action covers). Off:
    /// the exact rasterised heights, which differ from the original's by up
    /// to about 1e-4 m. Observations use the exact maps either way. The
    /// original's renderer exists only at the thesis's site: at any other
    /// site the exact heights are used whatever this says.
    pub reference_heights: bool,
    /// The robot's placement error ([`super::noise`]): each step's executed
    /// placement is the commanded one moved by a draw of this model from the
    /// environment's own error stream, seeded by the episode's seed apart
    /// from the rocks' and the goal's. [`PlacementNoise::NONE`] (the
    /// default) places exactly, bit for bit the thesis's placing.
    pub placement_noise: PlacementNoise,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            episode_length: 30,
            goal_ratio: 0.25,
            reward_metric: RewardMetric::Iou,
            reward_scale: 1.0,
            rocks: RockSet::standard().test(),
            physics: PhysicsSettings::default(),
            place: PlaceSettings::default(),
            site: Site::THESIS,
            ground: None,
            reference_heights: true,
            placement_noise: PlacementNoise::NONE,
        }
    }
}
