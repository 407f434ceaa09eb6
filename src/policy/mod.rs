//! Policies: something that looks at an [`Observation`] and picks an
//! [`Action`]. The thesis's baselines live in [`baselines`].

pub mod baselines;
pub mod dqn;
pub mod kernels;
pub mod learned;
pub mod lookahead;
pub mod qnet;
pub mod resolution;

use crate::env::{Action, Observation};
use ndarray::Array2;

pub use baselines::{Baseline, BaselineKind};

/// Why a policy could not act.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolicyError {
    /// A map has the wrong shape for this policy.
    #[error("{map} map is {got:?}, this policy takes {expected:?}")]
    Shape {
        /// Which map.
        map: &'static str,
        /// Shape given (rows, columns).
        got: (usize, usize),
        /// Shape expected (rows, columns).
        expected: (usize, usize),
    },
    /// A map holds NaN or an infinite value.
    #[error("{map} map holds a non-finite value at ({row}, {col})")]
    NonFinite {
        /// Which map.
        map: &'static str,
        /// Row of the first bad value.
        row: usize,
        /// Column of the first bad value.
        col: usize,
    },
    /// The goal map is empty (all zero): there is nothing to aim at.
    #[error("the goal map is all zero")]
    NoGoal,
    /// The network failed to run.
    #[error("Q-network: {0}")]
    Network(String),
    /// The look-ahead planner's settings or simulations failed.
    #[error("lookahead: {0}")]
    Planner(String),
    /// No such policy.
    #[error(
        "unknown policy {0:?} (known: learned, random, random-goal, cross-correlation, height, difference)"
    )]
    Unknown(String),
}

/// A decision: the action and, where the policy has one, its value map
/// (97 × 97, higher is better), e.g. to draw it.
#[derive(Clone, Debug, PartialEq)]
pub struct Decision {
    /// The chosen action.
    pub action: Action,
    /// One value per action (rows i, columns j), higher is preferred; `None`
    /// for policies without one.
    pub values: Option<Array2<f32>>,
}

/// A policy over the environment's observations.
pub trait Policy: Send {
    /// The policy's name, as the command line spells it.
    fn name(&self) -> &str;

    /// Picks an action, with the value map where there is one.
    fn decide(&mut self, observation: &Observation) -> Result<Decision, PolicyError>;

    /// Picks an action.
    fn act(&mut self, observation: &Observation) -> Result<Action, PolicyError> {
        Ok(self.decide(observation)?.action)
    }
}

/// Checks that `map` is `expected` in shape and finite throughout.
pub(crate) fn check_map(
    map: &Array2<f32>,
    name: &'static str,
    expected: (usize, usize),
) -> Result<(), PolicyError> {
    if map.dim() != expected {
        return Err(PolicyError::Shape {
            map: name,
            got: map.dim(),
            expected,
        });
    }
    if let Some(((row, col), _)) = map.indexed_iter().find(|(_, v)| !v.is_finite()) {
        return Err(PolicyError::NonFinite {
            map: name,
            row,
            col,
        });
    }
    Ok(())
}
