//! `drystack bench ...`: benchmarks that print a table.

//!
//! Each subcommand fills one result that renders both its table and, with
//! `--json`, its JSON line ([`Table`]).

mod env;
mod fork;
mod imitate;
mod noise;
mod physics;
mod physics_modes;
mod planner;
mod policy;
mod qnet;
mod rocks;
mod scans;
mod train;

use clap::Subcommand;
use drystack::bullet::PhysicsMode;
use drystack::plan::LookaheadConfig;

/// A bench's result: it prints its table, and its fields are its JSON.
trait Table: serde::Serialize {
    /// The table, as printed.
    fn table(&self) -> String;

    /// Prints the table and, with `json`, the result as one JSON line.
    fn print(&self, json: bool) -> Result<(), String> {
        print!("{}", self.table());
        if json {
            println!("{}", serde_json::to_string(self).map_err(crate::msg)?);
        }
        Ok(())
    }
}

#[derive(Subcommand)]
pub enum BenchCommand {
    /// The environment: observer, environment step, physics share, VecStackEnv throughput.
    Env {
        /// Physics of the environments. With fast, the table ends with the
        /// environment step of both modes side by side (same episodes, one thread).
        #[arg(long, default_value = "exact")]
        physics: PhysicsMode,
        /// Episodes per mode of the side-by-side timing.
        #[arg(long, default_value_t = 4)]
        side_by_side_episodes: usize,
        /// Print one JSON object on the last line as well.
        #[arg(long)]
        json: bool,
    },
    /// The training loop of the cpu preset under each split of the cores:
    /// 1 or 2 collector threads beside a learner on 1 or 2 threads (each
    /// split a `drystack train` child with RAYON_NUM_THREADS set), timed
    /// over the learning rounds only.
    Train {
        /// Updates per split (after a 200-transition warm-up, no demonstrations).
        #[arg(long, default_value_t = 60)]
        updates: u64,
        /// Physics of the collectors.
        #[arg(long, default_value = "exact")]
        physics: PhysicsMode,
        /// Print one JSON object on the last line as well.
        #[arg(long)]
        json: bool,
    },
    /// The cost of learning from labels and of deciding, per network yaw
    /// count and batch size (drystack imitate's update; a greedy decision).
    Imitate {
        /// A label folder (drystack label --out).
        #[arg(long)]
        labels: std::path::PathBuf,
        /// Yaw counts, comma-separated.
        #[arg(long, default_value = "1,8")]
        yaws: String,
        /// Batch sizes, comma-separated.
        #[arg(long, default_value = "16,32")]
        batches: String,
        /// Timed updates per setting.
        #[arg(long, default_value_t = 5)]
        updates: usize,
        /// Print one JSON object on the last line as well.
        #[arg(long)]
        json: bool,
    },
    /// How well a fork of the environment (StackEnv::fork, a world rebuilt from
    /// the resting rocks) predicts a step: cross-correlation's placements, each
    /// tried on a fork and then taken, the two outcomes compared.
    Fork {
        /// Episodes (in parallel).
        #[arg(long, default_value_t = 10)]
        episodes: usize,
        /// Rocks per episode.
        #[arg(long, default_value_t = 30)]
        rocks: usize,
        /// Seed of the first episode.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Print one JSON object on the last line as well.
        #[arg(long)]
        json: bool,
    },
    /// The lookahead planner's quality against its decision time over a grid
    /// of k (proposals per yaw) and n (yaws), on the same held-out episodes,
    /// one episode after another, each decision on all cores. Resumable: a
    /// setting with a result in OUT/planner.json is not run again.
    Planner {
        /// Proposals per yaw, comma-separated.
        #[arg(long, default_value = "1,4,16,64")]
        candidates: String,
        /// Yaws, comma-separated.
        #[arg(long, default_value = "1,4,8")]
        yaws: String,
        /// Rocks placed after each proposal in its simulation.
        #[arg(long, default_value_t = LookaheadConfig::default().depth)]
        depth: usize,
        /// Rocks of the episode the planner sees, M.
        #[arg(long, default_value_t = LookaheadConfig::default().visible_rocks)]
        visible_rocks: usize,
        /// Weight of IoU_t in the score.
        #[arg(long, default_value_t = LookaheadConfig::default().iou_weight)]
        iou_weight: f64,
        /// Weight of DIoU_t in the score.
        #[arg(long, default_value_t = LookaheadConfig::default().diou_weight)]
        diou_weight: f64,
        /// Weight of AD_t in the score.
        #[arg(long, default_value_t = LookaheadConfig::default().ad_weight)]
        ad_weight: f64,
        /// Physics of the planner's trial placements (default: the episodes'
        /// exact physics). Settings measured in either mode are kept apart.
        #[arg(long)]
        planner_physics: Option<PhysicsMode>,
        /// A robot's placement error in the episodes, POSITION,YAW[,TILT]; exact by default.
        #[arg(long, value_parser = crate::planner_args::parse_noise)]
        placement_noise: Option<drystack::env::PlacementNoise>,
        /// Robust planning's options (each setting's planner).
        #[command(flatten)]
        robust: crate::planner_args::RobustArgs,
        /// Episodes per setting.
        #[arg(long, default_value_t = 10)]
        episodes: usize,
        /// Seed of the first episode.
        #[arg(long, default_value_t = 1000)]
        seed: u64,
        /// Folder of the results (planner.json, planner.md, planner.png).
        #[arg(long, default_value = "runs/planner")]
        out: std::path::PathBuf,
    },
    /// Quality against a robot's placement error: each policy's IoU_30 and AD_30 at each level
    /// on the same held-out episodes, the robust planner paired against lookahead and
    /// cross-correlation (noise.md, noise.png). Resumable: a (level, policy) with a result in
    /// OUT/noise.json is not run again.
    Noise {
        /// Policies, comma-separated.
        #[arg(
            long,
            default_value = "cross-correlation,lookahead,lookahead-robust,lookahead-learned"
        )]
        policies: String,
        /// Placement-error levels, POSITION,YAW[,TILT] separated by `;`.
        #[arg(long, default_value = "0mm,0deg;4mm,2deg;8mm,3deg;16mm,6deg")]
        levels: String,
        /// Episodes per level and policy.
        #[arg(long, default_value_t = 40)]
        episodes: usize,
        /// Seed of the first episode.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Folder of the results (noise.json, noise.md, noise.png, LEVEL/POLICY/steps.csv).
        #[arg(long, default_value = "runs/noise")]
        out: std::path::PathBuf,
    },
    /// The C ABI's cost: the same seeded episodes through drystack_env_step and StackEnv::step.
    Capi {
        /// Episodes (each stepped both ways).
        #[arg(long, default_value_t = 20)]
        episodes: usize,
        /// Rocks per episode.
        #[arg(long, default_value_t = 10)]
        rocks: usize,
        /// Print one JSON object on the last line as well.
        #[arg(long)]
        json: bool,
    },
    /// Decision time of each baseline policy on one core (observations of a 10-rock scene).
    Policy {
        /// Print one JSON object on the last line as well.
        #[arg(long)]
        json: bool,
    },
    /// The Q-network: forward at B = 1 and B = 32 and one double-DQN update at B = 32
    /// (medians after a warm-up), beside the machine's sgemm ceiling.
    Qnet {
        /// Overhead map side, px.
        #[arg(long, default_value_t = 128)]
        hw: usize,
        /// Object map side, px.
        #[arg(long, default_value_t = 32)]
        ow: usize,
        /// Filters of the first U-Net level.
        #[arg(long, default_value_t = 16)]
        f: usize,
        /// Timed repetitions (the forward at B = 1 runs 4× as many).
        #[arg(long, default_value_t = 5)]
        reps: usize,
        /// Device: cpu, or cuda in a build with the `cuda` feature.
        #[arg(long, default_value = "cpu")]
        device: String,
        /// Print one JSON object on the last line as well.
        #[arg(long)]
        json: bool,
    },
    /// Time to generate the standard 5500-rock set, on one thread and on all cores.
    Rocks {
        /// Print one JSON object on the last line as well.
        #[arg(long)]
        json: bool,
    },
    /// Scanned stones: load time, triangles the maps rasterise and a scene
    /// plan's time, each stone as its convex hull and as convex pieces.
    Scans {
        /// Closed scans (PLY, OBJ, STL; units decided from the size).
        #[arg(required = true)]
        files: Vec<std::path::PathBuf>,
        /// Plans per stone and shape (the median is reported).
        #[arg(long, default_value_t = 5)]
        plans: usize,
        /// Print one JSON object on the last line as well.
        #[arg(long)]
        json: bool,
    },
    /// The fast physics mode's changes one at a time against the exact mode,
    /// timed in the same run (random-policy episodes, one thread), with the
    /// single drops' distance from the exact mode's rest poses.
    PhysicsModes {
        /// Episodes per variant.
        #[arg(long, default_value_t = 4)]
        episodes: usize,
        /// Rocks per episode.
        #[arg(long, default_value_t = 30)]
        rocks: usize,
        /// Single drops of held-out rocks per variant.
        #[arg(long, default_value_t = 24)]
        drops: usize,
        /// Only these variants (comma-separated) beside the exact mode.
        #[arg(long)]
        only: Option<String>,
    },
    /// Mean time of one physics step with 1, 10 and 30 resting rocks, beside PyBullet's.
    Physics {
        /// Steps timed per scene.
        #[arg(long, default_value_t = 100)]
        steps: usize,
        /// Solver iterations (default: the mode's own, 50 exact, 20 fast).
        #[arg(long)]
        solver_iterations: Option<i32>,
        /// Physics mode.
        #[arg(long, default_value = "exact")]
        physics: PhysicsMode,
        /// Rocks to pile: a folder of URDF + OBJ rocks (e.g. the original's). Default: rock-like shapes made in code.
        #[arg(long)]
        rocks: Option<std::path::PathBuf>,
        /// Print one JSON object on the last line as well.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(cmd: BenchCommand) -> Result<(), String> {
    match cmd {
        BenchCommand::Rocks { json } => rocks::run(json),
        BenchCommand::Scans { files, plans, json } => scans::run(&files, plans, json),
        BenchCommand::Env {
            physics,
            side_by_side_episodes,
            json,
        } => env::run(physics, side_by_side_episodes, json),
        BenchCommand::Policy { json } => policy::run(json),
        BenchCommand::Train {
            updates,
            physics,
            json,
        } => train::run(updates, physics, json),
        BenchCommand::Fork {
            episodes,
            rocks,
            seed,
            json,
        } => fork::run(episodes, rocks, seed, json),
        c @ BenchCommand::Imitate { .. } => run_imitate(c),
        c @ BenchCommand::Planner { .. } => run_planner(c),
        BenchCommand::Noise {
            policies,
            levels,
            episodes,
            seed,
            out,
        } => noise::run(&noise::NoiseOptions {
            policies: noise::parse_policies(&policies)?,
            levels: noise::parse_levels(&levels)?,
            episodes,
            seed,
            out,
        }),
        BenchCommand::Capi {
            episodes,
            rocks,
            json,
        } => capi(episodes, rocks, json),
        BenchCommand::Qnet {
            hw,
            ow,
            f,
            reps,
            device,
            json,
        } => qnet::run(hw, ow, f, reps, &device, json),
        BenchCommand::PhysicsModes {
            episodes,
            rocks,
            drops,
            only,
        } => physics_modes::run(episodes, rocks, drops, only.as_deref()),
        BenchCommand::Physics {
            steps,
            solver_iterations,
            physics: mode,
            rocks,
            json,
        } => physics::run(steps, mode, solver_iterations, rocks.as_deref(), json),
    }
}

