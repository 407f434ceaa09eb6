//! Learning from the teacher: a network trained on the planner's labels
//! ([`super::labels`]), read top to bottom like CleanRL's single-file loops.
//!
//! Each labelled state gives three targets:
//! - the teacher's preference among all (yaw, i, j): the cross-entropy of
//!   softmax(Q / τ) against softmax(score / τ) over the simulated
//!   candidates (0 elsewhere; [`ImitateConfig::choice_weight`], τ =
//!   [`ImitateConfig::temperature`]), reported as its KL divergence. Unlike a
//!   one-hot target on the teacher's choice, it asks of Q the same gaps
//!   between candidates as the regression below, so both can be met at once;
//! - every simulated candidate's outcome: Q(s, a_c) − Q(s, a_teacher)
//!   regressed on score_c − score_teacher ([`ImitateConfig::score_weight`]).
//!   Only differences within a state are asked of Q: its level belongs to
//!   the dueling value, whose mean over all actions the other two targets
//!   would otherwise pull apart;
//! - the state's value: V(s) regressed on G(s), the final IoU_T + w·AD_T of
//!   the episode it was visited in, with the teacher's score weights, or on
//!   what the next K placements add ([`ImitateConfig::value_weight`],
//!   [`ImitateConfig::value_steps`]). The planner adds this value of the
//!   state a candidate leaves to its score ([`crate::plan::Lookahead`]).
//!
//! A network of n yaws learns from the candidates at yaws it scores (the
//! teacher's yaw 2πk/n_t is the network's when k·n / n_t is whole), its
//! teacher being the best of those: with n = 1, the best unrotated
//! candidate. A coarse network (factor f) takes a candidate's action (i, j)
//! as its own (i / f, j / f).
//!
//! The loop: sample a batch uniformly, one Adam step, and every
//! `eval_every` updates an evaluation of the greedy policy (exact physics),
//! a log row, a checkpoint (weights, Adam's moments, counters and the
//! sampling stream, atomically) and `best.safetensors` when it is the best
//! so far. `--resume` continues from the latest checkpoint bit for bit.

