//! The thesis's Q-network (section 3.4; stackrl `nets/`): a dueling Siamese
//! U-Net in candle.
//!
//! - Left branch: a U-Net on M = (overhead, goal), `left_levels` levels
//!   (`left_levels − 1` poolings), `filters` channels at the top level,
//!   doubling per level; each level two 3×3 conv + ReLU, 2×2 max pool going
//!   down, a 2×2 stride-2 transposed conv + ReLU going up, skip
//!   concatenation; a final 1×1 conv to `correlation_channels`.
//! - Right branch: the same on N (the object map) with `right_levels` levels.
//! - Their cross-correlation (summed over channels), `post_convs` 3×3 convs
//!   of `post_filters` with ReLU and a 1×1 conv to one channel: the
//!   advantage map A, one value per action.
//! - Dueling: the global average of the left branch's bottom features, a
//!   `dueling_units` FC + ReLU, then FC 1: V. Q = A − mean(A) + V.
//!
//! Tensor names (`vb.pp`) are those of the PyTorch yardstick in
//! `shared/bench/torch_qnet.py` (`left.down0.c1.weight`, `left.up0.t.weight`,
//! `post.c1.bias`, `value.fc1.weight`, …), so weights move between the two.
//! Inputs are in metres, as the observation holds them.

use super::{check_map, Decision, Policy, PolicyError};
use crate::env::Observation;
use candle_core::{DType, Device, Module, Tensor, D};
use candle_nn::{VarBuilder, VarMap};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::collections::HashMap;
use std::path::Path;

/// The network's sizes. `QNetConfig::default()` is the thesis's.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct QNetConfig {
    /// Side of the overhead and goal maps, px.
    pub overhead: usize,
    /// Side of the object map, px.
    pub object: usize,
    /// Channels of the first U-Net level (doubling per level).
    pub filters: usize,
    /// Levels of the left (overhead) U-Net.
    pub left_levels: usize,
    /// Levels of the right (object) U-Net.
    pub right_levels: usize,
    /// Channels of both branches' outputs, correlated with each other.
    pub correlation_channels: usize,
    /// Channels of the 3×3 convolutions after the correlation.
    pub post_filters: usize,
    /// Number of those convolutions.
    pub post_convs: usize,
    /// Units of the value stream's hidden layer.
    pub dueling_units: usize,
    /// Factor on the input maps (m → unitless) before the first layer.
    /// The thesis feeds metres (1.0). Heights of a few centimetres make
    /// every layer's signal small beside the biases that Adam moves by
    /// about the learning rate per update, and layers die; a factor of
    /// order 1 / (goal height) keeps the inputs of order 1.
    #[serde(default = "one")]
    pub input_scale: f32,
    /// Factor on the cross-correlation, which sums `correlation_channels ·
    /// object²` products (the thesis: 1.0); about 1 / object² keeps the
    /// advantage map of order 1 at initialisation.
    #[serde(default = "one")]
    pub correlation_scale: f32,
}

fn one() -> f32 {
    1.0
}

impl Default for QNetConfig {
    fn default() -> Self {
        QNetConfig {
            overhead: 128,
            object: 32,
            filters: 16,
            left_levels: 5,
            right_levels: 3,
            correlation_channels: 16,
            post_filters: 16,
            post_convs: 2,
            dueling_units: 256,
            input_scale: 1.0,
            correlation_scale: 1.0,
        }
    }
}

impl QNetConfig {
    /// Side of the action map, px: overhead − object + 1.
    pub fn action_side(&self) -> usize {
        self.overhead + 1 - self.object
    }

