//! How well a chooser ranks the teacher's candidates, on the planner's labels
//! (`drystack label`): the mean regret, in score units, of taking the
//! candidate a chooser scores highest instead of the teacher's, on every
//! tenth episode held out. Choosers: cross-correlation's own choice, a
//! candidate at random, a Q-network's Q at each candidate (optional), and a
//! small local critic trained here on the other episodes — a convolutional
//! net over the 32 × 32 crop of the overhead and goal maps under the
//! candidate and the turned object map, fitted to the candidates' scores
//! (centred per state) and to the teacher's softmax over them. An
//! study of the research log (`README.md` here), not a shipped model.
//!
//! ```text
//! cargo run --release --example candidate_ranking -- LABELS [UPDATES] [FILTERS] [QNET.safetensors]
//! ```
use candle_core::{DType, Device, Module, Tensor, D};
use candle_nn::{linear, Optimizer, VarBuilder, VarMap};
use drystack::env::observe::{object_map_centroid, turn_object_map};
use drystack::env::Observation;
use drystack::learn::labels::{read_all, LabeledState};
use rand::{Rng, SeedableRng};

const C: usize = 32;

struct Conv {
    w: Tensor,
    b: Tensor,
}
fn conv(cin: usize, cout: usize, vb: VarBuilder) -> candle_core::Result<Conv> {
    let std = (2.0 / (cin * 9) as f64).sqrt();
    Ok(Conv {
        w: vb.get_with_hints(
            (cout, cin, 3, 3),
            "weight",
            candle_nn::Init::Randn {
                mean: 0.0,
                stdev: std,
            },
        )?,
        b: vb.get_with_hints(cout, "bias", candle_nn::Init::Const(0.0))?,
    })
}
impl Conv {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        drystack::policy::kernels::conv2d_same(x, &self.w, &self.b, true)
    }
}
struct Critic {
    c1: Conv,
    c2: Conv,
    c3: Conv,
    l1: candle_nn::Linear,
    l2: candle_nn::Linear,
}

impl Critic {
    fn new(vb: VarBuilder, f: usize) -> candle_core::Result<Critic> {
        Ok(Critic {
            c1: conv(3, f, vb.pp("c1"))?,
            c2: conv(f, 2 * f, vb.pp("c2"))?,
            c3: conv(2 * f, 2 * f, vb.pp("c3"))?,
            l1: linear(2 * f * 16, 64, vb.pp("l1"))?,
            l2: candle_nn::Linear::new(
                vb.pp("l2")
                    .get_with_hints((1, 64), "weight", candle_nn::Init::Const(0.0))?,
                Some(
                    vb.pp("l2")
                        .get_with_hints(1, "bias", candle_nn::Init::Const(0.0))?,
                ),
            ),
        })
    }
}

impl Module for Critic {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let x = self.c1.forward(x)?.max_pool2d(2)?;
        let x = self.c2.forward(&x)?.max_pool2d(2)?;
        let x = self.c3.forward(&x)?.max_pool2d(2)?;
        let x = x.flatten_from(1)?;
        self.l2.forward(&self.l1.forward(&x)?.relu()?)
    }
}

/// 3 × 32 × 32 input of candidate (yaw k, action a) of state `st`.
fn inputs(obs: &Observation, turned: &[Vec<f32>], k: usize, a: usize, out: &mut Vec<f32>) {
    let (i, j) = (a / 97, a % 97);
    let n = &turned[k];
    let mut base = f32::NEG_INFINITY;
    for u in 0..C {
        for v in 0..C {
            if n[u * C + v] > 1e-4 {
                base = base.max(obs.overhead[[i + u, j + v]]);
            }
        }
    }
    if !base.is_finite() {
        base = 0.0;
    }
    let s = 1.0 / 0.05;
    for u in 0..C {
        for v in 0..C {
            out.push((obs.overhead[[i + u, j + v]] - base) * s);
        }
    }
    for u in 0..C {
        for v in 0..C {
            let g = obs.goal[[i + u, j + v]];
            out.push(if g > 0.0 { (g - base) * s } else { -1.0 });
        }
    }
    out.extend(n.iter().map(|x| x * s));
}

