//! The labelled examples, their batches (mirror images included) and the
//! three losses of [`super::imitate`].

use super::config::ImitateConfig;
use crate::learn::error::TrainError;
use crate::learn::labels::{read_all, LabeledState, Shard};
use crate::policy::qnet::{flip_action, flip_map, yaw_objects, QNet, QNetConfig};
use crate::policy::resolution::{downsample, factor_for};
use candle_core::{Device, Tensor, D};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// One labelled state as the network learns it.
#[derive(Clone, Debug)]
pub struct Example {
    /// The state and its labels.
    pub state: LabeledState,
    /// The teacher's choice among the network's actions.
    pub choice: u32,
    /// (network action, its score less the teacher's, teacher's
    /// probability) of each usable candidate, one per action.
    pub candidates: Vec<(u32, f32, f32)>,
    /// The entropy of the teacher's probabilities (the cross-entropy's floor).
    pub entropy: f32,
    /// The value target ([`ImitateConfig::value_steps`]).
    pub value: f32,
}

/// The examples of label folders, for a network of `cfg`.
pub struct Examples {
    /// Every usable state.
    pub examples: Vec<Example>,
    /// States with no candidate at the network's yaws (left out).
    pub skipped: usize,
    /// The teacher of the first label folder.
    pub teacher: crate::plan::LookaheadConfig,
}

impl Examples {
    /// Reads every shard of `dirs` (each with its manifest) and makes the
    /// examples for the network and targets of `config`.
    pub fn read(dirs: &[PathBuf], config: &ImitateConfig) -> Result<Examples, TrainError> {
        let mut shards = Vec::new();
        let mut teacher = None;
        for d in dirs {
            let (manifest, mut s) = read_all(d)?;
            teacher.get_or_insert(manifest.settings.planner.clone());
            let w = (
                manifest.settings.planner.iou_weight,
                manifest.settings.planner.ad_weight,
            );
            shards.extend(s.drain(..).map(|s| (s, manifest.settings.planner.yaws, w)));
        }
        let mut out = Examples {
            examples: Vec::new(),
            skipped: 0,
            teacher: teacher.unwrap_or_default(),
        };
        for (shard, teacher_yaws, weights) in shards {
            out.add(shard, teacher_yaws, weights, config)?;
        }
        Ok(out)
    }

    /// Adds one episode's states.
    pub fn add(
        &mut self,
        shard: Shard,
        teacher_yaws: usize,
        weights: (f64, f64),
        config: &ImitateConfig,
    ) -> Result<(), TrainError> {
        let (cfg, temperature) = (&config.net, config.temperature);
        let factor = factor_for(cfg.overhead, cfg.object)?;
        let s = cfg.action_side();
        let targets = value_targets(&shard.states, weights, config.value_steps);
        for (st, g) in shard.states.into_iter().zip(targets) {
            // The candidates at the network's yaws, as its actions; of two
            // that fall on one coarse action, the better.
            let mut usable = BTreeMap::<u32, f32>::new();
            for c in st.candidates.iter().filter(|c| c.score.is_finite()) {
                let k = c.yaw_index as usize * cfg.yaws;
                if !k.is_multiple_of(teacher_yaws) {
                    continue;
                }
                let (i, j) = (c.action as usize / 97, c.action as usize % 97);
                let a = (k / teacher_yaws) * s * s
                    + (i / factor).min(s - 1) * s
                    + (j / factor).min(s - 1);
                let e = usable.entry(a as u32).or_insert(f32::NEG_INFINITY);
                *e = e.max(c.score);
            }
            let Some((&choice, &best)) =
                usable
                    .iter()
                    .fold(None, |b: Option<(&u32, &f32)>, c| match b {
                        Some(b) if b.1 >= c.1 => Some(b),
                        _ => Some(c),
                    })
            else {
                self.skipped += 1;
                continue;
            };
            let weights: Vec<f64> = usable
                .values()
                .map(|&sc| ((sc - best) as f64 / temperature).exp())
                .collect();
            let total: f64 = weights.iter().sum();
            let entropy = weights
                .iter()
                .map(|w| w / total)
                .filter(|&p| p > 0.0)
                .map(|p| -p * p.ln())
                .sum::<f64>() as f32;
            let candidates = usable
                .iter()
                .zip(&weights)
                .map(|((&a, &sc), &w)| (a, sc - best, (w / total) as f32))
                .collect();
            self.examples.push(Example {
                state: st,
                choice,
                candidates,
                entropy,
                value: g,
            });
        }
        Ok(())
    }
}

