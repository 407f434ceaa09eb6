//! The planner's opaque configuration (`drystack_planner_config`): made with
//! the defaults or a named preset, changed by checked setters, copied by the
//! calls that plan. The robust-planning setters are in `noise.rs`.

// cbindgen writes the modules in the order of their `mod` lines, which rustfmt sorts:
// config_planner.rs follows config.rs so that ABI 2's declarations keep their order.

use super::config::invalid;
use super::drystack_status;
use super::guard::{guard, guard_free, str_arg, Failure};
use super::handles::{check, hand_out, take_back, Kind};
use crate::bullet::PhysicsMode;
use crate::plan::{LookaheadConfig, Proposer};
use crate::policy::PolicyName;
use std::ffi::c_char;

/// An opaque planner configuration: the library's defaults (those of
/// `drystack evaluate --policy lookahead`) until a setter changes it. Made
/// by `drystack_planner_config_new`, freed by `drystack_planner_config_free`.
/// Use each from one thread at a time.
#[derive(Clone, Debug)]
pub struct drystack_planner_config {
    pub(crate) candidates: u32,
    pub(crate) proposer: Proposer,
    pub(crate) yaws: u32,
    pub(crate) depth: u32,
    pub(crate) choose_rock: bool,
    pub(crate) iou_weight: f64,
    pub(crate) diou_weight: f64,
    pub(crate) ad_weight: f64,
    pub(crate) value_weight: f64,
    pub(crate) seed: u64,
    /// The trials' physics; `None`: the scene's own.
    pub(crate) physics: Option<PhysicsMode>,
    /// Robust planning's settings (`super::noise`).
    pub(crate) noise_samples: u32,
    pub(crate) noise: Option<crate::env::PlacementNoise>,
    pub(crate) risk: f64,
    pub(crate) screen_samples: u32,
    pub(crate) screen_keep: u32,
}

impl Default for drystack_planner_config {
    fn default() -> Self {
        drystack_planner_config::from_preset(&LookaheadConfig::default())
    }
}

impl drystack_planner_config {
    /// A configuration holding the settings of `d` (seed 0).
    fn from_preset(d: &LookaheadConfig) -> Self {
        drystack_planner_config {
            candidates: d.candidates as u32,
            proposer: d.proposer,
            yaws: d.yaws as u32,
            depth: d.depth as u32,
            choose_rock: d.choose_rock,
            iou_weight: d.iou_weight,
            diou_weight: d.diou_weight,
            ad_weight: d.ad_weight,
            value_weight: d.value_weight,
            seed: 0,
            physics: d.physics,
            noise_samples: d.noise_samples as u32,
            noise: d.noise,
            risk: d.risk,
            screen_samples: d.screen_samples as u32,
            screen_keep: d.screen_keep as u32,
        }
    }

    /// The planner's settings for a scene with `visible_rocks` rocks given.
    pub(crate) fn lookahead(&self, visible_rocks: usize) -> LookaheadConfig {
        LookaheadConfig {
            candidates: self.candidates as usize,
            proposer: self.proposer,
            yaws: self.yaws as usize,
            depth: self.depth as usize,
            visible_rocks,
            choose_rock: self.choose_rock,
            iou_weight: self.iou_weight,
            diou_weight: self.diou_weight,
            ad_weight: self.ad_weight,
            value_weight: self.value_weight,
            // None: the scene's own physics (its environment configuration's).
            physics: self.physics,
            jitter: 0,
            noise_samples: self.noise_samples as usize,
            noise: self.noise,
            risk: self.risk,
            screen_samples: self.screen_samples as usize,
            screen_keep: self.screen_keep as usize,
        }
    }
}

/// `*config` copied, or the defaults for NULL.
///
/// # Safety
/// `config` must be NULL or a pointer from `drystack_planner_config_new`.
pub(crate) unsafe fn planner_config_or_default(
    config: *const drystack_planner_config,
) -> Result<drystack_planner_config, Failure> {
    if config.is_null() {
        return Ok(drystack_planner_config::default());
    }
    let config = check(config, Kind::PlannerConfig, "config")?;
    // SAFETY: a live configuration (checked), used from one thread at a time by contract.
    Ok(unsafe { (*config).clone() })
}

/// Runs `set` on the live planner configuration `config`.
///
/// # Safety
/// `config` must be NULL or a pointer from `drystack_planner_config_new`.
pub(crate) unsafe fn set_planner(
    config: *mut drystack_planner_config,
    set: impl FnOnce(&mut drystack_planner_config) -> Result<(), Failure>,
) -> drystack_status {
    guard(|| {
        let config = check(config, Kind::PlannerConfig, "config")?;
        // SAFETY: a live configuration (checked), used from one thread at a time by contract.
        let c = unsafe { &mut *config };
        set(c)
    })
}

/// A count of 1 to `max`, or the error naming `what`.
fn count(what: &str, n: u32, min: u32, max: u32) -> Result<u32, Failure> {
    if n < min || n > max {
        return Err(invalid(format!("{what} must be in {min}..={max}, got {n}")));
    }
    Ok(n)
}

/// Makes a planner configuration with the library's defaults: 6 proposals
/// at each of 8 yaws, no look-ahead, the cross-correlation proposer, the
/// score IoU_t + 0.5·AD_t, seed 0. Free it with `drystack_planner_config_free`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`; `DRYSTACK_ERR_INTERNAL` for a caught
/// panic.
///
/// # Safety
/// `out` must be NULL or writable storage for one pointer.
#[no_mangle]
pub unsafe extern "C" fn drystack_planner_config_new(
    out: *mut *mut drystack_planner_config,
) -> drystack_status {
    guard(|| {
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        let c = hand_out(drystack_planner_config::default(), Kind::PlannerConfig);
        // SAFETY: non-NULL and writable by contract.
        unsafe { out.write(c) };
        Ok(())
    })
}

