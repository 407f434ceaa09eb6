//! `drystack bench physics`: one physics step with 1, 10 and 30 rocks,
//! resting and while a rock is placed, beside PyBullet's recorded steps.

use super::Table;
use drystack::bullet::{HullBody, PhysicsMode, PhysicsSettings, PlaceSettings, Pose, World};
use drystack::env::SPAWN_POSITION;
use drystack::rock::RockSet;
use std::fmt::Write;
use std::path::Path;
use std::time::Instant;

/// PyBullet 3.2.7's mean `stepSimulation` time on a 2-core machine like this
/// one, inside StackEnv episodes with 1, 10 and 30 rocks in the scene
/// (the project's recorded reference, `fixtures/timing.json`), s.
const PYBULLET_STEP_S: [(usize, f64); 3] = [(1, 19.36e-6), (10, 0.3204e-3), (30, 1.346e-3)];

/// Scenes built per run.
const SCENES: u64 = 4;

/// A small deterministic generator for bench shapes (xorshift64*).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A rock-sized convex point cloud: 45 points on a jittered ellipsoid with
/// semi-axes about 6 × 4 × 2.5 cm, rounded to single precision like OBJ input.
fn bench_rock(rng: &mut Rng) -> HullBody {
    let axes = [0.06, 0.04, 0.025].map(|a| a * (0.8 + 0.4 * rng.next()));
    let mut points = Vec::new();
    let mut sum = [0.0; 3];
    for _ in 0..45 {
        let u = 2.0 * rng.next() - 1.0;
        let t = std::f64::consts::TAU * rng.next();
        let r = (1.0 - u * u).sqrt();
        let s = 0.85 + 0.15 * rng.next();
        let p = [r * t.cos(), r * t.sin(), u]
            .iter()
            .zip(axes)
            .map(|(c, a)| f64::from((c * a * s) as f32))
            .collect::<Vec<_>>();
        for k in 0..3 {
            sum[k] += p[k] / 45.0;
        }
        points.push([p[0], p[1], p[2]]);
    }
    let volume = 4.0 / 3.0 * std::f64::consts::PI * axes[0] * axes[1] * axes[2] * 0.8;
    HullBody {
        points,
        mass: 2400.0 * volume,
        com: sum,
        friction: 0.6,
        piece_ends: Vec::new(),
    }
}

/// Every URDF rock of `dir`, sorted by name, as physics bodies.
fn load_rocks(dir: &Path) -> Result<Vec<HullBody>, String> {
    let set = RockSet::from_dir(dir).map_err(crate::msg)?;
    (0..set.len())
        .map(|k| {
            let rock = set.get(k).map_err(crate::msg)?;
            rock.hull_body().map_err(|e| format!("{}: {e}", rock.name))
        })
        .collect()
}

/// Step times of one scene build: `placing[n]` holds the time of every step
/// taken while the n-th rock was placed (n rocks in the scene), `resting[n]`
/// the mean of `resting_steps` steps of the resting n-rock scene, s.
struct SceneTimes {
    placing: Vec<Vec<f64>>,
    resting: Vec<Option<f64>>,
}

/// Builds a scene of up to `n_max` rocks the way a random policy spreads
/// them: each is released above whatever lies within 10 cm of a pseudo-random
/// spot of the 0.375 m square of placements. After the rock counts in
/// `resting_at`, the resting scene is stepped `resting_steps` more times.
fn build_scene(
    seed: u64,
    n_max: usize,
    resting_at: &[usize],
    resting_steps: usize,
    settings: &PhysicsSettings,
    pool: Option<&[HullBody]>,
) -> Result<SceneTimes, String> {
    let err = crate::msg;
    let mut world = World::new(settings.clone()).map_err(err)?;
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ seed.wrapping_mul(0x1000_0000_01B3));
    let place = PlaceSettings::default();
    let mut times = SceneTimes {
        placing: vec![Vec::new(); n_max + 1],
        resting: vec![None; n_max + 1],
    };
    for n in 1..=n_max {
        let rock = match pool {
            Some(p) => p[(rng.next() * p.len() as f64) as usize % p.len()].clone(),
            None => bench_rock(&mut rng),
        };
        let body = world
            .add_hull(&rock, Pose::at(SPAWN_POSITION))
            .map_err(err)?;
        let x = 0.0625 + 0.375 * rng.next();
        let y = 0.0625 + 0.375 * rng.next();
        let mut top: f64 = 0.0;
        for &b in world.bodies() {
            if b == body {
                continue;
            }
            let p = world.pose(b).map_err(err)?.position;
            if (p[0] - x).hypot(p[1] - y) < 0.1 {
                top = top.max(p[2] + 0.03);
            }
        }
        // The observer runs after each step, so consecutive calls bracket one
        // step plus the procedure's own contact and speed checks.
        let mut last = Instant::now();
        let samples = &mut times.placing[n];
        world
            .place_observed(body, Pose::at([x, y, top + 0.05]), &place, |_, _| {
                let now = Instant::now();
                samples.push((now - last).as_secs_f64());
                last = now;
            })
            .map_err(err)?;
        if resting_at.contains(&n) {
            for _ in 0..10 {
                world.step().map_err(err)?;
            }
            let t0 = Instant::now();
            for _ in 0..resting_steps {
                world.step().map_err(err)?;
            }
            times.resting[n] = Some(t0.elapsed().as_secs_f64() / resting_steps as f64);
        }
    }
    Ok(times)
}

