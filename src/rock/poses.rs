//! The stable resting orientations of a rock on a plane, and how likely a
//! random drop ends in each.
//!
//! A generated rock's identity orientation means something (the thesis
//! places it unrotated), but a scan's frame is the scanner's: placing it
//! "unrotated" puts an arbitrary face down. The quasi-static model of
//! Goldberg et al. ("Part pose statistics", 1999), as trimesh's
//! `compute_stable_poses` implements it: the rock lands on the hull
//! triangle that a ray from its centre of mass in a uniformly random
//! direction meets (probability: the triangle's solid angle seen from the
//! centre of mass over 4π); a triangle whose plane does not hold the centre
//! of mass's projection inside it topples over the edge that the projection
//! lies beyond, onto the neighbouring triangle, until it reaches one that
//! does. The triangles it settles on, grouped by plane, are the stable
//! poses.

use super::hull::convex_hull;
use super::mesh::TriMesh;
use nalgebra::{Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;

/// One resting orientation.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct StablePose {
    /// The outward normal of the hull face it rests on, in the mesh frame
    /// (unit).
    pub normal: [f64; 3],
    /// The rotation (x, y, z, w) that turns the mesh frame so that this
    /// face looks straight down (`normal` to −z): the shortest such turn.
    /// Any yaw about the vertical after it rests on the same face.
    pub rotation_xyzw: [f64; 4],
    /// The quasi-static probability of coming to rest on this face when
    /// dropped in a uniformly random orientation; all poses sum to 1.
    pub probability: f64,
    /// Height of the centre of mass above the plane when resting, m.
    pub com_height: f64,
}

/// Normals closer than this (rad) are one face of the hull.
const SAME_FACE: f64 = 1e-6;

/// The stable resting poses of a closed mesh with centre of mass `com`
/// (m, mesh frame), most probable first, from its convex hull. Empty when
/// the hull cannot be built or `com` is not inside it.
pub fn stable_poses(mesh: &TriMesh, com: [f64; 3]) -> Vec<StablePose> {
    let Ok(hull) = convex_hull(&mesh.vertices) else {
        return Vec::new();
    };
    let c = Vector3::from(com);
    let v: Vec<Vector3<f64>> = hull.vertices.iter().map(|p| Vector3::from(*p)).collect();
    let tri: Vec<[Vector3<f64>; 3]> = hull
        .triangles
        .iter()
        .map(|t| t.map(|i| v[i as usize]))
        .collect();
    let normals: Vec<Vector3<f64>> = hull.face_normals().into_iter().map(Vector3::from).collect();
    // The centre of mass must lie inside, below every face.
    if tri
        .iter()
        .zip(&normals)
        .any(|(t, n)| n.dot(&(c - t[0])) >= 0.0)
    {
        return Vec::new();
    }
    // Each directed edge's triangle, to find a triangle's neighbours.
    let mut by_edge: HashMap<(u32, u32), usize> = HashMap::new();
    for (k, t) in hull.triangles.iter().enumerate() {
        for e in 0..3 {
            by_edge.insert((t[e], t[(e + 1) % 3]), k);
        }
    }
    // Where each triangle sends the rock: itself when stable, else the
    // neighbour across the edge its centre-of-mass projection lies beyond.
    let next: Vec<usize> = (0..tri.len())
        .map(|k| topples_to(k, &tri, &normals, &hull.triangles, &by_edge, c))
        .collect();
    // Follow each triangle's chain to where it settles (a chain cannot loop
    // on a convex hull: every topple lowers the centre of mass; the cap
    // guards against rounding).
    let settle = |mut k: usize| {
        for _ in 0..tri.len() {
            if next[k] == k {
                break;
            }
            k = next[k];
        }
        k
    };
    let mut poses: Vec<(Vector3<f64>, f64, f64)> = Vec::new();
    for (k, t) in tri.iter().enumerate() {
        let p = solid_angle(t, c) / (4.0 * std::f64::consts::PI);
        let s = settle(k);
        let n = normals[s];
        let h = -n.dot(&(c - tri[s][0]));
        match poses.iter_mut().find(|(m, _, _)| m.angle(&n) < SAME_FACE) {
            Some(entry) => entry.1 += p,
            None => poses.push((n, p, h)),
        }
    }
    poses.retain(|(_, p, _)| *p > 0.0);
    poses.sort_by(|a, b| b.1.total_cmp(&a.1));
    let total: f64 = poses.iter().map(|p| p.1).sum();
    poses
        .into_iter()
        .map(|(n, p, h)| {
            let down = -Vector3::z();
            let q = UnitQuaternion::rotation_between(&n, &down).unwrap_or_else(|| {
                // n is straight up: half a turn about x.
                UnitQuaternion::from_axis_angle(
                    &Unit::new_normalize(Vector3::x()),
                    std::f64::consts::PI,
                )
            });
            let q = q.into_inner();
            StablePose {
                normal: n.into(),
                rotation_xyzw: [q.i, q.j, q.k, q.w],
                probability: p / total,
                com_height: h,
            }
        })
        .collect()
}

