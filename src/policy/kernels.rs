//! Faster CPU versions of the network's layers, each checked against the
//! candle op it replaces (`tests/kernels.rs`).
//!
//! - [`conv2d_same`]: a stride-1 convolution with "same" zero padding, as a
//!   candle custom op. Forward: tasks of (sample, 16 output rows, block of
//!   output channels), each an im2col into a cache-sized scratch buffer and
//!   one matrix product written straight into the output with the bias and
//!   ReLU; small images are split by channels so that a single observation
//!   (B = 1) keeps every core busy. Backward, per sample and 16-row block:
//!   the kernel gradient as dY · colsᵀ and the input gradient as
//!   col2im(Wᵀ · dY), with the block's buffers in cache. candle's own
//!   conv2d forward reaches about 5 GFLOP/s on these shapes, and its input
//!   gradient goes through a naive transposed convolution.
//! - [`conv_transpose2x2`]: the 2×2 stride-2 transposed convolution as one
//!   matrix product per sample and a pixel shuffle, with bias and ReLU fused.
//! - [`cross_correlate_cpu`]: the per-sample correlation as one small matrix
//!   product per input row over a strided (never copied) width unfold.
//!
//! The matrix products are ndarray's (matrixmultiply, one thread per task,
//! rayon across tasks); the loops are plain safe Rust over slices. Scratch
//! buffers live per thread between calls: fresh large buffers cost page
//! faults and zeroing, about a fifth of an update's time when measured.

use candle_core::{CpuStorage, CustomOp2, CustomOp3, Layout, Result, Shape, Tensor};
use ndarray::linalg::general_mat_mul;
use ndarray::{Array2, ArrayView2, ArrayViewMut2, ShapeBuilder};
use rayon::prelude::*;

/// Copies the contiguous f32 data of a storage/layout pair.
fn f32_data<'a>(s: &'a CpuStorage, l: &Layout) -> Result<&'a [f32]> {
    let data = s.as_slice::<f32>()?;
    match l.contiguous_offsets() {
        Some((a, b)) => Ok(&data[a..b]),
        None => candle_core::bail!("drystack kernels need contiguous inputs"),
    }
}

/// Runs `f` on the contiguous f32 data of a CPU tensor, in place.
fn with_f32<R>(t: &Tensor, f: impl FnOnce(&[f32]) -> Result<R>) -> Result<R> {
    let t = t.contiguous()?;
    let (storage, layout) = t.storage_and_layout();
    match &*storage {
        candle_core::Storage::Cpu(cpu) => f(f32_data(cpu, layout)?),
        _ => candle_core::bail!("drystack kernels run on CPU tensors"),
    }
}

/// im2col of output rows `rows` of one sample: `x` (C, H, W) to cols
/// (C·k·k, rows.len()·W), zero padding `p`, stride 1 ("same" output size for
/// p = k/2).
#[allow(clippy::too_many_arguments)]
fn im2col(
    x: &[f32],
    c: usize,
    h: usize,
    w: usize,
    k: usize,
    p: usize,
    rows: std::ops::Range<usize>,
    cols: &mut [f32],
) {
    let hw = h * w;
    let n = rows.len() * w;
    for ci in 0..c {
        let plane = &x[ci * hw..(ci + 1) * hw];
        for ky in 0..k {
            for kx in 0..k {
                let row = &mut cols[((ci * k + ky) * k + kx) * n..][..n];
                for (r, y) in rows.clone().enumerate() {
                    let sy = y as isize + ky as isize - p as isize;
                    let dst = &mut row[r * w..(r + 1) * w];
                    if sy < 0 || sy >= h as isize {
                        dst.fill(0.0);
                        continue;
                    }
                    let src = &plane[sy as usize * w..(sy as usize + 1) * w];
                    let shift = kx as isize - p as isize;
                    // dst[x] = src[x + shift] where in range, else 0.
                    let (lo, hi) = (
                        (-shift).max(0) as usize,
                        (w as isize - shift).clamp(0, w as isize) as usize,
                    );
                    dst[..lo.min(w)].fill(0.0);
                    if lo < hi {
                        let s0 = (lo as isize + shift) as usize;
                        dst[lo..hi].copy_from_slice(&src[s0..s0 + (hi - lo)]);
                    }
                    dst[hi.max(lo).min(w)..].fill(0.0);
                }
            }
        }
    }
}

