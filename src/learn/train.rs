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
use super::dqn::{net_over, DqnLearner};
use super::error::TrainError;
use super::log::{append, peak_memory_mb};
use super::TrainConfig;
use crate::env::EnvConfig;
use crate::policy::qnet::{QModel, QNet, QPolicy};
use candle_core::{Device, Tensor};
use indicatif::ProgressBar;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::time::Instant;

pub use super::log::{evaluate, EvalResult, LogRow, Times};
use super::round::{LearnTimes, LearnerSnapshot, Learning, Linker};
pub use super::setup::TrainOptions;
use super::setup::{
    make_collectors, measure_baselines, memories, open_logs, progress_bar, resume_point, say,
};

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

/// The caller's hook after each evaluation; its error stops the run as
/// [`TrainError::Hook`].
pub type EvalHook<'a> =
    dyn FnMut(&EvalEvent) -> Result<(), Box<dyn std::error::Error + Send + Sync>> + 'a;

/// Trains as `config` says, into `opts.dir`: `log.csv`, `events.csv`,
/// `baselines.json`, `checkpoints/` (the last few), `best.safetensors` (the
/// best evaluated network, [`QModel`]'s format) and `config.json`.
/// `on_eval` runs after every evaluation (the command line draws the
/// learning curve there).
pub fn train(
    config: TrainConfig,
    opts: &TrainOptions,
    on_eval: &mut EvalHook<'_>,
) -> Result<(), TrainError> {
    let mut trainer = Trainer::start(config, opts)?;
    while trainer.state.updates < trainer.config.updates {
        if trainer.out_of_time()? {
            break;
        }
        let round = trainer.next_round();
        let (learned, gathered) = trainer.collect_and_learn(&round)?;
        trainer.store(&round, learned, gathered)?;
        trainer.show_progress(&round);
        let diverged = learned.is_none();
        let at_eval = round.updates > 0
            && (trainer.state.updates % trainer.config.eval_period == 0
                || trainer.state.updates >= trainer.config.updates);
        let guard_due = round.updates > 0
            && trainer.state.updates - trainer.last_guard >= trainer.config.guard_period;
        if !(at_eval || diverged || guard_due) {
            continue;
        }
        let healthy = trainer.guard(diverged)?;
        if !at_eval || (!healthy && trainer.good.is_some()) {
            continue;
        }
        trainer.evaluate_and_checkpoint(on_eval)?;
    }
    trainer.bar.finish_and_clear();
    save_last(&opts.dir, &trainer.learning.learner)
}

/// What one round does: who acts, how many steps each collector takes and
/// how many updates the learner makes meanwhile.
struct Round {
    demo_phase: bool,
    warm_phase: bool,
    eps: f64,
    beta: f64,
    steps_each: usize,
    updates: u64,
}

/// What a collector hands in: its steps and where its time went.
type Collected = (Vec<Gathered>, CollectTimes);

/// A run in progress: everything the loop of [`train`] reads and changes.
struct Trainer<'o> {
    opts: &'o TrainOptions,
    config: TrainConfig,
    device: Device,
    state: TrainState,
    learning: Learning,
    collectors: Vec<Collector>,
    eval_env: EnvConfig,
    rows: Vec<LogRow>,
    baselines: Vec<EvalResult>,
    bar: ProgressBar,
    times: Times,
    demo_linker: Linker,
    linker: Linker,
    returns: Vec<f64>,
    good: Option<LearnerSnapshot>,
    probe: Option<(Tensor, Tensor)>,
    /// The advantage map's spread on the probe states at the last guard.
    probe_spread: f32,
    last_guard: u64,
    last_checkpoint: u64,
    last_eval: String,
    round_transitions: u64,
    round_updates: u64,
    this_start: Instant,
    wall_before: f64,
    /// After a resume the warm-up acts with the current policy rather
    /// than at random.
    resuming: bool,
}

