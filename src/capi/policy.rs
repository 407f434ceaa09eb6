//! C ABI for policies and planning: create a baseline by name, act on
//! caller-supplied maps, and plan a placing pose from a depth camera's maps
//! without the simulator.

use super::drystack_status;
use super::guard::{guard, guard_free, str_arg, Failure};
use super::handles::{check, hand_out, take_back, Kind};
use super::physics::drystack_pose;
use crate::env::observe::{
    turn_object_map, ACTION_SIDE, COVER_THRESHOLD, OBJECT_PIXELS, OVERHEAD_PIXELS,
};
use crate::env::Observation;
use crate::policy::{Decision, Policy, PolicyError};
use ndarray::Array2;
use std::ffi::{c_char, CStr};

/// An opaque policy. Made by `drystack_policy_new`, freed by
/// `drystack_policy_free`. Use each from one thread at a time.
pub struct drystack_policy {
    policy: Box<dyn Policy>,
}

fn invalid(msg: impl Into<String>) -> Failure {
    Failure::new(drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT, msg)
}

impl From<PolicyError> for Failure {
    fn from(e: PolicyError) -> Self {
        invalid(crate::report(&e))
    }
}

/// Creates the policy `name`: "learned" (the shipped network's greedy
/// policy, embedded in the library) or a baseline ("random", "random-goal",
/// "cross-correlation", "height" or "difference"); `seed` seeds the random
/// ones. On success `*out` holds a new policy; free it with
/// `drystack_policy_free`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `name` must be NULL or a NUL-terminated string; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_policy_new(
    name: *const c_char,
    seed: u64,
    out: *mut *mut drystack_policy,
) -> drystack_status {
    guard(|| {
        // SAFETY: NULL or NUL-terminated by contract.
        let name = unsafe { str_arg(name, "name")? };
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        let p = drystack_policy {
            policy: crate::policy::by_name(name, seed)?,
        };
        // SAFETY: non-NULL and writable by contract.
        unsafe { out.write(hand_out(p, Kind::Policy)) };
        Ok(())
    })
}

/// Loads the greedy policy of a Q-network checkpoint (safetensors, as
/// `drystack train` writes `best.safetensors`, or `models/cpu-v1.safetensors`).
/// A missing file gives `DRYSTACK_ERR_IO`, a truncated or foreign one
/// `DRYSTACK_ERR_PARSE`, and `drystack_last_error` names the
/// file. On success `*out` holds a new policy; free it with
/// `drystack_policy_free`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_IO`, `DRYSTACK_ERR_PARSE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `path` must be NULL or a NUL-terminated string; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_policy_load(
    path: *const c_char,
    out: *mut *mut drystack_policy,
) -> drystack_status {
    guard(|| {
        if path.is_null() {
            return Err(Failure::null("path"));
        }
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        // SAFETY: non-NULL and NUL-terminated by contract.
        let path = unsafe { CStr::from_ptr(path) }
            .to_str()
            .map_err(|_| invalid("path is not UTF-8"))?;
        let path = std::path::Path::new(path);
        let policy = crate::policy::qnet::QPolicy::load(path).map_err(|e| {
            let code = match &e {
                crate::policy::qnet::QNetError::Read { .. } => drystack_status::DRYSTACK_ERR_IO,
                _ => drystack_status::DRYSTACK_ERR_PARSE,
            };
            Failure::new(code, crate::report(&e))
        })?;
        let p = drystack_policy {
            policy: Box::new(policy),
        };
        // SAFETY: non-NULL and writable by contract.
        unsafe { out.write(hand_out(p, Kind::Policy)) };
        Ok(())
    })
}

/// Frees a policy. NULL is accepted and ignored.
/// So is a pointer that is not a live policy (freed already: a double
/// free does nothing).
///
/// # Safety
/// `policy` must be NULL or a live policy from `drystack_policy_new`, not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn drystack_policy_free(policy: *mut drystack_policy) {
    guard_free(|| {
        // SAFETY: policies are handed out as drystack_policy only.
        drop(unsafe { take_back(policy, Kind::Policy) });
    });
}

