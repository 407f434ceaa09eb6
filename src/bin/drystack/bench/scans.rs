//! `drystack bench scans FILE...`: what a scan costs to load and to plan
//! with, as its convex hull (the mesh itself in the maps) and as convex
//! pieces (the pieces in the maps and the physics).

use super::Table;
use drystack::bullet::Pose;
use drystack::env::EnvConfig;
use drystack::plan::{Lookahead, LookaheadConfig, Scene};
use drystack::rock::{Decomposition, Rock, ScanOptions};
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One stone read one way.
#[derive(serde::Serialize)]
struct Row {
    file: String,
    /// "hull" (decomposition off) or "pieces".
    shape: &'static str,
    mesh_triangles: usize,
    /// Triangles the maps rasterise.
    map_triangles: usize,
    pieces: usize,
    load_s: f64,
    /// Median of the scene plans' wall time, s.
    plan_median_s: f64,
    /// The plan's predicted rest height of the centre of mass, m.
    predicted_z: f64,
}

#[derive(serde::Serialize)]
struct ScansBench {
    bench: &'static str,
    plans: usize,
    rows: Vec<Row>,
}

impl Table for ScansBench {
    fn table(&self) -> String {
        let mut t = format!(
            "{:<22} {:>6} {:>9} {:>8} {:>6} {:>8} {:>10} {:>8}\n",
            "file", "shape", "mesh tri", "map tri", "pieces", "load s", "plan s", "pred z"
        );
        for r in &self.rows {
            let _ = writeln!(
                t,
                "{:<22} {:>6} {:>9} {:>8} {:>6} {:>8.3} {:>10.3} {:>8.4}",
                r.file,
                r.shape,
                r.mesh_triangles,
                r.map_triangles,
                r.pieces,
                r.load_s,
                r.plan_median_s,
                r.predicted_z
            );
        }
        t
    }
}

/// A scene with one rock of `rock` already built at the middle of the
/// goal, and the plan for a second copy, `plans` times.
fn plan_times(rock: &Rock, plans: usize) -> Result<(Vec<f64>, f64), String> {
    let mut scene = Scene::new(EnvConfig::default());
    scene
        .set_goal(0.125, 0.125, 0.375, 0.375)
        .map_err(crate::msg)?;
    let (lo, _) = rock.mesh.bounds();
    let standing = Pose::at([0.25, 0.25, rock.com[2] - lo[2] + 1e-4]);
    scene.add_rock(rock, standing).map_err(crate::msg)?;
    let planner = Lookahead::new(LookaheadConfig::default(), 1).map_err(crate::msg)?;
    let mut times = Vec::with_capacity(plans);
    let mut z = f64::NAN;
    for _ in 0..plans {
        let t0 = Instant::now();
        let p = scene
            .plan(vec![rock.clone()], &planner)
            .map_err(|e| drystack::report(&e))?;
        times.push(t0.elapsed().as_secs_f64());
        z = p.prediction.map_or(f64::NAN, |p| p.rest.position[2]);
    }
    times.sort_by(f64::total_cmp);
    Ok((times, z))
}

fn name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into(),
    )
}

/// Runs `bench scans` and prints its table (and JSON line).
pub fn run(files: &[PathBuf], plans: usize, json: bool) -> Result<(), String> {
    println!(
        "drystack bench scans: each stone as its hull and as convex pieces, a scene plan \
         (lookahead defaults) for a second copy beside one built, median of {plans}"
    );
    let mut rows = Vec::new();
    for f in files {
        for (shape, decomposition) in [
            ("hull", Decomposition::NEVER),
            ("pieces", Decomposition::default()),
        ] {
            let opts = ScanOptions {
                decomposition,
                ..ScanOptions::default()
            };
            let t0 = Instant::now();
            let rock = Rock::from_scan(f, &opts).map_err(crate::msg)?;
            let load_s = t0.elapsed().as_secs_f64();
            let (times, predicted_z) = plan_times(&rock, plans.max(1))?;
            rows.push(Row {
                file: name(f),
                shape,
                mesh_triangles: rock.mesh.triangles.len(),
                map_triangles: rock.shape().triangles.len(),
                pieces: rock.piece_count(),
                load_s,
                plan_median_s: times[times.len() / 2],
                predicted_z,
            });
        }
    }
    ScansBench {
        bench: "scans",
        plans,
        rows,
    }
    .print(json)
}
