//! A physics-checked planner: it proposes placements (position and yaw)
//! from the cross-correlation baseline, tries each on a fork of the
//! environment ([`StackEnv::fork`]), lets the baseline place the rocks that
//! follow there too (stand-ins drawn from the rock set for the rocks it may
//! not know), and takes the proposal whose simulated outcome scores best.
//!
//! Unlike a [`crate::policy::Policy`], which sees only the maps, the planner
//! needs the scene itself: [`Lookahead::plan`] takes the environment and its
//! answer goes to [`StackEnv::step_with_yaw`].

use super::PlanError;
use crate::bullet::{PhysicsMode, Pose};
use crate::env::{Action, Info, Observation, PlacementError, PlacementNoise, StackEnv, Step};
use crate::policy::baselines::{cross_correlation_proposals, value_proposals};
use crate::policy::qnet::QPolicy;
use crate::policy::{Baseline, BaselineKind, Policy, PolicyName};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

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
    /// goal better, the baseline's settle better (`docs/imitation.md`).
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
/// score three placements on. Chosen by measurement (`docs/imitation.md`).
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
const JITTER: [(i64, i64, f64); MAX_JITTER] = [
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
    /// the state each leaves; by measurement (`docs/imitation.md`, "Expert
    /// iteration: a value of the next placements").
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

/// The planner's choice for the rock to place.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Which rock to place: its place in the episode's queue (0: the next
    /// rock; more only with [`LookaheadConfig::choose_rock`]), for
    /// [`StackEnv::choose_next`] before the step.
    pub rock: usize,
    /// Which of the faces given to [`Lookahead::plan_faces`] the rock goes
    /// down on (its index in that list; 0 for [`Lookahead::plan`]), for
    /// [`StackEnv::replace_next`] before the step.
    pub face: usize,
    /// That face's rock-set index; `None` for [`Lookahead::plan`].
    pub face_rock: Option<usize>,
    /// Where to place it.
    pub action: Action,
    /// At what yaw, rad (for [`StackEnv::step_with_yaw`]).
    pub yaw: f64,
    /// Its simulated outcome's score.
    pub score: f64,
    /// Proposals simulated.
    pub proposals: usize,
    /// What the simulation predicts of the planned step itself (before any
    /// look-ahead): `None` when it blew up. A robust plan's is its first
    /// sampled execution's.
    pub prediction: Option<Prediction>,
    /// A robust plan's sampled outcomes ([`LookaheadConfig::noise_samples`]):
    /// the predicted mean and spread of its score under placement error;
    /// `None` when each proposal was simulated once.
    pub spread: Option<Spread>,
    /// Every proposal simulated, in the order proposed (rock, yaw, the
    /// proposer's rank), with its outcome: what a network learns from.
    pub candidates: Vec<Candidate>,
}

/// One simulated proposal of a [`Plan`] and its outcome.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// The queued rock it places (as [`Plan::rock`]).
    pub rock: usize,
    /// The face it places the rock on (as [`Plan::face`]).
    pub face: usize,
    /// Where.
    pub action: Action,
    /// At what yaw, rad.
    pub yaw: f64,
    /// Index of the yaw among the planner's n (yaw = 2π·index / n).
    pub yaw_index: usize,
    /// Its simulated outcome's score (−∞ when the simulation blew up).
    pub score: f64,
    /// What the simulation predicts of the step itself; `None` when it blew up.
    pub prediction: Option<Prediction>,
    /// Its sampled outcomes, under placement error ([`Plan::spread`]); a
    /// proposal dropped by the screening has only the screening samples.
    pub spread: Option<Spread>,
}

/// The score of a proposal's sampled executions under placement error.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Spread {
    /// Mean of the sampled scores (−∞ when any blew up).
    pub mean: f64,
    /// Their standard deviation (n − 1; 0 for one sample or a blow-up).
    pub std: f64,
    /// Executions sampled.
    pub samples: usize,
}

