//! Everything a training run is set by, and its two presets.

use super::dqn::DqnConfig;
use super::error::ConfigError;
use super::replay::ReplayConfig;
use crate::bullet::PhysicsMode;
use crate::env::RewardMetric;
use crate::policy::qnet::QNetConfig;

/// A linear schedule from `start` to `end` over `steps` updates, then `end`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Linear {
    /// Value at update 0.
    pub start: f64,
    /// Value from update `steps` on.
    pub end: f64,
    /// Updates the change takes.
    pub steps: u64,
}

impl Linear {
    /// The value after `update` updates.
    pub fn at(&self, update: u64) -> f64 {
        if self.steps == 0 || update >= self.steps {
            return self.end;
        }
        self.start + (self.end - self.start) * update as f64 / self.steps as f64
    }
}

/// A training run's settings (`drystack train --preset paper|cpu`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainConfig {
    /// The preset's name.
    pub preset: String,
    /// The Q-network; its input sides set the observation's resolution
    /// (128 / overhead times the thesis's pixel, see [`crate::policy::resolution`]).
    pub net: QNetConfig,
    /// The update rule.
    pub dqn: DqnConfig,
    /// The agent's replay memory.
    pub replay: ReplayConfig,
    /// States of the demonstration memory (kept for the whole run; 0: no demonstrations).
    pub demo_transitions: usize,
    /// Share of each minibatch drawn from the demonstrations.
    pub demo_fraction: f64,
    /// Updates at the start on demonstrations only (DQfD's pre-training).
    pub pretrain_updates: u64,
    /// Minibatch size.
    pub batch_size: usize,
    /// Updates in the whole run.
    pub updates: u64,
    /// Uniform-random transitions collected before the first update.
    pub warmup_transitions: usize,
    /// Transitions collected per update once learning runs.
    pub transitions_per_update: usize,
    /// Updates per round: collectors act with the weights of the round's
    /// start while the learner runs this many updates.
    pub round_updates: u64,
    /// Copy the online weights into the target network every this many updates.
    pub target_period: u64,
    /// Exploration ε by update.
    pub epsilon: Linear,
    /// Importance-sampling exponent β by update.
    pub beta: Linear,
    /// Evaluate (and checkpoint) every this many updates.
    pub eval_period: u64,
    /// Greedy evaluation episodes on the held-out rocks.
    pub eval_episodes: usize,
    /// Seed of the evaluation's episode 0 (apart from `drystack evaluate`'s seeds).
    pub eval_seed: u64,
    /// The reward's metric during training.
    pub reward_metric: RewardMetric,
    /// The training reward's scale (the thesis: T).
    pub reward_scale: f64,
    /// Physics time step of the training environments, s.
    pub time_step: f64,
    /// Physics of the training environments (the collectors). The periodic
    /// evaluation always runs the exact mode, so that its figures are the
    /// thesis's. A configuration file without this field means exact.
    #[serde(default)]
    pub physics: PhysicsMode,
    /// Collector threads (each runs one environment).
    pub collectors: usize,
    /// Checkpoints kept.
    pub keep_checkpoints: usize,
    /// Check for a breakdown (dead layers, a collapsed value map) every this
    /// many updates, and at every evaluation.
    #[serde(default = "fifty")]
    pub guard_period: u64,
    /// Rocks per episode, T, in training and evaluation (the thesis: 30).
    #[serde(default = "thirty")]
    pub episode_length: usize,
}

fn fifty() -> u64 {
    50
}

fn thirty() -> usize {
    30
}

impl TrainConfig {
    /// The preset named `name`: `paper` or `cpu`.
    pub fn preset(name: &str) -> Result<TrainConfig, ConfigError> {
        match name {
            "paper" => Ok(TrainConfig::paper()),
            "cpu" => Ok(TrainConfig::cpu()),
            other => Err(ConfigError::UnknownPreset(other.to_string())),
        }
    }

