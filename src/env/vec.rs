//! `VecStackEnv`: N environments stepped in parallel on rayon's pool.

use super::stack::{Action, EnvConfig, EnvError, Info, Observation, StackEnv, Step};

/// One step of an episode run by [`VecStackEnv::run_episodes`]: the step
/// without its observation.
#[derive(Clone, Debug, PartialEq)]
pub struct StepRecord {
    /// The action taken.
    pub action: Action,
    /// Wall time of the environment step (placing and settling), s; the
    /// one field that differs between runs.
    pub step_seconds: f64,
    /// Reward of the step.
    pub reward: f64,
    /// The episode placed all its rocks.
    pub terminated: bool,
    /// The episode was cut short (see `info.truncation`).
    pub truncated: bool,
    /// The step's information.
    pub info: Info,
}
use super::stack::PreparedStep;
use rayon::prelude::*;
use std::collections::VecDeque;
use std::sync::{Condvar, Mutex};

/// Physics steps one thread runs in one environment before it moves on to
/// the next waiting one, in [`VecStackEnv::step`]: about 1 to 4 ms of work,
/// long beside the cost of a switch and short beside a placement.
pub const PHYSICS_SLICE: u64 = 8;

/// One environment of a vectorised step and, once it has ended, its step.
struct Slot<'a> {
    env: &'a mut StackEnv,
    result: Option<Result<Step, EnvError>>,
}

/// Which environments wait for a thread, and how many have not finished.
struct Board {
    queue: VecDeque<usize>,
    remaining: usize,
}

