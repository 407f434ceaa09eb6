//! One evaluation of a policy or of the planner over episodes: the thesis's
//! Table 1 and everything that prints or learns from it.
//!
//! Episode e is seeded `seed + e`, for the environment and for the policy
//! or planner, so the results do not depend on the thread count. The
//! evaluation streams: a policy's episodes run on as many environments as
//! threads, each reused from episode to episode, and only each episode's
//! [`EpisodeSummary`] is kept, so memory does not grow with the episodes'
//! scenes. The planner's episodes run one after another on one environment,
//! each decision simulating its proposals on all the threads.

use super::lookahead::{Lookahead, LookaheadConfig, Plan};
use super::stats::Summary;
use super::PlanError;
use crate::env::{EnvConfig, Observation, StackEnv, Step};
use crate::policy::{Policy, PolicyError};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// Makes episode e's policy from its seed (`seed + e`). A network's policy
/// shares its weights between the episodes' copies.
pub type MakePolicy<'a> = dyn Fn(u64) -> Result<Box<dyn Policy>, PolicyError> + Sync + 'a;

/// What an evaluation runs.
pub enum PolicySource<'a> {
    /// A policy over maps, one per episode.
    Policy {
        /// The name tables print.
        name: String,
        /// Episode e's policy from its seed.
        make: &'a MakePolicy<'a>,
    },
    /// The look-ahead planner with these settings, seeded per episode,
    /// under `name` (`lookahead`, `lookahead-robust`, …).
    Planner {
        /// The name tables print.
        name: String,
        /// The planner's settings.
        config: LookaheadConfig,
    },
    /// The planner with this network proposing and valuing (as its
    /// settings ask) instead of the shipped one, under `name`.
    NetworkPlanner {
        /// The name tables print.
        name: String,
        /// The planner's settings.
        config: LookaheadConfig,
        /// Its network.
        network: Box<crate::policy::qnet::QPolicy>,
        /// A network of its own for the value
        /// ([`Lookahead::with_value_network`]); `None`: `network` values.
        value_network: Option<Box<crate::policy::qnet::QPolicy>>,
    },
}

impl PolicySource<'_> {
    /// The name tables print.
    pub fn name(&self) -> &str {
        match self {
            PolicySource::Policy { name, .. }
            | PolicySource::NetworkPlanner { name, .. }
            | PolicySource::Planner { name, .. } => name,
        }
    }
}

/// Hooks an evaluation calls while it runs (from its worker threads).
pub trait EvalObserver: Sync {
    /// One environment step was taken (for a progress bar).
    fn step(&self) {}
    /// Episode `summary.index` ended; `env` still holds its final scene.
    fn episode_end(&self, _summary: &EpisodeSummary, _env: &StackEnv) {}
}

impl EvalObserver for () {}

/// How many episodes, from which seed, on how many threads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EvalOptions {
    /// Episodes to run.
    pub episodes: usize,
    /// Seed of episode 0; episode e is seeded `seed + e`.
    pub seed: u64,
    /// Worker threads; `None` runs on the current rayon pool, with as
    /// many environments as it has threads.
    pub threads: Option<usize>,
}

/// How far an executed step ended from the planner's simulation of it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PredictionMiss {
    /// Distance between the placed rock's simulated and actual rest
    /// positions, m.
    pub rest_m: f64,
    /// |ΔIoU_t|.
    pub iou_abs: f64,
    /// |ΔAD_t|.
    pub ad_abs: f64,
}

/// One episode: per-step metrics and timings. Its scene is not kept.
/// Serialisable, so that episodes run elsewhere (a Python worker, a Ray
/// task) come back and are summarised as these are.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeSummary {
    /// The episode's place in the evaluation, e.
    pub index: usize,
    /// Its seed, `seed + e`.
    pub seed: u64,
    /// IoU_t after each step, t = 1, 2, ….
    pub iou: Vec<f64>,
    /// AD_t after each step.
    pub ad: Vec<f64>,
    /// Time in environment steps, s.
    pub step_s: f64,
    /// Time deciding, s.
    pub decide_s: f64,
    /// Why the episode was cut short, when it was.
    pub truncation: Option<String>,
    /// Each decision's wall time, s.
    pub decisions: Vec<f64>,
    /// Proposals each decision simulated (the planner's).
    pub proposals: Vec<usize>,
    /// Each executed step against its simulation (the planner's steps that
    /// did not blow up in either).
    pub predictions: Vec<PredictionMiss>,
}

