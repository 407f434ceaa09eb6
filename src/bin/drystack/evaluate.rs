//! `drystack evaluate`: run episodes of one or more policies and report
//! IoU_30 and AD_30, as in the thesis's Table 1.

use crate::planner_args::PlannerArgs;
use clap::Args;
use drystack::bullet::PhysicsMode;
use drystack::env::{EnvConfig, StackEnv};
use drystack::plan::{
    evaluate, EpisodeSummary, EvalObserver, EvalOptions, Evaluation, LookaheadConfig, PolicySource,
    Report,
};
use drystack::policy::qnet::{QPolicy, Symmetries};
use drystack::policy::{Policy, PolicyError, PolicyName};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Arguments of `drystack evaluate`.
#[derive(Args, Debug, Clone)]
pub struct EvaluateArgs {
    /// Policies, comma-separated: learned (the shipped network), lookahead (the
    /// physics-checked planner), lookahead-learned (the planner with the shipped network
    /// proposing and valuing), random, random-goal, cross-correlation, height, difference.
    #[arg(
        long,
        default_value = "random,random-goal,cross-correlation",
        conflicts_with = "checkpoint"
    )]
    pub policy: String,
    /// Evaluate the greedy policy of a Q-network saved as safetensors instead.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// A network (learned or --checkpoint) chooses among cross-correlation's K best positions
    /// at each of its yaws instead of over every action.
    #[arg(long)]
    pub among_proposals: Option<usize>,
    /// A network (learned or --checkpoint) scores each action as the mean of its Q over N
    /// images of the scene: 1 (the scene alone), 2 (and the scene turned by π) or 4 (and both
    /// mirror images); a decision costs about N forward passes.
    #[arg(long, default_value_t = 1, value_parser = parse_symmetries)]
    pub symmetries: usize,
    /// Episodes per policy.
    #[arg(long, default_value_t = 100)]
    pub episodes: usize,
    /// Seed of episode 0; episode e uses seed + e for the environment and the policy.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Rock set: `standard`, `train`, `test` (held-out standard rocks) or a folder of OBJ + URDF rocks.
    #[arg(long, default_value = "test")]
    pub rocks: String,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Also print one JSON object per policy, on the last lines.
    #[arg(long)]
    pub json: bool,
    /// The planner's settings (with `--policy lookahead` or `lookahead-learned`).
    #[command(flatten)]
    pub planner: PlannerArgs,
    /// Physics: exact (PyBullet bit for bit) or fast (rigid bodies, the same statistics).
    #[arg(long, default_value = "exact")]
    pub physics: PhysicsMode,
    /// A robot's placement error, POSITION,YAW[,TILT] (8mm,3deg or 0.008,0.052,0.017: σ per
    /// horizontal axis, of the yaw and of a tilt), drawn for every step from the episode's own
    /// stream; no error by default.
    #[arg(long, value_parser = crate::planner_args::parse_noise)]
    pub placement_noise: Option<drystack::env::PlacementNoise>,
    /// Physics settings from a JSON file instead (the fields of
    /// `PhysicsSettings`; those left out keep the exact mode's values).
    #[arg(long, conflicts_with = "physics")]
    pub physics_settings: Option<PathBuf>,
    /// Write steps.csv (per-step IoU_t and AD_t of every episode), iou.png and ad.png (mean IoU_t
    /// and AD_t over the episode, one curve per policy) and final_POLICY.png (episode 0's final
    /// structure) into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// A policy to evaluate: one by name, a network's greedy policy, or a
/// planner (`lookahead` or `lookahead-learned`) with its settings.
enum Candidate {
    Named(PolicyName),
    Network(Box<QPolicy>),
    Planner(PolicyName, LookaheadConfig),
}

impl Candidate {
    fn name(&self) -> String {
        match self {
            Candidate::Named(n) => n.name().to_string(),
            Candidate::Network(q) => q.name().to_string(),
            Candidate::Planner(n, _) => n.name().to_string(),
        }
    }
}

