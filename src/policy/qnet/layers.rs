//! The network's layers: convolutions, U-Net levels and the
//! cross-correlation of the two branches.

use super::Kernels;
use crate::policy::kernels;
use candle_core::{DType, Tensor};
use candle_nn::VarBuilder;

/// A 2-D convolution with bias, stride 1.
#[derive(Clone, Debug)]
pub(super) struct Conv {
    weight: Tensor,
    bias: Tensor,
    padding: usize,
}

impl Conv {
    pub(super) fn new(
        cin: usize,
        cout: usize,
        k: usize,
        vb: VarBuilder,
    ) -> candle_core::Result<Conv> {
        Ok(Conv {
            weight: vb.get((cout, cin, k, k), "weight")?,
            bias: vb.get(cout, "bias")?,
            padding: k / 2,
        })
    }

    /// The convolution, then ReLU if `relu` (fused in the fast kernels).
    pub(super) fn forward_act(
        &self,
        x: &Tensor,
        relu: bool,
        kernels: Kernels,
    ) -> candle_core::Result<Tensor> {
        match kernels {
            Kernels::Fast => kernels::conv2d_same(x, &self.weight, &self.bias, relu),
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
pub(super) struct Block {
    c1: Conv,
    c2: Conv,
}

impl Block {
    pub(super) fn new(cin: usize, cout: usize, vb: VarBuilder) -> candle_core::Result<Block> {
        Ok(Block {
            c1: Conv::new(cin, cout, 3, vb.pp("c1"))?,
            c2: Conv::new(cout, cout, 3, vb.pp("c2"))?,
        })
    }
}

impl Block {
    pub(super) fn forward(&self, x: &Tensor, kernels: Kernels) -> candle_core::Result<Tensor> {
        self.c2
            .forward_act(&self.c1.forward_act(x, true, kernels)?, true, kernels)
    }
}

/// A level going up: 2×2 stride-2 transposed conv + ReLU, concatenation with
/// the skip, then a [`Block`] (named c1, c2 like the yardstick's `Up`).
#[derive(Clone, Debug)]
pub(super) struct Up {
    t_weight: Tensor,
    t_bias: Tensor,
    block: Block,
}

impl Up {
    pub(super) fn new(cin: usize, cout: usize, vb: VarBuilder) -> candle_core::Result<Up> {
        Ok(Up {
            t_weight: vb.pp("t").get((cin, cout, 2, 2), "weight")?,
            t_bias: vb.pp("t").get(cout, "bias")?,
            block: Block::new(2 * cout, cout, vb)?,
        })
    }

    pub(super) fn forward(
        &self,
        x: &Tensor,
        skip: &Tensor,
        kernels: Kernels,
    ) -> candle_core::Result<Tensor> {
        let u = match kernels {
            Kernels::Fast => kernels::conv_transpose2x2(x, &self.t_weight, &self.t_bias, true)?,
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
pub(super) struct UNet {
    downs: Vec<Block>,
    bottom: Block,
    ups: Vec<Up>,
    out: Conv,
}

impl UNet {
    pub(super) fn new(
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

    pub(super) fn forward(
        &self,
        x: &Tensor,
        kernels: Kernels,
    ) -> candle_core::Result<(Tensor, Tensor)> {
        self.forward_recording(x, kernels, "", None)
    }

    /// The forward pass; with `rec`, the share of positive outputs of every
    /// ReLU block is appended to it, named after the block.
    pub(super) fn forward_recording(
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
pub(super) fn active_share(t: &Tensor) -> candle_core::Result<f32> {
    let n = t.elem_count().max(1) as f32;
    let pos: f32 = t.gt(0f32)?.to_dtype(DType::F32)?.sum_all()?.to_scalar()?;
    Ok(pos / n)
}