/// col2im of output rows `rows` of one sample: adds cols
/// (C·k·k, rows.len()·W) back into `x` (C, H, W) (the inverse of [`im2col`]).
#[allow(clippy::too_many_arguments)]
fn col2im(
    cols: &[f32],
    c: usize,
    h: usize,
    w: usize,
    k: usize,
    p: usize,
    rows: std::ops::Range<usize>,
    x: &mut [f32],
) {
    let hw = h * w;
    let n = rows.len() * w;
    for ci in 0..c {
        let plane = &mut x[ci * hw..(ci + 1) * hw];
        for ky in 0..k {
            for kx in 0..k {
                let row = &cols[((ci * k + ky) * k + kx) * n..][..n];
                for (r, y) in rows.clone().enumerate() {
                    let sy = y as isize + ky as isize - p as isize;
                    if sy < 0 || sy >= h as isize {
                        continue;
                    }
                    let src = &row[r * w..(r + 1) * w];
                    let dst = &mut plane[sy as usize * w..(sy as usize + 1) * w];
                    let shift = kx as isize - p as isize;
                    let (lo, hi) = (
                        (-shift).max(0) as usize,
                        (w as isize - shift).clamp(0, w as isize) as usize,
                    );
                    if lo < hi {
                        let s0 = (lo as isize + shift) as usize;
                        for (d, s) in dst[s0..s0 + (hi - lo)].iter_mut().zip(&src[lo..hi]) {
                            *d += s;
                        }
                    }
                }
            }
        }
    }
}

thread_local! {
    /// Two scratch buffers per thread, kept between calls: the kernels run
    /// many times per update, and fresh large buffers cost page faults and
    /// zeroing (about a fifth of an update's time, measured).
    static SCRATCH: std::cell::RefCell<[Vec<f32>; 3]> = const {
        std::cell::RefCell::new([Vec::new(), Vec::new(), Vec::new()])
    };
}

/// Runs `f` with this thread's three scratch buffers.
fn with_scratch<R>(f: impl FnOnce(&mut Vec<f32>, &mut Vec<f32>, &mut Vec<f32>) -> R) -> R {
    SCRATCH.with(|s| {
        let mut s = s.borrow_mut();
        let [a, b, c] = &mut *s;
        f(a, b, c)
    })
}

/// The first `n` values of `buf`, growing it if needed; the contents are
/// whatever was there (callers overwrite them).
fn grown(buf: &mut Vec<f32>, n: usize) -> &mut [f32] {
    if buf.len() < n {
        buf.resize(n, 0.0);
    }
    &mut buf[..n]
}

/// How many blocks to split `channels` output channels into, given `tasks`
/// tasks without the split: the smallest power of two that gives every
/// thread two tasks, keeping blocks of at least `min_per_block` channels
/// that divide `channels` evenly.
fn channel_groups(tasks: usize, channels: usize, min_per_block: usize) -> usize {
    let want = 2 * rayon::current_num_threads();
    let mut groups = 1;
    while tasks * groups < want
        && channels % (groups * 2) == 0
        && channels / (groups * 2) >= min_per_block
    {
        groups *= 2;
    }
    groups
}

/// Rows of output pixels per task: enough columns for an efficient matrix
/// product, few enough that the cols buffer stays in cache.
const ROWS_PER_TASK: usize = 16;

fn mat<'a>(
    data: &'a [f32],
    rows: usize,
    cols: usize,
    stride: usize,
) -> Result<ArrayView2<'a, f32>> {
    ArrayView2::from_shape((rows, cols).strides((stride, 1)), data)
        .map_err(|e| candle_core::Error::Msg(format!("kernel view: {e}")))
}

/// The convolution as a custom op over (x, w, bias), so that its backward
/// is ours; the bias and, with `relu`, the ReLU are applied in the same pass.
struct ConvSame {
    k: usize,
    relu: bool,
}

