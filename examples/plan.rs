//! Planning from a controller's own data, without the simulator: a point
//! cloud of the structure and the scanned mesh of the rock in the gripper
//! become the maps, and a policy gives the placing pose.
//!
//! ```text
//! cargo run --release --example plan -- [policy]
//! ```
//! Here the "scan" is a made-up structure: a row of three boxes inside a
//! goal rectangle, and a standard rock.

use drystack::env::observe::{placing_position, turn_object_map, ACTION_SIDE, PIXEL_SIZE};
use drystack::env::sensors::{elevation_map, object_map, EmptyCells};
use drystack::env::Observation;
use drystack::policy::by_name;
use drystack::rock::RockSet;
use ndarray::Array2;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let name = std::env::args().nth(1).unwrap_or_else(|| "learned".into());
    // The structure as a scanner sees it: points on the tops of three 5 cm boxes.
    let mut cloud = Vec::new();
    for (x0, y0) in [(0.20, 0.15), (0.20, 0.22), (0.20, 0.29)] {
        for a in 0..24 {
            for b in 0..24 {
                cloud.push([x0 + a as f64 * 0.0025, y0 + b as f64 * 0.0025, 0.05]);
            }
        }
    }
    let p = PIXEL_SIZE;
    let overhead = elevation_map(&cloud, [0.5 * p, -0.5 * p], p, 128, 128, EmptyCells::Ground)?;
    // The goal: rows 40..100, columns 30..100 at the goal height.
    let goal: Vec<f64> = (0..128 * 128)
        .map(|k| {
            let (u, v) = (k / 128, k % 128);
            if (40..100).contains(&u) && (30..100).contains(&v) {
                0.25
            } else {
                0.0
            }
        })
        .collect();
    // The rock in the gripper, scanned: a standard rock's mesh.
    let rock = RockSet::standard().test().get(7)?.clone();
    let object = object_map(&rock.mesh.vertices, &rock.mesh.triangles, 0.0, p, 32)?;
    let f32s = |v: &[f64], n: usize| Array2::from_shape_fn((n, n), |(i, j)| v[i * n + j] as f32);
    let obs = Observation {
        overhead: f32s(&overhead, 128),
        goal: f32s(&goal, 128),
        object: f32s(&object, 32),
        site: drystack::env::Site::THESIS,
    };
    let mut policy = by_name(&name, 1)?;
    let d = policy.decide(&obs)?;
    let (i, j) = d.action.pixel().ok_or("the policy gave no pixel")?;
    // The rock goes down turned by the decision's yaw (the learned network
    // turns rocks): the placing formula needs the turned footprint.
    let turned: Vec<f64> = turn_object_map(
        &obs.object.iter().copied().collect::<Vec<_>>(),
        d.yaw,
        [0.0, 0.0],
    )
    .into_iter()
    .map(f64::from)
    .collect();
    let pose = placing_position(&overhead, &turned, i, j).ok_or("the rock covers no pixel")?;
    println!(
        "{name}: place rock {} at action ({i}, {j}) of {ACTION_SIDE} × {ACTION_SIDE}, turned {:.4} rad: centre of mass at ({:.4}, {:.4}, {:.4}) m",
        rock.name, d.yaw, pose[0], pose[1], pose[2]
    );
    Ok(())
}
