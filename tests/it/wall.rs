//! Scanned stones planned on a face the planner chooses, and a wall of the
//! data's scans built on a site of their scale.

use crate::common::fixtures_dir;
use drystack::bullet::Pose;
use drystack::env::observe::PlacedMesh;
use drystack::env::{EnvConfig, Site};
use drystack::plan::wall::{stone_size, wall_ad};
use drystack::plan::{build_wall, Lookahead, LookaheadConfig, Scene, WallOptions};
use drystack::rock::{Rock, ScanOptions, TriMesh, Units};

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
    let ground = Some(drystack::env::ground::Ground::new(platform()).unwrap());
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

#[test]
fn one_ground_serves_many_worlds_and_threads_bit_for_bit() {
    use drystack::bullet::{PhysicsSettings, StaticMesh, World};
    use drystack::env::ground::Ground;
    let cube = Rock::from_mesh("cube", TriMesh::cuboid([0.02; 3]), 2700.0, 0.6).unwrap();
    // A cube dropped tilted onto the platform's edge, so that the contacts
    // with the ground's triangles decide how it ends.
    let start = Pose {
        position: [0.1, 0.25, 0.12],
        orientation_xyzw: [0.2, 0.1, 0.0, (1.0f64 - 0.05).sqrt()],
    };
    let settle = |ground: &Ground| {
        let mut scene = Scene::new(EnvConfig {
            ground: Some(ground.clone()),
            ..EnvConfig::default()
        });
        scene.settle_rock(&cube, start).unwrap()
    };
    let alone = settle(&Ground::new(platform()).unwrap());
    let shared = Ground::new(platform()).unwrap();
    let rests: Vec<Pose> = std::thread::scope(|s| {
        let runs: Vec<_> = (0..4).map(|_| s.spawn(|| settle(&shared))).collect();
        runs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for rest in rests {
        assert_eq!(rest, alone, "a world sharing the tree ends elsewhere");
    }
    // A world keeps the tree it uses alive after the last handle is gone.
    let p = platform();
    let mesh = StaticMesh::new(&p.vertices, &p.triangles).unwrap();
    let mut world = World::new(PhysicsSettings::default()).unwrap();
    world.add_mesh(&mesh).unwrap();
    drop(mesh);
    let body = world
        .add_hull(&cube.hull_body().unwrap(), Pose::at([0.25, 0.25, 0.1]))
        .unwrap();
    for _ in 0..480 {
        world.step().unwrap();
    }
    let z = world.pose(body).unwrap().position[2];
    assert!((z - 0.07).abs() < 0.003, "the cube ends at z = {z}");
    // Bad meshes are refused when the tree is built.
    let nan = [[0.0, 0.0, 0.0], [1.0, 0.0, f64::NAN], [0.0, 1.0, 0.0]];
    assert!(StaticMesh::new(&nan, &[[0, 1, 2]]).is_err());
    assert!(StaticMesh::new(&p.vertices, &[[0, 1, 7]]).is_err());
    assert!(StaticMesh::new(&p.vertices, &[]).is_err());
    assert!(Ground::new(TriMesh {
        vertices: nan.to_vec(),
        triangles: vec![[0, 1, 2]],
    })
    .is_err());
}

/// The points of `mesh` sampled on every triangle (barycentric steps of a
/// quarter, corners included): a denser cloud than its vertices, as a
/// depth camera's is.
fn sampled(mesh: &TriMesh) -> Vec<[f64; 3]> {
    let mut points = Vec::new();
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|k| mesh.vertices[k as usize]);
        for i in 0..=4 {
            for j in 0..=4 - i {
                let (u, v) = (i as f64 / 4.0, j as f64 / 4.0);
                points.push([0, 1, 2].map(|k| a[k] + u * (b[k] - a[k]) + v * (c[k] - a[k])));
            }
        }
    }
    points
}

