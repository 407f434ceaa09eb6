//! C ABI for the environment: create, reset, step (one or many at once),
//! read the maps.

use super::config::{drystack_env_config, env_config_or_default};
use super::drystack_status;
use super::guard::{guard, guard_free, Failure};
use super::handles::{check, hand_out, take_back, Kind};
use super::physics::drystack_pose;
use crate::env::{Action, EnvConfig, EnvError, Observation, StackEnv, Step};
use crate::rock::RockSet;
use rayon::prelude::*;

/// What one step did (see `drystack_env_step`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct drystack_step_result {
    /// Increment of the reward metric, times the scale.
    pub reward: f64,
    /// 1 when the episode placed its T rocks.
    pub terminated: i32,
    /// 1 when it ended early (physics blow-up or the 300 s limit); the episode is then over.
    pub truncated: i32,
    /// IoU_t.
    pub iou: f64,
    /// AD_t.
    pub ad: f64,
    /// DIoU_t.
    pub diou: f64,
    /// The pose given to the pose reset.
    pub placing_pose: drystack_pose,
    /// The pose after the controlled descent.
    pub placed_pose: drystack_pose,
    /// Controlled-phase steps.
    pub steps_controlled: u64,
    /// Free-phase steps.
    pub steps_free: u64,
    /// Rocks whose centre of mass is off the map.
    pub rocks_outside: u32,
    /// Rocks whose centre of mass is over the goal.
    pub rocks_in_goal: u32,
    /// Rocks placed so far.
    pub t: u32,
}

/// An opaque environment. Made by `drystack_env_new`, freed by
/// `drystack_env_free`. Use each from one thread at a time.
pub struct drystack_env {
    pub(crate) env: StackEnv,
    last: Option<Observation>,
    /// The last step's executed placement error (`None`: placed exactly).
    pub(crate) last_error: Option<crate::env::PlacementError>,
}

pub(crate) fn fail(e: EnvError) -> Failure {
    Failure::new(status_of(&e), e.to_string())
}

pub(crate) fn status_of(e: &EnvError) -> drystack_status {
    match e {
        EnvError::Action(_) => drystack_status::DRYSTACK_ERR_OUT_OF_RANGE,
        EnvError::EpisodeOver | EnvError::Pending => drystack_status::DRYSTACK_ERR_STATE,
        EnvError::ActionCount { .. }
        | EnvError::Upcoming { .. }
        | EnvError::NoRocks
        | EnvError::Yaw(_)
        | EnvError::Scene(_)
        | EnvError::Noise(_)
        | EnvError::PlacementError(_)
        | EnvError::Site(_) => drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
        EnvError::Choice { .. } => drystack_status::DRYSTACK_ERR_OUT_OF_RANGE,
        EnvError::Rock(_) | EnvError::Physics(_) => drystack_status::DRYSTACK_ERR_PHYSICS,
        EnvError::InEnv(_, inner) => status_of(inner),
    }
}

fn invalid(msg: impl Into<String>) -> Failure {
    Failure::new(drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT, msg)
}

/// Creates an environment from `config` (NULL: the thesis's evaluation
/// setting; the configuration is copied). Call `drystack_env_reset` before
/// stepping; free with `drystack_env_free`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_OUT_OF_RANGE`, `DRYSTACK_ERR_PHYSICS`, `DRYSTACK_ERR_TIME_LIMIT`,
/// `DRYSTACK_ERR_STATE`, `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`; `out` writable
/// storage for one pointer.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_new(
    config: *const drystack_env_config,
    out: *mut *mut drystack_env,
) -> drystack_status {
    guard(|| {
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        // SAFETY: NULL or a live configuration by contract.
        let c = unsafe { env_config_or_default(config)? };
        let env = StackEnv::new(c.env_config()?).map_err(fail)?;
        let boxed = hand_out(
            drystack_env {
                env,
                last: None,
                last_error: None,
            },
            Kind::Env,
        );
        // SAFETY: non-NULL and writable by contract.
        unsafe { out.write(boxed) };
        Ok(())
    })
}

