//! Scanned stones planned on a face the planner chooses, and a wall of the
//! data's scans built on a site of their scale.

use crate::common::fixtures_dir;
use drystack::bullet::Pose;
use drystack::env::observe::PlacedMesh;
use drystack::env::{EnvConfig, Site};
use drystack::plan::wall::{stone_size, wall_ad};
use drystack::plan::{build_wall, Lookahead, LookaheadConfig, Scene, WallOptions};
use drystack::rock::{Rock, ScanOptions, TriMesh};

/// World points of `rock`'s mesh with its centre of mass at `pose`, m.
fn world(rock: &Rock, pose: Pose) -> Vec<[f64; 3]> {
    PlacedMesh {
        mesh: &rock.mesh,
        com: rock.com,
        pose,
    }
    .world_vertices()
}

/// The same points through the pose of the rock's source frame: a file
/// point f = R⁻¹·v + offset (here R is the identity) goes to P + Q·f.
fn through_source(rock: &Rock, source: Pose) -> Vec<[f64; 3]> {
    let iso = source.to_isometry();
    rock.mesh
        .vertices
        .iter()
        .map(|v| {
            let o = rock.source_offset;
            let f = nalgebra::Point3::new(v[0] + o[0], v[1] + o[1], v[2] + o[2]);
            (iso * f).coords.into()
        })
        .collect()
}

fn max_gap(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max)
}

#[test]
fn the_planner_turns_a_scan_standing_on_its_end_onto_a_face_of_its_choice() {
    // An 80 × 50 × 20 mm slab whose "scanner" frame stands it on its 50 × 20 end.
    let flat = TriMesh::cuboid([0.04, 0.025, 0.01]);
    let standing = TriMesh {
        vertices: flat.vertices.iter().map(|v| [v[2], v[1], v[0]]).collect(),
        triangles: flat.triangles.iter().map(|t| [t[0], t[2], t[1]]).collect(),
    };
    let rock = Rock::from_mesh("slab", standing, 2700.0, 0.6).unwrap();
    let poses = rock.stable_poses();
    let mut scene = Scene::new(EnvConfig::default());
    scene.set_goal(0.15, 0.15, 0.35, 0.35).unwrap();
    let config = LookaheadConfig {
        candidates: 2,
        yaws: 2,
        ..LookaheadConfig::default()
    };
    let planner = Lookahead::new(config, 1).unwrap();
    let p = scene.plan_faces(&rock, 3, Vec::new(), &planner).unwrap();
    assert_eq!(p.proposals, 3 * 2 * 2);
    let face = p.face.expect("a face");
    assert!(face < 3);
    let rest = p.prediction.expect("a simulated rest").rest;
    // It rests on the face chosen, at that face's height.
    assert!(
        (rest.position[2] - poses[face].com_height).abs() < 0.003,
        "face {face} ({:?}): rests at {:?}",
        poses[face],
        rest.position
    );
    // The rest pose is the rock-as-given's: its mesh at that pose lies on the ground.
    let low = world(&rock, rest)
        .iter()
        .map(|v| v[2])
        .fold(f64::INFINITY, f64::min);
    assert!(low.abs() < 0.003, "lowest point at {low} m");
    // The 6-DoF pose of the scan's frame puts the file's points where the rock is.
    let gap = max_gap(&world(&rock, p.pose), &through_source(&rock, p.source_pose));
    assert!(gap < 1e-9, "{gap} m");
    // The scene takes the rock as given at the predicted rest.
    scene.add_rock(&rock, rest).unwrap();
    // Without faces, the planner keeps the scan's own (standing) orientation.
    let q = scene.plan(vec![rock.clone()], &planner).unwrap();
    assert_eq!(q.face, None);
    assert_eq!(q.proposals, 2 * 2);
}

