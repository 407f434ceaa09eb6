//! A scanned ground from C: a mesh or a point cloud given as arrays, or a
//! scan file read as the command line reads one (`docs/scans.md`).

use super::config::{drystack_env_config, set_env};
use super::guard::{drystack_status, Failure};
use crate::env::ground::Ground;
use crate::rock::ScanError;
use std::ffi::c_char;

fn invalid(msg: impl Into<String>) -> Failure {
    Failure::new(drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT, msg)
}

/// A scanned ground under the stones instead of the flat ground's surface
/// (`docs/scans.md`, "A scanned ground"): a static triangle mesh in the
/// world frame, `vertices` x y z per vertex (m, `3 * n_vertices` doubles) and
/// `triangles` three indices per triangle (`3 * n_triangles`; open surfaces
/// are fine), copied. The physics, the maps and the goal stand on it; the
/// flat ground stays at z = 0 beneath it. `n_triangles` 0 removes it (the
/// pointers may then be NULL). A value that is not finite or an index past
/// the vertices is `DRYSTACK_ERR_INVALID_ARGUMENT`, and the configuration
/// stays as it was.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_PHYSICS` (the engine could not build the mesh's tree), `DRYSTACK_ERR_HANDLE`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`; `vertices` and
/// `triangles` must hold the counts given.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_config_set_ground(
    config: *mut drystack_env_config,
    vertices: *const f64,
    n_vertices: usize,
    triangles: *const u32,
    n_triangles: usize,
) -> drystack_status {
    let read = || -> Result<Option<Ground>, Failure> {
        if n_triangles == 0 {
            return Ok(None);
        }
        // SAFETY: holding the counts given, by contract.
        let mesh = unsafe { super::guard::mesh_arg(vertices, n_vertices, triangles, n_triangles)? };
        if let Some(k) = mesh.vertices.iter().flatten().position(|x| !x.is_finite()) {
            return Err(invalid(format!("vertex coordinate {k} is not finite")));
        }
        if let Some(k) = mesh
            .triangles
            .iter()
            .flatten()
            .position(|&i| i as usize >= n_vertices)
        {
            return Err(invalid(format!(
                "triangle index {k} is {}, past the {n_vertices} vertices",
                mesh.triangles[k / 3][k % 3]
            )));
        }
        Ok(Some(Ground::new(mesh)?))
    };
    // SAFETY: forwarded contract.
    unsafe {
        set_env(config, |c| {
            c.ground = read()?;
            Ok(())
        })
    }
}

/// A ground made from a point cloud of the site (world frame, z up, m;
/// `points` x y z per point, `3 * n_points` doubles, copied), as a depth
/// camera or a laser scanner gives it, in place of the flat ground's
/// surface (`docs/scans.md`, "A ground from a point cloud"). The cloud's xy
/// bounding box is cut into square cells of `cell` m, each holding the
/// highest z in it; empty cells take their lowest filled neighbour's height;
/// the surface through the cell centres is then the ground, as
/// `drystack_env_config_set_ground` sets one. `n_points` 0 removes the
/// ground (`points` may then be NULL). A value that is not finite, a `cell`
/// that is not a positive length, a cloud narrower than two cells, or more
/// than 16 Mi cells is `DRYSTACK_ERR_INVALID_ARGUMENT`, and the
/// configuration stays as it was.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_PHYSICS` (the engine could not build the mesh's tree), `DRYSTACK_ERR_HANDLE`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`; `points` must
/// hold `3 * n_points` doubles.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_config_set_ground_points(
    config: *mut drystack_env_config,
    points: *const f64,
    n_points: usize,
    cell: f64,
) -> drystack_status {
    let read = || -> Result<Option<Ground>, Failure> {
        if n_points == 0 {
            return Ok(None);
        }
        let n = n_points
            .checked_mul(3)
            .ok_or_else(|| invalid("the point count overflows"))?;
        // SAFETY: holding the count given, by contract.
        let flat = unsafe { super::guard::slice_arg(points, n, "points")? };
        let cloud: Vec<[f64; 3]> = flat.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
        let field =
            crate::env::ground::height_field(&cloud, cell).map_err(|e| invalid(e.to_string()))?;
        Ok(Some(Ground::new(field)?))
    };
    // SAFETY: forwarded contract.
    unsafe {
        set_env(config, |c| {
            c.ground = read()?;
            Ok(())
        })
    }
}