impl Spread {
    /// The mean and standard deviation of `scores`.
    pub fn of(scores: &[f64]) -> Spread {
        let n = scores.len();
        if n == 0 || scores.iter().any(|s| !s.is_finite()) {
            return Spread {
                mean: f64::NEG_INFINITY,
                std: 0.0,
                samples: n,
            };
        }
        let mean = scores.iter().sum::<f64>() / n as f64;
        let std = if n > 1 {
            (scores.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Spread {
            mean,
            std,
            samples: n,
        }
    }

    /// mean − λ·std.
    pub fn score(&self, risk: f64) -> f64 {
        if self.mean == f64::NEG_INFINITY {
            return f64::NEG_INFINITY;
        }
        self.mean - risk * self.std
    }
}

/// One proposal's outcome as the planner ranks it.
struct Outcome {
    score: f64,
    prediction: Option<Prediction>,
    spread: Option<Spread>,
    /// False for a proposal dropped by the screening: it cannot be chosen.
    eligible: bool,
}

/// The simulated outcome of a planned step, to compare with the step taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// The placed rock's centre-of-mass pose at rest (m, unit quaternion).
    pub rest: Pose,
    /// IoU_t after the step.
    pub iou: f64,
    /// AD_t after the step.
    pub ad: f64,
}

/// The look-ahead planner; deterministic for its seed whatever the thread
/// count (each proposal's stand-ins come from its own stream).
pub struct Lookahead {
    config: LookaheadConfig,
    seed: u64,
    /// The network, for [`Proposer::Learned`] and the value.
    network: Option<QPolicy>,
    /// A network of its own for the value ([`Lookahead::with_value_network`]).
    value_network: Option<QPolicy>,
}

impl Lookahead {
    /// A planner with `config` and `seed` (for the stand-in rocks); the
    /// shipped network ([`QPolicy::learned`]) proposes where the settings
    /// ask for a network's proposals, and the shipped value network
    /// ([`QPolicy::learned_value`]) values where they give the value a
    /// weight.
    pub fn new(config: LookaheadConfig, seed: u64) -> Result<Lookahead, PlanError> {
        config.validate()?;
        let shipped = |q: Result<QPolicy, crate::policy::qnet::QNetError>| {
            q.map_err(|e| PlanError::Policy(e.into()))
        };
        let network = if config.proposer != Proposer::CrossCorrelation {
            Some(shipped(QPolicy::learned())?)
        } else {
            None
        };
        let value_network = if config.value_weight != 0.0 {
            Some(shipped(QPolicy::learned_value())?)
        } else {
            None
        };
        Ok(Lookahead {
            config,
            seed,
            network,
            value_network,
        })
    }

    /// [`Lookahead::new`] with `network` as the one that proposes (with
    /// [`Proposer::Learned`] or [`Proposer::Both`]) and values (with a
    /// `value_weight`), unless [`Lookahead::with_value_network`] gives the
    /// value a network of its own.
    pub fn with_network(
        config: LookaheadConfig,
        seed: u64,
        network: QPolicy,
    ) -> Result<Lookahead, PlanError> {
        config.validate()?;
        Ok(Lookahead {
            config,
            seed,
            network: Some(network),
            value_network: None,
        })
    }

    /// This planner with `value` as the network whose value V of the state a
    /// candidate leaves is added to its score (weight
    /// [`LookaheadConfig::value_weight`]), the other network still
    /// proposing: a value trained apart from the proposals
    /// ([`crate::learn::imitate::ImitateConfig::value_steps`]).
    pub fn with_value_network(mut self, value: QPolicy) -> Lookahead {
        self.value_network = Some(value);
        self
    }

    /// The settings.
    pub fn config(&self) -> &LookaheadConfig {
        &self.config
    }

    /// The best proposal for the rock `env` places next, by simulation on
    /// forks of `env` (all cores), which itself is left as it is.
    pub fn plan(&self, env: &StackEnv) -> Result<Plan, PlanError> {
        self.plan_among(env, &[])
    }

