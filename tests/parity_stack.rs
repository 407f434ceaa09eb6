//! Multi-rock parity with PyBullet (`fixtures/stack_sequence.json`): with the
//! recorded placing poses forced, every rock's pose after every step and every
//! step count equal the recording bit for bit.

mod common;

use common::*;
use drystack::bullet::{PhysicsSettings, PlaceSettings, Pose, World};
use drystack::rock::read_urdf;
use drystack::single_drop::{RockSpec, SPAWN_POSITION};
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
            let rock = RockSpec {
                mesh: r.mesh,
                mass: r.mass,
                com: r.com,
                friction: r.friction,
            };
            let body = world
                .add_hull(&rock.hull().unwrap(), Pose::at(SPAWN_POSITION))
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
