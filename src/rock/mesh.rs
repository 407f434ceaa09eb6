//! Triangle meshes.

/// A triangle mesh: vertices in metres and triangles as vertex indices,
/// counter-clockwise seen from outside.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TriMesh {
    /// Vertex positions, m.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles, as indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

/// Edges that keep a mesh from being closed ([`TriMesh::edge_defects`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct EdgeDefects {
    /// Edges of a single triangle.
    pub boundary: usize,
    /// Edges of more than two triangles, or of two running the same way.
    pub non_manifold: usize,
}

impl EdgeDefects {
    /// Both counts together.
    pub fn total(&self) -> usize {
        self.boundary + self.non_manifold
    }
}

impl TriMesh {
    /// A box with half extents `h` (m), centred at the origin: 8 vertices,
    /// 12 outward triangles.
    pub fn cuboid(h: [f64; 3]) -> TriMesh {
        let vertices = (0..8)
            .map(|i| {
                [
                    if i & 1 == 0 { -h[0] } else { h[0] },
                    if i & 2 == 0 { -h[1] } else { h[1] },
                    if i & 4 == 0 { -h[2] } else { h[2] },
                ]
            })
            .collect();
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let triangles = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        TriMesh {
            vertices,
            triangles,
        }
    }

    /// Smallest and largest coordinate along each axis, m.
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        point_bounds(&self.vertices)
    }

    /// The mesh moved by `offset` (m).
    pub fn translated(&self, offset: [f64; 3]) -> TriMesh {
        TriMesh {
            vertices: self
                .vertices
                .iter()
                .map(|v| [v[0] + offset[0], v[1] + offset[1], v[2] + offset[2]])
                .collect(),
            triangles: self.triangles.clone(),
        }
    }
}