/// The value targets of an episode's states, in order
/// ([`ImitateConfig::value_steps`]), with the score S = iou_w·IoU + ad_w·AD
/// of the state after each step. Before the first placement S is ad_w (no
/// rock placed, none moved); the planner never asks V of that state.
pub fn value_targets(
    states: &[LabeledState],
    (iou_w, ad_w): (f64, f64),
    steps: Option<usize>,
) -> Vec<f32> {
    let after: Vec<f64> = states
        .iter()
        .map(|st| iou_w * st.iou_after as f64 + ad_w * st.ad_after as f64)
        .collect();
    let Some(last) = after.last().copied() else {
        return Vec::new();
    };
    (0..states.len())
        .map(|t| match steps {
            None => last as f32,
            Some(k) => {
                let before = if t == 0 { ad_w } else { after[t - 1] };
                (after[(t + k - 1).min(after.len() - 1)] - before) as f32
            }
        })
        .collect()
}

/// A minibatch's tensors.
pub struct ImitationBatch {
    /// (B, 2, H, H) overhead and goal.
    pub m: Tensor,
    /// (B, yaws, h, h) object maps at the network's yaws.
    pub n: Tensor,
    /// (B,) the teacher's choices.
    pub choice: Tensor,
    /// (B, C) candidate actions (padded with 0).
    pub cand_actions: Tensor,
    /// (B, C) their targets: score less the teacher's.
    pub cand_targets: Tensor,
    /// (B, C) 1 for a candidate, 0 for padding.
    pub cand_mask: Tensor,
    /// (B, C) the teacher's probabilities (0 for padding).
    pub cand_probs: Tensor,
    /// The mean entropy of the teacher's probabilities.
    pub entropy: f64,
    /// (B, 1) value targets.
    pub value: Tensor,
}

/// The batch of `picked` examples for a network of `cfg`.
pub fn batch(
    examples: &[&Example],
    cfg: &QNetConfig,
    device: &Device,
) -> Result<ImitationBatch, TrainError> {
    batch_of_images(examples, &vec![(false, false); examples.len()], cfg, device)
}

/// [`batch`] with each example as its image `images[r]` (flip rows, flip
/// columns; [`ImitateConfig::mirrors`]): its maps flipped at the network's
/// resolution and its actions flipped on the network's grid.
pub fn batch_of_images(
    examples: &[&Example],
    images: &[(bool, bool)],
    cfg: &QNetConfig,
    device: &Device,
) -> Result<ImitationBatch, TrainError> {
    let factor = factor_for(cfg.overhead, cfg.object)?;
    let (o, k, y, s) = (cfg.overhead, cfg.object, cfg.yaws, cfg.action_side());
    let b = examples.len();
    if images.len() != b {
        return Err(TrainError::Config(crate::learn::ConfigError::Invalid(
            "one image per example",
        )));
    }
    let parts: Vec<(Vec<f32>, Vec<f32>)> = examples
        .par_iter()
        .zip(images)
        .map(|(e, &image)| {
            let full = e.state.observation();
            let objects = yaw_objects(&full.object, y, factor);
            let coarse = downsample(&full, factor);
            let mut m: Vec<f32> = flip_map(&coarse.overhead, image).iter().copied().collect();
            m.extend(flip_map(&coarse.goal, image).iter().copied());
            let n: Vec<f32> = objects
                .iter()
                .flat_map(|x| flip_map(x, image).into_iter())
                .collect();
            (m, n)
        })
        .collect();
    let mirrored = |a: u32, image| flip_action(a as usize, s, image) as u32;
    let c = examples
        .iter()
        .map(|e| e.candidates.len())
        .max()
        .unwrap_or(0)
        .max(1);
    let (mut acts, mut targets) = (vec![0u32; b * c], vec![0f32; b * c]);
    let (mut mask, mut probs) = (vec![0f32; b * c], vec![0f32; b * c]);
    for (r, e) in examples.iter().enumerate() {
        for (q, &(a, t, p)) in e.candidates.iter().enumerate() {
            acts[r * c + q] = mirrored(a, images[r]);
            targets[r * c + q] = t;
            mask[r * c + q] = 1.0;
            probs[r * c + q] = p;
        }
    }
    let entropy = examples.iter().map(|e| e.entropy as f64).sum::<f64>() / b.max(1) as f64;
    let (ms, ns): (Vec<Vec<f32>>, Vec<Vec<f32>>) = parts.into_iter().unzip();
    Ok(ImitationBatch {
        m: Tensor::from_vec(ms.concat(), (b, 2, o, o), device)?,
        n: Tensor::from_vec(ns.concat(), (b, y, k, k), device)?,
        choice: Tensor::from_vec(
            examples
                .iter()
                .zip(images)
                .map(|(e, &image)| mirrored(e.choice, image))
                .collect::<Vec<_>>(),
            b,
            device,
        )?,
        cand_actions: Tensor::from_vec(acts, (b, c), device)?,
        cand_targets: Tensor::from_vec(targets, (b, c), device)?,
        cand_mask: Tensor::from_vec(mask, (b, c), device)?,
        cand_probs: Tensor::from_vec(probs, (b, c), device)?,
        entropy,
        value: Tensor::from_vec(
            examples.iter().map(|e| e.value).collect::<Vec<_>>(),
            (b, 1),
            device,
        )?,
    })
}