#[test]
fn a_wall_of_the_data_scans_on_a_site_of_their_scale_places_every_stone() {
    let Some(dir) = fixtures_dir().map(|d| d.join("scanned")) else {
        return;
    };
    let stones: Vec<Rock> = ["stone_0.ply", "stone_E34_mm.ply"]
        .iter()
        .map(|f| Rock::from_scan(dir.join(f), &ScanOptions::default()).unwrap())
        .collect();
    let size = stone_size(&stones);
    assert!((0.3..0.6).contains(&size), "{size}");
    let site = Site::for_stones(1.0, 0.6, size, 32).unwrap();
    let mut scene = Scene::new(EnvConfig {
        site,
        ..EnvConfig::default()
    });
    scene.set_goal(0.1, 0.15, 0.9, 0.45).unwrap();
    let twice: Vec<Rock> = stones.iter().chain(&stones).cloned().collect();
    let options = WallOptions {
        faces: 2,
        planner: LookaheadConfig {
            candidates: 2,
            yaws: 2,
            ..WallOptions::default().planner
        },
        ..WallOptions::default()
    };
    let mut seen = 0;
    let built = build_wall(&mut scene, &twice, &options, |_| seen += 1).unwrap();
    assert_eq!((built.len(), seen, scene.rocks().len()), (4, 4, 4));
    for (s, (rock, now)) in built.iter().zip(scene.rocks()) {
        assert!(s.face.is_some_and(|f| f < 2), "{s:?}");
        // On the site, above the ground (no body below it beyond the contact tolerance).
        let w = world(rock, now);
        let low = w.iter().map(|v| v[2]).fold(f64::INFINITY, f64::min);
        assert!(low > -0.002, "{}: lowest point {low} m", s.name);
        assert!(site.contains(now.position[0], now.position[1]), "{s:?}");
        // The scan's transform at rest puts the scan's points where the stone lies.
        let gap = max_gap(&world(rock, s.rest), &through_source(rock, s.source_rest));
        assert!(gap < 1e-9, "{}: {gap} m", s.name);
        assert!(s.position_error.is_some() && s.decision_s > 0.0);
    }
    // IoU rises as stones go in, and the stones stay where they came to rest.
    assert!(built.windows(2).all(|w| w[1].iou >= w[0].iou - 1e-9));
    assert!(built[3].iou > 0.02, "{}", built[3].iou);
    assert_eq!(scene.iou(), Some(built[3].iou));
    let ad = wall_ad(&scene, &built);
    assert!(ad > 0.8 && ad <= 1.0, "{ad}");
}

/// A 0.3 m square platform 50 mm high over x, y ∈ [0.1, 0.4] m: an open
/// surface, as a scan of a site is.
fn platform() -> TriMesh {
    let z = 0.05;
    TriMesh {
        vertices: vec![[0.1, 0.1, z], [0.4, 0.1, z], [0.4, 0.4, z], [0.1, 0.4, z]],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
    }
}