use super::checkpoint::{read_groups, write_groups, RngState};
use super::dqn::{weights_of, Adam, AdamState, DqnConfig};
use super::error::TrainError;
use super::labels::{read_all, LabeledState, Shard};
use super::StoreError;
use crate::env::EnvConfig;
use crate::plan::{EvalOptions, PolicySource};
use crate::policy::qnet::{flip_action, flip_map, yaw_objects, QModel, QNet, QNetConfig, QPolicy};
use crate::policy::resolution::{downsample, factor_for};
use crate::policy::Policy;
use candle_core::{Device, Tensor, D};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The file format of an imitation checkpoint.
pub const FORMAT: &str = "drystack-imitate-1";
const CONFIG_KEY: &str = "drystack.imitate.config";
const STATE_KEY: &str = "drystack.imitate.state";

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
    /// choosing among proposals ([`QPolicy::among_proposals`]) asks of it.
    #[serde(default)]
    pub rank_weight: f64,
    /// Weight of the value's regression (0: off).
    pub value_weight: f64,
    /// What V(s) regresses on ([`value_targets`]): `None`, the episode's
    /// final score G = IoU_T + w·AD_T; `Some(K)`, what the next K
    /// placements add to the score from s on, S_{t+K} − S_t (truncated at
    /// the episode's end), so that a planner adding V (weight 1) to a
    /// candidate's score S_t predicts S_{t+K}.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value_steps: Option<usize>,
    /// The evaluations' policy: the greedy choice among cross-correlation's
    /// k best positions at each yaw ([`QPolicy::among_proposals`]), or over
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
                ..super::TrainConfig::cpu().net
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
        let bad = |m| Err(TrainError::Config(super::ConfigError::Invalid(m)));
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
        return Err(TrainError::Config(super::ConfigError::Invalid(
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

/// A run's counters, in every checkpoint.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImitateState {
    /// Updates done.
    pub updates: u64,
    /// Training wall time so far (every resumed run together), s.
    pub wall_s: f64,
    /// The sampling stream.
    pub rng: RngState,
    /// Best evaluation score so far (IoU_30 + 0.3·AD_30).
    pub best_score: Option<f64>,
}

/// One row of the run's `log.csv`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ImitateRow {
    /// Updates done.
    pub update: u64,
    /// Training wall time, s.
    pub wall_s: f64,
    /// Mean losses since the previous row.
    pub losses: Losses,
    /// The evaluation's IoU_30.
    pub eval_iou: f64,
    /// Its AD_30.
    pub eval_ad: f64,
    /// Its median decision time, s.
    pub decision_s: f64,
}

impl ImitateRow {
    /// The CSV header.
    pub const HEADER: &'static str =
        "update,wall_s,choice_loss,score_loss,value_loss,agreement,eval_iou,eval_ad,decision_s,rank_loss";

    fn csv(&self) -> String {
        format!(
            "{},{:.1},{:.5},{:.6},{:.6},{:.4},{:.4},{:.4},{:.5},{:.5}",
            self.update,
            self.wall_s,
            self.losses.choice,
            self.losses.score,
            self.losses.value,
            self.losses.agreement,
            self.eval_iou,
            self.eval_ad,
            self.decision_s,
            self.losses.rank
        )
    }
}

/// How long and from where a run goes.
#[derive(Clone, Debug)]
pub struct ImitateOptions {
    /// The run's folder.
    pub out: PathBuf,
    /// The label folders it learns from.
    pub labels: Vec<PathBuf>,
    /// Stop at this many updates in all.
    pub updates: u64,
    /// Stop after this many seconds of this run's wall time (not counting resumed runs before it).
    pub seconds: Option<f64>,
    /// Continue from the latest checkpoint in `out/checkpoints`.
    pub resume: bool,
    /// Start a new run from these weights (a network file) instead of a
    /// fresh initialisation (DAgger's next round).
    pub init: Option<PathBuf>,
    /// Worker threads of the evaluations (None: all).
    pub threads: Option<usize>,
}

/// What a run reports as it goes.
pub trait ImitateObserver {
    /// The examples were read.
    fn examples(&self, _n: usize, _skipped: usize) {}
    /// An update was done.
    fn update(&self, _updates: u64, _losses: &Losses) {}
    /// A row was logged.
    fn row(&self, _row: &ImitateRow) {}
    /// A baseline is being measured on the evaluation episodes.
    fn measuring(&self, _name: &str) {}
}

impl ImitateObserver for () {}

/// The checkpoint file of update `u`.
pub fn checkpoint_path(out: &Path, u: u64) -> PathBuf {
    out.join("checkpoints")
        .join(super::checkpoint::file_name(u))
}

/// Trains per `config` (or the checkpoint's settings when resuming) and
/// returns the final counters.
pub fn imitate(
    config: &ImitateConfig,
    opts: &ImitateOptions,
    observer: &dyn ImitateObserver,
) -> Result<ImitateState, TrainError> {
    let device = Device::Cpu;
    let ckpt_dir = opts.out.join("checkpoints");
    std::fs::create_dir_all(&ckpt_dir).map_err(|source| TrainError::CreateDir {
        path: ckpt_dir.clone(),
        source,
    })?;
    // Start: a checkpoint, given weights, or a fresh network.
    let latest = super::checkpoint::list(&ckpt_dir).pop();
    let (config, model, adam_state, mut state) = match (&latest, opts.resume) {
        (Some((_, path)), true) => {
            let (config, model, adam, state) = load_checkpoint(path, &device)?;
            (config, model, Some(adam), state)
        }
        (None, true) => return Err(TrainError::NoCheckpoint(ckpt_dir)),
        (Some(_), false) => return Err(TrainError::CheckpointsExist(ckpt_dir)),
        (None, false) => {
            config.validate()?;
            let model = QModel::new(&config.net, config.seed, &device)?;
            if let Some(init) = &opts.init {
                let from = QModel::load(init, Some(&config.net), &device)?;
                copy_weights(&from, &model)?;
            }
            let rng = ChaCha8Rng::seed_from_u64(config.seed ^ 0x696D_6974);
            let state = ImitateState {
                updates: 0,
                wall_s: 0.0,
                rng: RngState::new(rng.get_seed(), rng.get_word_pos()),
                best_score: None,
            };
            (config.clone(), model, None, state)
        }
    };
    super::write_json(&opts.out.join("config.json"), &config)?;
    let data = Examples::read(&opts.labels, &config)?;
    if data.examples.is_empty() {
        return Err(TrainError::Config(super::ConfigError::Invalid(
            "the label folders hold no usable state",
        )));
    }
    observer.examples(data.examples.len(), data.skipped);
    let env = EnvConfig::default();
    baselines(
        &opts.out,
        &env,
        &config,
        &data.teacher,
        opts.threads,
        observer,
    )?;
    let mut adam = Adam::new(
        &model,
        &DqnConfig {
            learning_rate: config.learning_rate,
            ..DqnConfig::default()
        },
    )?;
    if let Some(s) = &adam_state {
        adam.set_state(s)?;
    }
    let (seed, pos) = state.rng.parts()?;
    let mut rng = ChaCha8Rng::from_seed(seed);
    rng.set_word_pos(pos);
    // The log keeps the rows up to the checkpoint resumed from.
    let log = opts.out.join("log.csv");
    truncate_log(&log, state.updates)?;
    let started = Instant::now();
    let wall0 = state.wall_s;
    let mut sums = Losses::default();
    let mut since = 0usize;
    let mut saved_at = state.updates;
    while state.updates < opts.updates {
        if opts
            .seconds
            .is_some_and(|s| started.elapsed().as_secs_f64() >= s)
        {
            break;
        }
        let picked: Vec<&Example> = (0..config.batch)
            .map(|_| &data.examples[rng.random_range(0..data.examples.len())])
            .collect();
        let images = draw_images(&mut rng, picked.len(), config.mirrors);
        let b = batch_of_images(&picked, &images, &config.net, &device)?;
        let (total, parts) = loss(&model.net, &config, &b)?;
        if !parts.choice.is_finite() || !parts.score.is_finite() || !parts.value.is_finite() {
            return Err(TrainError::Diverged {
                update: state.updates,
            });
        }
        adam.backward_step(&total)?;
        state.updates += 1;
        observer.update(state.updates, &parts);
        sums.choice += parts.choice;
        sums.score += parts.score;
        sums.rank += parts.rank;
        sums.value += parts.value;
        sums.agreement += parts.agreement;
        since += 1;
        if state.updates % config.eval_every == 0 || state.updates == opts.updates {
            state.wall_s = wall0 + started.elapsed().as_secs_f64();
            let n = since.max(1) as f64;
            let mean = Losses {
                choice: sums.choice / n,
                score: sums.score / n,
                rank: sums.rank / n,
                value: sums.value / n,
                agreement: sums.agreement / n,
            };
            let (iou, ad, decision_s) = evaluate(&model, &env, &config, opts.threads)?;
            let row = ImitateRow {
                update: state.updates,
                wall_s: state.wall_s,
                losses: mean,
                eval_iou: iou,
                eval_ad: ad,
                decision_s,
            };
            super::log::append(&log, &row.csv())?;
            observer.row(&row);
            let score = iou + 0.3 * ad;
            if state.best_score.is_none_or(|b| score > b) {
                state.best_score = Some(score);
                model.save(&opts.out.join("best.safetensors"))?;
            }
            state.rng = RngState::new(rng.get_seed(), rng.get_word_pos());
            keep(&opts.out, &config, &model, &adam, &state)?;
            saved_at = state.updates;
            sums = Losses::default();
            since = 0;
        }
    }
    state.wall_s = wall0 + started.elapsed().as_secs_f64();
    if state.updates != saved_at {
        // Out of time between evaluations: keep the updates since the last
        // checkpoint (a resumed run goes on from here; the next row's mean
        // losses then cover only the updates after it).
        state.rng = RngState::new(rng.get_seed(), rng.get_word_pos());
        keep(&opts.out, &config, &model, &adam, &state)?;
    }
    Ok(state)
}

/// The image of each of `n` picked examples ([`ImitateConfig::mirrors`]):
/// one of the four drawn uniformly from `rng`, or the scene itself (no draw).
fn draw_images(rng: &mut ChaCha8Rng, n: usize, mirrors: bool) -> Vec<(bool, bool)> {
    if !mirrors {
        return vec![(false, false); n];
    }
    (0..n)
        .map(|_| {
            let r = rng.random_range(0..4u8);
            (r & 1 == 1, r & 2 == 2)
        })
        .collect()
}

/// Writes `last.safetensors` and the checkpoint of `state`, and removes
/// the checkpoints beyond the newest `keep_checkpoints`.
fn keep(
    out: &Path,
    config: &ImitateConfig,
    model: &QModel,
    adam: &Adam,
    state: &ImitateState,
) -> Result<(), TrainError> {
    model.save(&out.join("last.safetensors"))?;
    save_checkpoint(
        &checkpoint_path(out, state.updates),
        config,
        model,
        &adam.state()?,
        state,
    )?;
    prune(&out.join("checkpoints"), config.keep_checkpoints);
    Ok(())
}

/// The teacher's and cross-correlation's IoU_30 and AD_30 on the run's
/// evaluation episodes, measured once per run (`baselines.json`), for the
/// learning curve.
fn baselines(
    out: &Path,
    env: &EnvConfig,
    config: &ImitateConfig,
    teacher: &crate::plan::LookaheadConfig,
    threads: Option<usize>,
    observer: &dyn ImitateObserver,
) -> Result<Vec<super::log::EvalResult>, TrainError> {
    let path = out.join("baselines.json");
    if let Some(saved) = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
    {
        return Ok(saved);
    }
    let opts = EvalOptions {
        episodes: config.eval_episodes,
        seed: config.eval_seed,
        threads,
    };
    let cc = crate::policy::BaselineKind::CrossCorrelation;
    let make = |s: u64| Ok(Box::new(crate::policy::Baseline::new(cc, s)) as Box<dyn Policy>);
    let sources = [
        PolicySource::Policy {
            name: cc.name().into(),
            make: &make,
        },
        PolicySource::Planner {
            name: crate::policy::PolicyName::Lookahead.name().into(),
            config: teacher.clone(),
        },
    ];
    let mut results = Vec::new();
    for source in &sources {
        observer.measuring(source.name());
        let e = crate::plan::evaluate(env, source, opts, &())?;
        results.push(super::log::EvalResult::of(&e));
    }
    results[1].policy = "teacher (lookahead)".into();
    super::write_json(&path, &results)?;
    Ok(results)
}

/// The greedy policy's IoU_30, AD_30 and median decision time (s) on the
/// run's evaluation episodes.
fn evaluate(
    model: &QModel,
    env: &EnvConfig,
    config: &ImitateConfig,
    threads: Option<usize>,
) -> Result<(f64, f64, f64), TrainError> {
    let net = super::dqn::net_over(&config.net, &weights_of(model)?, &Device::Cpu)?;
    let policy = QPolicy::new(net, Device::Cpu).among_proposals(config.among_proposals);
    let make = |_s: u64| Ok(Box::new(policy.clone()) as Box<dyn Policy>);
    let source = PolicySource::Policy {
        name: "imitation".into(),
        make: &make,
    };
    let e = crate::plan::evaluate(
        env,
        &source,
        EvalOptions {
            episodes: config.eval_episodes,
            seed: config.eval_seed,
            threads,
        },
        &(),
    )?;
    let r = e.report();
    let median = r.decision_s.map_or(0.0, |d| d.median);
    Ok((r.iou.mean, r.ad.mean, median))
}

/// Copies every weight of `from` into `to` (networks of the same sizes).
fn copy_weights(from: &QModel, to: &QModel) -> Result<(), TrainError> {
    let src = from.varmap.data().lock().unwrap_or_else(|p| p.into_inner());
    let dst = to.varmap.data().lock().unwrap_or_else(|p| p.into_inner());
    for (k, v) in dst.iter() {
        let s = src.get(k).ok_or_else(|| {
            TrainError::Network(crate::policy::qnet::QNetError::Config(format!(
                "the initial weights have no {k}"
            )))
        })?;
        v.set(s.as_tensor())?;
    }
    Ok(())
}

fn save_checkpoint(
    path: &Path,
    config: &ImitateConfig,
    model: &QModel,
    adam: &AdamState,
    state: &ImitateState,
) -> Result<(), StoreError> {
    let bad = |e: serde_json::Error| StoreError::invalid(path, e);
    let w = weights_of(model).map_err(|e| StoreError::invalid(path, e))?;
    let (m, v) = adam.split();
    let meta = std::collections::HashMap::from([
        (
            CONFIG_KEY.to_string(),
            serde_json::to_string(config).map_err(bad)?,
        ),
        (
            STATE_KEY.to_string(),
            serde_json::to_string(&serde_json::json!({ "state": state, "adam_step": adam.step }))
                .map_err(bad)?,
        ),
    ]);
    write_groups(
        path,
        FORMAT,
        &[("online.", &w), ("adam.m.", &m), ("adam.v.", &v)],
        meta,
    )
}

/// Reads a checkpoint of `save_checkpoint`.
pub fn load_checkpoint(
    path: &Path,
    device: &Device,
) -> Result<(ImitateConfig, QModel, AdamState, ImitateState), TrainError> {
    let bad = |m: String| StoreError::invalid(path, m);
    let (meta, groups) = read_groups(
        path,
        device,
        FORMAT,
        "a drystack imitation checkpoint",
        &["online.", "adam.m.", "adam.v."],
    )?;
    let config: ImitateConfig = serde_json::from_str(
        meta.get(CONFIG_KEY)
            .ok_or_else(|| bad("no settings".into()))?,
    )
    .map_err(|e| bad(format!("bad settings: {e}")))?;
    let raw: serde_json::Value =
        serde_json::from_str(meta.get(STATE_KEY).ok_or_else(|| bad("no state".into()))?)
            .map_err(|e| bad(format!("bad state: {e}")))?;
    let state: ImitateState =
        serde_json::from_value(raw["state"].clone()).map_err(|e| bad(format!("bad state: {e}")))?;
    let step = raw["adam_step"]
        .as_u64()
        .ok_or_else(|| bad("no optimiser step".into()))?;
    let [online, m, v]: [BTreeMap<String, Tensor>; 3] =
        groups.try_into().map_err(|_| bad("incomplete".into()))?;
    let model = QModel::new(&config.net, config.seed, device)?;
    {
        let data = model
            .varmap
            .data()
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        if data.len() != online.len() {
            return Err(bad(format!(
                "{} weights, the network has {}",
                online.len(),
                data.len()
            ))
            .into());
        }
        for (k, var) in data.iter() {
            let t = online.get(k).ok_or_else(|| bad(format!("no weight {k}")))?;
            var.set(t).map_err(|e| bad(format!("weight {k}: {e}")))?;
        }
    }
    Ok((config, model, AdamState::join(path, step, m, v)?, state))
}

/// Removes all but the newest `keep` checkpoints of `dir`.
fn prune(dir: &Path, keep: usize) {
    let list = super::checkpoint::list(dir);
    for (_, p) in list.iter().take(list.len().saturating_sub(keep.max(1))) {
        let _ = std::fs::remove_file(p);
    }
}

/// Drops the rows of `log` after update `updates` (a resumed run logs them again).
fn truncate_log(log: &Path, updates: u64) -> Result<(), TrainError> {
    let Ok(text) = std::fs::read_to_string(log) else {
        return super::log::append(log, ImitateRow::HEADER);
    };
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| {
            l.split(',')
                .next()
                .and_then(|u| u.parse::<u64>().ok())
                .is_none_or(|u| u <= updates)
        })
        .collect();
    let mut body = kept.join("\n");
    body.push('\n');
    crate::rock::write_atomic(log, body.as_bytes())
        .map_err(|e| TrainError::Store(StoreError::write(log, e)))
}
