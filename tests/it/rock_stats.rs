//! Shape statistics of generated rocks against the original's rocks and the
//! SPEC table (500 rocks per irregularity).

use crate::common::*;
use drystack::rock::{Rock, RockParams, ShapeStats};

fn means(stats: &[ShapeStats]) -> [f64; 4] {
    let n = stats.len() as f64;
    [
        stats.iter().map(|s| s.vertices as f64).sum::<f64>() / n,
        stats.iter().map(|s| s.rectangularity).sum::<f64>() / n,
        stats.iter().map(|s| s.aspect).sum::<f64>() / n,
        stats.iter().map(|s| s.largest_extent).sum::<f64>() / n,
    ]
}

fn generated(s: f64) -> Vec<Rock> {
    (0..500)
        .map(|i| Rock::generate(format!("{i}"), &RockParams::thesis(s, 7000 + i)).unwrap())
        .collect()
}

fn shipped(group: u32) -> Option<Vec<Rock>> {
    let dir = fixtures_dir()?.join("rocks");
    Some(
        (0..500)
            .map(|i| Rock::from_urdf(dir.join(format!("{group}_{i:03}.urdf")), true).unwrap())
            .collect(),
    )
}

/// The SPEC table's means: vertices, rectangularity, aspect, largest extent (m).
const SPEC: [(u32, [f64; 4]); 2] = [
    (50, [45.0, 0.439, 1.84, 0.118]),
    (100, [44.9, 0.449, 1.82, 0.116]),
];
/// The bounds on those means.
const BOUNDS: [f64; 4] = [3.0, 0.02, 0.1, 0.003];

fn within(a: [f64; 4], b: [f64; 4]) -> bool {
    (0..4).all(|k| (a[k] - b[k]).abs() <= BOUNDS[k])
}

#[test]
fn trimesh_style_measure_of_the_original_rocks_reproduces_the_spec_table() {
    for (group, spec) in SPEC {
        let Some(rocks) = shipped(group) else { return };
        let m = means(&rocks.iter().map(Rock::reference_stats).collect::<Vec<_>>());
        assert!(within(m, spec), "group {group}: {m:?} vs SPEC {spec:?}");
    }
}

#[test]
fn generated_rocks_match_the_original_rocks_measured_the_same_way() {
    for (group, _) in SPEC {
        let Some(rocks) = shipped(group) else { return };
        let theirs = means(&rocks.iter().map(Rock::stats).collect::<Vec<_>>());
        let mine_rocks = generated(f64::from(group) / 100.0);
        let mine = means(&mine_rocks.iter().map(Rock::stats).collect::<Vec<_>>());
        assert!(
            within(mine, theirs),
            "group {group}: generated {mine:?} vs original {theirs:?}"
        );
        let vol =
            |r: &[Rock]| r.iter().map(|r| r.mesh.signed_volume()).sum::<f64>() / r.len() as f64;
        let (a, b) = (vol(&mine_rocks), vol(&rocks));
        assert!(
            (a - b).abs() < 0.1 * b,
            "group {group}: mean volume {a} vs {b} m³"
        );
    }
}

#[test]
fn generated_rocks_measured_like_the_spec_table_are_within_its_bounds() {
    for (group, spec) in SPEC {
        let r = means(
            &generated(f64::from(group) / 100.0)
                .iter()
                .map(Rock::reference_stats)
                .collect::<Vec<_>>(),
        );
        eprintln!("group {group}: generated {r:?}, SPEC {spec:?}");
        assert!(within(r, spec), "group {group}: {r:?} vs SPEC {spec:?}");
    }
}

/// The raw bytes of round(v·10⁸) as little-endian int64, x then y then z:
/// the key `np.unique` sorted the original's vertices by.
fn numpy_unique_key(v: &[f64; 3]) -> Vec<u8> {
    v.iter()
        .flat_map(|x| ((x * 1e8).round() as i64).to_le_bytes())
        .collect()
}

#[test]
fn original_files_and_generated_rocks_list_vertices_in_the_same_order() {
    let sorted = |r: &Rock| {
        r.mesh
            .vertices
            .windows(2)
            .all(|w| numpy_unique_key(&w[0]) < numpy_unique_key(&w[1]))
    };
    if let Some(rocks) = shipped(75) {
        assert!(rocks.iter().all(sorted), "original's files");
    }
    assert!(generated(0.75).iter().take(50).all(sorted), "generated");
}