/// One map as the caller passes it: pointer, rows and columns.
struct MapArg {
    name: &'static str,
    ptr: *const f32,
    rows: usize,
    cols: usize,
}

impl MapArg {
    /// The map as an array, after the NULL and size checks.
    ///
    /// # Safety
    /// A non-NULL `ptr` must hold `rows · cols` floats.
    unsafe fn read(&self, expected: (usize, usize)) -> Result<Array2<f32>, Failure> {
        if self.ptr.is_null() {
            return Err(Failure::null(self.name));
        }
        if (self.rows, self.cols) != expected {
            return Err(invalid(format!(
                "the {} map is {} × {}; this policy takes {} × {}",
                self.name, self.rows, self.cols, expected.0, expected.1
            )));
        }
        // SAFETY: non-NULL and holding rows · cols floats by contract.
        let data = unsafe { std::slice::from_raw_parts(self.ptr, self.rows * self.cols) };
        Array2::from_shape_vec(expected, data.to_vec()).map_err(|e| invalid(e.to_string()))
    }
}

/// Reads the three maps and decides: the decision and its (i, j).
///
/// # Safety
/// As `drystack_policy_act`.
#[allow(clippy::too_many_arguments)]
unsafe fn decide(
    policy: *mut drystack_policy,
    overhead: *const f32,
    rows: usize,
    cols: usize,
    goal: *const f32,
    object: *const f32,
    object_side: usize,
) -> Result<(Decision, usize, usize), Failure> {
    let policy = check(policy, Kind::Policy, "policy")?;
    // SAFETY: a live policy (checked), used from this thread only by contract.
    let p = unsafe { policy.as_mut() }.ok_or_else(|| Failure::null("policy"))?;
    let big = (OVERHEAD_PIXELS, OVERHEAD_PIXELS);
    let small = (OBJECT_PIXELS, OBJECT_PIXELS);
    let map = |name, ptr, r, c| MapArg {
        name,
        ptr,
        rows: r,
        cols: c,
    };
    // SAFETY: each pointer holds its stated size by contract.
    let obs = unsafe {
        Observation {
            overhead: map("overhead", overhead, rows, cols).read(big)?,
            goal: map("goal", goal, rows, cols).read(big)?,
            object: map("object", object, object_side, object_side).read(small)?,
            site: crate::env::Site::THESIS,
        }
    };
    let d = p.policy.decide(&obs)?;
    let (i, j) = d
        .action
        .pixel()
        .ok_or_else(|| Failure::new(drystack_status::DRYSTACK_ERR_INTERNAL, "bad action"))?;
    Ok((d, i, j))
}

/// Picks an action on caller-supplied maps (m, row-major, rows = x): the
/// overhead and goal maps `rows × cols`, the object map `object_side ×
/// object_side`. The baselines take 128 × 128 and 32 × 32 maps; other sizes,
/// NaN or infinite values, and an all-zero goal (for the goal policies) are
/// `DRYSTACK_ERR_INVALID_ARGUMENT`. `*action` gets the flat action i·97 + j.
/// If `values` is not NULL it gets the value map (97·97 floats, higher
/// preferred; a short buffer is `DRYSTACK_ERR_BUFFER_TOO_SMALL`), and
/// `*has_values` (if not NULL) is 1, or 0 for a policy without one (then
/// `values` is left alone).
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_BUFFER_TOO_SMALL`, `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught
/// panic.
///
/// # Safety
/// `policy` must be a live policy; each map pointer must hold its stated
/// size; `action` writable; `values` NULL or holding `values_len` floats;
/// `has_values` NULL or writable.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn drystack_policy_act(
    policy: *mut drystack_policy,
    overhead: *const f32,
    rows: usize,
    cols: usize,
    goal: *const f32,
    object: *const f32,
    object_side: usize,
    action: *mut u32,
    values: *mut f32,
    values_len: usize,
    has_values: *mut i32,
) -> drystack_status {
    guard(|| {
        if action.is_null() {
            return Err(Failure::null("action"));
        }
        let n = ACTION_SIDE * ACTION_SIDE;
        if !values.is_null() && values_len < n {
            return Err(Failure::new(
                drystack_status::DRYSTACK_ERR_BUFFER_TOO_SMALL,
                format!("the value map needs {n} floats, the buffer holds {values_len}"),
            ));
        }
        // SAFETY: forwarded contract.
        let (d, i, j) = unsafe { decide(policy, overhead, rows, cols, goal, object, object_side) }?;
        // SAFETY: non-NULL and writable (checked above / by contract).
        unsafe { action.write((i * ACTION_SIDE + j) as u32) };
        let have = d.values.is_some();
        if let (Some(v), false) = (&d.values, values.is_null()) {
            // SAFETY: non-NULL and holding at least n floats (checked above).
            let dst = unsafe { std::slice::from_raw_parts_mut(values, n) };
            for (d, s) in dst.iter_mut().zip(v.iter()) {
                *d = *s;
            }
        }
        if !has_values.is_null() {
            // SAFETY: non-NULL and writable by contract.
            unsafe { has_values.write(i32::from(have)) };
        }
        Ok(())
    })
}