#[test]
fn a_point_cloud_of_the_scanned_site_makes_a_ground_like_its_mesh() {
    use drystack::env::ground::{ground_heights, height_field, level, Ground};
    let Some(dir) = fixtures_dir().map(|d| d.join("scanned")) else {
        return;
    };
    let scan = drystack::rock::read_surface(dir.join("landscape_a.ply"), Units::M).unwrap();
    let (laid, _) = level(&scan, [0.0, 0.0]);
    let site = Site::for_stones(1.7, 0.8, 0.44, 48).unwrap();
    let truth = ground_heights(&laid, &site);
    // The dense cloud at 10 mm, and the scan's own vertices (about 20 mm
    // apart) at 20 mm: the height map is within a few mm of the mesh's but
    // at the cliffs, where a cell's highest point stands over lower ground.
    for (points, cell, cover, mean_mm, p95_mm) in [
        (sampled(&laid), 0.01, 1.0, 4.0, 10.0),
        (laid.vertices.clone(), 0.02, 0.98, 10.0, 25.0),
    ] {
        let field = height_field(&points, cell).unwrap();
        let heights = ground_heights(&field, &site);
        let mut both: Vec<f64> = truth
            .iter()
            .zip(&heights)
            .filter(|(t, h)| **t > 0.0 && **h > 0.0)
            .map(|(t, h)| (t - h).abs())
            .collect();
        let covered = truth.iter().filter(|t| **t > 0.0).count();
        assert!(
            both.len() as f64 >= cover * covered as f64,
            "{} of {covered} pixels",
            both.len()
        );
        let mean = both.iter().sum::<f64>() / both.len() as f64;
        both.sort_by(f64::total_cmp);
        let p95 = both[both.len() * 95 / 100];
        assert!(
            mean < mean_mm / 1000.0 && p95 < p95_mm / 1000.0,
            "{cell} m cells: mean {mean} m, 95th percentile {p95} m"
        );
    }
    // A stone lands on the cloud's ground where it lands on the mesh's.
    let cube = Rock::from_mesh("cube", TriMesh::cuboid([0.03; 3]), 2700.0, 0.6).unwrap();
    let rest = |mesh: TriMesh| {
        let mut scene = Scene::new(EnvConfig {
            site,
            ground: Some(Ground::new(mesh).unwrap()),
            ..EnvConfig::default()
        });
        scene.settle_rock(&cube, Pose::at([0.5, 0.4, 0.6])).unwrap()
    };
    let (on_mesh, on_cloud) = (
        rest(laid.clone()),
        rest(height_field(&sampled(&laid), 0.01).unwrap()),
    );
    assert!(on_mesh.position[2] > 0.1, "{on_mesh:?}");
    assert!(
        on_mesh.distance_to(&on_cloud) < 0.01,
        "mesh {on_mesh:?}, cloud {on_cloud:?}"
    );
}

