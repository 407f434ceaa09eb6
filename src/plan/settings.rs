//! The planner's settings ([`LookaheadConfig`]) and presets: `lookahead`,
//! `lookahead-learned` and `lookahead-robust`, and where its proposals come
//! from ([`Proposer`]).

use super::PlanError;
use crate::bullet::PhysicsMode;
use crate::env::{Info, PlacementNoise, StackEnv};
use crate::policy::{BaselineKind, PolicyName};

/// Where the planner's proposals come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Proposer {
    /// The cross-correlation baseline's value map (its k lowest local
    /// minima in the goal mask).
    #[default]
    CrossCorrelation,
    /// The shipped network's Q values (its greedy choice and the k − 1
    /// highest other local maxima in the goal mask).
    Learned,
    /// Both: cross-correlation's k and the network's k, each placement
    /// once (cross-correlation's first). The network's proposals fill the
    /// goal better, the baseline's settle better (`examples/studies/README.md`).
    Both,
}

impl Proposer {
    /// The proposer of this policy name ([`PolicyName`]), or of `both`;
    /// the policies without a value map over the goal are
    /// [`PlanError::Proposer`].
    pub fn from_name(name: &str) -> Result<Proposer, PlanError> {
        match PolicyName::parse(name) {
            Ok(PolicyName::Baseline(BaselineKind::CrossCorrelation)) => {
                Ok(Proposer::CrossCorrelation)
            }
            Ok(PolicyName::Learned) => Ok(Proposer::Learned),
            _ if name == BOTH => Ok(Proposer::Both),
            _ => Err(PlanError::Proposer(name.to_string())),
        }
    }

    /// The policy name of this proposer.
    pub fn name(self) -> &'static str {
        match self {
            Proposer::CrossCorrelation => BaselineKind::CrossCorrelation.name(),
            Proposer::Learned => PolicyName::Learned.name(),
            Proposer::Both => BOTH,
        }
    }
}

/// The name of [`Proposer::Both`] on the command line.
const BOTH: &str = "both";

/// `lookahead-learned`'s proposers ([`LookaheadConfig::learned`]): the
/// network's best position and cross-correlation's at each yaw, the physics
/// and the value choosing among them.
const LEARNED_PRESET_PROPOSER: Proposer = Proposer::Both;
/// `lookahead-learned`'s proposals per yaw and proposer.
const LEARNED_PRESET_CANDIDATES: usize = 1;
/// `lookahead-learned`'s weight of AD_t in the score.
const LEARNED_PRESET_AD_WEIGHT: f64 = 1.0;
/// `lookahead-learned`'s weight of the shipped value network's V
/// ([`QPolicy::learned_value`]): 1, so that the score plus V predicts the
/// score three placements on. Chosen by measurement (`examples/studies/README.md`).
const LEARNED_PRESET_VALUE_WEIGHT: f64 = 1.0;

