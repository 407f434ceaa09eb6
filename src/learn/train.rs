//! The training loop, top to bottom (after CleanRL's single-file DQN):
//! demonstrations, warm-up, then rounds in which the collectors act with
//! the round's starting weights on their own threads while the learner
//! updates; every `eval_period` updates a greedy evaluation on held-out
//! rocks, a row of `log.csv`, a breakdown check and a checkpoint.
//!
//! A round's collection and updates depend only on what was there when the
//! round began, and collectors hand in their transitions in a fixed order,
//! so a run is reproducible bit for bit from its seed whatever the timing.

use super::checkpoint::{self, Checkpoint, CollectorState, RngState, TrainState};
use super::collect::{Acting, CollectTimes, Collector, Gathered};
use super::replay::{BatchParts, ReplayMemory, StateId};
use super::TrainConfig;
use crate::bullet::PhysicsMode;
use crate::env::{EnvConfig, VecStackEnv};
use crate::policy::dqn::{net_over, DqnLearner};
use crate::policy::qnet::{QModel, QNet, QPolicy};
use crate::policy::{Baseline, BaselineKind, Policy};
use crate::rock::RockSet;
use candle_core::Tensor;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One row of `log.csv`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LogRow {
    /// Updates done.
    pub update: u64,
    /// Transitions collected.
    pub transitions: u64,
    /// Wall time since the run began, s.
    pub wall_s: f64,
    /// Mean TD loss since the previous row.
    pub loss: f64,
    /// Mean large-margin loss since the previous row.
    pub margin_loss: f64,
    /// ε now.
    pub epsilon: f64,
    /// β now.
    pub beta: f64,
    /// Learning rate now.
    pub learning_rate: f64,
    /// Mean training return of the episodes finished since the previous row.
    pub train_return: f64,
    /// Evaluation IoU_30: mean and standard deviation.
    pub eval_iou: f64,
    /// Its standard deviation.
    pub eval_iou_std: f64,
    /// Evaluation AD_30: mean.
    pub eval_ad: f64,
    /// Its standard deviation.
    pub eval_ad_std: f64,
    /// Mean spread (std over actions) of the advantage map on the probe states.
    pub q_spread: f64,
}

impl LogRow {
    /// The CSV header.
    pub const HEADER: &'static str = "update,transitions,wall_s,loss,margin_loss,epsilon,beta,learning_rate,train_return,eval_iou,eval_iou_std,eval_ad,eval_ad_std,q_spread";

    /// The row as CSV.
    pub fn csv(&self) -> String {
        format!(
            "{},{},{:.1},{:.6},{:.6},{:.4},{:.4},{:.3e},{:.4},{:.4},{:.4},{:.4},{:.4},{:.5}",
            self.update,
            self.transitions,
            self.wall_s,
            self.loss,
            self.margin_loss,
            self.epsilon,
            self.beta,
            self.learning_rate,
            self.train_return,
            self.eval_iou,
            self.eval_iou_std,
            self.eval_ad,
            self.eval_ad_std,
            self.q_spread
        )
    }

    /// Parses a row written by [`LogRow::csv`].
    pub fn parse(line: &str) -> Option<LogRow> {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 14 {
            return None;
        }
        let n = |k: usize| f[k].parse::<f64>().ok();
        Some(LogRow {
            update: f[0].parse().ok()?,
            transitions: f[1].parse().ok()?,
            wall_s: n(2)?,
            loss: n(3)?,
            margin_loss: n(4)?,
            epsilon: n(5)?,
            beta: n(6)?,
            learning_rate: n(7)?,
            train_return: n(8)?,
            eval_iou: n(9)?,
            eval_iou_std: n(10)?,
            eval_ad: n(11)?,
            eval_ad_std: n(12)?,
            q_spread: n(13)?,
        })
    }

    /// The score that picks the best checkpoint: IoU_30 + 0.3·AD_30.
    pub fn score(&self) -> f64 {
        self.eval_iou + 0.3 * self.eval_ad
    }
}

/// A policy's evaluation: mean and standard deviation of IoU_30 and AD_30.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EvalResult {
    /// Policy name.
    pub policy: String,
    /// Mean IoU_T.
    pub iou: f64,
    /// Its standard deviation over episodes.
    pub iou_std: f64,
    /// Mean AD_T.
    pub ad: f64,
    /// Its standard deviation over episodes.
    pub ad_std: f64,
    /// Episodes.
    pub episodes: usize,
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    (
        m,
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt(),
    )
}

