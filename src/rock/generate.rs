//! The thesis's rock generator (stackrl's `box` method): a box with extents
//! (1, ½, ⅓) inscribed in a sphere of radius r_max, its vertices displaced by
//! truncated normal noise, subdivided n times with only the new vertices
//! displaced (σ halving each time), then the convex hull, centred on its
//! centre of mass, scaled to fit 2·r_max, and aligned with its bounding box
//! (largest extent along x, smallest along z).
//!
//! The scale step, like the reference's, compares 2·r_max with trimesh's
//! `bounding_box_oriented.extents` ([`trimesh_obb`]), the axis-aligned
//! extents of that box's corners, which exceed the box's own extents on an
//! unaligned hull; so most rocks end up smaller than 2·r_max (the original's
//! rocks of group 50: largest minimum-box extent 0.106 m on average, these
//! 0.105 m). The rock is then aligned with its minimum-volume box, as the
//! original's rocks are.

use super::hull::{convex_hull, HullError};
use super::mass::mass_properties;
use super::mesh::TriMesh;
use super::obb::{oriented_bounding_box, trimesh_obb};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::collections::HashMap;

/// Parameters of one generated rock.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RockParams {
    /// Irregularity ς in (0, 1]: the noise σ is ς·r_max.
    pub irregularity: f64,
    /// Subdivisions of the box mesh (the thesis: 3).
    pub subdivisions: u32,
    /// Radius of the bounding sphere of the initial box, m (the thesis: 0.0625).
    pub radius: f64,
    /// Seed of the rock's random stream.
    pub seed: u64,
}

impl RockParams {
    /// The thesis's parameters with irregularity `irregularity` and `seed`.
    pub fn thesis(irregularity: f64, seed: u64) -> Self {
        RockParams {
            irregularity,
            subdivisions: 3,
            radius: 0.0625,
            seed,
        }
    }

    /// Checks the ranges: ς in (0, 1], r_max > 0 and finite, subdivisions ≤ 6.
    pub fn validate(&self) -> Result<(), GenerateError> {
        if !(self.irregularity > 0.0 && self.irregularity <= 1.0) {
            return Err(GenerateError::Irregularity(self.irregularity));
        }
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(GenerateError::Radius(self.radius));
        }
        if self.subdivisions > 6 {
            return Err(GenerateError::Subdivisions(self.subdivisions));
        }
        Ok(())
    }
}

/// Density range of generated rocks, kg/m³ (uniform).
pub const DENSITY_RANGE: (f64, f64) = (2200.0, 2600.0);
/// Lateral friction of generated rocks.
pub const ROCK_FRICTION: f64 = 0.6;

/// Errors of the generator.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GenerateError {
    /// ς must lie in (0, 1].
    #[error("irregularity must be in (0, 1], got {0}")]
    Irregularity(f64),
    /// r_max must be a positive length.
    #[error("radius must be a positive number of metres, got {0}")]
    Radius(f64),
    /// Too many subdivisions (the mesh grows 4× per subdivision).
    #[error("subdivisions must be at most 6, got {0}")]
    Subdivisions(u32),
    /// A rock count of 0.
    #[error("the rock count must be at least 1")]
    Count,
    /// The hull failed (cannot happen for valid parameters).
    #[error("convex hull failed: {0}")]
    Hull(#[from] HullError),
}

/// A generated rock's geometry and density, before naming.
#[derive(Clone, Debug, PartialEq)]
pub struct Generated {
    /// The aligned hull, vertices rounded to single precision (as OBJ readers see them), m.
    pub mesh: TriMesh,
    /// Density, kg/m³.
    pub density: f64,
}

/// A truncated normal sample with standard deviation `sigma`, truncated to
/// ±`bound`, by rejection (exact).
fn truncated_normal(rng: &mut ChaCha8Rng, sigma: f64, bound: f64) -> f64 {
    loop {
        let z: f64 = rng.sample(StandardNormal);
        let x = sigma * z;
        if x.abs() <= bound {
            return x;
        }
    }
}

fn displace(rng: &mut ChaCha8Rng, vertices: &mut [[f64; 3]], sigma: f64, bound: f64) {
    for v in vertices {
        for c in v.iter_mut() {
            *c += truncated_normal(rng, sigma, bound);
        }
    }
}

