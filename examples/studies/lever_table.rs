//! What the two lever studies share (`levers.rs`, `imitation_levers.rs`):
//! the `cpu` preset's levers run as `drystack train` children, the
//! baselines measured once, each variant's result kept so that an
//! interrupted study goes on where it stopped, and the table.

use drystack::env::EnvConfig;
use drystack::learn::train::{evaluate, EvalResult};
use drystack::learn::TrainConfig;
use drystack::policy::qnet::QPolicy;
use drystack::policy::{Baseline, BaselineKind};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// An error as one line with its causes.
pub fn msg<E: std::error::Error + 'static>(e: E) -> String {
    drystack::report(&e)
}

/// What the `cpu` preset's lever study measures: its options.
pub struct LeverOptions {
    /// Training wall time per variant, min.
    pub minutes: f64,
    /// Evaluation episodes (held-out rocks, seeds `seed`, `seed` + 1, …).
    pub episodes: usize,
    /// Seed of the first evaluation episode (the training seed is 1).
    pub seed: u64,
    /// Folder of the runs, their logs and the results.
    pub out: PathBuf,
    /// Only these variants (default: all).
    pub only: Option<Vec<String>>,
}

/// One variant's outcome, kept in `OUT/NAME/result.json` so that an
/// interrupted study goes on where it stopped.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct LeverResult {
    pub name: String,
    pub differs: String,
    pub minutes: f64,
    pub updates: u64,
    pub eval: EvalResult,
}

pub fn stderr_of(e: &EvalResult) -> (f64, f64) {
    let n = (e.episodes.max(2) - 1) as f64;
    (e.iou_std / n.sqrt(), e.ad_std / n.sqrt())
}

/// Runs the `cpu` preset's study; prints a table and writes `OUT/levers.md` and `OUT/levers.json`.
pub fn run_levers(o: &LeverOptions) -> Result<(), String> {
    if !(o.minutes.is_finite() && o.minutes > 0.0) || o.episodes == 0 {
        return Err("--minutes must be positive and --episodes at least 1".into());
    }
    let variants = TrainConfig::cpu_levers();
    check_only(o.only.as_deref(), &variants)?;
    std::fs::create_dir_all(&o.out).map_err(|e| format!("{}: {e}", o.out.display()))?;
    // The study runs each variant as a `drystack train` child: the release
    // binary beside this example, or the one DRYSTACK names.
    let exe = std::env::var_os("DRYSTACK")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("target/release/drystack"));
    if !exe.is_file() {
        return Err(format!(
            "{} not found: build it with `cargo build --release` or set DRYSTACK",
            exe.display()
        ));
    }
    let eval_env = EnvConfig::default();
    let baselines = baselines(&o.out, &eval_env, o.episodes, o.seed)?;
    let mut results: Vec<LeverResult> = Vec::new();
    for (name, differs, mut config) in variants {
        if o.only
            .as_ref()
            .is_some_and(|v| !v.iter().any(|n| n == name))
        {
            continue;
        }
        let dir = o.out.join(name);
        let result_path = dir.join("result.json");
        if let Some(r) = std::fs::read_to_string(&result_path)
            .ok()
            .and_then(|t| serde_json::from_str::<LeverResult>(&t).ok())
            .filter(|r| r.minutes == o.minutes && r.eval.episodes == o.episodes)
        {
            eprintln!("{name}: measured before ({})", result_path.display());
            results.push(r);
            continue;
        }
        // A run cut short leaves checkpoints behind: start it again.
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        // No evaluation inside the run: its time goes to learning.
        config.eval_period = 1_000_000;
        config.updates = 1_000_000;
        config.eval_episodes = 1;
        let cfg_path = dir.join("settings.json");
        drystack::learn::write_json(&cfg_path, &config).map_err(msg)?;
        eprintln!("{name} ({differs}): training for {} min", o.minutes);
        let log = std::fs::File::create(dir.join("train.log"))
            .map_err(|e| format!("{}: {e}", dir.display()))?;
        let t0 = Instant::now();
        let status = std::process::Command::new(&exe)
            .args(["train", "--seed", "1", "--config"])
            .arg(&cfg_path)
            .arg("--out")
            .arg(&dir)
            .args(["--hours", &format!("{}", o.minutes / 60.0)])
            .stdout(std::process::Stdio::null())
            .stderr(log)
            .status()
            .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
        if !status.success() {
            return Err(format!(
                "{name}: training failed ({status}); see {}",
                dir.join("train.log").display()
            ));
        }
        let updates = drystack::learn::checkpoint::list(&dir.join("checkpoints"))
            .last()
            .map_or(0, |(u, _)| *u);
        let policy = QPolicy::load(&dir.join("last.safetensors")).map_err(|e| e.to_string())?;
        let eval = evaluate(&eval_env, o.episodes, o.seed, name, &|_| {
            Box::new(policy.clone())
        })
        .map_err(msg)?;
        eprintln!(
            "{name}: {updates} updates in {:.1} min; IoU_30 {:.3}, AD_30 {:.3}",
            t0.elapsed().as_secs_f64() / 60.0,
            eval.iou,
            eval.ad
        );
        let r = LeverResult {
            name: name.into(),
            differs: differs.into(),
            minutes: o.minutes,
            updates,
            eval,
        };
        drystack::learn::write_json(&result_path, &r).map_err(msg)?;
        results.push(r);
    }
    let title = format!(
        "Levers of the `cpu` preset: each variant trained {} min (seed 1), then its network \
         evaluated greedily on {} held-out episodes (seed {}); ± is one standard error.",
        o.minutes, o.episodes, o.seed
    );
    report(&o.out, "levers", &title, &baselines, &results)
}

