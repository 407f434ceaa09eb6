//! The `drystack` command line.

use clap::{Args, Parser, Subcommand};
use drystack::bullet::{PhysicsMode, PlaceSettings, Pose};
use drystack::rock::{read_obj, read_urdf, Rock};
use drystack::single_drop::drop_on_ground;
use std::path::PathBuf;
use std::process::ExitCode;

mod bench;
mod compare;
mod evaluate;
mod generate;
mod imitate;
mod inspect;
mod label;
mod planner_args;
mod plots;
mod render;
mod train;
mod wall;

#[derive(Parser)]
#[command(
    name = "drystack",
    version,
    about = "Learn and plan dry-stone walls from irregular rocks"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Place one rock on empty ground with the placing procedure and print where it rests.
    Drop(DropArgs),
    /// A short episode on the built-in rocks: its table, and its pictures in ./demo-out.
    Demo,
    /// Run one episode, print a table of its steps and write PNG pictures of each step.
    Render(render::RenderArgs),
    /// Run episodes of baseline policies and print IoU_30 and AD_30 (the thesis's Table 1).
    Evaluate(evaluate::EvaluateArgs),
    /// Compare policies episode by episode from evaluate's steps.csv files (paired differences).
    Compare(compare::CompareArgs),
    /// Generate irregular rocks as OBJ + URDF files, with rocks.csv of their shapes.
    Generate(generate::GenerateArgs),
    /// Train the DQN policy (replay, collectors, checkpoints, learning curve).
    Train(train::TrainArgs),
    /// Label the states of episodes with the planner's choice and every candidate it simulated.
    Label(label::LabelArgs),
    /// Train a network on the planner's labels (imitation, DAgger rounds).
    Imitate(imitate::ImitateArgs),
    /// What the library makes of scans (PLY, OBJ, STL): size, closedness, volume, mass properties.
    Inspect(inspect::InspectArgs),
    /// Plan and place scanned stones one by one on a simulated site: each stone's face,
    /// yaw and rest as a transform of its scan, the wall's IoU and AD, and pictures.
    Wall(wall::WallArgs),
    /// Benchmarks that print a table.
    Bench {
        #[command(subcommand)]
        what: bench::BenchCommand,
    },
}

#[derive(Args)]
struct DropArgs {
    /// The rock's mesh (PLY, OBJ or STL, e.g. a scan), its mass properties computed at
    /// --density; it must be closed.
    #[arg(long, conflicts_with_all = ["urdf", "obj"])]
    mesh: Option<PathBuf>,
    /// Length units of --mesh: m, mm, or auto (metres when the largest extent is 0.01–5,
    /// millimetres when it is 10–5000).
    #[arg(long, requires = "mesh", default_value = "auto", value_parser = inspect::parse_units)]
    units: drystack::rock::Units,
    /// Density of --mesh, kg/m³.
    #[arg(long, requires = "mesh", default_value_t = 2700.0)]
    density: f64,
    /// Split --mesh into convex pieces when its volume is below this fraction of its
    /// convex hull's (0: simulate it as its hull).
    #[arg(long, requires = "mesh", default_value_t = 0.95)]
    decompose_below: f64,
    /// The rock's mesh (OBJ) with its mass properties given by hand: needs --mass and --com.
    #[arg(long, conflicts_with = "urdf", required_unless_present_any = ["urdf", "mesh"])]
    obj: Option<PathBuf>,
    /// A rock in the reference's URDF format (mass, centre of mass, friction and mesh from the file).
    #[arg(long)]
    urdf: Option<PathBuf>,
    /// Mass, kg (with --obj).
    #[arg(long, requires = "obj", allow_hyphen_values = true)]
    mass: Option<f64>,
    /// Centre of mass in the mesh frame, m, as X,Y,Z (with --obj).
    #[arg(long, requires = "obj", value_parser = parse_vec3, allow_hyphen_values = true)]
    com: Option<[f64; 3]>,
    /// x of the centre of mass at the pose reset, m.
    #[arg(long, allow_hyphen_values = true)]
    x: f64,
    /// y of the centre of mass at the pose reset, m.
    #[arg(long, allow_hyphen_values = true)]
    y: f64,
    /// z of the centre of mass, m. Default: the height at which the rock's lowest point touches the ground.
    #[arg(long, allow_hyphen_values = true)]
    z: Option<f64>,
    /// Lateral friction (default 0.6, or the URDF's value).
    #[arg(long, allow_hyphen_values = true)]
    friction: Option<f64>,
    /// Solver iterations (default: the mode's own, 50 exact, 20 fast).
    #[arg(long)]
    solver_iterations: Option<i32>,
    /// Physics: exact (PyBullet bit for bit) or fast (rigid bodies, the same statistics).
    #[arg(long, default_value = "exact")]
    physics: PhysicsMode,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

fn parse_vec3(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected X,Y,Z, got {s:?}"));
    }
    let mut v = [0.0f64; 3];
    for (k, p) in parts.iter().enumerate() {
        v[k] = p.parse().map_err(|_| format!("{p:?} is not a number"))?;
        if !v[k].is_finite() {
            return Err(format!("{p:?} is not finite"));
        }
    }
    Ok(v)
}

