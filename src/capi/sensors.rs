//! C ABI for maps from a controller's own data: the object map of a
//! scanned rock's mesh, and the elevation map of a point cloud.

use super::drystack_status;
use super::guard::slice_arg;
use super::guard::{guard, Failure};
use crate::env::sensors::{elevation_map, object_map, EmptyCells, MapError};

/// What `drystack_elevation_map` puts in cells no point fell in.
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum drystack_empty_cells {
    /// The ground: 0.
    DRYSTACK_EMPTY_GROUND = 0,
    /// The lowest filled neighbouring cell, spreading until every empty
    /// cell connected to data is filled (holes in a scan never become
    /// obstacles). For a cloud that sees the ground: a cloud of the stones
    /// alone floods the whole map.
    DRYSTACK_EMPTY_FILL_LOWEST = 1,
}

impl From<MapError> for Failure {
    fn from(e: MapError) -> Self {
        Failure::new(
            drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
            e.to_string(),
        )
    }
}

/// Writes `map` into the caller's `out` (`out_len` floats).
///
/// # Safety
/// A non-NULL `out` must hold `out_len` writable floats.
unsafe fn write_map(map: &[f64], out: *mut f32, out_len: usize) -> Result<(), Failure> {
    if out.is_null() {
        return Err(Failure::null("out"));
    }
    if out_len < map.len() {
        return Err(Failure::new(
            drystack_status::DRYSTACK_ERR_BUFFER_TOO_SMALL,
            format!("the map needs {} floats, out holds {out_len}", map.len()),
        ));
    }
    // SAFETY: non-NULL and holding out_len ≥ map.len() floats by contract.
    let dst = unsafe { std::slice::from_raw_parts_mut(out, map.len()) };
    for (d, &v) in dst.iter_mut().zip(map) {
        *d = v as f32;
    }
    Ok(())
}

/// The object map of a rock's mesh, as the environment computes it: the
/// mesh (`vertices`: x y z per vertex, m, in the rock's frame; `triangles`:
/// 3 indices each) turned by `yaw` (rad, about the vertical axis through
/// the frame's origin), seen from below on `side × side` pixels of `pixel`
/// m centred on the origin, rows along x. Each pixel holds h − z_bottom
/// with h = side·pixel / 2, and 0 where the rock does not cover it. With
/// pixel 1/256, side 32 and yaw 0 it is the environment's object map (give
/// it to `drystack_policy_act` or `drystack_policy_propose`). `out` receives
/// side² floats (`out_len` ≥ side²).
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_BUFFER_TOO_SMALL`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `vertices` must hold 3·n_vertices doubles, `triangles` 3·n_triangles
/// indices, `out` `out_len` floats.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn drystack_object_map(
    vertices: *const f64,
    n_vertices: usize,
    triangles: *const u32,
    n_triangles: usize,
    yaw: f64,
    pixel: f64,
    side: usize,
    out: *mut f32,
    out_len: usize,
) -> drystack_status {
    guard(|| {
        // SAFETY: lengths as documented.
        let v = unsafe { slice_arg(vertices, 3 * n_vertices, "vertices")? };
        // SAFETY: lengths as documented.
        let t = unsafe { slice_arg(triangles, 3 * n_triangles, "triangles")? };
        let v: Vec<[f64; 3]> = v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let t: Vec<[u32; 3]> = t.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        if v.is_empty() || t.is_empty() {
            return Err(Failure::new(
                drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
                "the mesh has no vertices or no triangles",
            ));
        }
        let map = object_map(&v, &t, yaw, pixel, side)?;
        // SAFETY: out holds out_len floats by contract.
        unsafe { write_map(&map, out, out_len) }
    })
}

/// The overhead elevation map of a point cloud (`points`: x y z per point,
/// m, in the map's frame, z up from the ground): `rows × cols` cells of
/// `pixel` m, cell (i, j) covering [origin_x + i·pixel, origin_x +
/// (i+1)·pixel) × [origin_y + j·pixel, origin_y + (j+1)·pixel), rows along x,
/// row-major. Each cell holds the highest z that fell in it, clipped to
/// [0, 0.375] m; cells with no point as `empty` says (a
/// `drystack_empty_cells` value). Points outside the map are ignored. Move
/// a scanner's cloud into this frame first: z is height above the ground. The
/// environment's camera samples pixel (i, j) at ((i+1)·p, j·p): a cloud
/// of its scene gives its overhead map with origin (p/2, −p/2), p = 1/256.
/// `out` receives rows·cols floats.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_BUFFER_TOO_SMALL`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `points` must hold 3·n_points doubles, `out` `out_len` floats.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn drystack_elevation_map(
    points: *const f64,
    n_points: usize,
    origin_x: f64,
    origin_y: f64,
    pixel: f64,
    rows: usize,
    cols: usize,
    empty: i32,
    out: *mut f32,
    out_len: usize,
) -> drystack_status {
    guard(|| {
        // SAFETY: length as documented.
        let p = unsafe { slice_arg(points, 3 * n_points, "points")? };
        let p: Vec<[f64; 3]> = p.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let empty = match empty {
            0 => EmptyCells::Ground,
            1 => EmptyCells::FillLowest,
            other => {
                return Err(Failure::new(
                    drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
                    format!("empty = {other} is not a drystack_empty_cells value"),
                ))
            }
        };
        let map = elevation_map(&p, [origin_x, origin_y], pixel, rows, cols, empty)?;
        // SAFETY: out holds out_len floats by contract.
        unsafe { write_map(&map, out, out_len) }
    })
}
