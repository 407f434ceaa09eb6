//! C ABI for placement error: the environment's model of a robot's error,
//! and the planner's robust settings (sampled executions, risk, screening,
//! its own model). Each setter checks its value and refuses a bad one with
//! nothing changed (`docs/robust.md`).

use super::config::{drystack_env_config, invalid, set_env};
use super::config_planner::{drystack_planner_config, set_planner};
use super::drystack_status;
use super::env::{drystack_env, env_mut};
use super::guard::{guard, Failure};
use crate::bullet::PhysicsMode;
use crate::env::PlacementNoise;

/// The robot's placement error, a Gaussian model: σ of the position along
/// each horizontal axis (m), of the yaw (rad) and of a tilt about a random
/// horizontal axis (rad). Each step of an environment made from this
/// configuration then executes the commanded placement moved by a draw from
/// the environment's own error stream (seeded by the episode's seed, apart
/// from the rocks' and the goal's), and a scene's planner plans for it
/// unless its own configuration names another model. All zero (the
/// default): exact placing. A σ that is NaN or negative, a position σ over
/// a tenth of the site's shorter side, or an angle σ over 45° (π/4) is
/// DRYSTACK_ERR_INVALID_ARGUMENT naming the value, with nothing changed.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_config_set_placement_noise(
    config: *mut drystack_env_config,
    position_m: f64,
    yaw_rad: f64,
    tilt_rad: f64,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_env(config, |c| {
            let noise = PlacementNoise {
                position: position_m,
                yaw: yaw_rad,
                tilt: tilt_rad,
            };
            noise
                .validate(c.site.width().min(c.site.depth()))
                .map_err(|e| invalid(e.to_string()))?;
            c.placement_noise = noise;
            Ok(())
        })
    }
}

/// Robust planning: each proposal is simulated under `samples` placement
/// errors drawn from the planner's model (the scene's,
/// `drystack_env_config_set_placement_noise`, unless
/// `drystack_planner_config_set_noise` names one), every proposal meeting
/// the same errors, and scored by the mean of the outcomes less `risk`
/// times their standard deviation. `samples` 0 (the default of
/// `"lookahead"`) simulates each proposal once, as commanded; at most 64.
/// A `risk` that is not finite is DRYSTACK_ERR_INVALID_ARGUMENT.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_planner_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_planner_config_set_robust(
    config: *mut drystack_planner_config,
    samples: u32,
    risk: f64,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_planner(config, |c| {
            if samples as usize > crate::plan::MAX_NOISE_SAMPLES {
                return Err(invalid(format!("samples must be in 0..=64, got {samples}")));
            }
            if !risk.is_finite() {
                return Err(invalid(format!("risk must be finite, got {risk}")));
            }
            c.noise_samples = samples;
            c.risk = risk;
            Ok(())
        })
    }
}

/// The placement-error model the planner samples (σ of the position along
/// each horizontal axis in m, of the yaw and of the tilt in rad), instead
/// of the scene's: a planner may plan for the robot's error where the
/// scene's simulation places exactly. Bad values as for
/// `drystack_env_config_set_placement_noise` (the position's bound checked
/// against the scene's site when planning) are
/// DRYSTACK_ERR_INVALID_ARGUMENT, with nothing changed.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_planner_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_planner_config_set_noise(
    config: *mut drystack_planner_config,
    position_m: f64,
    yaw_rad: f64,
    tilt_rad: f64,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_planner(config, |c| {
            let noise = PlacementNoise {
                position: position_m,
                yaw: yaw_rad,
                tilt: tilt_rad,
            };
            noise
                .validate(f64::INFINITY)
                .map_err(|e| invalid(e.to_string()))?;
            c.noise = Some(noise);
            Ok(())
        })
    }
}

/// Makes the planner sample the scene's own placement-error model again
/// (undoes `drystack_planner_config_set_noise`).
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_HANDLE`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_planner_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_planner_config_use_scene_noise(
    config: *mut drystack_planner_config,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_planner(config, |c| {
            c.noise = None;
            Ok(())
        })
    }
}

/// Robust planning's screening: every proposal is simulated on its first
/// `samples` errors, and only the `keep` best of them (by the mean of those)
/// go on to the rest. `samples` 0 drops none; with `samples` > 0, `keep` 0
/// is DRYSTACK_ERR_INVALID_ARGUMENT.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_planner_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_planner_config_set_screening(
    config: *mut drystack_planner_config,
    samples: u32,
    keep: u32,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_planner(config, |c| {
            if samples > 0 && keep == 0 {
                return Err(invalid(
                    "keep must be at least 1 when samples drops proposals",
                ));
            }
            c.screen_samples = samples;
            c.screen_keep = keep;
            Ok(())
        })
    }
}

/// The physics of the planner's trial placements: -1 the scene's own (the
/// default of `"lookahead"`), or a `drystack_physics` value (`"lookahead-robust"`
/// simulates its samples in the fast mode). Another value is
/// DRYSTACK_ERR_INVALID_ARGUMENT.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_planner_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_planner_config_set_physics(
    config: *mut drystack_planner_config,
    physics: i32,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_planner(config, |c| {
            c.physics = match physics {
                -1 => None,
                0 => Some(PhysicsMode::Exact),
                1 => Some(PhysicsMode::Fast),
                m => {
                    return Err(invalid(format!(
                        "unknown physics {m} (-1: the scene's, 0: exact, 1: fast)"
                    )))
                }
            };
            Ok(())
        })
    }
}

/// A placement's error: how far the executed placement was from the
/// commanded one (see `drystack_env_last_placement_error`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct drystack_placement_error {
    /// Position error along x, m.
    pub dx: f64,
    /// Position error along y, m.
    pub dy: f64,
    /// Yaw error, rad, counter-clockwise seen from above.
    pub dyaw: f64,
    /// Tilt, rad, about the horizontal axis at `tilt_axis`.
    pub tilt: f64,
    /// The tilt axis's direction in the horizontal plane, rad from +x.
    pub tilt_axis: f64,
    /// 1 when the step placed exactly (no placement-error model): the
    /// other fields are then zero.
    pub exact: i32,
}

/// The placement error the environment's last step was executed with
/// (`drystack_env_config_set_placement_noise`): the executed placement is
/// the commanded one moved by (dx, dy), turned by dyaw and tilted. Before
/// the first step of an episode, or when placing is exact, `*out` has
/// `exact` 1 and zeros.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_HANDLE`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `env` must be a live environment; `out` writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_last_placement_error(
    env: *mut drystack_env,
    out: *mut drystack_placement_error,
) -> drystack_status {
    guard(|| {
        // SAFETY: by contract.
        let e = unsafe { env_mut(env)? };
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        let r = match e.last_error {
            Some(p) => drystack_placement_error {
                dx: p.dx,
                dy: p.dy,
                dyaw: p.dyaw,
                tilt: p.tilt,
                tilt_axis: p.tilt_axis,
                exact: 0,
            },
            None => drystack_placement_error {
                exact: 1,
                ..drystack_placement_error::default()
            },
        };
        // SAFETY: non-NULL and writable by contract.
        unsafe { out.write(r) };
        Ok(())
    })
}
