//! `drystack render` (and `drystack demo`): one episode, a table of its
//! steps and PNG pictures of each step.

use clap::Args;
use drystack::bullet::PhysicsMode;
use drystack::env::observe::{OBJECT_PIXELS, OVERHEAD_PIXELS};
use drystack::env::{Action, EnvConfig, StackEnv, Step};
use drystack::plan::{Lookahead, LookaheadConfig};
use drystack::policy::PolicyName;
use drystack::render::{map_image, overhead_picture, top_view};
use drystack::rock::RockSet;
use std::path::PathBuf;

/// Arguments of `drystack render`.
#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    /// Episode seed (goal, rocks, actions).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Steps to take (at most the episode length, 30).
    #[arg(long, default_value_t = 10)]
    pub steps: usize,
    /// Rock set: `standard`, `train`, `test` (the held-out standard rocks) or a folder of OBJ + URDF rocks.
    #[arg(long, default_value = "test")]
    pub rocks: String,
    /// Folder for the pictures (created if missing).
    #[arg(long, default_value = "drystack-render")]
    pub out: PathBuf,
    /// Screen pixels per map pixel in the map pictures.
    #[arg(long, default_value_t = 4)]
    pub scale: usize,
    /// The policy that picks the actions: learned, lookahead (the physics-checked planner,
    /// default settings), lookahead-learned (the planner with the shipped network),
    /// lookahead-robust (the planner over sampled placement errors), random,
    /// random-goal, cross-correlation, height, difference.
    #[arg(long, default_value = "random")]
    pub policy: String,
    /// Physics: exact (PyBullet bit for bit) or fast (rigid bodies, the same statistics).
    #[arg(long, default_value = "exact")]
    pub physics: PhysicsMode,
    /// A robot's placement error, POSITION,YAW[,TILT] (8mm,3deg), drawn for every step from the
    /// episode's own stream; exact placing by default.
    #[arg(long, value_parser = crate::planner_args::parse_noise)]
    pub placement_noise: Option<drystack::env::PlacementNoise>,
}

/// The rock set named on the command line.
pub fn rock_set(name: &str) -> Result<RockSet, String> {
    RockSet::named(name).map_err(super::msg)
}

/// Runs the episode, prints its table and writes its pictures.
/// What picks the placements: a policy on the maps, or the planner on the scene.
enum Chooser {
    Policy(Box<dyn drystack::policy::Policy>),
    Planner(Box<Lookahead>),
}

pub fn run(args: &RenderArgs) -> Result<(), String> {
    episode(args).map(|_| ())
}

/// The policy or planner `args` names, seeded. The planner needs the scene,
/// not only the maps: it is not a Policy.
fn chooser_of(args: &RenderArgs) -> Result<Chooser, String> {
    let name = PolicyName::parse(&args.policy).map_err(super::msg)?;
    Ok(match LookaheadConfig::preset(name) {
        Some(preset) => Chooser::Planner(Box::new(
            Lookahead::new(preset, args.seed).map_err(super::msg)?,
        )),
        None => Chooser::Policy(name.make(args.seed).map_err(super::msg)?),
    })
}

/// Step `t`'s row of the table: its action, the rock, where it rests, the
/// metrics, the reward, the physics steps and the rocks in the goal.
fn print_step(t: usize, action: Action, rock: &str, step: &Step) {
    let (i, j) = action.pixel().unwrap_or((0, 0));
    let info = &step.info;
    let rest = info
        .placed_pose
        .or(info.placing_pose)
        .map_or([f64::NAN; 3], |p| p.position);
    println!(
        "{:>3} {:>9} {:>16} {:>8.4} {:>8.4} {:>8.4} {:>7.4} {:>7.4} {:>8.4} {:>11} {:>8}",
        t,
        format!("({i},{j})"),
        rock,
        rest[0],
        rest[1],
        rest[2],
        info.iou,
        info.ad,
        step.reward,
        format!("{}+{}", info.steps_controlled, info.steps_free),
        info.rocks_in_goal
    );
    if let Some(why) = &info.truncation {
        println!("    episode truncated: {why}");
    }
}

