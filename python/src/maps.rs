//! Maps from a controller's own data (`drystack::env::sensors`): the object
//! map of a rock's mesh, the overhead elevation map of a point cloud, and an
//! object map turned from the map alone.

use crate::{invalid, Rock};
use drystack::env::observe::{turn_object_map, OBJECT_PIXELS};
use drystack::env::sensors::{elevation_map as core_elevation_map, object_map, EmptyCells};
use numpy::{PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;

/// The object map of `rock`'s mesh turned by `yaw` (rad, about the vertical
/// through its mesh frame's origin): `side × side` float32
/// pixels of `pixel` m, rows along x, each the depth of the rock's lowest
/// point under the plane side·pixel / 2 above the origin, 0 where it does
/// not cover the pixel. The defaults are the environment's (1/256 m, 32 px):
/// at yaw 0 it is the observation's `object` map of that rock.
#[pyfunction]
#[pyo3(signature = (rock, *, yaw=0.0, pixel=1.0 / 256.0, side=32))]
pub(crate) fn rock_object_map<'py>(
    py: Python<'py>,
    rock: &Rock,
    yaw: f64,
    pixel: f64,
    side: usize,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let mesh = &rock.inner.mesh;
    let map = object_map(&mesh.vertices, &mesh.triangles, yaw, pixel, side)
        .map_err(|e| invalid(drystack::report(&e)))?;
    to_array(py, &map, side, side)
}

/// The overhead elevation map of `points` ((n, 3) float64, m, x y z in the
/// map's frame, z the height above the ground): `rows × cols` float32 cells
/// of `pixel` m from `origin` (x, y of cell (0, 0)'s corner), rows along x,
/// each the highest z in it clipped to [0, 0.375] m. Empty cells are 0
/// (`fill="ground"`) or the lowest filled neighbour's height, spreading
/// (`fill="lowest"`, for a cloud that sees the ground). The environment's
/// camera samples pixel (i, j) at ((i+1)·p, j·p): a cloud of its scene gives
/// its overhead map with the default origin (p/2, −p/2), p = 1/256 m.
#[pyfunction]
#[pyo3(signature = (points, *, origin=None, pixel=1.0 / 256.0, rows=128, cols=128, fill="ground"))]
pub(crate) fn elevation_map<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    origin: Option<(f64, f64)>,
    pixel: f64,
    rows: usize,
    cols: usize,
    fill: &str,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let array: PyReadonlyArray2<'_, f64> = points
        .extract()
        .map_err(|_| invalid("points must be an (n, 3) float64 array".into()))?;
    let a = array.as_array();
    if a.ncols() != 3 {
        return Err(invalid(format!(
            "points are {:?}: they need 3 columns",
            a.dim()
        )));
    }
    let empty = match fill {
        "ground" => EmptyCells::Ground,
        "lowest" => EmptyCells::FillLowest,
        other => {
            return Err(invalid(format!(
                "fill must be \"ground\" or \"lowest\", got {other:?}"
            )))
        }
    };
    let (ox, oy) = origin.unwrap_or((pixel / 2.0, -pixel / 2.0));
    let pts: Vec<[f64; 3]> = a.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
    let map = py
        .allow_threads(|| core_elevation_map(&pts, [ox, oy], pixel, rows, cols, empty))
        .map_err(|e| invalid(drystack::report(&e)))?;
    to_array(py, &map, rows, cols)
}

/// An object map (32 × 32 float32, as observations hold) turned by `yaw`
/// (rad) about the vertical through `centre` (m, in the map's frame; (0, 0),
/// the mesh frame's origin, is the vertical [`rock_object_map`] turns
/// about), from the map alone, for a controller that has no mesh. Yaw 0
/// gives the map back.
#[pyfunction]
#[pyo3(signature = (map, yaw, centre=(0.0, 0.0)))]
pub(crate) fn turned_object_map<'py>(
    py: Python<'py>,
    map: &Bound<'py, PyAny>,
    yaw: f64,
    centre: (f64, f64),
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let n = OBJECT_PIXELS;
    let array: PyReadonlyArray2<'_, f32> = map
        .extract()
        .map_err(|_| invalid(format!("the map must be a {n} × {n} float32 array")))?;
    let a = array.as_array();
    if a.dim() != (n, n) {
        return Err(invalid(format!("the map is {:?}, not {n} × {n}", a.dim())));
    }
    if a.iter().any(|v| !v.is_finite()) {
        return Err(invalid("the map holds a value that is not finite".into()));
    }
    if !(yaw.is_finite() && centre.0.is_finite() && centre.1.is_finite()) {
        return Err(invalid(format!(
            "yaw and centre must be finite, got {yaw}, {centre:?}"
        )));
    }
    let flat: Vec<f32> = a.iter().copied().collect();
    let turned = turn_object_map(&flat, yaw, [centre.0, centre.1]);
    let array =
        ndarray::Array2::from_shape_vec((n, n), turned).map_err(|e| invalid(e.to_string()))?;
    Ok(PyArray2::from_owned_array(py, array))
}

fn to_array<'py>(
    py: Python<'py>,
    map: &[f64],
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let array =
        ndarray::Array2::from_shape_vec((rows, cols), map.iter().map(|&v| v as f32).collect())
            .map_err(|e| invalid(e.to_string()))?;
    Ok(PyArray2::from_owned_array(py, array))
}