/// Runs `episodes` episodes from `seed` with a fresh policy per episode
/// (`make(seed of the episode)`), in parallel, and summarises IoU_T and AD_T.
pub fn evaluate(
    config: &EnvConfig,
    episodes: usize,
    seed: u64,
    name: &str,
    make: &(dyn Fn(u64) -> Box<dyn Policy> + Sync),
) -> Result<EvalResult, String> {
    let policies: Vec<std::sync::Mutex<Box<dyn Policy>>> = (0..episodes)
        .map(|e| std::sync::Mutex::new(make(seed.wrapping_add(e as u64))))
        .collect();
    let mut envs = VecStackEnv::new(config.clone(), episodes).map_err(|e| e.to_string())?;
    let records = envs
        .run_episodes(seed, |k, _, obs| {
            let mut p = policies[k].lock().unwrap_or_else(|p| p.into_inner());
            Ok(p.act(obs)?)
        })
        .map_err(|e| e.to_string())?;
    let last = |f: &dyn Fn(&crate::env::StepRecord) -> f64| -> Vec<f64> {
        records.iter().map(|r| r.last().map_or(0.0, f)).collect()
    };
    let (iou, iou_std) = mean_std(&last(&|s| s.info.iou));
    let (ad, ad_std) = mean_std(&last(&|s| s.info.ad));
    Ok(EvalResult {
        policy: name.to_string(),
        iou,
        iou_std,
        ad,
        ad_std,
        episodes,
    })
}

/// Seconds spent, by part, over the run (this process).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Times {
    /// Collectors in environment steps (summed over collectors).
    pub env_s: f64,
    /// Collectors choosing actions (network or demonstrator).
    pub act_s: f64,
    /// Learner: sampling and assembling minibatches, updating priorities.
    pub replay_s: f64,
    /// Learner: the updates.
    pub update_s: f64,
    /// Evaluations.
    pub eval_s: f64,
    /// Wall time of this process's part of the run.
    pub wall_s: f64,
    /// Wall time of the learning rounds (collecting while updating), s.
    pub learning_s: f64,
    /// Updates in those rounds.
    pub learning_updates: u64,
    /// Transitions collected in those rounds.
    pub learning_transitions: u64,
}

/// What the caller sees at each evaluation.
pub struct EvalEvent<'a> {
    /// Every row so far (this one last).
    pub rows: &'a [LogRow],
    /// The baselines measured on the same evaluation episodes.
    pub baselines: &'a [EvalResult],
    /// The run's folder.
    pub dir: &'a Path,
    /// Time shares so far.
    pub times: Times,
    /// Transitions per second and updates per second, this process.
    pub rates: (f64, f64),
}

/// Options of [`train`] beyond the settings.
pub struct TrainOptions {
    /// The run's folder.
    pub dir: PathBuf,
    /// The run's seed.
    pub seed: u64,
    /// Continue from the latest checkpoint in `dir/checkpoints`.
    pub resume: bool,
    /// Stop after this many updates in total (default: the preset's).
    pub updates: Option<u64>,
    /// Stop after this much wall time in this process, s.
    pub max_wall_s: Option<f64>,
    /// Print progress (a bar on a terminal).
    pub progress: bool,
    /// Where the networks run: "cpu", or "cuda" in a build with the `cuda` feature.
    pub device: String,
    /// Save the replay memories with every checkpoint (`replay.bin`,
    /// `demos.bin`), and on resume read them back instead of refilling.
    pub save_replay: bool,
    /// The collectors' physics, replacing the settings' (also on resume: a
    /// run may go on with other physics; the checkpoints record it).
    pub physics: Option<PhysicsMode>,
}

fn append(path: &Path, line: &str) -> Result<(), String> {
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    writeln!(f, "{line}").map_err(|e| format!("{}: {e}", path.display()))
}

/// Peak resident memory of this process, MB (Linux; 0 elsewhere).
pub fn peak_memory_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// Online weights, target weights and optimiser state: what the breakdown
/// guard restores.
type LearnerSnapshot = (
    BTreeMap<String, Tensor>,
    BTreeMap<String, Tensor>,
    crate::policy::dqn::AdamState,
    u64,
);

