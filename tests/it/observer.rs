//! The overhead and object maps against the original's (`fixtures/elevation_maps.json`).

use crate::common::*;
use drystack::bullet::Pose;
use drystack::env::observe::{object_map, overhead_map, PlacedMesh};
use drystack::rock::Rock;

/// The placed rocks of a recorded scene and their poses.
fn recorded_scene(scene: &serde_json::Value) -> (Vec<Rock>, Vec<Pose>) {
    let rocks = scene["placed_rocks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| fixture_rock(n.as_str().unwrap()))
        .collect();
    let poses = scene["placed_poses"]
        .as_array()
        .unwrap()
        .iter()
        .map(pose)
        .collect();
    (rocks, poses)
}

#[test]
fn maps_agree_with_the_recorded_scenes() {
    let Some(maps) = load_json("elevation_maps.json") else {
        return;
    };
    for scene in maps["scenes"].as_array().unwrap() {
        let (rocks, poses) = recorded_scene(scene);
        let mine = overhead_map(&PlacedMesh::scene(&rocks, &poses));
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
        let waiting = fixture_rock(name);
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

/// A scene of generated rocks at random poses, some partly off the map.
fn random_scene(seed: u64, n: usize) -> (Vec<Rock>, Vec<Pose>) {
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let rocks: Vec<Rock> = (0..n)
        .map(|k| {
            Rock::generate(
                format!("{k}"),
                &drystack::rock::RockParams::thesis(0.75, seed * 100 + k as u64),
            )
            .unwrap()
        })
        .collect();
    let poses = (0..n).map(|_| random_pose(&mut rng)).collect::<Vec<_>>();
    (rocks, poses)
}

fn random_pose(rng: &mut impl rand::Rng) -> Pose {
    let q = nalgebra::UnitQuaternion::from_euler_angles(
        rng.random_range(-3.0..3.0),
        rng.random_range(-3.0..3.0),
        rng.random_range(-3.0..3.0),
    );
    Pose {
        position: [
            rng.random_range(-0.05..0.55),
            rng.random_range(-0.05..0.55),
            rng.random_range(0.0..0.4),
        ],
        orientation_xyzw: [q.i, q.j, q.k, q.w],
    }
}

#[test]
fn incremental_overhead_map_equals_a_full_redraw_and_the_brute_force_raster() {
    use drystack::env::observe::{rasterize, OverheadRaster, Surface, MAX_Z, OVERHEAD_GRID};
    use rand::SeedableRng;
    let (rocks, mut poses) = random_scene(3, 12);
    let mut raster = OverheadRaster::default();
    let first = raster.map(&PlacedMesh::scene(&rocks, &poses));
    assert_eq!(raster.redrawn(), 12);
    assert_eq!(first, overhead_map(&PlacedMesh::scene(&rocks, &poses)));

    // Brute force: every triangle, every pixel, no scanline, no patches.
    let mut brute = vec![0.0f64; 128 * 128];
    for p in PlacedMesh::scene(&rocks, &poses) {
        let v = p.world_vertices();
        for (cell, z) in brute.iter_mut().zip(rasterize(
            &v,
            &p.mesh.triangles,
            &OVERHEAD_GRID,
            Surface::Top,
        )) {
            if let Some(z) = z {
                *cell = cell.max(z.clamp(0.0, MAX_Z));
            }
        }
    }
    let worst = first
        .iter()
        .zip(&brute)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-12, "incremental vs brute force: {worst} m");
    assert!(first.iter().filter(|&&z| z > 0.0).count() > 1000);

    // Move three rocks; only they are redrawn, and the map is a full redraw's.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    for k in [0, 5, 11] {
        poses[k] = random_pose(&mut rng);
    }
    let second = raster.map(&PlacedMesh::scene(&rocks, &poses));
    assert_eq!(raster.redrawn(), 3);
    assert_eq!(second, overhead_map(&PlacedMesh::scene(&rocks, &poses)));
    assert_ne!(second, first);

    // Fewer rocks than last time, then a new scene after clear().
    let third = raster.map(&PlacedMesh::scene(&rocks[..4], &poses[..4]));
    assert_eq!(raster.redrawn(), 0);
    assert_eq!(
        third,
        overhead_map(&PlacedMesh::scene(&rocks[..4], &poses[..4]))
    );
    raster.clear();
    let (other, other_poses) = random_scene(4, 2);
    assert_eq!(
        raster.map(&PlacedMesh::scene(&other, &other_poses)),
        overhead_map(&PlacedMesh::scene(&other, &other_poses))
    );
}

/// The TinyRenderer emulation reproduces the original's depth images and
/// maps bit for bit, and its cameras are the recorded ones.
#[test]
fn tinyrender_depth_images_equal_the_recorded_ones_on_every_pixel() {
    use drystack::env::tinyrender::{
        reference_object_depth, reference_object_map, reference_overhead_depth,
        reference_overhead_map, ReferenceCamera,
    };
    let Some(maps) = load_json("elevation_maps.json") else {
        return;
    };
    let f32s = |v: &serde_json::Value| -> Vec<f32> {
        v.as_array()
            .unwrap()
            .iter()
            .flat_map(f64s)
            .map(|x| x as f32)
            .collect()
    };
    let cams = &maps["cameras"];
    let mat =
        |v: &serde_json::Value| -> Vec<f32> { f64s(v).into_iter().map(|x| x as f32).collect() };
    let (top, below) = (ReferenceCamera::overhead(), ReferenceCamera::object());
    assert_eq!(top.view.to_vec(), mat(&cams["overhead_view_matrix"]));
    assert_eq!(
        top.projection.to_vec(),
        mat(&cams["overhead_projection_matrix"])
    );
    assert_eq!(below.view.to_vec(), mat(&cams["object_view_matrix"]));
    assert_eq!(
        below.projection.to_vec(),
        mat(&cams["object_projection_matrix"])
    );
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let mut waiting_checked = 0;
    for scene in maps["scenes"].as_array().unwrap() {
        let (rocks, poses) = recorded_scene(scene);
        let placed = PlacedMesh::scene(&rocks, &poses);
        let depth = reference_overhead_depth(&placed);
        let theirs = f32s(&scene["overhead_depth_128x128_float32"]);
        let covered = theirs.iter().filter(|&&d| d < 1.0).count();
        assert!(covered > 300, "the scene shows its rocks ({covered} px)");
        assert_eq!(
            bits(&depth),
            bits(&theirs),
            "after step {}",
            scene["after_step"]
        );
        // The maps are the recorded ones (rounded to 5 decimals there).
        let heights = reference_overhead_map(&placed);
        for (h, r) in heights
            .iter()
            .zip(f64s_flat(&scene["overhead_map_128x128"]))
        {
            assert!((*h as f64 - r).abs() <= 5.1e-6, "{h} vs {r}");
        }
        let Some(name) = scene["waiting_rock"].as_str() else {
            continue;
        };
        let w = fixture_rock(name);
        assert_eq!(
            bits(&reference_object_depth(&w.mesh, w.com)),
            bits(&f32s(&scene["object_depth_32x32_float32"])),
            "object {name}"
        );
        for (h, r) in reference_object_map(&w.mesh, w.com)
            .iter()
            .zip(f64s_flat(&scene["object_map_32x32"]))
        {
            assert!((*h as f64 - r).abs() <= 5.1e-6, "{h} vs {r}");
        }
        waiting_checked += 1;
    }
    assert_eq!(waiting_checked, 2);
}

fn f64s_flat(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().unwrap().iter().flat_map(f64s).collect()
}
