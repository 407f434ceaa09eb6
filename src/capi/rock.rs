//! C ABI for rocks: generate one or take one of the standard set, read its
//! mesh and mass properties, write its files, free it.

use super::drystack_status;
use super::guard::{guard, guard_free, str_arg, Failure};
use super::handles::{check, hand_out as hand_out_handle, take_back, Kind};
use crate::rock::{write_atomic, Rock, RockParams, RockSet, ScanError, ScanOptions, Units};
use std::ffi::c_char;
use std::sync::OnceLock;

/// An opaque rock. Made by `drystack_rock_generate` or `drystack_rock_standard`;
/// free it with `drystack_rock_free`.
pub struct drystack_rock {
    rock: Rock,
}

fn standard() -> &'static RockSet {
    static SET: OnceLock<RockSet> = OnceLock::new();
    SET.get_or_init(RockSet::standard)
}

fn invalid(msg: impl Into<String>) -> Failure {
    Failure::new(drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT, msg)
}

/// # Safety
/// `rock` must be NULL or a pointer returned by a drystack rock constructor and not yet freed.
pub(crate) unsafe fn rock_ref<'a>(rock: *const drystack_rock) -> Result<&'a Rock, Failure> {
    let rock = check(rock, Kind::Rock, "rock")?;
    // SAFETY: a live rock (checked), not freed during the call by contract.
    unsafe { rock.as_ref() }
        .map(|r| &r.rock)
        .ok_or_else(|| Failure::null("rock"))
}

/// The units named by `units`: `"m"`, `"mm"` or `"auto"`; NULL is `"auto"`.
///
/// # Safety
/// `units` must be NULL or a NUL-terminated string.
pub(crate) unsafe fn units_arg(units: *const c_char) -> Result<Units, Failure> {
    if units.is_null() {
        return Ok(Units::Auto);
    }
    // SAFETY: non-NULL and NUL-terminated by contract.
    let u = unsafe { str_arg(units, "units")? };
    Units::parse(u).ok_or_else(|| {
        invalid(format!(
            "units must be \"m\", \"mm\" or \"auto\", not {u:?}"
        ))
    })
}

/// Copies of the `n` rocks of the handle array `rocks` (named `what` in
/// errors): `DRYSTACK_ERR_NULL_POINTER` for a NULL array or element,
/// `DRYSTACK_ERR_HANDLE` for an element that is not a live rock (freed, of
/// another type, or foreign), the element's index in the message.
///
/// # Safety
/// `rocks` must be NULL or point at `n` readable pointers.
pub(crate) unsafe fn rock_list(
    rocks: *const *const drystack_rock,
    n: usize,
    what: &str,
) -> Result<Vec<Rock>, Failure> {
    // SAFETY: n pointers by contract.
    let handles = unsafe { super::guard::slice_arg(rocks, n, what)? };
    handles
        .iter()
        .enumerate()
        .map(|(k, &h)| {
            // SAFETY: each is checked against the live handles before use.
            unsafe { rock_ref(h) }
                .cloned()
                .map_err(|f| Failure::new(f.status, format!("{what}[{k}]: {}", f.message)))
        })
        .collect()
}

/// # Safety
/// `out` must be NULL or point at writable storage for one pointer.
pub(crate) unsafe fn hand_out(out: *mut *mut drystack_rock, rock: Rock) -> Result<(), Failure> {
    let boxed = hand_out_handle(drystack_rock { rock }, Kind::Rock);
    // SAFETY: `out` was checked non-NULL by the callers and is writable by contract.
    unsafe { out.write(boxed) };
    Ok(())
}

/// # Safety
/// `path` must be NULL or a NUL-terminated string.
pub(crate) unsafe fn path_arg(
    path: *const c_char,
    what: &str,
) -> Result<std::path::PathBuf, Failure> {
    // SAFETY: forwarded contract.
    Ok(std::path::PathBuf::from(unsafe { str_arg(path, what)? }))
}

