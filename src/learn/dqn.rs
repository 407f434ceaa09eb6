//! The double-DQN update of the thesis (section 4; stackrl `agents/dqn.py`):
//! Huber loss (δ = 1) on Q(s, a) against r + γ·(1 − done)·Q_target(s′,
//! argmax_a Q_online(s′, a)), Adam with β1 = β2 = 0.95.
//!
//! Two additions for learning from few updates: per-sample discounts (for
//! n-step returns, r = Σ γ^k r_{t+k} and the discount γ^n), and DQfD's
//! large-margin loss on demonstration samples (Hester et al. 2018):
//! max_a [Q(s, a) + ℓ(a_E, a)] − Q(s, a_E) with ℓ = margin for a ≠ a_E.
//!
//! candle has no no-grad mode, so the two forward passes on s′ run on
//! networks built over *detached* copies of the weights: they build no
//! graph, and the backward pass covers only the online pass on s.

use crate::policy::qnet::{QModel, QNet, QNetConfig, QNetError};
use candle_core::{DType, Device, Tensor, D};
use candle_nn::VarBuilder;
use std::collections::BTreeMap;

pub use super::optim::{Adam, AdamConfig, AdamState};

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
    /// DQfD's margin ℓ for actions other than the demonstrated one (in
    /// reward units); only demonstration samples feel it.
    #[serde(default = "default_margin")]
    pub margin: f64,
    /// Weight λ of the large-margin loss beside the TD loss.
    #[serde(default)]
    pub margin_weight: f64,
    /// Actions within this many action-grid pixels of the demonstrated
    /// one (Chebyshev distance) are spared the margin as well. DQfD's
    /// loss (0) asks a convolutional network to rank the demonstrated
    /// pixel above its neighbours, which see nearly the same input.
    #[serde(default)]
    pub margin_radius: usize,
}

fn default_margin() -> f64 {
    0.8
}

impl DqnConfig {
    /// The optimiser's settings.
    pub fn adam(&self) -> AdamConfig {
        AdamConfig {
            learning_rate: self.learning_rate,
            beta1: self.beta1,
            beta2: self.beta2,
            epsilon: self.adam_epsilon,
        }
    }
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
            margin: default_margin(),
            margin_weight: 0.0,
            margin_radius: 0,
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
    /// Rewards (the n-step return for n-step samples), (B,) f32.
    pub rewards: Tensor,
    /// 1 where s′ ends the episode, else 0, (B,) f32.
    pub dones: Tensor,
    /// Overhead and goal maps of s′.
    pub m_next: Tensor,
    /// Object maps of s′.
    pub n_next: Tensor,
    /// The bootstrap's discount per sample, (B,) f32, in place of
    /// γ·(1 − done): γ^n·(1 − done) for n-step returns. `None`: γ·(1 − done).
    pub discounts: Option<Tensor>,
    /// 1 for demonstration samples (the large-margin loss applies), else
    /// 0, (B,) f32. `None`: no demonstrations.
    pub demo: Option<Tensor>,
}

/// What one update did.
#[derive(Clone, Debug, PartialEq)]
pub struct UpdateReport {
    /// The (weighted) mean Huber loss before the step.
    pub loss: f32,
    /// The mean large-margin loss over the demonstration samples (0 without any).
    pub margin_loss: f32,
    /// |Q(s, a) − y| per sample (for prioritised replay).
    pub td_errors: Vec<f32>,
}

/// DQfD's ℓ(a_E, a) for each sample (rows) and action (columns, a square
/// action grid of `actions` cells, row-major): `margin`, but 0 within
/// Chebyshev distance `radius` of the sample's demonstrated action.
pub fn margins(demonstrated: &[u32], actions: usize, margin: f32, radius: usize) -> Vec<f32> {
    let side = (actions as f64).sqrt().round() as usize;
    let mut ell = vec![margin; demonstrated.len() * actions];
    for (k, &act) in demonstrated.iter().enumerate() {
        let (ai, aj) = (act as usize / side, act as usize % side);
        for i in ai.saturating_sub(radius)..(ai + radius + 1).min(side) {
            for j in aj.saturating_sub(radius)..(aj + radius + 1).min(side) {
                ell[k * actions + i * side + j] = 0.0;
            }
        }
    }
    ell
}

/// The online network, its optimiser and the target network.
pub struct DqnLearner {
    config: DqnConfig,
    online: QModel,
    target: QNet,
    target_weights: BTreeMap<String, Tensor>,
    optimizer: Adam,
    updates: u64,
}

/// Copies of the variables of `model`, by name.
pub(crate) fn weights_of(model: &QModel) -> Result<BTreeMap<String, Tensor>, QNetError> {
    weights(model, true)
}

/// The variables of `model` as tensors: views sharing the storage the
/// optimiser updates in place, or (with `snapshot`) copies.
fn weights(model: &QModel, snapshot: bool) -> Result<BTreeMap<String, Tensor>, QNetError> {
    let data = model
        .varmap
        .data()
        .lock()
        .unwrap_or_else(|p| p.into_inner());
    let mut out = BTreeMap::new();
    for (k, v) in data.iter() {
        let t = v.as_tensor().detach();
        out.insert(k.clone(), if snapshot { t.copy()? } else { t });
    }
    Ok(out)
}

