//! Policies by name: the one list of the names that the command line, the
//! C ABI and the planner's proposer accept.

use super::qnet::QPolicy;
use super::{Baseline, BaselineKind, Policy, PolicyError};

/// Everything that can be asked for by name. `Lookahead` is listed so that
/// every entry point knows the name, but it is a planner: it needs the scene
/// (`drystack::plan::Lookahead`), so [`by_name`] refuses it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PolicyName {
    /// The shipped network's greedy policy (`models/cpu-v2.safetensors`).
    Learned,
    /// The physics-checked planner.
    Lookahead,
    /// The planner with the shipped network proposing and valuing.
    LookaheadLearned,
    /// The planner scoring each proposal over sampled placement errors.
    LookaheadRobust,
    /// One of the thesis's baselines, or an extra one.
    Baseline(BaselineKind),
}

impl PolicyName {
    /// Every name, in the order the help texts list them.
    pub const ALL: [PolicyName; 9] = [
        PolicyName::Learned,
        PolicyName::Lookahead,
        PolicyName::LookaheadLearned,
        PolicyName::LookaheadRobust,
        PolicyName::Baseline(BaselineKind::Random),
        PolicyName::Baseline(BaselineKind::RandomGoal),
        PolicyName::Baseline(BaselineKind::CrossCorrelation),
        PolicyName::Baseline(BaselineKind::Height),
        PolicyName::Baseline(BaselineKind::Difference),
    ];

    /// The name as the command line and the C ABI spell it.
    pub fn name(self) -> &'static str {
        match self {
            PolicyName::Learned => "learned",
            PolicyName::Lookahead => "lookahead",
            PolicyName::LookaheadLearned => "lookahead-learned",
            PolicyName::LookaheadRobust => "lookahead-robust",
            PolicyName::Baseline(k) => k.name(),
        }
    }

    /// The entry called `name`; the error lists every known name.
    pub fn parse(name: &str) -> Result<PolicyName, PolicyError> {
        PolicyName::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| PolicyError::Unknown(name.to_string()))
    }

    /// Every name, comma-separated (for help texts and errors).
    pub fn known() -> String {
        PolicyName::ALL.map(PolicyName::name).join(", ")
    }

    /// A policy over maps of this name, seeded with `seed` where it draws at
    /// random; [`PolicyError::Planner`] for the planners (they need the
    /// scene: `crate::plan::LookaheadConfig::preset`).
    pub fn make(self, seed: u64) -> Result<Box<dyn Policy>, PolicyError> {
        match self {
            PolicyName::Learned => Ok(Box::new(QPolicy::learned()?)),
            PolicyName::Lookahead | PolicyName::LookaheadLearned | PolicyName::LookaheadRobust => {
                Err(PolicyError::Planner(self.name()))
            }
            PolicyName::Baseline(k) => Ok(Box::new(Baseline::new(k, seed))),
        }
    }
}

impl std::str::FromStr for PolicyName {
    type Err = PolicyError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        PolicyName::parse(s)
    }
}

impl std::fmt::Display for PolicyName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The policy named `name` ([`PolicyName::parse`], then [`PolicyName::make`]).
pub fn by_name(name: &str, seed: u64) -> Result<Box<dyn Policy>, PolicyError> {
    PolicyName::parse(name)?.make(seed)
}
