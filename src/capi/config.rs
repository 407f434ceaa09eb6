//! Opaque configurations of the environment and of the planner. A
//! configuration is made with the defaults (`_new`), changed by setters that
//! check their value and refuse a bad one with nothing changed, and read by
//! the calls that take it; `_free` accepts NULL. An option added in a later
//! release is a new setter, so a program built against this header runs
//! unchanged against a newer library (`docs/c-api.md`, "Compatibility").

use super::drystack_status;
use super::guard::{guard, guard_free, Failure};
use super::handles::{check, hand_out, take_back, Kind};
use crate::bullet::{PhysicsMode, PhysicsSettings};
use crate::env::{EnvConfig, RewardMetric};
use crate::rock::RockSet;

/// Rocks an environment draws from.
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum drystack_rocks {
    /// The held-out evaluation rocks of the standard set (550).
    DRYSTACK_ROCKS_STANDARD_TEST = 0,
    /// The training rocks of the standard set (4950).
    DRYSTACK_ROCKS_STANDARD_TRAIN = 1,
    /// All 5500 standard rocks.
    DRYSTACK_ROCKS_STANDARD_ALL = 2,
}

/// Reward metrics (`drystack_env_config_set_reward_metric`).
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum drystack_metric {
    /// Intersection over union.
    DRYSTACK_METRIC_IOU = 0,
    /// Occupancy ratio.
    DRYSTACK_METRIC_OR = 1,
    /// Discounted IoU.
    DRYSTACK_METRIC_DIOU = 2,
    /// Discounted occupancy ratio.
    DRYSTACK_METRIC_DOR = 3,
}

/// Physics modes (`drystack_env_config_set_physics`).
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum drystack_physics {
    /// PyBullet's multibody world, bit for bit (the thesis's numbers).
    DRYSTACK_PHYSICS_EXACT = 0,
    /// Plain rigid bodies: faster per core, with the same statistics
    /// (measured in docs/performance.md).
    DRYSTACK_PHYSICS_FAST = 1,
}

/// Where the planner's proposals come from (`drystack_planner_config_set_proposer`).
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum drystack_proposer {
    /// The cross-correlation baseline's value map (its k best local minima
    /// inside the goal).
    DRYSTACK_PROPOSER_CROSS_CORRELATION = 0,
    /// The shipped network's Q values (the learned policy).
    DRYSTACK_PROPOSER_LEARNED = 1,
}

/// An opaque environment configuration: the thesis's evaluation setting
/// until a setter changes it. Made by `drystack_env_config_new`, freed by
/// `drystack_env_config_free`; the environments, scenes and drops made from
/// it copy it, so it may be changed or freed afterwards. Use each from one
/// thread at a time.
#[derive(Clone, Debug)]
pub struct drystack_env_config {
    pub(crate) episode_length: u32,
    pub(crate) time_step: f64,
    pub(crate) goal_ratio: f64,
    pub(crate) reward_metric: RewardMetric,
    pub(crate) reward_scale: f64,
    pub(crate) rocks: drystack_rocks,
    pub(crate) solver_iterations: i32,
    pub(crate) reference_heights: bool,
    pub(crate) physics: PhysicsMode,
    pub(crate) place_time_limit: f64,
    pub(crate) site: crate::env::Site,
    pub(crate) ground: Option<crate::env::ground::Ground>,
    pub(crate) placement_noise: crate::env::PlacementNoise,
}

impl Default for drystack_env_config {
    fn default() -> Self {
        let d = EnvConfig::default();
        drystack_env_config {
            episode_length: d.episode_length as u32,
            time_step: d.physics.time_step,
            goal_ratio: d.goal_ratio,
            reward_metric: d.reward_metric,
            reward_scale: d.reward_scale,
            rocks: drystack_rocks::DRYSTACK_ROCKS_STANDARD_TEST,
            solver_iterations: 0,
            reference_heights: d.reference_heights,
            physics: PhysicsMode::Exact,
            place_time_limit: d.place.max_time,
            site: d.site,
            ground: None,
            placement_noise: d.placement_noise,
        }
    }
}

