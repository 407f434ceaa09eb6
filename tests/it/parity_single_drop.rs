//! Parity of single drops with PyBullet 3.2.7 (`fixtures/single_drop.json`
//! and `single_drop_trajectories.json`): every value of every step, bit for bit.

use crate::common::*;
use drystack::bullet::{Phase, PhysicsSettings, PlaceSettings, Pose, World};
use drystack::env::observe::{object_map, placing_height_on_ground};
use drystack::env::SPAWN_POSITION;
use drystack::rock::{read_obj, Rock, TriMesh};
use serde_json::Value;

struct FixtureRock {
    name: String,
    rock: Rock,
    entry: Value,
}

fn fixture_rocks(drops: &Value) -> Vec<FixtureRock> {
    let dir = fixtures_dir().expect("fixtures");
    drops["rocks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            let name = e["name"].as_str().unwrap().to_string();
            // The embedded mesh, read as Bullet reads the OBJ: single precision.
            let vertices: Vec<[f64; 3]> = e["mesh"]["vertices"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| vec3(v).map(|c| f64::from(c as f32)))
                .collect();
            let base = e["mesh"]["index_base"].as_u64().unwrap() as u32;
            let triangles: Vec<[u32; 3]> = e["mesh"]["faces"]
                .as_array()
                .unwrap()
                .iter()
                .map(|f| {
                    let a = f64s(f);
                    [a[0] as u32 - base, a[1] as u32 - base, a[2] as u32 - base]
                })
                .collect();
            let mesh = TriMesh {
                vertices,
                triangles,
            };
            // The same rock from the original's OBJ file must be the same mesh.
            let obj = read_obj(dir.join("rocks").join(format!("{name}.obj"))).expect("read OBJ");
            assert_eq!(obj, mesh, "{name}: OBJ file and embedded mesh differ");
            let rock = Rock::with_mass(
                name.clone(),
                mesh,
                e["urdf"]["mass"].as_f64().unwrap(),
                vec3(&e["urdf"]["com_xyz"]),
                e["urdf"]["lateral_friction"].as_f64().unwrap(),
            );
            FixtureRock {
                name,
                rock,
                entry: e.clone(),
            }
        })
        .collect()
}

fn pose_of(v: &Value) -> Pose {
    Pose {
        position: vec3(&v["position"]),
        orientation_xyzw: vec4(&v["orientation_xyzw"]),
    }
}

const COLUMNS: [&str; 15] = [
    "phase",
    "px",
    "py",
    "pz",
    "qx",
    "qy",
    "qz",
    "qw",
    "vx",
    "vy",
    "vz",
    "wx",
    "wy",
    "wz",
    "n_contacts",
];

/// Runs the drop from the fixture's exact placing pose and returns one row per
/// step in the trajectory fixture's layout, plus the placement.
fn run_drop(
    r: &FixtureRock,
) -> (
    Vec<[f64; 15]>,
    drystack::bullet::Placement,
    World,
    drystack::bullet::Body,
) {
    run_drop_with(r, PhysicsSettings::default())
}

fn run_drop_with(
    r: &FixtureRock,
    physics: PhysicsSettings,
) -> (
    Vec<[f64; 15]>,
    drystack::bullet::Placement,
    World,
    drystack::bullet::Body,
) {
    let mut world = World::new(physics).unwrap();
    let body = world
        .add_hull(&r.rock.hull_body().unwrap(), Pose::at(SPAWN_POSITION))
        .unwrap();
    let start = pose_of(&r.entry["placing_pose"]);
    let mut rows = Vec::new();
    let placement = world
        .place_observed(body, start, &PlaceSettings::default(), |w, phase| {
            let s = w.state(body).unwrap();
            let n = w.contact_count(body).unwrap();
            let p = s.pose.position;
            let q = s.pose.orientation_xyzw;
            let v = s.linear_velocity;
            let a = s.angular_velocity;
            let ph = if phase == Phase::Controlled { 0.0 } else { 1.0 };
            rows.push([
                ph, p[0], p[1], p[2], q[0], q[1], q[2], q[3], v[0], v[1], v[2], a[0], a[1], a[2],
                n as f64,
            ]);
        })
        .unwrap();
    (rows, placement, world, body)
}