/// Generates one rock with the thesis's method: irregularity in (0, 1],
/// `subdivisions` (the thesis: 3, at most 6), bounding radius `radius` (m, the
/// thesis: 0.0625) and `seed`. The same arguments give the same rock.
/// On success `*out` owns a new rock; free it with `drystack_rock_free`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `out` must point at writable storage for one pointer.
#[no_mangle]
pub unsafe extern "C" fn drystack_rock_generate(
    irregularity: f64,
    subdivisions: u32,
    radius: f64,
    seed: u64,
    out: *mut *mut drystack_rock,
) -> drystack_status {
    guard(|| {
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        let params = RockParams {
            irregularity,
            subdivisions,
            radius,
            seed,
        };
        let name = format!("{}_{seed}", crate::rock::group_of(irregularity));
        let rock = Rock::generate(name, &params).map_err(|e| invalid(e.to_string()))?;
        // SAFETY: `out` is non-NULL and writable by contract.
        unsafe { hand_out(out, rock) }
    })
}

/// A rock from the caller's mesh, e.g. a scan of the rock in the gripper:
/// `vertices` holds x y z per vertex (m, `3 * n_vertices` doubles),
/// `triangles` three vertex indices per triangle (`3 * n_triangles`,
/// counter-clockwise seen from outside; the mesh must be closed). Its mass,
/// centre of mass and inertia follow from the mesh at uniform `density`
/// (kg/m³; the standard rocks draw theirs from 2 200 to 2 600); `friction`
/// is its lateral friction coefficient (the standard rocks: 0.6, multiplied
/// with the other body's).
/// Free it with `drystack_rock_free`. Returns `DRYSTACK_OK`;
/// `DRYSTACK_ERR_NULL_POINTER` for a NULL `vertices`, `triangles` or `out`;
/// `DRYSTACK_ERR_INVALID_ARGUMENT` for a mesh whose largest extent is outside
/// 1 cm to 5 m (the message names it: a scan in millimetres given as
/// metres), coordinates that are not finite, an index past the vertices, a
/// mesh that is not closed or encloses no volume, or a bad density or
/// friction.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `vertices` and `triangles` must hold the counts given; `out` writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_rock_from_mesh(
    vertices: *const f64,
    n_vertices: usize,
    triangles: *const u32,
    n_triangles: usize,
    density: f64,
    friction: f64,
    out: *mut *mut drystack_rock,
) -> drystack_status {
    guard(|| {
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        if vertices.is_null() || triangles.is_null() {
            return Err(Failure::null("vertices/triangles"));
        }
        // SAFETY: non-NULL and holding the counts given, by contract.
        let mesh = unsafe { super::guard::mesh_arg(vertices, n_vertices, triangles, n_triangles)? };
        let (lo, hi) = mesh.bounds();
        let size = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
        let (min, max) = crate::rock::STONE_SIZE;
        // NaN sizes pass here; from_mesh refuses coordinates that are not finite.
        if size < min || size > max {
            return Err(invalid(format!(
                "the mesh is {size} m across, outside the 1 cm to 5 m a stone may be: are its \
                 vertices in metres? (millimetres read as metres are 1 000 times too large)"
            )));
        }
        let rock = Rock::from_mesh("caller_mesh", mesh, density, friction)
            .map_err(|e| invalid(e.to_string()))?;
        // SAFETY: `out` is non-NULL and writable by contract.
        unsafe { hand_out(out, rock) }
    })
}

/// A rock from a scan file: PLY (ASCII or binary), OBJ or STL, by the
/// file's extension, as scanners and mesh tools write it. `units` is `"m"`,
/// `"mm"` or `"auto"` (NULL: `"auto"`, which reads metres when the largest
/// extent is 0.01 to 5 and millimetres when it is 10 to 5 000); `density`
/// in kg/m³ (300 to 8 000; granite about 2 700); `friction` the lateral
/// friction coefficient (0.6 for the standard rocks). The rock's frame is
/// put at the centre of the scan's bounding box, in metres, with the scan's
/// axes; `drystack_rock_source_offset` says where that is in the scan, so
/// that a pose of the rock gives back the pose of the scan. Mass properties
/// are computed about that centre, exact wherever the scan lies. A concave
/// stone is simulated as convex pieces (`drystack_rock_convex_pieces`).
/// An unreadable file is `DRYSTACK_ERR_IO`; a malformed one
/// `DRYSTACK_ERR_PARSE`; units that cannot be decided, a stone outside
/// 1 cm to 5 m, an open or non-manifold mesh (the message counts its bad
/// edges), an inside-out one or a bad material `DRYSTACK_ERR_INVALID_ARGUMENT`.
/// Free it with `drystack_rock_free`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_IO`, `DRYSTACK_ERR_PARSE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `path` must be a NUL-terminated UTF-8 string, `units` NULL or one;
/// `out` writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_rock_from_file(
    path: *const c_char,
    units: *const c_char,
    density: f64,
    friction: f64,
    out: *mut *mut drystack_rock,
) -> drystack_status {
    guard(|| {
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        // SAFETY: NUL-terminated strings or NULL, by contract.
        let path = unsafe { path_arg(path, "path")? };
        // SAFETY: NULL or NUL-terminated by contract.
        let units = unsafe { units_arg(units)? };
        let opts = ScanOptions {
            units,
            density,
            friction,
            ..ScanOptions::default()
        };
        let rock = Rock::from_scan(&path, &opts).map_err(|e| {
            let status = match &e {
                ScanError::File(f) if f.io.is_some() => drystack_status::DRYSTACK_ERR_IO,
                ScanError::File(_) => drystack_status::DRYSTACK_ERR_PARSE,
                _ => drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
            };
            Failure::new(status, e.to_string())
        })?;
        // SAFETY: `out` is non-NULL and writable by contract.
        unsafe { hand_out(out, rock) }
    })
}

