//! Concave stones as compounds of convex pieces.
//!
//! Bullet collides convex shapes; a concave stone simulated as its convex
//! hull lies on its hull's lid, while the maps see its hollows. A stone whose
//! volume is clearly below its hull's is split with parry3d's V-HACD
//! (voxelise, cut along planes until every part is nearly convex), and each
//! part becomes the convex hull of the mesh points inside it. The physics
//! and the maps then use the same pieces; the mass properties stay the true
//! mesh's. docs/scans.md has the measured piece counts and costs.

use super::hull::convex_hull;
use super::mesh::TriMesh;
use parry3d_f64::math::Vector;
use parry3d_f64::transformation::vhacd::{VHACDParameters, VHACD};

/// When a rock is split into convex pieces, and how finely.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Decomposition {
    /// A rock whose volume over its convex hull's volume is below this is
    /// decomposed; at or above it, the rock is its convex hull (0: never
    /// decompose). Generated rocks are convex (ratio 1) and never are.
    pub below_hull_ratio: f64,
    /// Voxels along the mesh's longest side (V-HACD's resolution), 8 to 256.
    pub resolution: u32,
    /// A part counts as convex when its concavity (V-HACD's measure: the
    /// volume its hull adds, over the mesh's hull volume) is below this.
    pub concavity: f64,
    /// The most pieces, 1 to 64.
    pub max_pieces: u32,
}

impl Default for Decomposition {
    /// Decompose below 0.95 of the hull's volume (the data's scans are
    /// 0.80–0.93), 64 voxels across, concavity 0.01, at most 16 pieces.
    fn default() -> Self {
        Decomposition {
            below_hull_ratio: 0.95,
            resolution: 64,
            concavity: 0.01,
            max_pieces: 16,
        }
    }
}

impl Decomposition {
    /// Never decompose: every rock is its convex hull.
    pub const NEVER: Decomposition = Decomposition {
        below_hull_ratio: 0.0,
        resolution: 64,
        concavity: 0.01,
        max_pieces: 16,
    };

    /// Checks the settings' ranges.
    pub fn validate(&self) -> Result<(), DecompositionError> {
        if !(0.0..=1.0).contains(&self.below_hull_ratio) {
            return Err(DecompositionError::HullRatio(self.below_hull_ratio));
        }
        if !(8..=256).contains(&self.resolution) {
            return Err(DecompositionError::Resolution(self.resolution));
        }
        if !(self.concavity.is_finite() && self.concavity > 0.0 && self.concavity < 1.0) {
            return Err(DecompositionError::Concavity(self.concavity));
        }
        if !(1..=64).contains(&self.max_pieces) {
            return Err(DecompositionError::MaxPieces(self.max_pieces));
        }
        Ok(())
    }
}

/// A [`Decomposition`] setting out of its range.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DecompositionError {
    /// `below_hull_ratio` outside [0, 1].
    #[error("the hull-volume ratio to decompose below must be in [0, 1], got {0}")]
    HullRatio(f64),
    /// `resolution` outside 8 to 256.
    #[error("the decomposition's resolution must be 8 to 256 voxels, got {0}")]
    Resolution(u32),
    /// `concavity` outside (0, 1).
    #[error("the decomposition's concavity must be in (0, 1), got {0}")]
    Concavity(f64),
    /// `max_pieces` outside 1 to 64.
    #[error("the decomposition's piece count must be 1 to 64, got {0}")]
    MaxPieces(u32),
}

/// The convex pieces of a concave rock, in the rock's mesh frame (m): each
/// piece is a closed convex mesh, counter-clockwise from outside. All pieces
/// share one vertex and one triangle list; piece k owns the vertices
/// `ends[k - 1]..ends[k]` (from 0 for k = 0) and the triangles that name
/// them. Pieces may overlap; together they cover the mesh, up to the
/// voxel size.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvexPieces {
    /// Every piece's hull, as one triangle list.
    pub mesh: TriMesh,
    /// The end of each piece's vertex range; strictly rising, the last is
    /// `mesh.vertices.len()`.
    pub ends: Vec<usize>,
}

impl ConvexPieces {
    /// The pieces of these hulls, in order (each a closed convex mesh, m).
    pub fn from_hulls(hulls: impl IntoIterator<Item = TriMesh>) -> ConvexPieces {
        let mut out = ConvexPieces {
            mesh: TriMesh {
                vertices: Vec::new(),
                triangles: Vec::new(),
            },
            ends: Vec::new(),
        };
        for hull in hulls {
            let base = out.mesh.vertices.len() as u32;
            out.mesh.vertices.extend_from_slice(&hull.vertices);
            out.mesh
                .triangles
                .extend(hull.triangles.iter().map(|t| t.map(|i| i + base)));
            out.ends.push(out.mesh.vertices.len());
        }
        out
    }

    /// Number of pieces.
    pub fn len(&self) -> usize {
        self.ends.len()
    }