/// `bench imitate`: its arguments parsed, then the bench.
fn run_imitate(cmd: BenchCommand) -> Result<(), String> {
    let BenchCommand::Imitate {
        labels,
        yaws,
        batches,
        updates,
        json,
    } = cmd
    else {
        unreachable!("run_imitate is called with BenchCommand::Imitate")
    };
    let list = |s: &str| -> Result<Vec<usize>, String> {
        s.split(',')
            .map(|x| {
                x.trim()
                    .parse()
                    .map_err(|_| format!("{x:?} is not a count"))
            })
            .collect()
    };
    imitate::run(
        &labels,
        &list(&yaws)?,
        &list(&batches)?,
        updates.max(1),
        json,
    )
}

/// `bench planner`: its arguments parsed, then the bench.
fn run_planner(cmd: BenchCommand) -> Result<(), String> {
    let BenchCommand::Planner {
        candidates,
        yaws,
        depth,
        visible_rocks,
        iou_weight,
        diou_weight,
        ad_weight,
        planner_physics,
        placement_noise,
        robust,
        episodes,
        seed,
        out,
    } = cmd
    else {
        unreachable!("run_planner is called with BenchCommand::Planner")
    };
    let list = |s: &str, what: &str| -> Result<Vec<usize>, String> {
        s.split(',')
            .map(|x| {
                x.trim()
                    .parse::<usize>()
                    .map_err(|_| format!("--{what}: not a list of counts: {s}"))
            })
            .collect()
    };
    planner::run(&planner::PlannerOptions {
        candidates: list(&candidates, "candidates")?,
        yaws: list(&yaws, "yaws")?,
        base: robust.over(LookaheadConfig {
            depth,
            visible_rocks,
            iou_weight,
            diou_weight,
            ad_weight,
            physics: planner_physics,
            ..LookaheadConfig::default()
        }),
        episodes,
        seed,
        placement_noise: placement_noise.unwrap_or_default(),
        out,
    })
}