/// The status of a rock folder's error: unreadable files and folders are
/// `DRYSTACK_ERR_IO`, malformed ones `DRYSTACK_ERR_PARSE`.
fn rock_failure(e: crate::rock::RockError) -> Failure {
    use crate::rock::RockError;
    let code = match &e {
        RockError::File(f) if f.io.is_some() => drystack_status::DRYSTACK_ERR_IO,
        RockError::File(_) | RockError::Mesh { .. } => drystack_status::DRYSTACK_ERR_PARSE,
        _ => drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
    };
    Failure::new(code, e.to_string())
}

/// Makes the environment of `config` (NULL: the thesis's evaluation
/// setting) over `rocks` and hands it out.
///
/// # Safety
/// As `drystack_env_new`.
unsafe fn new_over(
    config: *const drystack_env_config,
    rocks: RockSet,
    out: *mut *mut drystack_env,
) -> Result<(), Failure> {
    // SAFETY: NULL or a live configuration by contract.
    let c = unsafe { env_config_or_default(config)? };
    let cfg = EnvConfig {
        rocks,
        ..c.env_config()?
    };
    let env = StackEnv::new(cfg).map_err(fail)?;
    let boxed = hand_out(
        drystack_env {
            env,
            last: None,
            last_error: None,
        },
        Kind::Env,
    );
    // SAFETY: non-NULL (checked by the callers) and writable by contract.
    unsafe { out.write(boxed) };
    Ok(())
}

/// Creates an environment over the caller's own rocks: every `*.urdf` rock
/// in folder `dir` with the OBJ mesh it names (as `drystack generate`
/// writes them, or the original's files), sorted by name. `config`'s
/// rocks are not used (NULL config: the thesis's evaluation setting).
/// An unreadable folder or file is `DRYSTACK_ERR_IO`, a malformed one
/// `DRYSTACK_ERR_PARSE`, and `drystack_last_error` names the file and, where
/// there is one, the line. Free with `drystack_env_free`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_OUT_OF_RANGE`, `DRYSTACK_ERR_PHYSICS`, `DRYSTACK_ERR_STATE`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` NULL or readable; `dir` NULL or NUL-terminated; `out` writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_new_from_dir(
    config: *const drystack_env_config,
    dir: *const std::ffi::c_char,
    out: *mut *mut drystack_env,
) -> drystack_status {
    guard(|| {
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        // SAFETY: NULL or NUL-terminated by contract.
        let dir = unsafe { super::rock::path_arg(dir, "dir")? };
        let rocks = RockSet::from_dir(&dir).map_err(rock_failure)?;
        // SAFETY: as this function's contract.
        unsafe { new_over(config, rocks, out) }
    })
}

/// Creates an environment over `n_rocks` rock handles (copied: the handles
/// stay the caller's). `config`'s rocks are not used. Free with
/// `drystack_env_free`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_OUT_OF_RANGE`, `DRYSTACK_ERR_PHYSICS`, `DRYSTACK_ERR_STATE`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` NULL or readable; `rocks` NULL or `n_rocks` live rock pointers; `out` writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_new_from_rocks(
    config: *const drystack_env_config,
    rocks: *const *const super::rock::drystack_rock,
    n_rocks: usize,
    out: *mut *mut drystack_env,
) -> drystack_status {
    guard(|| {
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        if n_rocks == 0 {
            return Err(invalid("n_rocks must be at least 1"));
        }
        // SAFETY: n_rocks live rock pointers by contract.
        let owned = unsafe { super::rock::rock_list(rocks, n_rocks, "rocks")? };
        // SAFETY: as this function's contract.
        unsafe { new_over(config, RockSet::from_rocks(owned), out) }
    })
}

/// Frees an environment. NULL is accepted and ignored.
/// So is a pointer that is not a live environment (freed already: a double
/// free does nothing).
///
/// # Safety
/// `env` must be NULL or from `drystack_env_new`, freed once.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_free(env: *mut drystack_env) {
    guard_free(|| {
        // SAFETY: environments are handed out as drystack_env only.
        drop(unsafe { take_back(env, Kind::Env) });
    });
}