/// The three losses of a batch (means over the batch).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Losses {
    /// KL divergence of the network's softmax(Q / τ) from the teacher's
    /// preference (the cross-entropy less its floor).
    pub choice: f64,
    /// Mean squared error of the candidates' Q less the teacher's.
    pub score: f64,
    /// KL divergence of the network's softmax(Q / τ) over the candidates
    /// alone from the teacher's preference.
    pub rank: f64,
    /// Mean squared error of V.
    pub value: f64,
    /// Share of the batch whose greedy action is the teacher's choice.
    pub agreement: f64,
}

impl Losses {
    /// Adds `other`'s parts to these (a running sum between log rows).
    pub fn add(&mut self, other: &Losses) {
        self.choice += other.choice;
        self.score += other.score;
        self.rank += other.rank;
        self.value += other.value;
        self.agreement += other.agreement;
    }

    /// These sums over `n` batches as means (n = 0 counts as 1).
    pub fn mean(&self, n: usize) -> Losses {
        let n = n.max(1) as f64;
        Losses {
            choice: self.choice / n,
            score: self.score / n,
            rank: self.rank / n,
            value: self.value / n,
            agreement: self.agreement / n,
        }
    }
}

/// The weighted loss of `net` on `batch` (a graph to differentiate) and
/// its parts.
pub fn loss(
    net: &QNet,
    cfg: &ImitateConfig,
    batch: &ImitationBatch,
) -> Result<(Tensor, Losses), TrainError> {
    let out = net.forward_parts(&batch.m, &batch.n)?;
    let logits = out.q.affine(1.0 / cfg.temperature, 0.0)?;
    let logp = candle_nn::ops::log_softmax(&logits, D::Minus1)?;
    let b = batch.choice.dim(0)? as f64;
    let ce = (logp.gather(&batch.cand_actions, D::Minus1)? * &batch.cand_probs)?
        .sum_all()?
        .affine(-1.0 / b, 0.0)?;
    let q_t = out
        .q
        .gather(&batch.choice.unsqueeze(D::Minus1)?, D::Minus1)?;
    let q_c = out
        .q
        .gather(&batch.cand_actions, D::Minus1)?
        .broadcast_sub(&q_t)?;
    // The candidates' own softmax: padding masked out of it.
    let masked =
        (q_c.affine(1.0 / cfg.temperature, 0.0)? + (&batch.cand_mask - 1.0)?.affine(1e9, 0.0)?)?;
    let rank = (candle_nn::ops::log_softmax(&masked, D::Minus1)? * &batch.cand_probs)?
        .sum_all()?
        .affine(-1.0 / b, 0.0)?;
    let count = batch.cand_mask.sum_all()?.to_scalar::<f32>()?.max(1.0) as f64;
    let score = ((q_c - &batch.cand_targets)?.sqr()? * &batch.cand_mask)?
        .sum_all()?
        .affine(1.0 / count, 0.0)?;
    let value = (&out.value - &batch.value)?.sqr()?.mean_all()?;
    let total = (((ce.affine(cfg.choice_weight, 0.0)?
        + score.affine(cfg.score_weight, 0.0)?)?
        + rank.affine(cfg.rank_weight, 0.0)?)?
        + value.affine(cfg.value_weight, 0.0)?)?;
    let greedy: Vec<u32> = out.q.argmax(D::Minus1)?.to_vec1()?;
    let wanted: Vec<u32> = batch.choice.to_vec1()?;
    let agree = greedy.iter().zip(&wanted).filter(|(a, b)| a == b).count();
    let parts = Losses {
        choice: ce.to_scalar::<f32>()? as f64 - batch.entropy,
        score: score.to_scalar::<f32>()? as f64,
        rank: rank.to_scalar::<f32>()? as f64 - batch.entropy,
        value: value.to_scalar::<f32>()? as f64,
        agreement: agree as f64 / wanted.len().max(1) as f64,
    };
    Ok((total, parts))
}