#[test]
fn a_scanned_ground_carries_the_stones_and_the_maps_and_the_goal_stand_on_it() {
    use drystack::bullet::PhysicsMode;
    use drystack::env::StackEnv;
    use std::sync::Arc;
    let ground = Some(Arc::new(platform()));
    let config = EnvConfig {
        ground: ground.clone(),
        episode_length: 1,
        ..EnvConfig::default()
    };
    let mut env = StackEnv::new(config.clone()).unwrap();
    let (obs, _) = env
        .reset_with(
            vec![0],
            drystack::env::goal::Goal {
                u0: 10,
                v0: 10,
                u1: 96,
                v1: 96,
                rows: 128,
                cols: 128,
            },
        )
        .unwrap();
    // The maps see the platform (pixel 64 samples x = 65/256 m) and nothing beyond it.
    assert_eq!(obs.overhead[(64, 64)], 0.05);
    assert_eq!(obs.overhead[(10, 10)], 0.0);
    // The goal is given over the ground: 0.25 m above it.
    assert!((obs.goal[(64, 64)] - 0.30).abs() < 1e-6);
    assert!(
        (obs.goal[(12, 12)] - 0.25).abs() < 1e-6,
        "{}",
        obs.goal[(12, 12)]
    );
    assert!((env.ground_heights().unwrap()[64 * 128 + 64] - 0.05).abs() < 1e-12);
    for mode in [PhysicsMode::Exact, PhysicsMode::Fast] {
        let mut scene = Scene::new(EnvConfig {
            physics: mode.settings(),
            ..config.clone()
        });
        scene.set_goal(0.1, 0.1, 0.4, 0.4).unwrap();
        // Nothing built yet: the ground does not count as filling the goal.
        assert_eq!(scene.iou(), Some(0.0));
        let cube = Rock::from_mesh("cube", TriMesh::cuboid([0.02; 3]), 2700.0, 0.6).unwrap();
        let rest = scene
            .settle_rock(&cube, Pose::at([0.25, 0.25, 0.2]))
            .unwrap();
        assert!(
            (rest.position[2] - 0.07).abs() < 0.003,
            "{mode:?}: the cube rests at {:?}, not on the platform",
            rest.position
        );
        // Off the platform it lands on the flat ground below.
        let rest = scene
            .settle_rock(&cube, Pose::at([0.46, 0.46, 0.2]))
            .unwrap();
        assert!(
            (rest.position[2] - 0.02).abs() < 0.003,
            "{mode:?}: {rest:?}"
        );
        let iou = scene.iou().unwrap();
        assert!(iou > 0.0 && iou < 0.05, "{iou}");
        // The overhead map is the ground's where no rock stands.
        let map = scene.overhead_map();
        assert!((map[40 * 128 + 40] - 0.05).abs() < 1e-12);
    }
}

#[test]
fn simplified_shapes_keep_inside_the_originals_and_the_mass_properties() {
    let Some(dir) = fixtures_dir().map(|d| d.join("scanned")) else {
        return;
    };
    let rock = Rock::from_scan(dir.join("stone_AAA.ply"), &ScanOptions::default()).unwrap();
    let before = rock.shape().vertices.len();
    let simple = rock.simplified(0.01);
    let after = simple.shape().vertices.len();
    assert!(after < before / 2, "{before} → {after} points");
    assert_eq!(simple.piece_count(), rock.piece_count());
    // Means of clustered points lie inside each original piece: the
    // simplified pieces are inside them, and lose little at 10 mm.
    let full = rock.shape().signed_volume();
    simple.hull_body().unwrap();
    let v = simple.shape().signed_volume();
    assert!(
        v <= full * (1.0 + 1e-9) && v > 0.8 * full,
        "{v} of {full} m³"
    );
    assert_eq!(
        (simple.mass, simple.com, simple.inertia),
        (rock.mass, rock.com, rock.inertia)
    );
    assert_eq!(simple.mesh, rock.mesh);
    // Deterministic: the same copy twice.
    assert_eq!(rock.simplified(0.01), simple);

    // A 0.4 m square surface of 5 mm cells clustered at 20 mm: fewer
    // triangles, the same plane.
    let n = 81;
    let vertices: Vec<[f64; 3]> = (0..n * n)
        .map(|k| [(k / n) as f64 * 0.005, (k % n) as f64 * 0.005, 0.1])
        .collect();
    let mut triangles = Vec::new();
    for i in 0..n - 1 {
        for j in 0..n - 1 {
            let a = (i * n + j) as u32;
            let (b, c, d) = (a + 1, a + n as u32, a + n as u32 + 1);
            triangles.push([a, c, b]);
            triangles.push([b, c, d]);
        }
    }
    let surface = TriMesh {
        vertices,
        triangles,
    };
    let coarse = surface.clustered(0.02);
    assert!(
        coarse.triangles.len() * 10 < surface.triangles.len(),
        "{} → {}",
        surface.triangles.len(),
        coarse.triangles.len()
    );
    assert!(coarse.vertices.iter().all(|v| (v[2] - 0.1).abs() < 1e-12));
}
