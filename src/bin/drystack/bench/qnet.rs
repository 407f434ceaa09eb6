//! `drystack bench qnet`: the Q-network's forward and update times beside
//! the machine's sgemm ceiling.

use super::Table;
use candle_core::{DType, Tensor};
use drystack::learn::dqn::{Batch, DqnConfig, DqnLearner};
use drystack::policy::qnet::{QModel, QNetConfig};
use std::fmt::Write;
use std::time::Instant;

/// What `bench qnet` measures.
#[derive(serde::Serialize)]
struct QnetBench {
    hw: usize,
    ow: usize,
    f: usize,
    fwd1_ms: f64,
    fwd32_ms: f64,
    update_ms: f64,
    update_gflop: f64,
    sgemm_gflops: f64,
    threads: usize,
    device: String,
    /// GFLOP of a forward at B = 1 and B = 32.
    #[serde(skip)]
    forward_gflop: (f64, f64),
}

/// Median seconds of `reps` runs of `f` after `warm` untimed ones.
fn median_time(
    warm: usize,
    reps: usize,
    mut f: impl FnMut() -> Result<(), String>,
) -> Result<f64, String> {
    for _ in 0..warm {
        f()?;
    }
    let mut v = Vec::with_capacity(reps);
    for _ in 0..reps.max(1) {
        let t0 = Instant::now();
        f()?;
        v.push(t0.elapsed().as_secs_f64());
    }
    v.sort_by(f64::total_cmp);
    Ok(v[v.len() / 2])
}

/// Runs `bench qnet` and prints its table (and JSON line).
pub fn run(
    hw: usize,
    ow: usize,
    f: usize,
    reps: usize,
    device: &str,
    json: bool,
) -> Result<(), String> {
    let e = crate::msg::<candle_core::Error>;
    let dev = drystack::policy::qnet::device(device).map_err(crate::msg)?;
    let cfg = QNetConfig {
        overhead: hw,
        object: ow,
        filters: f,
        ..QNetConfig::default()
    };
    cfg.validate().map_err(crate::msg)?;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("drystack bench qnet: hw {hw}, ow {ow}, f {f}, candle 0.11 on {device}, {threads} CPU threads, medians of {reps}");
    let model = QModel::new(&cfg, 0, &dev).map_err(crate::msg)?;
    let inputs = |b: usize| -> Result<(Tensor, Tensor), String> {
        Ok((
            Tensor::rand(0f32, 0.25, (b, 2, hw, hw), &dev).map_err(e)?,
            Tensor::rand(0f32, 0.125, (b, 1, ow, ow), &dev).map_err(e)?,
        ))
    };
    let (m1, n1) = inputs(1)?;
    let fwd1 = median_time(2, reps * 4, || {
        let q = model.net.forward(&m1, &n1).map_err(e)?;
        std::hint::black_box(q.argmax(1).map_err(e)?.to_vec1::<u32>().map_err(e)?);
        Ok(())
    })?;
    let (m32, n32) = inputs(32)?;
    let fwd32 = median_time(1, reps, || {
        std::hint::black_box(
            model
                .net
                .forward(&m32, &n32)
                .map_err(e)?
                .sum_all()
                .map_err(e)?
                .to_scalar::<f32>()
                .map_err(e)?,
        );
        Ok(())
    })?;
    let (m_next, n_next) = inputs(32)?;
    let actions: Vec<u32> = (0..32u32)
        .map(|k| (k * 2654435761u32) % (cfg.action_side() * cfg.action_side()) as u32)
        .collect();
    let batch = Batch {
        m: m32.clone(),
        n: n32.clone(),
        actions: Tensor::from_vec(actions, 32, &dev).map_err(e)?,
        rewards: Tensor::rand(0f32, 0.05, 32, &dev).map_err(e)?,
        dones: Tensor::zeros(32, DType::F32, &dev).map_err(e)?,
        m_next,
        n_next,
        discounts: None,
        demo: None,
    };
    let mut learner = DqnLearner::new(model, DqnConfig::default(), &dev).map_err(crate::msg)?;
    let update = median_time(1, reps, || {
        learner.update(&batch, None).map_err(crate::msg)?;
        Ok(())
    })?;
    // A ceiling: a large single-precision matrix product on all cores with the
    // gemm crate candle uses. (BLAS libraries with AVX-512 kernels reach more.)
    let k = 2048;
    let a = Tensor::rand(0f32, 1.0, (k, k), &dev).map_err(e)?;
    let b = Tensor::rand(0f32, 1.0, (k, k), &dev).map_err(e)?;
    let sgemm = median_time(1, 5, || {
        std::hint::black_box(a.matmul(&b).map_err(e)?);
        Ok(())
    })?;
    QnetBench {
        hw,
        ow,
        f,
        fwd1_ms: fwd1 * 1e3,
        fwd32_ms: fwd32 * 1e3,
        update_ms: update * 1e3,
        // Online forward + backward (about 3 forwards) on s, two forwards on s′.
        update_gflop: 5.0 * cfg.forward_flops(32) / 1e9,
        sgemm_gflops: 2.0 * (k as f64).powi(3) / sgemm / 1e9,
        threads,
        device: device.to_string(),
        forward_gflop: (cfg.forward_flops(1) / 1e9, cfg.forward_flops(32) / 1e9),
    }
    .print(json)
}

impl Table for QnetBench {
    fn table(&self) -> String {
        let ceiling = self.sgemm_gflops;
        let mut t = format!(
            "{:<26} {:>12} {:>12} {:>14}\n",
            "", "time", "GFLOP/s", "of ceiling"
        );
        for (label, ms, gflop) in [
            ("forward, B = 1", self.fwd1_ms, self.forward_gflop.0),
            ("forward, B = 32", self.fwd32_ms, self.forward_gflop.1),
            (
                "double-DQN update, B = 32",
                self.update_ms,
                self.update_gflop,
            ),
        ] {
            let rate = gflop / (ms / 1e3);
            let _ = writeln!(
                t,
                "{:<26} {:>9.1} ms {:>12.1} {:>13.1}%",
                label,
                ms,
                rate,
                100.0 * rate / ceiling
            );
        }
        let sgemm_ms = 2.0 * 2048f64.powi(3) / ceiling / 1e9 * 1e3;
        let _ = writeln!(
            t,
            "{:<26} {:>9.1} ms {:>12.1}",
            "sgemm 2048², all cores", sgemm_ms, ceiling
        );
        let _ = writeln!(
            t,
            "update ≈ {:.0} GFLOP (5 forward passes' worth, from the layer sizes)",
            self.update_gflop
        );
        let _ = writeln!(
            t,
            "\"of ceiling\" is against this sgemm (the gemm crate candle uses); BLAS libraries with \
             AVX-512 kernels, e.g. numpy's OpenBLAS, reach more: measure one beside it for the machine's ceiling"
        );
        t
    }
}