/// The run's settings: the checkpoint's when resuming (`resumed`), else
/// `config`, with the options' overrides, checked, reported and written to
/// `config.json`.
fn settings(
    mut config: TrainConfig,
    opts: &TrainOptions,
    resumed: Option<&TrainConfig>,
) -> Result<TrainConfig, TrainError> {
    if let Some(c) = resumed {
        config = c.clone();
    }
    if let Some(u) = opts.updates {
        config.updates = u;
    }
    if let Some(p) = opts.physics {
        config.physics = p;
    }
    config.validate()?;
    say(
        opts,
        &format!(
            "{} collectors on {} physics; evaluations on exact physics",
            config.collectors, config.physics
        ),
    );
    super::write_json(&opts.dir.join("config.json"), &config)?;
    Ok(config)
}

impl<'o> Trainer<'o> {
    /// The learner (fresh or from the latest checkpoint), the collectors,
    /// the memories, the log files and the baselines.
    fn start(config: TrainConfig, opts: &'o TrainOptions) -> Result<Trainer<'o>, TrainError> {
        let dir = &opts.dir;
        let ckpt_dir = dir.join("checkpoints");
        std::fs::create_dir_all(&ckpt_dir).map_err(|source| TrainError::CreateDir {
            path: ckpt_dir.clone(),
            source,
        })?;
        let device = crate::policy::qnet::device(&opts.device)?;
        let resumed = resume_point(opts, &ckpt_dir, &device)?;
        let config = settings(config, opts, resumed.as_ref().map(|c| &c.config))?;
        let model = match (&opts.init, &resumed) {
            (Some(path), None) => {
                say(
                    opts,
                    &format!("starting from the weights of {}", path.display()),
                );
                QModel::load(path, Some(&config.net), &device)?
            }
            _ => QModel::new(&config.net, opts.seed, &device)?,
        };
        let mut learner = DqnLearner::new(model, config.dqn.clone(), &device)?;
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
            learner.restore(&c.online, &c.target, &c.optimizer, c.state.updates, &device)?;
            learner.set_learning_rate(c.state.learning_rate);
            state = c.state.clone();
            let (s, p) = state.rng.parts()?;
            rng = ChaCha8Rng::from_seed(s);
            rng.set_word_pos(p);
        }
        let collectors = make_collectors(&config, opts.seed, &state)?;
        let (memory, demos) = memories(&config, opts, resumed.as_ref())?;
        let rows = open_logs(dir, resumed.is_some(), state.updates)?;
        let eval_env = EnvConfig {
            episode_length: config.episode_length,
            ..EnvConfig::default()
        };
        let baselines = measure_baselines(opts, &config, &eval_env)?;
        let bar = progress_bar(opts, config.updates, state.updates)?;
        let n = collectors.len();
        Ok(Trainer {
            opts,
            device,
            learning: Learning {
                learner,
                memory,
                demos,
                rng,
                loss_sum: 0.0,
                margin_sum: 0.0,
                loss_n: 0,
            },
            collectors,
            eval_env,
            rows,
            baselines,
            bar,
            times: Times::default(),
            demo_linker: Linker::new(n),
            linker: Linker::new(n),
            returns: Vec::new(),
            good: None,
            probe: None,
            probe_spread: f32::NAN,
            last_guard: state.updates,
            last_checkpoint: state.updates,
            last_eval: String::from("-"),
            round_transitions: 0,
            round_updates: 0,
            this_start: Instant::now(),
            wall_before: state.wall_s,
            resuming: resumed.is_some(),
            config,
            state,
        })
    }

    /// At the wall-time limit: a checkpoint (unless one was just written),
    /// `last.safetensors`, and true.
    fn out_of_time(&mut self) -> Result<bool, TrainError> {
        let Some(max) = self.opts.max_wall_s else {
            return Ok(false);
        };
        if self.this_start.elapsed().as_secs_f64() < max {
            return Ok(false);
        }
        if self.state.updates > self.last_checkpoint {
            self.state.wall_s = self.wall_before + self.this_start.elapsed().as_secs_f64();
            self.write_checkpoint()?;
        }
        save_last(&self.opts.dir, &self.learning.learner)?;
        say(
            self.opts,
            &format!(
                "wall-time limit reached: stopped at update {} with a checkpoint",
                self.state.updates
            ),
        );
        Ok(true)
    }

