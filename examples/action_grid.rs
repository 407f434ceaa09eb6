//! What the network's coarser action grid costs a policy that could place on
//! every pixel: cross-correlation choosing on the full 97 × 97 grid against
//! the same rule on the 49 × 49 grid of a network observing at twice the
//! thesis's pixel (`Baseline::decide_on_grid`, the placement at (2i, 2j)).
//! An experiment for `docs/imitation.md`.
//!
//! ```text
//! cargo run --release --example action_grid -- [EPISODES] [FIRST SEED]
//! ```
//! Episodes are seeded FIRST SEED, FIRST SEED + 1, … (default 100 from 1, the
//! acceptance episodes: held-out rocks, exact physics, T = 30).

use drystack::env::{Action, EnvConfig, StackEnv};
use drystack::policy::baselines::{Baseline, BaselineKind};

/// Mean and standard deviation.
fn stats(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    (
        m,
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt(),
    )
}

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
    println!("| action grid | IoU_30 | AD_30 |");
    println!("|---|---|---|");
    for (slot, name) in ["97 × 97 (every pixel)", "49 × 49 (every second pixel)"]
        .iter()
        .enumerate()
    {
        let iou: Vec<f64> = finals[slot].iter().map(|f| f.0).collect();
        let ad: Vec<f64> = finals[slot].iter().map(|f| f.1).collect();
        let ((mi, si), (ma, sa)) = (stats(&iou), stats(&ad));
        println!("| {name} | {mi:.4} ± {si:.4} | {ma:.4} ± {sa:.4} |");
    }
    let diff = |k: usize| -> (f64, f64) {
        let d: Vec<f64> = finals[1]
            .iter()
            .zip(&finals[0])
            .map(|(c, f)| if k == 0 { c.0 - f.0 } else { c.1 - f.1 })
            .collect();
        let (m, sd) = stats(&d);
        (m, sd / (d.len().max(2) as f64 - 1.0).sqrt())
    };
    let ((di, ei), (da, ea)) = (diff(0), diff(1));
    println!(
        "coarse − full, paired: IoU_30 {di:+.4} ± {ei:.4} (standard error), AD_30 {da:+.4} ± {ea:.4}"
    );
    Ok(())
}
