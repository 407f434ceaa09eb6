//! Rocks against the original's files: reading, mass properties, physics.

mod common;

use common::*;
use drystack::bullet::{PhysicsSettings, PlaceSettings, Pose, World};
use drystack::rock::{mass_properties, Rock, RockParams};
use drystack::single_drop::SPAWN_POSITION;

#[test]
fn reference_rocks_read_with_the_mass_and_com_in_their_urdf() {
    let Some(drops) = load_json("single_drop.json") else {
        return;
    };
    let dir = fixtures_dir().unwrap();
    for e in drops["rocks"].as_array().unwrap() {
        let name = e["name"].as_str().unwrap();
        let rock = Rock::from_urdf(dir.join("rocks").join(format!("{name}.urdf")), true).unwrap();
        assert_eq!(rock.name, name);
        assert_eq!(rock.mass, e["urdf"]["mass"].as_f64().unwrap());
        assert_eq!(rock.com, vec3(&e["urdf"]["com_xyz"]));
        assert_eq!(rock.friction, 0.6);
        assert_eq!(
            rock.inertia[0][1],
            e["urdf"]["inertia"]["ixy"].as_f64().unwrap()
        );
        // The URDF values are the mesh's own mass properties (8-decimal vertices aside).
        let density = rock.mass / rock.mesh.signed_volume();
        let mp = mass_properties(&rock.mesh, density);
        for k in 0..3 {
            assert!(
                (mp.com[k] - rock.com[k]).abs() < 1e-6,
                "{name}: com {:?} vs {:?}",
                mp.com,
                rock.com
            );
        }
        assert!(
            (2200.0..=2600.0).contains(&density),
            "{name}: density {density}"
        );
    }
}

#[test]
fn a_generated_rock_rests_on_the_ground() {
    let rock = Rock::generate("75_000", &RockParams::thesis(0.75, 7)).unwrap();
    let mut w = World::new(PhysicsSettings::default()).unwrap();
    let b = w
        .add_hull(&rock.hull_body().unwrap(), Pose::at(SPAWN_POSITION))
        .unwrap();
    let (lo, _) = rock.mesh.bounds();
    let z = rock.com[2] - lo[2] + 0.002;
    w.place(b, Pose::at([0.25, 0.25, z]), &PlaceSettings::default())
        .unwrap();
    let p = w.pose(b).unwrap().position;
    assert!(p[2] > 0.0 && p[2] < 0.07, "{p:?}");
    assert!(w.at_rest(0.01).unwrap());
}
