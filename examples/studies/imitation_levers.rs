//! The imitation levers: imitation with its defaults against
//! itself with one lever undone at a time (a target left out, one yaw, half
//! the labels), each trained for the same wall time on the same labels and
//! evaluated on the same held-out episodes. DAgger's lever is the pipeline's
//! round 1 against its round 0 (`README.md` here, "The imitation levers").
//!
//! ```text
//! cargo run --release --example imitation_levers -- LABELS [MINUTES] [EPISODES] [SEED] [OUT]
//! ```
//! (defaults 20 min, 100 episodes, seed 1, `runs/imitation-levers`; `make
//! imitation-levers`).

// The `cpu` preset's half of the shared module is not used here.
#[allow(dead_code)]
mod lever_table;

use drystack::env::EnvConfig;
use drystack::learn::imitate::{imitate, ImitateConfig, ImitateOptions};
use drystack::learn::labels::Manifest;
use drystack::learn::train::evaluate;
use drystack::policy::qnet::QPolicy;
use lever_table::{baselines, msg, report, LeverResult};
use std::path::{Path, PathBuf};

/// The variants: name, what differs, the settings, and the share of the
/// label shards learned from.
fn variants() -> Vec<(&'static str, &'static str, ImitateConfig, f64)> {
    let d = ImitateConfig::default();
    let with = |f: &dyn Fn(&mut ImitateConfig)| {
        let mut c = d.clone();
        f(&mut c);
        c
    };
    vec![
        ("imitate", "the defaults", d.clone(), 1.0),
        (
            "no-score-targets",
            "no regression on the candidates' scores",
            with(&|c| c.score_weight = 0.0),
            1.0,
        ),
        (
            "no-choice",
            "no cross-entropy on the teacher's preference",
            with(&|c| c.choice_weight = 0.0),
            1.0,
        ),
        (
            "no-value",
            "no regression on the value",
            with(&|c| c.value_weight = 0.0),
            1.0,
        ),
        (
            "one-yaw",
            "n = 1: the thesis's unrotated actions",
            with(&|c| c.net.yaws = 1),
            1.0,
        ),
        (
            "half-labels",
            "the first half of the label shards",
            d.clone(),
            0.5,
        ),
        (
            "mirrors",
            "(not in the defaults) each state learnt as one of its four mirror images",
            with(&|c| c.mirrors = true),
            1.0,
        ),
    ]
}

/// The first `share` of `labels`' shards as a label folder of its own
/// (hard links and a trimmed manifest in `dir`).
fn subset(labels: &Path, share: f64, dir: &Path) -> Result<PathBuf, String> {
    let text = std::fs::read_to_string(labels.join("manifest.json"))
        .map_err(|e| format!("{}: {e}", labels.display()))?;
    let mut m: Manifest = serde_json::from_str(&text).map_err(|e| e.to_string())?;
    m.shards
        .truncate(((m.shards.len() as f64) * share).ceil() as usize);
    let out = dir.join("labels");
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    for s in &m.shards {
        let to = out.join(&s.file);
        if !to.exists() {
            std::fs::hard_link(labels.join(&s.file), &to)
                .or_else(|_| std::fs::copy(labels.join(&s.file), &to).map(|_| ()))
                .map_err(|e| format!("{}: {e}", to.display()))?;
        }
    }
    drystack::learn::write_json(&out.join("manifest.json"), &m).map_err(msg)?;
    Ok(out)
}

fn main() -> std::process::ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(labels) = args.first() else {
        eprintln!("usage: imitation_levers LABELS [MINUTES] [EPISODES] [SEED] [OUT]");
        return std::process::ExitCode::from(2);
    };
    let parsed = (|| -> Result<(f64, usize, u64), String> {
        let num = |i: usize, d: &str| args.get(i).map_or(d.to_string(), |s| s.clone());
        Ok((
            num(1, "20").parse().map_err(|e| format!("MINUTES: {e}"))?,
            num(2, "100")
                .parse()
                .map_err(|e| format!("EPISODES: {e}"))?,
            num(3, "1").parse().map_err(|e| format!("SEED: {e}"))?,
        ))
    })();
    let out = PathBuf::from(args.get(4).map_or("runs/imitation-levers", |s| s.as_str()));
    match parsed.and_then(|(m, e, s)| run(Path::new(labels), m, e, s, &out)) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("imitation_levers: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Runs the study: `minutes` of training per variant on `labels`, then
/// `episodes` held-out episodes from `seed`; a variant measured before (its
/// `result.json`) is not run again.
fn run(labels: &Path, minutes: f64, episodes: usize, seed: u64, out: &Path) -> Result<(), String> {
    if !(minutes.is_finite() && minutes > 0.0) || episodes == 0 {
        return Err("--minutes must be positive and --episodes at least 1".into());
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let env = EnvConfig::default();
    let base = baselines(out, &env, episodes, seed)?;
    let mut results = Vec::new();
    for (name, differs, mut config, share) in variants() {
        let dir = out.join(name);
        let result_path = dir.join("result.json");
        if let Some(r) = std::fs::read_to_string(&result_path)
            .ok()
            .and_then(|t| serde_json::from_str::<LeverResult>(&t).ok())
            .filter(|r| r.minutes == minutes && r.eval.episodes == episodes)
        {
            eprintln!("{name}: measured before ({})", result_path.display());
            results.push(r);
            continue;
        }
        // A run cut short leaves checkpoints behind: start it again.
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let folder = if share < 1.0 {
            subset(labels, share, &dir)?
        } else {
            labels.to_path_buf()
        };
        // One evaluation, at the end: the time goes to learning.
        config.eval_every = u64::MAX / 2;
        config.eval_episodes = 1;
        eprintln!("{name} ({differs}): training for {minutes} min");
        let state = imitate(
            &config,
            &ImitateOptions {
                out: dir.join("run"),
                labels: vec![folder],
                updates: u64::MAX / 4,
                seconds: Some(minutes * 60.0),
                resume: false,
                init: None,
                threads: None,
            },
            &(),
        )
        .map_err(msg)?;
        let policy = QPolicy::load(&dir.join("run").join("last.safetensors")).map_err(msg)?;
        let eval =
            evaluate(&env, episodes, seed, name, &|_| Box::new(policy.clone())).map_err(msg)?;
        eprintln!(
            "{name}: {} updates; IoU_30 {:.3}, AD_30 {:.3}",
            state.updates, eval.iou, eval.ad
        );
        let r = LeverResult {
            name: name.into(),
            differs: differs.into(),
            minutes,
            updates: state.updates,
            eval,
        };
        drystack::learn::write_json(&result_path, &r).map_err(msg)?;
        results.push(r);
    }
    let title = format!(
        "Levers of imitation: each variant trained {minutes} min on {} (seed 1), then its \
         network evaluated greedily on {episodes} held-out episodes (seed {seed}); ± is one \
         standard error.",
        labels.display()
    );
    report(out, "imitation-levers", &title, &base, &results)
}
