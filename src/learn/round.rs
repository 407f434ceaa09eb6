//! The learner's side of a training round: minibatch updates drawn from
//! the replay memories, and the linking of each collector's steps into
//! transitions.

use super::checkpoint::TrainState;
use super::collect::Gathered;
use super::dqn::DqnLearner;
use super::error::TrainError;
use super::optim::AdamState;
use super::replay::{BatchParts, ReplayMemory, Sample, StateId};
use super::TrainConfig;
use candle_core::{Device, Tensor};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::time::Instant;

/// Seconds the learner spent in a round: (sampling, updating).
pub(crate) type LearnTimes = (f64, f64);

/// Online weights, target weights and optimiser state, and their update:
/// what the breakdown guard restores.
pub(crate) type LearnerSnapshot = (
    BTreeMap<String, Tensor>,
    BTreeMap<String, Tensor>,
    AdamState,
    u64,
);

/// The learner's side of a round: the network, the memories it samples
/// and its sampling stream, and the losses since the last log row.
pub(crate) struct Learning {
    pub(crate) learner: DqnLearner,
    pub(crate) memory: ReplayMemory,
    pub(crate) demos: ReplayMemory,
    pub(crate) rng: ChaCha8Rng,
    pub(crate) loss_sum: f64,
    pub(crate) margin_sum: f64,
    pub(crate) loss_n: u64,
}

impl Learning {
    /// `n` updates on minibatches drawn from both memories; the updates
    /// before a non-finite loss count, that one is
    /// [`TrainError::Diverged`].
    pub(crate) fn updates(
        &mut self,
        n: u64,
        beta: f64,
        config: &TrainConfig,
        state: &mut TrainState,
        device: &Device,
    ) -> Result<LearnTimes, TrainError> {
        let (mut replay_s, mut update_s) = (0.0, 0.0);
        for _ in 0..n {
            let t0 = Instant::now();
            let pretrain = state.updates < config.pretrain_updates && config.demo_transitions > 0;
            let n_demo = if config.demo_transitions == 0 {
                0
            } else if pretrain {
                config.batch_size
            } else {
                ((config.batch_size as f64) * config.demo_fraction).round() as usize
            };
            let n_agent = config.batch_size - n_demo;
            let mut parts = BatchParts::default();
            let mut weights: Vec<f32> = Vec::with_capacity(config.batch_size);
            let sa = draw(
                &self.memory,
                n_agent,
                false,
                beta,
                &mut self.rng,
                &mut parts,
                &mut weights,
            )?;
            let sd = draw(
                &self.demos,
                n_demo,
                true,
                beta,
                &mut self.rng,
                &mut parts,
                &mut weights,
            )?;
            let batch = parts.into_batch(config.net.overhead, config.net.object, device)?;
            let w = Tensor::from_vec(weights, config.batch_size, device)?;
            replay_s += t0.elapsed().as_secs_f64();
            let t0 = Instant::now();
            let report = self.learner.update(&batch, Some(&w))?;
            update_s += t0.elapsed().as_secs_f64();
            let t0 = Instant::now();
            let (ta, td) = report.td_errors.split_at(n_agent);
            if let Some(s) = &sa {
                self.memory.update_priorities(&s.slots, ta);
            }
            if let Some(s) = &sd {
                self.demos.update_priorities(&s.slots, td);
            }
            replay_s += t0.elapsed().as_secs_f64();
            if !report.loss.is_finite() {
                return Err(TrainError::Diverged {
                    update: state.updates,
                });
            }
            self.loss_sum += report.loss as f64;
            self.margin_sum += report.margin_loss as f64;
            self.loss_n += 1;
            state.updates += 1;
            if state.updates - state.target_synced_at >= config.target_period {
                self.learner.sync_target(device)?;
                state.target_synced_at = state.updates;
            }
        }
        Ok((replay_s, update_s))
    }

    /// Mean TD and margin losses since the last reset (NaN without updates).
    pub(crate) fn mean_losses(&self) -> (f64, f64) {
        if self.loss_n == 0 {
            return (f64::NAN, f64::NAN);
        }
        let n = self.loss_n as f64;
        (self.loss_sum / n, self.margin_sum / n)
    }

    pub(crate) fn snapshot(&self, update: u64) -> Result<LearnerSnapshot, TrainError> {
        Ok((
            self.learner.online_weights()?,
            self.learner.target_weights().clone(),
            self.learner.optimizer_state()?,
            update,
        ))
    }
}

/// Samples `n` transitions of `mem` (none when `n` is 0) into `parts`,
/// their importance weights into `weights`.
pub(crate) fn draw(
    mem: &ReplayMemory,
    n: usize,
    demo: bool,
    beta: f64,
    rng: &mut ChaCha8Rng,
    parts: &mut BatchParts,
    weights: &mut Vec<f32>,
) -> Result<Option<Sample>, TrainError> {
    if n == 0 {
        return Ok(None);
    }
    let s = mem.sample(n, beta, rng)?;
    mem.extend_parts(&s.slots, demo, parts)?;
    weights.extend(&s.weights);
    Ok(Some(s))
}

/// Links each collector's consecutive states in one memory.
pub(crate) struct Linker {
    pending: Vec<Option<(StateId, u32, f32)>>,
}

impl Linker {
    pub(crate) fn new(n: usize) -> Linker {
        Linker {
            pending: vec![None; n],
        }
    }

    pub(crate) fn insert(
        &mut self,
        c: usize,
        mem: &mut ReplayMemory,
        steps: &[Gathered],
    ) -> Result<(), TrainError> {
        for g in steps {
            let id = mem.push_state(&g.state)?;
            if let Some((p, a, r)) = self.pending[c].take() {
                mem.record(p, a, r, Some(id))?;
            }
            if g.terminated {
                mem.record(id, g.action, g.reward, None)?;
            } else if let Some(last) = &g.last {
                let l = mem.push_state(last)?;
                mem.record(id, g.action, g.reward, Some(l))?;
            } else {
                self.pending[c] = Some((id, g.action, g.reward));
            }
        }
        Ok(())
    }
}