    /// [`Lookahead::plan`] for a rock that may go down on any of several
    /// faces: `faces` are rock-set indices of the next rock's turned copies
    /// ([`crate::rock::Rock::resting_on`] its stable poses), each proposed
    /// at every yaw; [`Plan::face`] says which won. The queue's next rock
    /// is not placed itself unless it is among them. An empty list is
    /// [`Lookahead::plan`]. Refused with [`LookaheadConfig::choose_rock`]
    /// (a choice of rock and of face at once is not offered).
    pub fn plan_faces(&self, env: &StackEnv, faces: &[usize]) -> Result<Plan, PlanError> {
        if !faces.is_empty() && self.config.choose_rock {
            return Err(PlanError::Config(
                "faces and choose_rock cannot be combined: choose the rock first",
            ));
        }
        let n = env.config().rocks.len();
        if let Some(&bad) = faces.iter().find(|&&f| f >= n) {
            return Err(PlanError::Env(crate::env::EnvError::Rock(
                crate::rock::RockError::Index { index: bad, len: n },
            )));
        }
        self.plan_among(env, faces)
    }

    fn plan_among(&self, env: &StackEnv, faces: &[usize]) -> Result<Plan, PlanError> {
        let c = &self.config;
        let t = env.placed();
        let yaws: Vec<f64> = (0..c.yaws)
            .map(|k| std::f64::consts::TAU * k as f64 / c.yaws as f64)
            .collect();
        let base = env.observation()?;
        let left = env.episode_rocks().len().saturating_sub(t);
        let choices = if c.choose_rock {
            c.visible_rocks.min(left).max(1)
        } else {
            1
        };
        if env.next_rock()?.is_none() {
            return Err(PlanError::NothingToPlace);
        }
        // (queued rock, face): the faces of the next rock, or each queued rock as it is.
        let forms: Vec<(usize, Option<usize>)> = if faces.is_empty() {
            (0..choices).map(|r| (r, None)).collect()
        } else {
            (0..faces.len()).map(|f| (0, Some(f))).collect()
        };
        let object_map = |rock: usize, face: Option<usize>, yaw: f64| match face {
            Some(f) => Ok(env.object_map_of(faces[f], yaw)?),
            None => env
                .queued_object_map(rock, yaw)?
                .ok_or(PlanError::NothingToPlace),
        };
        let mut proposals: Vec<Proposal> = Vec::new();
        for &(rock, face) in &forms {
            // A network of several yaws scores them all in one pass.
            let maps = match &self.network {
                Some(q)
                    if c.proposer != Proposer::CrossCorrelation && q.net().config().yaws > 1 =>
                {
                    let mut obs = base.clone();
                    obs.object = object_map(rock, face, 0.0)?;
                    q.value_maps(&obs)?
                }
                _ => Vec::new(),
            };
            for (yaw_index, &yaw) in yaws.iter().enumerate() {
                let mut obs = base.clone();
                obs.object = object_map(rock, face, yaw)?;
                // The network's own map of this yaw, where it scores it.
                let own = (yaw_index * maps.len() % c.yaws == 0)
                    .then(|| maps.get(yaw_index * maps.len() / c.yaws))
                    .flatten();
                for a in self.propose(&obs, own)? {
                    proposals.push(Proposal {
                        rock,
                        face: face.map(|f| faces[f]),
                        face_index: face.unwrap_or(0),
                        action: Action::Flat(a),
                        yaw,
                        yaw_index,
                    });
                }
            }
        }
        // The stand-ins: the same for every proposal, so that proposals
        // compete on the same future; a stream per episode step.
        let stand_ins = self.stand_ins(env, t);
        // An environment is not shared between threads, its snapshot is:
        // each thread makes the forks it simulates.
        let mut snapshot = env.snapshot()?;
        if let Some(mode) = c.physics {
            snapshot.set_physics(mode.settings());
        }
        let outcomes: Vec<Outcome> = match c.noise_in(env) {
            Some(model) => {
                let side = env.site().width().min(env.site().depth());
                model.validate(side).map_err(crate::env::EnvError::from)?;
                let draws = self.draws(model, t);
                self.sampled_outcomes(&snapshot, &proposals, &stand_ins, &draws)?
            }
            None => proposals
                .par_iter()
                .map(|p| {
                    let (score, prediction) = self.robust_outcome(&snapshot, p, &stand_ins)?;
                    Ok(Outcome {
                        score,
                        prediction,
                        spread: None,
                        eligible: true,
                    })
                })
                .collect::<Result<_, PlanError>>()?,
        };
        let mut best: Option<usize> = None;
        let mut candidates = Vec::with_capacity(proposals.len());
        for (k, (o, p)) in outcomes.iter().zip(&proposals).enumerate() {
            if o.eligible && best.is_none_or(|b| o.score > outcomes[b].score) {
                best = Some(k);
            }
            candidates.push(Candidate {
                rock: p.rock,
                face: p.face_index,
                action: p.action,
                yaw: p.yaw,
                yaw_index: p.yaw_index,
                score: o.score,
                prediction: o.prediction,
                spread: o.spread,
            });
        }
        let k = best.ok_or(PlanError::NothingToPlace)?;
        Ok(Plan {
            rock: proposals[k].rock,
            face: proposals[k].face_index,
            face_rock: proposals[k].face,
            action: proposals[k].action,
            yaw: proposals[k].yaw,
            score: outcomes[k].score,
            proposals: proposals.len(),
            prediction: outcomes[k].prediction,
            spread: outcomes[k].spread,
            candidates,
        })
    }

