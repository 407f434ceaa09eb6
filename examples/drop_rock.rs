//! Drop one rock on empty ground and print where it comes to rest.
//!
//! ```text
//! cargo run --example drop_rock -- path/to/rock.urdf
//! ```
//! Without an argument it drops an octahedron made in code.

use drystack::bullet::{PhysicsSettings, PlaceSettings};
use drystack::demo::octahedron_mesh;
use drystack::rock::read_urdf;
use drystack::single_drop::{drop_on_ground, RockSpec};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let rock = match std::env::args().nth(1) {
        Some(path) => {
            let r = read_urdf(&path)?;
            RockSpec {
                mesh: r.mesh,
                mass: r.mass,
                com: r.com,
                friction: r.friction,
            }
        }
        None => RockSpec {
            mesh: octahedron_mesh(0.05, 0.6),
            mass: 0.3,
            com: [0.0; 3],
            friction: 0.6,
        },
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