/// Where triangle `k` of the hull sends the rock resting on it: itself
/// when the centre of mass `c` projects inside it, else its neighbour across
/// the edge that projection lies beyond.
fn topples_to(
    k: usize,
    tri: &[[Vector3<f64>; 3]],
    normals: &[Vector3<f64>],
    triangles: &[[u32; 3]],
    by_edge: &HashMap<(u32, u32), usize>,
    c: Vector3<f64>,
) -> usize {
    let [a, b, cc] = tri[k];
    let n = normals[k];
    let p = c - n * n.dot(&(c - a));
    let inside = |x: Vector3<f64>, y: Vector3<f64>| n.dot(&(y - x).cross(&(p - x))) >= 0.0;
    if inside(a, b) && inside(b, cc) && inside(cc, a) {
        return k;
    }
    // The edge that the ray from the centroid through p leaves by:
    // p lies between the rays g→x and g→y (counter-clockwise) and
    // beyond x→y. Rounding on a wedge's boundary falls back to the
    // edge p lies farthest beyond.
    let g = (a + b + cc) / 3.0;
    let t = triangles[k];
    let corners = [a, b, cc];
    let left_of = |from: Vector3<f64>, to: Vector3<f64>| n.dot(&(to - from).cross(&(p - from)));
    let edge = (0..3)
        .find(|&e| {
            let (x, y) = (corners[e], corners[(e + 1) % 3]);
            left_of(g, x) >= 0.0 && left_of(g, y) <= 0.0 && left_of(x, y) < 0.0
        })
        .unwrap_or_else(|| {
            (0..3)
                .min_by(|&e, &f| {
                    let beyond = |e: usize| left_of(corners[e], corners[(e + 1) % 3]);
                    beyond(e).total_cmp(&beyond(f))
                })
                .unwrap_or(0)
        });
    let twin = (t[(edge + 1) % 3], t[edge]);
    by_edge.get(&twin).copied().unwrap_or(k)
}

/// The solid angle of triangle `t` seen from `c`, sr (Van Oosterom and
/// Strackee's formula).
fn solid_angle(t: &[Vector3<f64>; 3], c: Vector3<f64>) -> f64 {
    let [a, b, d] = t.map(|p| p - c);
    let (la, lb, ld) = (a.norm(), b.norm(), d.norm());
    let num = a.dot(&b.cross(&d));
    let den = la * lb * ld + a.dot(&b) * ld + a.dot(&d) * lb + b.dot(&d) * la;
    2.0 * num.atan2(den).abs()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_rests_on_its_six_faces_the_large_ones_most_often() {
        let m = TriMesh::cuboid([0.05, 0.03, 0.01]);
        let poses = stable_poses(&m, [0.0; 3]);
        assert_eq!(poses.len(), 6);
        let sum: f64 = poses.iter().map(|p| p.probability).sum();
        assert!((sum - 1.0).abs() < 1e-12);
        // The two largest faces (normal ±z) first, equally likely.
        for p in &poses[..2] {
            assert!(p.normal[2].abs() > 1.0 - 1e-12, "{p:?}");
            assert!((p.probability - poses[0].probability).abs() < 1e-12);
            assert!((p.com_height - 0.01).abs() < 1e-12);
        }
        // The ±z pair's share is the solid angle of a 0.1 × 0.06 face seen
        // from 0.01 m: 4·atan(ab / (h·√(a² + b² + h²))) with a, b half-sides.
        let (a, b, h) = (0.05f64, 0.03f64, 0.01f64);
        let omega = 4.0 * (a * b / (h * (a * a + b * b + h * h).sqrt())).atan();
        let want = omega / (4.0 * std::f64::consts::PI);
        assert!((poses[0].probability - want).abs() < 1e-9, "{poses:?}");
        // Each rotation turns its face straight down.
        for p in &poses {
            let [x, y, z, w] = p.rotation_xyzw;
            let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
            let down = q * Vector3::from(p.normal);
            assert!((down - (-Vector3::z())).norm() < 1e-12, "{p:?}");
        }
    }

    #[test]
    fn a_face_the_centre_of_mass_overhangs_topples_onto_its_neighbour() {
        // A prism over an obtuse triangle (x, z): (0, 0), (0.1, 0), (0.15,
        // 0.02), 0.1 m long in y. Seen from its centroid, the short side
        // from (0.1, 0) to (0.15, 0.02) overhangs: resting on it the rock
        // tips over onto the base.
        let mut pts = Vec::new();
        for y in [-0.05, 0.05] {
            for (x, z) in [(0.0, 0.0), (0.1, 0.0), (0.15, 0.02)] {
                pts.push([x, y, z]);
            }
        }
        let m = convex_hull(&pts).unwrap();
        let com = [0.25 / 3.0, 0.0, 0.02 / 3.0];
        let poses = stable_poses(&m, com);
        // The base, the long top side and the two ends; not the short side.
        assert_eq!(poses.len(), 4, "{poses:?}");
        let short = Vector3::new(0.02, 0.0, -0.05).normalize();
        assert!(poses
            .iter()
            .all(|p| Vector3::from(p.normal).angle(&short) > 0.1));
        // The base (normal −z) gathers the short side's share too.
        let base = poses.iter().find(|p| p.normal[2] < -1.0 + 1e-12).unwrap();
        assert!((base.com_height - 0.02 / 3.0).abs() < 1e-12);
        let sum: f64 = poses.iter().map(|p| p.probability).sum();
        assert!((sum - 1.0).abs() < 1e-12);
        // A centre of mass outside the rock gives no poses.
        assert!(stable_poses(&m, [0.0, 0.0, 0.5]).is_empty());
    }
}