impl CustomOp3 for ConvSame {
    fn name(&self) -> &'static str {
        "drystack-conv2d-same"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (b, c, h, w) = l1.shape().dims4()?;
        let cout = l2.shape().dims4()?.0;
        let (x, wt, bias) = (f32_data(s1, l1)?, f32_data(s2, l2)?, f32_data(s3, l3)?);
        let (k, p, hw) = (self.k, self.k / 2, h * w);
        let kk = c * k * k;
        let relu = self.relu;
        // Tasks: (sample, block of output rows, block of output channels).
        // Each owns its block of its output planes, so results go straight
        // into y. Small images (the U-Net's deep levels, where the channels
        // are) are split by channels too, so that B = 1 uses every core.
        let mut y = vec![0.0f32; b * cout * hw];
        let blocks = h.div_ceil(ROWS_PER_TASK);
        let groups = channel_groups(b * blocks, cout, 8);
        let per_group = cout / groups;
        let mut tasks: Vec<(usize, usize, usize, Vec<&mut [f32]>)> = Vec::new();
        for (i, sample) in y.chunks_mut(cout * hw).enumerate() {
            let mut per_block: Vec<Vec<&mut [f32]>> =
                (0..blocks).map(|_| Vec::with_capacity(cout)).collect();
            for plane in sample.chunks_mut(hw) {
                for (kb, blk) in plane.chunks_mut(ROWS_PER_TASK * w).enumerate() {
                    per_block[kb].push(blk);
                }
            }
            for (kb, outs) in per_block.into_iter().enumerate() {
                let mut outs = outs.into_iter();
                for g in 0..groups {
                    let part: Vec<&mut [f32]> = outs.by_ref().take(per_group).collect();
                    tasks.push((i, kb * ROWS_PER_TASK, g * per_group, part));
                }
            }
        }
        tasks
            .into_par_iter()
            .try_for_each(|(i, y0, o0, mut outs)| -> Result<()> {
                let y1 = (y0 + ROWS_PER_TASK).min(h);
                let n = (y1 - y0) * w;
                let wm = mat(&wt[o0 * kk..(o0 + per_group) * kk], per_group, kk, kk)?;
                with_scratch(|cols, prod, _| {
                    let cols = grown(cols, kk * n);
                    im2col(
                        &x[i * c * hw..(i + 1) * c * hw],
                        c,
                        h,
                        w,
                        k,
                        p,
                        y0..y1,
                        cols,
                    );
                    let prod = grown(prod, per_group * n);
                    let mut pm = ArrayViewMut2::from_shape((per_group, n), &mut prod[..])
                        .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
                    general_mat_mul(1.0, &wm, &mat(cols, kk, n, n)?, 0.0, &mut pm);
                    for (o, dst) in outs.iter_mut().enumerate() {
                        let bo = bias[o0 + o];
                        let src = &prod[o * n..(o + 1) * n];
                        if relu {
                            for (d, s) in dst.iter_mut().zip(src) {
                                *d = (s + bo).max(0.0);
                            }
                        } else {
                            for (d, s) in dst.iter_mut().zip(src) {
                                *d = s + bo;
                            }
                        }
                    }
                    Ok(())
                })
            })?;
        Ok((CpuStorage::F32(y), Shape::from((b, cout, h, w))))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _bias: &Tensor,
        res: &Tensor,
        dy: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (b, c, h, wd) = x.dims4()?;
        let cout = w.dim(0)?;
        let (k, p, hw) = (self.k, self.k / 2, h * wd);
        let kk = c * k * k;
        let relu = self.relu;
        let mut dx = vec![0.0f32; b * c * hw];
        // Read the tensors in place (no copies): x, w, dY and, for the ReLU
        // mask, the output.
        let parts = with_f32(x, |xv| {
            with_f32(w, |wv| {
                with_f32(dy, |dyv| {
                    with_f32(res, |outv| {
                        // Wᵀ (kk × cout). Per sample: dW_i = dY_i · cols_iᵀ,
                        // dX_i = col2im(Wᵀ · dY_i), db_i = Σ dY_i.
                        let wtm = mat(wv, cout, kk, kk)?.reversed_axes();
                        dx.par_chunks_mut(c * hw)
                            .enumerate()
                            .map(|(i, dxi)| {
                                with_scratch(|cols, dcols, g| {
                                    let span = i * cout * hw..(i + 1) * cout * hw;
                                    let g = grown(g, cout * hw);
                                    g.copy_from_slice(&dyv[span.clone()]);
                                    if relu {
                                        // ReLU's gradient: zero where the output was clipped.
                                        for (gv, o) in g.iter_mut().zip(&outv[span]) {
                                            if *o <= 0.0 {
                                                *gv = 0.0;
                                            }
                                        }
                                    }
                                    let db: Vec<f32> =
                                        g.chunks_exact(hw).map(|r| r.iter().sum()).collect();
                                    // Blocks of output rows, so that the unfolded
                                    // input and its gradient stay in cache.
                                    let xi = &xv[i * c * hw..(i + 1) * c * hw];
                                    let mut dw = Array2::<f32>::zeros((cout, kk));
                                    for y0 in (0..h).step_by(ROWS_PER_TASK) {
                                        let y1 = (y0 + ROWS_PER_TASK).min(h);
                                        let n = (y1 - y0) * wd;
                                        let cols = grown(cols, kk * n);
                                        im2col(xi, c, h, wd, k, p, y0..y1, cols);
                                        let gb = mat(&g[y0 * wd..], cout, n, hw)?;
                                        general_mat_mul(
                                            1.0,
                                            &gb,
                                            &mat(cols, kk, n, n)?.reversed_axes(),
                                            1.0,
                                            &mut dw,
                                        );
                                        let dcols = grown(dcols, kk * n);
                                        let mut dc =
                                            ArrayViewMut2::from_shape((kk, n), &mut dcols[..])
                                                .map_err(|e| {
                                                    candle_core::Error::Msg(e.to_string())
                                                })?;
                                        general_mat_mul(1.0, &wtm, &gb, 0.0, &mut dc);
                                        col2im(dcols, c, h, wd, k, p, y0..y1, dxi);
                                    }
                                    Ok((dw, db))
                                })
                            })
                            .collect::<Result<Vec<_>>>()
                    })
                })
            })
        })?;
        let mut dw = Array2::<f32>::zeros((cout, kk));
        let mut db = vec![0.0f32; cout];
        for (dwi, dbi) in parts {
            dw += &dwi;
            for (a, v) in db.iter_mut().zip(dbi) {
                *a += v;
            }
        }
        let dev = x.device();
        Ok((
            Some(Tensor::from_vec(dx, (b, c, h, wd), dev)?),
            Some(Tensor::from_vec(
                dw.into_raw_vec_and_offset().0,
                (cout, c, k, k),
                dev,
            )?),
            Some(Tensor::from_vec(db, cout, dev)?),
        ))
    }
}