impl EpisodeSummary {
    fn new(index: usize, seed: u64) -> EpisodeSummary {
        EpisodeSummary {
            index,
            seed,
            iou: Vec::new(),
            ad: Vec::new(),
            step_s: 0.0,
            decide_s: 0.0,
            truncation: None,
            decisions: Vec::new(),
            proposals: Vec::new(),
            predictions: Vec::new(),
        }
    }

    /// IoU_T: the last step's IoU (0 for an episode without steps).
    pub fn final_iou(&self) -> f64 {
        self.iou.last().copied().unwrap_or(0.0)
    }

    /// AD_T: the last step's AD (0 for an episode without steps).
    pub fn final_ad(&self) -> f64 {
        self.ad.last().copied().unwrap_or(0.0)
    }

    /// Records a step; true when the episode ended with it.
    fn record(&mut self, step: &Step) -> bool {
        self.iou.push(step.info.iou);
        self.ad.push(step.info.ad);
        let ended = step.terminated || step.truncated;
        if ended {
            self.truncation = step.info.truncation.clone();
        }
        ended
    }
}

/// The result of [`evaluate`]: every episode's summary, in episode order.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// The policy's name.
    pub policy: String,
    /// The planner's settings, for the planner.
    pub planner: Option<LookaheadConfig>,
    /// The episodes, e = 0, 1, ….
    pub episodes: Vec<EpisodeSummary>,
    /// Wall time of the whole evaluation, s.
    pub wall_s: f64,
}

/// The planner's predictions against the steps taken, summarised.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PredictionReport {
    /// Steps compared.
    pub steps: usize,
    /// Rest-position distance, mm.
    pub rest_mm: Summary,
    /// |ΔIoU_t|.
    pub iou_abs: Summary,
    /// |ΔAD_t|.
    pub ad_abs: Summary,
}

/// An evaluation's Table 1 row and timings: what `drystack evaluate` prints
/// and writes as JSON.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Report {
    /// The policy's name.
    pub policy: String,
    /// Episodes run.
    pub episodes: usize,
    /// IoU_T over episodes.
    pub iou: Summary,
    /// AD_T over episodes.
    pub ad: Summary,
    /// Environment step plus decision, per step and thread, ms.
    pub ms_per_step: f64,
    /// Environment step alone, ms.
    pub ms_env_step: f64,
    /// Decision alone, ms.
    pub ms_per_decision: f64,
    /// Decisions per second of deciding, per thread.
    pub decisions_per_s: f64,
    /// Episodes cut short.
    pub truncated_episodes: usize,
    /// Wall time, s.
    pub wall_s: f64,
    /// The decision times, s (median and 95th percentile for the tables);
    /// `None` without a decision.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decision_s: Option<Summary>,
    /// The planner's predictions against the steps taken.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prediction: Option<PredictionReport>,
    /// The planner's settings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planner: Option<LookaheadConfig>,
}

impl Evaluation {
    /// IoU_T of each episode.
    pub fn final_iou(&self) -> Vec<f64> {
        self.episodes
            .iter()
            .map(EpisodeSummary::final_iou)
            .collect()
    }

    /// AD_T of each episode.
    pub fn final_ad(&self) -> Vec<f64> {
        self.episodes.iter().map(EpisodeSummary::final_ad).collect()
    }

    /// The mean over episodes of a per-step series at t = 1..=t_len; an
    /// episode cut short keeps its last value for the steps it did not reach.
    pub fn mean_curve(&self, series: impl Fn(&EpisodeSummary) -> &[f64], t_len: usize) -> Vec<f64> {
        (0..t_len)
            .map(|t| {
                let sum: f64 = self
                    .episodes
                    .iter()
                    .map(|r| {
                        let s = series(r);
                        s.get(t).or(s.last()).copied().unwrap_or(0.0)
                    })
                    .sum();
                sum / self.episodes.len().max(1) as f64
            })
            .collect()
    }

    /// Every decision's wall time, s, in episode order.
    pub fn decisions(&self) -> Vec<f64> {
        self.episodes
            .iter()
            .flat_map(|e| e.decisions.iter().copied())
            .collect()
    }

