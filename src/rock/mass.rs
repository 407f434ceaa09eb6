//! Exact mass properties of a closed triangle mesh of uniform density.

use super::mesh::TriMesh;
use nalgebra::{Matrix3, Vector3};

/// Volume, centre of mass and inertia of a solid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassProperties {
    /// Volume, m³.
    pub volume: f64,
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the mesh frame, m.
    pub com: [f64; 3],
    /// Inertia tensor about the centre of mass, mesh axes, kg·m².
    pub inertia: [[f64; 3]; 3],
}

/// Mass properties of the solid bounded by `mesh` (closed, outward
/// triangles) at `density` kg/m³. Each triangle and the origin span a signed
/// tetrahedron; their volumes, first and second moments add up exactly.
///
/// The moments are taken about the mesh's origin, exact when the origin is
/// within the solid's size of it, as a generated rock's is. A mesh far from
/// its origin (a scan in its scanner's frame) loses digits to cancellation
/// in the parallel-axis shift: use [`mass_properties_about`] with a point
/// near the mesh.
pub fn mass_properties(mesh: &TriMesh, density: f64) -> MassProperties {
    moments(mesh, density, [0.0; 3])
}

/// Mass properties as [`mass_properties`], the moments taken about
/// `reference` (m, mesh frame; a point near the mesh, such as its bounding
/// box's centre) and the centre of mass given back in the mesh frame:
/// exact to rounding however far the mesh lies from its origin.
pub fn mass_properties_about(mesh: &TriMesh, density: f64, reference: [f64; 3]) -> MassProperties {
    let mut p = moments(mesh, density, reference);
    for (c, r) in p.com.iter_mut().zip(reference) {
        *c += r;
    }
    p
}

/// Mass properties with the vertices taken relative to `reference`; the
/// centre of mass is relative to it too.
fn moments(mesh: &TriMesh, density: f64, reference: [f64; 3]) -> MassProperties {
    let r = Vector3::from(reference);
    // Second moment ∫ x xᵀ dV of the tetrahedron (0, a, b, c) is
    // det[a b c] · A·K·Aᵀ with A = [a b c] and K = (1 + I)/120.
    let k = Matrix3::new(2.0, 1.0, 1.0, 1.0, 2.0, 1.0, 1.0, 1.0, 2.0) / 120.0;
    let mut volume = 0.0;
    let mut first = Vector3::zeros();
    let mut second = Matrix3::zeros();
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| Vector3::from(mesh.vertices[i as usize]) - r);
        let m = Matrix3::from_columns(&[a, b, c]);
        let det = a.dot(&b.cross(&c));
        volume += det / 6.0;
        first += det / 24.0 * (a + b + c);
        second += det * (m * k * m.transpose());
    }
    let com = if volume != 0.0 {
        first / volume
    } else {
        Vector3::zeros()
    };
    let central = second - volume * com * com.transpose();
    let mut inertia = density * (Matrix3::identity() * central.trace() - central);
    // Keep the tensor exactly symmetric (the upper triangle wins), as files store one triangle.
    for (i, j) in [(1, 0), (2, 0), (2, 1)] {
        inertia[(i, j)] = inertia[(j, i)];
    }
    MassProperties {
        volume,
        mass: density * volume,
        com: com.into(),
        inertia: inertia.into(),
    }
}

