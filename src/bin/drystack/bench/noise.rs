//! `drystack bench noise`: the policies' IoU_30 and AD_30 against a robot's
//! placement error, on the same held-out episodes at every level (the
//! error stream seeded alike for every policy), with the robust planner
//! paired episode by episode against `lookahead` and cross-correlation.
//! Each (level, policy) is kept in OUT/noise.json as soon as it is
//! measured, with its steps.csv under OUT/LEVEL/POLICY for `drystack
//! compare`, so a stopped run goes on where it stopped.

use drystack::env::{EnvConfig, PlacementNoise, StackEnv};
use drystack::plan::stats::{Paired, Summary};
use drystack::plan::{
    evaluate, EpisodeSummary, EvalObserver, EvalOptions, LookaheadConfig, PolicySource,
};
use drystack::policy::qnet::QPolicy;
use drystack::policy::{Policy, PolicyError, PolicyName};
use std::path::PathBuf;

/// What `bench noise` runs.
pub struct NoiseOptions {
    /// Policies by name.
    pub policies: Vec<PolicyName>,
    /// Placement-error levels.
    pub levels: Vec<PlacementNoise>,
    /// Episodes per level and policy.
    pub episodes: usize,
    /// Seed of the first episode.
    pub seed: u64,
    /// Results folder.
    pub out: PathBuf,
}

/// One (level, policy) measured: every episode's IoU_30 and AD_30.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct Point {
    policy: String,
    noise: PlacementNoise,
    episodes: usize,
    seed: u64,
    iou: Vec<f64>,
    ad: Vec<f64>,
    decision_median_s: f64,
    decision_p95_s: f64,
    wall_s: f64,
}

/// A line per finished episode (runs are long and go to logs).
struct Lines<'a>(&'a str);

impl EvalObserver for Lines<'_> {
    fn episode_end(&self, s: &EpisodeSummary, _: &StackEnv) {
        eprintln!(
            "{}: episode {} (seed {}): IoU_30 {:.3}, AD_30 {:.3}",
            self.0,
            s.index,
            s.seed,
            s.final_iou(),
            s.final_ad()
        );
    }
}

/// A level as a folder name and a label: `8mm-3deg` (`-1deg` with a tilt).
fn level_name(n: &PlacementNoise) -> String {
    let r = |x: f64| {
        let s = format!("{:.2}", x);
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    };
    let mut s = format!("{}mm-{}deg", r(n.position * 1e3), r(n.yaw.to_degrees()));
    if n.tilt != 0.0 {
        s.push_str(&format!("-{}deg", r(n.tilt.to_degrees())));
    }
    s
}

/// Runs every (level, policy) not measured yet, then writes noise.md and noise.png.
pub fn run(o: &NoiseOptions) -> Result<(), String> {
    if o.episodes == 0 || o.policies.is_empty() || o.levels.is_empty() {
        return Err("--episodes, --policies and --levels must not be empty or 0".into());
    }
    std::fs::create_dir_all(&o.out)
        .map_err(|e| format!("cannot create {}: {e}", o.out.display()))?;
    let path = o.out.join("noise.json");
    let mut points: Vec<Point> = match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text)
            .map_err(|e| format!("{}: not a noise result file: {e}", path.display()))?,
        Err(_) => Vec::new(),
    };
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "drystack bench noise: {} × {} levels, {} held-out episodes from seed {}, {threads} threads, into {}",
        o.policies.iter().map(|p| p.name()).collect::<Vec<_>>().join(", "),
        o.levels.len(),
        o.episodes,
        o.seed,
        o.out.display()
    );
    let network = || QPolicy::learned().map_err(|e| drystack::report(&e));
    for level in &o.levels {
        let config = EnvConfig {
            rocks: drystack::rock::RockSet::standard().test(),
            placement_noise: *level,
            ..EnvConfig::default()
        };
        for &name in &o.policies {
            let done = points.iter().any(|p| {
                p.policy == name.name()
                    && p.noise == *level
                    && p.episodes == o.episodes
                    && p.seed == o.seed
            });
            if done {
                println!("{} at {}: measured already", name, level_name(level));
                continue;
            }
            let make = |seed: u64| -> Result<Box<dyn Policy>, PolicyError> { name.make(seed) };
            let source = match name {
                PolicyName::LookaheadLearned => PolicySource::NetworkPlanner {
                    name: name.name().into(),
                    config: LookaheadConfig::learned(),
                    network: Box::new(network()?),
                    value_network: Some(Box::new(
                        QPolicy::learned_value().map_err(|e| drystack::report(&e))?,
                    )),
                },
                other => match LookaheadConfig::preset(other) {
                    Some(config) => PolicySource::Planner {
                        name: other.name().into(),
                        config,
                    },
                    None => PolicySource::Policy {
                        name: other.name().into(),
                        make: &make,
                    },
                },
            };
            let label = format!("{} at {}", name, level_name(level));
            let opts = EvalOptions {
                episodes: o.episodes,
                seed: o.seed,
                threads: Some(threads),
            };
            let evaluation = evaluate(&config, &source, opts, &Lines(&label))
                .map_err(|e| drystack::report(&e))?;
            let decisions = Summary::of(&evaluation.decisions());
            let p = Point {
                policy: name.name().into(),
                noise: *level,
                episodes: o.episodes,
                seed: o.seed,
                iou: evaluation.final_iou(),
                ad: evaluation.final_ad(),
                decision_median_s: decisions.median,
                decision_p95_s: decisions.p95,
                wall_s: evaluation.wall_s,
            };
            write_steps(o, level, name.name(), &evaluation)?;
            let (i, a) = (Summary::of(&p.iou), Summary::of(&p.ad));
            println!(
                "{label}: IoU_30 {:.3} ± {:.3}, AD_30 {:.3} ± {:.3}, decision median {:.3} s, p95 {:.3} s, {:.0} s",
                i.mean, i.sem, a.mean, a.sem, p.decision_median_s, p.decision_p95_s, p.wall_s
            );
            points.push(p);
            drystack::learn::write_json(&path, &points).map_err(|e| drystack::report(&e))?;
        }
    }
    write_report(o, &points)
}