/// A ground read from a scan file into `config`, as `drystack wall --ground`
/// or `--ground-points` reads one. `cell` 0 reads a surface mesh (PLY, ASCII
/// or binary, OBJ or STL, by the extension; open surfaces are fine); a
/// positive `cell` reads a point cloud (a PLY file's vertices, its faces ignored, or XYZ
/// text: `.xyz`, `.txt`, `.pts`) and makes the height field of `cell` m
/// cells that `drystack_env_config_set_ground_points` makes. `units` is
/// `"m"`, `"mm"` or `"auto"` (NULL: `"auto"`), as for
/// `drystack_rock_from_file`. `lay` 1 lays the scan on the site as the
/// command line does (a sensor's z-up frame: its lowest point at z = 0 and
/// its bounding box's low corner at the origin); 0 keeps the file's frame
/// (in metres). `bounds` (may be NULL) receives the laid ground's bounding
/// box, 6 doubles: x, y, z low then x, y, z high (m); heights are observed
/// only up to the site's `max_z`, so a controller raises it by the ground's
/// top (`drystack_env_config_set_site`). Returns `DRYSTACK_OK`;
/// `DRYSTACK_ERR_NULL_POINTER` for a NULL `config` or `path`;
/// `DRYSTACK_ERR_HANDLE` for a `config` that is not live; `DRYSTACK_ERR_IO`
/// for a file that cannot be read; `DRYSTACK_ERR_PARSE` for one that cannot
/// be understood; `DRYSTACK_ERR_INVALID_ARGUMENT` for a path or units that are
/// not UTF-8, unknown units or units that cannot be decided, a `cell` or
/// `lay` out of range, an empty scan or a cloud narrower than two cells. On
/// error the configuration stays as it was.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_IO`, `DRYSTACK_ERR_PARSE`, `DRYSTACK_ERR_PHYSICS` (the engine could not build the
/// mesh's tree), `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`; `path` NULL or
/// a NUL-terminated string, `units` NULL or one; `bounds` NULL or writable
/// for 6 doubles.
#[no_mangle]
pub unsafe extern "C" fn drystack_env_config_set_ground_file(
    config: *mut drystack_env_config,
    path: *const c_char,
    units: *const c_char,
    cell: f64,
    lay: i32,
    bounds: *mut f64,
) -> drystack_status {
    let read = || -> Result<(Ground, [f64; 6]), Failure> {
        // SAFETY: NULL or NUL-terminated, by contract.
        let path = unsafe { super::rock::path_arg(path, "path")? };
        // SAFETY: NULL or NUL-terminated, by contract.
        let units = unsafe { super::rock::units_arg(units)? };
        if !(cell.is_finite() && cell >= 0.0) {
            return Err(invalid(format!(
                "cell must be 0 (a mesh) or a positive length in m (a point cloud), got {cell}"
            )));
        }
        if !(lay == 0 || lay == 1) {
            return Err(invalid(format!("lay must be 0 or 1, got {lay}")));
        }
        let file = |e: ScanError| {
            let status = match &e {
                ScanError::File(f) if f.io.is_some() => drystack_status::DRYSTACK_ERR_IO,
                ScanError::File(_) => drystack_status::DRYSTACK_ERR_PARSE,
                _ => drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
            };
            Failure::new(status, crate::report(&e))
        };
        let mesh = if cell > 0.0 {
            let points = crate::rock::read_points(&path, units).map_err(file)?;
            crate::env::ground::height_field(&points, cell)
                .map_err(|e| invalid(format!("{}: {}", path.display(), crate::report(&e))))?
        } else {
            crate::rock::read_surface(&path, units).map_err(file)?
        };
        if mesh.triangles.is_empty() {
            return Err(invalid(format!(
                "{}: the scan has no triangles",
                path.display()
            )));
        }
        let mesh = if lay == 1 {
            crate::env::ground::level(&mesh, [0.0, 0.0]).0
        } else {
            mesh
        };
        let (lo, hi) = mesh.bounds();
        let ground = Ground::new(mesh)?;
        Ok((ground, [lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]]))
    };
    // SAFETY: forwarded contract.
    unsafe {
        set_env(config, |c| {
            let (ground, b) = read()?;
            c.ground = Some(ground);
            if !bounds.is_null() {
                // SAFETY: writable for 6 doubles by contract.
                std::ptr::copy_nonoverlapping(b.as_ptr(), bounds, 6);
            }
            Ok(())
        })
    }
}
