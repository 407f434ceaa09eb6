//! Concave stones: decomposed into convex pieces, so that the physics and
//! the maps see the same hollows. The test stone is `tests/data/pit_stone.ply`
//! (`scripts/pit-stone.py`): a 160 × 160 × 80 mm block with an 80 × 80 mm pit
//! 60 mm deep, in millimetres, 12.5 km from its file's origin.

use drystack::bullet::{PhysicsMode, PlaceSettings, Pose, World};
use drystack::env::observe::{object_map, overhead_map, placing_position, PlacedMesh};
use drystack::env::SPAWN_POSITION;
use drystack::rock::{Decomposition, Rock, ScanOptions, TriMesh};
use std::path::Path;

const PIT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/pit_stone.ply");
/// The pit's floor above the block's bottom, m.
const FLOOR: f64 = 0.02;
/// The block's height, m.
const RIM: f64 = 0.08;
/// Where the block stands, m: the middle of the overhead map.
const SITE: [f64; 2] = [0.25, 0.25];

fn pit_stone(decomposition: Decomposition) -> Rock {
    let opts = ScanOptions {
        decomposition,
        ..ScanOptions::default()
    };
    Rock::from_scan(Path::new(PIT), &opts).unwrap()
}

/// The lowest point of `rock`'s true mesh with its centre of mass at `pose`, m.
fn lowest(rock: &Rock, pose: Pose) -> f64 {
    let placed = PlacedMesh {
        mesh: &rock.mesh,
        com: rock.com,
        pose,
    };
    placed
        .world_vertices()
        .iter()
        .map(|v| v[2])
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_concave_stone_is_split_into_convex_pieces_with_its_own_mass_properties() {
    let hull = pit_stone(Decomposition::NEVER);
    let rock = pit_stone(Decomposition::default());
    assert!(hull.pieces.is_none());
    let p = rock.pieces.as_ref().expect("the pit stone is decomposed");
    // A floor and four walls at least.
    assert!(p.len() >= 5 && p.len() <= 16, "{} pieces", p.len());
    assert!(
        (rock.hull_ratio() - 0.8125).abs() < 1e-6,
        "{}",
        rock.hull_ratio()
    );
    // The pieces follow the stone far closer than its hull (1/0.8125 = 1.23).
    let over = p.volume() / rock.mesh.signed_volume();
    assert!(
        (1.0..1.06).contains(&over),
        "pieces hold {over} of the volume"
    );
    // Mass properties are the true mesh's, whatever the pieces.
    assert_eq!(rock.mass, hull.mass);
    assert_eq!(rock.com, hull.com);
    assert!(
        (rock.mass - 1.664e-3 * 2700.0).abs() < 1e-9,
        "{}",
        rock.mass
    );
    // The same file gives the same pieces.
    assert_eq!(pit_stone(Decomposition::default()).pieces, rock.pieces);
    // Every piece is a closed convex mesh, outward.
    for k in 0..p.len() {
        let start = if k == 0 { 0 } else { p.ends[k - 1] };
        let piece = TriMesh {
            vertices: p.piece(k).to_vec(),
            triangles: p
                .mesh
                .triangles
                .iter()
                .filter(|t| (t[0] as usize) >= start && (t[0] as usize) < p.ends[k])
                .map(|t| t.map(|i| i - start as u32))
                .collect(),
        };
        assert!(piece.is_closed(), "piece {k}");
        assert!(piece.signed_volume() > 0.0, "piece {k}");
        assert!(piece.is_convex(1e-9), "piece {k}");
    }
    // A convex rock stays as it was: no pieces, the same body.
    let cube = Rock::from_mesh("cube", TriMesh::cuboid([0.015; 3]), 2700.0, 0.6).unwrap();
    assert!(cube.pieces.is_none());
    assert!(cube.hull_body().unwrap().piece_ends.is_empty());
}

#[test]
fn a_rock_placed_in_the_pit_rests_on_its_floor_in_both_physics_modes() {
    let rock = pit_stone(Decomposition::default());
    let hull_only = pit_stone(Decomposition::NEVER);
    let cube = Rock::from_mesh("cube", TriMesh::cuboid([0.015; 3]), 2700.0, 0.6).unwrap();
    // The block standing on the ground: its bottom is 0.04 m below its frame.
    let stand = Pose::at([SITE[0], SITE[1], rock.com[2] + 0.04 + 1e-4]);

    // The maps see the pieces: the pit's floor in the middle, the rim around.
    let scene = PlacedMesh::scene(std::slice::from_ref(&rock), &[stand]);
    let overhead = overhead_map(&scene);
    let px = |x: f64, y: f64| {
        let (i, j) = ((x * 256.0) as usize - 1, (y * 256.0) as usize);
        (i, j, overhead[i * 128 + j])
    };
    let (_, _, floor) = px(SITE[0], SITE[1]);
    assert!(
        (floor - FLOOR).abs() < 0.003,
        "the map's pit floor at {floor}"
    );
    let (_, _, rim) = px(SITE[0] + 0.06, SITE[1]);
    assert!((rim - RIM).abs() < 0.003, "the map's rim at {rim}");
    // The placing formula puts the cube on the floor, well inside the pit:
    // action (i, j) centres it at (i, j)·p + 0.0625 m.
    let a = ((SITE[0] - 0.0625) * 256.0) as usize;
    let want = placing_position(&overhead, &object_map(cube.shape()), a, a).unwrap();
    assert_eq!(want[..2], SITE);
    assert!(want[2] < FLOOR + 0.02, "placed at {want:?}");

    for mode in [PhysicsMode::Exact, PhysicsMode::Fast] {
        let settle = |stone: &Rock| {
            let mut w = World::new(mode.settings()).unwrap();
            let block = w
                .add_hull(&stone.hull_body().unwrap(), Pose::at(SPAWN_POSITION))
                .unwrap();
            w.place(block, stand, &PlaceSettings::default()).unwrap();
            let small = w
                .add_hull(&cube.hull_body().unwrap(), Pose::at(SPAWN_POSITION))
                .unwrap();
            let placed = w.place(small, Pose::at(want), &PlaceSettings::default());
            (placed.map(|_| ()), w.pose(block).unwrap(), w.pose(small))
        };
        let (placed, block, small) = settle(&rock);
        placed.unwrap();
        let small = small.unwrap();
        // Where the maps said (measured: 0.2 mm apart), and on the floor: the
        // cube's half-side 15 mm up, give or take the two 1 mm collision
        // margins and the pieces' voxels (2.5 mm; measured 3.8 mm in all).
        assert!(
            (small.position[2] - want[2]).abs() < 0.002,
            "{}: the cube rests at {:?}, the maps said {want:?}",
            mode.name(),
            small.position
        );
        assert!(
            (small.position[2] - (FLOOR + 0.015)).abs() < 0.005,
            "{}: the cube rests at {:?}",
            mode.name(),
            small.position
        );
        assert!((small.position[0] - want[0]).abs() < 0.01, "{small:?}");
        // Nothing below the ground, nothing sunk into the floor.
        assert!(lowest(&rock, block) > -0.002, "{}", lowest(&rock, block));
        assert!(lowest(&cube, small) > FLOOR - 0.002, "{small:?}");

        // Simulated as its hull, the stone has no pit: the cube placed where
        // the map sees the floor starts inside the hull and is thrown out (up,
        // or down through the ground, as a user saw it).
        let (placed, _, small) = settle(&hull_only);
        if let (Ok(()), Ok(small)) = (placed, small) {
            assert!(
                (small.position[2] - (FLOOR + 0.015)).abs() > 0.01,
                "{}: as a hull the cube stayed at {:?}",
                mode.name(),
                small.position
            );
        }
    }
}