#[test]
fn placing_height_matches_the_original_within_quantisation() {
    let Some(drops) = load_json("single_drop.json") else {
        return;
    };
    let mut worst: f64 = 0.0;
    let mut worst_map: f64 = 0.0;
    for r in fixture_rocks(&drops) {
        let mine = object_map(&r.rock.mesh);
        let z = placing_height_on_ground(&mine).unwrap();
        let expected = r.entry["placing_pose"]["position"][2].as_f64().unwrap();
        let dz = (z - expected).abs();
        worst = worst.max(dz);
        assert!(
            dz <= 1e-4,
            "{}: placing z {z} vs PyBullet's {expected} (|dz| = {dz:e} m)",
            r.name
        );
        // The object map itself agrees with the recorded one (float32, 2^-14 m steps).
        let theirs: Vec<f64> = r.entry["object_map_32x32"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(f64s)
            .collect();
        let both: Vec<f64> = mine
            .iter()
            .zip(&theirs)
            .filter(|(a, b)| **a > 0.0 && **b > 0.0)
            .map(|(a, b)| (a - b).abs())
            .collect();
        let mean = both.iter().sum::<f64>() / both.len() as f64;
        worst_map = worst_map.max(mean);
        assert!(
            mean < 1e-4,
            "{}: mean object-map difference {mean:e} m on covered pixels",
            r.name
        );
        let cover_mismatch = mine
            .iter()
            .zip(&theirs)
            .filter(|(a, b)| (**a > 0.0) != (**b > 0.0))
            .count();
        assert!(
            cover_mismatch <= 8,
            "{}: {cover_mismatch} pixels covered in one map only",
            r.name
        );
    }
    eprintln!("largest placing-z difference over 24 rocks: {worst:e} m; largest mean object-map difference on covered pixels: {worst_map:e} m");
}

#[test]
fn mass_and_inertia_equal_pybullets() {
    let Some(drops) = load_json("single_drop.json") else {
        return;
    };
    for r in fixture_rocks(&drops) {
        let mut world = World::new(PhysicsSettings::default()).unwrap();
        let body = world
            .add_hull(&r.rock.hull_body().unwrap(), Pose::at(SPAWN_POSITION))
            .unwrap();
        let (m, inertia) = world.mass_properties(body).unwrap();
        let info = &r.entry["pybullet_dynamics_info"];
        assert_eq!(m, info["mass"].as_f64().unwrap(), "{}: mass", r.name);
        assert_eq!(
            inertia,
            vec3(&info["local_inertia_diagonal"]),
            "{}: inertia diagonal",
            r.name
        );
        // loadURDF puts the centre of mass at spawn + com.
        let p = world.pose(body).unwrap().position;
        let c = r.rock.com;
        assert_eq!(
            p,
            [
                SPAWN_POSITION[0] + c[0],
                SPAWN_POSITION[1] + c[1],
                SPAWN_POSITION[2] + c[2]
            ]
        );
    }
}

#[test]
fn every_step_of_every_drop_is_bit_identical_to_pybullet() {
    let Some(drops) = load_json("single_drop.json") else {
        return;
    };
    let Some(traj) = load_json("single_drop_trajectories.json") else {
        return;
    };
    let rocks = fixture_rocks(&drops);
    let mut failures = Vec::new();
    for (r, t) in rocks.iter().zip(traj["rocks"].as_array().unwrap()) {
        assert_eq!(t["name"].as_str().unwrap(), r.name);
        let expected: Vec<Vec<f64>> = t["rows"].as_array().unwrap().iter().map(f64s).collect();
        let (rows, placement, _, _) = run_drop(r);
        let mut departed = None;
        'outer: for (step, (mine, theirs)) in rows.iter().zip(&expected).enumerate() {
            for (k, (a, b)) in mine.iter().zip(theirs).enumerate() {
                if a.to_bits() != b.to_bits() {
                    departed = Some(format!(
                        "{}: first departure at step {} in {}: {a:e} vs PyBullet {b:e}",
                        r.name,
                        step + 1,
                        COLUMNS[k]
                    ));
                    break 'outer;
                }
            }
        }
        if departed.is_none() && rows.len() != expected.len() {
            departed = Some(format!(
                "{}: {} steps vs PyBullet's {}",
                r.name,
                rows.len(),
                expected.len()
            ));
        }
        let e = &r.entry;
        if departed.is_none() {
            if placement.steps_controlled != e["steps_controlled"].as_u64().unwrap()
                || placement.steps_free != e["steps_free"].as_u64().unwrap()
            {
                departed = Some(format!(
                    "{}: step counts {}+{} vs {}+{}",
                    r.name,
                    placement.steps_controlled,
                    placement.steps_free,
                    e["steps_controlled"],
                    e["steps_free"]
                ));
            } else if placement.placed != pose_of(&e["pose_after_controlled"])
                || placement.final_poses[0].1 != pose_of(&e["final_pose"])
            {
                departed = Some(format!("{}: recorded poses differ", r.name));
            }
        }
        if let Some(d) = departed {
            failures.push(d);
        }
    }
    assert!(
        failures.is_empty(),
        "{} of 24 drops depart from PyBullet:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn the_same_drop_twice_is_bit_identical() {
    let Some(drops) = load_json("single_drop.json") else {
        return;
    };
    let rocks = fixture_rocks(&drops);
    for r in rocks.iter().step_by(5) {
        let (a, pa, _, _) = run_drop(r);
        let (b, pb, _, _) = run_drop(r);
        assert_eq!(pa.placed, pb.placed, "{}", r.name);
        assert_eq!(pa.final_poses[0].1, pb.final_poses[0].1, "{}", r.name);
        assert_eq!(
            (pa.steps_controlled, pa.steps_free),
            (pb.steps_controlled, pb.steps_free)
        );
        assert_eq!(a.len(), b.len());
        assert!(a
            .iter()
            .zip(&b)
            .all(|(x, y)| x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits())));
    }
}

