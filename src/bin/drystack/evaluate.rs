//! `drystack evaluate`: run episodes of one or more policies and report
//! IoU_30 and AD_30, as in the thesis's Table 1.

use clap::Args;
use drystack::bullet::PhysicsMode;
use drystack::env::{EnvConfig, StackEnv, VecStackEnv};
use drystack::policy::lookahead::{Lookahead, LookaheadConfig, Proposer};
use drystack::policy::qnet::QPolicy;
use drystack::policy::{Baseline, BaselineKind, Policy};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

/// Arguments of `drystack evaluate`.
#[derive(Args, Debug, Clone)]
pub struct EvaluateArgs {
    /// Policies, comma-separated: learned (the shipped network), lookahead (the
    /// physics-checked planner), random, random-goal, cross-correlation, height, difference.
    #[arg(
        long,
        default_value = "random,random-goal,cross-correlation",
        conflicts_with = "checkpoint"
    )]
    pub policy: String,
    /// Evaluate the greedy policy of a Q-network saved as safetensors instead.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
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
    /// lookahead: proposals per yaw (the baseline's k best local minima).
    #[arg(long, default_value_t = LookaheadConfig::default().candidates)]
    pub candidates: usize,
    /// lookahead: yaws per proposal, evenly spaced over a full turn.
    #[arg(long, default_value_t = LookaheadConfig::default().yaws)]
    pub yaws: usize,
    /// lookahead: rocks placed after each proposal in its simulation.
    #[arg(long, default_value_t = LookaheadConfig::default().depth)]
    pub depth: usize,
    /// lookahead: rocks of the episode the planner sees, M (1: only the rock to place).
    #[arg(long, default_value_t = LookaheadConfig::default().visible_rocks)]
    pub visible_rocks: usize,
    /// lookahead: the policy whose value map proposes the placements
    /// (cross-correlation or learned).
    #[arg(long, default_value = "cross-correlation")]
    pub proposer: String,
    /// lookahead: also choose which of the visible rocks to place now.
    #[arg(long)]
    pub choose_rock: bool,
    /// lookahead: weight of IoU_t in the score of a simulated outcome.
    #[arg(long, default_value_t = LookaheadConfig::default().iou_weight)]
    pub iou_weight: f64,
    /// lookahead: weight of DIoU_t in the score.
    #[arg(long, default_value_t = LookaheadConfig::default().diou_weight)]
    pub diou_weight: f64,
    /// lookahead: weight of AD_t in the score.
    #[arg(long, default_value_t = LookaheadConfig::default().ad_weight)]
    pub ad_weight: f64,
    /// Physics: exact (PyBullet bit for bit) or fast (rigid bodies, the same statistics).
    #[arg(long, default_value = "exact")]
    pub physics: PhysicsMode,
    /// Physics settings from a JSON file instead (the fields of
    /// `PhysicsSettings`; those left out keep the exact mode's values).
    #[arg(long, conflicts_with = "physics")]
    pub physics_settings: Option<PathBuf>,
    /// lookahead: physics of the planner's simulations (default: the same as --physics).
    #[arg(long)]
    pub planner_physics: Option<PhysicsMode>,
    /// Write steps.csv (per-step IoU_t and AD_t of every episode), iou.png and ad.png (mean IoU_t
    /// and AD_t over the episode, one curve per policy) and final_POLICY.png (episode 0's final
    /// structure) into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// A policy to evaluate: a baseline, or a network's greedy policy.
enum Candidate {
    Baseline(BaselineKind),
    Network(Box<QPolicy>),
    Lookahead(LookaheadConfig),
}

impl Candidate {
    fn name(&self) -> String {
        match self {
            Candidate::Baseline(k) => k.name().to_string(),
            Candidate::Network(q) => q.name().to_string(),
            Candidate::Lookahead(_) => "lookahead".to_string(),
        }
    }

    /// The policy for one episode, seeded with that episode's seed (a
    /// network shares its weights between episodes).
    fn make(&self, seed: u64) -> Box<dyn Policy> {
        match self {
            Candidate::Baseline(k) => Box::new(Baseline::new(*k, seed)),
            Candidate::Network(q) => Box::new((**q).clone()),
            Candidate::Lookahead(_) => unreachable!("the planner runs its own episodes"),
        }
    }
}

