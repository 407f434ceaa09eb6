//! The cost of the C ABI: the same seeded episodes stepped through
//! `drystack_env_step` and through `StackEnv::step`, for `drystack bench capi`.
//! Not part of the library's API (hidden from its documentation): it lives
//! here because only this layer may call the C functions from Rust.

use super::config::{
    drystack_env_config, drystack_env_config_free, drystack_env_config_new,
    drystack_env_config_set_episode_length,
};
use super::drystack_status;
use super::env::{
    drystack_env, drystack_env_free, drystack_env_new, drystack_env_reset, drystack_env_step,
    drystack_step_result,
};
use crate::env::observe::ACTION_SIDE;
use crate::env::{Action, EnvConfig, EnvError, StackEnv};
use std::time::Instant;

/// Why [`step_cost`] could not measure.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// A C function returned an error status.
    #[error("{0} failed with {1:?}")]
    Status(&'static str, drystack_status),
    /// The Rust environment failed.
    #[error(transparent)]
    Env(#[from] EnvError),
}

/// Seconds per step of `episodes` episodes of `rocks` rocks (seeds 1, 2, …,
/// the actions a fixed sequence over the goal's rows) through the C ABI and
/// through Rust, alternating the two so that both see the same machine:
/// (C ABI, Rust) mean seconds per step, and whether every result agreed.
pub fn step_cost(episodes: usize, rocks: usize) -> Result<(f64, f64, bool), BenchError> {
    let actions: Vec<u32> = (0..rocks as u32)
        .map(|t| ACTION_SIDE as u32 * (30 + 3 * (t % 12)) + 30 + 5 * (t % 9))
        .collect();
    let (mut c_s, mut rust_s, mut steps, mut same) = (0.0, 0.0, 0usize, true);
    for e in 0..episodes {
        let seed = 1 + e as u64;
        // Through the C ABI.
        let mut cfg: *mut drystack_env_config = std::ptr::null_mut();
        let mut env: *mut drystack_env = std::ptr::null_mut();
        // SAFETY: cfg is writable storage for one pointer.
        let st = unsafe { drystack_env_config_new(&mut cfg) };
        if st != drystack_status::DRYSTACK_OK {
            return Err(BenchError::Status("drystack_env_config_new", st));
        }
        // SAFETY: cfg is the live configuration just made; env writable
        // storage for one pointer; cfg freed once, after the environment
        // copied it.
        let made = unsafe {
            let set = drystack_env_config_set_episode_length(cfg, rocks as u32);
            let new = drystack_env_new(cfg, &mut env);
            drystack_env_config_free(cfg);
            (set, new)
        };
        if made.0 != drystack_status::DRYSTACK_OK || made.1 != drystack_status::DRYSTACK_OK {
            // SAFETY: NULL or the environment made above, freed once.
            unsafe { drystack_env_free(env) };
            return Err(BenchError::Status("drystack_env_new", made.1));
        }
        // SAFETY: env is the live environment just made.
        let st = unsafe { drystack_env_reset(env, seed) };
        if st != drystack_status::DRYSTACK_OK {
            // SAFETY: the environment made above, freed once.
            unsafe { drystack_env_free(env) };
            return Err(BenchError::Status("drystack_env_reset", st));
        }
        let mut c_iou = Vec::new();
        for &a in &actions {
            let mut r = std::mem::MaybeUninit::<drystack_step_result>::uninit();
            let t0 = Instant::now();
            // SAFETY: env is live and ours; r is writable storage for one result.
            let st = unsafe { drystack_env_step(env, a, r.as_mut_ptr()) };
            c_s += t0.elapsed().as_secs_f64();
            if st != drystack_status::DRYSTACK_OK {
                // SAFETY: the environment made above, freed once.
                unsafe { drystack_env_free(env) };
                return Err(BenchError::Status("drystack_env_step", st));
            }
            // SAFETY: the call succeeded, so it wrote the result.
            c_iou.push(unsafe { r.assume_init() }.iou);
        }
        // SAFETY: the environment made above, freed once.
        unsafe { drystack_env_free(env) };
        // Through Rust.
        let mut env = StackEnv::new(EnvConfig {
            episode_length: rocks,
            ..EnvConfig::default()
        })?;
        env.reset(Some(seed))?;
        for (&a, &iou) in actions.iter().zip(&c_iou) {
            let t0 = Instant::now();
            let s = env.step(Action::Flat(a as usize))?;
            rust_s += t0.elapsed().as_secs_f64();
            same &= s.info.iou == iou;
        }
        steps += actions.len();
    }
    Ok((c_s / steps as f64, rust_s / steps as f64, same))
}
