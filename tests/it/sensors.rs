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

/// A real site scan (IBOIS's `landscape_a.ply`, in the scanner's frame) as
/// a depth camera's cloud: its vertices, moved so that the map's corner is
/// the scan's (x, y) minimum and the ground (z = 0) its lowest point. The
/// elevation map holds the scanned surface in the documented frame (rows
/// along x, cell (i, j) over [i·p, (i+1)·p) × [j·p, (j+1)·p)), and the fill
/// rules do what the docs say, flooding included.
#[test]
fn a_scanned_site_s_cloud_gives_its_surface_in_the_documented_frame() {
    let Some(dir) = crate::common::fixtures_dir() else {
        return;
    };
    let (mesh, _) = drystack::rock::read_mesh(dir.join("scanned/landscape_a.ply")).unwrap();
    let (lo, hi) = mesh.bounds();
    let cloud: Vec<[f64; 3]> = mesh
        .vertices
        .iter()
        .map(|v| [v[0] - lo[0], v[1] - lo[1], v[2] - lo[2]])
        .collect();
    let p = 0.02;
    let (rows, cols) = (
        ((hi[0] - lo[0]) / p).ceil() as usize,
        ((hi[1] - lo[1]) / p).ceil() as usize,
    );
    assert_eq!((rows, cols), (83, 37));
    let map = elevation_map(&cloud, [0.0, 0.0], p, rows, cols, EmptyCells::FillLowest).unwrap();
    // The scanned surface itself, at each cell's centre.
    let grid = drystack::env::observe::Grid {
        origin: [0.0, 0.0],
        pixel: p,
        rows,
        cols,
        offset: [0.5, 0.5],
    };
    let surface = rasterize(&cloud, &mesh.triangles, &grid, Surface::Top);
    let errors = |flip: bool| -> Vec<f64> {
        let mut e: Vec<f64> = (0..rows * cols)
            .filter_map(|k| {
                let (i, j) = (k / cols, k % cols);
                let s = surface[k].filter(|&z| z < 0.375)?;
                let m = if flip {
                    map[(rows - 1 - i) * cols + j]
                } else {
                    map[k]
                };
                Some((m - s).abs())
            })
            .collect();
        e.sort_by(f64::total_cmp);
        e
    };
    let (e, flipped) = (errors(false), errors(true));
    let q = |e: &[f64], f: f64| e[((e.len() - 1) as f64 * f) as usize];
    eprintln!(
        "MEASURE {} cells: median {:.4} m, 90 % {:.4} m; x flipped: median {:.4} m",
        e.len(),
        q(&e, 0.5),
        q(&e, 0.9),
        q(&flipped, 0.5)
    );
    assert!(e.len() > rows * cols / 2);
    // The site rises 0.46 m; the map follows its surface to a few mm
    // (measured: median 3.6 mm, 90 % 19 mm; flipped along x, median 31 mm).
    assert!(q(&e, 0.5) < 0.01 && q(&e, 0.9) < 0.03, "{}", q(&e, 0.5));
    assert!(q(&flipped, 0.5) > 3.0 * q(&e, 0.5));
    // Heights above 0.375 m are clipped.
    assert_eq!(map.iter().copied().fold(0.0, f64::max), 0.375);

    // Only the stones (points 5 cm above the ground): `Ground` leaves the
    // rest at 0, `FillLowest` floods every cell that the data reaches,
    // which here is all of them.
    let stones: Vec<[f64; 3]> = cloud.iter().copied().filter(|v| v[2] > 0.05).collect();
    let count = |m: &[f64]| m.iter().filter(|&&z| z > 0.005).count();
    let ground = elevation_map(&stones, [0.0, 0.0], p, rows, cols, EmptyCells::Ground).unwrap();
    let flooded =
        elevation_map(&stones, [0.0, 0.0], p, rows, cols, EmptyCells::FillLowest).unwrap();
    eprintln!(
        "MEASURE stones only: {} of {} cells above 5 mm (Ground), {} (FillLowest)",
        count(&ground),
        rows * cols,
        count(&flooded)
    );
    let holding: std::collections::BTreeSet<(usize, usize)> = stones
        .iter()
        .map(|v| ((v[0] / p) as usize, (v[1] / p) as usize))
        .filter(|&(i, j)| i < rows && j < cols)
        .collect();
    assert_eq!(count(&ground), holding.len());
    assert!(holding.len() < rows * cols);
    assert_eq!(count(&flooded), rows * cols);
}