/// `--symmetries`: 1, 2 or 4.
fn parse_symmetries(s: &str) -> Result<usize, String> {
    let n: usize = s.parse().map_err(|_| format!("not a count: {s}"))?;
    Symmetries::from_count(n)
        .map(|_| n)
        .ok_or_else(|| format!("--symmetries takes 1, 2 or 4, not {n}"))
}

/// The images `--symmetries` names (checked by [`parse_symmetries`]).
fn symmetries(args: &EvaluateArgs) -> Symmetries {
    Symmetries::from_count(args.symmetries).unwrap_or_default()
}

/// The policies that `--policy` or `--checkpoint` name.
fn candidates(args: &EvaluateArgs) -> Result<Vec<Candidate>, String> {
    if let Some(path) = &args.checkpoint {
        let q = QPolicy::load(path).map_err(|e| drystack::report(&e))?;
        return Ok(vec![Candidate::Network(Box::new(
            q.among_proposals(args.among_proposals)
                .with_symmetries(symmetries(args)),
        ))]);
    }
    args.policy
        .split(',')
        .map(|p| {
            let name = PolicyName::parse(p.trim()).map_err(|e| drystack::report(&e))?;
            Ok(match name {
                PolicyName::Learned => Candidate::Network(Box::new(
                    QPolicy::learned()
                        .map_err(|e| drystack::report(&e))?
                        .among_proposals(args.among_proposals)
                        .with_symmetries(symmetries(args)),
                )),
                other => match LookaheadConfig::preset(other) {
                    Some(preset) => Candidate::Planner(
                        other,
                        args.planner
                            .config_from(preset)
                            .map_err(|e| drystack::report(&e))?,
                    ),
                    None => Candidate::Named(other),
                },
            })
        })
        .collect()
}

/// What the CLI does while an evaluation runs: the progress bar, and
/// episode 0's final structure drawn into the output folder.
struct Watch<'a> {
    bar: &'a ProgressBar,
    picture: Option<PathBuf>,
    failure: Mutex<Option<String>>,
    /// Where stderr is not a terminal (a log, `nohup`), the bar is hidden,
    /// so each finished episode is a line instead: the policy's name and the
    /// number of episodes.
    lines: Option<(String, usize)>,
    /// Episodes finished so far, in whatever order the threads end them.
    done: AtomicUsize,
}

impl EvalObserver for Watch<'_> {
    fn step(&self) {
        self.bar.inc(1);
    }

    fn episode_end(&self, summary: &EpisodeSummary, env: &StackEnv) {
        if let Some((name, episodes)) = &self.lines {
            let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
            eprintln!(
                "{name}: {done}/{episodes} episodes done (episode {}, seed {}: IoU_t {:.3}, AD_t {:.3})",
                summary.index,
                summary.seed,
                summary.iou.last().copied().unwrap_or(0.0),
                summary.ad.last().copied().unwrap_or(0.0)
            );
        }
        let (Some(path), 0) = (&self.picture, summary.index) else {
            return;
        };
        let drawn = env
            .scene()
            .map_err(|e| drystack::report(&e))
            .and_then(|scene| {
                drystack::render::top_view(&scene, &env.goal(), 512)
                    .write_png(path)
                    .map_err(|e| drystack::report(&e))
            });
        if let Err(e) = drawn {
            *self.failure.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
        }
    }
}