impl TriMesh {
    /// True when every edge is shared by exactly two triangles with opposite
    /// directions (a closed, consistently oriented surface).
    pub fn is_closed(&self) -> bool {
        use std::collections::HashMap;
        let mut count: HashMap<(u32, u32), i32> = HashMap::new();
        for t in &self.triangles {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *count.entry((a, b)).or_insert(0) += 1;
            }
        }
        !count.is_empty()
            && count
                .iter()
                .all(|(&(a, b), &n)| n == 1 && count.get(&(b, a)) == Some(&1))
    }

    /// The edges that keep the mesh from being closed: how many bound a
    /// single triangle (holes' rims), and how many are shared by more than
    /// two triangles or run the same way in two (non-manifold, or faces
    /// turned inside out). Both are 0 exactly when [`TriMesh::is_closed`].
    pub fn edge_defects(&self) -> EdgeDefects {
        use std::collections::HashMap;
        let mut count: HashMap<(u32, u32), u32> = HashMap::new();
        for t in &self.triangles {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *count.entry((a, b)).or_insert(0) += 1;
            }
        }
        let mut d = EdgeDefects::default();
        for (&(a, b), &n) in &count {
            let back = count.get(&(b, a)).copied().unwrap_or(0);
            // Each undirected edge once: from its smaller end, or alone.
            if back > 0 && a > b {
                continue;
            }
            if n == 1 && back == 1 {
                continue;
            }
            if n + back == 1 {
                d.boundary += 1;
            } else {
                d.non_manifold += 1;
            }
        }
        d
    }

    /// The mesh simplified by vertex clustering: the vertices in each cube
    /// of side `cell` (m, > 0; cubes aligned on the origin) merged into
    /// their mean, triangles that collapse to an edge or a point dropped,
    /// and repeated ones kept once. Cheap and predictable (every point moves
    /// by less than the cube's diagonal, √3·cell), but a closed mesh may
    /// come back with defects where a thin part collapses: use it on
    /// surfaces (a scanned ground) and on point sets that are hulled
    /// afterwards ([`crate::rock::Rock::simplified`]).
    pub fn clustered(&self, cell: f64) -> TriMesh {
        let (vertices, map) = cluster_points(&self.vertices, cell);
        let mut seen = std::collections::HashSet::new();
        let triangles: Vec<[u32; 3]> = self
            .triangles
            .iter()
            .map(|t| t.map(|i| map[i as usize]))
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .filter(|t| {
                let mut key = *t;
                key.sort_unstable();
                seen.insert(key)
            })
            .collect();
        TriMesh {
            vertices,
            triangles,
        }
        .welded()
    }

    /// The mesh with vertices of identical coordinates joined into one (the
    /// first of them), triangles renumbered, and vertices no triangle uses
    /// left out: scanners and mesh tools often repeat a vertex along a seam.
    pub fn welded(&self) -> TriMesh {
        use std::collections::HashMap;
        let mut first: HashMap<[u64; 3], u32> = HashMap::new();
        let mut vertices = Vec::new();
        let mut map = vec![u32::MAX; self.vertices.len()];
        for t in &self.triangles {
            for &i in t {
                let i = i as usize;
                if map[i] != u32::MAX {
                    continue;
                }
                let v = self.vertices[i];
                // +0.0 and −0.0 are one place.
                let key = v.map(|c| (c + 0.0).to_bits());
                map[i] = *first.entry(key).or_insert_with(|| {
                    vertices.push(v);
                    (vertices.len() - 1) as u32
                });
            }
        }
        TriMesh {
            vertices,
            triangles: self
                .triangles
                .iter()
                .map(|t| t.map(|i| map[i as usize]))
                .collect(),
        }
    }

    /// Signed volume, m³ (positive for outward triangles).
    pub fn signed_volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| nalgebra::Vector3::from(self.vertices[i as usize]));
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    /// Unit outward normal of each triangle (zero for a degenerate one).
    pub fn face_normals(&self) -> Vec<[f64; 3]> {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| nalgebra::Vector3::from(self.vertices[i as usize]));
                let n = (b - a).cross(&(c - a));
                let len = n.norm();
                if len > 0.0 {
                    (n / len).into()
                } else {
                    [0.0; 3]
                }
            })
            .collect()
    }

    /// True when no vertex lies more than `tol` (m) outside any face's plane.
    pub fn is_convex(&self, tol: f64) -> bool {
        let normals = self.face_normals();
        self.triangles.iter().zip(&normals).all(|(t, n)| {
            let n = nalgebra::Vector3::from(*n);
            let d = n.dot(&nalgebra::Vector3::from(self.vertices[t[0] as usize]));
            self.vertices
                .iter()
                .all(|v| n.dot(&nalgebra::Vector3::from(*v)) - d <= tol)
        })
    }

    /// Applies `x ↦ R·x + t` to every vertex (R a rotation, t in m).
    pub fn transformed(&self, r: &nalgebra::Matrix3<f64>, t: [f64; 3]) -> TriMesh {
        let t = nalgebra::Vector3::from(t);
        TriMesh {
            vertices: self
                .vertices
                .iter()
                .map(|v| (r * nalgebra::Vector3::from(*v) + t).into())
                .collect(),
            triangles: self.triangles.clone(),
        }
    }
}

/// Vertex clustering of `points` (m) in cubes of side `cell` (> 0, aligned
/// on the origin): each occupied cube's mean, in order of first
/// occurrence, and for each point the index of its cube's mean.
///
/// # Panics
/// When `cell` is not finite and positive.
pub fn cluster_points(points: &[[f64; 3]], cell: f64) -> (Vec<[f64; 3]>, Vec<u32>) {
    use std::collections::HashMap;
    assert!(cell > 0.0 && cell.is_finite(), "the cell must be > 0 m");
    let mut index: HashMap<[i64; 3], u32> = HashMap::new();
    let mut sums: Vec<([f64; 3], f64)> = Vec::new();
    let map: Vec<u32> = points
        .iter()
        .map(|v| {
            let key = v.map(|c| (c / cell).floor() as i64);
            let k = *index.entry(key).or_insert_with(|| {
                sums.push(([0.0; 3], 0.0));
                (sums.len() - 1) as u32
            });
            let (sum, n) = &mut sums[k as usize];
            for (s, c) in sum.iter_mut().zip(v) {
                *s += c;
            }
            *n += 1.0;
            k
        })
        .collect();
    (sums.iter().map(|(s, n)| s.map(|c| c / n)).collect(), map)
}

/// The axis-aligned bounding box of `points`: (lowest, highest) corner;
/// (+∞, −∞) for no point.
pub fn point_bounds(points: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for v in points {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    (lo, hi)
}
