//! What an environment step takes and gives: the action, the observation,
//! the step's result and its information.

use super::observe::{ACTION_SIDE, MAX_Z};
use super::site::Site;
use crate::bullet::Pose;
use ndarray::Array2;

/// What the agent sees: the overhead map o, the goal map g (128 × 128 at
/// the thesis's site, rows × cols at another) and the next rock's bottom
/// view n (32 × 32, object_pixels² at another site), in metres, rows along
/// x, and the site they were made at.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// Overhead elevation map, m.
    pub overhead: Array2<f32>,
    /// Goal map, m.
    pub goal: Array2<f32>,
    /// Object (bottom-view) map of the rock to place next, m; zeros after the last rock.
    pub object: Array2<f32>,
    /// The site the maps were made at: their pixel size (m) and extent. A
    /// policy trained at one site refuses maps of another.
    pub site: Site,
}

impl Observation {
    /// The maps as bytes: value · 255 / max(max_z, 0.125), clipped to [0,
    /// 255], with the thesis's max_z (what the replay and the labels store).
    pub fn to_u8(&self) -> [Array2<u8>; 3] {
        let s = 255.0 / MAX_Z.max(0.125) as f32;
        let f = |a: &Array2<f32>| a.mapv(|v| (v * s).round().clamp(0.0, 255.0) as u8);
        [f(&self.overhead), f(&self.goal), f(&self.object)]
    }
}

/// An action: a flat index `i·97 + j` or its (i, j) on the thesis's 97 × 97
/// action grid; at another site, a flat index is `i · action columns + j`
/// ([`Site::action_pixel`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// Flat index < 9409.
    Flat(usize),
    /// Row i and column j, each < 97.
    Pixel(usize, usize),
}

impl Action {
    /// (i, j) when in range of the thesis's action grid ([`Site::action_pixel`] for another).
    pub fn pixel(self) -> Option<(usize, usize)> {
        match self {
            Action::Flat(a) if a < ACTION_SIDE * ACTION_SIDE => {
                Some((a / ACTION_SIDE, a % ACTION_SIDE))
            }
            Action::Pixel(i, j) if i < ACTION_SIDE && j < ACTION_SIDE => Some((i, j)),
            _ => None,
        }
    }
}

impl Site {
    /// (i, j) of `action` on this site's action grid, when in range; a flat
    /// index is i · action columns + j.
    pub fn action_pixel(&self, action: Action) -> Option<(usize, usize)> {
        let (r, c) = (self.action_rows(), self.action_cols());
        match action {
            Action::Flat(a) if a < r * c => Some((a / c, a % c)),
            Action::Pixel(i, j) if i < r && j < c => Some((i, j)),
            _ => None,
        }
    }
}

/// Metrics and bookkeeping after a step.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Info {
    /// Steps taken in the episode, t.
    pub t: usize,
    /// IoU_t.
    pub iou: f64,
    /// AD_t.
    pub ad: f64,
    /// DIoU_t.
    pub diou: f64,
    /// The pose given to the pose reset (placing formula).
    pub placing_pose: Option<Pose>,
    /// The pose after the controlled descent.
    pub placed_pose: Option<Pose>,
    /// Controlled-phase steps of the last placement.
    pub steps_controlled: u64,
    /// Free-phase steps of the last placement.
    pub steps_free: u64,
    /// Rocks whose centre of mass is outside the 0.5 m map.
    pub rocks_outside: usize,
    /// Rocks whose centre of mass lies over the goal.
    pub rocks_in_goal: usize,
    /// Why the episode was truncated, when it was.
    pub truncation: Option<String>,
    /// The placement error the step was executed with (dx, dy m; dyaw,
    /// tilt rad): `None` when it placed exactly (no
    /// [`crate::env::EnvConfig::placement_noise`], or a forced pose).
    pub placement_error: Option<super::noise::PlacementError>,
}

/// The result of [`super::StackEnv::step`].
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The next observation.
    pub observation: Observation,
    /// Increment of the reward metric, times the scale.
    pub reward: f64,
    /// The episode placed its T rocks.
    pub terminated: bool,
    /// The episode ended early (physics blow-up or time limit); see `info.truncation`.
    pub truncated: bool,
    /// Metrics.
    pub info: Info,
}