/// Where the rock frame's origin lies in the frame of the file it was read
/// from (3 doubles, m, that frame's axes): a vertex at p in the rock frame is
/// at p + offset in the scan. Zero for generated rocks and caller meshes.
/// A rock whose centre of mass rests at position c with orientation q (as
/// every pose drystack reports) has its scan's frame at
/// c − q·(com + offset), with the same orientation q.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_HANDLE`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `rock` must be a live rock; `offset` 3 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn drystack_rock_source_offset(
    rock: *const drystack_rock,
    offset: *mut f64,
) -> drystack_status {
    guard(|| {
        // SAFETY: NULL or a live rock by contract.
        let r = unsafe { rock_ref(rock)? };
        if offset.is_null() {
            return Err(Failure::null("offset"));
        }
        // SAFETY: non-NULL and 3 doubles long by contract.
        unsafe { std::slice::from_raw_parts_mut(offset, 3).copy_from_slice(&r.source_offset) };
        Ok(())
    })
}

/// How many convex pieces the physics simulates the rock as: 1 for a rock
/// simulated as its convex hull (every generated rock), more for a concave
/// stone (volume below 0.95 of its hull's) read by `drystack_rock_from_file`
/// or made by `drystack_rock_from_mesh`, which split it into convex pieces
/// (V-HACD) that the physics and the maps share. Its mass properties stay
/// those of its mesh.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_BUFFER_TOO_SMALL`, `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught
/// panic.
///
/// # Safety
/// `rock` must be a live rock; `n_pieces` writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_rock_convex_pieces(
    rock: *const drystack_rock,
    n_pieces: *mut usize,
) -> drystack_status {
    guard(|| {
        // SAFETY: NULL or a live rock by contract.
        let r = unsafe { rock_ref(rock)? };
        if n_pieces.is_null() {
            return Err(Failure::null("n_pieces"));
        }
        // SAFETY: non-NULL and writable by contract.
        unsafe { n_pieces.write(r.piece_count()) };
        Ok(())
    })
}

/// The rock's stable resting orientations on a plane, most probable first
/// (the quasi-static model of trimesh's `compute_stable_poses`; see
/// docs/scans.md): `*n_poses` gets their number, and `probabilities` (NULL,
/// or `len` doubles) the first `len` probabilities, which sum to 1 over all
/// of them. `drystack_rock_resting` turns the rock onto pose k.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_BUFFER_TOO_SMALL`, `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught
/// panic.
///
/// # Safety
/// `rock` a live rock; `probabilities` NULL or `len` writable doubles;
/// `n_poses` writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_rock_stable_poses(
    rock: *const drystack_rock,
    probabilities: *mut f64,
    len: usize,
    n_poses: *mut usize,
) -> drystack_status {
    guard(|| {
        // SAFETY: NULL or a live rock by contract.
        let r = unsafe { rock_ref(rock)? };
        if n_poses.is_null() {
            return Err(Failure::null("n_poses"));
        }
        let poses = r.stable_poses();
        if !probabilities.is_null() {
            // SAFETY: `len` writable doubles by contract.
            let out = unsafe { std::slice::from_raw_parts_mut(probabilities, len) };
            for (o, p) in out.iter_mut().zip(&poses) {
                *o = p.probability;
            }
        }
        // SAFETY: non-NULL and writable by contract.
        unsafe { n_poses.write(poses.len()) };
        Ok(())
    })
}

