//! An object map turned from the map alone (what a controller with only the
//! map can make) against the map made from the turned mesh
//! (`StackEnv::object_map_at`), over the test rocks and eight yaws.

use drystack::env::observe::{object_map_centroid, turn_object_map, COVER_THRESHOLD};
use drystack::env::{EnvConfig, StackEnv};
use drystack::rock::RockSet;

/// Totals over the cases: pixels covered by exactly one of the two maps,
/// pixels the mesh's map covers, the sum of the cases' mean |difference| (m)
/// over the pixels both cover, and the largest difference.
#[derive(Default)]
struct Agreement {
    differ: usize,
    covered: usize,
    mean_sum: f64,
    worst: f64,
    cases: usize,
}

impl Agreement {
    fn add(&mut self, from_map: &[f32], from_mesh: &[f32]) {
        let on = |v: f32| v as f64 > COVER_THRESHOLD;
        let (mut both, mut sum) = (0usize, 0.0);
        for (&a, &b) in from_map.iter().zip(from_mesh) {
            self.covered += on(b) as usize;
            if on(a) != on(b) {
                self.differ += 1;
            } else if on(a) {
                let d = (a - b).abs() as f64;
                both += 1;
                sum += d;
                self.worst = self.worst.max(d);
            }
        }
        self.mean_sum += sum / both.max(1) as f64;
        self.cases += 1;
    }

    fn share(&self) -> f64 {
        self.differ as f64 / self.covered as f64
    }

    fn mean(&self) -> f64 {
        self.mean_sum / self.cases as f64
    }
}

#[test]
fn a_map_turned_from_the_map_is_close_to_the_turned_mesh_map() {
    let mut env = StackEnv::new(EnvConfig {
        episode_length: 12,
        rocks: RockSet::standard().test(),
        ..EnvConfig::default()
    })
    .unwrap();
    env.reset(Some(4)).unwrap();
    let (mut origin, mut centroid, mut com) = Default::default();
    let flat = |m: ndarray::Array2<f32>| m.iter().copied().collect::<Vec<f32>>();
    for offset in 0..12 {
        let base = flat(env.queued_object_map(offset, 0.0).unwrap().unwrap());
        assert_eq!(
            turn_object_map(&base, 0.0, [0.0, 0.0]),
            base,
            "yaw 0 is the map"
        );
        let c = env.queued_rock(offset).unwrap().unwrap().com;
        for k in 1..8 {
            let yaw = std::f64::consts::TAU * k as f64 / 8.0;
            let mesh = flat(env.queued_object_map(offset, yaw).unwrap().unwrap());
            Agreement::add(&mut origin, &turn_object_map(&base, yaw, [0.0, 0.0]), &mesh);
            let about = object_map_centroid(&base);
            Agreement::add(&mut centroid, &turn_object_map(&base, yaw, about), &mesh);
            Agreement::add(&mut com, &turn_object_map(&base, yaw, [c[0], c[1]]), &mesh);
        }
    }
    for (name, a) in [
        ("origin", &origin),
        ("footprint centroid", &centroid),
        ("centre of mass", &com),
    ] {
        eprintln!(
            "turned about the {name}: {} cases, coverage differs on {:.1} % of covered pixels, \
             mean |Δ| {:.2e} m, worst {:.2e} m",
            a.cases,
            100.0 * a.share(),
            a.mean(),
            a.worst
        );
    }
    // About the true centre the map differs by the resampling alone: the
    // edge moves by up to a pixel, heights by the bilinear error.
    assert!(com.share() < 0.08 && com.mean() < 4e-4, "centre of mass");
    // The footprint's centroid, all a map alone gives, is a few mm off
    // the centre of mass of these rocks; still closer than the origin.
    assert!(
        centroid.share() < 0.15 && centroid.mean() < 2.5e-3,
        "centroid"
    );
    assert!(
        centroid.share() < origin.share() && centroid.mean() < origin.mean(),
        "the centroid beats the origin"
    );
}
