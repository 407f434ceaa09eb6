//! `drystack bench planner`: the lookahead planner's quality against its
//! decision time, over a grid of proposals per yaw (k) and yaws (n), on the
//! same held-out episodes. Each setting's result is kept in OUT/planner.json
//! as soon as it is measured, so a stopped run goes on where it stopped;
//! OUT/planner.png plots IoU_30 and AD_30 against the median decision time.

use drystack::env::{EnvConfig, StackEnv};
use drystack::plan::{
    evaluate, EpisodeSummary, EvalObserver, EvalOptions, Evaluation, LookaheadConfig, PolicySource,
    Summary,
};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

/// What `bench planner` runs.
pub struct PlannerOptions {
    /// Proposals per yaw, k.
    pub candidates: Vec<usize>,
    /// Yaws, n.
    pub yaws: Vec<usize>,
    /// Everything else about the planner (k and n are replaced).
    pub base: LookaheadConfig,
    /// Episodes per setting.
    pub episodes: usize,
    /// Seed of the first episode.
    pub seed: u64,
    /// The episodes' placement error.
    pub placement_noise: drystack::env::PlacementNoise,
    /// Results folder.
    pub out: PathBuf,
}

/// One setting's measurement.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct Point {
    planner: LookaheadConfig,
    episodes: usize,
    seed: u64,
    iou: f64,
    iou_se: f64,
    ad: f64,
    ad_se: f64,
    decision_median_s: f64,
    decision_p95_s: f64,
    proposals_mean: f64,
    wall_s: f64,
    /// The episodes' placement error (absent: exact placing).
    #[serde(
        default,
        skip_serializing_if = "drystack::env::PlacementNoise::is_none"
    )]
    placement_noise: drystack::env::PlacementNoise,
}

/// The progress bar counts decisions.
struct Decisions<'a>(&'a ProgressBar);

impl EvalObserver for Decisions<'_> {
    fn step(&self) {
        self.0.inc(1);
    }

    fn episode_end(&self, _: &EpisodeSummary, _: &StackEnv) {}
}

/// Runs the grid and writes planner.json, planner.md and planner.png in `out`.
pub fn run(o: &PlannerOptions) -> Result<(), String> {
    if o.episodes == 0 || o.candidates.is_empty() || o.yaws.is_empty() {
        return Err("--episodes, --candidates and --yaws must not be empty or 0".into());
    }
    std::fs::create_dir_all(&o.out)
        .map_err(|e| format!("cannot create {}: {e}", o.out.display()))?;
    let path = o.out.join("planner.json");
    let mut points: Vec<Point> = match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text)
            .map_err(|e| format!("{}: not a planner result file: {e}", path.display()))?,
        Err(_) => Vec::new(),
    };
    let config = EnvConfig {
        rocks: drystack::rock::RockSet::standard().test(),
        placement_noise: o.placement_noise,
        ..EnvConfig::default()
    };
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "drystack bench planner: k ∈ {:?} × n ∈ {:?}, depth {}, M = {}, {} episodes from seed {}, {} threads, into {}",
        o.candidates,
        o.yaws,
        o.base.depth,
        o.base.visible_rocks,
        o.episodes,
        o.seed,
        threads,
        o.out.display()
    );
    for &n in &o.yaws {
        for &k in &o.candidates {
            let planner = LookaheadConfig {
                candidates: k,
                yaws: n,
                ..o.base.clone()
            };
            planner.validate().map_err(|e| drystack::report(&e))?;
            let done = points.iter().any(|p| {
                p.planner == planner
                    && p.episodes == o.episodes
                    && p.seed == o.seed
                    && p.placement_noise == o.placement_noise
            });
            if done {
                println!("k = {k:>3}, n = {n}: measured already");
                continue;
            }
            let bar = ProgressBar::new((o.episodes * config.episode_length) as u64).with_style(
                ProgressStyle::with_template(
                    "{msg:>14} [{bar:30}] {pos}/{len} decisions, {eta} left",
                )
                .map_err(crate::msg)?
                .progress_chars("=> "),
            );
            bar.set_message(format!("k {k}, n {n}"));
            let opts = EvalOptions {
                episodes: o.episodes,
                seed: o.seed,
                threads: Some(threads),
            };
            let source = PolicySource::Planner {
                name: "lookahead".into(),
                config: planner.clone(),
            };
            let evaluation = evaluate(&config, &source, opts, &Decisions(&bar))
                .map_err(|e| drystack::report(&e))?;
            bar.finish_and_clear();
            let p = point_of(planner, o, &evaluation);
            println!(
                "k = {k:>3}, n = {n}: IoU_30 {:.3} ± {:.3}, AD_30 {:.3} ± {:.3}, decision median {:.3} s, p95 {:.3} s, {:.1} proposals",
                p.iou, p.iou_se, p.ad, p.ad_se, p.decision_median_s, p.decision_p95_s, p.proposals_mean
            );
            points.push(p);
            drystack::learn::write_json(&path, &points).map_err(|e| drystack::report(&e))?;
        }
    }
    write_report(o, &points)
}