/// A new rock: `rock` turned so that it rests on its stable pose `k`
/// (`drystack_rock_stable_poses`, 0 = most probable), its mesh, centre of
/// mass and inertia rotated about its frame's origin. Placed unrotated or
/// at any yaw it lies on that face; `drystack_rock_source_pose` still gives
/// the pose of the original scan. `k` past the last pose is
/// `DRYSTACK_ERR_OUT_OF_RANGE`. Free it with `drystack_rock_free`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_OUT_OF_RANGE`, `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `rock` a live rock; `out` writable storage for one pointer.
#[no_mangle]
pub unsafe extern "C" fn drystack_rock_resting(
    rock: *const drystack_rock,
    k: usize,
    out: *mut *mut drystack_rock,
) -> drystack_status {
    guard(|| {
        // SAFETY: NULL or a live rock by contract.
        let r = unsafe { rock_ref(rock)? };
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        let poses = r.stable_poses();
        let pose = poses.get(k).ok_or_else(|| {
            Failure::new(
                drystack_status::DRYSTACK_ERR_OUT_OF_RANGE,
                format!(
                    "stable pose {k} of {}: the rock has {}",
                    r.name,
                    poses.len()
                ),
            )
        })?;
        // SAFETY: non-NULL and writable by contract.
        unsafe { hand_out(out, r.resting_on(pose)) }
    })
}

/// Rock `index` (0 ≤ index < 5500) of the standard set: 500 rocks for each
/// irregularity 0.50, 0.55, …, 1.00, in that order. The last 50 of each
/// group are the held-out evaluation rocks. Free it with `drystack_rock_free`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_OUT_OF_RANGE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `out` must point at writable storage for one pointer.
#[no_mangle]
pub unsafe extern "C" fn drystack_rock_standard(
    index: usize,
    out: *mut *mut drystack_rock,
) -> drystack_status {
    guard(|| {
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        let set = standard();
        if index >= set.len() {
            return Err(Failure::new(
                drystack_status::DRYSTACK_ERR_OUT_OF_RANGE,
                format!(
                    "standard rock index {index} is out of range (0..{})",
                    set.len()
                ),
            ));
        }
        let rock = set.get(index).map_err(|e| invalid(e.to_string()))?.clone();
        // SAFETY: `out` is non-NULL and writable by contract.
        unsafe { hand_out(out, rock) }
    })
}

/// Frees a rock. NULL is accepted and ignored.
/// So is a pointer that is not a live rock (freed already: a double
/// free does nothing).
///
/// # Safety
/// `rock` must be NULL or a pointer from a drystack rock constructor, freed once.
#[no_mangle]
pub unsafe extern "C" fn drystack_rock_free(rock: *mut drystack_rock) {
    guard_free(|| {
        // SAFETY: rocks are handed out as drystack_rock only.
        drop(unsafe { take_back(rock, Kind::Rock) });
    });
}

/// The number of vertices and triangles of a rock's mesh.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_HANDLE`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `rock` must be a live rock; `n_vertices` and `n_triangles` writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_rock_counts(
    rock: *const drystack_rock,
    n_vertices: *mut usize,
    n_triangles: *mut usize,
) -> drystack_status {
    guard(|| {
        // SAFETY: NULL or a live rock by contract.
        let r = unsafe { rock_ref(rock)? };
        if n_vertices.is_null() || n_triangles.is_null() {
            return Err(Failure::null("n_vertices/n_triangles"));
        }
        // SAFETY: both checked non-NULL; writable by contract.
        unsafe {
            n_vertices.write(r.mesh.vertices.len());
            n_triangles.write(r.mesh.triangles.len());
        }
        Ok(())
    })
}

