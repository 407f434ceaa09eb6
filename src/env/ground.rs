//! A scanned ground: a static triangle mesh under the stones (the site as a
//! scanner saw it, with the stones already built), in the physics and the
//! maps, in place of the flat plane's surface.
//!
//! The maps see the ground's top surface as their base layer: the overhead
//! map is the highest of the ground and the rocks, and the placing formula
//! lays stones onto it. The goal is given over the ground: the goal map is
//! the ground's height plus the goal's inside the rectangle, and the
//! metrics (IoU, occupancy) compare what stands above the ground with the
//! goal's height. The flat ground stays at z = 0 under the mesh, so a stone
//! that leaves the scanned area still lands.

use super::observe::{rasterize, Surface};
use super::sensors::{fill_lowest, highest_per_cell, MapError};
use super::site::Site;
use crate::bullet::{PhysicsError, StaticMesh};
use crate::rock::TriMesh;
use std::sync::{Arc, Mutex};

/// A scanned ground (world frame, m): its triangle mesh, with the physics'
/// collision tree built once and shared by every world the environment, its
/// forks and a planner's trials make, and its height map over the last site
/// asked cached. A cheap handle: clones share all of it.
#[derive(Clone)]
pub struct Ground(Arc<GroundData>);

struct GroundData {
    mesh: TriMesh,
    physics: StaticMesh,
    heights: Mutex<Option<(Site, Arc<Vec<f64>>)>>,
    /// The mesh for geometric queries (parry's), made on first use.
    collider: std::sync::OnceLock<Option<parry3d_f64::shape::TriMesh>>,
}

impl Ground {
    /// The ground made of `mesh` (open or closed; world frame, m). Fails
    /// like [`StaticMesh::new`] on non-finite vertices, indices out of range
    /// or an empty mesh.
    pub fn new(mesh: TriMesh) -> Result<Ground, PhysicsError> {
        let physics = StaticMesh::new(&mesh.vertices, &mesh.triangles)?;
        Ok(Ground(Arc::new(GroundData {
            mesh,
            physics,
            heights: Mutex::new(None),
            collider: std::sync::OnceLock::new(),
        })))
    }

    /// The ground's mesh.
    pub fn mesh(&self) -> &TriMesh {
        &self.0.mesh
    }

    /// The mesh as the physics adds it.
    pub(crate) fn physics(&self) -> &StaticMesh {
        &self.0.physics
    }

    /// The mesh for geometric queries; `None` when parry refuses it (all
    /// its triangles degenerate).
    pub(crate) fn collider(&self) -> Option<&parry3d_f64::shape::TriMesh> {
        self.0
            .collider
            .get_or_init(|| {
                let v = self.0.mesh.vertices.iter();
                let vertices = v.map(|p| parry3d_f64::math::Vector::new(p[0], p[1], p[2]));
                parry3d_f64::shape::TriMesh::new(vertices.collect(), self.0.mesh.triangles.clone())
                    .ok()
            })
            .as_ref()
    }

    /// How far `points` (world frame, m) lie under the ground's top surface
    /// at their x, y, m: the deepest, 0 when none is under it (points beyond
    /// the mesh are not under it).
    pub fn depth_under(&self, points: &[[f64; 3]]) -> f64 {
        let Some(mesh) = self.collider() else {
            return 0.0;
        };
        use parry3d_f64::math::Vector;
        use parry3d_f64::query::{Ray, RayCast};
        let (_, hi) = self.0.mesh.bounds();
        let top = hi[2] + 1.0;
        points
            .iter()
            .filter_map(|p| {
                let ray = Ray::new(Vector::new(p[0], p[1], top), Vector::new(0.0, 0.0, -1.0));
                let t = mesh.cast_local_ray(&ray, f64::MAX, true)?;
                Some(top - t - p[2])
            })
            .fold(0.0, f64::max)
    }

    /// [`ground_heights`] over `site`'s grid, computed once per site.
    pub fn heights(&self, site: &Site) -> Arc<Vec<f64>> {
        let mut cached = self
            .0
            .heights
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        match &*cached {
            Some((s, h)) if s == site => h.clone(),
            _ => {
                let h = Arc::new(ground_heights(&self.0.mesh, site));
                *cached = Some((*site, h.clone()));
                h
            }
        }
    }
}

