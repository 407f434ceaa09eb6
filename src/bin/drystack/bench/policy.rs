//! `drystack bench policy`: one decision of each baseline on one core.

use super::Table;
use drystack::env::observe::ACTION_SIDE;
use drystack::env::{Action, EnvConfig, StackEnv};
use drystack::policy::{Baseline, BaselineKind, Policy};
use rand::{Rng, SeedableRng};
use std::collections::BTreeMap;
use std::fmt::Write;
use std::time::Instant;

/// Milliseconds per decision of each baseline, by name (its JSON line's
/// keys are `NAME_ms`).
#[derive(serde::Serialize)]
struct PolicyBench {
    #[serde(flatten)]
    ms: BTreeMap<String, f64>,
    #[serde(skip)]
    order: Vec<&'static str>,
}

/// Runs `bench policy` and prints its table (and JSON line).
pub fn run(json: bool) -> Result<(), String> {
    println!(
        "drystack bench policy: one decision on a 10-rock scene, one thread, median of 5 rounds"
    );
    // Ten observations, each after a further random placement.
    let mut env = StackEnv::new(EnvConfig::default()).map_err(crate::msg)?;
    let (mut obs, _) = env.reset(Some(7)).map_err(crate::msg)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut observations = vec![obs.clone()];
    for _ in 0..9 {
        let a = Action::Flat(rng.random_range(0..ACTION_SIDE * ACTION_SIDE));
        obs = env.step(a).map_err(crate::msg)?.observation;
        observations.push(obs.clone());
    }
    let mut bench = PolicyBench {
        ms: BTreeMap::new(),
        order: Vec::new(),
    };
    for kind in BaselineKind::ALL {
        let mut p = Baseline::new(kind, 1);
        let reps = if matches!(kind, BaselineKind::Height | BaselineKind::Difference) {
            2
        } else {
            10
        };
        let mut rounds = Vec::new();
        for _ in 0..6 {
            let t0 = Instant::now();
            for _ in 0..reps {
                for o in &observations {
                    std::hint::black_box(p.decide(o).map_err(crate::msg)?);
                }
            }
            rounds.push(t0.elapsed().as_secs_f64() / (reps * observations.len()) as f64);
        }
        // The first round warms caches up.
        let median = drystack::plan::stats::quantile(&rounds[1..], 0.5);
        bench.ms.insert(format!("{}_ms", kind.name()), median * 1e3);
        bench.order.push(kind.name());
    }
    bench.print(json)
}

impl Table for PolicyBench {
    fn table(&self) -> String {
        let mut t = format!(
            "{:<20} {:>14} {:>14}\n",
            "policy", "ms/decision", "decisions/s"
        );
        for name in &self.order {
            let ms = self.ms[&format!("{name}_ms")];
            let _ = writeln!(t, "{:<20} {:>14.3} {:>14.0}", name, ms, 1e3 / ms);
        }
        t
    }
}
