//! `drystack bench ...`: benchmarks that print a table.

use clap::Subcommand;
use drystack::bullet::{HullBody, PhysicsSettings, PlaceSettings, Pose, World};
use drystack::single_drop::SPAWN_POSITION;
use std::time::Instant;

/// PyBullet 3.2.7's mean `stepSimulation` time on a 2-core machine like this
/// one, inside StackEnv episodes with 1, 10 and 30 rocks in the scene
/// (the project's recorded reference, `fixtures/timing.json`), s.
const PYBULLET_STEP_S: [(usize, f64); 3] = [(1, 19.36e-6), (10, 0.3204e-3), (30, 1.346e-3)];

#[derive(Subcommand)]
pub enum BenchCommand {
    /// Mean time of one physics step with 1, 10 and 30 resting rocks, beside PyBullet's.
    Physics {
        /// Steps timed per scene.
        #[arg(long, default_value_t = 300)]
        steps: usize,
        /// Solver iterations (50 = exact mode).
        #[arg(long, default_value_t = 50)]
        solver_iterations: i32,
        /// Print one JSON object on the last line as well.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(cmd: BenchCommand) -> Result<(), String> {
    match cmd {
        BenchCommand::Physics {
            steps,
            solver_iterations,
            json,
        } => physics(steps, solver_iterations, json),
    }
}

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
    }
}

/// Builds a resting pile of `n` rocks by dropping each above the pile at a
/// pseudo-random spot of the 0.5 m square, then lets it settle.
fn resting_pile(n: usize, settings: &PhysicsSettings) -> Result<World, String> {
    let mut world = World::new(settings.clone()).map_err(|e| e.to_string())?;
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ n as u64);
    let place = PlaceSettings::default();
    let mut top: f64 = 0.0;
    for _ in 0..n {
        let rock = bench_rock(&mut rng);
        let body = world
            .add_hull(&rock, Pose::at(SPAWN_POSITION))
            .map_err(|e| e.to_string())?;
        let x = 0.15 + 0.2 * rng.next();
        let y = 0.15 + 0.2 * rng.next();
        let z = top + 0.07;
        world
            .place(body, Pose::at([x, y, z]), &place)
            .map_err(|e| e.to_string())?;
        top = world
            .bodies()
            .iter()
            .map(|&b| world.pose(b).map(|p| p.position[2]).unwrap_or(0.0))
            .fold(0.0, f64::max);
    }
    Ok(world)
}

fn physics(steps: usize, solver_iterations: i32, json: bool) -> Result<(), String> {
    if steps == 0 {
        return Err("--steps must be at least 1".into());
    }
    let settings = PhysicsSettings::with_solver_iterations(solver_iterations);
    println!(
        "drystack bench physics: mean time of one step of a resting pile ({} solver iterations, {} steps each)",
        solver_iterations, steps
    );
    println!(
        "{:>6} {:>14} {:>16} {:>10}",
        "rocks", "drystack", "PyBullet (rec.)", "ratio"
    );
    let mut rows = Vec::new();
    for (n, reference) in PYBULLET_STEP_S {
        let mut world = resting_pile(n, &settings)?;
        // Warm-up: a few steps so contact caches are in their steady state.
        for _ in 0..20 {
            world.step().map_err(|e| e.to_string())?;
        }
        let t0 = Instant::now();
        for _ in 0..steps {
            world.step().map_err(|e| e.to_string())?;
        }
        let mean = t0.elapsed().as_secs_f64() / steps as f64;
        let ratio = mean / reference;
        println!(
            "{:>6} {:>11.1} µs {:>13.1} µs {:>9.2}×",
            n,
            mean * 1e6,
            reference * 1e6,
            ratio
        );
        rows.push(serde_json::json!({"rocks": n, "step_s": mean, "pybullet_step_s": reference, "ratio": ratio}));
    }
    println!("ratio = drystack / PyBullet; below 1 is faster. PyBullet's figures are in-episode means from fixtures/timing.json.");
    if json {
        println!(
            "{}",
            serde_json::json!({ "bench": "physics", "solver_iterations": solver_iterations, "rows": rows })
        );
    }
    Ok(())
}
