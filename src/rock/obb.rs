//! Minimum-volume oriented bounding box of a convex mesh.
//!
//! One box axis is taken along a hull face normal and the other two from the
//! minimum-area rectangle of the hull's projection onto that face's plane
//! (one side along a projected hull edge); the smallest box over every face
//! normal wins.
//!
//! This is tighter than trimesh's `bounding_box_oriented`, which the
//! reference used for its published shape statistics: on the original's
//! rocks of group 50, trimesh 5.2.5 gives a mean rectangularity of 0.446 and a
//! mean largest extent of 0.118 m, this box 0.472 and 0.106 m.

use super::mesh::TriMesh;
use nalgebra::{Matrix3, Vector2, Vector3};

/// An oriented box: `centre + Σ axes[k]·s_k` for `|s_k| ≤ extents[k] / 2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obb {
    /// Centre, m.
    pub centre: [f64; 3],
    /// Unit axes, sorted by extent: largest first. They form a right-handed frame.
    pub axes: [[f64; 3]; 3],
    /// Full side lengths along `axes`, m, largest first.
    pub extents: [f64; 3],
}

impl Obb {
    /// Volume, m³.
    pub fn volume(&self) -> f64 {
        self.extents.iter().product()
    }

    /// The rotation whose rows are the axes: it maps the box frame onto x (largest), y, z (smallest).
    pub fn rotation(&self) -> Matrix3<f64> {
        Matrix3::from_rows(&[
            Vector3::from(self.axes[0]).transpose(),
            Vector3::from(self.axes[1]).transpose(),
            Vector3::from(self.axes[2]).transpose(),
        ])
    }
}

/// The smallest and largest projections of `points` on `d` and on `q`.
fn span(points: &[Vector2<f64>], d: Vector2<f64>, q: Vector2<f64>) -> [f64; 4] {
    points.iter().fold(
        [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ],
        |[a0, a1, b0, b1], p| {
            let (s, t) = (p.dot(&d), p.dot(&q));
            [a0.min(s), a1.max(s), b0.min(t), b1.max(t)]
        },
    )
}

/// 2-D convex hull (Andrew's monotone chain), counter-clockwise.
fn hull_2d(mut pts: Vec<Vector2<f64>>) -> Vec<Vector2<f64>> {
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>| (a - o).perp(&(b - o));
    let mut h: Vec<Vector2<f64>> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &Vector2<f64>>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for p in iter {
            while h.len() >= start + 2 && cross(&h[h.len() - 2], &h[h.len() - 1], p) <= 0.0 {
                h.pop();
            }
            h.push(*p);
        }
        h.pop();
    }
    h
}

/// The minimum-volume oriented bounding box of a convex mesh's vertices,
/// over every face normal.
pub fn oriented_bounding_box(hull: &TriMesh) -> Obb {
    let normals: Vec<Vector3<f64>> = hull.face_normals().into_iter().map(Vector3::from).collect();
    box_over_normals(hull, &normals)
}

/// A candidate box: volume, axes, extents along them, centre.
struct Candidate {
    volume: f64,
    axes: [Vector3<f64>; 3],
    extents: [f64; 3],
    centre: Vector3<f64>,
}

