//! `drystack generate`: rocks as OBJ + URDF files, and a CSV of their shapes.

use clap::Args;
use drystack::rock::{write_atomic, RockSet};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(Args)]
pub struct GenerateArgs {
    /// Irregularity ς in (0, 1]: one value, a list (0.5,0.75) or a range START:END:STEP (0.5:1.0:0.05).
    #[arg(long)]
    irregularity: String,
    /// Rocks per irregularity.
    #[arg(long)]
    count: usize,
    /// Seed of the set (rock i of group g gets its own seed from it).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Subdivisions of the box mesh.
    #[arg(long, default_value_t = 3)]
    subdivisions: u32,
    /// Radius r_max of the initial box's bounding sphere, m.
    #[arg(long, default_value_t = 0.0625)]
    radius: f64,
}

/// Parses `0.75`, `0.5,0.75` or `0.5:1.0:0.05` (inclusive).
pub fn parse_irregularities(s: &str) -> Result<Vec<f64>, String> {
    let num = |t: &str| -> Result<f64, String> {
        t.trim()
            .parse::<f64>()
            .map_err(|_| format!("--irregularity: {t:?} is not a number"))
    };
    let values = if s.contains(':') {
        let parts: Vec<&str> = s.split(':').collect();
        if parts.len() != 3 {
            return Err(format!(
                "--irregularity: a range is START:END:STEP, got {s:?}"
            ));
        }
        let (a, b, step) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
        if step.is_nan() || step <= 0.0 || b < a {
            return Err(format!(
                "--irregularity: {s:?} needs STEP > 0 and END >= START"
            ));
        }
        let n = ((b - a) / step + 1e-9).floor() as usize + 1;
        (0..n)
            .map(|k| ((a + k as f64 * step) * 1e9).round() / 1e9)
            .collect()
    } else {
        s.split(',').map(num).collect::<Result<Vec<_>, _>>()?
    };
    for &v in &values {
        if !(v > 0.0 && v <= 1.0) {
            return Err(format!("--irregularity must be in (0, 1], got {v}"));
        }
    }
    if values.is_empty() {
        return Err("--irregularity: no value given".into());
    }
    Ok(values)
}

pub fn run(a: GenerateArgs) -> Result<(), String> {
    let levels = parse_irregularities(&a.irregularity)?;
    if a.count == 0 {
        return Err("--count must be at least 1".into());
    }
    let set = RockSet::generated(&levels, a.count, a.seed, a.subdivisions, a.radius)
        .map_err(crate::msg)?;
    std::fs::create_dir_all(&a.out)
        .map_err(|e| format!("cannot create {}: {e}", a.out.display()))?;
    // Probe writability before spending time on generation.
    let probe = a.out.join(".drystack-write-test");
    std::fs::write(&probe, b"").map_err(|e| format!("cannot write to {}: {e}", a.out.display()))?;
    let _ = std::fs::remove_file(&probe);

    let bar = if std::io::stderr().is_terminal() {
        let b = ProgressBar::new(set.len() as u64);
        b.set_style(
            ProgressStyle::with_template(
                "{bar:40} {pos}/{len} rocks  {elapsed_precise} (eta {eta})",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b
    } else {
        ProgressBar::hidden()
    };
    let rows: Result<Vec<String>, String> = (0..set.len())
        .into_par_iter()
        .map(|k| {
            let rock = set.get(k).map_err(crate::msg)?;
            rock.write_files(&a.out).map_err(crate::msg)?;
            let s = rock.stats();
            bar.inc(1);
            Ok(format!(
                "{},{},{},{},{},{},{}",
                rock.name,
                s.volume,
                s.rectangularity,
                s.aspect,
                s.vertices,
                s.mass,
                s.largest_extent
            ))
        })
        .collect();
    bar.finish_and_clear();
    let rows = rows?;
    let mut csv = String::from(
        "name,volume_m3,rectangularity,aspect_ratio,vertices,mass_kg,largest_extent_m\n",
    );
    for r in rows {
        csv += &r;
        csv.push('\n');
    }
    write_atomic(&a.out.join("rocks.csv"), csv.as_bytes()).map_err(crate::msg)?;
    eprintln!(
        "wrote {} rocks ({} irregularities × {}) to {}",
        set.len(),
        levels.len(),
        a.count,
        a.out.display()
    );
    Ok(())
}