/// The state's object map at each of the teacher's `yaws`, turned from the
/// map as a policy with only the map would turn it.
fn turned_maps(obs: &Observation, yaws: usize) -> Vec<Vec<f32>> {
    let flat: Vec<f32> = obs.object.iter().copied().collect();
    let c = object_map_centroid(&flat);
    (0..yaws)
        .map(|k| turn_object_map(&flat, std::f64::consts::TAU * k as f64 / yaws as f64, c))
        .collect()
}

/// The candidates with a finite score: (yaw index, action, score).
fn valid(st: &LabeledState) -> Vec<(usize, usize, f32)> {
    st.candidates
        .iter()
        .filter(|c| c.score.is_finite())
        .map(|c| (c.yaw_index as usize, c.action as usize, c.score))
        .collect()
}

/// A batch of `sts`: each candidate's crops, its centred score, the mask of
/// real candidates and the teacher's softmax over them.
fn batch_of(
    sts: &[&LabeledState],
    yaws: usize,
    tau: f32,
    dev: &Device,
) -> candle_core::Result<(Tensor, Tensor, Tensor, Tensor)> {
    let mut x = Vec::new();
    let cmax = 48;
    let (mut tgt, mut mask, mut probs) = (
        vec![0f32; sts.len() * cmax],
        vec![0f32; sts.len() * cmax],
        vec![0f32; sts.len() * cmax],
    );
    for (r, st) in sts.iter().enumerate() {
        let obs = st.observation();
        let t = turned_maps(&obs, yaws);
        let cs = valid(st);
        let best = cs.iter().map(|c| c.2).fold(f32::NEG_INFINITY, f32::max);
        let mean = cs.iter().map(|c| c.2).sum::<f32>() / cs.len() as f32;
        let w: Vec<f32> = cs.iter().map(|c| ((c.2 - best) / tau).exp()).collect();
        let tot: f32 = w.iter().sum();
        for q in 0..cmax {
            if let Some(c) = cs.get(q) {
                inputs(&obs, &t, c.0, c.1, &mut x);
                tgt[r * cmax + q] = c.2 - mean;
                mask[r * cmax + q] = 1.0;
                probs[r * cmax + q] = w[q] / tot;
            } else {
                x.extend(std::iter::repeat_n(0.0, 3 * C * C));
            }
        }
    }
    let b = sts.len();
    Ok((
        Tensor::from_vec(x, (b * cmax, 3, C, C), dev)?,
        Tensor::from_vec(tgt, (b, cmax), dev)?,
        Tensor::from_vec(mask, (b, cmax), dev)?,
        Tensor::from_vec(probs, (b, cmax), dev)?,
    ))
}

/// The critic's loss on a batch, its scores, and the rank and MSE parts.
fn loss_of(
    critic: &Critic,
    tau: f32,
    x: &Tensor,
    tgt: &Tensor,
    mask: &Tensor,
    probs: &Tensor,
) -> candle_core::Result<(Tensor, Tensor, f32, f32)> {
    let b = tgt.dim(0)?;
    let s = critic.forward(x)?.reshape((b, 48))?;
    let masked = (s.affine(1.0 / tau as f64, 0.0)? + (mask - 1.0)?.affine(1e9, 0.0)?)?;
    let lp = candle_nn::ops::log_softmax(&masked, D::Minus1)?;
    let rank = (lp * probs)?.sum_all()?.affine(-1.0 / b as f64, 0.0)?;
    let cnt = mask.sum_all()?.to_scalar::<f32>()?;
    let smean = ((&s * mask)?.sum_keepdim(1)? / mask.sum_keepdim(1)?)?;
    let centred = s.broadcast_sub(&smean)?;
    let mse = ((centred - tgt)?.sqr()? * mask)?
        .sum_all()?
        .affine(1.0 / cnt as f64, 0.0)?;
    let total = (rank.clone() + mse.affine(2500.0, 0.0)?)?;
    let r = rank.to_scalar::<f32>()?;
    let m = mse.to_scalar::<f32>()?;
    Ok((total, s, r, m))
}