#[test]
fn a_scene_on_a_scanned_ground_refuses_a_rock_inside_it_and_names_the_depth() {
    use drystack::env::ground::Ground;
    use drystack::plan::SceneError;
    let cube = Rock::from_mesh("cube", TriMesh::cuboid([0.02; 3]), 2700.0, 0.6).unwrap();
    let scene = |ground: TriMesh| {
        Scene::new(EnvConfig {
            ground: Some(Ground::new(ground).unwrap()),
            ..EnvConfig::default()
        })
    };
    let depth_of = |e: SceneError| match e {
        SceneError::BelowGround { rock, depth, .. } => {
            assert_eq!(rock, 0);
            depth
        }
        other => panic!("{other:?}"),
    };
    // On the 50 mm platform: resting on it is fine; 30 mm into it is not,
    // though the cube stays above z = 0.
    let mut on = scene(platform());
    on.add_rock(&cube, Pose::at([0.25, 0.25, 0.07])).unwrap();
    let mut into = scene(platform());
    let depth = depth_of(
        into.add_rock(&cube, Pose::at([0.25, 0.25, 0.04]))
            .unwrap_err(),
    );
    assert!((depth - 0.03).abs() < 1e-6, "{depth}");
    assert_eq!(into.rocks().len(), 0);
    // A ridge 20 mm wide pokes 20 mm into a slab whose corners are all
    // beyond it: the contact between the surface and the piece finds it.
    let ridge = TriMesh {
        vertices: vec![
            [0.24, 0.1, 0.0],
            [0.25, 0.1, 0.05],
            [0.26, 0.1, 0.0],
            [0.24, 0.4, 0.0],
            [0.25, 0.4, 0.05],
            [0.26, 0.4, 0.0],
        ],
        triangles: vec![[0, 4, 1], [0, 3, 4], [1, 5, 2], [1, 4, 5]],
    };
    let slab = Rock::from_mesh("slab", TriMesh::cuboid([0.1, 0.05, 0.01]), 2700.0, 0.6).unwrap();
    let depth = depth_of(
        scene(ridge.clone())
            .add_rock(&slab, Pose::at([0.25, 0.25, 0.04]))
            .unwrap_err(),
    );
    assert!((depth - 0.02).abs() < 2e-3, "{depth}");
    scene(ridge)
        .add_rock(&slab, Pose::at([0.25, 0.25, 0.061]))
        .unwrap();
    // The data's landscape: a stone settled on it is taken at its rest, and
    // refused 50 mm lower.
    let Some(dir) = fixtures_dir().map(|d| d.join("scanned")) else {
        return;
    };
    let scan = drystack::rock::read_surface(dir.join("landscape_a.ply"), Units::M).unwrap();
    let (laid, _) = drystack::env::ground::level(&scan, [0.0, 0.0]);
    let site = Site::for_stones(1.7, 0.8, 0.44, 48).unwrap();
    let config = EnvConfig {
        site,
        ground: Some(Ground::new(laid).unwrap()),
        ..EnvConfig::default()
    };
    let stone = Rock::from_scan(dir.join("stone_0.ply"), &ScanOptions::default()).unwrap();
    let rest = Scene::new(config.clone())
        .settle_rock(&stone, Pose::at([0.5, 0.4, 0.7]))
        .unwrap();
    assert!(rest.position[2] > 0.15, "{rest:?}");
    Scene::new(config.clone()).add_rock(&stone, rest).unwrap();
    let mut lower = rest;
    lower.position[2] -= 0.05;
    let depth = depth_of(Scene::new(config).add_rock(&stone, lower).unwrap_err());
    assert!(depth > 0.04 && depth < 0.06, "{depth}");
}

#[test]
fn a_wall_under_placement_error_places_each_stone_with_a_draw_and_repeats_with_its_seed() {
    use drystack::env::PlacementNoise;
    let stones: Vec<Rock> = (0..3)
        .map(|k| {
            drystack::rock::RockSet::standard()
                .get(4960 + 7 * k)
                .unwrap()
                .clone()
        })
        .collect();
    let build = |noise: PlacementNoise, seed: u64| {
        let mut scene = Scene::new(EnvConfig {
            placement_noise: noise,
            ..EnvConfig::default()
        });
        scene.set_goal(0.15, 0.1, 0.35, 0.4).unwrap();
        let options = WallOptions {
            faces: 1,
            planner: LookaheadConfig {
                candidates: 1,
                yaws: 2,
                ..WallOptions::default().planner
            },
            seed,
            ..WallOptions::default()
        };
        let built = build_wall(&mut scene, &stones, &options, |_| {}).unwrap();
        let poses: Vec<_> = scene.rocks().map(|(_, p)| p).collect();
        (built, poses)
    };
    let noise = PlacementNoise::parse("8mm,3deg").unwrap();
    let (a, pa) = build(noise, 3);
    let (b, pb) = build(noise, 3);
    assert_eq!(pa, pb, "the same seed builds the same wall");
    let errors: Vec<_> = a.iter().map(|s| s.placement_error.unwrap()).collect();
    assert_eq!(
        errors,
        b.iter()
            .map(|s| s.placement_error.unwrap())
            .collect::<Vec<_>>()
    );
    assert!(errors.iter().all(|e| e.dx.abs() < 0.05 && e.dx != 0.0));
    let (c, _) = build(noise, 4);
    assert_ne!(c[0].placement_error, a[0].placement_error);
    // Placed with an error, a stone lands away from its exact placing pose.
    let (exact, _) = build(PlacementNoise::NONE, 3);
    assert!(exact.iter().all(|s| s.placement_error.is_none()));
    assert!(a.iter().all(|s| s.position_error.is_some() && s.iou > 0.0));
}