/// Samples `n` transitions of `mem` (none when `n` is 0) into `parts`,
/// their importance weights into `weights`.
fn draw(
    mem: &ReplayMemory,
    n: usize,
    demo: bool,
    beta: f64,
    rng: &mut ChaCha8Rng,
    parts: &mut BatchParts,
    weights: &mut Vec<f32>,
) -> Result<Option<super::replay::Sample>, String> {
    if n == 0 {
        return Ok(None);
    }
    let s = mem.sample(n, beta, rng).map_err(|e| e.to_string())?;
    mem.extend_parts(&s.slots, demo, parts)
        .map_err(|e| e.to_string())?;
    weights.extend(&s.weights);
    Ok(Some(s))
}

/// What a checkpoint is written from.
struct Stores<'a> {
    dir: &'a Path,
    config: &'a TrainConfig,
    learner: &'a DqnLearner,
    collectors: &'a [Collector],
    memory: &'a ReplayMemory,
    demos: &'a ReplayMemory,
    save_replay: bool,
}

/// Writes the checkpoint of `state` (with the random streams and the
/// learner's weights and optimiser; the replay memories too when asked)
/// and keeps the newest `keep_checkpoints`.
fn write_checkpoint(s: &Stores, state: &mut TrainState, rng: &ChaCha8Rng) -> Result<(), String> {
    state.rng = RngState::new(rng.get_seed(), rng.get_word_pos());
    state.collectors = s
        .collectors
        .iter()
        .map(|c| {
            let (seed, pos) = c.rng_state();
            CollectorState {
                episodes: c.episodes,
                rng: RngState::new(seed, pos),
            }
        })
        .collect();
    state.learning_rate = s.learner.learning_rate();
    let ck = Checkpoint {
        config: s.config.clone(),
        state: state.clone(),
        online: s.learner.online_weights().map_err(|e| e.to_string())?,
        target: s.learner.target_weights().clone(),
        optimizer: s.learner.optimizer_state().map_err(|e| e.to_string())?,
    };
    if s.save_replay {
        s.memory.save(&s.dir.join("replay.bin"), state.updates)?;
        s.demos.save(&s.dir.join("demos.bin"), state.updates)?;
    }
    let ckpt_dir = s.dir.join("checkpoints");
    ck.save(&ckpt_dir.join(checkpoint::file_name(state.updates)))?;
    let all = checkpoint::list(&ckpt_dir);
    for (_, old) in all
        .iter()
        .take(all.len().saturating_sub(s.config.keep_checkpoints))
    {
        let _ = std::fs::remove_file(old);
    }
    Ok(())
}

/// Links each collector's consecutive states in one memory.
struct Linker {
    pending: Vec<Option<(StateId, u32, f32)>>,
}

impl Linker {
    fn new(n: usize) -> Linker {
        Linker {
            pending: vec![None; n],
        }
    }

    fn insert(
        &mut self,
        c: usize,
        mem: &mut ReplayMemory,
        steps: &[Gathered],
    ) -> Result<(), String> {
        let e = |x: super::replay::ReplayError| x.to_string();
        for g in steps {
            let id = mem.push_state(&g.state).map_err(e)?;
            if let Some((p, a, r)) = self.pending[c].take() {
                mem.record(p, a, r, Some(id)).map_err(e)?;
            }
            if g.terminated {
                mem.record(id, g.action, g.reward, None).map_err(e)?;
            } else if let Some(last) = &g.last {
                let l = mem.push_state(last).map_err(e)?;
                mem.record(id, g.action, g.reward, Some(l)).map_err(e)?;
            } else {
                self.pending[c] = Some((id, g.action, g.reward));
            }
        }
        Ok(())
    }
}

