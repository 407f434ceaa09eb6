//! Shape statistics of generated rocks: mean ± std over `COUNT` rocks per irregularity.
//!
//! ```text
//! cargo run --release --example rock_stats -- 500 0.5 0.75 1.0
//! ```

use drystack::rock::{Rock, RockParams, ShapeStats};
use rayon::prelude::*;

fn mean_std(v: &[f64]) -> (f64, f64) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
    (m, s)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let count: u64 = args.first().and_then(|s| s.parse().ok()).unwrap_or(500);
    let levels: Vec<f64> = if args.len() > 1 {
        args[1..]
            .iter()
            .map(|s| s.parse().expect("irregularity"))
            .collect()
    } else {
        vec![0.5, 0.75, 1.0]
    };
    println!("| ς | vertices | volume cm³ | rectangularity | aspect | largest extent m |");
    println!("|---|---|---|---|---|---|");
    for s in levels {
        let stats: Vec<ShapeStats> = (0..count)
            .into_par_iter()
            .map(|i| {
                Rock::generate(format!("{i}"), &RockParams::thesis(s, 1000 + i))
                    .unwrap()
                    .stats()
            })
            .collect();
        let col =
            |f: &dyn Fn(&ShapeStats) -> f64| mean_std(&stats.iter().map(f).collect::<Vec<_>>());
        let v = col(&|x| x.vertices as f64);
        let vol = col(&|x| x.volume * 1e6);
        let r = col(&|x| x.rectangularity);
        let a = col(&|x| x.aspect);
        let l = col(&|x| x.largest_extent);
        println!(
            "| {s:.2} | {:.1} ± {:.1} | {:.0} ± {:.0} | {:.3} ± {:.3} | {:.2} ± {:.2} | {:.3} ± {:.3} |",
            v.0, v.1, vol.0, vol.1, r.0, r.1, a.0, a.1, l.0, l.1
        );
    }
}
