//! The shipped learned policy and policies by name.
//!
//! `models/cpu-v1.safetensors` is the best network of the `cpu` preset's
//! run (see `models/README.md` for its training log, learning curve and
//! evaluation); it is embedded in the library, so `learned` needs no file.

use super::qnet::QPolicy;
use super::{Baseline, BaselineKind, Policy, PolicyError};

/// The bytes of `models/cpu-v1.safetensors`.
pub const CPU_V1: &[u8] = include_bytes!("../../models/cpu-v1.safetensors");

/// The policy named `name`: "learned" (the shipped network's greedy
/// policy) or a baseline ("random", "random-goal", "cross-correlation",
/// "height", "difference"), seeded with `seed` where it draws at random.
pub fn by_name(name: &str, seed: u64) -> Result<Box<dyn Policy>, PolicyError> {
    if name == "learned" {
        let p = QPolicy::learned().map_err(|e| PolicyError::Network(e.to_string()))?;
        return Ok(Box::new(p));
    }
    Ok(Box::new(Baseline::new(
        BaselineKind::from_name(name)?,
        seed,
    )))
}