/// `drystack_policy_act` with the decision's yaw: `*action` gets the flat
/// action i·97 + j and `*yaw` the yaw to place the rock at (rad,
/// counter-clockwise seen from above, about the vertical through its centre
/// of mass, as `drystack_env_step_yaw` takes it). Policies of the
/// thesis's unrotated action space (the baselines, a one-yaw network) give
/// 0. The decision needs only the maps: a network that scores several yaws
/// turns the object map itself.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_BUFFER_TOO_SMALL`, `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught
/// panic.
///
/// # Safety
/// As `drystack_policy_act`; `action` and `yaw` writable.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn drystack_policy_act_with_yaw(
    policy: *mut drystack_policy,
    overhead: *const f32,
    rows: usize,
    cols: usize,
    goal: *const f32,
    object: *const f32,
    object_side: usize,
    action: *mut u32,
    yaw: *mut f64,
) -> drystack_status {
    guard(|| {
        if action.is_null() {
            return Err(Failure::null("action"));
        }
        if yaw.is_null() {
            return Err(Failure::null("yaw"));
        }
        // SAFETY: forwarded contract.
        let (d, i, j) = unsafe { decide(policy, overhead, rows, cols, goal, object, object_side) }?;
        // SAFETY: both non-NULL (checked above) and writable by contract.
        unsafe {
            action.write((i * ACTION_SIDE + j) as u32);
            yaw.write(d.yaw);
        }
        Ok(())
    })
}

/// Proposes a placement from a controller's own depth-camera maps, without
/// simulating it (`drystack_scene_plan` simulates in a scene): the policy
/// picks the action (i, j) on the maps (as `drystack_policy_act`), and
/// `*pose` gets the placing pose of the rock's centre of mass by the
/// thesis's placing formula with pixel side `pixel_size` (m):
/// x = i·p + k·p/2, y = j·p + k·p/2, z = max over object pixels n > 1e-4 m
/// of (o + n) − k·p/2, orientation identity, where k = `object_side`. The
/// object map is the rock seen from below, n = depth below the plane k·p/2
/// above the rock's origin (0 where the rock is absent). `*action` (if not
/// NULL) gets the flat action. An object map covering no pixel is
/// `DRYSTACK_ERR_INVALID_ARGUMENT`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_BUFFER_TOO_SMALL`, `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught
/// panic.
///
/// # Safety
/// As `drystack_policy_act`; `pose` writable; `action` NULL or writable.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn drystack_policy_propose(
    policy: *mut drystack_policy,
    overhead: *const f32,
    rows: usize,
    cols: usize,
    goal: *const f32,
    object: *const f32,
    object_side: usize,
    pixel_size: f64,
    pose: *mut drystack_pose,
    action: *mut u32,
) -> drystack_status {
    // SAFETY: forwarded contract.
    guard(|| unsafe {
        propose(
            policy,
            overhead,
            rows,
            cols,
            goal,
            object,
            object_side,
            pixel_size,
            false,
            pose,
            action,
        )
    })
}