/// The planner's settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LookaheadConfig {
    /// Proposals per yaw, k: the proposer's k best local optima in the
    /// goal mask (its own choice first).
    pub candidates: usize,
    /// The policy whose value map proposes the placements.
    #[serde(default)]
    pub proposer: Proposer,
    /// Yaws per proposal position, n, evenly spaced over a full turn from 0
    /// (1: the thesis's unrotated rocks only).
    pub yaws: usize,
    /// Rocks placed after the proposal in its simulation, by the baseline
    /// (at least the M − 1 visible ones: [`LookaheadConfig::simulated_after`]).
    pub depth: usize,
    /// Rocks of the episode the planner may see, M: the rock to place and
    /// the next M − 1 (1: the thesis's setting). Each simulation places the
    /// M − 1 after its proposal, then stand-ins drawn from the rock set for
    /// the rocks it may not see, up to `depth`.
    pub visible_rocks: usize,
    /// Whether the planner also chooses which of the M visible rocks to
    /// place now (the thesis's future work): each visible rock's proposals
    /// are simulated, with the other visible rocks placed after it. False:
    /// the next rock of the episode, as in the thesis.
    #[serde(default)]
    pub choose_rock: bool,
    /// Weight of IoU_t in the score of a simulated outcome.
    pub iou_weight: f64,
    /// Weight of DIoU_t.
    pub diou_weight: f64,
    /// Weight of AD_t (the placed rocks' stability).
    pub ad_weight: f64,
    /// Weight of the network's value V of the state a simulated candidate
    /// leaves (after its look-ahead), added to the score: what the myopic
    /// score misses of the rocks still to come (expert iteration). 0: no
    /// network value.
    #[serde(default)]
    pub value_weight: f64,
    /// Physics of the simulations: `None` simulates with the environment's
    /// own settings, so that in the exact mode each plan predicts its step
    /// closely; `Some(PhysicsMode::Fast)` trades that closeness for speed
    /// (measured in `docs/performance.md`, "The planner").
    #[serde(default)]
    pub physics: Option<PhysicsMode>,
    /// Perturbed copies of each proposal simulated beside it, 0 to
    /// [`MAX_JITTER`]: the placement moved by one action pixel in +i, +j, −i,
    /// −j, then turned by +3° and −3°, in that order. A proposal's score is
    /// the mean over itself and its copies: a placement whose outcome holds
    /// when it is placed a little off, as a robot places, rather than the one
    /// the deterministic simulation happens to favour. 0: the proposal alone.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub jitter: usize,
    /// Executions of each proposal sampled from the placement-error model
    /// ([`LookaheadConfig::noise`]), K, 0 to [`MAX_NOISE_SAMPLES`]: a
    /// proposal is scored by the mean of its K simulated outcomes less
    /// [`LookaheadConfig::risk`] times their standard deviation, and every
    /// proposal meets the same K errors (common random numbers), so that
    /// proposals differ by where they are, not by their luck. 0, or a model
    /// without error: each proposal simulated once, as commanded.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub noise_samples: usize,
    /// The placement-error model the samples are drawn from; `None`: the
    /// environment's ([`crate::env::EnvConfig::placement_noise`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<PlacementNoise>,
    /// λ, the weight of the sampled outcomes' standard deviation in a
    /// proposal's score (mean − λ·std): a placement whose outcome varies
    /// with the error is a risk even when it pays on average.
    #[serde(default, skip_serializing_if = "is_zero_f64")]
    pub risk: f64,
    /// Samples every proposal is simulated on before all but the
    /// [`LookaheadConfig::screen_keep`] best (by the mean of those samples)
    /// are dropped; the kept ones go on to all K. 0: none dropped.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub screen_samples: usize,
    /// Proposals kept after the screening samples (≥ 1 when screening).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub screen_keep: usize,
}

/// The most sampled executions of a proposal ([`LookaheadConfig::noise_samples`]).
pub const MAX_NOISE_SAMPLES: usize = 64;

/// `lookahead-robust`'s sampled executions per proposal, K.
const ROBUST_PRESET_SAMPLES: usize = 8;
/// `lookahead-robust`'s λ.
const ROBUST_PRESET_RISK: f64 = 1.0;
/// `lookahead-robust`'s proposals per yaw.
const ROBUST_PRESET_CANDIDATES: usize = 4;
/// `lookahead-robust`'s screening: samples before the weaker proposals are dropped.
const ROBUST_PRESET_SCREEN_SAMPLES: usize = 2;
/// `lookahead-robust`'s proposals kept after screening.
const ROBUST_PRESET_SCREEN_KEEP: usize = 6;

/// The most perturbed copies of a proposal ([`LookaheadConfig::jitter`]).
pub const MAX_JITTER: usize = 6;

/// The perturbations of [`LookaheadConfig::jitter`]: (Δi, Δj) in action
/// pixels and Δyaw in degrees.
pub(super) const JITTER: [(i64, i64, f64); MAX_JITTER] = [
    (1, 0, 0.0),
    (0, 1, 0.0),
    (-1, 0, 0.0),
    (0, -1, 0.0),
    (0, 0, 3.0),
    (0, 0, -3.0),
];

fn is_zero(n: &usize) -> bool {
    *n == 0
}

fn is_zero_f64(x: &f64) -> bool {
    *x == 0.0
}

impl Default for LookaheadConfig {
    /// k = 6 proposals at each of n = 8 yaws, no look-ahead, M = 1, scored
    /// by IoU_t + 0.5·AD_t: chosen by measurement on tuning episodes
    /// (`docs/planning.md`, "Tuning").
    fn default() -> Self {
        LookaheadConfig {
            candidates: 6,
            proposer: Proposer::CrossCorrelation,
            yaws: 8,
            depth: 0,
            visible_rocks: 1,
            choose_rock: false,
            iou_weight: 1.0,
            diou_weight: 0.0,
            ad_weight: 0.5,
            value_weight: 0.0,
            physics: None,
            jitter: 0,
            noise_samples: 0,
            noise: None,
            risk: 0.0,
            screen_samples: 0,
            screen_keep: 0,
        }
    }
}