/// The grid point of `planner`'s evaluation.
fn point_of(planner: LookaheadConfig, o: &PlannerOptions, evaluation: &Evaluation) -> Point {
    let (iou, ad) = (
        Summary::of(&evaluation.final_iou()),
        Summary::of(&evaluation.final_ad()),
    );
    let decisions = Summary::of(&evaluation.decisions());
    let proposals: Vec<f64> = evaluation
        .episodes
        .iter()
        .flat_map(|r| r.proposals.iter().map(|&p| p as f64))
        .collect();
    Point {
        planner,
        episodes: o.episodes,
        seed: o.seed,
        iou: iou.mean,
        iou_se: iou.sem,
        ad: ad.mean,
        ad_se: ad.sem,
        decision_median_s: decisions.median,
        decision_p95_s: decisions.p95,
        proposals_mean: proposals.iter().sum::<f64>() / proposals.len().max(1) as f64,
        wall_s: evaluation.wall_s,
        placement_noise: o.placement_noise,
    }
}

/// planner.md and planner.png of the settings `o` asks for.
fn write_report(o: &PlannerOptions, points: &[Point]) -> Result<(), String> {
    let mine: Vec<&Point> = points
        .iter()
        .filter(|p| {
            p.episodes == o.episodes
                && p.seed == o.seed
                && p.placement_noise == o.placement_noise
                && LookaheadConfig {
                    candidates: o.base.candidates,
                    yaws: o.base.yaws,
                    ..p.planner.clone()
                } == o.base
        })
        .collect();
    let mut md = format!(
        "# Planner quality against decision time\n\n`drystack bench planner`: {} held-out episodes from seed {}{}, depth {}, M = {}, \
         score {}·IoU + {}·DIoU + {}·AD; mean ± standard error.\n\n\
         | k | n | proposals | IoU_30 | AD_30 | decision median, s | p95, s |\n|---:|---:|---:|---|---|---:|---:|\n",
        o.episodes,
        o.seed,
        if o.placement_noise.is_none() {
            String::new()
        } else {
            format!(", placement error σ {}", o.placement_noise)
        },
        o.base.depth,
        o.base.visible_rocks,
        o.base.iou_weight,
        o.base.diou_weight,
        o.base.ad_weight
    );
    for p in &mine {
        md.push_str(&format!(
            "| {} | {} | {:.1} | {:.3} ± {:.3} | {:.3} ± {:.3} | {:.3} | {:.3} |\n",
            p.planner.candidates,
            p.planner.yaws,
            p.proposals_mean,
            p.iou,
            p.iou_se,
            p.ad,
            p.ad_se,
            p.decision_median_s,
            p.decision_p95_s
        ));
    }
    drystack::rock::write_atomic(&o.out.join("planner.md"), md.as_bytes()).map_err(crate::msg)?;
    print!("{md}");
    let series: Vec<(String, Vec<crate::plots::TradeoffPoint>)> = o
        .yaws
        .iter()
        .map(|&n| {
            let mut pts: Vec<crate::plots::TradeoffPoint> = mine
                .iter()
                .filter(|p| p.planner.yaws == n)
                .map(|p| (p.decision_median_s, p.iou, p.ad, p.planner.candidates))
                .collect();
            pts.sort_by_key(|p| p.3);
            (format!("n = {n} yaws"), pts)
        })
        .collect();
    crate::plots::tradeoff_plot(&o.out.join("planner.png"), &series)?;
    println!(
        "wrote planner.json, planner.md and planner.png in {}",
        o.out.display()
    );
    Ok(())
}