/// One row of the table: a rock count.
#[derive(serde::Serialize)]
struct Row {
    rocks: usize,
    resting_step_s: f64,
    placing_step_s: f64,
    placing_steps_timed: usize,
    pybullet_step_s: f64,
    ratio: f64,
}

/// What `bench physics` measures.
#[derive(serde::Serialize)]
struct PhysicsBench {
    bench: &'static str,
    physics: &'static str,
    solver_iterations: i32,
    scenes: u64,
    resting_steps: usize,
    rows: Vec<Row>,
}

/// Runs `bench physics` and prints its table (and JSON line).
pub fn run(
    steps: usize,
    mode: PhysicsMode,
    solver_iterations: Option<i32>,
    rocks: Option<&Path>,
    json: bool,
) -> Result<(), String> {
    if steps == 0 {
        return Err("--steps must be at least 1".into());
    }
    let settings = mode.settings_with_iterations(solver_iterations);
    let pool = rocks.map(load_rocks).transpose()?;
    println!(
        "drystack bench physics: {SCENES} scenes of up to 30 rocks ({mode} physics, {} solver iterations; rocks: {})",
        settings.num_solver_iterations,
        rocks.map_or("made in code".to_string(), |p| p.display().to_string())
    );
    let counts: Vec<usize> = PYBULLET_STEP_S.iter().map(|(n, _)| *n).collect();
    let mut placing = vec![Vec::new(); 31];
    let mut resting = vec![Vec::new(); 31];
    for seed in 0..SCENES {
        let t = build_scene(seed, 30, &counts, steps, &settings, pool.as_deref())?;
        for n in 1..=30 {
            placing[n].extend_from_slice(&t.placing[n]);
            if let Some(r) = t.resting[n] {
                resting[n].push(r);
            }
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let rows = PYBULLET_STEP_S
        .iter()
        .map(|&(n, reference)| Row {
            rocks: n,
            resting_step_s: mean(&resting[n]),
            placing_step_s: mean(&placing[n]),
            placing_steps_timed: placing[n].len(),
            pybullet_step_s: reference,
            ratio: mean(&placing[n]) / reference,
        })
        .collect();
    PhysicsBench {
        bench: "physics",
        physics: mode.name(),
        solver_iterations: settings.num_solver_iterations,
        scenes: SCENES,
        resting_steps: steps,
        rows,
    }
    .print(json)
}

impl Table for PhysicsBench {
    fn table(&self) -> String {
        let mut t = format!(
            "{:>6} {:>16} {:>18} {:>18} {:>8}\n",
            "rocks", "resting step", "step in placement", "PyBullet in-ep.", "ratio"
        );
        for r in &self.rows {
            let _ = writeln!(
                t,
                "{:>6} {:>13.1} µs {:>15.1} µs {:>15.1} µs {:>7.2}×",
                r.rocks,
                r.resting_step_s * 1e6,
                r.placing_step_s * 1e6,
                r.pybullet_step_s * 1e6,
                r.ratio
            );
        }
        let _ = writeln!(
            t,
            "resting: mean of {} steps of the settled scene, averaged over scenes; in placement: every step while the\n\
             n-th rock is placed. ratio = in placement / PyBullet (below 1 is faster). PyBullet: mean stepSimulation time\n\
             in StackEnv episodes with n rocks in the scene, random policy (fixtures/timing.json). Scenes differ, so\n\
             the ratio is indicative; `--rocks DIR` with the original's rocks brings the shapes closer.",
            self.resting_steps
        );
        t
    }
}