    /// The Table 1 row, timings and (for the planner) decision times and
    /// prediction errors.
    pub fn report(&self) -> Report {
        let steps: usize = self.episodes.iter().map(|r| r.iou.len()).sum();
        let step_s: f64 = self.episodes.iter().map(|r| r.step_s).sum();
        let decide_s: f64 = self.episodes.iter().map(|r| r.decide_s).sum();
        let predictions: Vec<PredictionMiss> = self
            .episodes
            .iter()
            .flat_map(|e| e.predictions.iter().copied())
            .collect();
        let col = |f: fn(&PredictionMiss) -> f64| {
            Summary::of(&predictions.iter().map(f).collect::<Vec<_>>())
        };
        Report {
            policy: self.policy.clone(),
            episodes: self.episodes.len(),
            iou: Summary::of(&self.final_iou()),
            ad: Summary::of(&self.final_ad()),
            ms_per_step: (step_s + decide_s) / steps as f64 * 1e3,
            ms_env_step: step_s / steps as f64 * 1e3,
            ms_per_decision: decide_s / steps as f64 * 1e3,
            decisions_per_s: steps as f64 / decide_s.max(1e-12),
            truncated_episodes: self
                .episodes
                .iter()
                .filter(|r| r.truncation.is_some())
                .count(),
            wall_s: self.wall_s,
            decision_s: Some(self.decisions())
                .filter(|d| !d.is_empty())
                .map(|d| Summary::of(&d)),
            prediction: self.planner.as_ref().map(|_| PredictionReport {
                steps: predictions.len(),
                rest_mm: col(|p| p.rest_m * 1e3),
                iou_abs: col(|p| p.iou_abs),
                ad_abs: col(|p| p.ad_abs),
            }),
            planner: self.planner.clone(),
        }
    }
}

/// Table 1 as `drystack evaluate` prints it: a header, one row per report
/// (IoU_30 and AD_30 as mean ± standard deviation, the timings and the
/// episodes cut short) and the line saying what the numbers are.
pub fn table(reports: &[Report]) -> String {
    let mut out = format!(
        "{:<18} {:>17} {:>17} {:>12} {:>13} {:>10}\n",
        "policy", "IoU_30", "AD_30", "ms/step", "decisions/s", "truncated"
    );
    for r in reports {
        out.push_str(&format!(
            "{:<18} {:>8.3} ± {:<6.3} {:>8.3} ± {:<6.3} {:>12.1} {:>13.0} {:>10}\n",
            r.policy,
            r.iou.mean,
            r.iou.std,
            r.ad.mean,
            r.ad.std,
            r.ms_per_step,
            r.decisions_per_s,
            r.truncated_episodes
        ));
    }
    out.push_str(
        "mean ± standard deviation over episodes; ms/step is the environment step plus the \
         decision, per thread\n",
    );
    out
}

/// Runs `source` over `opts.episodes` episodes of `config`.
pub fn evaluate(
    config: &EnvConfig,
    source: &PolicySource<'_>,
    opts: EvalOptions,
    observer: &dyn EvalObserver,
) -> Result<Evaluation, PlanError> {
    let wall = Instant::now();
    let run = || match source {
        PolicySource::Policy { make, .. } => policy_episodes(config, make, opts, observer),
        PolicySource::Planner {
            config: planner, ..
        } => planner_episodes(config, planner, (None, None), opts, observer),
        PolicySource::NetworkPlanner {
            config: planner,
            network,
            value_network,
            ..
        } => planner_episodes(
            config,
            planner,
            (Some(network), value_network.as_deref()),
            opts,
            observer,
        ),
    };
    let episodes = match opts.threads {
        None => run()?,
        Some(0) => return Err(PlanError::Config("an evaluation needs at least 1 thread")),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()?
            .install(run)?,
    };
    Ok(Evaluation {
        policy: source.name().to_string(),
        planner: match source {
            PolicySource::Planner { config: p, .. }
            | PolicySource::NetworkPlanner { config: p, .. } => Some(p.clone()),
            PolicySource::Policy { .. } => None,
        },
        episodes,
        wall_s: wall.elapsed().as_secs_f64(),
    })
}