    /// The phase, ε, β and sizes of the next round.
    fn next_round(&self) -> Round {
        let c = &self.config;
        let demo_phase = self.learning.demos.states_pushed() < c.demo_transitions as u64;
        let warm_phase = !demo_phase && self.learning.memory.len() < c.warmup_transitions;
        let (steps_each, updates) = if demo_phase || warm_phase {
            (c.episode_length, 0u64)
        } else {
            let left_to_eval = c.eval_period - self.state.updates % c.eval_period;
            let n = c
                .round_updates
                .min(left_to_eval)
                .min(c.updates - self.state.updates);
            (
                ((n as usize * c.transitions_per_update) / self.collectors.len()).max(1),
                n,
            )
        };
        Round {
            demo_phase,
            warm_phase,
            eps: c.epsilon.at(self.state.updates),
            beta: c.beta.at(self.state.updates),
            steps_each,
            updates,
        }
    }

    /// One round: the collectors on their threads with the round's
    /// starting weights, the learner here. `None` for the learner's part
    /// when its loss diverged.
    fn collect_and_learn(
        &mut self,
        round: &Round,
    ) -> Result<(Option<LearnTimes>, Vec<Collected>), TrainError> {
        let weights = self.learning.learner.online_weights()?;
        let acting_net: QNet = net_over(&self.config.net, &weights, &self.device)?;
        let acting = if round.demo_phase {
            Acting::Demonstrate
        } else if round.warm_phase && !self.resuming {
            Acting::Random
        } else {
            Acting::Greedy(&acting_net, round.eps)
        };
        let round_start = Instant::now();
        let Trainer {
            collectors,
            learning,
            config,
            state,
            device,
            ..
        } = self;
        let (learned, gathered) = std::thread::scope(|scope| {
            let handles: Vec<_> = collectors
                .iter_mut()
                .map(|c| {
                    let dev = device.clone();
                    let steps = round.steps_each;
                    scope.spawn(move || {
                        let mut t = CollectTimes::default();
                        c.collect(steps, acting, &dev, &mut t).map(|g| (g, t))
                    })
                })
                .collect();
            let learned = learning.updates(round.updates, round.beta, config, state, device);
            let gathered: Vec<Result<Collected, TrainError>> = handles
                .into_iter()
                .enumerate()
                .map(|(k, h)| h.join().unwrap_or(Err(TrainError::CollectorPanicked(k))))
                .collect();
            (learned, gathered)
        });
        let learned = match learned {
            Ok(l) => Some(l),
            Err(TrainError::Diverged { .. }) => None,
            Err(e) => return Err(e),
        };
        if round.updates > 0 {
            self.times.learning_s += round_start.elapsed().as_secs_f64();
            self.times.learning_updates += round.updates;
            self.times.learning_transitions += (round.steps_each * self.collectors.len()) as u64;
        }
        let gathered = gathered.into_iter().collect::<Result<Vec<_>, _>>()?;
        Ok((learned, gathered))
    }

    /// Hands the round's transitions to the memories in collector order,
    /// and takes the probe states once there are some.
    fn store(
        &mut self,
        round: &Round,
        learned: Option<LearnTimes>,
        gathered: Vec<Collected>,
    ) -> Result<(), TrainError> {
        if let Some((r, u)) = learned {
            self.times.replay_s += r;
            self.times.update_s += u;
        }
        for (k, (g, t)) in gathered.into_iter().enumerate() {
            self.times.env_s += t.env_s;
            self.times.act_s += t.act_s;
            self.state.transitions += g.len() as u64;
            self.round_transitions += g.len() as u64;
            self.returns
                .extend(g.iter().filter_map(|x| x.episode_return));
            if round.demo_phase {
                self.demo_linker.insert(k, &mut self.learning.demos, &g)?;
            } else {
                self.linker.insert(k, &mut self.learning.memory, &g)?;
            }
        }
        self.round_updates += round.updates;
        let demos = &self.learning.demos;
        if round.demo_phase && demos.states_pushed() >= self.config.demo_transitions as u64 {
            // The demonstrator's episodes end here; the agent starts afresh.
            for c in &mut self.collectors {
                c.drop_episode();
            }
            self.demo_linker = Linker::new(self.collectors.len());
        }
        let memory = &self.learning.memory;
        if self.probe.is_none() && (!demos.is_empty() || memory.len() >= 16) {
            let src = if demos.is_empty() { memory } else { demos };
            let slots: Vec<usize> = (0..16).collect();
            if let Ok(b) = src.batch(&slots, false, &self.device) {
                self.probe = Some((b.m, b.n));
            }
        }
        Ok(())
    }