fn pose_json(p: &Pose) -> serde_json::Value {
    serde_json::json!({ "position": p.position, "orientation_xyzw": p.orientation_xyzw })
}

/// The checks `drystack_rock_from_mesh` makes, for a mesh whose mass and
/// centre of mass are typed by hand: a closed, outward surface, and the centre
/// of mass inside its bounding box.
fn check_given(rock: &Rock, path: &std::path::Path) -> Result<(), String> {
    let d = rock.mesh.edge_defects();
    if d.total() > 0 {
        return Err(format!(
            "{}: the mesh is not closed ({} boundary edges, {} non-manifold)",
            path.display(),
            d.boundary,
            d.non_manifold
        ));
    }
    let volume = rock.mesh.signed_volume();
    if volume.is_nan() || volume <= 0.0 {
        return Err(format!(
            "{}: the mesh encloses no volume: are its triangles counter-clockwise seen from outside?",
            path.display()
        ));
    }
    if !(rock.mass.is_finite() && rock.mass > 0.0) {
        return Err(format!("--mass must be positive, got {}", rock.mass));
    }
    let (lo, hi) = rock.mesh.bounds();
    if (0..3).any(|k| !(rock.com[k] >= lo[k] && rock.com[k] <= hi[k])) {
        return Err(format!(
            "--com {:?} is outside the mesh's bounding box {lo:?} to {hi:?}",
            rock.com
        ));
    }
    Ok(())
}

