//! `VecStackEnv`: N environments stepped in parallel on rayon's pool.

use super::stack::{Action, EnvConfig, EnvError, Info, Observation, StackEnv, Step};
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
}
