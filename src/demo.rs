//! `make demo` for now: a few convex shapes made in code, dropped with the
//! placing procedure, and a small pile of them in one world.

use crate::bullet::{HullBody, PhysicsError, PhysicsSettings, PlaceSettings, Pose, World};
use crate::rock::TriMesh;
use crate::single_drop::{drop_on_ground, RockSpec, SPAWN_POSITION};

/// A regular octahedron with vertices at distance `r` (m) on the axes,
/// squashed along z by `squash`.
pub fn octahedron_mesh(r: f64, squash: f64) -> TriMesh {
    let vertices = vec![
        [r, 0.0, 0.0],
        [-r, 0.0, 0.0],
        [0.0, r, 0.0],
        [0.0, -r, 0.0],
        [0.0, 0.0, r * squash],
        [0.0, 0.0, -r * squash],
    ];
    let triangles = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    TriMesh {
        vertices,
        triangles,
    }
}

/// A tetrahedron with one face down, edge about `s` (m).
pub fn wedge_mesh(s: f64) -> TriMesh {
    let vertices = vec![
        [0.0, 0.0, 0.0],
        [s, 0.0, 0.0],
        [0.3 * s, 0.9 * s, 0.0],
        [0.4 * s, 0.3 * s, 0.6 * s],
    ];
    let triangles = vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]];
    TriMesh {
        vertices,
        triangles,
    }
}

/// One row of the demo's table.
#[derive(Clone, Debug)]
pub struct DemoRow {
    /// Shape name.
    pub name: String,
    /// Centre-of-mass pose at rest.
    pub final_pose: Pose,
    /// Controlled-phase steps.
    pub steps_controlled: u64,
    /// Free-phase steps.
    pub steps_free: u64,
}

/// The demo's shapes, each with mass (kg) and centre of mass (m).
pub fn demo_shapes() -> Vec<(&'static str, RockSpec)> {
    let density = 2400.0;
    let b = [0.04, 0.025, 0.015];
    let box_mass = density * 8.0 * b[0] * b[1] * b[2];
    let oct_r = 0.045;
    let oct_s = 0.6;
    let oct_mass = density * 4.0 / 3.0 * oct_r * oct_r * oct_r * oct_s;
    let w = wedge_mesh(0.08);
    // Centroid of a tetrahedron: the mean of its vertices.
    let mut wc = [0.0; 3];
    for v in &w.vertices {
        for k in 0..3 {
            wc[k] += v[k] / 4.0;
        }
    }
    let wedge_volume = 0.08f64.powi(3) * 0.9 * 0.6 / 6.0;
    vec![
        (
            "box",
            RockSpec {
                mesh: TriMesh::cuboid(b),
                mass: box_mass,
                com: [0.0; 3],
                friction: 0.6,
            },
        ),
        (
            "octahedron",
            RockSpec {
                mesh: octahedron_mesh(oct_r, oct_s),
                mass: oct_mass,
                com: [0.0; 3],
                friction: 0.6,
            },
        ),
        (
            "wedge",
            RockSpec {
                mesh: w,
                mass: density * wedge_volume,
                com: wc,
                friction: 0.6,
            },
        ),
        // Off-centre mass: it rolls onto its side.
        (
            "tilted box",
            RockSpec {
                mesh: TriMesh::cuboid(b),
                mass: box_mass,
                com: [0.02, 0.0, 0.01],
                friction: 0.6,
            },
        ),
    ]
}

/// Drops each demo shape alone on the ground at (0.25, 0.25) m.
pub fn single_drops() -> Result<Vec<DemoRow>, PhysicsError> {
    demo_shapes()
        .into_iter()
        .map(|(name, rock)| {
            let r = drop_on_ground(
                &rock,
                0.25,
                0.25,
                None,
                &PhysicsSettings::default(),
                &PlaceSettings::default(),
            )?;
            Ok(DemoRow {
                name: name.to_string(),
                final_pose: r.final_pose,
                steps_controlled: r.placement.steps_controlled,
                steps_free: r.placement.steps_free,
            })
        })
        .collect()
}

/// Places the demo shapes one after another at the same spot in one world,
/// each released 5 mm above the highest point so far, and reports every
/// rock's final pose.
pub fn small_pile() -> Result<Vec<DemoRow>, PhysicsError> {
    let mut world = World::new(PhysicsSettings::default())?;
    let mut rows = Vec::new();
    let mut top: f64 = 0.0;
    let mut bodies = Vec::new();
    for (name, rock) in demo_shapes() {
        let hull: HullBody = rock.hull()?;
        let body = world.add_hull(&hull, Pose::at(SPAWN_POSITION))?;
        let below = rock
            .mesh
            .vertices
            .iter()
            .map(|v| rock.com[2] - v[2])
            .fold(0.0, f64::max);
        let above = rock
            .mesh
            .vertices
            .iter()
            .map(|v| v[2] - rock.com[2])
            .fold(0.0, f64::max);
        let z = top + below + 0.005;
        let p = world.place(body, Pose::at([0.25, 0.25, z]), &PlaceSettings::default())?;
        top = top.max(z + above);
        rows.push((name.to_string(), p.steps_controlled, p.steps_free));
        bodies.push(body);
    }
    rows.into_iter()
        .zip(bodies)
        .map(|((name, c, f), body)| {
            Ok(DemoRow {
                name,
                final_pose: world.pose(body)?,
                steps_controlled: c,
                steps_free: f,
            })
        })
        .collect()
}