/// Makes a planner configuration with the settings of the planner named
/// `name`, as `drystack evaluate --policy` names them: `"lookahead"` (the
/// defaults, as `drystack_planner_config_new`), `"lookahead-learned"`
/// (the shipped network and cross-correlation proposing, the shipped value
/// network valuing; its settings are in `docs/imitation.md`) or
/// `"lookahead-robust"` (each proposal scored over 8 sampled placement
/// errors of the scene's model, or of `drystack_planner_config_set_noise`'s;
/// `docs/planning.md`). The setters then change it as any other. Another
/// name is `DRYSTACK_ERR_INVALID_ARGUMENT`, naming the planners. Added
/// after ABI 2 was frozen (`ffi-tests/abi2/`). Free it with
/// `drystack_planner_config_free`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `name` must be NULL or a NUL-terminated string; `out` NULL or writable
/// storage for one pointer.
#[no_mangle]
pub unsafe extern "C" fn drystack_planner_config_new_preset(
    name: *const c_char,
    out: *mut *mut drystack_planner_config,
) -> drystack_status {
    guard(|| {
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        // SAFETY: NULL or NUL-terminated by contract.
        let name = unsafe { str_arg(name, "name")? };
        let preset = PolicyName::parse(name)
            .ok()
            .and_then(LookaheadConfig::preset)
            .ok_or_else(|| {
                invalid(format!(
                    "{name:?} is not a planner (planners: lookahead, lookahead-learned, lookahead-robust)"
                ))
            })?;
        let c = hand_out(
            drystack_planner_config::from_preset(&preset),
            Kind::PlannerConfig,
        );
        // SAFETY: non-NULL and writable by contract.
        unsafe { out.write(c) };
        Ok(())
    })
}

/// Frees a planner configuration. NULL, and a pointer that is not a live
/// planner configuration, are accepted and ignored.
///
/// # Safety
/// `config` must be NULL or from `drystack_planner_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_planner_config_free(config: *mut drystack_planner_config) {
    guard_free(|| {
        // SAFETY: planner configurations are handed out as drystack_planner_config only.
        drop(unsafe { take_back(config, Kind::PlannerConfig) });
    });
}

/// Proposals per yaw, k (1 to 4096, and k · yaws ≤ 4096 when planning).
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_planner_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_planner_config_set_candidates(
    config: *mut drystack_planner_config,
    k: u32,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_planner(config, |c| {
            c.candidates = count("candidates", k, 1, 4096)?;
            Ok(())
        })
    }
}

/// Yaws per proposal position, n (1 to 4096), evenly spaced over a full turn.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_planner_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_planner_config_set_yaws(
    config: *mut drystack_planner_config,
    n: u32,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_planner(config, |c| {
            c.yaws = count("yaws", n, 1, 4096)?;
            Ok(())
        })
    }
}

/// Rocks each simulation places after the proposal (0 to 64): the caller's
/// next rocks first, then stand-ins drawn from the scene's rocks.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_planner_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_planner_config_set_depth(
    config: *mut drystack_planner_config,
    depth: u32,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_planner(config, |c| {
            c.depth = count("depth", depth, 0, 64)?;
            Ok(())
        })
    }
}

/// Where the proposals come from: a `drystack_proposer` value.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_planner_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_planner_config_set_proposer(
    config: *mut drystack_planner_config,
    proposer: i32,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_planner(config, |c| {
            c.proposer = match proposer {
                0 => Proposer::CrossCorrelation,
                1 => Proposer::Learned,
                p => {
                    return Err(invalid(format!(
                        "unknown proposer {p} (0: cross-correlation, 1: learned)"
                    )))
                }
            };
            Ok(())
        })
    }
}

/// Nonzero: the planner may choose which of the given rocks to place.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_HANDLE`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_planner_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_planner_config_set_choose_rock(
    config: *mut drystack_planner_config,
    on: i32,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_planner(config, |c| {
            c.choose_rock = on != 0;
            Ok(())
        })
    }
}

/// The weights of IoU_t, DIoU_t and AD_t in the score of a simulated
/// outcome (finite).
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_planner_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_planner_config_set_score(
    config: *mut drystack_planner_config,
    iou_weight: f64,
    diou_weight: f64,
    ad_weight: f64,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_planner(config, |c| {
            if ![iou_weight, diou_weight, ad_weight]
                .iter()
                .all(|w| w.is_finite())
            {
                return Err(invalid("the score's weights must be finite"));
            }
            (c.iou_weight, c.diou_weight, c.ad_weight) = (iou_weight, diou_weight, ad_weight);
            Ok(())
        })
    }
}

/// The weight of the shipped network's value of the state each simulated
/// placement leaves, added to its score (finite; 0 by default: no network).
/// Added after ABI 2 was frozen (`ffi-tests/abi2/`).
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_planner_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_planner_config_set_value_weight(
    config: *mut drystack_planner_config,
    weight: f64,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_planner(config, |c| {
            if !weight.is_finite() {
                return Err(invalid(format!(
                    "the value's weight must be finite, got {weight}"
                )));
            }
            c.value_weight = weight;
            Ok(())
        })
    }
}

/// The seed of the stand-in rocks of the look-ahead.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_HANDLE`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_planner_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_planner_config_set_seed(
    config: *mut drystack_planner_config,
    seed: u64,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_planner(config, |c| {
            c.seed = seed;
            Ok(())
        })
    }
}