/// Principal moments of inertia (kg·m², ascending) and the principal axes
/// as the columns of a rotation (mesh axes), of a symmetric tensor.
pub fn principal_inertia(inertia: &[[f64; 3]; 3]) -> ([f64; 3], Matrix3<f64>) {
    let m = Matrix3::from_fn(|r, c| inertia[r][c]);
    let eig = m.symmetric_eigen();
    let mut order = [0, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let values = order.map(|k| eig.eigenvalues[k]);
    let mut axes = Matrix3::from_columns(&order.map(|k| eig.eigenvectors.column(k).into_owned()));
    if axes.determinant() < 0.0 {
        axes.column_mut(2).neg_mut();
    }
    (values, axes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_a_kilometre_away_has_the_properties_it_has_at_home() {
        let h = [0.05, 0.03, 0.02];
        let home = mass_properties(&TriMesh::cuboid(h), 2700.0);
        let off = [326.0, -137.0, 381.0];
        let far = TriMesh::cuboid(h).translated(off);
        let (lo, hi) = far.bounds();
        let centre = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
        let p = mass_properties_about(&far, 2700.0, centre);
        assert!(rel(p.mass, home.mass) < 1e-9, "{} {}", p.mass, home.mass);
        for (k, o) in off.iter().enumerate() {
            assert!((p.com[k] - o).abs() < 1e-9, "{:?}", p.com);
            assert!(
                rel(p.inertia[k][k], home.inertia[k][k]) < 1e-6,
                "{:?}",
                p.inertia
            );
        }
        // About the origin the same box loses its inertia to cancellation.
        let naive = mass_properties(&far, 2700.0);
        assert!(
            rel(naive.inertia[0][0], home.inertia[0][0]) > 1e-3,
            "{:?}",
            naive.inertia
        );
        let (values, axes) = principal_inertia(&p.inertia);
        assert!(values[0] <= values[1] && values[1] <= values[2]);
        assert!(rel(values[0], home.inertia[0][0]) < 1e-6);
        assert!((axes.determinant() - 1.0).abs() < 1e-12);
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(1e-300)
    }

    #[test]
    fn box_matches_the_analytic_values() {
        let h = [0.04, 0.025, 0.015];
        let off = [0.3, -0.2, 0.1];
        let m = TriMesh::cuboid(h).translated(off);
        let p = mass_properties(&m, 2500.0);
        let (x, y, z) = (2.0 * h[0], 2.0 * h[1], 2.0 * h[2]);
        let vol = x * y * z;
        assert!(rel(p.volume, vol) < 1e-12);
        assert!(rel(p.mass, 2500.0 * vol) < 1e-12);
        for (c, o) in p.com.iter().zip(off) {
            assert!((c - o).abs() < 1e-12 * o.abs().max(1.0));
        }
        let mass = 2500.0 * vol;
        let i = [
            mass / 12.0 * (y * y + z * z),
            mass / 12.0 * (x * x + z * z),
            mass / 12.0 * (x * x + y * y),
        ];
        for k in 0..3 {
            assert!(rel(p.inertia[k][k], i[k]) < 1e-12, "{:?}", p.inertia);
            for l in 0..3 {
                if k != l {
                    assert!(p.inertia[k][l].abs() < 1e-12 * i[0]);
                }
            }
        }
    }

    #[test]
    fn tetrahedron_matches_the_analytic_values() {
        // The corner tetrahedron (0, a·x, b·y, c·z): volume abc/6, centroid
        // (a, b, c)/4; about its centroid Ixx = m(b² + c²)·3/80, Ixy = m·a·b/80.
        let (a, b, c) = (0.1, 0.07, 0.05);
        let m = TriMesh {
            vertices: vec![[0.0, 0.0, 0.0], [a, 0.0, 0.0], [0.0, b, 0.0], [0.0, 0.0, c]],
            triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        };
        let rho = 2400.0;
        let p = mass_properties(&m, rho);
        let vol = a * b * c / 6.0;
        let mass = rho * vol;
        assert!(rel(p.volume, vol) < 1e-12);
        assert!(
            rel(p.com[0], a / 4.0) < 1e-12
                && rel(p.com[1], b / 4.0) < 1e-12
                && rel(p.com[2], c / 4.0) < 1e-12
        );
        assert!(rel(p.inertia[0][0], 3.0 * mass * (b * b + c * c) / 80.0) < 1e-12);
        assert!(rel(p.inertia[1][1], 3.0 * mass * (a * a + c * c) / 80.0) < 1e-12);
        assert!(rel(p.inertia[2][2], 3.0 * mass * (a * a + b * b) / 80.0) < 1e-12);
        assert!(rel(p.inertia[0][1], mass * a * b / 80.0) < 1e-12);
        assert!(rel(p.inertia[1][2], mass * b * c / 80.0) < 1e-12);
        assert!(rel(p.inertia[0][2], mass * a * c / 80.0) < 1e-12);
    }
}