/// A stride-1 convolution of `x` (B, C, H, W) with `w` (Cout, C, k, k), k
/// odd, zero padding k/2 (output H × W), plus `bias` (Cout), then ReLU if
/// `relu`. Equal to `x.conv2d(w, k/2, 1, 1, 1) + bias` (and `.relu()`),
/// with faster forward and backward for f32 on the CPU (other dtypes and
/// devices use candle's ops).
pub fn conv2d_same(x: &Tensor, w: &Tensor, bias: &Tensor, relu: bool) -> Result<Tensor> {
    let (_, _, k, k2) = w.dims4()?;
    if k != k2 || k % 2 == 0 {
        candle_core::bail!("conv2d_same takes square odd kernels, got {k}×{k2}");
    }
    if !x.device().is_cpu() || x.dtype() != candle_core::DType::F32 {
        // The kernels are f32 CPU code; elsewhere candle's op does the work.
        let y = x
            .conv2d(w, k / 2, 1, 1, 1)?
            .broadcast_add(&bias.reshape((1, (), 1, 1))?)?;
        return if relu { y.relu() } else { Ok(y) };
    }
    x.contiguous()?
        .apply_op3(&w.contiguous()?, &bias.contiguous()?, ConvSame { k, relu })
}

/// The 2×2 stride-2 transposed convolution as a custom op over (x, w, bias):
/// every output pixel has exactly one input pixel, so per sample it is one
/// matrix product Y = Wᵀ·X ((Cout·2·2) × H·W) and a pixel shuffle, with the
/// bias and, with `relu`, the ReLU applied as the product is written out.
/// Backward: G = the shuffled-back output gradient (ReLU-masked),
/// dX = W·G, dW = X·Gᵀ, db = Σ G.
struct ConvT2 {
    relu: bool,
}

