//! Policies: something that looks at an [`Observation`] and picks an
//! [`Action`]. The thesis's baselines live in [`baselines`].

pub mod baselines;
pub mod kernels;
pub mod qnet;
pub mod registry;
pub mod resolution;

use crate::env::{Action, Observation};
use ndarray::Array2;

pub use baselines::{Baseline, BaselineKind};
pub use registry::{by_name, PolicyName};

/// Why a policy could not act, or could not be made.
#[derive(Debug, thiserror::Error)]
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
    /// The observation's site cannot be observed.
    #[error("the observation's site")]
    Site(#[source] crate::env::SiteError),
    /// The observation was made at another site than the one the policy
    /// works at (a network's maps are of one pixel size and height range).
    #[error(
        "this policy works at the site of {} m pixels, {} × {} px, {} px object maps and heights \
         to {} m; the observation is of {} m pixels, {} × {} px, {} px object maps and heights \
         to {} m: act at the policy's site, or use a baseline or the planner, which act at any",
        trained.pixel, trained.rows, trained.cols, trained.object_pixels, trained.max_z,
        got.pixel, got.rows, got.cols, got.object_pixels, got.max_z
    )]
    OtherSite {
        /// The site the policy works at.
        trained: Box<crate::env::Site>,
        /// The observation's site.
        got: Box<crate::env::Site>,
    },
    /// The goal map is empty (all zero): there is nothing to aim at.
    #[error("the goal map is all zero")]
    NoGoal,
    /// The network could not be loaded or failed to run.
    #[error("Q-network")]
    Network(#[from] qnet::QNetError),
    /// A network's input sizes do not divide the environment's maps
    /// (128 / f overhead and 32 / f object pixels for a whole factor f).
    #[error(
        "a network of {overhead} × {overhead} overhead and {object} × {object} object maps \
         does not observe the environment at a whole factor (128 / f and 32 / f px)"
    )]
    Resolution {
        /// Overhead side, px.
        overhead: usize,
        /// Object side, px.
        object: usize,
    },
    /// A value map that does not fit the action grid, or a choice outside it.
    #[error("a value map of {len} values and a choice {first} for a 97 × 97 action grid")]
    ValueMap {
        /// Values given.
        len: usize,
        /// The flat index of the policy's own choice.
        first: usize,
    },
    /// No such policy.
    #[error("unknown policy {0:?} (known: {known})", known = PolicyName::known())]
    Unknown(String),
    /// The name is a planner's, which needs the scene and not only the maps
    /// (`drystack::plan::Lookahead`).
    #[error("{0:?} is a planner, not a policy over maps: use drystack::plan::Lookahead")]
    Planner(&'static str),
}

/// A decision: the action, the yaw to place at, and, where the policy has
/// one, its value map (97 × 97, higher is better), e.g. to draw it.
#[derive(Clone, Debug, PartialEq)]
pub struct Decision {
    /// The chosen action.
    pub action: Action,
    /// The yaw to place the rock at (rad, counter-clockwise seen from above,
    /// for [`crate::env::StackEnv::step_with_yaw`]); 0 for the policies of
    /// the thesis's unrotated action space.
    pub yaw: f64,
    /// One value per action (rows i, columns j) at the chosen yaw, higher is
    /// preferred; `None` for policies without one.
    pub values: Option<Array2<f32>>,
}

/// A policy over the environment's observations.
pub trait Policy: Send {
    /// The policy's name, as the command line spells it.
    fn name(&self) -> &str;

    /// Picks an action, with the value map where there is one.
    fn decide(&mut self, observation: &Observation) -> Result<Decision, PolicyError>;

    /// Picks an action (ignoring the yaw: see [`Policy::act_with_yaw`]).
    fn act(&mut self, observation: &Observation) -> Result<Action, PolicyError> {
        Ok(self.decide(observation)?.action)
    }

    /// Picks an action and the yaw to place at (rad).
    fn act_with_yaw(&mut self, observation: &Observation) -> Result<(Action, f64), PolicyError> {
        let d = self.decide(observation)?;
        Ok((d.action, d.yaw))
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
