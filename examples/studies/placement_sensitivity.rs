//! How much a placement's simulated outcome changes when the placement moves
//! by one action pixel or turns by a few degrees: the planner's choice
//! against its neighbours, beside the spread over the planner's own
//! candidates. If neighbours differ as much as candidates do, the ranking
//! the planner finds is not in the maps at their resolution, and no network
//! learns it from them. A study of the research log (`README.md` here).
//!
//! ```text
//! cargo run --release --example placement_sensitivity -- [EPISODES] [STEPS]
//! ```
//! Episodes are seeded 1000, 1001, … (the tuning episodes, held-out rocks,
//! exact physics); the first STEPS steps of each are examined.

use drystack::env::{Action, EnvConfig, StackEnv};
use drystack::plan::stats::mean_std as stats;
use drystack::plan::{Lookahead, LookaheadConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let episodes: u64 = args.get(1).map_or(Ok(4), |s| s.parse())?;
    let steps: usize = args.get(2).map_or(Ok(10), |s| s.parse())?;
    let config = LookaheadConfig::default();
    let (mut spread_cand, mut spread_near, mut drop_near, mut same) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut shift_px, mut turn_deg) = (Vec::new(), Vec::new());
    for e in 0..episodes {
        let seed = 1000 + e;
        let mut env = StackEnv::new(EnvConfig::default())?;
        env.reset(Some(seed))?;
        let planner = Lookahead::new(config.clone(), seed)?;
        for _ in 0..steps {
            let plan = planner.plan(&env)?;
            let scores: Vec<f64> = plan
                .candidates
                .iter()
                .map(|c| c.score)
                .filter(|s| s.is_finite())
                .collect();
            spread_cand.push(stats(&scores).1);
            let (i, j) = plan.action.pixel().ok_or("the plan has no pixel")?;
            let snapshot = env.snapshot()?;
            let outcome = |a: Action, yaw: f64| -> Result<f64, Box<dyn std::error::Error>> {
                let mut fork = snapshot.fork()?;
                let step = fork.step_with_yaw(a, yaw)?;
                Ok(config.score(&step.info))
            };
            // The plan's own placement, simulated again on a fresh fork.
            let again = outcome(plan.action, plan.yaw)?;
            same.push((again - plan.score).abs());
            let mut near = Vec::new();
            for (di, dj) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                let (a, b) = (i as i64 + di, j as i64 + dj);
                if (0..97).contains(&a) && (0..97).contains(&b) {
                    let s = outcome(Action::Pixel(a as usize, b as usize), plan.yaw)?;
                    shift_px.push(plan.score - s);
                    near.push(s);
                }
            }
            for d in [-3.0f64, 3.0] {
                let s = outcome(plan.action, plan.yaw + d.to_radians())?;
                turn_deg.push(plan.score - s);
                near.push(s);
            }
            let (m, sd) = stats(&near);
            spread_near.push(sd);
            drop_near.push(plan.score - m);
            Lookahead::execute(&plan, &mut env)?;
        }
        eprintln!("episode {seed} done");
    }
    let mean = |v: &[f64]| stats(v).0;
    println!(
        "{} states: score std over the planner's candidates {:.4}; over its choice's 6 neighbours (±1 px, ±3°) {:.4}",
        spread_cand.len(),
        mean(&spread_cand),
        mean(&spread_near)
    );
    println!(
        "the choice scores above its neighbours by {:.4} on average (±1 px: {:.4}, ±3°: {:.4}); its own placement simulated again differs by {:.2e}",
        mean(&drop_near),
        mean(&shift_px),
        mean(&turn_deg),
        mean(&same)
    );
    Ok(())
}
