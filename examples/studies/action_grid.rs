//! What the network's coarser action grid costs a policy that could place on
//! every pixel: cross-correlation choosing on the full 97 × 97 grid against
//! the same rule on the 49 × 49 grid of a network observing at twice the
//! thesis's pixel (`Baseline::decide_on_grid`, the placement at (2i, 2j)).
//! A study of the research log (`README.md` here).
//!
//! ```text
//! cargo run --release --example action_grid -- [EPISODES] [FIRST SEED]
//! ```
//! Episodes are seeded FIRST SEED, FIRST SEED + 1, … (default 100 from 1, the
//! acceptance episodes: held-out rocks, exact physics, T = 30).

use drystack::env::{Action, EnvConfig, StackEnv};
use drystack::plan::stats::{mean_std, Paired};
use drystack::policy::baselines::{Baseline, BaselineKind};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let episodes: u64 = args.get(1).map_or(Ok(100), |s| s.parse())?;
    let first: u64 = args.get(2).map_or(Ok(1), |s| s.parse())?;
    let mut finals: Vec<Vec<(f64, f64)>> = vec![Vec::new(), Vec::new()];
    for e in 0..episodes {
        let seed = first + e;
        for (slot, factor) in [1usize, 2].into_iter().enumerate() {
            let mut env = StackEnv::new(EnvConfig::default())?;
            let (mut obs, _) = env.reset(Some(seed))?;
            let mut policy = Baseline::new(BaselineKind::CrossCorrelation, seed);
            let last = loop {
                let (i, j) = policy.decide_on_grid(&obs, factor)?;
                let step = env.step(Action::Pixel(i * factor, j * factor))?;
                if step.terminated || step.truncated {
                    break step.info;
                }
                obs = step.observation;
            };
            finals[slot].push((last.iou, last.ad));
        }
        eprintln!("episode {seed} done");
    }
    let metric = |slot: usize, k: usize| -> Vec<f64> {
        finals[slot]
            .iter()
            .map(|f| if k == 0 { f.0 } else { f.1 })
            .collect()
    };
    println!("| action grid | IoU_30 | AD_30 |");
    println!("|---|---|---|");
    for (slot, name) in ["97 × 97 (every pixel)", "49 × 49 (every second pixel)"]
        .iter()
        .enumerate()
    {
        let ((mi, si), (ma, sa)) = (mean_std(&metric(slot, 0)), mean_std(&metric(slot, 1)));
        println!("| {name} | {mi:.4} ± {si:.4} | {ma:.4} ± {sa:.4} |");
    }
    let (iou, ad) = (
        Paired::of(&metric(0, 0), &metric(1, 0)),
        Paired::of(&metric(0, 1), &metric(1, 1)),
    );
    let ((di, ei), (da, ea)) = ((iou.mean, iou.sem), (ad.mean, ad.sem));
    println!(
        "coarse − full, paired: IoU_30 {di:+.4} ± {ei:.4} (standard error), AD_30 {da:+.4} ± {ea:.4}"
    );
    Ok(())
}
