//! The overhead and object maps against the original's (`fixtures/elevation_maps.json`).

mod common;

use common::*;
use drystack::bullet::Pose;
use drystack::env::observe::{object_map, overhead_map, PlacedMesh};
use drystack::rock::Rock;

#[test]
fn maps_agree_with_the_recorded_scenes() {
    let Some(maps) = load_json("elevation_maps.json") else {
        return;
    };
    let dir = fixtures_dir().unwrap().join("rocks");
    for scene in maps["scenes"].as_array().unwrap() {
        let rocks: Vec<Rock> = scene["placed_rocks"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| {
                Rock::from_urdf(dir.join(format!("{}.urdf", n.as_str().unwrap())), true).unwrap()
            })
            .collect();
        let placed: Vec<PlacedMesh> = rocks
            .iter()
            .zip(scene["placed_poses"].as_array().unwrap())
            .map(|(r, p)| PlacedMesh {
                mesh: &r.mesh,
                com: r.com,
                pose: Pose {
                    position: vec3(&p["position"]),
                    orientation_xyzw: vec4(&p["orientation_xyzw"]),
                },
            })
            .collect();
        let mine = overhead_map(&placed);
        let theirs: Vec<f64> = scene["overhead_map_128x128"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(f64s)
            .collect();
        let (mean, within) = map_agreement(&mine, &theirs);
        eprintln!(
            "scene after step {}: overhead mean |diff| {mean:.2e} m, {:.2} % within 1 mm",
            scene["after_step"],
            100.0 * within
        );
        assert!(
            mean <= 2e-4 && within >= 0.99,
            "overhead: mean {mean:e}, within 1 mm {within}"
        );

        // After the last step no rock waits.
        let Some(name) = scene["waiting_rock"].as_str() else {
            continue;
        };
        let waiting = Rock::from_urdf(dir.join(format!("{name}.urdf")), true).unwrap();
        let mine = object_map(&waiting.mesh);
        let theirs: Vec<f64> = scene["object_map_32x32"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(f64s)
            .collect();
        let (mean, within) = map_agreement(&mine, &theirs);
        eprintln!(
            "  object map mean |diff| {mean:.2e} m, {:.2} % within 1 mm",
            100.0 * within
        );
        assert!(
            mean <= 2e-4 && within >= 0.99,
            "object: mean {mean:e}, within 1 mm {within}"
        );
    }
}