/// Splits every triangle into four at its edge midpoints (one new vertex per
/// edge, appended after the existing ones).
pub fn subdivide(mesh: &TriMesh) -> TriMesh {
    let mut vertices = mesh.vertices.clone();
    let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
    let mut midpoint = |a: u32, b: u32, vertices: &mut Vec<[f64; 3]>| -> u32 {
        *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
            let (p, q) = (vertices[a as usize], vertices[b as usize]);
            vertices.push([
                (p[0] + q[0]) / 2.0,
                (p[1] + q[1]) / 2.0,
                (p[2] + q[2]) / 2.0,
            ]);
            (vertices.len() - 1) as u32
        })
    };
    let mut triangles = Vec::with_capacity(mesh.triangles.len() * 4);
    for &[a, b, c] in &mesh.triangles {
        let ab = midpoint(a, b, &mut vertices);
        let bc = midpoint(b, c, &mut vertices);
        let ca = midpoint(c, a, &mut vertices);
        triangles.extend_from_slice(&[[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    TriMesh {
        vertices,
        triangles,
    }
}

/// Generates one rock. The same parameters give the same rock, bit for bit.
pub fn generate(params: &RockParams) -> Result<Generated, GenerateError> {
    params.validate()?;
    let r = params.radius;
    let s = params.irregularity;
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);

    // The box (1, 1/2, 1/3) scaled so that its diagonal is 2·r.
    let e: Vector3<f64> = Vector3::new(1.0, 0.5, 1.0 / 3.0);
    let e = e * (2.0 * r / e.norm());
    let mut mesh = TriMesh::cuboid([e.x / 2.0, e.y / 2.0, e.z / 2.0]);
    displace(&mut rng, &mut mesh.vertices, s * r, r);
    for i in 1..=params.subdivisions {
        let old = mesh.vertices.len();
        mesh = subdivide(&mesh);
        let k = 0.5f64.powi(i as i32);
        displace(&mut rng, &mut mesh.vertices[old..], s * r * k, r * k);
    }

    let hull = convex_hull(&mesh.vertices)?;
    let com = mass_properties(&hull, 1.0).com;
    let hull = hull.translated([-com[0], -com[1], -com[2]]);
    // The reference scales by trimesh's `bounding_box_oriented.extents`, the
    // axis-aligned extents of its box's corners in the current frame.
    let big = trimesh_obb(&hull)
        .corner_aabb_extents()
        .into_iter()
        .fold(0.0, f64::max);
    let hull = if big > 2.0 * r {
        let f = 2.0 * r / big;
        TriMesh {
            vertices: hull
                .vertices
                .iter()
                .map(|v| [v[0] * f, v[1] * f, v[2] * f])
                .collect(),
            triangles: hull.triangles,
        }
    } else {
        hull
    };
    // Align the minimum-volume box, largest extent along x, smallest along z:
    // x' = R (x − c). The original's rocks sit so (their axis-aligned boxes
    // are their minimum-volume boxes), whatever trimesh 5 measures on them.
    let obb = oriented_bounding_box(&hull);
    let rot = obb.rotation();
    let c = Vector3::from(obb.centre);
    // The minimum-volume box can be longer than trimesh's; keep it within 2·r_max too.
    let fit = if obb.extents[0] > 2.0 * r {
        2.0 * r / obb.extents[0]
    } else {
        1.0
    };
    let mut aligned = TriMesh {
        vertices: hull
            .vertices
            .iter()
            .map(|v| {
                let p = rot * (Vector3::from(*v) - c) * fit;
                // Single precision, as the OBJ file and Bullet will hold it.
                [p.x as f32 as f64, p.y as f32 as f64, p.z as f32 as f64]
            })
            .collect(),
        triangles: hull.triangles,
    };
    // A proper rotation keeps the triangles outward; make sure rounding did not flip any volume sign.
    if aligned.signed_volume() < 0.0 {
        for t in &mut aligned.triangles {
            t.swap(1, 2);
        }
    }
    let aligned = in_reference_vertex_order(aligned);
    let density = rng.random_range(DENSITY_RANGE.0..DENSITY_RANGE.1);
    Ok(Generated {
        mesh: aligned,
        density,
    })
}

/// The vertex order of the original's files: trimesh's `merge_vertices`
/// (run by `process()` before export) keeps the rows that `np.unique` returns,
/// sorted by the raw bytes of `round(v·10⁸)` as little-endian int64 (x, y, z).
///
/// The order is not cosmetic. trimesh's `bounding_box_oriented`, which the
/// SPEC's shape table is measured with, picks one hull face normal per
/// 0.1 rad bin by first occurrence, so its box (and the table's aspect and
/// largest extent) depends on the vertex order: on the original's group-50
/// rocks, sorting the vertices by x instead moves the mean aspect from 1.84
/// to 2.01. Writing rocks in the original's order makes them measure like
/// the original's.
fn in_reference_vertex_order(mesh: TriMesh) -> TriMesh {
    let key = |v: &[f64; 3]| {
        let mut k = [0u8; 24];
        for (c, x) in v.iter().enumerate() {
            k[8 * c..8 * c + 8].copy_from_slice(&((x * 1e8).round() as i64).to_le_bytes());
        }
        k
    };
    let mut order: Vec<usize> = (0..mesh.vertices.len()).collect();
    order.sort_by_key(|&i| key(&mesh.vertices[i]));
    let mut new_index = vec![0; order.len()];
    for (new, &old) in order.iter().enumerate() {
        new_index[old] = new;
    }
    TriMesh {
        vertices: order.iter().map(|&i| mesh.vertices[i]).collect(),
        triangles: mesh
            .triangles
            .iter()
            .map(|t| t.map(|i| new_index[i as usize] as u32))
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subdivision_counts() {
        let b = TriMesh::cuboid([1.0, 1.0, 1.0]);
        let s1 = subdivide(&b);
        assert_eq!((s1.vertices.len(), s1.triangles.len()), (26, 48));
        let s3 = subdivide(&subdivide(&s1));
        assert_eq!((s3.vertices.len(), s3.triangles.len()), (386, 768));
        assert!(s3.is_closed());
    }

    #[test]
    fn generation_is_deterministic_and_valid() {
        let p = RockParams::thesis(0.75, 42);
        let a = generate(&p).unwrap();
        let b = generate(&p).unwrap();
        assert_eq!(a, b);
        assert!(a.mesh.is_closed());
        assert!(a.mesh.is_convex(1e-9));
        assert!(a.mesh.signed_volume() > 0.0);
        assert_ne!(a, generate(&RockParams::thesis(0.75, 43)).unwrap());
    }

    #[test]
    fn vertices_come_in_the_reference_order_and_triangles_follow_them() {
        let g = generate(&RockParams::thesis(0.6, 5)).unwrap();
        let again = in_reference_vertex_order(g.mesh.clone());
        assert_eq!(again, g.mesh, "the order is a fixed point");
        // Reversed input: same geometry, same order out.
        let mut reversed = g.mesh.clone();
        let n = reversed.vertices.len() as u32;
        reversed.vertices.reverse();
        for t in &mut reversed.triangles {
            *t = t.map(|i| n - 1 - i);
        }
        assert_eq!(in_reference_vertex_order(reversed), g.mesh);
        // 0.01 m and 0.02 m differ first in their low byte (0x40 < 0x80 in
        // 1e6 = 0x0f4240 vs 2e6 = 0x1e8480), so x = 0.01 comes first.
        let m = in_reference_vertex_order(TriMesh {
            vertices: vec![[0.02, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.0, 0.0]],
            triangles: vec![[0, 1, 2]],
        });
        assert_eq!(m.vertices[0], [0.0, 0.0, 0.0]);
        assert_eq!(m.vertices[1], [0.01, 0.0, 0.0]);
        assert_eq!(m.triangles, vec![[2, 1, 0]]);
    }

    #[test]
    fn bad_parameters_are_errors() {
        for s in [0.0, -0.1, 1.01, f64::NAN] {
            assert!(matches!(
                generate(&RockParams::thesis(s, 1)),
                Err(GenerateError::Irregularity(_))
            ));
        }
        let mut p = RockParams::thesis(0.5, 1);
        p.radius = 0.0;
        assert!(matches!(generate(&p), Err(GenerateError::Radius(_))));
    }
}