impl CustomOp3 for ConvT2 {
    fn name(&self) -> &'static str {
        "drystack-conv-transpose2x2"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (b, cin, h, w) = l1.shape().dims4()?;
        let cout = l2.shape().dims4()?.1;
        let (x, wt, bias) = (f32_data(s1, l1)?, f32_data(s2, l2)?, f32_data(s3, l3)?);
        let hw = h * w;
        let relu = self.relu;
        // Tasks: (sample, block of output channels); a block's planes are
        // contiguous in the output.
        let groups = channel_groups(b, cout, 4);
        let per = cout / groups;
        let wm = mat(wt, cin, cout * 4, cout * 4)?; // W[ci, (o, a, c)]
        let mut y = vec![0.0f32; b * cout * 4 * hw];
        y.par_chunks_mut(per * 4 * hw)
            .enumerate()
            .try_for_each(|(task, out)| -> Result<()> {
                let (i, o0) = (task / groups, task % groups * per);
                let xi = mat(&x[i * cin * hw..(i + 1) * cin * hw], cin, hw, hw)?;
                let wg = wm
                    .slice(ndarray::s![.., o0 * 4..(o0 + per) * 4])
                    .reversed_axes();
                with_scratch(|prod, _, _| {
                    let prod = grown(prod, per * 4 * hw);
                    let mut pm = ArrayViewMut2::from_shape((per * 4, hw), &mut prod[..])
                        .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
                    general_mat_mul(1.0, &wg, &xi, 0.0, &mut pm);
                    for o in 0..per {
                        let bo = bias[o0 + o];
                        let plane = &mut out[o * 4 * hw..(o + 1) * 4 * hw];
                        for a in 0..2 {
                            for c in 0..2 {
                                let src = &prod[(o * 4 + a * 2 + c) * hw..][..hw];
                                for yy in 0..h {
                                    let row = &mut plane[(2 * yy + a) * 2 * w..][..2 * w];
                                    for (xx, v) in src[yy * w..(yy + 1) * w].iter().enumerate() {
                                        let v = v + bo;
                                        row[2 * xx + c] = if relu { v.max(0.0) } else { v };
                                    }
                                }
                            }
                        }
                    }
                    Ok(())
                })
            })?;
        Ok((CpuStorage::F32(y), Shape::from((b, cout, 2 * h, 2 * w))))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _bias: &Tensor,
        res: &Tensor,
        dy: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (b, cin, h, wd) = x.dims4()?;
        let cout = w.dim(1)?;
        let hw = h * wd;
        let relu = self.relu;
        let mut dx = vec![0.0f32; b * cin * hw];
        let parts = with_f32(x, |xv| {
            with_f32(w, |wv| {
                with_f32(dy, |dyv| {
                    with_f32(res, |outv| {
                        let wm = mat(wv, cin, cout * 4, cout * 4)?;
                        dx.par_chunks_mut(cin * hw)
                            .enumerate()
                            .map(|(i, dxi)| {
                                with_scratch(|g, _, _| {
                                    // G[(o, a, c), (y, x)] = dY[o, 2y + a, 2x + c], masked.
                                    let g = grown(g, cout * 4 * hw);
                                    let span = i * cout * 4 * hw..(i + 1) * cout * 4 * hw;
                                    let (dyi, oi) = (&dyv[span.clone()], &outv[span]);
                                    for o in 0..cout {
                                        for a in 0..2 {
                                            for c in 0..2 {
                                                let dst = &mut g[(o * 4 + a * 2 + c) * hw..][..hw];
                                                for yy in 0..h {
                                                    let at = o * 4 * hw + (2 * yy + a) * 2 * wd + c;
                                                    for xx in 0..wd {
                                                        let p = at + 2 * xx;
                                                        dst[yy * wd + xx] = if relu && oi[p] <= 0.0
                                                        {
                                                            0.0
                                                        } else {
                                                            dyi[p]
                                                        };
                                                    }
                                                }
                                            }
                                        }
                                    }
                                    let gm = mat(g, cout * 4, hw, hw)?;
                                    let mut dxm = ArrayViewMut2::from_shape((cin, hw), dxi)
                                        .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
                                    general_mat_mul(1.0, &wm, &gm, 0.0, &mut dxm);
                                    let xi =
                                        mat(&xv[i * cin * hw..(i + 1) * cin * hw], cin, hw, hw)?;
                                    let mut dw = Array2::<f32>::zeros((cin, cout * 4));
                                    general_mat_mul(1.0, &xi, &gm.t(), 0.0, &mut dw);
                                    let db: Vec<f32> =
                                        g.chunks_exact(4 * hw).map(|r| r.iter().sum()).collect();
                                    Ok((dw, db))
                                })
                            })
                            .collect::<Result<Vec<_>>>()
                    })
                })
            })
        })?;
        let mut dw = Array2::<f32>::zeros((cin, cout * 4));
        let mut db = vec![0.0f32; cout];
        for (dwi, dbi) in parts {
            dw += &dwi;
            for (a, v) in db.iter_mut().zip(dbi) {
                *a += v;
            }
        }
        let dev = x.device();
        Ok((
            Some(Tensor::from_vec(dx, (b, cin, h, wd), dev)?),
            Some(Tensor::from_vec(
                dw.into_raw_vec_and_offset().0,
                (cin, cout, 2, 2),
                dev,
            )?),
            Some(Tensor::from_vec(db, cout, dev)?),
        ))
    }
}

