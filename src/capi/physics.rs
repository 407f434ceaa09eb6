//! C ABI for the physics core: one rock dropped on empty ground.

use super::drystack_status;
use super::guard::{guard, Failure};
use crate::bullet::{PhysicsSettings, PlaceSettings, Pose};
use crate::rock::{Rock, TriMesh};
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
}

/// Reads `n` items from a caller pointer, rejecting NULL when `n > 0`.
///
/// # Safety
/// When non-NULL, `ptr` must point at `n` readable, initialised `T`.
pub(crate) unsafe fn slice_arg<'a, T>(
    ptr: *const T,
    n: usize,
    what: &str,
) -> Result<&'a [T], Failure> {
    if n == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(Failure::null(what));
    }
    // SAFETY: the caller guarantees `n` readable items at `ptr` (documented contract).
    Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
}

/// Places one rock on empty ground with the thesis's placing procedure, in
/// PyBullet's exact physics mode (time step 0.01 s), and reports where it
/// came to rest.
///
/// - `vertices`: `3 * n_vertices` doubles, x y z per vertex, m, mesh frame.
/// - `triangles`: `3 * n_triangles` vertex indices (counter-clockwise from outside).
/// - `mass` (kg, > 0), `com` (3 doubles, m, mesh frame), `friction` (>= 0, rocks 0.6).
/// - `x`, `y`: where the centre of mass is placed, m.
/// - `z`: NULL to start the rock touching the ground, else the centre-of-mass height, m.
/// - `out`: receives the result.
///
/// Returns `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT` (NaN,
/// non-positive mass, index out of range, fewer than 4 non-coplanar points),
/// `DRYSTACK_ERR_PHYSICS` or `DRYSTACK_ERR_TIME_LIMIT` on failure; `*out` is
/// then left untouched.
///
/// # Safety
/// Each non-NULL pointer must point at the number of readable elements stated above,
/// and `out` at one writable `drystack_drop_result`.
#[no_mangle]
pub unsafe extern "C" fn drystack_drop(
    vertices: *const f64,
    n_vertices: usize,
    triangles: *const u32,
    n_triangles: usize,
    mass: f64,
    com: *const f64,
    friction: f64,
    x: f64,
    y: f64,
    z: *const f64,
    out: *mut drystack_drop_result,
) -> drystack_status {
    guard(|| {
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        if vertices.is_null() {
            return Err(Failure::null("vertices"));
        }
        if triangles.is_null() {
            return Err(Failure::null("triangles"));
        }
        if com.is_null() {
            return Err(Failure::null("com"));
        }
        let n_v3 = n_vertices.checked_mul(3).ok_or_else(|| {
            Failure::new(
                drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
                "n_vertices overflows",
            )
        })?;
        let n_t3 = n_triangles.checked_mul(3).ok_or_else(|| {
            Failure::new(
                drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
                "n_triangles overflows",
            )
        })?;
        // SAFETY: the caller guarantees the documented element counts.
        let (v, t, c) = unsafe {
            (
                slice_arg(vertices, n_v3, "vertices")?,
                slice_arg(triangles, n_t3, "triangles")?,
                slice_arg(com, 3, "com")?,
            )
        };
        let mesh = TriMesh {
            vertices: v.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect(),
            triangles: t.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect(),
        };
        // Triangle indices are checked by HullBody::from_mesh in drop_on_ground.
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
        let rock = Rock::with_mass("drop", mesh, mass, [c[0], c[1], c[2]], friction);
        let r = drop_on_ground(
            &rock,
            x,
            y,
            z,
            &PhysicsSettings::default(),
            &PlaceSettings::default(),
        )?;
        let result = drystack_drop_result {
            placing_pose: r.placement.requested.into(),
            pose_after_controlled: r.placement.placed.into(),
            final_pose: r.final_pose.into(),
            steps_controlled: r.placement.steps_controlled,
            steps_free: r.placement.steps_free,
            final_contacts: u32::try_from(r.final_contacts).unwrap_or(u32::MAX),
        };
        // SAFETY: `out` is non-NULL and the caller guarantees it is writable.
        unsafe { out.write(result) };
        Ok(())
    })
}