/// A network over fixed `weights`, with no graph and no gradient.
pub fn net_over(
    cfg: &QNetConfig,
    weights: &BTreeMap<String, Tensor>,
    device: &Device,
) -> Result<QNet, QNetError> {
    let map = weights
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    let vb = VarBuilder::from_tensors(map, DType::F32, device);
    QNet::new(cfg, vb)
}

impl DqnLearner {
    /// A learner over `online`; the target network starts as a copy of it.
    pub fn new(
        online: QModel,
        config: DqnConfig,
        device: &Device,
    ) -> Result<DqnLearner, QNetError> {
        let target_weights = weights(&online, true)?;
        let target = net_over(online.net.config(), &target_weights, device)?;
        let optimizer = Adam::new(&online, &config.adam())?;
        Ok(DqnLearner {
            config,
            online,
            target,
            target_weights,
            optimizer,
            updates: 0,
        })
    }

    /// The online model.
    pub fn online(&self) -> &QModel {
        &self.online
    }

    /// The learning settings.
    pub fn config(&self) -> &DqnConfig {
        &self.config
    }

    /// The network's configuration.
    pub fn net_config(&self) -> &QNetConfig {
        self.online.net.config()
    }

    /// Updates done so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// The learning rate in use.
    pub fn learning_rate(&self) -> f64 {
        self.optimizer.learning_rate
    }

    /// Sets the learning rate (the breakdown guard lowers it).
    pub fn set_learning_rate(&mut self, lr: f64) {
        self.optimizer.learning_rate = lr;
    }

    /// Copies the online weights into the target network.
    pub fn sync_target(&mut self, device: &Device) -> Result<(), QNetError> {
        self.target_weights = weights(&self.online, true)?;
        self.target = net_over(self.net_config(), &self.target_weights, device)?;
        Ok(())
    }

    /// A copy of the online weights (for collectors, and checkpoints).
    pub fn online_weights(&self) -> Result<BTreeMap<String, Tensor>, QNetError> {
        weights(&self.online, true)
    }

    /// The target network's weights.
    pub fn target_weights(&self) -> &BTreeMap<String, Tensor> {
        &self.target_weights
    }

    /// A copy of the optimiser's state.
    pub fn optimizer_state(&self) -> Result<AdamState, QNetError> {
        self.optimizer.state()
    }

    /// Restores everything a checkpoint holds: online and target weights,
    /// the optimiser's state and the update count.
    pub fn restore(
        &mut self,
        online: &BTreeMap<String, Tensor>,
        target: &BTreeMap<String, Tensor>,
        optimizer: &AdamState,
        updates: u64,
        device: &Device,
    ) -> Result<(), QNetError> {
        {
            let data = self
                .online
                .varmap
                .data()
                .lock()
                .unwrap_or_else(|p| p.into_inner());
            if data.len() != online.len() {
                return Err(QNetError::Config(format!(
                    "{} weight tensors given, the network has {}",
                    online.len(),
                    data.len()
                )));
            }
            for (name, var) in data.iter() {
                let t = online
                    .get(name)
                    .ok_or_else(|| QNetError::Config(format!("no weights for {name}")))?;
                if t.dims() != var.dims() {
                    return Err(QNetError::Config(format!(
                        "weights of {name} have shape {:?}, the network needs {:?}",
                        t.dims(),
                        var.dims()
                    )));
                }
                var.set(t)?;
            }
        }
        self.target = net_over(self.net_config(), target, device)?;
        self.target_weights = target.clone();
        self.optimizer.set_state(optimizer)?;
        self.updates = updates;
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
        let online_now = net_over(
            self.net_config(),
            &self::weights(&self.online, false)?,
            &device,
        )?;
        let best = online_now
            .forward(&batch.m_next, &batch.n_next)?
            .argmax_keepdim(D::Minus1)?;
        let q_next = self
            .target
            .forward(&batch.m_next, &batch.n_next)?
            .gather(&best, D::Minus1)?
            .squeeze(D::Minus1)?;
        let discount = match &batch.discounts {
            Some(d) => d.clone(),
            None => (1.0 - &batch.dones)?.affine(self.config.gamma, 0.0)?,
        };
        let y = (&batch.rewards + (q_next * discount)?)?.detach();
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
        let td_loss = match weights {
            Some(w) => (per_sample * w)?.mean_all()?,
            None => per_sample.mean_all()?,
        };
        let mut margin_loss_value = 0.0f32;
        let loss = match &batch.demo {
            Some(demo) if self.config.margin_weight > 0.0 => {
                let (b, a) = q.dims2()?;
                let acts: Vec<u32> = batch.actions.to_vec1()?;
                let ell = margins(
                    &acts,
                    a,
                    self.config.margin as f32,
                    self.config.margin_radius,
                );
                let ell = Tensor::from_vec(ell, (b, a), &device)?;
                let hinge = ((q + ell)?.max(D::Minus1)? - &q_sa)?;
                let n_demo: f32 = demo.sum_all()?.to_scalar()?;
                let margin = (hinge * demo)?
                    .sum_all()?
                    .affine(1.0 / n_demo.max(1.0) as f64, 0.0)?;
                margin_loss_value = margin.to_scalar()?;
                (&td_loss + margin.affine(self.config.margin_weight, 0.0)?)?
            }
            _ => td_loss.clone(),
        };
        let report = UpdateReport {
            loss: td_loss.to_scalar::<f32>()?,
            margin_loss: margin_loss_value,
            td_errors: abs.to_vec1::<f32>()?,
        };
        self.optimizer.backward_step(&loss)?;
        self.updates += 1;
        Ok(report)
    }
}