impl LookaheadConfig {
    /// The settings of `--policy lookahead-learned` (C:
    /// `drystack_planner_config_new_preset`): the shipped network and
    /// cross-correlation each proposing their best position at each of the
    /// 8 yaws, scored by IoU_t + AD_t plus the shipped value network's V of
    /// the state each leaves; by measurement (`models/cpu-v2-value.json`;
    /// the study in `examples/studies/README.md`, "Expert iteration").
    pub fn learned() -> Self {
        LookaheadConfig {
            proposer: LEARNED_PRESET_PROPOSER,
            candidates: LEARNED_PRESET_CANDIDATES,
            ad_weight: LEARNED_PRESET_AD_WEIGHT,
            value_weight: LEARNED_PRESET_VALUE_WEIGHT,
            ..LookaheadConfig::default()
        }
    }

    /// The settings of `--policy lookahead-robust` (C:
    /// `drystack_planner_config_new_preset`): `lookahead`'s proposals and
    /// score, each proposal scored over K = 8 executions sampled from the
    /// placement-error model (the environment's unless
    /// [`LookaheadConfig::noise`] names one) by mean − std, the
    /// proposals below the 6 best after 2 samples dropped, the trials in the
    /// fast physics. Chosen by measurement (`docs/planning.md`, "Robust
    /// planning"). In an environment that places exactly, and without a
    /// model of its own, it simulates each proposal once.
    pub fn robust() -> Self {
        LookaheadConfig {
            candidates: ROBUST_PRESET_CANDIDATES,
            physics: Some(PhysicsMode::Fast),
            noise_samples: ROBUST_PRESET_SAMPLES,
            risk: ROBUST_PRESET_RISK,
            screen_samples: ROBUST_PRESET_SCREEN_SAMPLES,
            screen_keep: ROBUST_PRESET_SCREEN_KEEP,
            ..LookaheadConfig::default()
        }
    }

    /// The settings of a planner's policy name: `lookahead`,
    /// `lookahead-learned` and `lookahead-robust`; `None` for the policies
    /// over maps.
    pub fn preset(name: PolicyName) -> Option<LookaheadConfig> {
        match name {
            PolicyName::Lookahead => Some(LookaheadConfig::default()),
            PolicyName::LookaheadLearned => Some(LookaheadConfig::learned()),
            PolicyName::LookaheadRobust => Some(LookaheadConfig::robust()),
            _ => None,
        }
    }

    /// The placement-error model the planner samples in `env`: its own,
    /// or the environment's; `None` when it simulates each proposal once.
    pub fn noise_in(&self, env: &StackEnv) -> Option<PlacementNoise> {
        let model = self.noise.unwrap_or(env.config().placement_noise);
        (self.noise_samples > 0 && !model.is_none()).then_some(model)
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |m: &'static str| Err(PlanError::Config(m));
        if self.candidates == 0 || self.yaws == 0 || self.visible_rocks == 0 {
            return bad("candidates, yaws and visible_rocks must be at least 1");
        }
        if self.candidates * self.yaws > 4096 || self.simulated_after() > 64 {
            return bad("at most 4096 proposals and 64 rocks simulated after each");
        }
        if self.jitter > MAX_JITTER {
            return bad("jitter must be 0 to 6 perturbed copies of each proposal");
        }
        if self.noise_samples > MAX_NOISE_SAMPLES {
            return bad("noise_samples must be 0 to 64 sampled executions of each proposal");
        }
        if self.jitter > 0 && self.noise_samples > 0 {
            return bad(
                "jitter and noise_samples cannot be combined: the samples replace the jitter",
            );
        }
        if self.screen_samples > 0 && self.screen_keep == 0 {
            return bad("screen_keep must be at least 1 when screen_samples drops proposals");
        }
        if !self.risk.is_finite() {
            return bad("the risk weight must be finite");
        }
        if self.noise.is_some() && self.noise_samples == 0 {
            return bad("a planner's placement-error model needs noise_samples ≥ 1 to sample it");
        }
        if let Some(n) = &self.noise {
            // The site's bound is checked where the planner meets its environment.
            if n.validate(f64::INFINITY).is_err() {
                return bad(
                    "the planner's placement-error model needs finite σ ≥ 0, angles at most 45°",
                );
            }
        }
        if ![
            self.iou_weight,
            self.diou_weight,
            self.ad_weight,
            self.value_weight,
        ]
        .iter()
        .all(|w| w.is_finite())
        {
            return bad("the score's weights must be finite");
        }
        Ok(())
    }

    /// Rocks each simulation places after the proposal: `depth`, and at
    /// least the M − 1 visible rocks that follow, so that seeing them is
    /// using them.
    pub fn simulated_after(&self) -> usize {
        self.depth.max(self.visible_rocks.saturating_sub(1))
    }

    /// The score of a simulated outcome.
    pub fn score(&self, info: &Info) -> f64 {
        self.iou_weight * info.iou + self.diou_weight * info.diou + self.ad_weight * info.ad
    }
}