/// The episode's first line and the table's header.
fn print_header(args: &RenderArgs, goal: &drystack::env::goal::Goal) {
    println!(
        "episode: seed {}, rocks {}, goal rows {}..{} × columns {}..{}, policy {}, {} physics",
        args.seed, args.rocks, goal.u0, goal.u1, goal.v0, goal.v1, args.policy, args.physics
    );
    println!(
        "{:>3} {:>9} {:>16} {:>26} {:>7} {:>7} {:>8} {:>11} {:>8}",
        "t",
        "action",
        "rock",
        "rests at x, y, z (m)",
        "IoU_t",
        "AD_t",
        "reward",
        "steps c+f",
        "in goal"
    );
}

/// [`run`], returning the last step's IoU_t and AD_t and the steps taken.
pub fn episode(args: &RenderArgs) -> Result<(f64, f64, usize), String> {
    if args.steps == 0 {
        return Err("--steps must be at least 1".into());
    }
    if args.scale == 0 || args.scale > 16 {
        return Err("--scale must be between 1 and 16".into());
    }
    let mut chooser = chooser_of(args)?;
    let config = EnvConfig {
        rocks: rock_set(&args.rocks)?,
        physics: args.physics.settings(),
        placement_noise: args.placement_noise.unwrap_or_default(),
        ..EnvConfig::default()
    };
    let steps = args.steps.min(config.episode_length);
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    let mut env = StackEnv::new(config).map_err(crate::msg)?;
    let (mut obs, _) = env.reset(Some(args.seed)).map_err(crate::msg)?;
    let goal = env.goal();
    print_header(args, &goal);
    let mut written = Vec::new();
    let mut last = (0.0, 0.0, 0);
    let write = |img: drystack::render::Image, name: String, written: &mut Vec<PathBuf>| {
        let path = args.out.join(name);
        img.write_png(&path).map_err(crate::msg)?;
        written.push(path);
        Ok::<(), String>(())
    };
    for t in 1..=steps {
        let rock = env
            .next_rock()
            .map_err(crate::msg)?
            .map(|r| r.name.clone())
            .unwrap_or_default();
        let object: Vec<f64> = obs.object.iter().map(|&x| f64::from(x)).collect();
        write(
            map_image(
                &object,
                OBJECT_PIXELS,
                OBJECT_PIXELS,
                drystack::render::PICTURE_MAX_Z,
                args.scale * 2,
            ),
            format!("{t:02}_object.png"),
            &mut written,
        )?;
        let (action, yaw) = match &mut chooser {
            Chooser::Policy(p) => p.act_with_yaw(&obs).map_err(super::msg)?,
            Chooser::Planner(l) => {
                let plan = l.plan(&env).map_err(super::msg)?;
                env.choose_next(plan.rock).map_err(crate::msg)?;
                (plan.action, plan.yaw)
            }
        };
        let step = env.step_with_yaw(action, yaw).map_err(crate::msg)?;
        print_step(t, action, &rock, &step);
        last = (step.info.iou, step.info.ad, t);
        let overhead: Vec<f64> = step
            .observation
            .overhead
            .iter()
            .map(|&x| f64::from(x))
            .collect();
        write(
            overhead_picture(&overhead, &goal, args.scale),
            format!("{t:02}_overhead.png"),
            &mut written,
        )?;
        let scene = env.scene().map_err(crate::msg)?;
        write(
            top_view(&scene, &goal, OVERHEAD_PIXELS * args.scale),
            format!("{t:02}_top.png"),
            &mut written,
        )?;
        obs = step.observation;
        if step.terminated || step.truncated {
            break;
        }
    }
    println!(
        "wrote {} pictures to {}: NN_object.png (the rock to place, seen from below), \
         NN_overhead.png (elevation after step NN, 0 to 0.125 m, goal outlined), \
         NN_top.png (shaded top view)",
        written.len(),
        args.out.display()
    );
    Ok(last)
}
