//! `drystack bench rocks`: the time to generate the standard rock set.

use super::{pool_of, Table};
use drystack::rock::RockSet;
use std::fmt::Write;
use std::time::Instant;

/// One thread count's time.
#[derive(serde::Serialize)]
struct Row {
    threads: usize,
    seconds: f64,
    rocks_per_s: f64,
}

/// What `bench rocks` measures.
#[derive(serde::Serialize)]
struct RocksBench {
    bench: &'static str,
    rocks: usize,
    rows: Vec<Row>,
}

/// Runs `bench rocks` and prints its table (and JSON line).
pub fn run(json: bool) -> Result<(), String> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("drystack bench rocks: generating the standard set (5500 rocks, 3 subdivisions)");
    let mut rows = Vec::new();
    let mut threads_list = vec![1];
    if cores > 1 {
        threads_list.push(cores);
    }
    for threads in threads_list {
        let pool = pool_of(threads)?;
        let set = RockSet::standard();
        let t0 = Instant::now();
        pool.install(|| set.materialize()).map_err(crate::msg)?;
        let seconds = t0.elapsed().as_secs_f64();
        rows.push(Row {
            threads,
            seconds,
            rocks_per_s: set.len() as f64 / seconds,
        });
    }
    RocksBench {
        bench: "rocks",
        rocks: 5500,
        rows,
    }
    .print(json)
}

impl Table for RocksBench {
    fn table(&self) -> String {
        let mut t = format!("{:>8} {:>10} {:>12}\n", "threads", "time s", "rocks/s");
        for r in &self.rows {
            let _ = writeln!(
                t,
                "{:>8} {:>10.2} {:>12.0}",
                r.threads, r.seconds, r.rocks_per_s
            );
        }
        t
    }
}