fn run_drop(a: DropArgs) -> Result<(), String> {
    let rock = if let Some(mesh) = &a.mesh {
        let opts = drystack::rock::ScanOptions {
            units: a.units,
            density: a.density,
            friction: a.friction.unwrap_or(drystack::rock::ROCK_FRICTION),
            decomposition: drystack::rock::Decomposition {
                below_hull_ratio: a.decompose_below,
                ..Default::default()
            },
        };
        Rock::from_scan(mesh, &opts).map_err(crate::msg)?
    } else if let Some(urdf) = &a.urdf {
        let r = read_urdf(urdf).map_err(crate::msg)?;
        let friction = a.friction.unwrap_or(r.friction);
        Rock::with_mass("drop", r.mesh, r.mass, r.com, friction)
    } else {
        let obj = a
            .obj
            .as_ref()
            .ok_or("give --mesh FILE, --obj FILE or --urdf FILE")?;
        let mesh = read_obj(obj).map_err(crate::msg)?;
        let rock = Rock::with_mass(
            "drop",
            mesh,
            a.mass.ok_or("--obj needs --mass KG")?,
            a.com.ok_or("--obj needs --com X,Y,Z")?,
            a.friction.unwrap_or(0.6),
        );
        check_given(&rock, obj)?;
        rock
    };
    for (name, v) in [("--x", a.x), ("--y", a.y), ("--z", a.z.unwrap_or(0.0))] {
        if !v.is_finite() {
            return Err(format!("{name} must be a finite number, got {v}"));
        }
    }
    let physics = a.physics.settings_with_iterations(a.solver_iterations);
    let r = drop_on_ground(&rock, a.x, a.y, a.z, &physics, &PlaceSettings::default())
        .map_err(crate::msg)?;
    if a.json {
        let v = serde_json::json!({
            "placing_pose": pose_json(&r.placement.requested),
            "pose_after_controlled": pose_json(&r.placement.placed),
            "final_pose": pose_json(&r.final_pose),
            "steps_controlled": r.placement.steps_controlled,
            "steps_free": r.placement.steps_free,
            "final_contacts": r.final_contacts,
        });
        println!("{v}");
    } else {
        let p = r.final_pose;
        println!(
            "placed at  ({:.6}, {:.6}, {:.6}) m",
            r.placement.requested.position[0],
            r.placement.requested.position[1],
            r.placement.requested.position[2]
        );
        println!(
            "rests at   ({:.6}, {:.6}, {:.6}) m, orientation xyzw ({:.6}, {:.6}, {:.6}, {:.6})",
            p.position[0],
            p.position[1],
            p.position[2],
            p.orientation_xyzw[0],
            p.orientation_xyzw[1],
            p.orientation_xyzw[2],
            p.orientation_xyzw[3]
        );
        println!(
            "steps      {} controlled + {} free ({:.2} s simulated), {} contact points",
            r.placement.steps_controlled,
            r.placement.steps_free,
            (r.placement.steps_controlled + r.placement.steps_free) as f64 * physics.time_step,
            r.final_contacts
        );
    }
    Ok(())
}

fn run_demo() -> Result<(), String> {
    println!(
        "drystack {} demo: the same episode of the thesis's environment (held-out standard rocks, \
         exact PyBullet-mode physics, seed 1, 10 rocks) built by the shipped learned policy, \
         by the cross-correlation baseline and by the physics-checked planner\n",
        drystack::VERSION
    );
    let mut rows = Vec::new();
    for policy in ["learned", "cross-correlation", "lookahead"] {
        println!("--- {policy}");
        let r = render::episode(&render::RenderArgs {
            seed: 1,
            steps: 10,
            rocks: "test".into(),
            out: PathBuf::from("demo-out").join(policy),
            scale: 4,
            policy: policy.into(),
            physics: drystack::bullet::PhysicsMode::Exact,
            placement_noise: None,
        })?;
        rows.push((policy, r));
        println!();
    }
    println!(
        "{:<18} {:>6} {:>8} {:>8}",
        "policy", "steps", "IoU_t", "AD_t"
    );
    for (p, (iou, ad, t)) in rows {
        println!("{p:<18} {t:>6} {iou:>8.4} {ad:>8.4}");
    }
    println!("one episode, not a statistic: `drystack evaluate --policy learned,cross-correlation,lookahead` measures 100");
    Ok(())
}

/// An error of the library as the command line prints it: the error and
/// its chain of causes on one line.
pub(crate) fn msg<E: std::error::Error + 'static>(e: E) -> String {
    drystack::report(&e)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // The Q-network's large buffers are reused rather than mapped afresh
    // (see drystack::capi::retain_freed_memory).
    drystack::capi::retain_freed_memory();
    let result = match cli.command {
        Command::Drop(a) => run_drop(a),
        Command::Demo => run_demo(),
        Command::Render(a) => render::run(&a),
        Command::Evaluate(a) => evaluate::run(&a),
        Command::Compare(a) => compare::run(&a),
        Command::Generate(a) => generate::run(a),
        Command::Train(a) => train::run(&a),
        Command::Label(a) => label::run(&a),
        Command::Imitate(a) => imitate::run(&a),
        Command::Inspect(a) => inspect::run(&a),
        Command::Wall(a) => wall::run(&a),
        Command::Bench { what } => bench::run(what),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