/// One episode's per-step metrics and timings.
pub(crate) struct EpisodeResult {
    pub(crate) iou: Vec<f64>,
    pub(crate) ad: Vec<f64>,
    step_s: f64,
    decide_s: f64,
    truncated: Option<String>,
    /// Each decision's wall time, s (the planner's; empty for the others).
    pub(crate) decisions: Vec<f64>,
    /// Each decision's proposals simulated (the planner's; empty for the others).
    pub(crate) proposals: Vec<f64>,
    /// How far each executed step ended from the planner's simulation of
    /// it: the placed rock's rest position (m), |ΔIoU_t| and |ΔAD_t|.
    pub(crate) misses: Vec<[f64; 3]>,
}

/// The planner's episodes, one after another (each decision simulates its
/// proposals on all of `pool`'s threads), and the last episode's environment.
pub(crate) fn lookahead_episodes(
    config: &EnvConfig,
    planner: &LookaheadConfig,
    episodes: usize,
    seed: u64,
    pool: &rayon::ThreadPool,
    bar: &ProgressBar,
) -> Result<(Vec<EpisodeResult>, Option<StackEnv>), String> {
    let e = |x: drystack::env::EnvError| x.to_string();
    let mut out = Vec::new();
    let mut first = None;
    for k in 0..episodes {
        let s = seed.wrapping_add(k as u64);
        let la = &Lookahead::new(planner.clone(), s).map_err(|x| x.to_string())?;
        let mut env = StackEnv::new(config.clone()).map_err(e)?;
        env.reset(Some(s)).map_err(e)?;
        let mut r = EpisodeResult {
            iou: Vec::new(),
            ad: Vec::new(),
            step_s: 0.0,
            decide_s: 0.0,
            truncated: None,
            decisions: Vec::new(),
            proposals: Vec::new(),
            misses: Vec::new(),
        };
        loop {
            let t0 = Instant::now();
            // The environment moves to the pool's thread and back (it is Send, not Sync).
            let (plan, back) = pool.install(move || (la.plan(&env), env));
            env = back;
            let plan = plan.map_err(|x| x.to_string())?;
            let dt = t0.elapsed().as_secs_f64();
            r.decide_s += dt;
            r.decisions.push(dt);
            r.proposals.push(plan.proposals as f64);
            let t0 = Instant::now();
            env.choose_next(plan.rock).map_err(e)?;
            let step = env.step_with_yaw(plan.action, plan.yaw).map_err(e)?;
            r.step_s += t0.elapsed().as_secs_f64();
            if let (Some(p), false) = (plan.prediction, step.truncated) {
                let rest = env.poses().map_err(e)?.last().map(|q| q.position);
                if let Some(q) = rest {
                    let d = (0..3)
                        .map(|k| (p.rest.position[k] - q[k]).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    r.misses.push([
                        d,
                        (p.iou - step.info.iou).abs(),
                        (p.ad - step.info.ad).abs(),
                    ]);
                }
            }
            r.iou.push(step.info.iou);
            r.ad.push(step.info.ad);
            bar.inc(1);
            if step.terminated || step.truncated {
                r.truncated = step.info.truncation.clone();
                break;
            }
        }
        out.push(r);
        if k == 0 {
            first = Some(env);
        }
    }
    Ok((out, first))
}

/// The `q` quantile of `v` (nearest rank; NaN when empty).
pub(crate) fn quantile(v: &[f64], q: f64) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(((v.len().max(1) - 1) as f64 * q).round() as usize)
        .copied()
        .unwrap_or(f64::NAN)
}

/// A policy's mean IoU_t and AD_t, t = 1..=T.
struct PolicyCurves {
    name: String,
    iou: Vec<f64>,
    ad: Vec<f64>,
}

