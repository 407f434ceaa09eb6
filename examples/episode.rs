//! One episode of the thesis's environment with a policy, and its table.
//!
//! ```text
//! cargo run --release --example episode -- [policy] [seed] [rocks]
//! ```
//! `policy` is `learned` (the shipped network, the default) or a baseline:
//! `random`, `random-goal`, `cross-correlation`.

use drystack::env::{EnvConfig, StackEnv};
use drystack::policy::by_name;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map_or("learned", String::as_str);
    let seed: u64 = args.get(1).map_or(Ok(1), |s| s.parse())?;
    let rocks: usize = args.get(2).map_or(Ok(30), |s| s.parse())?;
    let mut env = StackEnv::new(EnvConfig {
        episode_length: rocks,
        ..EnvConfig::default()
    })?;
    let mut policy = by_name(name, seed)?;
    let (mut obs, _) = env.reset(Some(seed))?;
    println!("{name}, seed {seed}, {rocks} rocks (held-out standard set, exact physics)");
    println!(
        "{:>3} {:>9} {:>8} {:>8} {:>8} {:>8}",
        "t", "action", "reward", "IoU_t", "AD_t", "in goal"
    );
    loop {
        // A network of several yaws decides the yaw too (0 for the baselines).
        let (action, yaw) = policy.act_with_yaw(&obs)?;
        let step = env.step_with_yaw(action, yaw)?;
        let (i, j) = action.pixel().unwrap_or_default();
        let info = &step.info;
        println!(
            "{:>3} {:>9} {:>8.4} {:>8.4} {:>8.4} {:>8}",
            info.t,
            format!("({i},{j})"),
            step.reward,
            info.iou,
            info.ad,
            info.rocks_in_goal
        );
        if step.terminated || step.truncated {
            if let Some(why) = &info.truncation {
                println!("truncated: {why}");
            }
            break;
        }
        obs = step.observation;
    }
    Ok(())
}
