//! Maps from a controller's data: a scanned rock's object map and a point
//! cloud's elevation map give the environment's own maps, and the same
//! decisions.

use drystack::env::observe::{rasterize, Surface, OVERHEAD_GRID, PIXEL_SIZE};
use drystack::env::sensors::{elevation_map, object_map, EmptyCells};
use drystack::env::{EnvConfig, Observation, StackEnv};
use drystack::policy::{Baseline, BaselineKind, Policy};
use ndarray::Array2;

#[test]
fn the_object_map_of_a_mesh_is_the_environments_and_turns_with_the_yaw() {
    let mut env = StackEnv::new(EnvConfig {
        episode_length: 6,
        ..EnvConfig::default()
    })
    .unwrap();
    let (mut obs, _) = env.reset(Some(8)).unwrap();
    let mut cc = Baseline::new(BaselineKind::CrossCorrelation, 0);
    for _ in 0..6 {
        let rock = env.next_rock().unwrap().unwrap().clone();
        let map = object_map(
            &rock.mesh.vertices,
            &rock.mesh.triangles,
            0.0,
            PIXEL_SIZE,
            32,
        )
        .unwrap();
        let mine: Vec<f32> = map.iter().map(|&v| v as f32).collect();
        assert_eq!(
            mine,
            obs.object.iter().copied().collect::<Vec<_>>(),
            "rock {}",
            rock.name
        );
        // A half turn covers as many pixels, give or take the sampling.
        let turned = object_map(
            &rock.mesh.vertices,
            &rock.mesh.triangles,
            std::f64::consts::PI,
            PIXEL_SIZE,
            32,
        )
        .unwrap();
        let covered = |m: &[f64]| m.iter().filter(|&&v| v > 0.0).count() as f64;
        assert!((covered(&turned) / covered(&map) - 1.0).abs() < 0.1);
        // The deepest point does not depend on the yaw.
        let deepest = |m: &[f64]| m.iter().copied().fold(0.0, f64::max);
        assert!((deepest(&turned) - deepest(&map)).abs() < 2e-3);
        obs = env.step(cc.act(&obs).unwrap()).unwrap().observation;
    }
    // Bad arguments are refused.
    let v = [
        [0.0; 3],
        [0.01, 0.0, 0.0],
        [0.0, 0.01, 0.0],
        [0.0, 0.0, 0.01],
    ];
    let t = [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 4]];
    assert!(object_map(&v, &t, 0.0, PIXEL_SIZE, 32).is_err());
    assert!(object_map(&v, &t[..3], f64::NAN, PIXEL_SIZE, 32).is_err());
    assert!(object_map(&v, &t[..3], 0.0, 0.0, 32).is_err());
    assert!(object_map(&v, &t[..3], 0.0, PIXEL_SIZE, 0).is_err());
}

#[test]
fn a_point_cloud_of_the_scene_gives_the_overhead_map_and_the_same_decision() {
    let mut env = StackEnv::new(EnvConfig {
        episode_length: 8,
        ..EnvConfig::default()
    })
    .unwrap();
    let (mut obs, _) = env.reset(Some(12)).unwrap();
    let mut cc = Baseline::new(BaselineKind::CrossCorrelation, 0);
    for _ in 0..7 {
        obs = env.step(cc.act(&obs).unwrap()).unwrap().observation;
    }
    // The scan: every rock's top surface sampled where the camera samples,
    // plus points below it (the sides a scanner also sees), shuffled in.
    let mut points = Vec::new();
    let g = OVERHEAD_GRID;
    for rock in env.scene().unwrap() {
        let top = rasterize(
            &rock.world_vertices(),
            &rock.mesh.triangles,
            &g,
            Surface::Top,
        );
        for (k, z) in top.iter().enumerate() {
            if let Some(z) = z {
                let (i, j) = (k / g.cols, k % g.cols);
                let (x, y) = ((i as f64 + 1.0) * g.pixel, j as f64 * g.pixel);
                points.push([x, y, z - 0.01]);
                points.push([x, y, *z]);
                points.push([x + 0.2 * g.pixel, y + 0.2 * g.pixel, z * 0.5]);
            }
        }
    }
    // The camera's sample (i + 1, j)·p lies in cell i of a grid whose origin is (p/2, −p/2).
    let origin = [0.5 * PIXEL_SIZE, -0.5 * PIXEL_SIZE];
    let map = elevation_map(&points, origin, PIXEL_SIZE, 128, 128, EmptyCells::Ground).unwrap();
    let mine = Array2::from_shape_vec((128, 128), map.iter().map(|&v| v as f32).collect()).unwrap();
    let worst = mine
        .iter()
        .zip(obs.overhead.iter())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-6, "worst difference {worst} m");
    let scanned = Observation {
        overhead: mine,
        ..obs.clone()
    };
    let mut a = Baseline::new(BaselineKind::CrossCorrelation, 0);
    let mut b = Baseline::new(BaselineKind::CrossCorrelation, 0);
    assert_eq!(a.act(&scanned).unwrap(), b.act(&obs).unwrap());
}

#[test]
fn empty_cells_are_ground_or_filled_from_their_lowest_neighbour() {
    // Two points two cells apart: the cell between them is a hole.
    let pts = [
        [0.5, 0.5, 0.2],
        [2.5, 0.5, 0.1],
        [0.5, 9.5, 1.0],
        [-1.0, 0.0, 0.3],
    ];
    let ground = elevation_map(&pts, [0.0, 0.0], 1.0, 3, 3, EmptyCells::Ground).unwrap();
    assert_eq!(ground, vec![0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0]);
    let filled = elevation_map(&pts, [0.0, 0.0], 1.0, 3, 3, EmptyCells::FillLowest).unwrap();
    // Cell (0, 1) touches only (0, 0); the rest fill from (2, 0) and inwards.
    assert_eq!(filled, vec![0.2, 0.2, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]);
    // Heights are clipped to [0, 0.375]; bad arguments are refused.
    let clip = elevation_map(
        &[[0.5, 0.5, 2.0], [1.5, 0.5, -1.0]],
        [0.0, 0.0],
        1.0,
        2,
        1,
        EmptyCells::Ground,
    )
    .unwrap();
    assert_eq!(clip, vec![0.375, 0.0]);
    assert!(elevation_map(
        &[[f64::NAN, 0.0, 0.0]],
        [0.0, 0.0],
        1.0,
        2,
        2,
        EmptyCells::Ground
    )
    .is_err());
    assert!(elevation_map(&pts, [0.0, 0.0], -1.0, 2, 2, EmptyCells::Ground).is_err());
    assert!(elevation_map(&pts, [0.0, 0.0], 1.0, 0, 2, EmptyCells::Ground).is_err());
}