/// The first candidate of each yaw.
fn yaw_firsts(cs: &[(usize, usize, f32)]) -> Vec<usize> {
    (0..cs.len())
        .filter(|&q| cs[..q].iter().all(|c| c.0 != cs[q].0))
        .collect()
}

/// Among the first proposal of each yaw only (choosing the yaw): the
/// regret against the best of those, of a chooser, of a random yaw, and
/// of yaw 0; and what keeping only those costs the teacher.
fn yaw_regrets(cs: &[(usize, usize, f32)], scores: &[f32]) -> [f64; 4] {
    let f = yaw_firsts(cs);
    let best = f.iter().map(|&q| cs[q].2).fold(f32::NEG_INFINITY, f32::max) as f64;
    let all = cs.iter().map(|c| c.2).fold(f32::NEG_INFINITY, f32::max) as f64;
    let pick = *f
        .iter()
        .max_by(|&&a, &&b| scores[a].total_cmp(&scores[b]))
        .unwrap_or(&0);
    let mean = f.iter().map(|&q| cs[q].2 as f64).sum::<f64>() / f.len().max(1) as f64;
    [
        best - cs[pick].2 as f64,
        best - mean,
        best - cs[0].2 as f64,
        all - best,
    ]
}

/// The critic's validation losses and regrets after `upd` updates.
fn evaluate(
    critic: &Critic,
    val: &[LabeledState],
    yaws: usize,
    tau: f32,
    dev: &Device,
    upd: usize,
) -> candle_core::Result<()> {
    let (mut reg, mut reg_cc, mut reg_rand, mut n) = (0f64, 0f64, 0f64, 0usize);
    let (mut rk, mut ms) = (0f64, 0f64);
    let mut yr = [0f64; 4];
    for chunk in val.chunks(16) {
        let refs: Vec<&LabeledState> = chunk.iter().collect();
        let (x, tgt, mask, probs) = batch_of(&refs, yaws, tau, dev)?;
        let (_, s, r, m) = loss_of(critic, tau, &x, &tgt, &mask, &probs)?;
        rk += r as f64 * chunk.len() as f64;
        ms += m as f64 * chunk.len() as f64;
        let s: Vec<Vec<f32>> = s.to_vec2()?;
        for (st, s) in chunk.iter().zip(&s) {
            let cs = valid(st);
            let best = cs.iter().map(|c| c.2).fold(f32::NEG_INFINITY, f32::max) as f64;
            let pick = (0..cs.len())
                .max_by(|&a, &b| s[a].total_cmp(&s[b]))
                .unwrap();
            reg += best - cs[pick].2 as f64;
            reg_cc += best - st.candidates[0].score.max(-1.0) as f64;
            reg_rand += best - cs.iter().map(|c| c.2 as f64).sum::<f64>() / cs.len() as f64;
            for (t, r) in yr.iter_mut().zip(yaw_regrets(&cs, s)) {
                *t += r;
            }
            n += 1;
        }
    }
    let n = n as f64;
    println!(
        "update {upd:>6}: val rank KL-ish {:.4} mse {:.6} | regret critic {:.5} cc-first {:.5} mean-candidate {:.5}",
        rk / n, ms / n, reg / n, reg_cc / n, reg_rand / n
    );
    println!(
        "              choosing the yaw: regret critic {:.5} random yaw {:.5} yaw 0 {:.5} (the teacher loses {:.5} keeping one proposal per yaw)",
        yr[0] / n, yr[1] / n, yr[2] / n, yr[3] / n
    );
    Ok(())
}

