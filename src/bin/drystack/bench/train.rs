//! `drystack bench train`: the cpu preset's learning rounds under each
//! split of the cores between collectors and the learner.

use super::Table;
use drystack::bullet::PhysicsMode;
use std::fmt::Write;

/// One split's rates.
#[derive(serde::Serialize)]
struct Row {
    collectors: usize,
    learner_threads: usize,
    updates_per_s: f64,
    transitions_per_s: f64,
}

impl Row {
    fn line(&self) -> String {
        format!(
            "{:>10} {:>15} {:>10.3} {:>14.2} {:>18.0}",
            self.collectors,
            self.learner_threads,
            self.updates_per_s,
            self.transitions_per_s,
            1000.0 / self.updates_per_s
        )
    }
}

/// What `bench train` measures.
#[derive(serde::Serialize)]
struct TrainBench {
    physics: &'static str,
    splits: Vec<Row>,
}

impl Table for TrainBench {
    fn table(&self) -> String {
        let mut t = format!(
            "{:>10} {:>15} {:>10} {:>14} {:>18}\n",
            "collectors", "learner threads", "updates/s", "transitions/s", "s per 1000 updates"
        );
        for r in &self.splits {
            let _ = writeln!(t, "{}", r.line());
        }
        t.push_str("the cpu preset collects 4 transitions per update, so a faster split also gathers more\n");
        t
    }
}

/// `bench train`: updates/s and transitions/s of the cpu preset's learning
/// rounds for each split of the cores.
pub fn run(updates: u64, physics: PhysicsMode, json: bool) -> Result<(), String> {
    if updates == 0 {
        return Err("--updates must be at least 1".into());
    }
    let exe = std::env::current_exe().map_err(|e| format!("{e}"))?;
    let base = std::env::temp_dir().join(format!("drystack-bench-train-{}", std::process::id()));
    println!(
        "drystack bench train: cpu preset, {updates} updates per split after a 200-transition warm-up, collectors on {physics} physics"
    );
    let mut rows = Vec::new();
    for (collectors, threads) in [(1usize, 2usize), (2, 2), (1, 1), (2, 1)] {
        let dir = base.join(format!("c{collectors}-t{threads}"));
        let _ = std::fs::remove_dir_all(&dir);
        let out = std::process::Command::new(&exe)
            .env("RAYON_NUM_THREADS", threads.to_string())
            .args(["train", "--preset", "cpu", "--out"])
            .arg(&dir)
            .args([
                "--updates",
                &updates.to_string(),
                "--eval-period",
                &updates.to_string(),
            ])
            .args([
                "--eval-episodes",
                "1",
                "--demo-transitions",
                "0",
                "--warmup",
                "200",
            ])
            .args(["--collectors", &collectors.to_string()])
            .args(["--physics", physics.name()])
            .output()
            .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
        if !out.status.success() {
            return Err(format!(
                "train with {collectors} collectors and {threads} learner threads failed: {}",
                String::from_utf8_lossy(&out.stderr)
            ));
        }
        let timing: serde_json::Value = std::fs::read_to_string(dir.join("timing.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .ok_or("the training run wrote no timing.json")?;
        let u = timing["learning_rounds"]["updates_per_s"]
            .as_f64()
            .unwrap_or(f64::NAN);
        let t = timing["learning_rounds"]["transitions_per_s"]
            .as_f64()
            .unwrap_or(f64::NAN);
        let row = Row {
            collectors,
            learner_threads: threads,
            updates_per_s: u,
            transitions_per_s: t,
        };
        eprintln!("{}", row.line());
        rows.push(row);
        let _ = std::fs::remove_dir_all(&dir);
    }
    let _ = std::fs::remove_dir_all(&base);
    TrainBench {
        physics: physics.name(),
        splits: rows,
    }
    .print(json)
}