    /// Floating-point operations of one forward pass at batch `b` (a
    /// multiply-add counts 2), from the layer sizes.
    pub fn forward_flops(&self, b: usize) -> f64 {
        let conv = |cin: usize, cout: usize, k: usize, side: usize| {
            2.0 * (cin * cout * k * k) as f64 * (side * side) as f64
        };
        let unet = |cin: usize, levels: usize, side: usize| {
            let f = self.filters;
            let mut total = 0.0;
            let mut ch = cin;
            for l in 0..levels - 1 {
                let s = side >> l;
                total += conv(ch, f << l, 3, s) + conv(f << l, f << l, 3, s);
                ch = f << l;
            }
            let s = side >> (levels - 1);
            total += conv(ch, f << (levels - 1), 3, s)
                + conv(f << (levels - 1), f << (levels - 1), 3, s);
            for l in 0..levels - 1 {
                let s = side >> l;
                // The transposed conv: 2×2 outputs per input pixel.
                total += 2.0 * ((f << (l + 1)) * (f << l) * 4) as f64 * ((s / 2) * (s / 2)) as f64;
                total += conv(2 * (f << l), f << l, 3, s) + conv(f << l, f << l, 3, s);
            }
            total + conv(f, self.correlation_channels, 1, side)
        };
        let a = self.action_side();
        let xcorr =
            2.0 * (self.correlation_channels * self.object * self.object) as f64 * (a * a) as f64;
        let mut post = 0.0;
        let mut ch = 1;
        for _ in 0..self.post_convs {
            post += conv(ch, self.post_filters, 3, a);
            ch = self.post_filters;
        }
        post += conv(ch, 1, 1, a);
        let bottom = self.filters << (self.left_levels - 1);
        let fc = 2.0 * (bottom * self.dueling_units + self.dueling_units) as f64;
        b as f64
            * (unet(2, self.left_levels, self.overhead)
                + unet(1, self.right_levels, self.object)
                + xcorr
                + post
                + fc)
    }

    /// Checks that the sizes make a network.
    pub fn validate(&self) -> Result<(), QNetError> {
        let bad = |m: String| Err(QNetError::Config(m));
        if self.filters == 0
            || self.correlation_channels == 0
            || self.post_filters == 0
            || self.dueling_units == 0
        {
            return bad(
                "filters, correlation_channels, post_filters and dueling_units must be ≥ 1".into(),
            );
        }
        if self.left_levels == 0
            || self.right_levels == 0
            || self.left_levels > 8
            || self.right_levels > 8
        {
            return bad("left_levels and right_levels must be in 1..=8".into());
        }
        let positive = |x: f32| x.is_finite() && x > 0.0;
        if !positive(self.input_scale) || !positive(self.correlation_scale) {
            return bad("input_scale and correlation_scale must be finite and positive".into());
        }
        if self.object == 0 || self.object > self.overhead {
            return bad(format!(
                "the object map ({}) must be between 1 and the overhead map's side ({})",
                self.object, self.overhead
            ));
        }
        for (side, levels, what) in [
            (self.overhead, self.left_levels, "overhead"),
            (self.object, self.right_levels, "object"),
        ] {
            if side % (1 << (levels - 1)) != 0 {
                return bad(format!(
                    "the {what} side {side} must be divisible by 2^{} for {levels} U-Net levels",
                    levels - 1
                ));
            }
        }
        Ok(())
    }
}

/// Errors of building, running, saving and loading the network.
#[derive(Debug, thiserror::Error)]
pub enum QNetError {
    /// The configuration does not make a network.
    #[error("bad Q-network configuration: {0}")]
    Config(String),
    /// The device is not available in this build.
    #[error("device: {0}")]
    Device(String),
    /// candle failed.
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
    /// A weights file could not be read.
    #[error("{path}: cannot read")]
    Read {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A weights file is not a network of this format, or could not be written.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// Which implementation of the layers a [`QNet`] runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Kernels {
    /// drystack's CPU kernels ([`super::kernels`]); candle's ops on other devices.
    #[default]
    Fast,
    /// candle's own conv2d and conv_transpose2d: the reference.
    Candle,
}

/// A 2-D convolution with bias, stride 1.
#[derive(Clone, Debug)]
struct Conv {
    weight: Tensor,
    bias: Tensor,
    padding: usize,
}

impl Conv {
    fn new(cin: usize, cout: usize, k: usize, vb: VarBuilder) -> candle_core::Result<Conv> {
        Ok(Conv {
            weight: vb.get((cout, cin, k, k), "weight")?,
            bias: vb.get(cout, "bias")?,
            padding: k / 2,
        })
    }

