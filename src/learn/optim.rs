//! The optimiser DQN and imitation share: Adam with bias correction over a
//! network's named variables, its state (step and moments) kept for the
//! checkpoints of both.

use crate::policy::qnet::{QModel, QNetError};
use candle_core::{Tensor, Var};
use std::collections::BTreeMap;

/// Adam's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdamConfig {
    /// Learning rate.
    pub learning_rate: f64,
    /// First moment's decay.
    pub beta1: f64,
    /// Second moment's decay.
    pub beta2: f64,
    /// Added to the second moment's square root.
    pub epsilon: f64,
}

impl Default for AdamConfig {
    /// The DQN's defaults (the thesis's: β1 = β2 = 0.95, ε = 0.01 / 32) at
    /// its learning rate 6.25e-5.
    fn default() -> Self {
        AdamConfig {
            learning_rate: 6.25e-5,
            beta1: 0.95,
            beta2: 0.95,
            epsilon: 0.01 / 32.0,
        }
    }
}

/// Adam (with bias correction) over named variables, its moments kept so
/// that a checkpoint can hold them. candle's `AdamW` keeps its state private.
pub struct Adam {
    vars: Vec<(String, Var, Var, Var)>,
    step: u64,
    /// Learning rate (may be lowered by the breakdown guard).
    pub learning_rate: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
}

/// Adam's state: the step count and each variable's first and second
/// moments, by name.
#[derive(Clone, Debug)]
pub struct AdamState {
    /// Steps taken.
    pub step: u64,
    /// (first moment, second moment) per variable name.
    pub moments: BTreeMap<String, (Tensor, Tensor)>,
}

impl Adam {
    pub(crate) fn new(model: &QModel, config: &AdamConfig) -> Result<Adam, QNetError> {
        let data = model
            .varmap
            .data()
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        let mut vars = Vec::new();
        let mut names: Vec<&String> = data.keys().collect();
        names.sort();
        for name in names {
            let v = &data[name];
            let m = Var::zeros(v.shape(), v.dtype(), v.device())?;
            let s = Var::zeros(v.shape(), v.dtype(), v.device())?;
            vars.push((name.clone(), v.clone(), m, s));
        }
        Ok(Adam {
            vars,
            step: 0,
            learning_rate: config.learning_rate,
            beta1: config.beta1,
            beta2: config.beta2,
            eps: config.epsilon,
        })
    }

    pub(crate) fn backward_step(&mut self, loss: &Tensor) -> Result<(), QNetError> {
        let grads = loss.backward()?;
        self.step += 1;
        let t = self.step.min(i32::MAX as u64) as i32;
        let scale_m = 1.0 / (1.0 - self.beta1.powi(t));
        let scale_v = 1.0 / (1.0 - self.beta2.powi(t));
        for (_, theta, m, v) in &self.vars {
            if let Some(g) = grads.get(theta) {
                let next_m = ((m.as_tensor() * self.beta1)? + (g * (1.0 - self.beta1))?)?;
                let next_v = ((v.as_tensor() * self.beta2)? + (g.sqr()? * (1.0 - self.beta2))?)?;
                let step = ((&next_m * scale_m)? / ((&next_v * scale_v)?.sqrt()? + self.eps)?)?;
                let next_theta = (theta.as_tensor() - (step * self.learning_rate)?)?;
                m.set(&next_m)?;
                v.set(&next_v)?;
                theta.set(&next_theta)?;
            }
        }
        Ok(())
    }

    /// A copy of the state.
    pub fn state(&self) -> Result<AdamState, QNetError> {
        let mut moments = BTreeMap::new();
        for (name, _, m, v) in &self.vars {
            moments.insert(name.clone(), (m.as_tensor().copy()?, v.as_tensor().copy()?));
        }
        Ok(AdamState {
            step: self.step,
            moments,
        })
    }

    /// Restores a state taken from an optimiser of the same network.
    pub fn set_state(&mut self, state: &AdamState) -> Result<(), QNetError> {
        for (name, _, m, v) in &self.vars {
            let (sm, sv) = state.moments.get(name).ok_or_else(|| {
                QNetError::Config(format!("optimiser state has no moments for {name}"))
            })?;
            if sm.dims() != m.dims() || sv.dims() != v.dims() {
                return Err(QNetError::Config(format!(
                    "optimiser moments of {name} have shape {:?}, the network needs {:?}",
                    sm.dims(),
                    m.dims()
                )));
            }
            m.set(sm)?;
            v.set(sv)?;
        }
        if state.moments.len() != self.vars.len() {
            return Err(QNetError::Config(format!(
                "optimiser state has {} moments, the network {} variables",
                state.moments.len(),
                self.vars.len()
            )));
        }
        self.step = state.step;
        Ok(())
    }
}
