//! Rocks against the original's files: reading, mass properties, physics.

use crate::common::*;
use drystack::bullet::{PhysicsSettings, PlaceSettings, Pose, World};
use drystack::env::SPAWN_POSITION;
use drystack::rock::{mass_properties, Rock, RockParams};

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

#[test]
fn open_or_non_convex_meshes_are_rejected_with_the_file_named() {
    let dir = std::env::temp_dir().join(format!("drystack-rocks-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = |mesh: &str| {
        format!(
            r#"<robot name="bad"><link name="link"><inertial><mass value="1"/></inertial>
<collision><geometry><mesh filename="{mesh}"/></geometry></collision></link></robot>"#
        )
    };
    // A tetrahedron with one face missing.
    std::fs::write(
        dir.join("open.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\n",
    )
    .unwrap();
    std::fs::write(dir.join("open.urdf"), urdf("open.obj")).unwrap();
    let e = Rock::from_urdf(dir.join("open.urdf"), false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("open.obj") && e.contains("not closed"), "{e}");
    // A closed but dented mesh: an octahedron with one vertex pushed in.
    let oct = "v 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 0.1\nv 0 0 -1\n\
               f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n";
    std::fs::write(dir.join("dent.obj"), oct.replace("v 0 0 0.1", "v 0 0 -0.5")).unwrap();
    std::fs::write(dir.join("dent.urdf"), urdf("dent.obj")).unwrap();
    assert!(Rock::from_urdf(dir.join("dent.urdf"), false).is_ok());
    let e = Rock::from_urdf(dir.join("dent.urdf"), true)
        .unwrap_err()
        .to_string();
    assert!(e.contains("dent.obj") && e.contains("not convex"), "{e}");
}