/// # Safety
/// `env` must be NULL or a live environment not used elsewhere during the call.
pub(crate) unsafe fn env_mut<'a>(env: *mut drystack_env) -> Result<&'a mut drystack_env, Failure> {
    let env = check(env, Kind::Env, "env")?;
    // SAFETY: a live environment (checked), exclusively ours for the call by contract.
    unsafe { env.as_mut() }.ok_or_else(|| Failure::null("env"))
}

/// Starts an episode; the same seed gives the same episode bit for bit.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_OUT_OF_RANGE`, `DRYSTACK_ERR_PHYSICS`, `DRYSTACK_ERR_STATE`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `env` must be a live environment.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_reset(env: *mut drystack_env, seed: u64) -> drystack_status {
    guard(|| {
        // SAFETY: by contract.
        let e = unsafe { env_mut(env)? };
        let (obs, _) = e.env.reset(Some(seed)).map_err(fail)?;
        e.last = Some(obs);
        e.last_error = None;
        Ok(())
    })
}

fn result_of(s: &Step) -> drystack_step_result {
    let i = &s.info;
    drystack_step_result {
        reward: s.reward,
        terminated: i32::from(s.terminated),
        truncated: i32::from(s.truncated),
        iou: i.iou,
        ad: i.ad,
        diou: i.diou,
        placing_pose: i.placing_pose.map(Into::into).unwrap_or_default(),
        placed_pose: i.placed_pose.map(Into::into).unwrap_or_default(),
        steps_controlled: i.steps_controlled,
        steps_free: i.steps_free,
        rocks_outside: i.rocks_outside as u32,
        rocks_in_goal: i.rocks_in_goal as u32,
        t: i.t as u32,
    }
}

fn step_turned(
    e: &mut drystack_env,
    action: u32,
    yaw: f64,
) -> Result<drystack_step_result, Failure> {
    let s = e
        .env
        .step_with_yaw(Action::Flat(action as usize), yaw)
        .map_err(fail)?;
    let r = result_of(&s);
    e.last_error = s.info.placement_error;
    e.last = Some(s.observation);
    Ok(r)
}

/// Places the next rock at flat action `action` (i·97 + j, < 9409) and
/// simulates until everything rests. An out-of-range action is
/// `DRYSTACK_ERR_OUT_OF_RANGE`; a step before `drystack_env_reset` or after
/// the episode ended is `DRYSTACK_ERR_STATE`. A physics failure is not an
/// error: the result has `truncated = 1` and the episode is over.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_OUT_OF_RANGE`, `DRYSTACK_ERR_PHYSICS`, `DRYSTACK_ERR_STATE`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `env` must be a live environment; `out` a writable result.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_step(
    env: *mut drystack_env,
    action: u32,
    out: *mut drystack_step_result,
) -> drystack_status {
    // SAFETY: the same contract; yaw 0 is the thesis's step.
    unsafe { drystack_env_step_yaw(env, action, 0.0, out) }
}

/// `drystack_env_step` with the rock turned by `yaw` (rad, counter-clockwise
/// seen from above) about the vertical through its centre of mass before
/// it is placed: the placing formula uses the turned rock, which goes down
/// at that orientation. Yaw 0 is `drystack_env_step` bit for bit; a
/// non-finite yaw is `DRYSTACK_ERR_INVALID_ARGUMENT` and nothing moves.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_OUT_OF_RANGE`, `DRYSTACK_ERR_PHYSICS`, `DRYSTACK_ERR_STATE`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `env` must be a live environment; `out` a writable result.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_step_yaw(
    env: *mut drystack_env,
    action: u32,
    yaw: f64,
    out: *mut drystack_step_result,
) -> drystack_status {
    guard(|| {
        // SAFETY: by contract.
        let e = unsafe { env_mut(env)? };
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        let r = step_turned(e, action, yaw)?;
        // SAFETY: non-NULL and writable by contract.
        unsafe { out.write(r) };
        Ok(())
    })
}

