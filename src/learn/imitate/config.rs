//! An imitation run's settings ([`ImitateConfig`]) and the keys its
//! checkpoints store them under.

use crate::learn::error::TrainError;
use crate::policy::qnet::QNetConfig;
use crate::policy::resolution::factor_for;

/// The file format of an imitation checkpoint.
pub const FORMAT: &str = "drystack-imitate-1";
pub(super) const CONFIG_KEY: &str = "drystack.imitate.config";
pub(super) const STATE_KEY: &str = "drystack.imitate.state";

/// The settings of a run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImitateConfig {
    /// The network (its yaws included).
    pub net: QNetConfig,
    /// Adam's learning rate.
    pub learning_rate: f64,
    /// States per update.
    pub batch: usize,
    /// Weight of the cross-entropy on the teacher's preference (0: off).
    pub choice_weight: f64,
    /// Temperature τ of both softmaxes, in units of Q and of the score.
    pub temperature: f64,
    /// Weight of the candidates' regression (0: off).
    pub score_weight: f64,
    /// Weight of the cross-entropy of softmax(Q / τ) over the candidates
    /// alone against the teacher's preference (0: off): how the network
    /// ranks the placements the teacher simulated, which is what a policy
    /// choosing among proposals ([`crate::policy::qnet::QPolicy::among_proposals`]) asks of it.
    #[serde(default)]
    pub rank_weight: f64,
    /// Weight of the value's regression (0: off).
    pub value_weight: f64,
    /// What V(s) regresses on ([`super::value_targets`]): `None`, the episode's
    /// final score G = IoU_T + w·AD_T; `Some(K)`, what the next K
    /// placements add to the score from s on, S_{t+K} − S_t (truncated at
    /// the episode's end), so that a planner adding V (weight 1) to a
    /// candidate's score S_t predicts S_{t+K}.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value_steps: Option<usize>,
    /// The evaluations' policy: the greedy choice among cross-correlation's
    /// k best positions at each yaw ([`crate::policy::qnet::QPolicy::among_proposals`]), or over
    /// every action (`None`).
    #[serde(default)]
    pub among_proposals: Option<usize>,
    /// Learn each example of a batch as one of its four images, drawn
    /// uniformly: the maps as labelled, mirrored along rows, along columns,
    /// or both (turned by π), the actions mirrored with them
    /// ([`crate::policy::qnet::Symmetries`] says why the physics is the same).
    #[serde(default)]
    pub mirrors: bool,
    /// Updates between evaluations (and checkpoints).
    pub eval_every: u64,
    /// Episodes of each evaluation (held-out rocks, exact physics).
    pub eval_episodes: usize,
    /// Seed of the evaluation's episode 0 (kept off the acceptance seeds 1..100).
    pub eval_seed: u64,
    /// Checkpoints kept (the oldest are removed).
    pub keep_checkpoints: usize,
    /// The run's seed (initial weights and sampling).
    pub seed: u64,
}

impl Default for ImitateConfig {
    /// The `cpu` preset's network (64 × 64 and 16 × 16 maps, 8 filters) at
    /// 8 yaws; the remaining values were chosen by measurement
    /// (`docs/imitation.md`).
    fn default() -> Self {
        ImitateConfig {
            net: QNetConfig {
                yaws: 8,
                ..crate::learn::TrainConfig::cpu().net
            },
            learning_rate: 3e-4,
            batch: 16,
            choice_weight: 1.0,
            temperature: 0.02,
            score_weight: 1.0,
            rank_weight: 0.0,
            value_weight: 1.0,
            value_steps: None,
            among_proposals: None,
            mirrors: false,
            eval_every: 500,
            eval_episodes: 20,
            eval_seed: 1000,
            keep_checkpoints: 2,
            seed: 1,
        }
    }
}

impl ImitateConfig {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), TrainError> {
        self.net.validate()?;
        factor_for(self.net.overhead, self.net.object)?;
        let bad = |m| Err(TrainError::Config(crate::learn::ConfigError::Invalid(m)));
        if self.batch == 0 || self.eval_every == 0 || self.eval_episodes == 0 {
            return bad("batch, eval_every and eval_episodes must be at least 1");
        }
        let w = [
            self.choice_weight,
            self.score_weight,
            self.rank_weight,
            self.value_weight,
        ];
        if w.iter().any(|x| !x.is_finite() || *x < 0.0) || w.iter().all(|x| *x == 0.0) {
            return bad("the loss weights must be finite, ≥ 0 and not all 0");
        }
        if self.value_steps == Some(0) {
            return bad("value_steps must be at least 1 (or left out: the final score)");
        }
        if !(self.temperature.is_finite() && self.temperature > 0.0) {
            return bad("the temperature must be positive");
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return bad("the learning rate must be positive");
        }
        Ok(())
    }
}