/// The mean over episodes of a per-step series at t = 1..=t_len; an episode
/// cut short keeps its last value for the steps it did not reach.
fn mean_curve(
    results: &[EpisodeResult],
    series: impl Fn(&EpisodeResult) -> &Vec<f64>,
    t_len: usize,
) -> Vec<f64> {
    (0..t_len)
        .map(|t| {
            let sum: f64 = results
                .iter()
                .map(|r| {
                    let s = series(r);
                    s.get(t).or(s.last()).copied().unwrap_or(0.0)
                })
                .sum();
            sum / results.len().max(1) as f64
        })
        .collect()
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    // Population standard deviation, as numpy's default.
    let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt();
    (m, s)
}

/// A policy's episodes, all at once in lock-step environments on `pool`,
/// and those environments (episode 0's holds its final structure).
fn policy_episodes(
    kind: &Candidate,
    config: &EnvConfig,
    args: &EvaluateArgs,
    pool: &rayon::ThreadPool,
    bar: &ProgressBar,
) -> Result<(Vec<EpisodeResult>, StackEnv), String> {
    // One environment and one policy per episode: episode e seeds both
    // with seed + e, so the results do not depend on the thread count.
    let policies: Vec<Mutex<(Box<dyn Policy>, f64)>> = (0..args.episodes)
        .map(|e| Mutex::new((kind.make(args.seed.wrapping_add(e as u64)), 0.0)))
        .collect();
    let mut envs = VecStackEnv::new(config.clone(), args.episodes).map_err(|e| e.to_string())?;
    let records = pool
        .install(|| {
            envs.run_episodes(args.seed, |k, _, obs| {
                let mut slot = policies[k].lock().unwrap_or_else(|p| p.into_inner());
                let t0 = Instant::now();
                let action = slot.0.act(obs)?;
                slot.1 += t0.elapsed().as_secs_f64();
                bar.inc(1);
                Ok(action)
            })
        })
        .map_err(|e| e.to_string())?;
    let results: Vec<EpisodeResult> = records
        .iter()
        .zip(&policies)
        .map(|(steps, p)| EpisodeResult {
            iou: steps.iter().map(|s| s.info.iou).collect(),
            ad: steps.iter().map(|s| s.info.ad).collect(),
            step_s: steps.iter().map(|s| s.step_seconds).sum(),
            decide_s: p.lock().map_or(0.0, |p| p.1),
            truncated: steps.last().and_then(|s| s.info.truncation.clone()),
            decisions: Vec::new(),
            proposals: Vec::new(),
            misses: Vec::new(),
        })
        .collect();
    let env = envs
        .into_envs()
        .into_iter()
        .next()
        .ok_or("no environment")?;
    Ok((results, env))
}