/// The rock the next step places, as a new rock handle (a copy: free it
/// with `drystack_rock_free`), so a controller can work from its mesh as a
/// scanner would see it. After the last step of an episode it is
/// `DRYSTACK_ERR_STATE`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_OUT_OF_RANGE`, `DRYSTACK_ERR_PHYSICS`, `DRYSTACK_ERR_STATE`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `env` must be NULL or a live environment; `out` writable storage for one pointer.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_next_rock(
    env: *mut drystack_env,
    out: *mut *mut super::rock::drystack_rock,
) -> drystack_status {
    guard(|| {
        // SAFETY: NULL or live by contract.
        let e = unsafe { env_mut(env)? };
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        let rock = e
            .env
            .next_rock()
            .map_err(fail)?
            .ok_or_else(|| {
                Failure::new(
                    drystack_status::DRYSTACK_ERR_STATE,
                    "no rock left: the episode is over (drystack_env_reset starts another)",
                )
            })?
            .clone();
        // SAFETY: non-NULL and writable by contract.
        unsafe { super::rock::hand_out(out, rock) }
    })
}

/// Steps `n` distinct environments with `actions[k]` each, in parallel, into
/// `results[k]`. Every argument is checked before any environment moves: a
/// NULL, stale or repeated environment, an out-of-range action or an
/// episode that is over leaves all of them as they were, and
/// `drystack_last_error` names the index. `results` is written only when
/// every environment stepped.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_OUT_OF_RANGE`, `DRYSTACK_ERR_PHYSICS`, `DRYSTACK_ERR_STATE`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `envs` must hold `n` live, distinct environments not used elsewhere during
/// the call; `actions` `n` readable values; `results` `n` writable results.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_step_many(
    envs: *const *mut drystack_env,
    n: usize,
    actions: *const u32,
    results: *mut drystack_step_result,
) -> drystack_status {
    guard(|| {
        if n == 0 {
            return Ok(());
        }
        if envs.is_null() || actions.is_null() || results.is_null() {
            return Err(Failure::null("envs/actions/results"));
        }
        // SAFETY: each array holds n elements by contract.
        let (ptrs, acts) = unsafe {
            (
                std::slice::from_raw_parts(envs, n),
                std::slice::from_raw_parts(actions, n),
            )
        };
        let mut seen = std::collections::HashSet::new();
        let mut objects = Vec::with_capacity(n);
        for (k, &p) in ptrs.iter().enumerate() {
            objects.push(check(p, Kind::Env, &format!("environment {k}"))?);
            if !seen.insert(p as usize) {
                return Err(invalid("the same environment appears twice"));
            }
        }
        // SAFETY: the objects are live, distinct (checked) and exclusively ours by contract.
        let mut refs: Vec<&mut drystack_env> =
            objects.iter().map(|&p| unsafe { &mut *p }).collect();
        // Every action is checked before any environment moves.
        let mut prepared = Vec::with_capacity(n);
        for (k, (e, &a)) in refs.iter().zip(acts).enumerate() {
            let p = e
                .env
                .prepare_step(Action::Flat(a as usize), None)
                .map_err(|err| {
                    let f = fail(err);
                    Failure::new(f.status, format!("environment {k}: {}", f.message))
                })?;
            prepared.push(p);
        }
        let out: Vec<Result<drystack_step_result, Failure>> = refs
            .par_iter_mut()
            .zip(prepared)
            .map(|(e, p)| {
                let s = e.env.step_prepared(p).map_err(fail)?;
                let r = result_of(&s);
                e.last_error = s.info.placement_error;
                e.last = Some(s.observation);
                Ok(r)
            })
            .collect();
        let mut all = Vec::with_capacity(n);
        for (k, r) in out.into_iter().enumerate() {
            all.push(
                r.map_err(|f| Failure::new(f.status, format!("environment {k}: {}", f.message)))?,
            );
        }
        // SAFETY: `results` holds n writable results by contract.
        let dst = unsafe { std::slice::from_raw_parts_mut(results, n) };
        dst.copy_from_slice(&all);
        Ok(())
    })
}