    /// Whether there are no pieces (never, for a decomposed rock).
    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }

    /// The vertices of piece `k`, m.
    pub fn piece(&self, k: usize) -> &[[f64; 3]] {
        let start = if k == 0 { 0 } else { self.ends[k - 1] };
        &self.mesh.vertices[start..self.ends[k]]
    }

    /// The pieces' volumes summed, m³ (overlaps counted twice).
    pub fn volume(&self) -> f64 {
        self.mesh.signed_volume()
    }
}

/// Splits a closed mesh (m) into convex pieces with V-HACD. One piece comes
/// back when the mesh is nearly convex at this resolution. `None` when no
/// piece spans three dimensions (a mesh thinner than a voxel).
pub fn decompose(mesh: &TriMesh, d: &Decomposition) -> Option<ConvexPieces> {
    let points: Vec<Vector> = mesh
        .vertices
        .iter()
        .map(|v| Vector::new(v[0], v[1], v[2]))
        .collect();
    let params = VHACDParameters {
        resolution: d.resolution,
        concavity: d.concavity,
        max_convex_hulls: d.max_pieces,
        ..VHACDParameters::default()
    };
    let parts = VHACD::decompose(&params, &points, &mesh.triangles, true)
        .compute_exact_convex_hulls(&points, &mesh.triangles);
    // Our own hulls, for outward triangles and no unused points.
    let out = ConvexPieces::from_hulls(parts.into_iter().filter_map(|(vertices, _)| {
        let pts: Vec<[f64; 3]> = vertices.iter().map(|p| [p.x, p.y, p.z]).collect();
        convex_hull(&pts).ok()
    }));
    (!out.is_empty()).then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_is_one_piece_and_an_l_is_two_or_more() {
        let cube = TriMesh::cuboid([0.05, 0.04, 0.03]);
        let p = decompose(&cube, &Decomposition::default()).unwrap();
        assert_eq!(p.len(), 1);
        assert!((p.volume() - cube.signed_volume()).abs() < 1e-9);

        // Two boxes side by side at different heights, welded into one L.
        let l = l_shape();
        assert!(l.is_closed());
        assert!((l.signed_volume() - 4.0 * 0.04f64.powi(3)).abs() < 1e-12);
        let p = decompose(&l, &Decomposition::default()).unwrap();
        assert!(p.len() >= 2, "{} pieces", p.len());
        let (v, hull) = (
            l.signed_volume(),
            convex_hull(&l.vertices).unwrap().signed_volume(),
        );
        // The pieces hug the L far closer than its hull does.
        assert!((p.volume() - v).abs() < 0.25 * (hull - v), "{}", p.volume());
        assert_eq!(*p.ends.last().unwrap(), p.mesh.vertices.len());
        for k in 0..p.len() {
            assert!(p.piece(k).len() >= 4);
        }
    }

    #[test]
    fn settings_out_of_range_are_refused() {
        assert!(Decomposition::default().validate().is_ok());
        for bad in [
            Decomposition {
                below_hull_ratio: 1.5,
                ..Default::default()
            },
            Decomposition {
                resolution: 2,
                ..Default::default()
            },
            Decomposition {
                concavity: f64::NAN,
                ..Default::default()
            },
            Decomposition {
                max_pieces: 0,
                ..Default::default()
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }

    /// The closed surface of the filled cells of an `n[0] × n[1] × n[2]`
    /// grid of `cell`-metre cubes, faces outward, vertices welded.
    pub(crate) fn voxels(n: [usize; 3], cell: f64, filled: impl Fn([usize; 3]) -> bool) -> TriMesh {
        let full = |c: [i64; 3]| {
            (0..3).all(|k| c[k] >= 0 && (c[k] as usize) < n[k]) && filled(c.map(|x| x as usize))
        };
        let mut m = TriMesh {
            vertices: Vec::new(),
            triangles: Vec::new(),
        };
        for i in 0..n[0] as i64 {
            for j in 0..n[1] as i64 {
                for k in 0..n[2] as i64 {
                    if !full([i, j, k]) {
                        continue;
                    }
                    for axis in 0..3 {
                        for side in [0i64, 1] {
                            let mut nb = [i, j, k];
                            nb[axis] += 2 * side - 1;
                            if full(nb) {
                                continue;
                            }
                            // The face's corners, counter-clockwise from outside.
                            let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
                            let mut corner = |du: i64, dw: i64| {
                                let mut c = [i, j, k];
                                c[axis] += side;
                                c[u] += du;
                                c[w] += dw;
                                m.vertices.push(c.map(|x| x as f64 * cell));
                                m.vertices.len() as u32 - 1
                            };
                            let q = if side == 1 {
                                [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)]
                            } else {
                                [corner(0, 0), corner(0, 1), corner(1, 1), corner(1, 0)]
                            };
                            m.triangles.push([q[0], q[1], q[2]]);
                            m.triangles.push([q[0], q[2], q[3]]);
                        }
                    }
                }
            }
        }
        m.welded()
    }

    /// An L: three cubes in a row, a fourth on one end.
    fn l_shape() -> TriMesh {
        voxels([3, 1, 2], 0.04, |[i, _, k]| k == 0 || i == 0)
    }
}