    /// The convolution, then ReLU if `relu` (fused in the fast kernels).
    fn forward_act(&self, x: &Tensor, relu: bool, kernels: Kernels) -> candle_core::Result<Tensor> {
        match kernels {
            Kernels::Fast => super::kernels::conv2d_same(x, &self.weight, &self.bias, relu),
            Kernels::Candle => {
                let y = x
                    .conv2d(&self.weight, self.padding, 1, 1, 1)?
                    .broadcast_add(&self.bias.reshape((1, (), 1, 1))?)?;
                if relu {
                    y.relu()
                } else {
                    Ok(y)
                }
            }
        }
    }
}

/// Two 3×3 convolutions, each followed by ReLU.
#[derive(Clone, Debug)]
struct Block {
    c1: Conv,
    c2: Conv,
}

impl Block {
    fn new(cin: usize, cout: usize, vb: VarBuilder) -> candle_core::Result<Block> {
        Ok(Block {
            c1: Conv::new(cin, cout, 3, vb.pp("c1"))?,
            c2: Conv::new(cout, cout, 3, vb.pp("c2"))?,
        })
    }
}

impl Block {
    fn forward(&self, x: &Tensor, kernels: Kernels) -> candle_core::Result<Tensor> {
        self.c2
            .forward_act(&self.c1.forward_act(x, true, kernels)?, true, kernels)
    }
}

/// A level going up: 2×2 stride-2 transposed conv + ReLU, concatenation with
/// the skip, then a [`Block`] (named c1, c2 like the yardstick's `Up`).
#[derive(Clone, Debug)]
struct Up {
    t_weight: Tensor,
    t_bias: Tensor,
    block: Block,
}

impl Up {
    fn new(cin: usize, cout: usize, vb: VarBuilder) -> candle_core::Result<Up> {
        Ok(Up {
            t_weight: vb.pp("t").get((cin, cout, 2, 2), "weight")?,
            t_bias: vb.pp("t").get(cout, "bias")?,
            block: Block::new(2 * cout, cout, vb)?,
        })
    }

    fn forward(&self, x: &Tensor, skip: &Tensor, kernels: Kernels) -> candle_core::Result<Tensor> {
        let u = match kernels {
            Kernels::Fast => {
                super::kernels::conv_transpose2x2(x, &self.t_weight, &self.t_bias, true)?
            }
            Kernels::Candle => x
                .conv_transpose2d(&self.t_weight, 0, 0, 2, 1)?
                .broadcast_add(&self.t_bias.reshape((1, (), 1, 1))?)?
                .relu()?,
        };
        self.block.forward(&Tensor::cat(&[skip, &u], 1)?, kernels)
    }
}

/// 2×2 max pooling, stride 2, of (B, C, H, W) with even H and W, by
/// reshaping: candle 0.11's `max_pool2d` gradient is wrong (a quarter of the
/// true one), `max` over axes is right.
pub fn max_pool2(x: &Tensor) -> candle_core::Result<Tensor> {
    let (b, c, h, w) = x.dims4()?;
    x.reshape((b, c, h / 2, 2, w / 2, 2))?.max(5)?.max(3)
}

/// A U-Net: its output features and its bottom features.
#[derive(Clone, Debug)]
struct UNet {
    downs: Vec<Block>,
    bottom: Block,
    ups: Vec<Up>,
    out: Conv,
}

impl UNet {
    fn new(
        cin: usize,
        levels: usize,
        f: usize,
        out: usize,
        vb: VarBuilder,
    ) -> candle_core::Result<UNet> {
        let mut downs = Vec::new();
        let mut ch = cin;
        for l in 0..levels - 1 {
            downs.push(Block::new(ch, f << l, vb.pp(format!("down{l}")))?);
            ch = f << l;
        }
        let bottom = Block::new(ch, f << (levels - 1), vb.pp("bottom"))?;
        let ups = (0..levels - 1)
            .map(|l| Up::new(f << (l + 1), f << l, vb.pp(format!("up{l}"))))
            .collect::<candle_core::Result<_>>()?;
        Ok(UNet {
            downs,
            bottom,
            ups,
            out: Conv::new(f, out, 1, vb.pp("out"))?,
        })
    }

    fn forward(&self, x: &Tensor, kernels: Kernels) -> candle_core::Result<(Tensor, Tensor)> {
        self.forward_recording(x, kernels, "", None)
    }

