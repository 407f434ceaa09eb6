//! How much of a label folder's value targets a value network explains:
//! the spread of the targets (the mean square error of predicting their
//! mean) for `imitate --value-steps K`, beside which a run's value loss
//! reads (the research log, `README.md` here, "Expert iteration").
//!
//! cargo run --release --example value_spread -- LABELS [K...]

use drystack::learn::imitate::value_targets;
use drystack::learn::labels::read_all;

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = args.first().ok_or("usage: value_spread LABELS [K...]")?;
    let (manifest, shards) =
        read_all(std::path::Path::new(dir)).map_err(|e| drystack::report(&e))?;
    let w = (
        manifest.settings.planner.iou_weight,
        manifest.settings.planner.ad_weight,
    );
    let steps: Vec<Option<usize>> = match args.len() {
        1 => vec![None, Some(1), Some(3)],
        _ => args[1..]
            .iter()
            .map(|k| k.parse().map(Some).map_err(|e| format!("{k}: {e}")))
            .collect::<Result<_, _>>()?,
    };
    println!("| target | states | mean | spread (mean square about the mean) |");
    println!("|---|---:|---:|---:|");
    for k in steps {
        // The planner asks V of states after a placement only (t ≥ 1).
        let targets: Vec<f64> = shards
            .iter()
            .flat_map(|s| value_targets(&s.states, w, k).into_iter().skip(1))
            .map(f64::from)
            .collect();
        let n = targets.len() as f64;
        let mean = targets.iter().sum::<f64>() / n;
        let spread = targets.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        let name = k.map_or("final score".to_string(), |k| {
            format!("next {k} placements")
        });
        println!("| {name} | {} | {mean:.4} | {spread:.5} |", targets.len());
    }
    Ok(())
}