/// Each name of `only` is one of `variants`'.
fn check_only(
    only: Option<&[String]>,
    variants: &[(&'static str, &'static str, TrainConfig)],
) -> Result<(), String> {
    for name in only.unwrap_or_default() {
        if !variants.iter().any(|(n, _, _)| n == name) {
            let names: Vec<&str> = variants.iter().map(|v| v.0).collect();
            return Err(format!(
                "unknown variant {name:?} (one of {})",
                names.join(", ")
            ));
        }
    }
    Ok(())
}

/// Random-goal and cross-correlation on the study's episodes, measured once.
pub fn baselines(
    out: &Path,
    env: &EnvConfig,
    episodes: usize,
    seed: u64,
) -> Result<Vec<EvalResult>, String> {
    let path = out.join("baselines.json");
    if let Some(b) = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str::<Vec<EvalResult>>(&t).ok())
        .filter(|b| b.iter().all(|r| r.episodes == episodes))
    {
        return Ok(b);
    }
    let mut b = Vec::new();
    for kind in [BaselineKind::RandomGoal, BaselineKind::CrossCorrelation] {
        eprintln!("measuring {} on {episodes} episodes", kind.name());
        b.push(
            evaluate(env, episodes, seed, kind.name(), &|s| {
                Box::new(Baseline::new(kind, s))
            })
            .map_err(msg)?,
        );
    }
    drystack::learn::write_json(&path, &b).map_err(msg)?;
    Ok(b)
}

/// Prints the study's table under `title` and writes `OUT/STEM.md` and `OUT/STEM.json`.
pub fn report(
    out: &Path,
    stem: &str,
    title: &str,
    baselines: &[EvalResult],
    results: &[LeverResult],
) -> Result<(), String> {
    let mut md = format!(
        "{title}\n\n| variant | differs | updates | IoU_30 | AD_30 |\n|---|---|---:|---:|---:|\n"
    );
    for b in baselines {
        let (si, sa) = stderr_of(b);
        md.push_str(&format!(
            "| {} | (baseline) | | {:.3} ± {:.3} | {:.3} ± {:.3} |\n",
            b.policy, b.iou, si, b.ad, sa
        ));
    }
    for r in results {
        let (si, sa) = stderr_of(&r.eval);
        md.push_str(&format!(
            "| {} | {} | {} | {:.3} ± {:.3} | {:.3} ± {:.3} |\n",
            r.name, r.differs, r.updates, r.eval.iou, si, r.eval.ad, sa
        ));
    }
    println!("{md}");
    drystack::rock::write_atomic(&out.join(format!("{stem}.md")), md.as_bytes())
        .map_err(|e| e.message)?;
    let json = serde_json::json!({"baselines": baselines, "variants": results});
    drystack::rock::write_atomic(
        &out.join(format!("{stem}.json")),
        json.to_string().as_bytes(),
    )
    .map_err(|e| e.message)
}
