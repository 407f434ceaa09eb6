//! C ABI for the physics core: one rock dropped on empty ground.

use super::config::{drystack_env_config, env_config_or_default};
use super::drystack_status;
use super::guard::{guard, Failure};
use super::rock::{drystack_rock, rock_ref};
use crate::bullet::{PhysicsError, Pose};
use crate::single_drop::drop_on_ground;

/// A pose of a body's centre of mass: position (m) and unit quaternion (x, y, z, w).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct drystack_pose {
    /// Position, m.
    pub position: [f64; 3],
    /// Orientation, unit quaternion x, y, z, w.
    pub orientation_xyzw: [f64; 4],
}

impl From<Pose> for drystack_pose {
    fn from(p: Pose) -> Self {
        drystack_pose {
            position: p.position,
            orientation_xyzw: p.orientation_xyzw,
        }
    }
}

/// Result of `drystack_drop`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct drystack_drop_result {
    /// The pose given to the pose reset (position from the placing formula).
    pub placing_pose: drystack_pose,
    /// The pose after the controlled descent (the thesis's placing pose).
    pub pose_after_controlled: drystack_pose,
    /// The pose at rest.
    pub final_pose: drystack_pose,
    /// Steps of the controlled phase, counting the first step after the reset.
    pub steps_controlled: u64,
    /// Steps of the free phase.
    pub steps_free: u64,
    /// Contact points of the rock at rest.
    pub final_contacts: u32,
    /// 1 when the simulation blew up or ran past the placing procedure's
    /// time limit (the poses are then zero).
    pub truncated: i32,
}

/// Places `rock` on empty ground with the thesis's placing procedure, its
/// centre of mass at (`x`, `y`) (m) and identity orientation, in the
/// physics of `config` (NULL: PyBullet's exact mode, time step 0.01 s; the
/// configuration's episode, goal, reward and rocks are not used), and
/// reports where it came to rest in `*out`.
///
/// - `z`: NULL to start the rock touching the ground, else the centre of
///   mass's height, m.
///
/// A blow-up or a placement past the time limit is an outcome, not an
/// error, as in `drystack_env_step`: `DRYSTACK_OK` with `truncated` 1 and
/// the poses zero. A NULL or dead handle, NaN `x`, `y` or `*z` are errors,
/// and `*out` is then left untouched.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_PHYSICS`, `DRYSTACK_ERR_TIME_LIMIT`, `DRYSTACK_ERR_HANDLE`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `rock` NULL or a live rock; `config` NULL or from
/// `drystack_env_config_new`; `z` NULL or one readable double; `out` NULL
/// or one writable `drystack_drop_result`.
#[no_mangle]
pub unsafe extern "C" fn drystack_drop(
    rock: *const drystack_rock,
    config: *const drystack_env_config,
    x: f64,
    y: f64,
    z: *const f64,
    out: *mut drystack_drop_result,
) -> drystack_status {
    guard(|| {
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        // SAFETY: NULL or a live rock by contract.
        let rock = unsafe { rock_ref(rock)? };
        // SAFETY: NULL or a live configuration by contract.
        let c = unsafe { env_config_or_default(config)? };
        let physics = c.physics_settings()?;
        let place = c.env_config_place();
        if !x.is_finite() || !y.is_finite() {
            return Err(Failure::new(
                drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
                "x and y must be finite",
            ));
        }
        // SAFETY: a non-NULL z points at one readable double (documented contract).
        let z = if z.is_null() {
            None
        } else {
            Some(unsafe { *z })
        };
        if z.is_some_and(|z| !z.is_finite()) {
            return Err(Failure::new(
                drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
                "z must be finite",
            ));
        }
        let result = match drop_on_ground(rock, x, y, z, &physics, &place) {
            Ok(r) => drystack_drop_result {
                placing_pose: r.placement.requested.into(),
                pose_after_controlled: r.placement.placed.into(),
                final_pose: r.final_pose.into(),
                steps_controlled: r.placement.steps_controlled,
                steps_free: r.placement.steps_free,
                final_contacts: u32::try_from(r.final_contacts).unwrap_or(u32::MAX),
                truncated: 0,
            },
            Err(PhysicsError::BlowUp { .. } | PhysicsError::TimeLimit { .. }) => {
                drystack_drop_result {
                    truncated: 1,
                    ..Default::default()
                }
            }
            Err(e) => return Err(e.into()),
        };
        // SAFETY: `out` is non-NULL and the caller guarantees it is writable.
        unsafe { out.write(result) };
        Ok(())
    })
}

/// The pose of the rock's source file's frame (the scan's, m) when its
/// centre of mass rests at `com_pose` (as drystack reports every pose):
/// the transform a robot that scanned the stone applies to its scan. It
/// accounts for `drystack_rock_source_offset` and for a turn onto a
/// resting face (`drystack_rock_resting`). A pose that is not finite is
/// `DRYSTACK_ERR_INVALID_ARGUMENT`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `rock` a live rock; `com_pose` readable; `source_pose` writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_rock_source_pose(
    rock: *const drystack_rock,
    com_pose: *const drystack_pose,
    source_pose: *mut drystack_pose,
) -> drystack_status {
    guard(|| {
        // SAFETY: NULL or a live rock by contract.
        let r = unsafe { rock_ref(rock)? };
        // SAFETY: NULL or readable by contract.
        let p = unsafe { com_pose.as_ref() }.ok_or_else(|| Failure::null("com_pose"))?;
        if source_pose.is_null() {
            return Err(Failure::null("source_pose"));
        }
        let p = crate::bullet::Pose {
            position: p.position,
            orientation_xyzw: p.orientation_xyzw,
        };
        if !p.is_finite_unit() {
            return Err(Failure::new(
                drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
                format!("com_pose must be a finite position and a unit quaternion, got {p:?}"),
            ));
        }
        // SAFETY: non-NULL and writable by contract.
        unsafe { source_pose.write(r.source_pose(&p).into()) };
        Ok(())
    })
}