/// Copies the mesh into caller buffers: `vertices` receives x y z per vertex
/// (m, rock frame; `vertices_len` ≥ 3·n_vertices doubles) and `triangles`
/// three vertex indices per triangle, counter-clockwise from outside
/// (`triangles_len` ≥ 3·n_triangles). A short buffer is
/// `DRYSTACK_ERR_BUFFER_TOO_SMALL` and nothing is written.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_BUFFER_TOO_SMALL`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `rock` must be a live rock; each buffer must hold its stated length.
#[no_mangle]
pub unsafe extern "C" fn drystack_rock_mesh(
    rock: *const drystack_rock,
    vertices: *mut f64,
    vertices_len: usize,
    triangles: *mut u32,
    triangles_len: usize,
) -> drystack_status {
    guard(|| {
        // SAFETY: NULL or a live rock by contract.
        let r = unsafe { rock_ref(rock)? };
        if vertices.is_null() || triangles.is_null() {
            return Err(Failure::null("vertices/triangles"));
        }
        let (nv, nt) = (3 * r.mesh.vertices.len(), 3 * r.mesh.triangles.len());
        if vertices_len < nv || triangles_len < nt {
            return Err(Failure::new(
                drystack_status::DRYSTACK_ERR_BUFFER_TOO_SMALL,
                format!(
                    "need {nv} doubles and {nt} indices, got {vertices_len} and {triangles_len}"
                ),
            ));
        }
        // SAFETY: both buffers are non-NULL and hold at least nv / nt elements (checked above).
        let (v, t) = unsafe {
            (
                std::slice::from_raw_parts_mut(vertices, nv),
                std::slice::from_raw_parts_mut(triangles, nt),
            )
        };
        for (dst, src) in v.chunks_exact_mut(3).zip(&r.mesh.vertices) {
            dst.copy_from_slice(src);
        }
        for (dst, src) in t.chunks_exact_mut(3).zip(&r.mesh.triangles) {
            dst.copy_from_slice(src);
        }
        Ok(())
    })
}

/// Mass (kg), centre of mass (3 doubles, m, rock frame) and inertia tensor
/// about the centre of mass (9 doubles, row-major, kg·m²).
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_HANDLE`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `rock` must be a live rock; `mass` writable, `com` 3 and `inertia` 9 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn drystack_rock_mass_properties(
    rock: *const drystack_rock,
    mass: *mut f64,
    com: *mut f64,
    inertia: *mut f64,
) -> drystack_status {
    guard(|| {
        // SAFETY: NULL or a live rock by contract.
        let r = unsafe { rock_ref(rock)? };
        if mass.is_null() || com.is_null() || inertia.is_null() {
            return Err(Failure::null("mass/com/inertia"));
        }
        // SAFETY: all non-NULL; sizes 1, 3 and 9 by contract.
        unsafe {
            mass.write(r.mass);
            std::slice::from_raw_parts_mut(com, 3).copy_from_slice(&r.com);
            let dst = std::slice::from_raw_parts_mut(inertia, 9);
            for (row, src) in dst.chunks_exact_mut(3).zip(&r.inertia) {
                row.copy_from_slice(src);
            }
        }
        Ok(())
    })
}

/// Writes the rock's OBJ (with normals) to `path`, through a temporary file
/// and a rename. An unwritable path is `DRYSTACK_ERR_IO`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_IO`, `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `rock` must be a live rock; `path` a NUL-terminated UTF-8 string.
#[no_mangle]
pub unsafe extern "C" fn drystack_rock_write_obj(
    rock: *const drystack_rock,
    path: *const c_char,
) -> drystack_status {
    guard(|| {
        // SAFETY: NULL or a live rock / C string by contract.
        let (r, p) = unsafe { (rock_ref(rock)?, path_arg(path, "path")?) };
        write_atomic(&p, r.obj_text().as_bytes())
            .map_err(|e| Failure::new(drystack_status::DRYSTACK_ERR_IO, e.to_string()))
    })
}

/// Writes the rock's URDF (the reference's layout) to `path`, naming
/// `mesh_filename` (relative to the URDF's folder) as its mesh.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_IO`, `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `rock` must be a live rock; `path` and `mesh_filename` NUL-terminated UTF-8 strings.
#[no_mangle]
pub unsafe extern "C" fn drystack_rock_write_urdf(
    rock: *const drystack_rock,
    path: *const c_char,
    mesh_filename: *const c_char,
) -> drystack_status {
    guard(|| {
        // SAFETY: NULL or a live rock / C strings by contract.
        let (r, p, m) = unsafe {
            (
                rock_ref(rock)?,
                path_arg(path, "path")?,
                path_arg(mesh_filename, "mesh_filename")?,
            )
        };
        let mesh = m.to_str().unwrap_or_default().to_string();
        write_atomic(&p, r.urdf_text(&mesh).as_bytes())
            .map_err(|e| Failure::new(drystack_status::DRYSTACK_ERR_IO, e.to_string()))
    })
}