/// The 2×2 stride-2 transposed convolution of `x` (B, Cin, H, W) with `w`
/// (Cin, Cout, 2, 2) plus `bias` (Cout), then ReLU if `relu`:
/// out[b, o, 2i + a, 2j + c] = Σ_ci x[b, ci, i, j]·w[ci, o, a, c] + bias[o].
/// Equal to candle's `conv_transpose2d(w, 0, 0, 2, 1) + bias`, faster for
/// f32 on the CPU (other dtypes and devices use candle's op).
pub fn conv_transpose2x2(x: &Tensor, w: &Tensor, bias: &Tensor, relu: bool) -> Result<Tensor> {
    let (_, _, k, k2) = w.dims4()?;
    if (k, k2) != (2, 2) {
        candle_core::bail!("conv_transpose2x2 takes 2×2 kernels, got {k}×{k2}");
    }
    if !x.device().is_cpu() || x.dtype() != candle_core::DType::F32 {
        let y = x
            .conv_transpose2d(w, 0, 0, 2, 1)?
            .broadcast_add(&bias.reshape((1, (), 1, 1))?)?;
        return if relu { y.relu() } else { Ok(y) };
    }
    x.contiguous()?
        .apply_op3(&w.contiguous()?, &bias.contiguous()?, ConvT2 { relu })
}

/// Per-sample cross-correlation summed over channels, as a custom op:
/// out[b, 0, y, x] = Σ_c Σ_{i,j} fm[b, c, y + i, x + j]·fk[b, c, i, j].
///
/// With the sample's features transposed to T[r, x, c] = fm[c, r, x], the
/// width unfold of input row r, U_r[x, (j, c)] = T[r, x + j, c] (ow × C·w),
/// is a strided view of T (row stride C, rows overlapping), so it is never
/// copied. With K[i, (j, c)] = fk[c, i, j] (h × C·w), S_r = K·U_rᵀ (h × ow)
/// holds row r's correlation with every kernel row, and
/// out[y, ·] = Σ_i S_{y+i}[i, ·]. Backward, with dS_r[i, x] = dout[r − i, x]:
/// dK = Σ_r dS_r·U_r and dU_r = dS_rᵀ·K, folded back into row r of T's
/// gradient. Tasks are (sample, block of input rows); a batch smaller than
/// the thread count is split by rows, so acting (B = 1) uses every core.
struct XCorr;

/// The dimensions of a (fm, fk) pair: B, C, H, W, h, w.
fn xcorr_dims(fm: &Shape, fk: &Shape) -> Result<(usize, usize, usize, usize, usize, usize)> {
    let (b, c, hh, ww) = fm.dims4()?;
    let (b2, c2, h, w) = fk.dims4()?;
    if b != b2 || c != c2 || h > hh || w > ww {
        candle_core::bail!("cross-correlation of {fm:?} with {fk:?}");
    }
    Ok((b, c, hh, ww, h, w))
}

/// The cross-correlation's sizes, and how its rows are split into tasks.
#[derive(Clone, Copy)]
struct XDims {
    c: usize,
    hh: usize,
    ww: usize,
    h: usize,
    w: usize,
    oh: usize,
    ow: usize,
    /// Input rows per task (divides hh).
    block: usize,
}

impl XDims {
    fn new(b: usize, c: usize, hh: usize, ww: usize, h: usize, w: usize) -> XDims {
        // Enough tasks for every thread, in blocks that divide the rows.
        let want = (2 * rayon::current_num_threads()).div_ceil(b.max(1));
        let mut splits = 1;
        while splits * 2 <= want && hh % (splits * 2) == 0 {
            splits *= 2;
        }
        XDims {
            c,
            hh,
            ww,
            h,
            w,
            oh: hh - h + 1,
            ow: ww - w + 1,
            block: hh / splits,
        }
    }

    fn cw(&self) -> usize {
        self.c * self.w
    }

    /// T[r − r0, x, c] = fm[c, r, x] for rows `rows` of one sample.
    fn transpose_rows(&self, fm: &[f32], rows: std::ops::Range<usize>, t: &mut Vec<f32>) {
        let (c, hh, ww) = (self.c, self.hh, self.ww);
        t.resize(rows.len() * ww * c, 0.0);
        for (k, r) in rows.enumerate() {
            let dst = &mut t[k * ww * c..(k + 1) * ww * c];
            for ci in 0..c {
                let src = &fm[(ci * hh + r) * ww..][..ww];
                for (x, v) in src.iter().enumerate() {
                    dst[x * c + ci] = *v;
                }
            }
        }
    }

