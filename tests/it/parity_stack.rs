//! Multi-rock parity with PyBullet (`fixtures/stack_sequence.json`): with the
//! recorded placing poses forced, every rock's pose after every step and every
//! step count equal the recording bit for bit.

use crate::common::*;
use drystack::bullet::{PhysicsSettings, PlaceSettings, Pose, World};
use drystack::env::SPAWN_POSITION;
use drystack::rock::{read_urdf, Rock};
use serde_json::Value;

fn pose_of(v: &Value) -> Pose {
    Pose {
        position: vec3(&v["position"]),
        orientation_xyzw: vec4(&v["orientation_xyzw"]),
    }
}

#[test]
fn stack_sequences_with_forced_placing_poses_are_bit_identical() {
    let Some(seqs) = load_json("stack_sequence.json") else {
        return;
    };
    let dir = fixtures_dir().unwrap();
    let mut report = Vec::new();
    for (si, seq) in seqs["sequences"].as_array().unwrap().iter().enumerate() {
        let mut world = World::new(PhysicsSettings::default()).unwrap();
        let mut bodies = Vec::new();
        let mut exact_steps = 0;
        for step in seq["steps"].as_array().unwrap() {
            let name = step["rock"].as_str().unwrap();
            let r = read_urdf(dir.join("rocks").join(format!("{name}.urdf"))).unwrap();
            let rock = Rock::with_mass(name, r.mesh, r.mass, r.com, r.friction);
            let body = world
                .add_hull(&rock.hull_body().unwrap(), Pose::at(SPAWN_POSITION))
                .unwrap();
            bodies.push(body);
            let p = world
                .place(
                    body,
                    pose_of(&step["placing_pose"]),
                    &PlaceSettings::default(),
                )
                .unwrap();
            let k = step["step"].as_u64().unwrap();
            let mut bad = Vec::new();
            if p.steps_controlled != step["steps_controlled"].as_u64().unwrap()
                || p.steps_free != step["steps_free"].as_u64().unwrap()
            {
                bad.push(format!(
                    "steps {}+{} vs {}+{}",
                    p.steps_controlled, p.steps_free, step["steps_controlled"], step["steps_free"]
                ));
            }
            if p.placed != pose_of(&step["pose_after_controlled"]) {
                bad.push("pose after the controlled phase".into());
            }
            for (i, (b, f)) in bodies
                .iter()
                .zip(step["final_poses"].as_array().unwrap())
                .enumerate()
            {
                if world.pose(*b).unwrap() != pose_of(f) {
                    bad.push(format!("final pose of rock {}", i + 1));
                    break;
                }
            }
            if !bad.is_empty() {
                report.push(format!(
                    "sequence {si}: first departure at step {k}: {}",
                    bad.join(", ")
                ));
                break;
            }
            exact_steps += 1;
        }
        eprintln!("sequence {si}: {exact_steps} of 10 steps bit-identical");
    }
    assert!(report.is_empty(), "{}", report.join("\n"));
}

/// The observer's placing pose, and the IoU / AD increments of the recorded
/// steps, computed from the recorded poses.
#[test]
fn placing_poses_and_reward_increments_match_the_recording() {
    use drystack::env::metrics::{average_discount, iou, pose_distance};
    use drystack::env::observe::{object_map, overhead_map, placing_position, PlacedMesh};
    use drystack::env::tinyrender::{reference_object_map, reference_placing_position};
    use drystack::env::Site;
    use drystack::rock::Rock;

    let Some(seqs) = load_json("stack_sequence.json") else {
        return;
    };
    let dir = fixtures_dir().unwrap().join("rocks");
    let (mut worst_z, mut worst_ad, mut worst_iou, mut worst_dist) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let (mut exact_z, mut steps) = (0, 0);
    for seq in seqs["sequences"].as_array().unwrap() {
        let goal = goal_of(seq);
        let mut rocks: Vec<Rock> = Vec::new();
        let mut current: Vec<Pose> = Vec::new();
        let mut placed: Vec<Pose> = Vec::new();
        let (mut prev_iou, mut prev_ad) = (0.0, 0.0);
        for step in seq["steps"].as_array().unwrap() {
            let rock = Rock::from_urdf(
                dir.join(format!("{}.urdf", step["rock"].as_str().unwrap())),
                true,
            )
            .unwrap();
            // The placing pose from the maps of the scene before the step:
            // the original's arithmetic gives it bit for bit ...
            let scene = PlacedMesh::scene(&rocks, &current);
            let a = f64s(&step["action"]);
            let (i, j) = (a[0] as usize, a[1] as usize);
            let pos = reference_placing_position(
                &scene,
                &reference_object_map(&rock.mesh, rock.com),
                i,
                j,
            )
            .unwrap();
            let rec = vec3(&step["placing_pose"]["position"]);
            assert_eq!(pos, rec, "step {}", step["step"]);
            // ... and the exact rasteriser's maps come within about 1e-4 m.
            let exact =
                placing_position(&overhead_map(&scene), &object_map(&rock.mesh), i, j).unwrap();
            assert_eq!((exact[0], exact[1]), (rec[0], rec[1]));
            worst_z = worst_z.max((exact[2] - rec[2]).abs());
            exact_z += usize::from(exact[2] == rec[2]);
            steps += 1;

            rocks.push(rock);
            placed.push(pose_of(&step["pose_after_controlled"]));
            current = step["final_poses"]
                .as_array()
                .unwrap()
                .iter()
                .map(pose_of)
                .collect();
            // distances from the placing poses
            for ((p, c), d) in placed
                .iter()
                .zip(&current)
                .zip(step["distances_from_place"].as_array().unwrap())
            {
                let (dx, dt) = pose_distance(p, c);
                let d = f64s(d);
                worst_dist = worst_dist.max((dx - d[0]).abs()).max((dt - d[1]).abs());
            }
            let ad = average_discount(&placed, &current, &Site::THESIS);
            worst_ad = worst_ad.max((ad - prev_ad - step["info"]["AD"].as_f64().unwrap()).abs());
            prev_ad = ad;
            let i = iou(
                &overhead_map(&PlacedMesh::scene(&rocks, &current)),
                &goal,
                &Site::THESIS,
            );
            worst_iou = worst_iou.max((i - prev_iou - step["info"]["IoU"].as_f64().unwrap()).abs());
            prev_iou = i;
        }
    }
    eprintln!(
        "{steps} placing poses bit for bit (TinyRenderer emulation); exact rasteriser: \
         {exact_z} equal, worst |dz| {worst_z:.2e} m; |dAD| {worst_ad:.2e}, |dIoU| {worst_iou:.2e}, \
         distances {worst_dist:.2e}"
    );
    assert_eq!(steps, 50);
    // The exact maps are not the original's (see env::tinyrender) but stay close.
    assert!(worst_z <= 2e-4, "exact placing z off by {worst_z}");
    assert!(
        worst_dist <= 1e-9,
        "distances from place off by {worst_dist}"
    );
    assert!(worst_ad <= 1e-9, "AD increments off by {worst_ad}");
    assert!(worst_iou <= 2e-3, "IoU increments off by {worst_iou}");
}
