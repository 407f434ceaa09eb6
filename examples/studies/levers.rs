//! The `cpu` preset's levers: the preset and, one at a time, each lever
//! undone, trained for the same wall time (child `drystack train` runs under
//! OUT/NAME) and evaluated on the same held-out episodes. A variant with a
//! result in OUT is not run again.
//!
//! ```text
//! cargo build --release
//! cargo run --release --example levers -- [MINUTES] [EPISODES] [SEED] [OUT] [ONLY,...]
//! ```
//! (defaults 10 min, 100 episodes, seed 1, `runs/levers`, every variant:
//! cpu, margin-radius-2, no-demonstrations, one-step, thesis-filters,
//! full-resolution, unscaled, thesis-epsilon; `make levers`).

mod lever_table;

use std::path::PathBuf;

fn main() -> std::process::ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, d: &str| args.get(i).map_or(d.to_string(), |s| s.clone());
    let options = (|| -> Result<lever_table::LeverOptions, String> {
        Ok(lever_table::LeverOptions {
            minutes: arg(0, "10").parse().map_err(|e| format!("MINUTES: {e}"))?,
            episodes: arg(1, "100")
                .parse()
                .map_err(|e| format!("EPISODES: {e}"))?,
            seed: arg(2, "1").parse().map_err(|e| format!("SEED: {e}"))?,
            out: PathBuf::from(arg(3, "runs/levers")),
            only: args
                .get(4)
                .map(|s| s.split(',').map(|x| x.trim().to_string()).collect()),
        })
    })();
    match options.and_then(|o| lever_table::run_levers(&o)) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("levers: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