    /// K[i, (j, c)] = fk[c, i, j] for one sample.
    fn kernel_matrix(&self, fk: &[f32]) -> Vec<f32> {
        let (c, h, w) = (self.c, self.h, self.w);
        let mut k = vec![0.0f32; h * c * w];
        for ci in 0..c {
            for i in 0..h {
                for j in 0..w {
                    k[i * c * w + j * c + ci] = fk[(ci * h + i) * w + j];
                }
            }
        }
        k
    }

    /// The kernel rows i whose output row r − i exists, for input row r.
    fn kernel_rows(&self, r: usize) -> (usize, usize) {
        ((r + 1).saturating_sub(self.oh), self.h.min(r + 1))
    }

    /// U_r (ow × C·w) of the transposed row `t_row` (W·C values).
    fn unfold<'a>(&self, t_row: &'a [f32]) -> Result<ArrayView2<'a, f32>> {
        ArrayView2::from_shape((self.ow, self.cw()).strides((self.c, 1)), t_row)
            .map_err(|e| candle_core::Error::Msg(format!("kernel view: {e}")))
    }
}

impl CustomOp2 for XCorr {
    fn name(&self) -> &'static str {
        "drystack-xcorr"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (b, c, hh, ww, h, w) = xcorr_dims(l1.shape(), l2.shape())?;
        let (fm, fk) = (f32_data(s1, l1)?, f32_data(s2, l2)?);
        let d = XDims::new(b, c, hh, ww, h, w);
        let (oh, ow, cw) = (d.oh, d.ow, d.cw());
        let tasks: Vec<(usize, usize)> = (0..b)
            .flat_map(|t| (0..hh).step_by(d.block).map(move |r0| (t, r0)))
            .collect();
        // Each task adds its rows' contributions into its own partial map.
        let partials: Vec<Result<(usize, Vec<f32>)>> = tasks
            .par_iter()
            .map_init(
                || (Vec::new(), Array2::<f32>::zeros((h, ow))),
                |(tb, st), &(t, r0)| {
                    let rows = r0..r0 + d.block;
                    d.transpose_rows(
                        &fm[t * c * hh * ww..(t + 1) * c * hh * ww],
                        rows.clone(),
                        tb,
                    );
                    let k = d.kernel_matrix(&fk[t * c * h * w..(t + 1) * c * h * w]);
                    let mut part = vec![0.0f32; oh * ow];
                    for r in rows {
                        // Only kernel rows i with 0 ≤ r − i < oh reach the output.
                        let (i0, i1) = d.kernel_rows(r);
                        let km = mat(&k[i0 * cw..i1 * cw], i1 - i0, cw, cw)?;
                        let u = d.unfold(&tb[(r - r0) * ww * c..(r - r0 + 1) * ww * c])?;
                        let mut sm = st.slice_mut(ndarray::s![..i1 - i0, ..]);
                        general_mat_mul(1.0, &km, &u.reversed_axes(), 0.0, &mut sm);
                        for (k, i) in (i0..i1).enumerate() {
                            let y = r - i;
                            let dst = &mut part[y * ow..(y + 1) * ow];
                            for (o, v) in dst.iter_mut().zip(sm.row(k)) {
                                *o += v;
                            }
                        }
                    }
                    Ok((t, part))
                },
            )
            .collect();
        let mut out = vec![0.0f32; b * oh * ow];
        for p in partials {
            let (t, part) = p?;
            for (o, v) in out[t * oh * ow..(t + 1) * oh * ow].iter_mut().zip(&part) {
                *o += v;
            }
        }
        Ok((CpuStorage::F32(out), Shape::from((b, 1, oh, ow))))
    }

    fn bwd(
        &self,
        fm: &Tensor,
        fk: &Tensor,
        _res: &Tensor,
        dout: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let (b, c, hh, ww, h, w) = xcorr_dims(fm.shape(), fk.shape())?;
        let d = XDims::new(b, c, hh, ww, h, w);
        let (oh, ow, cw) = (d.oh, d.ow, d.cw());
        // The gradient of T (B, H, W, C); tasks own disjoint blocks of its rows.
        let mut dt = vec![0.0f32; b * hh * ww * c];
        let dks = with_f32(fm, |m| {
            with_f32(fk, |kv| {
                with_f32(dout, |g| {
                    dt.par_chunks_mut(d.block * ww * c)
                        .enumerate()
                        .map_init(
                            || {
                                (
                                    Vec::new(),
                                    Array2::<f32>::zeros((h, ow)),
                                    Array2::<f32>::zeros((ow, cw)),
                                )
                            },
                            |(tb, ds, du), (task, dtb)| {
                                let t = task * d.block / hh;
                                let r0 = task * d.block % hh;
                                let rows = r0..r0 + d.block;
                                d.transpose_rows(
                                    &m[t * c * hh * ww..(t + 1) * c * hh * ww],
                                    rows.clone(),
                                    tb,
                                );
                                let k = d.kernel_matrix(&kv[t * c * h * w..(t + 1) * c * h * w]);
                                let gt = &g[t * oh * ow..(t + 1) * oh * ow];
                                let mut dk = Array2::<f32>::zeros((h, cw));
                                for r in rows {
                                    // dS_r[i, x] = dout[r − i, x], for the kernel
                                    // rows that reach the output.
                                    let (i0, i1) = d.kernel_rows(r);
                                    for i in i0..i1 {
                                        let y = r - i;
                                        ds.row_mut(i - i0)
                                            .as_slice_mut()
                                            .unwrap_or(&mut [])
                                            .copy_from_slice(&gt[y * ow..(y + 1) * ow]);
                                    }
                                    let dsm = ds.slice(ndarray::s![..i1 - i0, ..]);
                                    let span = (r - r0) * ww * c..(r - r0 + 1) * ww * c;
                                    let u = d.unfold(&tb[span.clone()])?;
                                    let mut dkr = dk.slice_mut(ndarray::s![i0..i1, ..]);
                                    general_mat_mul(1.0, &dsm, &u, 1.0, &mut dkr);
                                    let km = mat(&k[i0 * cw..i1 * cw], i1 - i0, cw, cw)?;
                                    general_mat_mul(1.0, &dsm.t(), &km, 0.0, du);
                                    // dT[r, x + j, c] += dU_r[x, (j, c)]
                                    let dtr = &mut dtb[span];
                                    let duv = du.as_slice().unwrap_or(&[]);
                                    for x in 0..ow {
                                        let dst = &mut dtr[x * c..x * c + cw];
                                        for (o, v) in dst.iter_mut().zip(&duv[x * cw..(x + 1) * cw])
                                        {
                                            *o += v;
                                        }
                                    }
                                }
                                Ok((t, dk))
                            },
                        )
                        .collect::<Result<Vec<(usize, Array2<f32>)>>>()
                })
            })
        })?;
        // dfk[c, i, j] = Σ over the sample's tasks of dK[i, (j, c)].
        let mut dk = vec![0.0f32; b * c * h * w];
        for (t, part) in dks {
            let pv = part.as_slice().unwrap_or(&[]);
            let dst = &mut dk[t * c * h * w..(t + 1) * c * h * w];
            for ci in 0..c {
                for i in 0..h {
                    for j in 0..w {
                        dst[(ci * h + i) * w + j] += pv[i * cw + j * c + ci];
                    }
                }
            }
        }
        // dfm[c, r, x] = dT[r, x, c], one task per (sample, channel).
        let mut dfm = vec![0.0f32; b * c * hh * ww];
        dfm.par_chunks_mut(hh * ww)
            .enumerate()
            .for_each(|(tc, plane)| {
                let (t, ci) = (tc / c, tc % c);
                let src = &dt[t * hh * ww * c..(t + 1) * hh * ww * c];
                for (p, v) in plane.iter_mut().enumerate() {
                    *v = src[p * c + ci];
                }
            });
        let dev = fm.device();
        Ok((
            Some(Tensor::from_vec(dfm, (b, c, hh, ww), dev)?),
            Some(Tensor::from_vec(dk, (b, c, h, w), dev)?),
        ))
    }
}

/// Per-sample cross-correlation of `fm` (B, C, H, W) with `fk` (B, C, h, w),
/// summed over channels: (B, 1, H − h + 1, W − w + 1). f32 on the CPU; other
/// dtypes and devices return `None` (the caller's candle-op version runs).
pub fn cross_correlate_cpu(fm: &Tensor, fk: &Tensor) -> Result<Option<Tensor>> {
    if !fm.device().is_cpu() || fm.dtype() != candle_core::DType::F32 {
        return Ok(None);
    }
    Ok(Some(fm.contiguous()?.apply_op2(&fk.contiguous()?, XCorr)?))
}