fn box_over_normals(hull: &TriMesh, normals: &[Vector3<f64>]) -> Obb {
    let pts: Vec<Vector3<f64>> = hull.vertices.iter().map(|v| Vector3::from(*v)).collect();
    let mut best: Option<Candidate> = None;
    for &n in normals {
        if n.norm() == 0.0 {
            continue;
        }
        // A basis (u, v, n) of the face's frame.
        let helper = if n.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let u = n.cross(&helper).normalize();
        let v = n.cross(&u);
        let (hmin, hmax) = pts
            .iter()
            .map(|p| p.dot(&n))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), h| {
                (a.min(h), b.max(h))
            });
        let flat = hull_2d(
            pts.iter()
                .map(|p| Vector2::new(p.dot(&u), p.dot(&v)))
                .collect(),
        );
        for i in 0..flat.len() {
            let e = flat[(i + 1) % flat.len()] - flat[i];
            let len = e.norm();
            if len == 0.0 {
                continue;
            }
            let d = e / len;
            let q = Vector2::new(-d.y, d.x);
            let [a0, a1, b0, b1] = span(&flat, d, q);
            let vol = (a1 - a0) * (b1 - b0) * (hmax - hmin);
            if best.as_ref().is_none_or(|b| vol < b.volume) {
                let ax = u * d.x + v * d.y;
                let ay = u * q.x + v * q.y;
                let centre = ax * (a0 + a1) / 2.0 + ay * (b0 + b1) / 2.0 + n * (hmin + hmax) / 2.0;
                best = Some(Candidate {
                    volume: vol,
                    axes: [ax, ay, n],
                    extents: [a1 - a0, b1 - b0, hmax - hmin],
                    centre,
                });
            }
        }
    }
    let Candidate {
        axes,
        extents: ext,
        centre,
        ..
    } = best.unwrap_or(Candidate {
        volume: 0.0,
        axes: [Vector3::x(), Vector3::y(), Vector3::z()],
        extents: [0.0; 3],
        centre: Vector3::zeros(),
    });
    // Sort by extent, largest first, and make the frame right-handed.
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| ext[b].total_cmp(&ext[a]));
    let a0 = axes[order[0]];
    let a1 = axes[order[1]];
    let a2 = a0.cross(&a1);
    Obb {
        centre: centre.into(),
        axes: [a0.into(), a1.into(), a2.into()],
        extents: [ext[order[0]], ext[order[1]], ext[order[2]]],
    }
}

/// The box trimesh 5's `bounding_box_oriented` returns for a convex mesh,
/// which the reference used to scale, align and describe its rocks.
///
/// Its search differs from [`oriented_bounding_box`] in two ways: it tries
/// one face normal per 0.1 rad bin of spherical coordinates (the first face
/// of each bin), and it rates each normal by the rectangle spanned by the
/// first (lower-index) vertex of each silhouette edge only, which can pick a
/// box a little larger than the best for the tried normals. The chosen box
/// itself is exact for its normal. Face order decides the bin representatives
/// and differs from qhull's, so single rocks can differ from trimesh; the
/// statistics over many rocks agree.
pub fn trimesh_obb(hull: &TriMesh) -> Obb {
    let pts: Vec<Vector3<f64>> = hull.vertices.iter().map(|v| Vector3::from(*v)).collect();
    let normals: Vec<Vector3<f64>> = hull.face_normals().into_iter().map(Vector3::from).collect();
    // Face adjacency over undirected edges (lower index first).
    let mut edge_faces: std::collections::BTreeMap<(u32, u32), Vec<usize>> =
        std::collections::BTreeMap::new();
    for (f, t) in hull.triangles.iter().enumerate() {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            edge_faces.entry((a.min(b), a.max(b))).or_default().push(f);
        }
    }
    let adjacency: Vec<((u32, u32), usize, usize)> = edge_faces
        .into_iter()
        .filter(|(_, fs)| fs.len() == 2)
        .map(|(e, fs)| (e, fs[0], fs[1]))
        .collect();

    let bins = binned_normals(&normals);

    let basis = |n: Vector3<f64>| {
        let helper = if n.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let u = n.cross(&helper).normalize();
        (u, n.cross(&u))
    };
    let mut best: Option<(f64, Vector3<f64>)> = None;
    for n in bins {
        let side: Vec<bool> = normals.iter().map(|f| f.dot(&n) > -1e-10).collect();
        let (u, v) = basis(n);
        let silhouette: Vec<(u32, u32)> = adjacency
            .iter()
            .filter(|(_, f1, f2)| side[*f1] != side[*f2])
            .map(|(e, _, _)| *e)
            .collect();
        if silhouette.is_empty() {
            continue;
        }
        let flat = |i: u32| Vector2::new(pts[i as usize].dot(&u), pts[i as usize].dot(&v));
        let starts: Vec<Vector2<f64>> = silhouette.iter().map(|e| flat(e.0)).collect();
        let mut area = f64::INFINITY;
        for e in &silhouette {
            let d = flat(e.1) - flat(e.0);
            let len = d.norm();
            if len <= 1e-10 {
                continue;
            }
            let d = d / len;
            let q = Vector2::new(-d.y, d.x);
            let [a0, a1, b0, b1] = span(&starts, d, q);
            area = area.min((a1 - a0) * (b1 - b0));
        }
        let (h0, h1) = pts
            .iter()
            .map(|p| p.dot(&n))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), h| {
                (a.min(h), b.max(h))
            });
        let volume = area * (h1 - h0);
        if best.as_ref().is_none_or(|b| volume < b.0) {
            best = Some((volume, n));
        }
    }
    match best {
        // The final box for the chosen normal is the exact minimum-area rectangle.
        Some((_, n)) => box_over_normals(hull, &[n]),
        None => oriented_bounding_box(hull),
    }
}