    fn show_progress(&self, round: &Round) {
        let secs = self.this_start.elapsed().as_secs_f64().max(1e-9);
        self.bar.set_position(self.state.updates);
        self.bar.set_message(format!(
            "{:.2} upd/s {:.1} tr/s ε {:.3} loss {:.4} eval {}{}",
            self.round_updates as f64 / secs,
            self.round_transitions as f64 / secs,
            round.eps,
            self.learning.mean_losses().0,
            self.last_eval,
            if round.demo_phase {
                " (demonstrations)"
            } else if round.warm_phase {
                " (warm-up)"
            } else {
                ""
            }
        ));
    }

    /// The breakdown check on the fixed probe states: a diverged loss, a
    /// dead layer or a collapsed value map halves the learning rate and
    /// restores the last healthy weights; healthy weights are kept as
    /// those. True when healthy.
    fn guard(&mut self, diverged: bool) -> Result<bool, TrainError> {
        self.last_guard = self.state.updates;
        let learner = &mut self.learning.learner;
        let (activity, spread) = match &self.probe {
            Some((m, n)) => learner.online().net.activity(m, n)?,
            None => (Vec::new(), f32::NAN),
        };
        let dead: Vec<&str> = activity
            .iter()
            .filter(|(_, a)| *a == 0.0)
            .map(|(n, _)| n.as_str())
            .collect();
        let collapsed = spread.is_finite() && spread < 1e-5;
        self.probe_spread = spread;
        if !(diverged || !dead.is_empty() || collapsed) {
            self.good = Some(self.learning.snapshot(self.state.updates)?);
            return Ok(true);
        }
        let why = if diverged {
            "non-finite loss".to_string()
        } else if !dead.is_empty() {
            format!("dead layers {}", dead.join(" "))
        } else {
            format!("value map collapsed (spread {spread:.2e})")
        };
        self.state.breakdowns += 1;
        let floor = self.config.dqn.learning_rate / 16.0;
        let lr = (learner.learning_rate() * 0.5).max(floor);
        let restored = match &self.good {
            Some((o, t, a, at)) => {
                learner.restore(o, t, a, self.state.updates, &self.device)?;
                format!("restored the weights of update {at}")
            }
            None => "no healthy weights to restore yet".to_string(),
        };
        learner.set_learning_rate(lr);
        self.state.learning_rate = lr;
        let wall = self.wall_before + self.this_start.elapsed().as_secs_f64();
        let line = format!(
            "{},{:.1},breakdown: {why}; {restored}; learning rate now {lr:.3e}",
            self.state.updates, wall
        );
        append(&self.opts.dir.join("events.csv"), &line)?;
        self.bar.suspend(|| {
            say(
                self.opts,
                &format!(
                    "update {}: breakdown ({why}); {restored}; learning rate {lr:.3e}",
                    self.state.updates
                ),
            )
        });
        Ok(false)
    }

