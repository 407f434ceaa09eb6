//! `drystack imitate`: a network learns from the planner's labels
//! (drystack::learn::imitate), with checkpoints, --resume and a learning curve.

use clap::Args;
use drystack::learn::imitate::{
    imitate, ImitateConfig, ImitateObserver, ImitateOptions, ImitateRow, Losses,
};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

/// Arguments of `drystack imitate`.
#[derive(Args, Debug, Clone)]
pub struct ImitateArgs {
    /// Label folders (`drystack label --out`), comma-separated: DAgger's
    /// rounds aggregated.
    #[arg(long, value_delimiter = ',', required = true)]
    pub labels: Vec<PathBuf>,
    /// The run's folder: log.csv, learning_curve.png, checkpoints/,
    /// best.safetensors, last.safetensors.
    #[arg(long)]
    pub out: PathBuf,
    /// Total updates.
    #[arg(long, default_value_t = 20_000)]
    pub updates: u64,
    /// Stop after this many hours of this run (a checkpoint is kept at every evaluation and at the stop).
    #[arg(long)]
    pub hours: Option<f64>,
    /// Continue from the latest checkpoint in OUT/checkpoints (settings come from it).
    #[arg(long)]
    pub resume: bool,
    /// Start from these weights (a network file, e.g. the last round's best.safetensors).
    #[arg(long, conflicts_with = "resume")]
    pub init: Option<PathBuf>,
    /// The settings as JSON (a run's config.json, edited) instead of the defaults.
    #[arg(long, conflicts_with = "resume")]
    pub config: Option<PathBuf>,
    /// Yaws the network scores (1: the thesis's unrotated action space).
    #[arg(long)]
    pub yaws: Option<usize>,
    /// Weight of the cross-entropy on the teacher's choice.
    #[arg(long)]
    pub choice_weight: Option<f64>,
    /// Weight of the regression on the simulated candidates' scores.
    #[arg(long)]
    pub score_weight: Option<f64>,
    /// Weight of the cross-entropy over the simulated candidates alone (their ranking).
    #[arg(long)]
    pub rank_weight: Option<f64>,
    /// Weight of the regression on the state's value.
    #[arg(long)]
    pub value_weight: Option<f64>,
    /// The value regresses on what the next K placements add to the score
    /// (default: the episode's final score).
    #[arg(long)]
    pub value_steps: Option<usize>,
    /// The evaluations' policy chooses among cross-correlation's K best positions at each yaw
    /// (0: over every action).
    #[arg(long)]
    pub among_proposals: Option<usize>,
    /// Learn each state as one of its four mirror images (rows, columns, both), drawn at random.
    #[arg(long)]
    pub mirrors: bool,
    /// Updates between evaluations and checkpoints.
    #[arg(long)]
    pub eval_every: Option<u64>,
    /// Episodes of each evaluation.
    #[arg(long)]
    pub eval_episodes: Option<usize>,
    /// The run's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads of the evaluations (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
}

struct Progress {
    bar: ProgressBar,
    out: PathBuf,
}

impl ImitateObserver for Progress {
    fn examples(&self, n: usize, skipped: usize) {
        say(
            &self.bar,
            format!(
            "{n} labelled states ({skipped} without a candidate at the network's yaws left out)"
        ),
        );
    }

    fn measuring(&self, name: &str) {
        say(
            &self.bar,
            format!("measuring {name} on the evaluation episodes (once per run)"),
        );
    }

    fn update(&self, updates: u64, l: &Losses) {
        self.bar.set_position(updates);
        if updates.is_multiple_of(20) {
            self.bar.set_message(format!(
                "choice {:.3} score {:.4} value {:.4} agree {:.2}",
                l.choice, l.score, l.value, l.agreement
            ));
        }
    }

    fn row(&self, r: &ImitateRow) {
        say(&self.bar, format!(
            "update {:>6}  {:>7.0} s  choice {:.3} rank {:.3} score {:.5} value {:.4} agree {:.2}  IoU_30 {:.3} AD_30 {:.3}  {:.1} ms/decision",
            r.update, r.wall_s, r.losses.choice, r.losses.rank, r.losses.score, r.losses.value, r.losses.agreement,
            r.eval_iou, r.eval_ad, 1000.0 * r.decision_s
        ));
        if let Err(e) = curve(&self.out) {
            say(&self.bar, format!("learning curve: {e}"));
        }
    }
}

/// The learning curve against training wall time, with the teacher's and
/// cross-correlation's levels (baselines.json), from every row of log.csv.
fn curve(out: &std::path::Path) -> Result<(), String> {
    let text = std::fs::read_to_string(out.join("log.csv")).map_err(crate::msg)?;
    let points: Vec<(f64, f64, f64)> = text
        .lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<f64> = l.split(',').filter_map(|x| x.parse().ok()).collect();
            (f.len() >= 8).then(|| (f[1] / 3600.0, f[6], f[7]))
        })
        .collect();
    let base: Vec<drystack::learn::log::EvalResult> =
        std::fs::read_to_string(out.join("baselines.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or_default();
    let base: Vec<(&str, f64, f64)> = base
        .iter()
        .map(|b| (b.policy.as_str(), b.iou, b.ad))
        .collect();
    super::plots::learning_curve(
        &out.join("learning_curve.png"),
        &points,
        &base,
        "training wall time, h",
    )
}

pub fn run(args: &ImitateArgs) -> Result<(), String> {
    let mut config = match &args.config {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| format!("{}: cannot read: {e}", p.display()))?;
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))?
        }
        None => ImitateConfig::default(),
    };
    if let Some(y) = args.yaws {
        config.net.yaws = y;
    }
    let set = |v: Option<f64>, field: &mut f64| {
        if let Some(v) = v {
            *field = v;
        }
    };
    set(args.choice_weight, &mut config.choice_weight);
    set(args.score_weight, &mut config.score_weight);
    set(args.rank_weight, &mut config.rank_weight);
    set(args.value_weight, &mut config.value_weight);
    if let Some(k) = args.value_steps {
        config.value_steps = Some(k);
    }
    if let Some(k) = args.among_proposals {
        config.among_proposals = (k > 0).then_some(k);
    }
    if args.mirrors {
        config.mirrors = true;
    }
    if let Some(e) = args.eval_every {
        config.eval_every = e;
    }
    if let Some(e) = args.eval_episodes {
        config.eval_episodes = e;
    }
    if let Some(s) = args.seed {
        config.seed = s;
    }
    let opts = ImitateOptions {
        out: args.out.clone(),
        labels: args.labels.clone(),
        updates: args.updates,
        seconds: args.hours.map(|h| h * 3600.0),
        resume: args.resume,
        init: args.init.clone(),
        threads: args.jobs,
    };
    let bar = ProgressBar::new(args.updates).with_style(
        ProgressStyle::with_template(
            "[{bar:30}] {pos}/{len} updates, {per_sec}, {eta} left  {msg}",
        )
        .map_err(crate::msg)?
        .progress_chars("=> "),
    );
    let progress = Progress {
        bar: bar.clone(),
        out: args.out.clone(),
    };
    let state = imitate(&config, &opts, &progress).map_err(super::msg)?;
    bar.finish_and_clear();
    println!(
        "{}: {} updates, {:.0} s of training; best evaluation score (IoU_30 + 0.3·AD_30) {}; \
         peak resident memory {:.0} MB",
        args.out.display(),
        state.updates,
        state.wall_s,
        state
            .best_score
            .map_or("none".into(), |s| format!("{s:.4}")),
        drystack::learn::log::peak_memory_mb()
    );
    Ok(())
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