/// Map sides and the action count: 128, 32 and 9409 for the thesis; at
/// another site the overhead map's side, the object map's side and the
/// action count. For a site that is not square, `*overhead_side` is its
/// rows (along x; `drystack_env_site` gives rows and columns) and
/// `*n_actions` the full action grid's count, (rows − object + 1) ×
/// (cols − object + 1). Returns `DRYSTACK_OK`; `DRYSTACK_ERR_NULL_POINTER`
/// for a NULL `env` or output; `DRYSTACK_ERR_HANDLE` for an `env` that is
/// not live.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_HANDLE`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `env` must be a live environment; the three outputs writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_dims(
    env: *const drystack_env,
    overhead_side: *mut usize,
    object_side: *mut usize,
    n_actions: *mut usize,
) -> drystack_status {
    guard(|| {
        let env = check(env, Kind::Env, "env")?;
        if overhead_side.is_null() || object_side.is_null() || n_actions.is_null() {
            return Err(Failure::null("outputs"));
        }
        // SAFETY: a live environment (checked), not changed elsewhere during the call by contract.
        let e = unsafe { env.as_ref() }.ok_or_else(|| Failure::null("env"))?;
        let site = *e.env.site();
        // SAFETY: all non-NULL and writable by contract.
        unsafe {
            overhead_side.write(site.rows);
            object_side.write(site.object_pixels);
            n_actions.write(site.actions());
        }
        Ok(())
    })
}

/// The environment's site: pixel side (m), overhead rows (along x) and
/// columns (along y), object-map side (px) and highest height (m); see
/// `drystack_env_config_set_site`. Any output may be NULL to skip it.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_HANDLE`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `env` must be a live environment; each non-NULL output writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_site(
    env: *const drystack_env,
    pixel: *mut f64,
    rows: *mut usize,
    cols: *mut usize,
    object_pixels: *mut usize,
    max_z: *mut f64,
) -> drystack_status {
    guard(|| {
        let env = check(env, Kind::Env, "env")?;
        // SAFETY: a live environment (checked), not changed elsewhere during the call by contract.
        let e = unsafe { env.as_ref() }.ok_or_else(|| Failure::null("env"))?;
        // SAFETY: each non-NULL output writable by contract.
        unsafe { super::config::write_site(e.env.site(), pixel, rows, cols, object_pixels, max_z) };
        Ok(())
    })
}

/// Copies the latest observation's maps (m, row-major, rows = x) into caller
/// buffers: overhead and goal 128·128 floats each, object 32·32 (at another
/// site rows·cols and object_pixels²). Any of the
/// three may be NULL to skip it; a short buffer is
/// `DRYSTACK_ERR_BUFFER_TOO_SMALL`; before the first reset `DRYSTACK_ERR_STATE`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_BUFFER_TOO_SMALL`,
/// `DRYSTACK_ERR_STATE`, `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `env` must be a live environment; each non-NULL buffer must hold its stated length.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_maps(
    env: *const drystack_env,
    overhead: *mut f32,
    overhead_len: usize,
    goal: *mut f32,
    goal_len: usize,
    object: *mut f32,
    object_len: usize,
) -> drystack_status {
    guard(|| {
        let env = check(env, Kind::Env, "env")?;
        // SAFETY: a live environment (checked), not changed elsewhere during the call by contract.
        let e = unsafe { env.as_ref() }.ok_or_else(|| Failure::null("env"))?;
        let obs = e.last.as_ref().ok_or_else(|| {
            Failure::new(
                drystack_status::DRYSTACK_ERR_STATE,
                "no observation yet; call drystack_env_reset",
            )
        })?;
        let parts = [
            (overhead, overhead_len, &obs.overhead),
            (goal, goal_len, &obs.goal),
            (object, object_len, &obs.object),
        ];
        for (ptr, len, map) in &parts {
            if !ptr.is_null() && *len < map.len() {
                return Err(Failure::new(
                    drystack_status::DRYSTACK_ERR_BUFFER_TOO_SMALL,
                    format!("a map needs {} floats, the buffer holds {len}", map.len()),
                ));
            }
        }
        for (ptr, _, map) in parts {
            if !ptr.is_null() {
                // SAFETY: non-NULL and holding at least map.len() floats (checked above).
                let dst = unsafe { std::slice::from_raw_parts_mut(ptr, map.len()) };
                for (d, s) in dst.iter_mut().zip(map.iter()) {
                    *d = *s;
                }
            }
        }
        Ok(())
    })
}
