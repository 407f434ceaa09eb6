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
//! - Yaw: with `yaws` = n > 1 the object input holds the rock's map at n
//!   yaws (evenly over a full turn from 0); the right branch runs on the n
//!   maps as one batch and each is correlated with the same left-branch
//!   features, so A holds n maps, one per yaw. n = 1 is the thesis's network.
//! - Dueling: the global average of the left branch's bottom features, a
//!   `dueling_units` FC + ReLU, then FC 1: V. Q = A − mean(A) + V, the mean
//!   over every action of every yaw.
//!
//! Tensor names (`vb.pp`) are those of the PyTorch yardstick in
//! `shared/bench/torch_qnet.py` (`left.down0.c1.weight`, `left.up0.t.weight`,
//! `post.c1.bias`, `value.fc1.weight`, …), so weights move between the two.
//! Inputs are in metres, as the observation holds them.

mod greedy;
mod layers;
mod model;

pub use greedy::{
    argmax, flip_action, flip_map, q_values, q_values_at, q_values_symmetric, yaw_objects, QPolicy,
    Symmetries, CPU_V2,
};
pub use layers::{cross_correlate, max_pool2};
pub use model::{QModel, CONFIG_KEY, FORMAT, FORMAT_KEY};

use candle_core::{Device, Module, Tensor, D};
use candle_nn::VarBuilder;
use layers::{active_share, Conv, UNet};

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
    /// Yaws the network scores, n (evenly over a full turn from 0): the
    /// object input is (B, n, object, object) and Q holds n × action_side²
    /// values, yaw-major. 1 (the default, and every file without the key) is
    /// the thesis's unrotated action space.
    #[serde(default = "one_yaw")]
    pub yaws: usize,
}

fn one() -> f32 {
    1.0
}

fn one_yaw() -> usize {
    1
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
            yaws: 1,
        }
    }
}

impl QNetConfig {
    /// Side of the action map, px: overhead − object + 1.
    pub fn action_side(&self) -> usize {
        self.overhead + 1 - self.object
    }

    /// Actions scored per state: yaws × action_side².
    pub fn actions(&self) -> usize {
        self.yaws * self.action_side() * self.action_side()
    }

    /// Yaw k of the network's n (rad): 2πk / n.
    pub fn yaw(&self, k: usize) -> f64 {
        std::f64::consts::TAU * k as f64 / self.yaws as f64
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
        let n = self.yaws as f64;
        b as f64
            * (unet(2, self.left_levels, self.overhead)
                + n * (unet(1, self.right_levels, self.object) + xcorr + post)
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
        if self.yaws == 0 || self.yaws > 64 {
            return bad(format!("yaws must be in 1..=64, not {}", self.yaws));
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
    /// Q values, (B, A) with A = yaws × action_side² (yaw-major).
    pub q: Tensor,
    /// The advantage maps, (B, yaws × action_side, action_side): yaw k's
    /// map is rows k·action_side.. (with one yaw, the thesis's map).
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
    /// goal, m) and `n` (B, yaws, h, h: the object map at each yaw, m).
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

    /// The object maps (B, n, h, h) as one batch of single maps (B·n, 1,
    /// h, h), checked against the configuration's yaw count.
    fn object_batch(&self, n: &Tensor) -> candle_core::Result<Tensor> {
        let (b, y, h, w) = n.dims4()?;
        if y != self.config.yaws {
            candle_core::bail!(
                "the object input has {y} maps, the network scores {} yaws",
                self.config.yaws
            );
        }
        if y == 1 {
            return Ok(n.clone());
        }
        n.reshape((b * y, 1, h, w))
    }

    /// The left branch's features (B, C, H, W) repeated for each yaw (B·n,
    /// C, H, W), so that each turned object map meets the same features.
    fn per_yaw(&self, fm: Tensor) -> candle_core::Result<Tensor> {
        let y = self.config.yaws;
        if y == 1 {
            return Ok(fm);
        }
        let (b, c, h, w) = fm.dims4()?;
        fm.unsqueeze(1)?
            .broadcast_as((b, y, c, h, w))?
            .reshape((b * y, c, h, w))
    }

    /// The correlated, scaled features of both branches (B·n, 1, S, S).
    fn correlate(&self, fm: Tensor, fk: &Tensor) -> candle_core::Result<Tensor> {
        let fm = self.per_yaw(fm)?;
        let fast = match self.kernels {
            Kernels::Fast => super::kernels::cross_correlate_cpu(&fm, fk)?,
            Kernels::Candle => None,
        };
        self.correlation_scaled(match fast {
            Some(x) => x,
            None => cross_correlate(&fm, fk)?,
        })
    }

    fn forward_parts_here(&self, m: &Tensor, n: &Tensor) -> candle_core::Result<QOutput> {
        let (m, n) = self.scaled(m, n)?;
        let n = self.object_batch(&n)?;
        let k = self.kernels;
        let (fm, bottom) = self.left.forward(&m, k)?;
        let (fk, _) = self.right.forward(&n, k)?;
        let mut x = self.correlate(fm, &fk)?;
        for c in &self.post {
            x = c.forward_act(&x, true, k)?;
        }
        let a = self.post_out.forward_act(&x, false, k)?; // (B·n, 1, S, S)
        let (_, _, s, _) = a.dims4()?;
        let b = bottom.dim(0)?;
        let y = self.config.yaws;
        let a = a.reshape((b, y * s * s))?;
        let v = bottom.mean(D::Minus1)?.mean(D::Minus1)?; // (B, C)
        let v = self.fc2.forward(&self.fc1.forward(&v)?.relu()?)?; // (B, 1)
        let q = a.broadcast_sub(&a.mean_keepdim(1)?)?.broadcast_add(&v)?;
        Ok(QOutput {
            advantage: a.reshape((b, y * s, s))?,
            q,
            value: v,
        })
    }

    /// The state value V (B, 1) alone: the left branch and the value
    /// stream, which see only the overhead and goal maps (B, 2, H, H, m).
    pub fn value(&self, m: &Tensor) -> candle_core::Result<Tensor> {
        let run = || {
            let s = self.config.input_scale;
            let m = if s == 1.0 {
                m.clone()
            } else {
                m.affine(s as f64, 0.0)?
            };
            let (_, bottom) = self.left.forward(&m, self.kernels)?;
            let v = bottom.mean(D::Minus1)?.mean(D::Minus1)?;
            self.fc2.forward(&self.fc1.forward(&v)?.relu()?)
        };
        if rayon::current_thread_index().is_none() {
            return rayon::scope(|_| run());
        }
        run()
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
        let n = self.object_batch(&n)?;
        let k = self.kernels;
        let (fm, bottom) = self.left.forward_recording(&m, k, "left", Some(&mut rec))?;
        let (fk, _) = self
            .right
            .forward_recording(&n, k, "right", Some(&mut rec))?;
        let mut x = self.correlate(fm, &fk)?;
        for (i, c) in self.post.iter().enumerate() {
            x = c.forward_act(&x, true, k)?;
            rec.push((format!("post.c{}", i + 1), active_share(&x)?));
        }
        let a = self.post_out.forward_act(&x, false, k)?;
        let (_, _, s, _) = a.dims4()?;
        let b = bottom.dim(0)?;
        let a = a.reshape((b, self.config.yaws * s * s))?;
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