    /// The greedy policy on the evaluation episodes, a row of the log, the
    /// best network, a checkpoint and the caller's hook.
    fn evaluate_and_checkpoint(&mut self, on_eval: &mut EvalHook<'_>) -> Result<(), TrainError> {
        let wall = self.wall_before + self.this_start.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let policy = QPolicy::new(
            self.learning.learner.online().net.clone(),
            self.device.clone(),
        );
        let eval = evaluate(
            &self.eval_env,
            self.config.eval_episodes,
            self.config.eval_seed,
            "learned",
            &|_| Box::new(policy.clone()),
        )?;
        self.times.eval_s += t0.elapsed().as_secs_f64();
        let row = self.log_row(wall, &eval);
        self.learning.loss_sum = 0.0;
        self.learning.margin_sum = 0.0;
        self.learning.loss_n = 0;
        self.returns.clear();
        let opts = self.opts;
        let dir = &opts.dir;
        append(&dir.join("log.csv"), &row.csv())?;
        self.last_eval = format!("IoU {:.3} AD {:.3}", row.eval_iou, row.eval_ad);
        if self.state.best_score.is_none_or(|b| row.score() > b) {
            self.state.best_score = Some(row.score());
            self.learning
                .learner
                .online()
                .save(&dir.join("best.safetensors"))?;
        }
        self.rows.push(row);
        self.times.wall_s = self.this_start.elapsed().as_secs_f64();
        self.state.wall_s = wall;
        self.write_checkpoint()?;
        self.last_checkpoint = self.state.updates;
        let secs = self.this_start.elapsed().as_secs_f64().max(1e-9);
        let rates = (
            self.round_transitions as f64 / secs,
            self.round_updates as f64 / secs,
        );
        on_eval(&EvalEvent {
            rows: &self.rows,
            baselines: &self.baselines,
            dir,
            times: self.times,
            rates,
        })
        .map_err(TrainError::Hook)?;
        let last = &self.rows[self.rows.len() - 1];
        self.bar.suspend(|| {
            say(self.opts, &format!(
                "update {:>6}: eval IoU_30 {:.3} ± {:.3}, AD_30 {:.3} ± {:.3}; {:.2} upd/s, {:.1} transitions/s, peak {:.0} MB",
                self.state.updates,
                last.eval_iou,
                last.eval_iou_std,
                last.eval_ad,
                last.eval_ad_std,
                rates.1,
                rates.0,
                peak_memory_mb()
            ))
        });
        Ok(())
    }

    fn log_row(&self, wall: f64, eval: &EvalResult) -> LogRow {
        let (loss, margin_loss) = self.learning.mean_losses();
        LogRow {
            update: self.state.updates,
            transitions: self.state.transitions,
            wall_s: wall,
            loss,
            margin_loss,
            epsilon: self.config.epsilon.at(self.state.updates),
            beta: self.config.beta.at(self.state.updates),
            learning_rate: self.learning.learner.learning_rate(),
            train_return: if self.returns.is_empty() {
                f64::NAN
            } else {
                self.returns.iter().sum::<f64>() / self.returns.len() as f64
            },
            eval_iou: eval.iou,
            eval_iou_std: eval.iou_std,
            eval_ad: eval.ad,
            eval_ad_std: eval.ad_std,
            q_spread: self.probe_spread as f64,
        }
    }

    /// Writes the checkpoint of the state (with the random streams and the
    /// learner's weights and optimiser; the replay memories too when asked)
    /// and keeps the newest `keep_checkpoints`.
    fn write_checkpoint(&mut self) -> Result<(), TrainError> {
        let l = &self.learning;
        let state = &mut self.state;
        state.rng = RngState::new(l.rng.get_seed(), l.rng.get_word_pos());
        state.collectors = self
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
        state.learning_rate = l.learner.learning_rate();
        let ck = Checkpoint {
            config: self.config.clone(),
            state: state.clone(),
            online: l.learner.online_weights()?,
            target: l.learner.target_weights().clone(),
            optimizer: l.learner.optimizer_state()?,
        };
        let dir = &self.opts.dir;
        if self.opts.save_replay {
            l.memory.save(&dir.join("replay.bin"), state.updates)?;
            l.demos.save(&dir.join("demos.bin"), state.updates)?;
        }
        let ckpt_dir = dir.join("checkpoints");
        ck.save(&ckpt_dir.join(checkpoint::file_name(state.updates)))?;
        // keep_checkpoints ≥ 1 (validated): the one just written stays.
        checkpoint::prune(&ckpt_dir, self.config.keep_checkpoints);
        Ok(())
    }
}

/// Writes `dir/last.safetensors`: the online network where the run stopped,
/// loadable like `best.safetensors` (`drystack evaluate --checkpoint`).
fn save_last(dir: &Path, learner: &DqnLearner) -> Result<(), TrainError> {
    Ok(learner.online().save(&dir.join("last.safetensors"))?)
}