/// A rayon pool of `threads` threads, for timing at a chosen thread count.
fn pool_of(threads: usize) -> Result<rayon::ThreadPool, String> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|x| x.to_string())
}

/// What `bench capi` measures: seconds per step both ways.
#[derive(serde::Serialize)]
struct CapiBench {
    episodes: usize,
    rocks: usize,
    capi_step_ms: f64,
    rust_step_ms: f64,
    ratio: f64,
    identical: bool,
}

impl Table for CapiBench {
    fn table(&self) -> String {
        format!(
            "drystack_env_step   {:>8.2} ms per step\nStackEnv::step      {:>8.2} ms per step\nratio               {:>8.3}   (results {})\n",
            self.capi_step_ms,
            self.rust_step_ms,
            self.ratio,
            if self.identical { "identical" } else { "DIFFER" }
        )
    }
}

/// `bench capi`: the same seeded episodes through the C ABI and through Rust.
fn capi(episodes: usize, rocks: usize, json: bool) -> Result<(), String> {
    if episodes == 0 || rocks == 0 {
        return Err("--episodes and --rocks must be at least 1".into());
    }
    println!(
        "drystack bench capi: {episodes} episodes of {rocks} rocks, each stepped through both"
    );
    let (c, r, same) = drystack::capi::bench::step_cost(episodes, rocks).map_err(crate::msg)?;
    CapiBench {
        episodes,
        rocks,
        capi_step_ms: c * 1e3,
        rust_step_ms: r * 1e3,
        ratio: c / r,
        identical: same,
    }
    .print(json)
}