/// One policy's evaluation, with its progress bar and picture.
fn evaluate_one(
    kind: &Candidate,
    config: &EnvConfig,
    args: &EvaluateArgs,
    jobs: usize,
) -> Result<Evaluation, String> {
    let bar = ProgressBar::new((args.episodes * config.episode_length) as u64).with_style(
        ProgressStyle::with_template("{msg:>18} [{bar:30}] {pos}/{len} steps, {eta} left")
            .map_err(crate::msg)?
            .progress_chars("=> "),
    );
    bar.set_message(kind.name());
    let watch = Watch {
        bar: &bar,
        picture: args
            .out
            .as_ref()
            .map(|d| d.join(format!("final_{}.png", kind.name()))),
        failure: Mutex::new(None),
        lines: (!std::io::stderr().is_terminal()).then(|| (kind.name(), args.episodes)),
        done: AtomicUsize::new(0),
    };
    let make = |seed: u64| -> Result<Box<dyn Policy>, PolicyError> {
        match kind {
            Candidate::Named(n) => n.make(seed),
            Candidate::Network(q) => Ok(Box::new((**q).clone())),
            Candidate::Planner(n, _) => Err(PolicyError::Planner(n.name())),
        }
    };
    let source = match kind {
        Candidate::Planner(name, planner) => {
            println!(
                "{name}: trial placements simulated with {} physics",
                planner.physics.unwrap_or(args.physics)
            );
            let value_network = match &args.planner.value_network {
                Some(path) => Some(Box::new(QPolicy::load(path).map_err(super::msg)?)),
                None => None,
            };
            match &args.planner.planner_network {
                Some(path) => PolicySource::NetworkPlanner {
                    name: format!("{name} ({})", path.display()),
                    config: planner.clone(),
                    network: Box::new(QPolicy::load(path).map_err(super::msg)?),
                    value_network,
                },
                None if *name != PolicyName::LookaheadLearned && value_network.is_none() => {
                    PolicySource::Planner {
                        name: name.name().to_string(),
                        config: planner.clone(),
                    }
                }
                None => PolicySource::NetworkPlanner {
                    name: name.name().to_string(),
                    config: planner.clone(),
                    network: Box::new(QPolicy::learned().map_err(super::msg)?),
                    value_network: match value_network {
                        Some(v) => Some(v),
                        None => Some(Box::new(QPolicy::learned_value().map_err(super::msg)?)),
                    },
                },
            }
        }
        _ => PolicySource::Policy {
            name: kind.name(),
            make: &make,
        },
    };
    let opts = EvalOptions {
        episodes: args.episodes,
        seed: args.seed,
        threads: Some(jobs),
    };
    let evaluation = evaluate(config, &source, opts, &watch).map_err(|e| drystack::report(&e))?;
    bar.finish_and_clear();
    if let Some(e) = watch
        .failure
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
    {
        return Err(e);
    }
    Ok(evaluation)
}

/// The decision times, and the planner's predictions, as printed.
fn print_decision_lines(r: &Report) {
    if let Some(d) = &r.decision_s {
        println!(
            "{}: decision time median {:.3} s, 95th percentile {:.3} s, over {} decisions",
            r.policy, d.median, d.p95, d.n
        );
    }
    if let Some(p) = &r.prediction {
        println!(
            "{}: the simulation of each chosen placement against the step taken, over {} steps: rest position {:.2} mm median, {:.2} mm p95, {:.1} mm max; |ΔIoU_t| {:.4} median, {:.4} p95; |ΔAD_t| {:.4} median, {:.4} p95",
            r.policy,
            p.steps,
            p.rest_mm.median,
            p.rest_mm.p95,
            p.rest_mm.max,
            p.iou_abs.median,
            p.iou_abs.p95,
            p.ad_abs.median,
            p.ad_abs.p95
        );
    }
}

/// One line of `--json`: the report and the run's context.
#[derive(serde::Serialize)]
struct JsonLine<'a> {
    #[serde(flatten)]
    report: &'a Report,
    seed: u64,
    rocks: &'a str,
    physics: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    placement_noise: Option<drystack::env::PlacementNoise>,
}