/// A lock that survives a panicked holder: the board stays consistent
/// (each update is one statement).
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// One thread's share of a vectorised step: take the environment that has
/// waited longest, run one slice, put it back at the end of the queue (or
/// keep it when nobody waits), until every environment has finished.
fn share_slices(slots: &[Mutex<Slot<'_>>], board: &Mutex<Board>, wake: &Condvar) {
    let mut held: Option<usize> = None;
    loop {
        let k = match held.take() {
            Some(k) => k,
            None => {
                let mut b = lock(board);
                loop {
                    if let Some(k) = b.queue.pop_front() {
                        break k;
                    }
                    if b.remaining == 0 {
                        return;
                    }
                    b = wake.wait(b).unwrap_or_else(|p| p.into_inner());
                }
            }
        };
        let mut slot = lock(&slots[k]);
        let out = slot.env.advance_step(PHYSICS_SLICE);
        let finished = match out {
            Ok(None) => false,
            Ok(Some(step)) => {
                slot.result = Some(Ok(step));
                true
            }
            Err(e) => {
                slot.result = Some(Err(e));
                true
            }
        };
        drop(slot);
        let mut b = lock(board);
        if finished {
            b.remaining -= 1;
            if b.remaining == 0 {
                wake.notify_all();
            }
        } else if b.queue.is_empty() {
            held = Some(k);
        } else {
            b.queue.push_back(k);
        }
    }
}

/// N independent [`StackEnv`]s, each with its own physics world, stepped in
/// parallel. Environment k's episodes depend only on its own seed, so the
/// results do not depend on the thread count.
pub struct VecStackEnv {
    envs: Vec<StackEnv>,
}

impl VecStackEnv {
    /// `n` environments with the same configuration.
    pub fn new(config: EnvConfig, n: usize) -> Result<VecStackEnv, EnvError> {
        let envs = (0..n)
            .map(|_| StackEnv::new(config.clone()))
            .collect::<Result<_, _>>()?;
        Ok(VecStackEnv { envs })
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// True with no environment.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The environments.
    pub fn envs(&self) -> &[StackEnv] {
        &self.envs
    }

    /// The environments, taken out (e.g. to keep one's final structure).
    pub fn into_envs(self) -> Vec<StackEnv> {
        self.envs
    }

    /// Resets every environment; environment k gets seed `seed + k`.
    pub fn reset(&mut self, seed: u64) -> Result<Vec<(Observation, Info)>, EnvError> {
        self.envs
            .par_iter_mut()
            .enumerate()
            .map(|(k, e)| e.reset(Some(seed.wrapping_add(k as u64))))
            .collect()
    }

    /// Steps environment k with `actions[k]`, all in parallel. Every
    /// action is checked first: if any environment refuses its action (out
    /// of range, episode over), no environment moves and the error says
    /// which.
    ///
    /// Placements differ in cost (3 to 200+ physics steps) and the call
    /// returns when the slowest ends, so the threads share the environments
    /// [`PHYSICS_SLICE`] physics steps at a time, round robin, rather than
    /// taking one environment each to the end: a long placement then never
    /// waits behind a short one. Slicing changes no result: a placement
    /// pauses only between physics steps.
    pub fn step(&mut self, actions: &[Action]) -> Result<Vec<Step>, EnvError> {
        let some: Vec<Option<Action>> = actions.iter().copied().map(Some).collect();
        Ok(self
            .step_some(&some)?
            .into_iter()
            .map(|s| s.unwrap_or_else(|| unreachable!("every environment was given an action")))
            .collect())
    }

    /// [`VecStackEnv::step`] for the environments given an action; those
    /// given `None` stay as they are and get `None` back (a vector
    /// environment resetting some of its environments in that step, as
    /// Gymnasium's autoreset does).
    pub fn step_some(&mut self, actions: &[Option<Action>]) -> Result<Vec<Option<Step>>, EnvError> {
        if actions.len() != self.envs.len() {
            return Err(EnvError::ActionCount {
                expected: self.envs.len(),
                got: actions.len(),
            });
        }
        let prepared: Vec<Option<PreparedStep>> = self
            .envs
            .par_iter_mut()
            .zip(actions)
            .enumerate()
            .map(|(k, (e, a))| match a {
                Some(a) => e
                    .prepare_step(*a, None)
                    .map(Some)
                    .map_err(|err| EnvError::InEnv(k, Box::new(err))),
                None => Ok(None),
            })
            .collect::<Result<_, _>>()?;
        let begun: Vec<Option<Result<(), EnvError>>> = self
            .envs
            .par_iter_mut()
            .zip(prepared)
            .map(|(e, p)| p.map(|p| e.begin_step(p)))
            .collect();
        // Environments whose placement could not start already have their error.
        let queue: VecDeque<usize> = begun
            .iter()
            .enumerate()
            .filter(|(_, b)| matches!(b, Some(Ok(()))))
            .map(|(k, _)| k)
            .collect();
        let given: Vec<bool> = begun.iter().map(Option::is_some).collect();
        let slots: Vec<Mutex<Slot<'_>>> = self
            .envs
            .iter_mut()
            .zip(begun)
            .map(|(env, b)| {
                Mutex::new(Slot {
                    env,
                    result: b.and_then(|b| b.err()).map(Err),
                })
            })
            .collect();
        let board = Mutex::new(Board {
            remaining: queue.len(),
            queue,
        });
        let wake = Condvar::new();
        // Plain threads, not rayon tasks: a share blocks while the others
        // finish, which must not hold up a rayon thread. The count follows
        // the current rayon pool, so `ThreadPool::install` still sets it.
        let workers = rayon::current_num_threads().min(slots.len()).max(1);
        std::thread::scope(|s| {
            for _ in 1..workers {
                s.spawn(|| share_slices(&slots, &board, &wake));
            }
            share_slices(&slots, &board, &wake);
        });
        slots
            .into_iter()
            .zip(given)
            .map(|(m, given)| {
                let slot = m.into_inner().unwrap_or_else(|p| p.into_inner());
                if !given {
                    return Ok(None);
                }
                slot.result.unwrap_or(Err(EnvError::EpisodeOver)).map(Some)
            })
            .collect()
    }

    /// Environment `k`, to reset or inspect it on its own; `None` past the end.
    pub fn env_mut(&mut self, k: usize) -> Option<&mut StackEnv> {
        self.envs.get_mut(k)
    }

    /// Runs one whole episode in every environment (environment k seeded
    /// `seed + k`) in parallel with no barrier between steps: each
    /// environment asks `policy(k, t, observation)` for its action at step t (0-based) as soon
    /// as its last step ends, so a slow step holds up only its own
    /// environment. This is the fast way to evaluate a policy that acts on
    /// one observation at a time; [`VecStackEnv::step`] is the lock-step
    /// way, for policies that act on a batch. The records, like the
    /// episodes, do not depend on the thread count. The policy's own error
    /// type `E` carries the environment's errors too.
    pub fn run_episodes<F, E>(&mut self, seed: u64, policy: F) -> Result<Vec<Vec<StepRecord>>, E>
    where
        F: Fn(usize, usize, &Observation) -> Result<Action, E> + Sync,
        E: From<EnvError> + Send,
    {
        self.envs
            .par_iter_mut()
            .enumerate()
            .map(|(k, env)| {
                let (mut obs, _) = env.reset(Some(seed.wrapping_add(k as u64)))?;
                let mut records = Vec::new();
                loop {
                    let action = policy(k, records.len(), &obs)?;
                    let t0 = std::time::Instant::now();
                    let step = env.step(action)?;
                    records.push(StepRecord {
                        action,
                        step_seconds: t0.elapsed().as_secs_f64(),
                        reward: step.reward,
                        terminated: step.terminated,
                        truncated: step.truncated,
                        info: step.info,
                    });
                    if step.terminated || step.truncated {
                        return Ok(records);
                    }
                    obs = step.observation;
                }
            })
            .collect()
    }
}