impl drystack_env_config {
    /// The physics settings of this configuration, checked.
    pub(crate) fn physics_settings(&self) -> Result<PhysicsSettings, Failure> {
        let physics = PhysicsSettings {
            time_step: self.time_step,
            ..self.physics.settings_with_iterations(
                (self.solver_iterations != 0).then_some(self.solver_iterations),
            )
        };
        physics.validate().map_err(|e| invalid(e.to_string()))?;
        Ok(physics)
    }

    /// The placing procedure's settings.
    pub(crate) fn env_config_place(&self) -> crate::bullet::PlaceSettings {
        crate::bullet::PlaceSettings {
            max_time: self.place_time_limit,
            ..crate::bullet::PlaceSettings::default()
        }
    }

    /// The environment settings (the standard rocks it names).
    pub(crate) fn env_config(&self) -> Result<EnvConfig, Failure> {
        let rocks = match self.rocks {
            drystack_rocks::DRYSTACK_ROCKS_STANDARD_TEST => RockSet::standard().test(),
            drystack_rocks::DRYSTACK_ROCKS_STANDARD_TRAIN => RockSet::standard().train(),
            drystack_rocks::DRYSTACK_ROCKS_STANDARD_ALL => RockSet::standard(),
        };
        Ok(EnvConfig {
            episode_length: self.episode_length as usize,
            goal_ratio: self.goal_ratio,
            reward_metric: self.reward_metric,
            reward_scale: self.reward_scale,
            rocks,
            physics: self.physics_settings()?,
            place: self.env_config_place(),
            site: self.site,
            ground: self.ground.clone(),
            reference_heights: self.reference_heights,
            placement_noise: self.placement_noise,
        })
    }
}

pub(crate) fn invalid(msg: impl Into<String>) -> Failure {
    Failure::new(drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT, msg)
}

/// `*config` copied, or the defaults for NULL.
///
/// # Safety
/// `config` must be NULL or a pointer from `drystack_env_config_new`.
pub(crate) unsafe fn env_config_or_default(
    config: *const drystack_env_config,
) -> Result<drystack_env_config, Failure> {
    if config.is_null() {
        return Ok(drystack_env_config::default());
    }
    let config = check(config, Kind::EnvConfig, "config")?;
    // SAFETY: a live configuration (checked), used from one thread at a time by contract.
    Ok(unsafe { (*config).clone() })
}

/// Runs `set` on the live configuration `config`.
///
/// # Safety
/// `config` must be NULL or a pointer from `drystack_env_config_new`.
pub(crate) unsafe fn set_env(
    config: *mut drystack_env_config,
    set: impl FnOnce(&mut drystack_env_config) -> Result<(), Failure>,
) -> drystack_status {
    guard(|| {
        let config = check(config, Kind::EnvConfig, "config")?;
        // SAFETY: a live configuration (checked), used from one thread at a time by contract.
        let c = unsafe { &mut *config };
        set(c)
    })
}

/// Makes an environment configuration holding the thesis's evaluation
/// setting: T = 30 rocks, the held-out standard rocks, goal ratio 0.25, IoU
/// reward at scale 1, time step 0.01 s, the exact physics, the mode's own
/// solver iterations, the placing procedure's 300 s limit. Free it with
/// `drystack_env_config_free`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`; `DRYSTACK_ERR_INTERNAL` for a caught
/// panic.
///
/// # Safety
/// `out` must be NULL or writable storage for one pointer.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_config_new(
    out: *mut *mut drystack_env_config,
) -> drystack_status {
    guard(|| {
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        let c = hand_out(drystack_env_config::default(), Kind::EnvConfig);
        // SAFETY: non-NULL and writable by contract.
        unsafe { out.write(c) };
        Ok(())
    })
}

/// Frees an environment configuration. NULL, and a pointer that is not a
/// live configuration (freed already), are accepted and ignored.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_config_free(config: *mut drystack_env_config) {
    guard_free(|| {
        // SAFETY: configurations are handed out as drystack_env_config only.
        drop(unsafe { take_back(config, Kind::EnvConfig) });
    });
}

