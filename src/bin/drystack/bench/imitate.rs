//! `drystack bench imitate`: the cost of learning from labels and of
//! deciding, per network yaw count and batch size: one imitation update
//! (batch assembly, forward, backward, Adam) and one greedy decision, on
//! states of a label folder.

use super::Table;
use candle_core::Device;
use drystack::learn::imitate::{batch, loss, Examples, ImitateConfig};
use drystack::policy::qnet::{QModel, QNetConfig, QPolicy};
use drystack::policy::Policy;
use std::fmt::Write;
use std::path::Path;
use std::time::Instant;

/// One setting's timings.
#[derive(serde::Serialize)]
struct Row {
    yaws: usize,
    batch: usize,
    /// Median wall time of an update, ms.
    update_ms: f64,
    /// Median wall time of a decision (batch 1), ms.
    decision_ms: f64,
}

#[derive(serde::Serialize)]
struct ImitateBench {
    states: usize,
    threads: usize,
    rows: Vec<Row>,
}

impl Table for ImitateBench {
    fn table(&self) -> String {
        let mut t = format!(
            "imitation on {} labelled states, {} threads (medians)\n{:>5} {:>6} {:>11} {:>12}\n",
            self.states, self.threads, "yaws", "batch", "update ms", "decision ms"
        );
        for r in &self.rows {
            let _ = writeln!(
                t,
                "{:>5} {:>6} {:>11.0} {:>12.1}",
                r.yaws, r.batch, r.update_ms, r.decision_ms
            );
        }
        t
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

/// Times `updates` updates and as many decisions for each of `yaws` ×
/// `batches` (the default network otherwise) on the states of `labels`.
pub fn run(
    labels: &Path,
    yaws: &[usize],
    batches: &[usize],
    updates: usize,
    json: bool,
) -> Result<(), String> {
    let device = Device::Cpu;
    let mut rows = Vec::new();
    let mut states = 0;
    for &y in yaws {
        let config = ImitateConfig {
            net: QNetConfig {
                yaws: y,
                ..ImitateConfig::default().net
            },
            ..ImitateConfig::default()
        };
        let data = Examples::read(&[labels.to_path_buf()], &config).map_err(super::super::msg)?;
        states = data.examples.len();
        if states == 0 {
            return Err(format!("{}: no labelled state", labels.display()));
        }
        let model = QModel::new(&config.net, 1, &device).map_err(super::super::msg)?;
        let mut policy = QPolicy::new(model.net.clone(), device.clone());
        for &b in batches {
            let mut times = Vec::new();
            let mut decisions = Vec::new();
            for k in 0..updates + 1 {
                let picked: Vec<_> = (0..b)
                    .map(|i| &data.examples[(k * b + i) % states])
                    .collect();
                let t0 = Instant::now();
                let bt = batch(&picked, &config.net, &device).map_err(super::super::msg)?;
                let (total, _) = loss(&model.net, &config, &bt).map_err(super::super::msg)?;
                let grads = total.backward().map_err(crate::msg)?;
                std::hint::black_box(grads);
                let obs = picked[0].state.observation();
                let t1 = Instant::now();
                std::hint::black_box(policy.decide(&obs).map_err(super::super::msg)?);
                // The first of each is a warm-up.
                if k > 0 {
                    times.push((t1 - t0).as_secs_f64() * 1e3);
                    decisions.push(t1.elapsed().as_secs_f64() * 1e3);
                }
            }
            rows.push(Row {
                yaws: y,
                batch: b,
                update_ms: median(times),
                decision_ms: median(decisions),
            });
        }
    }
    ImitateBench {
        states,
        threads: rayon::current_num_threads(),
        rows,
    }
    .print(json)
}