/// OUT/LEVEL/POLICY/steps.csv, as `drystack evaluate --out` writes it.
fn write_steps(
    o: &NoiseOptions,
    level: &PlacementNoise,
    policy: &str,
    e: &drystack::plan::Evaluation,
) -> Result<(), String> {
    let dir = o.out.join(level_name(level)).join(policy);
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let mut csv = format!("{}\n", crate::evaluate::STEPS_HEADER);
    for (k, r) in e.episodes.iter().enumerate() {
        for (t, (i, a)) in r.iou.iter().zip(&r.ad).enumerate() {
            csv.push_str(&format!("{policy},{k},{},{i},{a}\n", t + 1));
        }
    }
    drystack::rock::write_atomic(&dir.join("steps.csv"), csv.as_bytes()).map_err(crate::msg)
}

/// `b − a` paired, as "+0.0123 ± 0.0045 (t 2.7)".
fn paired(a: &[f64], b: &[f64]) -> String {
    let p = Paired::of(a, b);
    format!("{:+.4} ± {:.4} (t {:.1})", p.mean, p.sem, p.t())
}

/// noise.md and noise.png of the levels and policies `o` asks for.
fn write_report(o: &NoiseOptions, points: &[Point]) -> Result<(), String> {
    let find = |name: PolicyName, level: &PlacementNoise| {
        points.iter().find(|p| {
            p.policy == name.name()
                && p.noise == *level
                && p.episodes == o.episodes
                && p.seed == o.seed
        })
    };
    let mut md = format!(
        "# Quality against placement error\n\n`drystack bench noise`: {} held-out episodes from seed {} at each level \
         (σ of the position per horizontal axis, of the yaw{}), the error stream seeded alike for every policy; \
         mean ± standard error.\n\n\
         | σ | policy | IoU_30 | AD_30 | decision median, s | p95, s |\n|---|---|---|---|---:|---:|\n",
        o.episodes,
        o.seed,
        if o.levels.iter().any(|l| l.tilt != 0.0) { " and of the tilt" } else { "" },
    );
    for level in &o.levels {
        for &name in &o.policies {
            let Some(p) = find(name, level) else { continue };
            let (i, a) = (Summary::of(&p.iou), Summary::of(&p.ad));
            md.push_str(&format!(
                "| {} | {} | {:.3} ± {:.3} | {:.3} ± {:.3} | {:.3} | {:.3} |\n",
                level_name(level).replace('-', ", "),
                name,
                i.mean,
                i.sem,
                a.mean,
                a.sem,
                p.decision_median_s,
                p.decision_p95_s
            ));
        }
    }
    let robust = PolicyName::LookaheadRobust;
    let others = [
        PolicyName::Lookahead,
        PolicyName::Baseline(drystack::policy::BaselineKind::CrossCorrelation),
    ];
    md.push_str(
        "\nPaired differences, lookahead-robust − the other, episode by episode (mean ± standard error, t):\n\n\
         | σ | against | ΔIoU_30 | ΔAD_30 |\n|---|---|---|---|\n",
    );
    for level in &o.levels {
        let Some(r) = find(robust, level) else {
            continue;
        };
        for other in others {
            let Some(b) = find(other, level) else {
                continue;
            };
            md.push_str(&format!(
                "| {} | {} | {} | {} |\n",
                level_name(level).replace('-', ", "),
                other,
                paired(&b.iou, &r.iou),
                paired(&b.ad, &r.ad)
            ));
        }
    }
    drystack::rock::write_atomic(&o.out.join("noise.md"), md.as_bytes()).map_err(crate::msg)?;
    print!("{md}");
    let series: Vec<(String, Vec<crate::plots::BandPoint>)> = o
        .policies
        .iter()
        .map(|&name| {
            let pts = o
                .levels
                .iter()
                .filter_map(|level| {
                    let p = find(name, level)?;
                    let (i, a) = (Summary::of(&p.iou), Summary::of(&p.ad));
                    Some((level.position * 1e3, i.mean, i.sem, a.mean, a.sem))
                })
                .collect();
            (name.name().to_string(), pts)
        })
        .filter(|(_, pts): &(String, Vec<_>)| !pts.is_empty())
        .collect();
    let png = o.out.join("noise.png");
    crate::plots::band_plot(
        &png,
        "σ of the position per axis, mm (with the yaw's σ of each level)",
        &series,
    )?;
    println!(
        "wrote {}, noise.md and noise.png in {}",
        o.out.join("noise.json").display(),
        o.out.display()
    );
    Ok(())
}

/// `--levels`: POSITION,YAW[,TILT] levels separated by `;` or spaces.
pub fn parse_levels(s: &str) -> Result<Vec<PlacementNoise>, String> {
    s.split([';', ' '])
        .filter(|p| !p.trim().is_empty())
        .map(crate::planner_args::parse_noise)
        .collect()
}

/// `--policies`: names separated by commas.
pub fn parse_policies(s: &str) -> Result<Vec<PolicyName>, String> {
    s.split(',')
        .map(|p| PolicyName::parse(p.trim()).map_err(|e| drystack::report(&e)))
        .collect()
}