/// A U-Net's regret on the validation states: its Q at each candidate.
fn unet_regrets(
    path: &str,
    val: &[LabeledState],
    yaws: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let q = drystack::policy::qnet::QPolicy::load(std::path::Path::new(path))?;
    let (mut reg, mut yreg, mut n) = (0f64, 0f64, 0usize);
    for st in val {
        let maps = q.value_maps(&st.observation())?;
        let cs = valid(st);
        let best = cs.iter().map(|c| c.2).fold(f32::NEG_INFINITY, f32::max) as f64;
        let v: Vec<f32> = cs
            .iter()
            .map(|c| maps[c.0 * maps.len() / yaws][[c.1 / 97, c.1 % 97]])
            .collect();
        let pick = (0..cs.len())
            .max_by(|&a, &b| v[a].total_cmp(&v[b]))
            .unwrap();
        reg += best - cs[pick].2 as f64;
        yreg += yaw_regrets(&cs, &v)[0];
        n += 1;
    }
    println!(
        "U-Net {}: val regret {:.5}, choosing the yaw {:.5}",
        path,
        reg / n as f64,
        yreg / n as f64
    );
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let Some(dir) = args.get(1).map(std::path::PathBuf::from) else {
        return Err(
            "usage: candidate_ranking LABELS [UPDATES] [FILTERS] [QNET.safetensors]".into(),
        );
    };
    let updates: usize = args.get(2).map_or(Ok(2000), |s| s.parse())?;
    let f: usize = args.get(3).map_or(Ok(16), |s| s.parse())?;
    let (manifest, shards) = read_all(&dir)?;
    let yaws = manifest.settings.planner.yaws;
    let n_val = shards.len() / 10;
    let (train, val): (Vec<_>, Vec<_>) = shards
        .into_iter()
        .enumerate()
        .partition(|(i, _)| *i % 10 != 0 || n_val == 0);
    let train: Vec<LabeledState> = train.into_iter().flat_map(|(_, s)| s.states).collect();
    let val: Vec<LabeledState> = val.into_iter().flat_map(|(_, s)| s.states).collect();
    println!("train states {} val states {}", train.len(), val.len());
    let dev = Device::Cpu;
    let vm = VarMap::new();
    let vb = VarBuilder::from_varmap(&vm, DType::F32, &dev);
    let critic = Critic::new(vb, f)?;
    let mut opt = candle_nn::AdamW::new(
        vm.all_vars(),
        candle_nn::ParamsAdamW {
            lr: 1e-3,
            weight_decay: 0.0,
            ..Default::default()
        },
    )?;
    let tau = 0.02f32;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    // Validation: regret of the critic's argmax; of cc's own first (yaw 0 rank 0); of the best-of-yaw-0.
    if let Some(q) = args.get(4) {
        unet_regrets(q, &val, yaws)?;
    }
    evaluate(&critic, &val, yaws, tau, &dev, 0)?;
    let t0 = std::time::Instant::now();
    let (mut sr, mut sm) = (0f32, 0f32);
    for u in 1..=updates {
        let picked: Vec<&LabeledState> = (0..16)
            .map(|_| &train[rng.random_range(0..train.len())])
            .collect();
        let (x, tgt, mask, probs) = batch_of(&picked, yaws, tau, &dev)?;
        let (total, _, r, m) = loss_of(&critic, tau, &x, &tgt, &mask, &probs)?;
        opt.backward_step(&total)?;
        sr += r;
        sm += m;
        if u % 100 == 0 {
            println!(
                "  train rank {:.4} mse {:.6}  {:.2} s/update",
                sr / 100.0,
                sm / 100.0,
                t0.elapsed().as_secs_f64() / u as f64
            );
            sr = 0.0;
            sm = 0.0;
            evaluate(&critic, &val, yaws, tau, &dev, u)?;
        }
    }
    Ok(())
}
