//! The double-DQN update of the thesis (section 4; stackrl `agents/dqn.py`):
//! Huber loss (δ = 1) on Q(s, a) against r + γ·(1 − done)·Q_target(s′,
//! argmax_a Q_online(s′, a)), Adam with β1 = β2 = 0.95.
//!
//! candle has no no-grad mode, so the two forward passes on s′ run on
//! networks built over *detached* copies of the weights: they build no
//! graph, and the backward pass covers only the online pass on s.

use super::qnet::{QModel, QNet, QNetConfig, QNetError};
use candle_core::{DType, Device, Tensor, D};
use candle_nn::optim::{AdamW, Optimizer, ParamsAdamW};
use candle_nn::VarBuilder;

/// Learning settings; the defaults are the thesis's.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DqnConfig {
    /// Discount γ (1 − 1/T for T = 30).
    pub gamma: f64,
    /// Adam's learning rate.
    pub learning_rate: f64,
    /// Adam's β1.
    pub beta1: f64,
    /// Adam's β2.
    pub beta2: f64,
    /// Adam's ε. The SPEC does not give it; 0.01/32 goes with the learning
    /// rate 6.25e-5 in the Rainbow settings that rate comes from.
    pub adam_epsilon: f64,
    /// Huber loss threshold δ.
    pub huber_delta: f64,
}

impl Default for DqnConfig {
    fn default() -> Self {
        DqnConfig {
            gamma: 1.0 - 1.0 / 30.0,
            learning_rate: 6.25e-5,
            beta1: 0.95,
            beta2: 0.95,
            adam_epsilon: 0.01 / 32.0,
            huber_delta: 1.0,
        }
    }
}

/// A minibatch of transitions (s, a, r, done, s′) as tensors on one device.
#[derive(Clone, Debug)]
pub struct Batch {
    /// Overhead and goal maps of s, (B, 2, H, H), m.
    pub m: Tensor,
    /// Object maps of s, (B, 1, h, h), m.
    pub n: Tensor,
    /// Actions, (B,) u32 flat indices.
    pub actions: Tensor,
    /// Rewards, (B,) f32.
    pub rewards: Tensor,
    /// 1 where s′ ends the episode, else 0, (B,) f32.
    pub dones: Tensor,
    /// Overhead and goal maps of s′.
    pub m_next: Tensor,
    /// Object maps of s′.
    pub n_next: Tensor,
}

/// What one update did.
#[derive(Clone, Debug, PartialEq)]
pub struct UpdateReport {
    /// The (weighted) mean Huber loss before the step.
    pub loss: f32,
    /// |Q(s, a) − y| per sample (for prioritised replay).
    pub td_errors: Vec<f32>,
}

/// The online network, its optimiser and the target network.
pub struct DqnLearner {
    config: DqnConfig,
    online: QModel,
    target: QNet,
    optimizer: AdamW,
    updates: u64,
}

/// A network over `model`'s weights with no graph and no gradient. `detach`
/// shares the variables' storage, which the optimiser updates in place: a
/// view for the online pass on s′, but the target network needs `snapshot`,
/// a copy.
fn detached(model: &QModel, device: &Device, snapshot: bool) -> Result<QNet, QNetError> {
    let map = model
        .varmap
        .data()
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .iter()
        .map(|(k, v)| {
            let t = v.as_tensor().detach();
            Ok((k.clone(), if snapshot { t.copy()? } else { t }))
        })
        .collect::<candle_core::Result<_>>()?;
    let vb = VarBuilder::from_tensors(map, DType::F32, device);
    QNet::new(model.net.config(), vb)
}

impl DqnLearner {
    /// A learner over `online`; the target network starts as a copy of it.
    pub fn new(
        online: QModel,
        config: DqnConfig,
        device: &Device,
    ) -> Result<DqnLearner, QNetError> {
        let target = detached(&online, device, true)?;
        let params = ParamsAdamW {
            lr: config.learning_rate,
            beta1: config.beta1,
            beta2: config.beta2,
            eps: config.adam_epsilon,
            weight_decay: 0.0,
        };
        let optimizer = AdamW::new(online.varmap.all_vars(), params)?;
        Ok(DqnLearner {
            config,
            online,
            target,
            optimizer,
            updates: 0,
        })
    }

    /// The online model.
    pub fn online(&self) -> &QModel {
        &self.online
    }

    /// The network's configuration.
    pub fn net_config(&self) -> &QNetConfig {
        self.online.net.config()
    }

    /// Updates done so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Copies the online weights into the target network.
    pub fn sync_target(&mut self, device: &Device) -> Result<(), QNetError> {
        self.target = detached(&self.online, device, true)?;
        Ok(())
    }

    /// One double-DQN update on `batch`; `weights` (B,) scales each
    /// sample's loss (importance sampling), `None` weighs them equally.
    pub fn update(
        &mut self,
        batch: &Batch,
        weights: Option<&Tensor>,
    ) -> Result<UpdateReport, QNetError> {
        let device = batch.m.device().clone();
        // s′: the online net picks, the target net values, neither records a graph.
        let online_now = detached(&self.online, &device, false)?;
        let best = online_now
            .forward(&batch.m_next, &batch.n_next)?
            .argmax_keepdim(D::Minus1)?;
        let q_next = self
            .target
            .forward(&batch.m_next, &batch.n_next)?
            .gather(&best, D::Minus1)?
            .squeeze(D::Minus1)?;
        let not_done = (1.0 - &batch.dones)?;
        let y = (&batch.rewards + (q_next * not_done)?.affine(self.config.gamma, 0.0)?)?.detach();
        // s: the graph-recording pass.
        let q = self.online.net.forward(&batch.m, &batch.n)?;
        let q_sa = q
            .gather(&batch.actions.unsqueeze(D::Minus1)?, D::Minus1)?
            .squeeze(D::Minus1)?;
        let diff = (&q_sa - &y)?;
        let abs = diff.abs()?;
        let delta = self.config.huber_delta;
        let quadratic = abs.minimum(delta)?;
        // Huber: ½q² + δ(|d| − q) with q = min(|d|, δ).
        let per_sample =
            ((&quadratic * &quadratic)?.affine(0.5, 0.0)? + ((&abs - &quadratic)? * delta)?)?;
        let loss = match weights {
            Some(w) => (per_sample * w)?.mean_all()?,
            None => per_sample.mean_all()?,
        };
        let report = UpdateReport {
            loss: loss.to_scalar::<f32>()?,
            td_errors: abs.to_vec1::<f32>()?,
        };
        self.optimizer.backward_step(&loss)?;
        self.updates += 1;
        Ok(report)
    }
}
