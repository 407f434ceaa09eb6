//! `drystack bench fork`: how well a fork of the environment predicts a step.
//! In each episode the cross-correlation baseline chooses every placement;
//! a fork of the environment tries it first, then the environment takes it,
//! and the two outcomes are compared.

use super::Table;
use drystack::env::{EnvConfig, StackEnv};
use drystack::policy::{Baseline, BaselineKind, Policy};
use rayon::prelude::*;
use std::fmt::Write;
use std::time::Instant;

/// One step's prediction errors: the placed rock's position at rest and
/// where its controlled descent ended (m), IoU_t and AD_t; and the fork's
/// cost (s).
struct Miss {
    position: f64,
    descent: f64,
    iou: f64,
    ad: f64,
    fork_s: f64,
}

fn episode(seed: u64, rocks: usize) -> Result<Vec<Miss>, String> {
    let e = |x: drystack::env::EnvError| x.to_string();
    let mut env = StackEnv::new(EnvConfig {
        episode_length: rocks,
        ..EnvConfig::default()
    })
    .map_err(e)?;
    let (mut obs, _) = env.reset(Some(seed)).map_err(e)?;
    let mut policy = Baseline::new(BaselineKind::CrossCorrelation, seed);
    let mut out = Vec::new();
    loop {
        let a = policy.act(&obs).map_err(|x| x.to_string())?;
        let t0 = Instant::now();
        let mut fork = env.fork().map_err(e)?;
        let fork_s = t0.elapsed().as_secs_f64();
        let guess = fork.step(a).map_err(e)?;
        let real = env.step(a).map_err(e)?;
        let dist = |p: [f64; 3], q: [f64; 3]| -> f64 {
            (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt()
        };
        let rest = |env: &StackEnv| env.poses().ok().and_then(|p| p.last().map(|p| p.position));
        if let (Some(p), Some(q), Some(a), Some(b)) = (
            real.info.placed_pose,
            guess.info.placed_pose,
            rest(&env),
            rest(&fork),
        ) {
            out.push(Miss {
                position: dist(a, b),
                descent: dist(p.position, q.position),
                iou: (real.info.iou - guess.info.iou).abs(),
                ad: (real.info.ad - guess.info.ad).abs(),
                fork_s,
            });
        }
        obs = real.observation;
        if real.terminated || real.truncated {
            return Ok(out);
        }
    }
}

/// Runs `episodes` episodes of `rocks` rocks (seeds from `seed`) on the
/// held-out rocks and prints the prediction errors' median, 95th percentile
/// and maximum (and, with `json`, one JSON line).
pub fn run(episodes: usize, rocks: usize, seed: u64, json: bool) -> Result<(), String> {
    if episodes == 0 || rocks == 0 {
        return Err("--episodes and --rocks must be at least 1".into());
    }
    println!(
        "drystack bench fork: {episodes} episodes of {rocks} rocks (seeds {seed}…), cross-correlation's placements, each tried on a fork first"
    );
    let all: Vec<Vec<Miss>> = (0..episodes as u64)
        .into_par_iter()
        .map(|k| episode(seed + k, rocks))
        .collect::<Result<_, _>>()?;
    let misses: Vec<&Miss> = all.iter().flatten().collect();
    if misses.is_empty() {
        return Err("no step placed a rock".into());
    }
    let column = |f: &dyn Fn(&Miss) -> f64| -> Vec<f64> { misses.iter().map(|m| f(m)).collect() };
    let q = |v: &[f64], scale: f64| Quantiles {
        median: drystack::plan::stats::quantile(v, 0.5) * scale,
        p95: drystack::plan::stats::quantile(v, 0.95) * scale,
        max: drystack::plan::stats::quantile(v, 1.0) * scale,
    };
    let within = |mm: f64| {
        misses.iter().filter(|m| m.position * 1e3 <= mm).count() as f64 / misses.len() as f64
    };
    ForkBench {
        steps: misses.len(),
        rest_mm: q(&column(&|m| m.position), 1e3),
        descent_mm: q(&column(&|m| m.descent), 1e3),
        iou_abs: q(&column(&|m| m.iou), 1.0),
        ad_abs: q(&column(&|m| m.ad), 1.0),
        fork_ms: q(&column(&|m| m.fork_s), 1e3),
        within_1mm: within(1.0),
        within_5mm: within(5.0),
    }
    .print(json)
}

/// Median, 95th percentile and maximum.
#[derive(serde::Serialize)]
struct Quantiles {
    median: f64,
    p95: f64,
    max: f64,
}

/// What `bench fork` measures: each step's fork prediction against the step.
#[derive(serde::Serialize)]
struct ForkBench {
    steps: usize,
    rest_mm: Quantiles,
    descent_mm: Quantiles,
    iou_abs: Quantiles,
    ad_abs: Quantiles,
    fork_ms: Quantiles,
    within_1mm: f64,
    within_5mm: f64,
}

impl Table for ForkBench {
    fn table(&self) -> String {
        let mut t = format!(
            "{:<34} {:>10} {:>10} {:>10}\n",
            format!("over {} steps", self.steps),
            "median",
            "95 %",
            "max"
        );
        for (name, q) in [
            ("placed rock's rest position, mm", &self.rest_mm),
            ("end of its descent, mm", &self.descent_mm),
            ("|IoU_t difference|", &self.iou_abs),
            ("|AD_t difference|", &self.ad_abs),
            ("making the fork, ms", &self.fork_ms),
        ] {
            let _ = writeln!(
                t,
                "{name:<34} {:>10.4} {:>10.4} {:>10.4}",
                q.median, q.p95, q.max
            );
        }
        let _ = writeln!(
            t,
            "rests within 1 mm: {:.1} %, within 5 mm: {:.1} %",
            100.0 * self.within_1mm,
            100.0 * self.within_5mm
        );
        t
    }
}
