//! The greedy policy of a Q-network, and the shipped one.

use super::model::QModel;
use super::{QNet, QNetError};
use crate::env::Observation;
use crate::policy::{check_map, resolution, Decision, Policy, PolicyError};
use candle_core::{Device, Tensor};
use std::path::Path;

/// The bytes of `models/cpu-v1.safetensors`, the shipped network
/// ([`QPolicy::learned`]; `models/README.md` has its training log).
pub const CPU_V1: &[u8] = include_bytes!("../../../models/cpu-v1.safetensors");

/// The greedy policy of a Q-network: the action of highest Q. Cloning
/// shares the weights.
#[derive(Clone, Debug)]
pub struct QPolicy {
    net: QNet,
    device: Device,
    name: String,
}

impl QPolicy {
    /// A greedy policy over `net` on `device`.
    pub fn new(net: QNet, device: Device) -> QPolicy {
        QPolicy {
            net,
            device,
            name: "q-network".into(),
        }
    }

    /// The same policy under another name (as tables print it).
    pub fn named(self, name: &str) -> QPolicy {
        QPolicy {
            name: name.into(),
            ..self
        }
    }

    /// The shipped learned policy (`models/cpu-v1.safetensors`, embedded
    /// in the library): the `cpu` preset's best network. Named "learned".
    pub fn learned() -> Result<QPolicy, QNetError> {
        let device = Device::Cpu;
        let model = QModel::from_bytes(
            CPU_V1,
            Path::new("<embedded models/cpu-v1.safetensors>"),
            None,
            &device,
        )?;
        Ok(QPolicy::new(model.net, device).named("learned"))
    }

    /// Loads a checkpoint (see [`QModel::load`]) on the CPU.
    pub fn load(path: &Path) -> Result<QPolicy, QNetError> {
        let device = Device::Cpu;
        Ok(QPolicy::new(QModel::load(path, None, &device)?.net, device))
    }

    /// The network.
    pub fn net(&self) -> &QNet {
        &self.net
    }
}

impl Policy for QPolicy {
    fn name(&self) -> &str {
        &self.name
    }

    fn decide(&mut self, full: &Observation) -> Result<Decision, PolicyError> {
        let cfg = self.net.config();
        let (o, k) = (cfg.overhead, cfg.object);
        let factor = resolution::factor_for(o, k)?;
        check_map(&full.overhead, "overhead", (o * factor, o * factor))?;
        check_map(&full.goal, "goal", (o * factor, o * factor))?;
        check_map(&full.object, "object", (k * factor, k * factor))?;
        let coarse;
        let obs = if factor == 1 {
            full
        } else {
            coarse = resolution::downsample(full, factor);
            &coarse
        };
        let (q, best) = self.q_values(obs).map_err(QNetError::from)?;
        let s = cfg.action_side();
        let (i, j) = (best / s, best % s);
        Ok(Decision {
            action: resolution::to_env_action(i, j, factor),
            values: Some(resolution::upsample_values(&q, s, factor)),
        })
    }
}

impl QPolicy {
    /// Q values of every action of the network's own grid, for maps already
    /// at the network's resolution, and the index of the highest (ties go to
    /// the first).
    pub fn q_values(&self, obs: &Observation) -> candle_core::Result<(Vec<f32>, usize)> {
        q_values(&self.net, obs, &self.device)
    }
}

/// Q values of every action of `net`'s own grid for maps already at its
/// resolution, and the index of the highest (ties go to the first).
pub fn q_values(
    net: &QNet,
    obs: &Observation,
    device: &Device,
) -> candle_core::Result<(Vec<f32>, usize)> {
    let cfg = net.config();
    let (o, k) = (cfg.overhead, cfg.object);
    let mut m: Vec<f32> = obs.overhead.iter().copied().collect();
    m.extend(obs.goal.iter().copied());
    let m = Tensor::from_vec(m, (1, 2, o, o), device)?;
    let n = Tensor::from_vec(
        obs.object.iter().copied().collect::<Vec<f32>>(),
        (1, 1, k, k),
        device,
    )?;
    let q: Vec<f32> = net.forward(&m, &n)?.flatten_all()?.to_vec1()?;
    let best = argmax(&q);
    Ok((q, best))
}

/// Index of the largest value (the first among equals; 0 for an empty slice).
pub fn argmax(q: &[f32]) -> usize {
    q.iter()
        .enumerate()
        .fold(
            (0, f32::NEG_INFINITY),
            |b, (i, &v)| if v > b.1 { (i, v) } else { b },
        )
        .0
}