/// Runs the evaluation and prints its table.
pub fn run(args: &EvaluateArgs) -> Result<(), String> {
    if args.episodes == 0 {
        return Err("--episodes must be at least 1".into());
    }
    let kinds: Vec<Candidate> = match &args.checkpoint {
        Some(path) => {
            let q = QPolicy::load(path).map_err(|e| e.to_string())?;
            vec![Candidate::Network(Box::new(q))]
        }
        None => args
            .policy
            .split(',')
            .map(|p| match p.trim() {
                "learned" => QPolicy::learned()
                    .map(|q| Candidate::Network(Box::new(q)))
                    .map_err(|e| e.to_string()),
                "lookahead" => {
                    let c = LookaheadConfig {
                        candidates: args.candidates,
                        proposer: Proposer::from_name(&args.proposer).map_err(|e| e.to_string())?,
                        yaws: args.yaws,
                        depth: args.depth,
                        visible_rocks: args.visible_rocks,
                        choose_rock: args.choose_rock,
                        iou_weight: args.iou_weight,
                        diou_weight: args.diou_weight,
                        ad_weight: args.ad_weight,
                        physics: args.planner_physics,
                    };
                    c.validate().map_err(|e| e.to_string())?;
                    Ok(Candidate::Lookahead(c))
                }
                name => BaselineKind::from_name(name)
                    .map(Candidate::Baseline)
                    .map_err(|e| e.to_string()),
            })
            .collect::<Result<_, _>>()?,
    };
    let config = EnvConfig {
        rocks: super::render::rock_set(&args.rocks)?,
        physics: match &args.physics_settings {
            Some(path) => read_physics(path)?,
            None => args.physics.settings(),
        },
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
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| e.to_string())?;
    println!(
        "drystack evaluate: {} episodes per policy, seed {}, rocks {} ({} rocks), T = {}, {} physics, {} threads",
        args.episodes,
        args.seed,
        args.rocks,
        config.rocks.len(),
        config.episode_length,
        physics_name(args),
        jobs
    );
    let mut csv = String::from("policy,episode,t,iou,ad\n");
    let mut summaries = Vec::new();
    let mut curves: Vec<PolicyCurves> = Vec::new();
    for kind in &kinds {
        let bar = ProgressBar::new((args.episodes * config.episode_length) as u64).with_style(
            ProgressStyle::with_template("{msg:>18} [{bar:30}] {pos}/{len} steps, {eta} left")
                .map_err(|e| e.to_string())?
                .progress_chars("=> "),
        );
        bar.set_message(kind.name());
        let wall = Instant::now();
        let (results, final_env) = if let Candidate::Lookahead(planner) = kind {
            println!(
                "lookahead: trial placements simulated with {} physics",
                planner.physics.unwrap_or(args.physics)
            );
            let (results, env) =
                lookahead_episodes(&config, planner, args.episodes, args.seed, &pool, &bar)?;
            (results, env)
        } else {
            let (results, env) = policy_episodes(kind, &config, args, &pool, &bar)?;
            (results, Some(env))
        };
        if let (Some(dir), Some(env)) = (&args.out, &final_env) {
            // Episode 0's environment still holds its final structure.
            let scene = env.scene().map_err(|e| e.to_string())?;
            drystack::render::top_view(&scene, &env.goal(), 512)
                .write_png(&dir.join(format!("final_{}.png", kind.name())))
                .map_err(|e| e.to_string())?;
        }
        bar.finish_and_clear();
        let wall = wall.elapsed().as_secs_f64();
        let last = |v: &Vec<f64>| v.last().copied().unwrap_or(0.0);
        let (iou, iou_sd) = mean_std(&results.iter().map(|r| last(&r.iou)).collect::<Vec<_>>());
        let (ad, ad_sd) = mean_std(&results.iter().map(|r| last(&r.ad)).collect::<Vec<_>>());
        let steps: usize = results.iter().map(|r| r.iou.len()).sum();
        let step_s: f64 = results.iter().map(|r| r.step_s).sum();
        let decide_s: f64 = results.iter().map(|r| r.decide_s).sum();
        let truncated = results.iter().filter(|r| r.truncated.is_some()).count();
        let decisions: Vec<f64> = results.iter().flat_map(|r| r.decisions.clone()).collect();
        if !decisions.is_empty() {
            println!(
                "{}: decision time median {:.3} s, 95th percentile {:.3} s, over {} decisions",
                kind.name(),
                quantile(&decisions, 0.5),
                quantile(&decisions, 0.95),
                decisions.len()
            );
        }
        for (e, r) in results.iter().enumerate() {
            for (t, (i, a)) in r.iou.iter().zip(&r.ad).enumerate() {
                csv.push_str(&format!("{},{},{},{},{}\n", kind.name(), e, t + 1, i, a));
            }
        }
        curves.push(PolicyCurves {
            name: kind.name().to_string(),
            iou: mean_curve(&results, |r| &r.iou, config.episode_length),
            ad: mean_curve(&results, |r| &r.ad, config.episode_length),
        });
        let mut summary = serde_json::json!({
            "policy": kind.name(),
            "episodes": args.episodes,
            "seed": args.seed,
            "rocks": args.rocks,
            "physics": physics_name(args),
            "iou": {"mean": iou, "std": iou_sd},
            "ad": {"mean": ad, "std": ad_sd},
            "ms_per_step": (step_s + decide_s) / steps as f64 * 1e3,
            "ms_env_step": step_s / steps as f64 * 1e3,
            "ms_per_decision": decide_s / steps as f64 * 1e3,
            "decisions_per_s": steps as f64 / decide_s.max(1e-12),
            "truncated_episodes": truncated,
            "wall_s": wall,
        });
        if let Candidate::Lookahead(p) = kind {
            summary["decision_s"] = serde_json::json!({
                "median": quantile(&decisions, 0.5),
                "p95": quantile(&decisions, 0.95),
            });
            let misses: Vec<[f64; 3]> = results.iter().flat_map(|r| r.misses.clone()).collect();
            let col = |k: usize| misses.iter().map(|m| m[k]).collect::<Vec<f64>>();
            let (rest, diou, dad) = (col(0), col(1), col(2));
            println!(
                "{}: the simulation of each chosen placement against the step taken, over {} steps: rest position {:.2} mm median, {:.2} mm p95, {:.1} mm max; |ΔIoU_t| {:.4} median, {:.4} p95; |ΔAD_t| {:.4} median, {:.4} p95",
                kind.name(),
                misses.len(),
                quantile(&rest, 0.5) * 1e3,
                quantile(&rest, 0.95) * 1e3,
                quantile(&rest, 1.0) * 1e3,
                quantile(&diou, 0.5),
                quantile(&diou, 0.95),
                quantile(&dad, 0.5),
                quantile(&dad, 0.95)
            );
            summary["prediction"] = serde_json::json!({
                "steps": misses.len(),
                "rest_mm": {"median": quantile(&rest, 0.5) * 1e3, "p95": quantile(&rest, 0.95) * 1e3, "max": quantile(&rest, 1.0) * 1e3},
                "iou_abs": {"median": quantile(&diou, 0.5), "p95": quantile(&diou, 0.95)},
                "ad_abs": {"median": quantile(&dad, 0.5), "p95": quantile(&dad, 0.95)},
            });
            summary["planner"] = serde_json::to_value(p).map_err(|e| e.to_string())?;
        }
        summaries.push(summary);
    }
    println!(
        "{:<18} {:>17} {:>17} {:>12} {:>13} {:>10}",
        "policy", "IoU_30", "AD_30", "ms/step", "decisions/s", "truncated"
    );
    for s in &summaries {
        println!(
            "{:<18} {:>8.3} ± {:<6.3} {:>8.3} ± {:<6.3} {:>12.1} {:>13.0} {:>10}",
            s["policy"].as_str().unwrap_or(""),
            s["iou"]["mean"].as_f64().unwrap_or(f64::NAN),
            s["iou"]["std"].as_f64().unwrap_or(f64::NAN),
            s["ad"]["mean"].as_f64().unwrap_or(f64::NAN),
            s["ad"]["std"].as_f64().unwrap_or(f64::NAN),
            s["ms_per_step"].as_f64().unwrap_or(f64::NAN),
            s["decisions_per_s"].as_f64().unwrap_or(f64::NAN),
            s["truncated_episodes"]
        );
    }
    println!("mean ± standard deviation over episodes; ms/step is the environment step plus the decision, per thread");
    if let Some(dir) = &args.out {
        let path = dir.join("steps.csv");
        drystack::rock::write_atomic(&path, csv.as_bytes()).map_err(|e| e.to_string())?;
        let plot = |file: &str, title: &str, y: &str, pick: &dyn Fn(&PolicyCurves) -> &[f64]| {
            let cs: Vec<super::plots::Curve> = curves
                .iter()
                .map(|c| super::plots::Curve {
                    label: &c.name,
                    values: pick(c),
                })
                .collect();
            super::plots::line_plot(&dir.join(file), title, y, 1.0, &cs)
        };
        let n = args.episodes;
        plot(
            "iou.png",
            &format!("mean IoU_t over {n} episodes"),
            "IoU_t",
            &|c| &c.iou,
        )?;
        plot(
            "ad.png",
            &format!("mean AD_t over {n} episodes"),
            "AD_t",
            &|c| &c.ad,
        )?;
        println!(
            "wrote {}, iou.png, ad.png and final_POLICY.png in {}",
            path.display(),
            dir.display()
        );
    }
    if args.json {
        for s in &summaries {
            println!("{s}");
        }
    }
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
