//! Shape statistics of a folder of URDF rocks, grouped by name prefix.
//!
//! ```text
//! cargo run --release --example dir_stats -- DIR [PREFIX ...]
//! ```

use drystack::rock::{Rock, ShapeStats};

fn mean_std(v: &[f64]) -> (f64, f64) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
    (m, s)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = std::path::PathBuf::from(args.first().expect("DIR"));
    for prefix in &args[1..] {
        let mut stats: Vec<ShapeStats> = Vec::new();
        for i in 0..10_000 {
            let p = dir.join(format!("{prefix}_{i:03}.urdf"));
            if !p.is_file() {
                break;
            }
            match Rock::from_urdf(&p, false) {
                Ok(r) => stats.push(r.stats()),
                Err(e) => eprintln!("{e}"),
            }
        }
        let col =
            |f: &dyn Fn(&ShapeStats) -> f64| mean_std(&stats.iter().map(f).collect::<Vec<_>>());
        let v = col(&|x| x.vertices as f64);
        let vol = col(&|x| x.volume * 1e6);
        let r = col(&|x| x.rectangularity);
        let a = col(&|x| x.aspect);
        let l = col(&|x| x.largest_extent);
        println!(
            "| {prefix} ({}) | {:.1} ± {:.1} | {:.0} ± {:.0} | {:.3} ± {:.3} | {:.2} ± {:.2} | {:.3} ± {:.3} |",
            stats.len(), v.0, v.1, vol.0, vol.1, r.0, r.1, a.0, a.1, l.0, l.1
        );
    }
}
