//! Convex hull of a 3-D point set (incremental, with a tolerance relative to
//! the set's size so near-coplanar and duplicate points are absorbed).

use super::mesh::TriMesh;
use nalgebra::Vector3;
use std::collections::HashSet;

/// Why a hull could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HullError {
    /// Fewer than 4 points, or all within the tolerance of a plane, line or point.
    #[error("degenerate point set: {0}")]
    Degenerate(&'static str),
    /// A coordinate is NaN or infinite.
    #[error("point {0} has a non-finite coordinate")]
    NonFinite(usize),
}

/// Relative tolerance: a point closer than this times the set's extent to a
/// face plane counts as on it.
pub const HULL_TOLERANCE: f64 = 1e-10;

struct Face {
    v: [usize; 3],
    n: Vector3<f64>,
    d: f64,
    alive: bool,
}

fn face(p: &[Vector3<f64>], a: usize, b: usize, c: usize) -> Face {
    let n = (p[b] - p[a]).cross(&(p[c] - p[a]));
    let len = n.norm();
    let n = if len > 0.0 { n / len } else { n };
    Face {
        v: [a, b, c],
        n,
        d: n.dot(&p[a]),
        alive: true,
    }
}

/// The convex hull as a closed triangle mesh with outward (counter-clockwise
/// from outside) triangles. Only hull vertices are kept, in input order.
pub fn convex_hull(points: &[[f64; 3]]) -> Result<TriMesh, HullError> {
    if let Some(i) = points.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(HullError::NonFinite(i));
    }
    if points.len() < 4 {
        return Err(HullError::Degenerate("fewer than 4 points"));
    }
    let p: Vec<Vector3<f64>> = points.iter().map(|a| Vector3::from(*a)).collect();
    let (lo, hi) = p.iter().fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), q| (lo.inf(q), hi.sup(q)),
    );
    let scale = (hi - lo).max();
    if scale <= 0.0 {
        return Err(HullError::Degenerate("all points coincide"));
    }
    let eps = HULL_TOLERANCE * scale;

    let ([i0, i1, i2, i3], mut faces) = initial_tetrahedron(&p, eps)?;

    let mut visible = Vec::new();
    let mut edges: HashSet<(usize, usize)> = HashSet::new();
    for (k, q) in p.iter().enumerate() {
        if k == i0 || k == i1 || k == i2 || k == i3 {
            continue;
        }
        visible.clear();
        visible.extend(
            faces
                .iter()
                .enumerate()
                .filter(|(_, f)| f.alive && f.n.dot(q) - f.d > eps)
                .map(|(i, _)| i),
        );
        if visible.is_empty() {
            continue;
        }
        edges.clear();
        for &fi in &visible {
            let [a, b, c] = faces[fi].v;
            for e in [(a, b), (b, c), (c, a)] {
                // An edge shared by two visible faces appears once each way: drop both.
                if !edges.remove(&(e.1, e.0)) {
                    edges.insert(e);
                }
            }
            faces[fi].alive = false;
        }
        let mut horizon: Vec<(usize, usize)> = edges.iter().copied().collect();
        horizon.sort_unstable();
        for (a, b) in horizon {
            faces.push(face(&p, a, b, k));
        }
    }

    Ok(compact(points, &faces))
}

/// The initial tetrahedron: the extreme points (lowest x, farthest from
/// it, farthest from that line, farthest from that plane), its faces turned
/// outward; `eps` the tolerance below which the points are degenerate.
fn initial_tetrahedron(p: &[Vector3<f64>], eps: f64) -> Result<([usize; 4], Vec<Face>), HullError> {
    let i0 = (0..p.len())
        .min_by(|&a, &b| p[a].x.total_cmp(&p[b].x))
        .unwrap_or(0);
    let i1 = (0..p.len())
        .max_by(|&a, &b| (p[a] - p[i0]).norm().total_cmp(&(p[b] - p[i0]).norm()))
        .unwrap_or(0);
    let dir = (p[i1] - p[i0]).normalize();
    let line_dist = |q: &Vector3<f64>| ((q - p[i0]) - dir * (q - p[i0]).dot(&dir)).norm();
    let i2 = (0..p.len())
        .max_by(|&a, &b| line_dist(&p[a]).total_cmp(&line_dist(&p[b])))
        .unwrap_or(0);
    if line_dist(&p[i2]) <= eps {
        return Err(HullError::Degenerate("all points lie on a line"));
    }
    let n0 = (p[i1] - p[i0]).cross(&(p[i2] - p[i0])).normalize();
    let i3 = (0..p.len())
        .max_by(|&a, &b| {
            (p[a] - p[i0])
                .dot(&n0)
                .abs()
                .total_cmp(&(p[b] - p[i0]).dot(&n0).abs())
        })
        .unwrap_or(0);
    if (p[i3] - p[i0]).dot(&n0).abs() <= eps {
        return Err(HullError::Degenerate("all points lie in a plane"));
    }
    let inside = (p[i0] + p[i1] + p[i2] + p[i3]) / 4.0;
    let mut faces: Vec<Face> = Vec::new();
    for [a, b, c] in [[i0, i1, i2], [i0, i1, i3], [i0, i2, i3], [i1, i2, i3]] {
        let f = face(p, a, b, c);
        faces.push(if f.n.dot(&inside) - f.d > 0.0 {
            face(p, a, c, b)
        } else {
            f
        });
    }
    Ok(([i0, i1, i2, i3], faces))
}

/// The live faces as a mesh of the hull's vertices, kept in input order
/// (as qhull-based tools do).
fn compact(points: &[[f64; 3]], faces: &[Face]) -> TriMesh {
    let mut used = vec![false; points.len()];
    for f in faces.iter().filter(|f| f.alive) {
        for &v in &f.v {
            used[v] = true;
        }
    }
    let mut map = vec![u32::MAX; points.len()];
    let mut mesh = TriMesh::default();
    for (i, _) in used.iter().enumerate().filter(|(_, u)| **u) {
        map[i] = mesh.vertices.len() as u32;
        mesh.vertices.push(points[i]);
    }
    mesh.triangles = faces
        .iter()
        .filter(|f| f.alive)
        .map(|f| f.v.map(|v| map[v]))
        .collect();
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_with_duplicates_and_interior_points() {
        let mut pts = Vec::new();
        for i in 0..8 {
            pts.push([(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64]);
        }
        pts.extend_from_within(0..8);
        pts.push([0.5, 0.5, 0.5]);
        pts.push([0.5, 0.5, 1.0]); // on a face
        pts.push([1.0, 0.5, 1.0]); // on an edge
        pts.push([1.0, 1.0, 1.0 + 1e-13]); // a near-duplicate corner
        let h = convex_hull(&pts).unwrap();
        assert_eq!(h.vertices.len(), 8);
        assert_eq!(h.triangles.len(), 12);
        assert!(h.is_closed());
        assert!((h.signed_volume() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn degenerate_sets_are_errors() {
        let flat: Vec<[f64; 3]> = (0..10).map(|i| [i as f64, (i * i) as f64, 0.0]).collect();
        assert_eq!(
            convex_hull(&flat),
            Err(HullError::Degenerate("all points lie in a plane"))
        );
        assert!(convex_hull(&flat[..3]).is_err());
        assert_eq!(
            convex_hull(&[[0.0, 0.0, f64::NAN]; 4]),
            Err(HullError::NonFinite(0))
        );
    }
}
