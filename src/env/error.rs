//! The environment's errors.

use super::step::Action;
use crate::bullet::PhysicsError;
use crate::rock::RockError;

/// Errors of the environment API.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// The action is not a placement on the map.
    #[error(
        "action out of range: {0:?} (off the site's action grid; the thesis's takes flat < 9409, \
         or i, j < 97)"
    )]
    Action(Action),
    /// The configured site cannot be observed.
    #[error("the site")]
    Site(#[from] crate::env::site::SiteError),
    /// `step` before `reset` or after the episode ended.
    #[error("the episode is over (or was never started); call reset")]
    EpisodeOver,
    /// A vectorised step got a different number of actions than environments.
    #[error("{got} actions for {expected} environments")]
    ActionCount {
        /// Environments.
        expected: usize,
        /// Actions given.
        got: usize,
    },
    /// The rock set has no rock.
    #[error("the rock set is empty")]
    NoRocks,
    /// A rock could not be made or read.
    #[error(transparent)]
    Rock(#[from] RockError),
    /// The physics could not be set up.
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    /// [`super::StackEnv::set_upcoming`] got more rocks than the episode has left.
    #[error("{got} upcoming rocks given; the episode places {room} after the next")]
    Upcoming {
        /// Rocks the episode places after the next one.
        room: usize,
        /// Rocks given.
        got: usize,
    },
    /// [`super::StackEnv::choose_next`] was asked for a rock past the episode's end.
    #[error("rock {offset} of the queue asked for; the episode has {left} left to place")]
    Choice {
        /// The offset asked for.
        offset: usize,
        /// Rocks left to place, the next one included.
        left: usize,
    },
    /// [`super::StackEnv::reset_with_scene`] got a scene it cannot build.
    #[error("scene: {0}")]
    Scene(String),
    /// [`super::StackEnv::fork`] between a placement's start and its end.
    #[error("a placement is under way")]
    Pending,
    /// A placing yaw that is not a finite angle.
    #[error("the placing yaw must be finite, got {0} rad")]
    Yaw(f64),
    /// A placement-error model or a given error that cannot be used.
    #[error(transparent)]
    Noise(#[from] crate::env::noise::NoiseError),
    /// A given placement error that is not finite.
    #[error("the placement error must be finite, got {0:?}")]
    PlacementError(crate::env::noise::PlacementError),
    /// Environment `0` of a vectorised step refused its action (nothing moved).
    #[error("environment {0}: {1}")]
    InEnv(usize, Box<EnvError>),
}