impl std::fmt::Debug for Ground {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ground")
            .field("vertices", &self.0.mesh.vertices.len())
            .field("triangles", &self.0.mesh.triangles.len())
            .finish()
    }
}

/// The ground's top surface over `site`'s overhead grid (m, row-major),
/// clipped to [0, max_z]; 0 where the mesh does not reach.
pub fn ground_heights(mesh: &TriMesh, site: &Site) -> Vec<f64> {
    rasterize(
        &mesh.vertices,
        &mesh.triangles,
        &site.overhead_grid(),
        Surface::Top,
    )
    .into_iter()
    .map(|z| z.map_or(0.0, |z| z.clamp(0.0, site.max_z)))
    .collect()
}

/// Heights above the ground: `overhead − base`, at least 0 (m).
pub fn above(overhead: &[f64], base: &[f64]) -> Vec<f64> {
    overhead
        .iter()
        .zip(base)
        .map(|(o, b)| (o - b).max(0.0))
        .collect()
}

/// `mesh` moved so that its lowest point is at z = 0 and the low corner of
/// its xy bounding box at `corner` (m): a scan in its sensor's frame (z up)
/// laid on a site. Returns the moved mesh and the translation applied.
pub fn level(mesh: &TriMesh, corner: [f64; 2]) -> (TriMesh, [f64; 3]) {
    let (lo, _) = mesh.bounds();
    let shift = [corner[0] - lo[0], corner[1] - lo[1], -lo[2]];
    let moved = TriMesh {
        vertices: mesh
            .vertices
            .iter()
            .map(|v| [v[0] + shift[0], v[1] + shift[1], v[2] + shift[2]])
            .collect(),
        triangles: mesh.triangles.clone(),
    };
    (moved, shift)
}

/// Most cells [`height_field`] makes (16 Mi: 4 m square at 1 mm).
pub const HEIGHT_FIELD_MAX_CELLS: usize = 1 << 24;