/// Trains as `config` says, into `opts.dir`: `log.csv`, `events.csv`,
/// `baselines.json`, `checkpoints/` (the last few), `best.safetensors` (the
/// best evaluated network, [`QModel`]'s format) and `config.json`.
/// `on_eval` runs after every evaluation (the command line draws the
/// learning curve there).
pub fn train(
    mut config: TrainConfig,
    opts: &TrainOptions,
    on_eval: &mut dyn FnMut(&EvalEvent) -> Result<(), String>,
) -> Result<(), String> {
    let dir = &opts.dir;
    let ckpt_dir = dir.join("checkpoints");
    std::fs::create_dir_all(&ckpt_dir).map_err(|e| format!("{}: {e}", ckpt_dir.display()))?;
    let device = crate::policy::qnet::device(&opts.device).map_err(|e| e.to_string())?;
    let say = |s: &str| {
        if opts.progress {
            eprintln!("{s}");
        }
    };
    // --- The learner, fresh or from the latest checkpoint.
    let resumed = if opts.resume {
        let list = checkpoint::list(&ckpt_dir);
        let (_, path) = list
            .last()
            .ok_or_else(|| format!("--resume: no checkpoint in {}", ckpt_dir.display()))?;
        let c = Checkpoint::load(path, &device)?;
        say(&format!(
            "resuming from {} ({} updates)",
            path.display(),
            c.state.updates
        ));
        config = c.config.clone();
        Some(c)
    } else {
        if !checkpoint::list(&ckpt_dir).is_empty() {
            return Err(format!(
                "{} already holds checkpoints: pass --resume to continue that run, or another --out",
                ckpt_dir.display()
            ));
        }
        None
    };
    if let Some(u) = opts.updates {
        config.updates = u;
    }
    if let Some(p) = opts.physics {
        config.physics = p;
    }
    config.validate()?;
    say(&format!(
        "{} collectors on {} physics; evaluations on exact physics",
        config.collectors, config.physics
    ));
    let factor = config.factor()?;
    super::write_json(&dir.join("config.json"), &config)?;
    let model = QModel::new(&config.net, opts.seed, &device).map_err(|e| e.to_string())?;
    let mut learner =
        DqnLearner::new(model, config.dqn.clone(), &device).map_err(|e| e.to_string())?;
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed ^ 0x01EA_24E2);
    let mut state = TrainState {
        updates: 0,
        transitions: 0,
        wall_s: 0.0,
        learning_rate: config.dqn.learning_rate,
        rng: RngState::new(rng.get_seed(), rng.get_word_pos()),
        collectors: Vec::new(),
        best_score: None,
        breakdowns: 0,
        target_synced_at: 0,
    };
    if let Some(c) = &resumed {
        learner
            .restore(&c.online, &c.target, &c.optimizer, c.state.updates, &device)
            .map_err(|e| e.to_string())?;
        learner.set_learning_rate(c.state.learning_rate);
        state = c.state.clone();
        let (s, p) = state.rng.parts()?;
        rng = ChaCha8Rng::from_seed(s);
        rng.set_word_pos(p);
    }
    // --- Environments.
    let mut train_env = EnvConfig {
        rocks: RockSet::standard().train(),
        reward_metric: config.reward_metric,
        reward_scale: config.reward_scale,
        episode_length: config.episode_length,
        physics: config.physics.settings(),
        ..EnvConfig::default()
    };
    train_env.physics.time_step = config.time_step;
    let eval_env = EnvConfig {
        episode_length: config.episode_length,
        ..EnvConfig::default()
    };
    let mut collectors = (0..config.collectors)
        .map(|k| {
            let episodes = state.collectors.get(k).map_or(0, |c| c.episodes);
            let mut c = Collector::new(
                train_env.clone(),
                factor,
                opts.seed.wrapping_mul(1000).wrapping_add(k as u64),
                episodes,
            )
            .map_err(|e| e.to_string())?;
            if let Some(s) = state.collectors.get(k) {
                let (seed, pos) = s.rng.parts()?;
                c.set_rng_state(seed, pos);
            }
            Ok(c)
        })
        .collect::<Result<Vec<_>, String>>()?;
    // --- Memories.
    let mut memory = ReplayMemory::new(
        config.replay.clone(),
        config.net.overhead,
        config.net.object,
    );
    let mut demos = ReplayMemory::new(
        super::replay::ReplayConfig {
            capacity: config.demo_transitions.max(2) + 64,
            ..config.replay.clone()
        },
        config.net.overhead,
        config.net.object,
    );
    if let (Some(c), true) = (&resumed, opts.save_replay) {
        let (rp, dp) = (dir.join("replay.bin"), dir.join("demos.bin"));
        match (ReplayMemory::load(&rp), ReplayMemory::load(&dp)) {
            (Ok((m, t1)), Ok((d, t2))) if t1 == c.state.updates && t2 == c.state.updates => {
                say(&format!(
                    "replay memories read back ({} + {} transitions)",
                    m.len(),
                    d.len()
                ));
                memory = m;
                demos = d;
            }
            (Ok(_), Ok(_)) => say("the saved replay memories are not the checkpoint's: refilling"),
            (Err(e), _) | (_, Err(e)) => say(&format!("no saved replay memory ({e}): refilling")),
        }
    } else if resumed.is_some() {
        say("the replay memory is refilled (pass --save-replay to keep it across runs)");
    }
    say(&memory.describe("replay memory"));
    if config.demo_transitions > 0 {
        say(&demos.describe("demonstrations"));
    }
    // --- Log files.
    let log_path = dir.join("log.csv");
    let mut rows: Vec<LogRow> = Vec::new();
    if resumed.is_some() {
        if let Ok(text) = std::fs::read_to_string(&log_path) {
            rows = text
                .lines()
                .skip(1)
                .filter_map(LogRow::parse)
                .filter(|r| r.update <= state.updates)
                .collect();
        }
    }
    let mut log = String::from(LogRow::HEADER);
    log.push('\n');
    for r in &rows {
        log.push_str(&r.csv());
        log.push('\n');
    }
    crate::rock::write_atomic(&log_path, log.as_bytes()).map_err(|e| e.message)?;
    let events_path = dir.join("events.csv");
    if !events_path.exists() {
        append(&events_path, "update,wall_s,event")?;
    }
    // --- Baselines on the evaluation episodes, once per run.
    let baselines_path = dir.join("baselines.json");
    let baselines: Vec<EvalResult> = match std::fs::read_to_string(&baselines_path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
    {
        Some(b) => b,
        None => {
            let mut out = Vec::new();
            for kind in [
                BaselineKind::Random,
                BaselineKind::RandomGoal,
                BaselineKind::CrossCorrelation,
            ] {
                say(&format!(
                    "measuring {} on the {} evaluation episodes",
                    kind.name(),
                    config.eval_episodes
                ));
                out.push(evaluate(
                    &eval_env,
                    config.eval_episodes,
                    config.eval_seed,
                    kind.name(),
                    &|s| Box::new(Baseline::new(kind, s)),
                )?);
            }
            super::write_json(&baselines_path, &out)?;
            out
        }
    };
    for b in &baselines {
        say(&format!(
            "  {:<18} IoU_30 {:.3} ± {:.3}  AD_30 {:.3} ± {:.3}",
            b.policy, b.iou, b.iou_std, b.ad, b.ad_std
        ));
    }
    // --- Progress.
    let bar = if opts.progress {
        let b = indicatif::ProgressBar::new(config.updates);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} updates {msg}")
                .map_err(|e| e.to_string())?,
        );
        b.set_position(state.updates);
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut times = Times::default();
    let mut demo_linker = Linker::new(collectors.len());
    let mut linker = Linker::new(collectors.len());
    let (mut loss_sum, mut margin_sum, mut loss_n) = (0.0f64, 0.0f64, 0u64);
    let mut returns: Vec<f64> = Vec::new();
    let mut good: Option<LearnerSnapshot> = None;
    let mut probe: Option<(Tensor, Tensor)> = None;
    let mut last_guard = state.updates;
    let mut last_checkpoint = state.updates;
    // What a checkpoint is written from, borrowed afresh at each use.
    macro_rules! stores {
        () => {
            Stores {
                dir,
                config: &config,
                learner: &learner,
                collectors: &collectors,
                memory: &memory,
                demos: &demos,
                save_replay: opts.save_replay,
            }
        };
    }
    let mut last_eval = String::from("-");
    let (mut round_transitions, mut round_updates) = (0u64, 0u64);
    let this_start = Instant::now();
    let wall_before = state.wall_s;
    // Refill after a resume: demonstrations and warm-up come back, the
    // warm-up acting with the current policy rather than at random.
    let resuming = resumed.is_some();
    loop {
        if state.updates >= config.updates {
            break;
        }
        if let Some(max) = opts.max_wall_s {
            if this_start.elapsed().as_secs_f64() >= max {
                if state.updates > last_checkpoint {
                    state.wall_s = wall_before + this_start.elapsed().as_secs_f64();
                    write_checkpoint(&stores!(), &mut state, &rng)?;
                }
                save_last(dir, &learner)?;
                say(&format!(
                    "wall-time limit reached: stopped at update {} with a checkpoint",
                    state.updates
                ));
                break;
            }
        }
        let demo_phase = demos.states_pushed() < config.demo_transitions as u64;
        let warm_phase = !demo_phase && memory.len() < config.warmup_transitions;
        let eps = config.epsilon.at(state.updates);
        let beta = config.beta.at(state.updates);
        let weights = learner.online_weights().map_err(|e| e.to_string())?;
        let acting_net: QNet =
            net_over(&config.net, &weights, &device).map_err(|e| e.to_string())?;
        let (steps_each, n_updates) = if demo_phase || warm_phase {
            (config.episode_length, 0u64)
        } else {
            let left_to_eval = config.eval_period - state.updates % config.eval_period;
            let n = config
                .round_updates
                .min(left_to_eval)
                .min(config.updates - state.updates);
            (
                ((n as usize * config.transitions_per_update) / collectors.len()).max(1),
                n,
            )
        };
        let acting = if demo_phase {
            Acting::Demonstrate
        } else if warm_phase && !resuming {
            Acting::Random
        } else {
            Acting::Greedy(&acting_net, eps)
        };
        // --- One round: collectors on their threads, the learner here.
        let mut learn = || -> Result<(f64, f64), String> {
            let mut replay_s = 0.0;
            let mut update_s = 0.0;
            for _ in 0..n_updates {
                let t0 = Instant::now();
                let pretrain =
                    state.updates < config.pretrain_updates && config.demo_transitions > 0;
                let n_demo = if config.demo_transitions == 0 {
                    0
                } else if pretrain {
                    config.batch_size
                } else {
                    ((config.batch_size as f64) * config.demo_fraction).round() as usize
                };
                let n_agent = config.batch_size - n_demo;
                let mut parts = BatchParts::default();
                let mut weights_all: Vec<f32> = Vec::with_capacity(config.batch_size);
                let sa = draw(
                    &memory,
                    n_agent,
                    false,
                    beta,
                    &mut rng,
                    &mut parts,
                    &mut weights_all,
                )?;
                let sd = draw(
                    &demos,
                    n_demo,
                    true,
                    beta,
                    &mut rng,
                    &mut parts,
                    &mut weights_all,
                )?;
                let batch = parts
                    .into_batch(config.net.overhead, config.net.object, &device)
                    .map_err(|e| e.to_string())?;
                let w = Tensor::from_vec(weights_all, config.batch_size, &device)
                    .map_err(|e| e.to_string())?;
                replay_s += t0.elapsed().as_secs_f64();
                let t0 = Instant::now();
                let report = learner
                    .update(&batch, Some(&w))
                    .map_err(|e| e.to_string())?;
                update_s += t0.elapsed().as_secs_f64();
                let t0 = Instant::now();
                let (ta, td) = report.td_errors.split_at(n_agent);
                if let Some(s) = &sa {
                    memory.update_priorities(&s.slots, ta);
                }
                if let Some(s) = &sd {
                    demos.update_priorities(&s.slots, td);
                }
                replay_s += t0.elapsed().as_secs_f64();
                if !report.loss.is_finite() {
                    return Err(format!("non-finite loss at update {}", state.updates));
                }
                loss_sum += report.loss as f64;
                margin_sum += report.margin_loss as f64;
                loss_n += 1;
                state.updates += 1;
                if state.updates - state.target_synced_at >= config.target_period {
                    learner.sync_target(&device).map_err(|e| e.to_string())?;
                    state.target_synced_at = state.updates;
                }
            }
            Ok((replay_s, update_s))
        };
        let round_start = Instant::now();
        let (learned, gathered) = std::thread::scope(|scope| {
            let handles: Vec<_> = collectors
                .iter_mut()
                .map(|c| {
                    let dev = device.clone();
                    scope.spawn(move || {
                        let mut t = CollectTimes::default();
                        c.collect(steps_each, acting, &dev, &mut t).map(|g| (g, t))
                    })
                })
                .collect();
            let learned = learn();
            let gathered: Vec<_> = handles
                .into_iter()
                .map(|h| {
                    h.join().unwrap_or_else(|_| {
                        Err(crate::env::EnvError::from(
                            crate::policy::PolicyError::Network("a collector panicked".into()),
                        ))
                    })
                })
                .collect();
            (learned, gathered)
        });
        let learned = match learned {
            Ok(l) => Some(l),
            Err(e) if e.starts_with("non-finite loss") => None,
            Err(e) => return Err(e),
        };
        if let Some((r, u)) = learned {
            times.replay_s += r;
            times.update_s += u;
        }
        for (k, g) in gathered.into_iter().enumerate() {
            let (g, t) = g.map_err(|e| e.to_string())?;
            times.env_s += t.env_s;
            times.act_s += t.act_s;
            state.transitions += g.len() as u64;
            round_transitions += g.len() as u64;
            returns.extend(g.iter().filter_map(|x| x.episode_return));
            if demo_phase {
                demo_linker.insert(k, &mut demos, &g)?;
            } else {
                linker.insert(k, &mut memory, &g)?;
            }
        }
        round_updates += n_updates;
        if n_updates > 0 {
            times.learning_s += round_start.elapsed().as_secs_f64();
            times.learning_updates += n_updates;
            times.learning_transitions += (steps_each * collectors.len()) as u64;
        }
        if demo_phase && demos.states_pushed() >= config.demo_transitions as u64 {
            // The demonstrator's episodes end here; the agent starts afresh.
            for c in &mut collectors {
                c.drop_episode();
            }
            demo_linker = Linker::new(collectors.len());
        }
        if probe.is_none() && !demos.is_empty() || probe.is_none() && memory.len() >= 16 {
            let src = if demos.is_empty() { &memory } else { &demos };
            let slots: Vec<usize> = (0..16).collect();
            if let Ok(b) = src.batch(&slots, false, &device) {
                probe = Some((b.m, b.n));
            }
        }
        let broke_loss = learned.is_none();
        let at_eval = n_updates > 0
            && (state.updates % config.eval_period == 0 || state.updates >= config.updates);
        let wall = wall_before + this_start.elapsed().as_secs_f64();
        let rate_u = round_updates as f64 / this_start.elapsed().as_secs_f64().max(1e-9);
        let rate_t = round_transitions as f64 / this_start.elapsed().as_secs_f64().max(1e-9);
        bar.set_position(state.updates);
        bar.set_message(format!(
            "{:.2} upd/s {:.1} tr/s ε {:.3} loss {:.4} eval {}{}",
            rate_u,
            rate_t,
            eps,
            if loss_n > 0 {
                loss_sum / loss_n as f64
            } else {
                f64::NAN
            },
            last_eval,
            if demo_phase {
                " (demonstrations)"
            } else if warm_phase {
                " (warm-up)"
            } else {
                ""
            }
        ));
        let guard_due = n_updates > 0 && state.updates - last_guard >= config.guard_period;
        if !(at_eval || broke_loss || guard_due) {
            continue;
        }
        // --- Breakdown check, on fixed probe states.
        last_guard = state.updates;
        let (activity, spread) = match &probe {
            Some((m, n)) => learner
                .online()
                .net
                .activity(m, n)
                .map_err(|e| e.to_string())?,
            None => (Vec::new(), f32::NAN),
        };
        let dead: Vec<&str> = activity
            .iter()
            .filter(|(_, a)| *a == 0.0)
            .map(|(n, _)| n.as_str())
            .collect();
        let collapsed = spread.is_finite() && spread < 1e-5;
        if broke_loss || !dead.is_empty() || collapsed {
            let why = if broke_loss {
                "non-finite loss".to_string()
            } else if !dead.is_empty() {
                format!("dead layers {}", dead.join(" "))
            } else {
                format!("value map collapsed (spread {spread:.2e})")
            };
            state.breakdowns += 1;
            let floor = config.dqn.learning_rate / 16.0;
            let lr = (learner.learning_rate() * 0.5).max(floor);
            let restored = match &good {
                Some((o, t, a, at)) => {
                    learner
                        .restore(o, t, a, state.updates, &device)
                        .map_err(|e| e.to_string())?;
                    format!("restored the weights of update {at}")
                }
                None => "no healthy weights to restore yet".to_string(),
            };
            learner.set_learning_rate(lr);
            state.learning_rate = lr;
            let line = format!(
                "{},{:.1},breakdown: {why}; {restored}; learning rate now {lr:.3e}",
                state.updates, wall
            );
            append(&events_path, &line)?;
            bar.suspend(|| {
                say(&format!(
                    "update {}: breakdown ({why}); {restored}; learning rate {lr:.3e}",
                    state.updates
                ))
            });
            if good.is_some() || !at_eval {
                continue;
            }
        } else {
            good = Some((
                learner.online_weights().map_err(|e| e.to_string())?,
                learner.target_weights().clone(),
                learner.optimizer_state().map_err(|e| e.to_string())?,
                state.updates,
            ));
        }
        if !at_eval {
            continue;
        }
        // --- Evaluation.
        let t0 = Instant::now();
        let policy = QPolicy::new(learner.online().net.clone(), device.clone());
        let eval = evaluate(
            &eval_env,
            config.eval_episodes,
            config.eval_seed,
            "learned",
            &|_| Box::new(policy.clone()),
        )?;
        times.eval_s += t0.elapsed().as_secs_f64();
        let mean = |v: &[f64]| {
            if v.is_empty() {
                f64::NAN
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        };
        let row = LogRow {
            update: state.updates,
            transitions: state.transitions,
            wall_s: wall,
            loss: if loss_n > 0 {
                loss_sum / loss_n as f64
            } else {
                f64::NAN
            },
            margin_loss: if loss_n > 0 {
                margin_sum / loss_n as f64
            } else {
                f64::NAN
            },
            epsilon: config.epsilon.at(state.updates),
            beta: config.beta.at(state.updates),
            learning_rate: learner.learning_rate(),
            train_return: mean(&returns),
            eval_iou: eval.iou,
            eval_iou_std: eval.iou_std,
            eval_ad: eval.ad,
            eval_ad_std: eval.ad_std,
            q_spread: spread as f64,
        };
        (loss_sum, margin_sum, loss_n) = (0.0, 0.0, 0);
        returns.clear();
        append(&log_path, &row.csv())?;
        last_eval = format!("IoU {:.3} AD {:.3}", row.eval_iou, row.eval_ad);
        if state.best_score.is_none_or(|b| row.score() > b) {
            state.best_score = Some(row.score());
            learner
                .online()
                .save(&dir.join("best.safetensors"))
                .map_err(|e| e.to_string())?;
        }
        rows.push(row);
        times.wall_s = this_start.elapsed().as_secs_f64();
        // --- Checkpoint.
        state.wall_s = wall;
        write_checkpoint(&stores!(), &mut state, &rng)?;
        last_checkpoint = state.updates;
        let secs = this_start.elapsed().as_secs_f64().max(1e-9);
        on_eval(&EvalEvent {
            rows: &rows,
            baselines: &baselines,
            dir,
            times,
            rates: (round_transitions as f64 / secs, round_updates as f64 / secs),
        })?;
        bar.suspend(|| {
            say(&format!(
                "update {:>6}: eval IoU_30 {:.3} ± {:.3}, AD_30 {:.3} ± {:.3}; {:.2} upd/s, {:.1} transitions/s, peak {:.0} MB",
                state.updates,
                rows[rows.len() - 1].eval_iou,
                rows[rows.len() - 1].eval_iou_std,
                rows[rows.len() - 1].eval_ad,
                rows[rows.len() - 1].eval_ad_std,
                round_updates as f64 / secs,
                round_transitions as f64 / secs,
                peak_memory_mb()
            ))
        });
    }
    bar.finish_and_clear();
    save_last(dir, &learner)?;
    Ok(())
}

/// Writes `dir/last.safetensors`: the online network where the run stopped,
/// loadable like `best.safetensors` (`drystack evaluate --checkpoint`).
fn save_last(dir: &Path, learner: &DqnLearner) -> Result<(), String> {
    learner
        .online()
        .save(&dir.join("last.safetensors"))
        .map_err(|e| e.to_string())
}
