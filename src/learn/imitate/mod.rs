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

mod batch;
mod config;
mod store;

pub use batch::*;
pub use config::*;
pub use store::*;

use super::checkpoint::RngState;
use super::dqn::weights_of;
use super::error::TrainError;
use super::optim::{Adam, AdamConfig, AdamState};
use crate::env::EnvConfig;
use crate::plan::{EvalOptions, PolicySource};
use crate::policy::qnet::{QModel, QPolicy};
use crate::policy::Policy;
use candle_core::Device;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::time::Instant;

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

/// Trains per `config` (or the checkpoint's settings when resuming) and
/// returns the final counters.
pub fn imitate(
    config: &ImitateConfig,
    opts: &ImitateOptions,
    observer: &dyn ImitateObserver,
) -> Result<ImitateState, TrainError> {
    let device = Device::Cpu;
    let (config, model, adam_state, mut state) = start(config, opts, &device)?;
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
        &AdamConfig {
            learning_rate: config.learning_rate,
            ..AdamConfig::default()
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
        sums.add(&parts);
        since += 1;
        if state.updates % config.eval_every == 0 || state.updates == opts.updates {
            state.wall_s = wall0 + started.elapsed().as_secs_f64();
            let run = Run {
                opts,
                config: &config,
                env: &env,
                model: &model,
                adam: &adam,
                log: &log,
            };
            state.rng = RngState::new(rng.get_seed(), rng.get_word_pos());
            run.evaluate_and_keep(&mut state, sums.mean(since), observer)?;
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

/// What a run's evaluations read and write.
struct Run<'a> {
    opts: &'a ImitateOptions,
    config: &'a ImitateConfig,
    env: &'a EnvConfig,
    model: &'a QModel,
    adam: &'a Adam,
    log: &'a Path,
}

impl Run<'_> {
    /// The evaluation at `state.updates`: a log row of `losses` (the means
    /// since the last row) and the greedy policy's scores, `best.safetensors`
    /// when it is the best so far, and a checkpoint.
    fn evaluate_and_keep(
        &self,
        state: &mut ImitateState,
        losses: Losses,
        observer: &dyn ImitateObserver,
    ) -> Result<(), TrainError> {
        let (iou, ad, decision_s) = evaluate(self.model, self.env, self.config, self.opts.threads)?;
        let row = ImitateRow {
            update: state.updates,
            wall_s: state.wall_s,
            losses,
            eval_iou: iou,
            eval_ad: ad,
            decision_s,
        };
        super::log::append(self.log, &row.csv())?;
        observer.row(&row);
        let score = iou + 0.3 * ad;
        if state.best_score.is_none_or(|b| score > b) {
            state.best_score = Some(score);
            self.model.save(&self.opts.out.join("best.safetensors"))?;
        }
        keep(&self.opts.out, self.config, self.model, self.adam, state)
    }
}

/// Where a run starts: its latest checkpoint when resuming, else a fresh
/// network (or `opts.init`'s weights) with `config`'s settings.
fn start(
    config: &ImitateConfig,
    opts: &ImitateOptions,
    device: &Device,
) -> Result<(ImitateConfig, QModel, Option<AdamState>, ImitateState), TrainError> {
    let ckpt_dir = opts.out.join("checkpoints");
    std::fs::create_dir_all(&ckpt_dir).map_err(|source| TrainError::CreateDir {
        path: ckpt_dir.clone(),
        source,
    })?;
    let latest = super::checkpoint::list(&ckpt_dir).pop();
    Ok(match (&latest, opts.resume) {
        (Some((_, path)), true) => {
            let (config, model, adam, state) = load_checkpoint(path, device)?;
            (config, model, Some(adam), state)
        }
        (None, true) => return Err(TrainError::NoCheckpoint(ckpt_dir)),
        (Some(_), false) => return Err(TrainError::CheckpointsExist(ckpt_dir)),
        (None, false) => {
            config.validate()?;
            let model = QModel::new(&config.net, config.seed, device)?;
            if let Some(init) = &opts.init {
                let from = QModel::load(init, Some(&config.net), device)?;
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
    })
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
    super::checkpoint::prune(&out.join("checkpoints"), config.keep_checkpoints);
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
