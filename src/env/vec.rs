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
use rayon::prelude::*;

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

    /// Resets every environment; environment k gets seed `seed + k`.
    pub fn reset(&mut self, seed: u64) -> Result<Vec<(Observation, Info)>, EnvError> {
        self.envs
            .par_iter_mut()
            .enumerate()
            .map(|(k, e)| e.reset(Some(seed.wrapping_add(k as u64))))
            .collect()
    }

    /// Steps environment k with `actions[k]`, all in parallel.
    pub fn step(&mut self, actions: &[Action]) -> Result<Vec<Step>, EnvError> {
        if actions.len() != self.envs.len() {
            return Err(EnvError::ActionCount {
                expected: self.envs.len(),
                got: actions.len(),
            });
        }
        self.envs
            .par_iter_mut()
            .zip(actions)
            .map(|(e, &a)| e.step(a))
            .collect()
    }

    /// Runs one whole episode in every environment (environment k seeded
    /// `seed + k`) in parallel with no barrier between steps: each
    /// environment asks `policy(k, t, observation)` for its action at step t (0-based) as soon
    /// as its last step ends, so a slow step holds up only its own
    /// environment. This is the fast way to evaluate a policy that acts on
    /// one observation at a time; [`VecStackEnv::step`] is the lock-step
    /// way, for policies that act on a batch. The records, like the
    /// episodes, do not depend on the thread count.
    pub fn run_episodes<F>(
        &mut self,
        seed: u64,
        policy: F,
    ) -> Result<Vec<Vec<StepRecord>>, EnvError>
    where
        F: Fn(usize, usize, &Observation) -> Result<Action, EnvError> + Sync,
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