    /// The forward pass; with `rec`, the share of positive outputs of every
    /// ReLU block is appended to it, named after the block.
    fn forward_recording(
        &self,
        x: &Tensor,
        kernels: Kernels,
        prefix: &str,
        mut rec: Option<&mut Vec<(String, f32)>>,
    ) -> candle_core::Result<(Tensor, Tensor)> {
        let mut note = |name: String, t: &Tensor| -> candle_core::Result<()> {
            if let Some(r) = rec.as_deref_mut() {
                r.push((name, active_share(t)?));
            }
            Ok(())
        };
        let mut skips = Vec::new();
        let mut h = x.clone();
        for (l, d) in self.downs.iter().enumerate() {
            h = d.forward(&h, kernels)?;
            note(format!("{prefix}.down{l}"), &h)?;
            skips.push(h.clone());
            h = max_pool2(&h)?;
        }
        let bottom = self.bottom.forward(&h, kernels)?;
        note(format!("{prefix}.bottom"), &bottom)?;
        let mut h = bottom.clone();
        for (l, (up, skip)) in self.ups.iter().zip(&skips).enumerate().rev() {
            h = up.forward(&h, skip, kernels)?;
            note(format!("{prefix}.up{l}"), &h)?;
        }
        Ok((self.out.forward_act(&h, false, kernels)?, bottom))
    }
}

/// Per-sample cross-correlation summed over channels: `fm` (B, C, H, W) with
/// `fk` (B, C, h, w) gives (B, 1, H − h + 1, W − w + 1). Computed as a width
/// unfold of `fm`, one batched matrix product, and a sum along diagonals,
/// which is 100–200× faster than a grouped convolution (bench README).
pub fn cross_correlate(fm: &Tensor, fk: &Tensor) -> candle_core::Result<Tensor> {
    let (b, c, hh, ww) = fm.dims4()?;
    let (_, _, h, w) = fk.dims4()?;
    let (oh, ow) = (hh - h + 1, ww - w + 1);
    // U[b, r, x, j, c] = fm[b, c, r, x + j]
    let mt = fm.permute((0, 2, 3, 1))?; // (B, H, W, C)
    let cols: Vec<Tensor> = (0..w)
        .map(|j| mt.narrow(2, j, ow))
        .collect::<candle_core::Result<_>>()?;
    let u = Tensor::stack(&cols, 3)?.reshape((b, hh * ow, w * c))?;
    // K[b, (j, c), i] = fk[b, c, i, j]
    let k = fk.permute((0, 3, 1, 2))?.reshape((b, w * c, h))?;
    let s = u.matmul(&k)?.reshape((b, hh, ow, h))?; // S[b, r, x, i]
                                                    // out[b, y, x] = Σ_i S[b, y + i, x, i]
    let mut out = s.narrow(1, 0, oh)?.narrow(3, 0, 1)?;
    for i in 1..h {
        out = (out + s.narrow(1, i, oh)?.narrow(3, i, 1)?)?;
    }
    out.reshape((b, 1, oh, ow))
}

/// The share of a tensor's elements that are positive.
fn active_share(t: &Tensor) -> candle_core::Result<f32> {
    let n = t.elem_count().max(1) as f32;
    let pos: f32 = t.gt(0f32)?.to_dtype(DType::F32)?.sum_all()?.to_scalar()?;
    Ok(pos / n)
}

/// The Q-network (built by [`QNet::new`] from a config and a `VarBuilder`).
#[derive(Clone, Debug)]
pub struct QNet {
    config: QNetConfig,
    /// Which implementation every layer runs.
    kernels: Kernels,
    left: UNet,
    right: UNet,
    post: Vec<Conv>,
    post_out: Conv,
    fc1: candle_nn::Linear,
    fc2: candle_nn::Linear,
}

/// What the network computes, for inspection.
#[derive(Clone, Debug)]
pub struct QOutput {
    /// Q values, (B, A) with A = action_side².
    pub q: Tensor,
    /// The advantage map, (B, action_side, action_side).
    pub advantage: Tensor,
    /// The state value, (B, 1).
    pub value: Tensor,
}

impl QNet {
    /// Builds the network with the weights of `vb` (names as in the module docs).
    pub fn new(cfg: &QNetConfig, vb: VarBuilder) -> Result<QNet, QNetError> {
        cfg.validate()?;
        let f = cfg.filters;
        let left = UNet::new(
            2,
            cfg.left_levels,
            f,
            cfg.correlation_channels,
            vb.pp("left"),
        )?;
        let right = UNet::new(
            1,
            cfg.right_levels,
            f,
            cfg.correlation_channels,
            vb.pp("right"),
        )?;
        let vp = vb.pp("post");
        let mut post = Vec::new();
        let mut ch = 1;
        for k in 1..=cfg.post_convs {
            post.push(Conv::new(ch, cfg.post_filters, 3, vp.pp(format!("c{k}")))?);
            ch = cfg.post_filters;
        }
        let post_out = Conv::new(ch, 1, 1, vp.pp("out"))?;
        let bottom = f << (cfg.left_levels - 1);
        let vv = vb.pp("value");
        Ok(QNet {
            config: cfg.clone(),
            kernels: Kernels::Fast,
            left,
            right,
            post,
            post_out,
            fc1: candle_nn::linear(bottom, cfg.dueling_units, vv.pp("fc1"))?,
            fc2: candle_nn::linear(cfg.dueling_units, 1, vv.pp("fc2"))?,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &QNetConfig {
        &self.config
    }

    /// The same network (sharing its weights) running `kernels`.
    pub fn with_kernels(self, kernels: Kernels) -> QNet {
        QNet { kernels, ..self }
    }

    /// Q, the advantage map and the value for `m` (B, 2, H, H: overhead and
    /// goal, m) and `n` (B, 1, h, h: object map, m).
    pub fn forward_parts(&self, m: &Tensor, n: &Tensor) -> candle_core::Result<QOutput> {
        // On a rayon worker, the kernels' many small parallel loops are
        // work-stealing hand-offs; from any other thread each would wake the
        // pool and put the caller to sleep (a tenth of a B = 1 forward at
        // 64/16, measured). A whole update gains nothing from this (its
        // candle ops then compete with idle workers), so only the forward does it.
        if rayon::current_thread_index().is_none() {
            return rayon::scope(|_| self.forward_parts_here(m, n));
        }
        self.forward_parts_here(m, n)
    }

    /// The inputs times `input_scale` (no copy at 1).
    fn scaled(&self, m: &Tensor, n: &Tensor) -> candle_core::Result<(Tensor, Tensor)> {
        let s = self.config.input_scale;
        if s == 1.0 {
            return Ok((m.clone(), n.clone()));
        }
        Ok((m.affine(s as f64, 0.0)?, n.affine(s as f64, 0.0)?))
    }

    /// The correlation times `correlation_scale` (no copy at 1).
    fn correlation_scaled(&self, x: Tensor) -> candle_core::Result<Tensor> {
        let s = self.config.correlation_scale;
        if s == 1.0 {
            return Ok(x);
        }
        x.affine(s as f64, 0.0)
    }

    fn forward_parts_here(&self, m: &Tensor, n: &Tensor) -> candle_core::Result<QOutput> {
        let (m, n) = self.scaled(m, n)?;
        let k = self.kernels;
        let (fm, bottom) = self.left.forward(&m, k)?;
        let (fk, _) = self.right.forward(&n, k)?;
        let fast = match k {
            Kernels::Fast => super::kernels::cross_correlate_cpu(&fm, &fk)?,
            Kernels::Candle => None,
        };
        let mut x = self.correlation_scaled(match fast {
            Some(x) => x,
            None => cross_correlate(&fm, &fk)?,
        })?;
        for c in &self.post {
            x = c.forward_act(&x, true, k)?;
        }
        let a = self.post_out.forward_act(&x, false, k)?; // (B, 1, S, S)
        let (b, _, s, _) = a.dims4()?;
        let a = a.reshape((b, s * s))?;
        let v = bottom.mean(D::Minus1)?.mean(D::Minus1)?; // (B, C)
        let v = self.fc2.forward(&self.fc1.forward(&v)?.relu()?)?; // (B, 1)
        let q = a.broadcast_sub(&a.mean_keepdim(1)?)?.broadcast_add(&v)?;
        Ok(QOutput {
            advantage: a.reshape((b, s, s))?,
            q,
            value: v,
        })
    }

    /// The share of positive outputs of every ReLU block over the batch
    /// (`left.down0`, …, `post.c1`, `value.fc1`), and the mean over samples
    /// of the advantage map's standard deviation. A share of 0 is a layer
    /// dead for every input; a spread of 0 gives every action the same value:
    /// the thesis's breakdown.
    pub fn activity(
        &self,
        m: &Tensor,
        n: &Tensor,
    ) -> candle_core::Result<(Vec<(String, f32)>, f32)> {
        let mut rec = Vec::new();
        let (m, n) = self.scaled(m, n)?;
        let k = self.kernels;
        let (fm, bottom) = self.left.forward_recording(&m, k, "left", Some(&mut rec))?;
        let (fk, _) = self
            .right
            .forward_recording(&n, k, "right", Some(&mut rec))?;
        let x = match k {
            Kernels::Fast => super::kernels::cross_correlate_cpu(&fm, &fk)?,
            Kernels::Candle => None,
        }
        .map_or_else(|| cross_correlate(&fm, &fk), Ok)?;
        let mut x = self.correlation_scaled(x)?;
        for (i, c) in self.post.iter().enumerate() {
            x = c.forward_act(&x, true, k)?;
            rec.push((format!("post.c{}", i + 1), active_share(&x)?));
        }
        let a = self.post_out.forward_act(&x, false, k)?;
        let (b, _, s, _) = a.dims4()?;
        let a = a.reshape((b, s * s))?;
        let centred = a.broadcast_sub(&a.mean_keepdim(1)?)?;
        let spread = centred
            .sqr()?
            .mean(1)?
            .sqrt()?
            .mean_all()?
            .to_scalar::<f32>()?;
        let v = bottom.mean(D::Minus1)?.mean(D::Minus1)?;
        let h = self.fc1.forward(&v)?.relu()?;
        rec.push(("value.fc1".into(), active_share(&h)?));
        Ok((rec, spread))
    }

    /// Q values (B, A) for `m` and `n` (see [`QNet::forward_parts`]).
    pub fn forward(&self, m: &Tensor, n: &Tensor) -> candle_core::Result<Tensor> {
        Ok(self.forward_parts(m, n)?.q)
    }
}

/// The device named `name`: "cpu", or "cuda" (GPU 0) in a build with the
/// `cuda` feature.
pub fn device(name: &str) -> Result<Device, QNetError> {
    match name {
        "cpu" => Ok(Device::Cpu),
        "cuda" if cfg!(feature = "cuda") => Ok(Device::new_cuda(0)?),
        "cuda" => Err(QNetError::Device(
            "this build has no CUDA support; rebuild with `cargo build --release --features cuda`"
                .into(),
        )),
        other => Err(QNetError::Device(format!(
            "unknown device {other:?} (cpu or cuda)"
        ))),
    }
}

/// The bytes of `models/cpu-v1.safetensors`, the shipped network
/// ([`QPolicy::learned`]; `models/README.md` has its training log).
pub const CPU_V1: &[u8] = include_bytes!("../../models/cpu-v1.safetensors");

/// Metadata key holding the JSON configuration in a weights file.
pub const CONFIG_KEY: &str = "drystack.qnet.config";
/// Metadata key naming the file format.
pub const FORMAT_KEY: &str = "drystack.format";
/// This module's weights format.
pub const FORMAT: &str = "drystack-qnet-1";

/// A network with the variables it owns: built from a config with He-normal
/// weights, or from a safetensors file.
pub struct QModel {
    /// The variables, by tensor name.
    pub varmap: VarMap,
    /// The network over them.
    pub net: QNet,
}

impl QModel {
    /// A new network with He-normal weights (std √(2 / fan-in)) and zero
    /// biases, drawn from a ChaCha8 stream seeded with `seed` in the order of
    /// the sorted tensor names, so the same seed gives the same weights.
    pub fn new(cfg: &QNetConfig, seed: u64, device: &Device) -> Result<QModel, QNetError> {
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, device);
        let net = QNet::new(cfg, vb)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let data = varmap.data().lock().unwrap_or_else(|p| p.into_inner());
        let mut names: Vec<&String> = data.keys().collect();
        names.sort();
        for name in names {
            let var = &data[name];
            let dims = var.dims().to_vec();
            let n: usize = dims.iter().product();
            let values = if name.ends_with(".weight") {
                let fan_in: usize = dims[1..].iter().product::<usize>().max(1);
                let normal = Normal::new(0.0f32, (2.0 / fan_in as f32).sqrt())
                    .map_err(|e| QNetError::Config(e.to_string()))?;
                (0..n).map(|_| normal.sample(&mut rng)).collect()
            } else {
                vec![0.0f32; n]
            };
            var.set(&Tensor::from_vec(values, dims, device)?)?;
        }
        drop(data);
        Ok(QModel { varmap, net })
    }

    /// Saves the weights and the configuration (in the metadata) as
    /// safetensors, through a temporary file and a rename.
    pub fn save(&self, path: &Path) -> Result<(), QNetError> {
        let file_err = |m: String| QNetError::File {
            path: path.to_path_buf(),
            message: m,
        };
        let data = self.varmap.data().lock().unwrap_or_else(|p| p.into_inner());
        let mut bytes: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
        for (name, var) in data.iter() {
            let v: Vec<f32> = var.as_tensor().flatten_all()?.to_vec1()?;
            bytes.push((
                name.clone(),
                var.dims().to_vec(),
                v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ));
        }
        drop(data);
        let views = bytes
            .iter()
            .map(|(n, shape, b)| {
                safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), b)
                    .map(|v| (n.clone(), v))
                    .map_err(|e| file_err(e.to_string()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let config =
            serde_json::to_string(self.net.config()).map_err(|e| file_err(e.to_string()))?;
        let metadata = HashMap::from([
            (CONFIG_KEY.to_string(), config),
            (FORMAT_KEY.to_string(), FORMAT.to_string()),
        ]);
        let out =
            safetensors::serialize(views, Some(metadata)).map_err(|e| file_err(e.to_string()))?;
        crate::rock::write_atomic(path, &out).map_err(|e| file_err(e.message))
    }

    /// Loads a network saved by [`QModel::save`]. The network is built from
    /// the file's configuration first, then every one of its tensors is
    /// taken from the file: a missing or extra tensor, a wrong shape or
    /// dtype, a truncated or foreign file, or (with `expected`) a different
    /// configuration is an error naming the problem.
    pub fn load(
        path: &Path,
        expected: Option<&QNetConfig>,
        device: &Device,
    ) -> Result<QModel, QNetError> {
        let buf = std::fs::read(path).map_err(|source| QNetError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        QModel::from_bytes(&buf, path, expected, device)
    }

    /// [`QModel::load`] from the file's bytes; `label` names them in errors.
    pub fn from_bytes(
        buf: &[u8],
        label: &Path,
        expected: Option<&QNetConfig>,
        device: &Device,
    ) -> Result<QModel, QNetError> {
        let file_err = |m: String| QNetError::File {
            path: label.to_path_buf(),
            message: m,
        };
        let st = safetensors::SafeTensors::deserialize(buf)
            .map_err(|e| file_err(format!("not a safetensors file (or truncated): {e}")))?;
        let (_, meta) = safetensors::SafeTensors::read_metadata(buf)
            .map_err(|e| file_err(format!("unreadable header: {e}")))?;
        let info = meta.metadata().clone().unwrap_or_default();
        match info.get(FORMAT_KEY) {
            Some(f) if f == FORMAT => {}
            Some(f) => return Err(file_err(format!("format {f:?}, expected {FORMAT:?}"))),
            None => {
                return Err(file_err(format!(
                    "no {FORMAT_KEY} metadata: not a drystack Q-network"
                )))
            }
        }
        let cfg: QNetConfig = serde_json::from_str(
            info.get(CONFIG_KEY)
                .ok_or_else(|| file_err(format!("no {CONFIG_KEY} metadata")))?,
        )
        .map_err(|e| file_err(format!("bad configuration metadata: {e}")))?;
        if let Some(want) = expected {
            if *want != cfg {
                return Err(file_err(format!(
                    "configuration {cfg:?} differs from the expected {want:?}"
                )));
            }
        }
        // Build the model first, so every variable it needs is known.
        let model = QModel::new(&cfg, 0, device)?;
        let data = model
            .varmap
            .data()
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        let mut names: Vec<&String> = data.keys().collect();
        names.sort();
        for name in &names {
            let view = st
                .tensor(name)
                .map_err(|_| file_err(format!("missing tensor {name}")))?;
            let var = &data[*name];
            if view.shape() != var.dims() {
                return Err(file_err(format!(
                    "tensor {name} has shape {:?}, the network needs {:?}",
                    view.shape(),
                    var.dims()
                )));
            }
            if view.dtype() != safetensors::Dtype::F32 {
                return Err(file_err(format!(
                    "tensor {name} is {:?}, expected F32",
                    view.dtype()
                )));
            }
            let values: Vec<f32> = view
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            if let Some(k) = values.iter().position(|v| !v.is_finite()) {
                return Err(file_err(format!(
                    "tensor {name} holds a non-finite value at {k}"
                )));
            }
            var.set(&Tensor::from_vec(values, var.dims(), device)?)?;
        }
        if let Some(extra) = st.names().into_iter().find(|n| !data.contains_key(*n)) {
            return Err(file_err(format!(
                "unexpected tensor {extra} (not part of this network)"
            )));
        }
        drop(data);
        Ok(model)
    }
}

/// The greedy policy of a Q-network: the action of highest Q. Cloning
/// shares the weights.
#[derive(Clone, Debug)]
pub struct QPolicy {
    net: QNet,
    device: Device,
    name: String,
}

impl QPolicy {
    /// A greedy policy over `net` on `device`.
    pub fn new(net: QNet, device: Device) -> QPolicy {
        QPolicy {
            net,
            device,
            name: "q-network".into(),
        }
    }

    /// The same policy under another name (as tables print it).
    pub fn named(self, name: &str) -> QPolicy {
        QPolicy {
            name: name.into(),
            ..self
        }
    }

    /// The shipped learned policy (`models/cpu-v1.safetensors`, embedded
    /// in the library): the `cpu` preset's best network. Named "learned".
    pub fn learned() -> Result<QPolicy, QNetError> {
        let device = Device::Cpu;
        let model = QModel::from_bytes(
            CPU_V1,
            Path::new("<embedded models/cpu-v1.safetensors>"),
            None,
            &device,
        )?;
        Ok(QPolicy::new(model.net, device).named("learned"))
    }

    /// Loads a checkpoint (see [`QModel::load`]) on the CPU.
    pub fn load(path: &Path) -> Result<QPolicy, QNetError> {
        let device = Device::Cpu;
        Ok(QPolicy::new(QModel::load(path, None, &device)?.net, device))
    }

    /// The network.
    pub fn net(&self) -> &QNet {
        &self.net
    }
}

impl Policy for QPolicy {
    fn name(&self) -> &str {
        &self.name
    }

    fn decide(&mut self, full: &Observation) -> Result<Decision, PolicyError> {
        let cfg = self.net.config();
        let (o, k) = (cfg.overhead, cfg.object);
        let factor = super::resolution::factor_for(o, k)?;
        check_map(&full.overhead, "overhead", (o * factor, o * factor))?;
        check_map(&full.goal, "goal", (o * factor, o * factor))?;
        check_map(&full.object, "object", (k * factor, k * factor))?;
        let coarse;
        let obs = if factor == 1 {
            full
        } else {
            coarse = super::resolution::downsample(full, factor);
            &coarse
        };
        let (q, best) = self.q_values(obs).map_err(QNetError::from)?;
        let s = cfg.action_side();
        let (i, j) = (best / s, best % s);
        Ok(Decision {
            action: super::resolution::to_env_action(i, j, factor),
            values: Some(super::resolution::upsample_values(&q, s, factor)),
        })
    }
}

impl QPolicy {
    /// Q values of every action of the network's own grid, for maps already
    /// at the network's resolution, and the index of the highest (ties go to
    /// the first).
    pub fn q_values(&self, obs: &Observation) -> candle_core::Result<(Vec<f32>, usize)> {
        q_values(&self.net, obs, &self.device)
    }
}

/// Q values of every action of `net`'s own grid for maps already at its
/// resolution, and the index of the highest (ties go to the first).
pub fn q_values(
    net: &QNet,
    obs: &Observation,
    device: &Device,
) -> candle_core::Result<(Vec<f32>, usize)> {
    let cfg = net.config();
    let (o, k) = (cfg.overhead, cfg.object);
    let mut m: Vec<f32> = obs.overhead.iter().copied().collect();
    m.extend(obs.goal.iter().copied());
    let m = Tensor::from_vec(m, (1, 2, o, o), device)?;
    let n = Tensor::from_vec(
        obs.object.iter().copied().collect::<Vec<f32>>(),
        (1, 1, k, k),
        device,
    )?;
    let q: Vec<f32> = net.forward(&m, &n)?.flatten_all()?.to_vec1()?;
    let best = argmax(&q);
    Ok((q, best))
}

/// Index of the largest value (the first among equals; 0 for an empty slice).
pub fn argmax(q: &[f32]) -> usize {
    q.iter()
        .enumerate()
        .fold(
            (0, f32::NEG_INFINITY),
            |b, (i, &v)| if v > b.1 { (i, v) } else { b },
        )
        .0
}