/// The data scans as a pile on a site of their scale: the planner takes each
/// stone once, in an order of its own, and the wall it builds stands in one
/// connected group; the same seed builds it again bit for bit.
#[test]
fn a_pile_is_placed_each_stone_once_in_an_order_the_planner_chooses() {
    let Some(dir) = fixtures_dir().map(|d| d.join("scanned")) else {
        return;
    };
    let names = [
        "stone_0.ply",
        "stone_E34_mm.ply",
        "slab_A0_mm.ply",
        "stone_0.ply",
    ];
    let pile: Vec<Rock> = names
        .iter()
        .map(|n| Rock::from_scan(dir.join(n), &ScanOptions::default()).unwrap())
        .collect();
    let site = Site::for_stones(1.2, 0.6, stone_size(&pile), 32).unwrap();
    let goal = drystack::plan::wall::pile_goal(&pile, &site, 0.25);
    // As deep as the stones' median middle extent, as long as their boxes' volume needs.
    assert!(
        goal[0] >= 0.06 && goal[2] > goal[0] && goal[3] > goal[1],
        "{goal:?}"
    );
    let boxes: f64 = pile.iter().map(|r| r.obb().volume()).sum();
    let held = (goal[2] - goal[0]) * (goal[3] - goal[1]) * 0.25;
    assert!(
        (held - boxes).abs() < 1e-9 * boxes.max(1.0),
        "{held} against {boxes}"
    );
    let options = WallOptions {
        faces: 2,
        planner: LookaheadConfig {
            candidates: 2,
            yaws: 2,
            ..WallOptions::default().planner
        },
        keep: 2,
        ..WallOptions::default()
    };
    let build = || {
        let mut scene = Scene::new(EnvConfig {
            site,
            ..EnvConfig::default()
        });
        scene.set_goal(goal[0], goal[1], goal[2], goal[3]).unwrap();
        let built = drystack::plan::build_pile(&mut scene, &pile, &options, |_| {}).unwrap();
        (built, scene)
    };
    let (built, scene) = build();
    let mut order: Vec<usize> = built.iter().map(|s| s.pile_index.unwrap()).collect();
    for (s, k) in built.iter().zip(&order) {
        assert_eq!(s.name, pile[*k].name);
        assert!(s.face.is_some_and(|f| f < 2), "{s:?}");
        // The plan simulated the kept forms only: 2 forms × 2 yaws × at most 2 proposals.
        assert!(s.proposals <= 8, "{s:?}");
    }
    order.sort_unstable();
    assert_eq!(order, vec![0, 1, 2, 3], "each stone once");
    let (touching, largest) = drystack::plan::wall::contact_groups(&scene, 0);
    assert!(
        touching >= 3 && largest >= 3,
        "{touching} touching, {largest} in the largest group"
    );
    assert!(scene.iou().unwrap() > 0.05);
    let (again, _) = build();
    let rests = |b: &[drystack::plan::WallStone]| {
        b.iter().map(|s| (s.pile_index, s.rest)).collect::<Vec<_>>()
    };
    assert_eq!(
        rests(&built),
        rests(&again),
        "the same seed builds the same wall"
    );
}

/// Two rocks apart are not in contact; one resting on another is.
#[test]
fn the_contact_graph_counts_touching_stones_and_their_largest_group() {
    let cube =
        |side: f64| Rock::from_mesh("cube", TriMesh::cuboid([side / 2.0; 3]), 2700.0, 0.6).unwrap();
    let mut scene = Scene::new(EnvConfig::default());
    let at = |x: f64, y: f64, z: f64| Pose {
        position: [x, y, z],
        orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
    };
    scene.add_rock(&cube(0.04), at(0.1, 0.1, 0.02)).unwrap();
    scene.add_rock(&cube(0.04), at(0.3, 0.3, 0.02)).unwrap();
    assert_eq!(drystack::plan::wall::contact_groups(&scene, 0), (0, 1));
    scene.add_rock(&cube(0.04), at(0.1, 0.1, 0.061)).unwrap();
    assert_eq!(scene.contacts(0.005), vec![(0, 2)]);
    assert_eq!(drystack::plan::wall::contact_groups(&scene, 0), (2, 2));
    // Counted from the second rock on, the first is not the wall's.
    assert_eq!(drystack::plan::wall::contact_groups(&scene, 1), (0, 1));
}