/// A ground surface from a point cloud of the site (world frame, z up, m),
/// as a depth camera or a laser scanner gives it: the cloud's xy bounding box
/// cut into square cells of `pixel` m, each holding the highest z that fell
/// in it (the top surface, as the overhead map sees it). Cells no point
/// reaches take the lowest of their filled neighbours, spreading until all
/// are filled ([`super::sensors::EmptyCells::FillLowest`]), so a hole in
/// the scan never becomes an obstacle. The surface is the grid of cell
/// centres, two triangles per four neighbouring cells: it spans the box
/// less half a cell on each side. A point that is not finite, a pixel that
/// is not a positive length, a cloud narrower than two cells in x or y, or
/// more than [`HEIGHT_FIELD_MAX_CELLS`] cells is [`MapError::Invalid`].
pub fn height_field(points: &[[f64; 3]], pixel: f64) -> Result<TriMesh, MapError> {
    let bad = |m: String| Err(MapError::Invalid(m));
    if !(pixel.is_finite() && pixel > 0.0) {
        return bad(format!(
            "the cell size must be a positive length, got {pixel} m"
        ));
    }
    if let Some((k, p)) = points
        .iter()
        .enumerate()
        .find(|(_, p)| p.iter().any(|c| !c.is_finite()))
    {
        return bad(format!("point {k} is not finite: {p:?}"));
    }
    let (lo3, hi3) = crate::rock::point_bounds(points);
    let (lo, hi) = ([lo3[0], lo3[1]], [hi3[0], hi3[1]]);
    let cells = |k: usize| ((hi[k] - lo[k]) / pixel).floor() + 1.0;
    let (rows, cols) = (cells(0), cells(1));
    if points.is_empty() || rows < 2.0 || cols < 2.0 {
        return bad(format!(
            "the cloud of {} points spans fewer than two {pixel} m cells in x or y",
            points.len()
        ));
    }
    if rows * cols > HEIGHT_FIELD_MAX_CELLS as f64 {
        return bad(format!(
            "{rows} × {cols} cells of {pixel} m are more than {HEIGHT_FIELD_MAX_CELLS}: \
             use larger cells"
        ));
    }
    let (rows, cols) = (rows as usize, cols as usize);
    let mut cell = highest_per_cell(
        points,
        lo,
        pixel,
        rows,
        cols,
        (f64::NEG_INFINITY, f64::INFINITY),
    );
    fill_lowest(&mut cell, rows, cols);
    let mut vertices = Vec::with_capacity(rows * cols);
    for i in 0..rows {
        for j in 0..cols {
            let z = cell[i * cols + j].unwrap_or_else(|| unreachable!("a cloud fills its box"));
            vertices.push([
                lo[0] + (i as f64 + 0.5) * pixel,
                lo[1] + (j as f64 + 0.5) * pixel,
                z,
            ]);
        }
    }
    let mut triangles = Vec::with_capacity(2 * (rows - 1) * (cols - 1));
    for i in 0..rows - 1 {
        for j in 0..cols - 1 {
            let k = |a: usize, b: usize| ((i + a) * cols + j + b) as u32;
            // Counter-clockwise seen from above: the surface faces up.
            triangles.push([k(0, 0), k(1, 0), k(1, 1)]);
            triangles.push([k(0, 0), k(1, 1), k(0, 1)]);
        }
    }
    Ok(TriMesh {
        vertices,
        triangles,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cloud_of_a_tilted_plane_with_a_hole_is_its_plane_and_the_hole_its_low_side() {
        // z = 0.1 + 0.2 x over [0, 0.5) × [0, 0.25), sampled every 1/256 m
        // (binary fractions: the cell arithmetic is exact), four samples per
        // cell of 1/128 m, none in cells (40..60, 10..20).
        let p = 1.0 / 128.0;
        let plane = |x: f64| 0.1 + 0.2 * x;
        let in_hole = |i: usize, j: usize| (40..60).contains(&i) && (10..20).contains(&j);
        let mut points = Vec::new();
        for a in 0..128 {
            for b in 0..64 {
                if !in_hole(a / 2, b / 2) {
                    let (x, y) = (a as f64 / 256.0, b as f64 / 256.0);
                    points.push([x, y, plane(x)]);
                }
            }
        }
        let field = height_field(&points, p).unwrap();
        assert_eq!(field.vertices.len(), 64 * 32);
        assert_eq!(field.triangles.len(), 2 * 63 * 31);
        for (k, v) in field.vertices.iter().enumerate() {
            let (i, j) = (k / 32, k % 32);
            assert_eq!(v[0], (i as f64 + 0.5) * p);
            assert_eq!(v[1], (j as f64 + 0.5) * p);
            // A cell's highest point is its second column of samples.
            let top = plane((2 * i + 1) as f64 / 256.0);
            if in_hole(i, j) {
                // Filled from the lowest neighbours: within the heights on
                // the hole's rim, from its low edge to its high one.
                let (low, high) = (plane(79.0 / 256.0), plane(121.0 / 256.0));
                assert!(v[2] >= low && v[2] <= high, "cell {i}, {j}: {}", v[2]);
            } else {
                assert_eq!(v[2], top, "cell {i}, {j}");
            }
        }
        // Every triangle faces up.
        for t in &field.triangles {
            let [a, b, c] = t.map(|k| field.vertices[k as usize]);
            let n = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            assert!(n > 0.0);
        }
    }

    #[test]
    fn bad_clouds_and_cells_are_refused() {
        let ok = [[0.0, 0.0, 0.0], [0.1, 0.1, 0.0]];
        assert!(height_field(&ok, 0.01).is_ok());
        for pixel in [0.0, -0.01, f64::NAN, f64::INFINITY] {
            assert!(height_field(&ok, pixel).is_err(), "{pixel}");
        }
        let nan = [[0.0, 0.0, 0.0], [0.1, f64::NAN, 0.0]];
        let err = height_field(&nan, 0.01).unwrap_err().to_string();
        assert!(err.contains("point 1"), "{err}");
        assert!(height_field(&[], 0.01).is_err());
        // A line of points spans one cell across.
        assert!(height_field(&[[0.0, 0.0, 0.0], [1.0, 0.001, 0.0]], 0.01).is_err());
        let err = height_field(&[[0.0, 0.0, 0.0], [100.0, 100.0, 0.0]], 0.001)
            .unwrap_err()
            .to_string();
        assert!(err.contains("larger cells"), "{err}");
    }
}