    /// The thesis's schedule exactly (SPEC "Agent"): the 128/32 network,
    /// 400 000-state prioritised memory (α 0.6, β 0.4 → 1), ε 1 → 0.1 over
    /// 400 000 updates, target every 10 000, 10 000 random transitions
    /// first, 2 transitions per update from two environments, evaluation of
    /// 100 episodes every 10 000 updates, IoU reward × T, time step 0.0125 s
    /// (the reference trained at that step). About 3.5 s per update on a
    /// 2-core CPU: for a GPU or a long run.
    pub fn paper() -> TrainConfig {
        let gamma = 1.0 - 1.0 / 30.0;
        TrainConfig {
            preset: "paper".into(),
            net: QNetConfig::default(),
            dqn: DqnConfig::default(),
            replay: ReplayConfig {
                capacity: 400_000,
                alpha: 0.6,
                priority_epsilon: 1e-3,
                n_step: 1,
                gamma,
            },
            demo_transitions: 0,
            demo_fraction: 0.0,
            pretrain_updates: 0,
            batch_size: 32,
            updates: 400_000,
            warmup_transitions: 10_000,
            transitions_per_update: 2,
            round_updates: 16,
            target_period: 10_000,
            epsilon: Linear {
                start: 1.0,
                end: 0.1,
                steps: 400_000,
            },
            beta: Linear {
                start: 0.4,
                end: 1.0,
                steps: 400_000,
            },
            eval_period: 10_000,
            eval_episodes: 100,
            eval_seed: 1_000_000,
            reward_metric: RewardMetric::Iou,
            reward_scale: 30.0,
            time_step: 0.0125,
            physics: PhysicsMode::Exact,
            collectors: 2,
            keep_checkpoints: 3,
            episode_length: 30,
            guard_period: 50,
        }
    }

    /// A schedule designed to learn within hours on a 2-core CPU. Against
    /// the thesis's setting: half the resolution (pixel 1/128 m: 64² and 16²
    /// maps, 49² actions) and 8 filters; 3 000 demonstrations of the
    /// cross-correlation baseline kept for the whole run, a quarter of each
    /// minibatch, DQfD's large-margin loss (ℓ = 0.8, λ = 1) and 300 updates
    /// on them alone first; 3-step returns, a 50 000-state memory, target
    /// every 500 updates, ε 0.5 → 0.05 over 6 000 updates, learning rate
    /// 1e-4; the DIoU reward, 4 transitions per update from two collectors;
    /// inputs × 4 and the correlation × 1/256 (1 / object²). Each lever is
    /// measured against the preset without it in `docs/training.md`
    /// ("The levers, one at a time").
    pub fn cpu() -> TrainConfig {
        let gamma = 1.0 - 1.0 / 30.0;
        TrainConfig {
            preset: "cpu".into(),
            net: QNetConfig {
                overhead: 64,
                object: 16,
                filters: 8,
                left_levels: 5,
                right_levels: 3,
                correlation_channels: 16,
                post_filters: 16,
                post_convs: 2,
                dueling_units: 128,
                input_scale: 4.0,
                correlation_scale: 1.0 / 256.0,
                yaws: 1,
            },
            dqn: DqnConfig {
                learning_rate: 1e-4,
                margin: 0.8,
                margin_weight: 1.0,
                ..DqnConfig::default()
            },
            replay: ReplayConfig {
                capacity: 50_000,
                alpha: 0.6,
                priority_epsilon: 1e-3,
                n_step: 3,
                gamma,
            },
            demo_transitions: 3_000,
            demo_fraction: 0.25,
            pretrain_updates: 300,
            batch_size: 32,
            updates: 12_000,
            warmup_transitions: 1_000,
            transitions_per_update: 4,
            round_updates: 8,
            target_period: 500,
            epsilon: Linear {
                start: 0.5,
                end: 0.05,
                steps: 6_000,
            },
            beta: Linear {
                start: 0.4,
                end: 1.0,
                steps: 12_000,
            },
            eval_period: 500,
            eval_episodes: 20,
            eval_seed: 1_000_000,
            reward_metric: RewardMetric::Diou,
            reward_scale: 30.0,
            time_step: 0.01,
            physics: PhysicsMode::Exact,
            collectors: 2,
            keep_checkpoints: 3,
            episode_length: 30,
            guard_period: 50,
        }
    }

