//! [`StaticMesh`]: a static triangle mesh (a scanned ground) whose
//! bounding-volume tree is built once and shared by every world that adds it.

use super::ffi;
use super::world::{status, PhysicsError};
use std::ptr::NonNull;

/// A static triangle mesh in the world frame (m), ready to add to any number
/// of [`super::World`]s with [`super::World::add_mesh`]. Building the tree is
/// what a scanned ground costs (thousands of triangles); planners make many
/// short-lived worlds over one ground, so it is built here once. Immutable;
/// cheap to share behind an `Arc`.
pub struct StaticMesh {
    raw: NonNull<ffi::dsb_mesh>,
    triangles: usize,
}

// SAFETY: the C++ mesh is immutable after dsb_mesh_new returns. Worlds only
// read its vertices, indices and tree (Bullet's queries on a
// btBvhTriangleMeshShape's tree and btTriangleIndexVertexArray are const and
// keep no state in them), and its lifetime is a std::shared_ptr whose count
// is atomic. So it may be sent to and shared between threads.
unsafe impl Send for StaticMesh {}
// SAFETY: see above: every use through `&StaticMesh` is a read.
unsafe impl Sync for StaticMesh {}

impl StaticMesh {
    /// Copies the mesh (vertices in m, triangles as vertex indices; open or
    /// closed) and builds its tree. Non-finite vertices, indices out of range,
    /// fewer than 3 vertices or no triangle are [`PhysicsError::Engine`].
    pub fn new(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Result<Self, PhysicsError> {
        let mut raw = std::ptr::null_mut();
        // SAFETY: `vertices` holds 3 * len contiguous f64 and `triangles` 3 *
        // len contiguous u32 ([T; 3] has no padding); the shim copies both
        // during the call, checks every value and index, and writes `raw`.
        let st = unsafe {
            ffi::dsb_mesh_new(
                vertices.as_ptr().cast::<f64>(),
                vertices.len(),
                triangles.as_ptr().cast::<u32>(),
                triangles.len(),
                &mut raw,
            )
        };
        status(st, "building a static mesh")?;
        let raw = NonNull::new(raw)
            .ok_or_else(|| PhysicsError::Engine("building a static mesh: no mesh".into()))?;
        Ok(StaticMesh {
            raw,
            triangles: triangles.len(),
        })
    }

    /// Number of triangles.
    pub fn triangles(&self) -> usize {
        self.triangles
    }

    pub(super) fn as_ptr(&self) -> *const ffi::dsb_mesh {
        self.raw.as_ptr()
    }
}

impl Drop for StaticMesh {
    fn drop(&mut self) {
        // SAFETY: `raw` came from dsb_mesh_new and is released exactly once;
        // worlds that added the mesh hold their own references.
        unsafe { ffi::dsb_mesh_free(self.raw.as_ptr()) };
    }
}

impl std::fmt::Debug for StaticMesh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StaticMesh")
            .field("triangles", &self.triangles)
            .finish()
    }
}