/// `drystack_policy_propose` with the decision's yaw: the rock goes down
/// turned by it, as `drystack_env_step_yaw` places it. `*pose` gets the
/// placing pose by the same formula on the object map turned by the yaw
/// (about the vertical through the rock's origin, resampled from the map as
/// the networks turn it), with the orientation that yaw about the vertical
/// (quaternion (0, 0, sin(yaw/2), cos(yaw/2))); `*action` (if not NULL) the
/// flat action. For policies of the unrotated action space (the baselines,
/// a one-yaw network) the yaw is 0 and this is `drystack_policy_propose`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_BUFFER_TOO_SMALL`, `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught
/// panic.
///
/// # Safety
/// As `drystack_policy_propose`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn drystack_policy_propose_yaw(
    policy: *mut drystack_policy,
    overhead: *const f32,
    rows: usize,
    cols: usize,
    goal: *const f32,
    object: *const f32,
    object_side: usize,
    pixel_size: f64,
    pose: *mut drystack_pose,
    action: *mut u32,
) -> drystack_status {
    // SAFETY: forwarded contract.
    guard(|| unsafe {
        propose(
            policy,
            overhead,
            rows,
            cols,
            goal,
            object,
            object_side,
            pixel_size,
            true,
            pose,
            action,
        )
    })
}

/// The proposals' body: the decision, then the placing formula, on the
/// object map turned by the decision's yaw when `turn`.
///
/// # Safety
/// As `drystack_policy_propose`.
#[allow(clippy::too_many_arguments)]
unsafe fn propose(
    policy: *mut drystack_policy,
    overhead: *const f32,
    rows: usize,
    cols: usize,
    goal: *const f32,
    object: *const f32,
    object_side: usize,
    pixel_size: f64,
    turn: bool,
    pose: *mut drystack_pose,
    action: *mut u32,
) -> Result<(), Failure> {
    if pose.is_null() {
        return Err(Failure::null("pose"));
    }
    if !(pixel_size.is_finite() && pixel_size > 0.0) {
        return Err(invalid(format!(
            "pixel_size must be a positive length in metres, got {pixel_size}"
        )));
    }
    // SAFETY: forwarded contract.
    let (d, i, j) = unsafe { decide(policy, overhead, rows, cols, goal, object, object_side) }?;
    // The maps passed the checks in decide(); read them again as slices.
    // SAFETY: non-NULL (checked in decide) and of the stated sizes by contract.
    let (o, n) = unsafe {
        (
            std::slice::from_raw_parts(overhead, rows * cols),
            std::slice::from_raw_parts(object, object_side * object_side),
        )
    };
    let yaw = if turn { d.yaw } else { 0.0 };
    // decide() checked the object map's side, as turn_object_map needs it.
    let turned;
    let n = if yaw == 0.0 {
        n
    } else {
        turned = turn_object_map(n, yaw, [0.0, 0.0]);
        &turned[..]
    };
    let half = object_side as f64 * pixel_size / 2.0;
    let mut top: Option<f64> = None;
    for a in 0..object_side {
        for b in 0..object_side {
            let depth = f64::from(n[a * object_side + b]);
            if depth > COVER_THRESHOLD {
                let h = f64::from(o[(i + a) * cols + j + b]) + depth;
                top = Some(top.map_or(h, |t| t.max(h)));
            }
        }
    }
    let z = top.ok_or_else(|| invalid("the object map covers no pixel (all ≤ 1e-4 m)"))?;
    let planned = drystack_pose {
        position: [
            i as f64 * pixel_size + half,
            j as f64 * pixel_size + half,
            z - half,
        ],
        orientation_xyzw: [0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()],
    };
    // SAFETY: non-NULL and writable by contract.
    unsafe { pose.write(planned) };
    if !action.is_null() {
        // SAFETY: non-NULL and writable by contract.
        unsafe { action.write((i * ACTION_SIDE + j) as u32) };
    }
    Ok(())
}
