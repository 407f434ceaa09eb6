//! Drop one rock on empty ground and print where it comes to rest.
//!
//! ```text
//! cargo run --example drop_rock -- path/to/rock.urdf
//! ```
//! Without an argument it drops an octahedron made in code.

use drystack::bullet::{PhysicsSettings, PlaceSettings};
use drystack::rock::{Rock, TriMesh};
use drystack::single_drop::drop_on_ground;

/// A regular octahedron with vertices `r` (m) from its centre on the axes,
/// squashed along z by `squash`; triangles counter-clockwise from outside.
fn octahedron(r: f64, squash: f64) -> TriMesh {
    let z = r * squash;
    TriMesh {
        vertices: vec![
            [r, 0.0, 0.0],
            [-r, 0.0, 0.0],
            [0.0, r, 0.0],
            [0.0, -r, 0.0],
            [0.0, 0.0, z],
            [0.0, 0.0, -z],
        ],
        triangles: vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ],
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let rock = match std::env::args().nth(1) {
        Some(path) => Rock::from_urdf(&path, false)?,
        // Granite-like density, kg/m³.
        None => Rock::from_mesh("octahedron", octahedron(0.05, 0.6), 2700.0, 0.6)?,
    };
    // PyBullet's exact mode; the rock starts touching the ground at (0.25, 0.25).
    let r = drop_on_ground(
        &rock,
        0.25,
        0.25,
        None,
        &PhysicsSettings::default(),
        &PlaceSettings::default(),
    )?;
    let p = r.final_pose;
    println!(
        "rests at ({:.5}, {:.5}, {:.5}) m after {} + {} steps",
        p.position[0],
        p.position[1],
        p.position[2],
        r.placement.steps_controlled,
        r.placement.steps_free
    );
    Ok(())
}
