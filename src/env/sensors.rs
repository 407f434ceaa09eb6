//! Maps from a controller's own data: the object map of a scanned rock in
//! the gripper (its mesh), and the overhead elevation map of a structure
//! seen as a point cloud. With the thesis's sizes they are the maps the
//! environment observes, so a real robot's data can go to the same
//! policies and planner.

use super::observe::{rasterize, Grid, Surface, MAX_Z, OBJECT_SAMPLE_OFFSET};

/// Why a map could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MapError {
    /// A size or value argument is out of its range.
    #[error("{0}")]
    Invalid(String),
}

/// The object map of a mesh (vertices in its own frame, m) turned by `yaw`
/// (rad, about the vertical axis through the mesh origin): `side × side`
/// pixels of `pixel` m centred on the origin, rows along x, each holding
/// `h − z_bottom` with h = side·pixel / 2, the depth of the mesh's lowest
/// point under the pixel below the plane h above the origin; 0 where the
/// mesh does not cover the pixel. With the thesis's pixel (1/256 m), side
/// (32) and yaw 0 this is the environment's object map exactly.
pub fn object_map(
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
    yaw: f64,
    pixel: f64,
    side: usize,
) -> Result<Vec<f64>, MapError> {
    let bad = |m: String| Err(MapError::Invalid(m));
    if !(pixel.is_finite() && pixel > 0.0) {
        return bad(format!("the pixel size must be positive, got {pixel}"));
    }
    if side == 0 || side > 4096 {
        return bad(format!("the side must be 1 to 4096 px, got {side}"));
    }
    if !yaw.is_finite() {
        return bad(format!("the yaw must be finite, got {yaw}"));
    }
    if let Some(v) = vertices.iter().find(|v| v.iter().any(|c| !c.is_finite())) {
        return bad(format!("a vertex is not finite: {v:?}"));
    }
    if let Some(t) = triangles
        .iter()
        .find(|t| t.iter().any(|&k| k as usize >= vertices.len()))
    {
        return bad(format!(
            "triangle {t:?} names a vertex beyond the {} given",
            vertices.len()
        ));
    }
    let turned: Vec<[f64; 3]> = if yaw == 0.0 {
        vertices.to_vec()
    } else {
        let (s, c) = yaw.sin_cos();
        vertices
            .iter()
            .map(|v| [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])
            .collect()
    };
    let half = side as f64 * pixel / 2.0;
    let grid = Grid {
        origin: [-half, -half],
        pixel,
        rows: side,
        cols: side,
        offset: OBJECT_SAMPLE_OFFSET,
    };
    Ok(rasterize(&turned, triangles, &grid, Surface::Bottom)
        .into_iter()
        .map(|z| z.map_or(0.0, |z| (half - z).max(0.0)))
        .collect())
}

/// What an elevation map holds where no point fell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EmptyCells {
    /// The ground: 0.
    Ground,
    /// The lowest of the filled neighbouring cells (8-neighbourhood),
    /// spreading until every empty cell connected to data is filled (only a
    /// map with no point at all stays 0). The lowest, so that a hole in the
    /// scan never becomes an obstacle. Meant for a cloud that sees the
    /// ground: a cloud of the stones alone floods the whole map.
    FillLowest,
}

/// The overhead elevation map of a point cloud (x, y, z in the map's frame,
/// m): `rows × cols` cells of `pixel` m, cell (i, j) covering
/// [origin.x + i·pixel, origin.x + (i+1)·pixel) × [origin.y + j·pixel, …),
/// each holding the highest z that fell in it, clipped to [0, 0.375];
/// empty cells as `empty` says. Points outside the map are ignored.
pub fn elevation_map(
    points: &[[f64; 3]],
    origin: [f64; 2],
    pixel: f64,
    rows: usize,
    cols: usize,
    empty: EmptyCells,
) -> Result<Vec<f64>, MapError> {
    let bad = |m: String| Err(MapError::Invalid(m));
    if !(pixel.is_finite() && pixel > 0.0) {
        return bad(format!("the pixel size must be positive, got {pixel}"));
    }
    if rows == 0 || cols == 0 || rows > 16384 || cols > 16384 {
        return bad(format!(
            "the map must be 1 to 16384 cells a side, got {rows} × {cols}"
        ));
    }
    if !(origin[0].is_finite() && origin[1].is_finite()) {
        return bad(format!("the origin must be finite, got {origin:?}"));
    }
    if let Some((k, p)) = points
        .iter()
        .enumerate()
        .find(|(_, p)| p.iter().any(|c| !c.is_finite()))
    {
        return bad(format!("point {k} is not finite: {p:?}"));
    }
    let mut cell = highest_per_cell(points, origin, pixel, rows, cols, (0.0, MAX_Z));
    if empty == EmptyCells::FillLowest {
        fill_lowest(&mut cell, rows, cols);
    }
    Ok(cell.into_iter().map(|z| z.unwrap_or(0.0)).collect())
}

/// The highest z of `points` in each cell of a `rows × cols` grid of
/// `pixel` m from `origin` (row-major, rows along x), clamped to
/// `clamp`; `None` where no point fell. Points outside the grid are ignored.
pub(super) fn highest_per_cell(
    points: &[[f64; 3]],
    origin: [f64; 2],
    pixel: f64,
    rows: usize,
    cols: usize,
    clamp: (f64, f64),
) -> Vec<Option<f64>> {
    let mut cell: Vec<Option<f64>> = vec![None; rows * cols];
    for p in points {
        let (u, v) = (
            ((p[0] - origin[0]) / pixel).floor(),
            ((p[1] - origin[1]) / pixel).floor(),
        );
        if u < 0.0 || v < 0.0 || u >= rows as f64 || v >= cols as f64 {
            continue;
        }
        let z = p[2].clamp(clamp.0, clamp.1);
        let c = &mut cell[u as usize * cols + v as usize];
        *c = Some(c.map_or(z, |o: f64| o.max(z)));
    }
    cell
}

/// [`EmptyCells::FillLowest`] over a grid from [`highest_per_cell`].
pub(super) fn fill_lowest(cell: &mut Vec<Option<f64>>, rows: usize, cols: usize) {
    loop {
        let mut next = cell.clone();
        let mut changed = false;
        for i in 0..rows {
            for j in 0..cols {
                if cell[i * cols + j].is_some() {
                    continue;
                }
                let mut low: Option<f64> = None;
                for di in -1i64..=1 {
                    for dj in -1i64..=1 {
                        let (a, b) = (i as i64 + di, j as i64 + dj);
                        if a < 0 || b < 0 || a >= rows as i64 || b >= cols as i64 {
                            continue;
                        }
                        if let Some(z) = cell[a as usize * cols + b as usize] {
                            low = Some(low.map_or(z, |l: f64| l.min(z)));
                        }
                    }
                }
                if low.is_some() {
                    next[i * cols + j] = low;
                    changed = true;
                }
            }
        }
        *cell = next;
        if !changed {
            break;
        }
    }
}