    /// The K placement errors every proposal of step `t` meets: a stream of
    /// the planner's seed and the step, apart from the stand-ins'.
    fn draws(&self, model: PlacementNoise, t: usize) -> Vec<PlacementError> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ (t as u64).wrapping_mul(0x9E37_79B9));
        rng.set_stream(2);
        (0..self.config.noise_samples)
            .map(|_| model.draw(&mut rng))
            .collect()
    }

    /// Each proposal's outcome over the sampled executions `draws`: every
    /// proposal on the first [`LookaheadConfig::screen_samples`], then the
    /// [`LookaheadConfig::screen_keep`] best of them (by their mean) on the
    /// rest. Each (proposal, sample) pair is one simulation on its own fork,
    /// all in parallel; the outcome does not depend on the thread count.
    fn sampled_outcomes(
        &self,
        snapshot: &crate::env::Snapshot,
        proposals: &[Proposal],
        stand_ins: &[usize],
        draws: &[PlacementError],
    ) -> Result<Vec<Outcome>, PlanError> {
        let c = &self.config;
        let k = draws.len();
        let screening =
            c.screen_samples > 0 && c.screen_samples < k && proposals.len() > c.screen_keep;
        let first = if screening { c.screen_samples } else { k };
        let mut scores: Vec<Vec<f64>> = vec![Vec::with_capacity(k); proposals.len()];
        let mut predictions: Vec<Option<Prediction>> = vec![None; proposals.len()];
        let run = |jobs: Vec<(usize, usize)>,
                   scores: &mut [Vec<f64>],
                   predictions: &mut [Option<Prediction>]|
         -> Result<(), PlanError> {
            let results: Vec<Result<(f64, Option<Prediction>), PlanError>> = jobs
                .par_iter()
                .map(|&(p, s)| {
                    self.simulate(snapshot.fork()?, &proposals[p], stand_ins, Some(draws[s]))
                })
                .collect();
            for (&(p, s), r) in jobs.iter().zip(results) {
                let (score, prediction) = r?;
                scores[p].push(score);
                if s == 0 {
                    predictions[p] = prediction;
                }
            }
            Ok(())
        };
        run(
            (0..proposals.len())
                .flat_map(|p| (0..first).map(move |s| (p, s)))
                .collect(),
            &mut scores,
            &mut predictions,
        )?;
        let mut kept = vec![true; proposals.len()];
        if screening {
            let means: Vec<f64> = scores.iter().map(|s| Spread::of(s).mean).collect();
            let mut order: Vec<usize> = (0..proposals.len()).collect();
            // Best first; ties keep the proposal order, so the plan is reproducible.
            order.sort_by(|&a, &b| means[b].total_cmp(&means[a]));
            for &p in &order[c.screen_keep..] {
                kept[p] = false;
            }
            run(
                order[..c.screen_keep]
                    .iter()
                    .flat_map(|&p| (first..k).map(move |s| (p, s)))
                    .collect(),
                &mut scores,
                &mut predictions,
            )?;
        }
        Ok((0..proposals.len())
            .map(|p| {
                let spread = Spread::of(&scores[p]);
                Outcome {
                    score: spread.score(c.risk),
                    prediction: predictions[p],
                    spread: Some(spread),
                    eligible: kept[p],
                }
            })
            .collect())
    }

    /// [`Lookahead::plan`], then the planned step on `env` itself (the
    /// chosen rock moved to the front of the queue first).
    pub fn plan_and_step(&self, env: &mut StackEnv) -> Result<(Plan, Step), PlanError> {
        let plan = self.plan(env)?;
        let step = Lookahead::execute(&plan, env)?;
        Ok((plan, step))
    }

    /// Takes `plan`'s step on `env`: its rock moved to the front of the
    /// queue, placed at its action and yaw.
    pub fn execute(plan: &Plan, env: &mut StackEnv) -> Result<Step, PlanError> {
        env.choose_next(plan.rock)?;
        if let Some(face) = plan.face_rock {
            env.replace_next(face)?;
        }
        Ok(env.step_with_yaw(plan.action, plan.yaw)?)
    }

    /// The proposer's placements for `obs` (flat actions, best first);
    /// `own`: the network's value map of this yaw, when it scores the yaw.
    fn propose(
        &self,
        obs: &Observation,
        own: Option<&ndarray::Array2<f32>>,
    ) -> Result<Vec<usize>, PlanError> {
        if self.config.proposer == Proposer::Both {
            let mut all = cross_correlation_proposals(obs, self.config.candidates)?;
            if self.network.is_some() {
                for a in self.propose_with(Proposer::Learned, obs, own)? {
                    if !all.contains(&a) {
                        all.push(a);
                    }
                }
            }
            return Ok(all);
        }
        self.propose_with(self.config.proposer, obs, own)
    }

    /// The proposals of one proposer (not [`Proposer::Both`]).
    fn propose_with(
        &self,
        proposer: Proposer,
        obs: &Observation,
        own: Option<&ndarray::Array2<f32>>,
    ) -> Result<Vec<usize>, PlanError> {
        match (&self.network, proposer) {
            (None, _) | (_, Proposer::CrossCorrelation | Proposer::Both) => {
                Ok(cross_correlation_proposals(obs, self.config.candidates)?)
            }
            (Some(_), Proposer::Learned) if own.is_some() => {
                let values: Vec<f32> = own.into_iter().flatten().copied().collect();
                let first = crate::policy::qnet::argmax(&values);
                Ok(value_proposals(
                    obs,
                    &values,
                    first,
                    self.config.candidates,
                )?)
            }
            (Some(q), Proposer::Learned) => {
                // decide() needs the policy mutably; a clone shares the weights.
                let d = q.clone().decide(obs)?;
                let (i, j) = obs.site.action_pixel(d.action).ok_or(PlanError::NoValues)?;
                let values = d.values.ok_or(PlanError::NoValues)?;
                let values: Vec<f32> = values.iter().copied().collect();
                Ok(value_proposals(
                    obs,
                    &values,
                    obs.site.flat(i, j),
                    self.config.candidates,
                )?)
            }
        }
    }

    /// Rocks for the simulated steps after the proposal: the episode's own
    /// for the M − 1 the planner may see, stand-ins after those, up to
    /// [`LookaheadConfig::simulated_after`] in all.
    fn stand_ins(&self, env: &StackEnv, t: usize) -> Vec<usize> {
        let episode = env.episode_rocks();
        let left = episode
            .len()
            .saturating_sub(t + 1)
            .min(self.config.simulated_after());
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ (t as u64).wrapping_mul(0x9E37_79B9));
        let n = env.config().rocks.len();
        (0..left)
            .map(|d| {
                if d + 1 < self.config.visible_rocks {
                    episode[t + 1 + d]
                } else {
                    rng.random_range(0..n)
                }
            })
            .collect()
    }

    /// The proposal's simulated score and prediction, the score averaged
    /// with its [`LookaheadConfig::jitter`] perturbed copies' (the
    /// prediction is the proposal's own).
    fn robust_outcome(
        &self,
        snapshot: &crate::env::Snapshot,
        p: &Proposal,
        stand_ins: &[usize],
    ) -> Result<(f64, Option<Prediction>), PlanError> {
        let (own, prediction) = self.simulate(snapshot.fork()?, p, stand_ins, None)?;
        if self.config.jitter == 0 {
            return Ok((own, prediction));
        }
        let Action::Flat(a) = p.action else {
            unreachable!("proposals are flat actions")
        };
        let site = snapshot.site();
        let (rows, cols) = (site.action_rows() as i64, site.action_cols() as i64);
        let (i, j) = (a as i64 / cols, a as i64 % cols);
        let mut sum = own;
        for &(di, dj, dyaw) in &JITTER[..self.config.jitter] {
            let (ni, nj) = ((i + di).clamp(0, rows - 1), (j + dj).clamp(0, cols - 1));
            let moved = Proposal {
                action: Action::Flat(site.flat(ni as usize, nj as usize)),
                yaw: p.yaw + dyaw.to_radians(),
                ..*p
            };
            sum += self.simulate(snapshot.fork()?, &moved, stand_ins, None)?.0;
        }
        Ok((sum / (1 + self.config.jitter) as f64, prediction))
    }

    /// The score and prediction of proposal `p` simulated on `fork`,
    /// executed exactly or with `error`, then the look-ahead's rocks placed
    /// by the baseline.
    fn simulate(
        &self,
        mut fork: StackEnv,
        p: &Proposal,
        upcoming: &[usize],
        error: Option<PlacementError>,
    ) -> Result<(f64, Option<Prediction>), PlanError> {
        // The chosen rock goes first; the queue's others follow in the
        // order they were seen (the swap puts the next rock in its place).
        fork.choose_next(p.rock)?;
        if let Some(face) = p.face {
            fork.replace_next(face)?;
        }
        fork.set_upcoming(&upcoming_after(&fork, p.rock, upcoming))?;
        let mut step = match error {
            Some(e) => fork.step_with_error(p.action, p.yaw, e)?,
            None => fork.step_with_yaw(p.action, p.yaw)?,
        };
        let prediction = match (step.truncated, fork.poses()?.last()) {
            (false, Some(rest)) => Some(Prediction {
                rest: *rest,
                iou: step.info.iou,
                ad: step.info.ad,
            }),
            _ => None,
        };
        let mut follower = Baseline::new(BaselineKind::CrossCorrelation, 0);
        for _ in 0..upcoming.len() {
            if step.terminated || step.truncated {
                break;
            }
            let a = follower.act(&step.observation)?;
            step = fork.step(a)?;
        }
        if step.truncated {
            // The simulation blew up or ran out of time: the worst outcome.
            return Ok((f64::NEG_INFINITY, prediction));
        }
        let mut score = self.config.score(&step.info);
        if self.config.value_weight != 0.0 {
            if let Some(q) = self.value_network.as_ref().or(self.network.as_ref()) {
                score += self.config.value_weight * q.state_value(&step.observation)? as f64;
            }
        }
        Ok((score, prediction))
    }
}

/// One proposal: which queued rock, where, at what yaw.
#[derive(Clone, Copy)]
struct Proposal {
    rock: usize,
    /// The rock-set index of the face placed instead of the queued rock.
    face: Option<usize>,
    /// Its index in the planner's list of faces (0 without faces).
    face_index: usize,
    action: Action,
    yaw: f64,
    yaw_index: usize,
}

/// The rocks a fork places after the chosen one: the planner's list, except
/// that when rock `chosen` of the queue was taken first, the next rock (swapped
/// into its place) stands where it was.
fn upcoming_after(fork: &StackEnv, chosen: usize, upcoming: &[usize]) -> Vec<usize> {
    let mut u = upcoming.to_vec();
    if chosen > 0 {
        if let Some(slot) = u.get_mut(chosen - 1) {
            *slot = fork.episode_rocks()[fork.placed() + chosen];
        }
    }
    u
}