/// The fast mode's acceptance on the 24 recorded drops: the median rock
/// rests within 1 mm and 1° of PyBullet's (the exact mode's) rest pose. The
/// worst drop is printed (`--nocapture`), with its step counts.
#[test]
fn fast_mode_drops_rest_within_a_millimetre_and_a_degree_of_pybullet_median() {
    let Some(drops) = load_json("single_drop.json") else {
        return;
    };
    let rocks = fixture_rocks(&drops);
    let mut rows = Vec::new();
    for r in &rocks {
        let exact = pose_of(&r.entry["final_pose"]);
        let (_, p, _, _) = run_drop_with(r, PhysicsSettings::fast());
        let fast = p.final_poses[0].1;
        rows.push((
            fast.distance_to(&exact) * 1e3,
            fast.angle_to(&exact).to_degrees(),
            r.name.clone(),
            (p.steps_controlled, p.steps_free),
            (
                r.entry["steps_controlled"].as_u64().unwrap(),
                r.entry["steps_free"].as_u64().unwrap(),
            ),
        ));
    }
    let median = |k: usize| {
        let mut v: Vec<f64> = rows
            .iter()
            .map(|r| if k == 0 { r.0 } else { r.1 })
            .collect();
        v.sort_by(f64::total_cmp);
        (v[v.len() / 2 - 1] + v[v.len() / 2]) / 2.0
    };
    let (mm, deg) = (median(0), median(1));
    let worst = rows.iter().max_by(|a, b| a.0.total_cmp(&b.0)).unwrap();
    println!(
        "fast mode, 24 recorded drops: median {mm:.3} mm, {deg:.3}°; worst {} at {:.3} mm, {:.3}° \
         (steps controlled + free: fast {:?}, PyBullet {:?})",
        worst.2, worst.0, worst.1, worst.3, worst.4
    );
    assert!(mm < 1.0 && deg < 1.0, "median {mm} mm, {deg}°: {rows:?}");
}
