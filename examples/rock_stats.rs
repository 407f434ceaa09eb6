//! Shape statistics of generated rocks: mean ± std over `COUNT` rocks per
//! irregularity, with the minimum-volume box ("tight") and measured as the
//! reference measured (trimesh 5's `bounding_box_oriented`, "reference").
//! With `--dir DIR` it measures a folder's `GG_III.urdf` rocks instead.
//!
//! ```text
//! cargo run --release --example rock_stats -- 500 0.5 0.75 1.0
//! cargo run --release --example rock_stats -- --dir ../shared/fixtures/rocks 50 75 100
//! ```

use drystack::rock::{Rock, RockParams, ShapeStats};
use rayon::prelude::*;

fn mean_std(v: &[f64]) -> (f64, f64) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
    (m, s)
}

fn row(label: &str, measure: &str, stats: &[ShapeStats]) {
    let col = |f: &dyn Fn(&ShapeStats) -> f64| mean_std(&stats.iter().map(f).collect::<Vec<_>>());
    let v = col(&|x| x.vertices as f64);
    let vol = col(&|x| x.volume * 1e6);
    let r = col(&|x| x.rectangularity);
    let a = col(&|x| x.aspect);
    let l = col(&|x| x.largest_extent);
    println!(
        "| {label} | {measure} | {:.1} ± {:.1} | {:.0} ± {:.0} | {:.3} ± {:.3} | {:.2} ± {:.2} | {:.3} ± {:.3} |",
        v.0, v.1, vol.0, vol.1, r.0, r.1, a.0, a.1, l.0, l.1
    );
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let dir = if args.first().is_some_and(|a| a == "--dir") {
        args.remove(0);
        Some(std::path::PathBuf::from(args.remove(0)))
    } else {
        None
    };
    println!(
        "| rocks | box | vertices | volume cm³ | rectangularity | aspect | largest extent m |"
    );
    println!("|---|---|---|---|---|---|---|");
    match dir {
        Some(dir) => {
            for group in &args {
                let rocks: Vec<Rock> = (0..10_000)
                    .map(|i| dir.join(format!("{group}_{i:03}.urdf")))
                    .take_while(|p| p.is_file())
                    .collect::<Vec<_>>()
                    .par_iter()
                    .map(|p| Rock::from_urdf(p, false).expect("read rock"))
                    .collect();
                let label = format!("{group} ({})", rocks.len());
                row(
                    &label,
                    "tight",
                    &rocks.iter().map(Rock::stats).collect::<Vec<_>>(),
                );
                row(
                    &label,
                    "reference",
                    &rocks.iter().map(Rock::reference_stats).collect::<Vec<_>>(),
                );
            }
        }
        None => {
            let count: u64 = args.first().and_then(|s| s.parse().ok()).unwrap_or(500);
            for s in args
                .iter()
                .skip(1)
                .map(|s| s.parse::<f64>().expect("irregularity"))
            {
                let rocks: Vec<Rock> = (0..count)
                    .into_par_iter()
                    .map(|i| {
                        Rock::generate(format!("{i}"), &RockParams::thesis(s, 1000 + i)).unwrap()
                    })
                    .collect();
                let label = format!("ς = {s:.2} ({count})");
                row(
                    &label,
                    "tight",
                    &rocks.iter().map(Rock::stats).collect::<Vec<_>>(),
                );
                row(
                    &label,
                    "reference",
                    &rocks.iter().map(Rock::reference_stats).collect::<Vec<_>>(),
                );
            }
        }
    }
}
