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
use super::site::Site;
use crate::rock::TriMesh;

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