    /// The `cpu` preset with one lever at a time undone, for
    /// The lever study (`examples/studies/levers.rs`, `make levers`): (name, what differs, settings). The first
    /// is the preset itself; the second (`margin-radius-2`) tries a lever
    /// the preset lacks.
    pub fn cpu_levers() -> Vec<(&'static str, &'static str, TrainConfig)> {
        let cpu = TrainConfig::cpu();
        let with = |name: &str, f: &dyn Fn(&mut TrainConfig)| {
            let mut c = cpu.clone();
            c.preset = format!("cpu/{name}");
            f(&mut c);
            c
        };
        vec![
            ("cpu", "the preset", cpu.clone()),
            (
                "margin-radius-2",
                "(not in the preset) the margin spares actions within 2 px of the demonstrated one",
                with("margin-radius-2", &|c| c.dqn.margin_radius = 2),
            ),
            (
                "no-demonstrations",
                "no demonstrations, no margin loss, no pre-training",
                with("no-demonstrations", &|c| {
                    c.demo_transitions = 0;
                    c.demo_fraction = 0.0;
                    c.pretrain_updates = 0;
                    c.dqn.margin_weight = 0.0;
                }),
            ),
            (
                "one-step",
                "1-step returns",
                with("one-step", &|c| c.replay.n_step = 1),
            ),
            (
                "thesis-filters",
                "the thesis's 16 filters and 256 dueling units",
                with("thesis-filters", &|c| {
                    c.net.filters = 16;
                    c.net.dueling_units = 256;
                }),
            ),
            (
                "full-resolution",
                "the thesis's pixel: 128² and 32² maps, 97² actions",
                with("full-resolution", &|c| {
                    c.net.overhead = 128;
                    c.net.object = 32;
                    c.net.correlation_scale = 1.0 / 1024.0;
                }),
            ),
            (
                "unscaled",
                "the thesis's input and correlation scales (1)",
                with("unscaled", &|c| {
                    c.net.input_scale = 1.0;
                    c.net.correlation_scale = 1.0;
                }),
            ),
            (
                "thesis-epsilon",
                "the thesis's ε schedule, 1 → 0.1 over 400 000 updates",
                with("thesis-epsilon", &|c| {
                    c.epsilon = Linear {
                        start: 1.0,
                        end: 0.1,
                        steps: 400_000,
                    }
                }),
            ),
        ]
    }

    /// The observation factor: 128 / net.overhead.
    pub fn factor(&self) -> Result<usize, ConfigError> {
        Ok(crate::policy::resolution::factor_for(
            self.net.overhead,
            self.net.object,
        )?)
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.net.validate()?;
        self.factor()?;
        let bad = |m: &'static str| Err(ConfigError::Invalid(m));
        if self.batch_size == 0 {
            return bad("batch_size must be ≥ 1");
        }
        if self.collectors == 0 {
            return bad("collectors must be ≥ 1");
        }
        if self.round_updates == 0
            || self.eval_period == 0
            || self.target_period == 0
            || self.guard_period == 0
        {
            return bad("round_updates, eval_period, target_period and guard_period must be ≥ 1");
        }
        if !(0.0..=1.0).contains(&self.demo_fraction) {
            return bad("demo_fraction must be in [0, 1]");
        }
        if self.replay.capacity < self.batch_size || self.replay.n_step == 0 {
            return bad("the replay must hold at least a batch, with n_step ≥ 1");
        }
        if self.warmup_transitions >= self.replay.capacity {
            return bad("warmup_transitions must be below the replay capacity");
        }
        if self.episode_length == 0 {
            return bad("episode_length must be ≥ 1");
        }
        if self.keep_checkpoints == 0 {
            return bad("keep_checkpoints must be ≥ 1");
        }
        Ok(())
    }
}