/// A policy's episodes on the current pool: each worker owns one
/// environment and takes the next episode not yet begun until none is left.
fn policy_episodes(
    config: &EnvConfig,
    make: &MakePolicy<'_>,
    opts: EvalOptions,
    observer: &dyn EvalObserver,
) -> Result<Vec<EpisodeSummary>, PlanError> {
    let n = opts.episodes;
    let next = AtomicUsize::new(0);
    let done: Mutex<Vec<Option<EpisodeSummary>>> = Mutex::new(vec![None; n]);
    let workers = rayon::current_num_threads().min(n);
    (0..workers).into_par_iter().try_for_each(|_| {
        let mut env = StackEnv::new(config.clone())?;
        loop {
            let e = next.fetch_add(1, Ordering::Relaxed);
            if e >= n {
                return Ok::<(), PlanError>(());
            }
            let seed = opts.seed.wrapping_add(e as u64);
            let mut policy = make(seed)?;
            let summary = policy_episode(&mut env, policy.as_mut(), e, seed, observer)?;
            observer.episode_end(&summary, &env);
            done.lock().unwrap_or_else(|p| p.into_inner())[e] = Some(summary);
        }
    })?;
    let done = done.into_inner().unwrap_or_else(|p| p.into_inner());
    // Every index below n was claimed by a worker that returned Ok.
    Ok(done.into_iter().flatten().collect())
}

fn policy_episode(
    env: &mut StackEnv,
    policy: &mut dyn Policy,
    index: usize,
    seed: u64,
    observer: &dyn EvalObserver,
) -> Result<EpisodeSummary, PlanError> {
    let mut summary = EpisodeSummary::new(index, seed);
    let (mut obs, _): (Observation, _) = env.reset(Some(seed))?;
    loop {
        let t0 = Instant::now();
        let (action, yaw) = policy.act_with_yaw(&obs)?;
        let dt = t0.elapsed().as_secs_f64();
        summary.decide_s += dt;
        summary.decisions.push(dt);
        let t0 = Instant::now();
        // Yaw 0 is step() bit for bit.
        let step = env.step_with_yaw(action, yaw)?;
        summary.step_s += t0.elapsed().as_secs_f64();
        observer.step();
        if summary.record(&step) {
            return Ok(summary);
        }
        obs = step.observation;
    }
}

/// The planner's episodes, one after another on one environment.
fn planner_episodes(
    config: &EnvConfig,
    planner: &LookaheadConfig,
    (network, value_network): (
        Option<&crate::policy::qnet::QPolicy>,
        Option<&crate::policy::qnet::QPolicy>,
    ),
    opts: EvalOptions,
    observer: &dyn EvalObserver,
) -> Result<Vec<EpisodeSummary>, PlanError> {
    let mut env = StackEnv::new(config.clone())?;
    let mut out = Vec::with_capacity(opts.episodes);
    for e in 0..opts.episodes {
        let seed = opts.seed.wrapping_add(e as u64);
        let mut la = match network {
            Some(q) => Lookahead::with_network(planner.clone(), seed, q.clone())?,
            None => Lookahead::new(planner.clone(), seed)?,
        };
        if let Some(v) = value_network {
            la = la.with_value_network(v.clone());
        }
        let summary = planner_episode(&mut env, &la, e, seed, observer)?;
        observer.episode_end(&summary, &env);
        out.push(summary);
    }
    Ok(out)
}

fn planner_episode(
    env: &mut StackEnv,
    la: &Lookahead,
    index: usize,
    seed: u64,
    observer: &dyn EvalObserver,
) -> Result<EpisodeSummary, PlanError> {
    let mut summary = EpisodeSummary::new(index, seed);
    env.reset(Some(seed))?;
    loop {
        let t0 = Instant::now();
        let plan = la.plan(env)?;
        let dt = t0.elapsed().as_secs_f64();
        summary.decide_s += dt;
        summary.decisions.push(dt);
        summary.proposals.push(plan.proposals);
        let t0 = Instant::now();
        let step = Lookahead::execute(&plan, env)?;
        summary.step_s += t0.elapsed().as_secs_f64();
        if let Some(p) = prediction_miss(&plan, &step, env)? {
            summary.predictions.push(p);
        }
        observer.step();
        if summary.record(&step) {
            return Ok(summary);
        }
    }
}

/// How far `step`, taken as `plan` said, ended from the plan's simulation.
fn prediction_miss(
    plan: &Plan,
    step: &Step,
    env: &StackEnv,
) -> Result<Option<PredictionMiss>, PlanError> {
    let (Some(p), false) = (plan.prediction, step.truncated) else {
        return Ok(None);
    };
    let Some(rest) = env.poses()?.last().map(|q| q.position) else {
        return Ok(None);
    };
    let rest_m = (0..3)
        .map(|k| (p.rest.position[k] - rest[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    Ok(Some(PredictionMiss {
        rest_m,
        iou_abs: (p.iou - step.info.iou).abs(),
        ad_abs: (p.ad - step.info.ad).abs(),
    }))
}