/// Rocks per episode, T ≥ 1.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_config_set_episode_length(
    config: *mut drystack_env_config,
    rocks: u32,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_env(config, |c| {
            if rocks == 0 {
                return Err(invalid("episode_length must be at least 1"));
            }
            c.episode_length = rocks;
            Ok(())
        })
    }
}

/// The physics time step, s (> 0; the thesis's 0.01 s by default).
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_config_set_time_step(
    config: *mut drystack_env_config,
    seconds: f64,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_env(config, |c| {
            if !(seconds.is_finite() && seconds > 0.0) {
                return Err(invalid(format!(
                    "time_step must be a positive number of seconds, got {seconds}"
                )));
            }
            c.time_step = seconds;
            Ok(())
        })
    }
}

/// The goal's area over the map's area, in (0, 1].
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_config_set_goal_ratio(
    config: *mut drystack_env_config,
    ratio: f64,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_env(config, |c| {
            if !(ratio > 0.0 && ratio <= 1.0) {
                return Err(invalid(format!(
                    "goal_ratio must be in (0, 1], got {ratio}"
                )));
            }
            c.goal_ratio = ratio;
            Ok(())
        })
    }
}

/// The reward's metric: a `drystack_metric` value.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_config_set_reward_metric(
    config: *mut drystack_env_config,
    metric: i32,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_env(config, |c| {
            c.reward_metric = match metric {
                0 => RewardMetric::Iou,
                1 => RewardMetric::Or,
                2 => RewardMetric::Diou,
                3 => RewardMetric::Dor,
                m => return Err(invalid(format!("unknown reward metric {m} (0 to 3)"))),
            };
            Ok(())
        })
    }
}

/// The reward's scale (finite; 1 for evaluation, T for training).
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_config_set_reward_scale(
    config: *mut drystack_env_config,
    scale: f64,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_env(config, |c| {
            if !scale.is_finite() {
                return Err(invalid("reward_scale must be finite"));
            }
            c.reward_scale = scale;
            Ok(())
        })
    }
}

/// The standard rocks episodes draw from: a `drystack_rocks` value
/// (`drystack_env_new_from_dir` and `_from_rocks` take their own rocks).
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_config_set_rocks(
    config: *mut drystack_env_config,
    rocks: i32,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_env(config, |c| {
            c.rocks = match rocks {
                0 => drystack_rocks::DRYSTACK_ROCKS_STANDARD_TEST,
                1 => drystack_rocks::DRYSTACK_ROCKS_STANDARD_TRAIN,
                2 => drystack_rocks::DRYSTACK_ROCKS_STANDARD_ALL,
                r => return Err(invalid(format!("unknown rocks {r} (0 to 2)"))),
            };
            Ok(())
        })
    }
}

/// Solver iterations per physics step, ≥ 0; 0 (the default) is the mode's
/// own, 50 in the exact mode (PyBullet's only at 50) and 20 in the fast mode.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_config_set_solver_iterations(
    config: *mut drystack_env_config,
    iterations: i32,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_env(config, |c| {
            if iterations < 0 {
                return Err(invalid(format!(
                    "solver_iterations must be ≥ 0 (0: the mode's own), got {iterations}"
                )));
            }
            c.solver_iterations = iterations;
            Ok(())
        })
    }
}

/// Nonzero: the placing formula uses the original's heights, bit for bit
/// (TinyRenderer emulation); zero: the exact rasterised heights.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_HANDLE`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_config_set_reference_heights(
    config: *mut drystack_env_config,
    on: i32,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_env(config, |c| {
            c.reference_heights = on != 0;
            Ok(())
        })
    }
}

/// The physics mode: a `drystack_physics` value. A scene's planner
/// simulates its trial placements with it too.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_config_set_physics(
    config: *mut drystack_env_config,
    physics: i32,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_env(config, |c| {
            c.physics = match physics {
                0 => PhysicsMode::Exact,
                1 => PhysicsMode::Fast,
                m => return Err(invalid(format!("unknown physics {m} (0: exact, 1: fast)"))),
            };
            Ok(())
        })
    }
}