/// Runs the evaluation and prints its table.
pub fn run(args: &EvaluateArgs) -> Result<(), String> {
    if args.episodes == 0 {
        return Err("--episodes must be at least 1".into());
    }
    let kinds = candidates(args)?;
    let config = EnvConfig {
        rocks: super::render::rock_set(&args.rocks)?,
        physics: match &args.physics_settings {
            Some(path) => read_physics(path)?,
            None => args.physics.settings(),
        },
        placement_noise: args.placement_noise.unwrap_or_default(),
        ..EnvConfig::default()
    };
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 {
        return Err("--jobs must be at least 1".into());
    }
    println!(
        "drystack evaluate: {} episodes per policy, seed {}, rocks {} ({} rocks), T = {}, {} physics, {}, {} threads",
        args.episodes,
        args.seed,
        args.rocks,
        config.rocks.len(),
        config.episode_length,
        physics_name(args),
        match args.placement_noise {
            Some(n) if !n.is_none() => format!("placement error σ {n}"),
            _ => "exact placing".to_string(),
        },
        jobs
    );
    let mut csv = format!("{STEPS_HEADER}\n");
    let mut reports = Vec::new();
    let mut curves: Vec<Curves> = Vec::new();
    for kind in &kinds {
        let evaluation = evaluate_one(kind, &config, args, jobs)?;
        let report = evaluation.report();
        print_decision_lines(&report);
        for (e, r) in evaluation.episodes.iter().enumerate() {
            for (t, (i, a)) in r.iou.iter().zip(&r.ad).enumerate() {
                csv.push_str(&format!("{},{},{},{},{}\n", kind.name(), e, t + 1, i, a));
            }
        }
        curves.push((
            kind.name(),
            evaluation.mean_curve(|r| &r.iou, config.episode_length),
            evaluation.mean_curve(|r| &r.ad, config.episode_length),
        ));
        reports.push(report);
    }
    print!("{}", drystack::plan::evaluate::table(&reports));
    println!(
        "peak resident memory {:.0} MB",
        drystack::learn::log::peak_memory_mb()
    );
    if let Some(dir) = &args.out {
        write_outputs(dir, &csv, &curves, args.episodes)?;
    }
    if args.json {
        for r in &reports {
            let line = JsonLine {
                report: r,
                seed: args.seed,
                rocks: &args.rocks,
                physics: physics_name(args),
                placement_noise: args.placement_noise.filter(|n| !n.is_none()),
            };
            println!("{}", serde_json::to_string(&line).map_err(crate::msg)?);
        }
    }
    Ok(())
}

/// The first line of steps.csv, which `drystack compare` reads back.
pub const STEPS_HEADER: &str = "policy,episode,t,iou,ad";

/// A policy's name and its mean IoU_t and AD_t, t = 1..=T.
type Curves = (String, Vec<f64>, Vec<f64>);

/// steps.csv and the mean curves' plots.
fn write_outputs(
    dir: &std::path::Path,
    csv: &str,
    curves: &[Curves],
    episodes: usize,
) -> Result<(), String> {
    let path = dir.join("steps.csv");
    drystack::rock::write_atomic(&path, csv.as_bytes()).map_err(crate::msg)?;
    let plot = |file: &str, title: &str, y: &str, pick: &dyn Fn(&Curves) -> &[f64]| {
        let cs: Vec<super::plots::Curve> = curves
            .iter()
            .map(|c| super::plots::Curve {
                label: &c.0,
                values: pick(c),
            })
            .collect();
        super::plots::line_plot(&dir.join(file), title, y, 1.0, &cs)
    };
    plot(
        "iou.png",
        &format!("mean IoU_t over {episodes} episodes"),
        "IoU_t",
        &|c| &c.1,
    )?;
    plot(
        "ad.png",
        &format!("mean AD_t over {episodes} episodes"),
        "AD_t",
        &|c| &c.2,
    )?;
    println!(
        "wrote {}, iou.png, ad.png and final_POLICY.png in {}",
        path.display(),
        dir.display()
    );
    Ok(())
}

/// A JSON `PhysicsSettings` file (`--physics-settings`), checked.
fn read_physics(path: &std::path::Path) -> Result<drystack::bullet::PhysicsSettings, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let s: drystack::bullet::PhysicsSettings = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not physics settings: {e}", path.display()))?;
    s.validate()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(s)
}

/// The physics named in the output: the mode, or the settings file.
fn physics_name(args: &EvaluateArgs) -> String {
    match &args.physics_settings {
        Some(p) => p.display().to_string(),
        None => args.physics.name().to_string(),
    }
}