/// trimesh's candidate directions: face normals moved to the upper
/// hemisphere, binned by spherical coordinates at 0.1 rad, the first face of
/// each bin, in bin order.
fn binned_normals(normals: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    const TOL_ZERO: f64 = 1e-12;
    const TOL_MERGE: f64 = 1e-8;
    let mut bins: std::collections::BTreeMap<(i64, i64), Vector3<f64>> =
        std::collections::BTreeMap::new();
    for n in normals {
        if n.norm() == 0.0 {
            continue;
        }
        let neg = |c: f64| c < -TOL_ZERO;
        let zero = |c: f64| (-TOL_ZERO..=TOL_ZERO).contains(&c);
        let mut h = *n;
        if neg(h.z) || (zero(h.z) && neg(h.y)) || (zero(h.z) && zero(h.y) && neg(h.x)) {
            h = -h;
        }
        let mut u = h.normalize();
        for c in u.iter_mut() {
            if c.abs() < TOL_MERGE {
                *c = 0.0;
            }
        }
        let theta = u.y.atan2(u.x);
        let phi = u.z.clamp(-1.0, 1.0).acos();
        let key = (
            (theta * 10.0 - 1e-6).round() as i64,
            (phi * 10.0 - 1e-6).round() as i64,
        );
        bins.entry(key).or_insert(Vector3::new(
            phi.sin() * theta.cos(),
            phi.sin() * theta.sin(),
            phi.cos(),
        ));
    }

    bins.into_values().collect()
}

impl Obb {
    /// Extents of the axis-aligned box around this box's 8 corners, m: what
    /// trimesh's `Box.extents` reports for an oriented box.
    pub fn corner_aabb_extents(&self) -> [f64; 3] {
        let mut out = [0.0; 3];
        for (k, o) in out.iter_mut().enumerate() {
            *o = (0..3)
                .map(|a| self.axes[a][k].abs() * self.extents[a])
                .sum();
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rotated_box_is_its_own_bounding_box() {
        let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1).into_inner();
        let m = TriMesh::cuboid([0.04, 0.015, 0.025]).transformed(&r, [0.1, 0.2, 0.3]);
        let obb = oriented_bounding_box(&m);
        assert!((obb.extents[0] - 0.08).abs() < 1e-12);
        assert!((obb.extents[1] - 0.05).abs() < 1e-12);
        assert!((obb.extents[2] - 0.03).abs() < 1e-12);
        for k in 0..3 {
            assert!((obb.centre[k] - [0.1, 0.2, 0.3][k]).abs() < 1e-12);
        }
        assert!((obb.rotation().determinant() - 1.0).abs() < 1e-12);
        // The largest axis is the box's original x axis, rotated.
        let x = r * Vector3::x();
        assert!((Vector3::from(obb.axes[0]).dot(&x).abs() - 1.0).abs() < 1e-12);
    }
}