/// The placing procedure's limit on one placement's simulated time, s
/// (> 0; 300 s by default): a placement still moving after it truncates
/// the episode. Added after ABI 2 was frozen (`ffi-tests/abi2/`): a program
/// built against that header runs unchanged against this library.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_config_set_place_time_limit(
    config: *mut drystack_env_config,
    seconds: f64,
) -> drystack_status {
    // SAFETY: forwarded contract.
    unsafe {
        set_env(config, |c| {
            if !(seconds.is_finite() && seconds > 0.0) {
                return Err(invalid(format!(
                    "place_time_limit must be a positive number of seconds, got {seconds}"
                )));
            }
            c.place_time_limit = seconds;
            Ok(())
        })
    }
}

/// The site's scale: every map's pixel side (m, > 0), the overhead map's
/// `rows` (along x) and `cols` (along y), the object map's side in pixels
/// (1 ≤ object_pixels ≤ rows, cols) and the highest observable height
/// (m, positive). The site is `rows · pixel` × `cols · pixel` m with its corner at
/// the origin; the goal's height is max_z − object_pixels · pixel. The
/// default is the thesis's: 1/256 m, 128 × 128, 32, 0.375 m. An environment
/// made at another site acts on its own grid ((rows − object_pixels + 1) ×
/// (cols − object_pixels + 1) actions, flat index i · columns + j). A site
/// that cannot be observed is `DRYSTACK_ERR_INVALID_ARGUMENT`, and the
/// configuration stays as it was.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_config_set_site(
    config: *mut drystack_env_config,
    pixel: f64,
    rows: usize,
    cols: usize,
    object_pixels: usize,
    max_z: f64,
) -> drystack_status {
    let site = crate::env::Site {
        pixel,
        rows,
        cols,
        object_pixels,
        max_z,
    };
    // SAFETY: forwarded contract.
    unsafe {
        set_env(config, |c| {
            site.check().map_err(|e| invalid(crate::report(&e)))?;
            c.site = site;
            Ok(())
        })
    }
}

/// The site of `width` × `depth` m (x × y) whose object map of
/// `object_pixels` px sees stones up to `stone` m across (pixel = stone /
/// object_pixels, the extent rounded up to whole pixels, heights to three
/// stone sizes), for `drystack_env_config_set_site`. Lengths that are not
/// finite and positive, or a site too small for its object map, are
/// `DRYSTACK_ERR_INVALID_ARGUMENT`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// The five outputs must be writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_site_for_stones(
    width: f64,
    depth: f64,
    stone: f64,
    object_pixels: usize,
    pixel: *mut f64,
    rows: *mut usize,
    cols: *mut usize,
    max_z: *mut f64,
) -> drystack_status {
    guard(|| {
        if pixel.is_null() || rows.is_null() || cols.is_null() || max_z.is_null() {
            return Err(Failure::null("outputs"));
        }
        let s = crate::env::Site::for_stones(width, depth, stone, object_pixels)
            .map_err(|e| invalid(crate::report(&e)))?;
        // SAFETY: all non-NULL and writable by contract.
        unsafe {
            pixel.write(s.pixel);
            rows.write(s.rows);
            cols.write(s.cols);
            max_z.write(s.max_z);
        }
        Ok(())
    })
}

/// Writes `site`'s five values to the outputs, any of which may be NULL.
///
/// # Safety
/// Each non-NULL output must be writable.
pub(crate) unsafe fn write_site(
    site: &crate::env::Site,
    pixel: *mut f64,
    rows: *mut usize,
    cols: *mut usize,
    object_pixels: *mut usize,
    max_z: *mut f64,
) {
    // SAFETY: each non-NULL output is writable by contract.
    unsafe {
        if !pixel.is_null() {
            pixel.write(site.pixel);
        }
        if !rows.is_null() {
            rows.write(site.rows);
        }
        if !cols.is_null() {
            cols.write(site.cols);
        }
        if !object_pixels.is_null() {
            object_pixels.write(site.object_pixels);
        }
        if !max_z.is_null() {
            max_z.write(site.max_z);
        }
    }
}
