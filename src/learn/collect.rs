//! Collectors: one environment each, acting ε-greedily with the weights of
//! the round's start (or uniformly at random, or as the demonstrator), on
//! their own thread. What they gather is handed to the replay memory at the
//! round's end, in collector order, so a run does not depend on timing.

use super::error::TrainError;
use crate::env::{EnvConfig, EnvError, Observation, StackEnv};
use crate::policy::qnet::QNet;
use crate::policy::qnet::QNetError;
use crate::policy::resolution::{action_side, downsample};
use crate::policy::{Baseline, BaselineKind};
use candle_core::Device;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// How a collector picks its actions.
#[derive(Clone, Copy)]
pub enum Acting<'a> {
    /// Uniformly over the coarse action grid.
    Random,
    /// The cross-correlation baseline on the coarse grid (the demonstrator).
    Demonstrate,
    /// ε-greedy over a network's Q values.
    Greedy(&'a QNet, f64),
}

/// One step a collector took.
#[derive(Clone, Debug)]
pub struct Gathered {
    /// The state acted in, at the policy's resolution.
    pub state: Observation,
    /// The coarse action's flat index.
    pub action: u32,
    /// The training reward.
    pub reward: f32,
    /// The episode ended with this step.
    pub terminated: bool,
    /// The episode was cut short (blow-up or time limit); `next` is its last state.
    pub truncated: bool,
    /// The state reached when the episode was truncated (bootstrapped from).
    pub last: Option<Observation>,
    /// The episode's return so far (training reward), when it ended here.
    pub episode_return: Option<f64>,
}

/// Seconds a collector spent, by kind of work.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CollectTimes {
    /// In environment steps (physics and maps).
    pub env_s: f64,
    /// In the network's forward passes and the demonstrator.
    pub act_s: f64,
}

/// An environment with its running episode.
pub struct Collector {
    env: StackEnv,
    factor: usize,
    base_seed: u64,
    /// Episodes begun so far.
    pub episodes: u64,
    rng: ChaCha8Rng,
    current: Option<(Observation, f64)>,
    demonstrator: Baseline,
}

/// Seed of a collector's episode: distinct per collector and episode.
fn episode_seed(base: u64, episode: u64) -> u64 {
    base.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(episode)
}

impl Collector {
    /// A collector over `config`'s environment, for a policy at `factor`,
    /// its episodes seeded from `seed`; `episodes` already begun (on resume).
    pub fn new(
        config: EnvConfig,
        factor: usize,
        seed: u64,
        episodes: u64,
    ) -> Result<Collector, EnvError> {
        Ok(Collector {
            env: StackEnv::new(config)?,
            factor,
            base_seed: seed,
            episodes,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5EED_C011_EC70),
            current: None,
            demonstrator: Baseline::new(BaselineKind::CrossCorrelation, seed),
        })
    }

    /// The random stream's position (for checkpoints): (seed, word position).
    pub fn rng_state(&self) -> ([u8; 32], u128) {
        (self.rng.get_seed(), self.rng.get_word_pos())
    }

    /// Restores the random stream.
    pub fn set_rng_state(&mut self, seed: [u8; 32], word_pos: u128) {
        self.rng = ChaCha8Rng::from_seed(seed);
        self.rng.set_word_pos(word_pos);
    }

    /// Abandons the running episode (the next step begins a new one).
    pub fn drop_episode(&mut self) {
        self.current = None;
    }

    /// Takes `steps` steps, starting episodes as needed.
    pub fn collect(
        &mut self,
        steps: usize,
        acting: Acting,
        device: &Device,
        times: &mut CollectTimes,
    ) -> Result<Vec<Gathered>, TrainError> {
        let side = action_side(self.factor);
        let mut out = Vec::with_capacity(steps);
        while out.len() < steps {
            let (full, ret) = match self.current.take() {
                Some(c) => c,
                None => {
                    let seed = episode_seed(self.base_seed, self.episodes);
                    self.episodes += 1;
                    self.demonstrator = Baseline::new(BaselineKind::CrossCorrelation, seed);
                    (self.env.reset(Some(seed))?.0, 0.0)
                }
            };
            let state = downsample(&full, self.factor);
            let t0 = Instant::now();
            let (i, j) = match acting {
                Acting::Random => {
                    let k = self.rng.random_range(0..side * side);
                    (k / side, k % side)
                }
                Acting::Demonstrate => self.demonstrator.decide_on_grid(&full, self.factor)?,
                Acting::Greedy(net, eps) => {
                    if self.rng.random::<f64>() < eps {
                        let k = self.rng.random_range(0..side * side);
                        (k / side, k % side)
                    } else {
                        let k = greedy(net, &state, device).map_err(QNetError::from)?;
                        (k / side, k % side)
                    }
                }
            };
            times.act_s += t0.elapsed().as_secs_f64();
            let t0 = Instant::now();
            let step =
                self.env
                    .step(crate::policy::resolution::to_env_action(i, j, self.factor))?;
            times.env_s += t0.elapsed().as_secs_f64();
            let ret = ret + step.reward;
            let ended = step.terminated || step.truncated;
            out.push(Gathered {
                state,
                action: (i * side + j) as u32,
                reward: step.reward as f32,
                terminated: step.terminated,
                truncated: step.truncated && !step.terminated,
                last: (step.truncated && !step.terminated)
                    .then(|| downsample(&step.observation, self.factor)),
                episode_return: ended.then_some(ret),
            });
            if !ended {
                self.current = Some((step.observation, ret));
            }
        }
        Ok(out)
    }
}

/// The greedy action's flat index for a coarse state.
pub fn greedy(net: &QNet, state: &Observation, device: &Device) -> candle_core::Result<usize> {
    Ok(crate::policy::qnet::q_values(net, state, device)?.1)
}
