//! `drystack label`: the planner labels the states of episodes, for a
//! network to learn from (drystack::learn::labels).

use crate::planner_args::PlannerArgs;
use clap::Args;
use drystack::bullet::PhysicsMode;
use drystack::learn::labels::{self, LabelObserver, LabelSettings, MakeRollout, ShardHeader};
use drystack::policy::qnet::QPolicy;
use drystack::policy::{Policy, PolicyError};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

/// Arguments of `drystack label`.
#[derive(Args, Debug, Clone)]
pub struct LabelArgs {
    /// Folder of the shards and manifest.json; a run resumes into it.
    #[arg(long)]
    pub out: PathBuf,
    /// Episodes to label (the folder's shards 0..N; those there are kept).
    #[arg(long, default_value_t = 100)]
    pub episodes: usize,
    /// Seed of episode 0; episode e uses seed + e. Kept away from the
    /// evaluations' seeds (1..) so that labels never come from them.
    #[arg(long, default_value_t = 1_000_000)]
    pub seed: u64,
    /// Rock set: `train`, `test`, `standard` or a folder of OBJ + URDF rocks.
    #[arg(long, default_value = "train")]
    pub rocks: String,
    /// Rocks per episode.
    #[arg(long, default_value_t = 30)]
    pub episode_length: usize,
    /// Physics of the environment and, unless --planner-physics, of the planner.
    #[arg(long, default_value = "exact")]
    pub physics: PhysicsMode,
    /// Who takes the steps: `teacher` (the planner), `learned` (the shipped
    /// network) or a network's safetensors checkpoint; the teacher labels
    /// every state visited either way.
    #[arg(long, default_value = "teacher")]
    pub rollout: String,
    /// With a network's rollout, the share of steps the teacher takes (DAgger's β).
    #[arg(long, default_value_t = 0.0)]
    pub teacher_share: f64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// The teacher: lookahead, or lookahead-robust (each proposal scored over sampled placement
    /// errors of --placement-noise); the planner options below change its preset.
    #[arg(long, default_value = "lookahead")]
    pub teacher: String,
    /// A robot's placement error the episodes are executed with, POSITION,YAW[,TILT] (8mm,3deg);
    /// exact placing by default.
    #[arg(long, value_parser = crate::planner_args::parse_noise)]
    pub placement_noise: Option<drystack::env::PlacementNoise>,
    /// The teacher's settings.
    #[command(flatten)]
    pub planner: PlannerArgs,
}

/// A progress bar over the states.
struct Bar(ProgressBar);

impl LabelObserver for Bar {
    fn resumed(&self, shards: usize, states: usize) {
        if shards > 0 {
            say(
                &self.0,
                format!("resuming: {shards} shards ({states} states) already labelled"),
            );
        }
        self.0.inc(states as u64);
        self.0.reset_eta();
    }

    fn state(&self) {
        self.0.inc(1);
    }

    fn shard(&self, header: &ShardHeader) {
        if self.0.is_hidden() {
            // A log file gets a line per shard instead of the bar.
            println!(
                "episode {} labelled ({} states, {}/{} states in all)",
                header.episode,
                header.states,
                self.0.position(),
                self.0.length().unwrap_or(0)
            );
        }
        self.0.set_message(format!("episode {}", header.episode));
    }
}

pub fn run(args: &LabelArgs) -> Result<(), String> {
    if args.planner.value_network.is_some() {
        return Err("label: --value-network is for evaluate only; a label run's teacher values \
                    with --planner-network or, with --value-weight alone, the shipped value network"
            .into());
    }
    let preset = match drystack::policy::PolicyName::parse(&args.teacher) {
        Ok(
            name @ (drystack::policy::PolicyName::Lookahead
            | drystack::policy::PolicyName::LookaheadRobust),
        ) => drystack::plan::LookaheadConfig::preset(name).unwrap_or_default(),
        _ => {
            return Err(format!(
                "--teacher {:?}: the teacher is lookahead or lookahead-robust",
                args.teacher
            ))
        }
    };
    let planner = args.planner.config_from(preset).map_err(crate::msg)?;
    let (rollout, share, make) = rollout_of(args)?;
    let (teacher_network, teacher) = match &args.planner.planner_network {
        Some(path) => {
            let bytes =
                std::fs::read(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
            let q = QPolicy::load(path).map_err(crate::msg)?;
            (
                Some(format!(
                    "{} (fnv1a {})",
                    path.display(),
                    labels::checksum(&bytes)
                )),
                Some(q),
            )
        }
        None => (None, None),
    };
    let settings = LabelSettings {
        teacher_network,
        rocks: args.rocks.clone(),
        episode_length: args.episode_length,
        physics: args.physics,
        planner,
        rollout,
        teacher_share: share,
        seed: args.seed,
        placement_noise: args.placement_noise.filter(|n| !n.is_none()),
    };
    let threads = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    let bar = ProgressBar::new((args.episodes * args.episode_length) as u64).with_style(
        ProgressStyle::with_template(
            "{msg:>14} [{bar:30}] {pos}/{len} states, {per_sec}, {eta} left",
        )
        .map_err(crate::msg)?
        .progress_chars("=> "),
    );
    let summary = labels::label(
        &args.out,
        &settings,
        args.episodes,
        threads,
        make.as_deref(),
        teacher.as_ref(),
        &Bar(bar.clone()),
    )
    .map_err(crate::msg)?;
    bar.finish_and_clear();
    println!(
        "{}: {} shards, {} states ({} made now in {:.0} s: {:.2} states/s on {threads} threads, \
         physics {:?}); peak resident memory {:.0} MB",
        args.out.display(),
        summary.shards,
        summary.states,
        summary.made_states,
        summary.wall_s,
        summary.states_per_s(),
        args.physics,
        drystack::learn::log::peak_memory_mb()
    );
    Ok(())
}

/// What takes the steps (`--rollout`): its description for the settings,
/// the share of steps the teacher takes, and the policy of each episode
/// (None: the teacher takes them all).
fn rollout_of(
    args: &LabelArgs,
) -> Result<(String, f64, Option<Box<MakeRollout<'static>>>), String> {
    Ok(match args.rollout.as_str() {
        "teacher" => ("teacher".into(), 1.0, None),
        "learned" => {
            let q = QPolicy::learned().map_err(crate::msg)?;
            (
                "learned (shipped)".into(),
                args.teacher_share,
                Some(shared(q)),
            )
        }
        path => {
            let bytes = std::fs::read(path).map_err(|e| format!("{path}: cannot read: {e}"))?;
            let q = QPolicy::load(std::path::Path::new(path)).map_err(crate::msg)?;
            (
                format!("checkpoint {} (fnv1a {})", path, labels::checksum(&bytes)),
                args.teacher_share,
                Some(shared(q)),
            )
        }
    })
}

/// Episode policies that share `q`'s weights.
fn shared(q: QPolicy) -> Box<MakeRollout<'static>> {
    Box::new(move |_seed| Ok::<Box<dyn Policy>, PolicyError>(Box::new(q.clone())))
}

/// A line above the progress bar, or on stdout when the bar is hidden
/// (not a terminal: a log file under nohup), where indicatif drops it.
fn say(bar: &ProgressBar, line: String) {
    if bar.is_hidden() {
        println!("{line}");
    } else {
        bar.println(line);
    }
}
