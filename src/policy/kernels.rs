//! Faster CPU versions of the network's layers, each checked against the
//! candle op it replaces (`tests/kernels.rs`).
//!
//! - [`conv2d_same`]: a stride-1 convolution with "same" zero padding, as a
//!   candle custom op. Forward: tasks of (sample, 16 output rows), each an
//!   im2col into its own cache-sized buffer and one matrix product. Backward,
//!   per sample: the kernel gradient as dY · colsᵀ and the input gradient as
//!   col2im(Wᵀ · dY). candle's own conv2d forward reaches about 5 GFLOP/s on
//!   these shapes, and its input gradient goes through a naive transposed
//!   convolution.
//! - [`conv_transpose2x2`]: the 2×2 stride-2 transposed convolution as one
//!   matrix product and a pixel shuffle, all in candle ops (and autograd).
//!
//! The matrix products are ndarray's (matrixmultiply, one thread per task,
//! rayon across tasks); the loops are plain safe Rust over slices, with no
//! large temporary allocations.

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

/// col2im of one sample: adds cols (C·k·k, H·W) back into `x` (C, H, W).
fn col2im(cols: &[f32], c: usize, h: usize, w: usize, k: usize, p: usize, x: &mut [f32]) {
    let hw = h * w;
    for ci in 0..c {
        let plane = &mut x[ci * hw..(ci + 1) * hw];
        for ky in 0..k {
            for kx in 0..k {
                let row = &cols[((ci * k + ky) * k + kx) * hw..][..hw];
                for y in 0..h {
                    let sy = y as isize + ky as isize - p as isize;
                    if sy < 0 || sy >= h as isize {
                        continue;
                    }
                    let src = &row[y * w..(y + 1) * w];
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
        // Tasks: (sample, block of output rows), each with its own cols buffer.
        let tasks: Vec<(usize, usize)> = (0..b)
            .flat_map(|i| (0..h).step_by(ROWS_PER_TASK).map(move |y0| (i, y0)))
            .collect();
        let wm = mat(wt, cout, kk, kk)?;
        let blocks: Vec<Result<(usize, usize, Vec<f32>)>> = tasks
            .par_iter()
            .map_init(Vec::new, |cols: &mut Vec<f32>, &(i, y0)| {
                let y1 = (y0 + ROWS_PER_TASK).min(h);
                let n = (y1 - y0) * w;
                cols.resize(kk * n, 0.0);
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
                let mut out = Array2::<f32>::zeros((cout, n));
                general_mat_mul(1.0, &wm, &mat(cols, kk, n, n)?, 0.0, &mut out);
                Ok((i, y0, out.into_raw_vec_and_offset().0))
            })
            .collect();
        let mut y = vec![0.0f32; b * cout * hw];
        for block in blocks {
            let (i, y0, data) = block?;
            let n = data.len() / cout;
            for o in 0..cout {
                let at = (i * cout + o) * hw + y0 * w;
                let bo = bias[o];
                let dst = &mut y[at..at + n];
                if self.relu {
                    for (d, s) in dst.iter_mut().zip(&data[o * n..(o + 1) * n]) {
                        *d = (s + bo).max(0.0);
                    }
                } else {
                    for (d, s) in dst.iter_mut().zip(&data[o * n..(o + 1) * n]) {
                        *d = s + bo;
                    }
                }
            }
        }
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
                            .map_init(
                                || (Vec::new(), Vec::new(), Vec::new()),
                                |(cols, dcols, g): &mut (Vec<f32>, Vec<f32>, Vec<f32>),
                                 (i, dxi)| {
                                    let span = i * cout * hw..(i + 1) * cout * hw;
                                    g.clear();
                                    g.extend_from_slice(&dyv[span.clone()]);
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
                                    cols.resize(kk * hw, 0.0);
                                    dcols.resize(kk * hw, 0.0);
                                    im2col(
                                        &xv[i * c * hw..(i + 1) * c * hw],
                                        c,
                                        h,
                                        wd,
                                        k,
                                        p,
                                        0..h,
                                        cols,
                                    );
                                    let gi = mat(g, cout, hw, hw)?;
                                    let mut dw = Array2::<f32>::zeros((cout, kk));
                                    general_mat_mul(
                                        1.0,
                                        &gi,
                                        &mat(cols, kk, hw, hw)?.reversed_axes(),
                                        0.0,
                                        &mut dw,
                                    );
                                    let mut dc =
                                        ArrayViewMut2::from_shape((kk, hw), &mut dcols[..])
                                            .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
                                    general_mat_mul(1.0, &wtm, &gi, 0.0, &mut dc);
                                    col2im(dcols, c, h, wd, k, p, dxi);
                                    Ok((dw, db))
                                },
                            )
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

/// The 2×2 stride-2 transposed convolution of `x` (B, Cin, H, W) with `w`
/// (Cin, Cout, 2, 2) plus `bias` (Cout): out[b, o, 2i + a, 2j + c] =
/// Σ_ci x[b, ci, i, j]·w[ci, o, a, c] + bias[o]. Each output pixel has
/// exactly one input pixel, so this is one matrix product and a pixel
/// shuffle (candle ops, with autograd).
pub fn conv_transpose2x2(x: &Tensor, w: &Tensor, bias: &Tensor) -> Result<Tensor> {
    let (b, cin, h, wd) = x.dims4()?;
    let cout = w.dim(1)?;
    // (Cout·2·2, Cin) · (B, Cin, H·W) -> (B, Cout·2·2, H·W)
    let wm = w.reshape((cin, cout * 4))?.t()?;
    let y = wm.broadcast_matmul(&x.reshape((b, cin, h * wd))?)?;
    let y = y
        .reshape((b, cout, 2, 2, h, wd))?
        .permute((0, 1, 4, 2, 5, 3))?
        .reshape((b, cout, 2 * h, 2 * wd))?;
    y.broadcast_add(&bias.reshape((1, (), 1, 1))?)
}

/// Per-sample cross-correlation summed over channels, as a custom op:
/// out[b, 0, y, x] = Σ_c Σ_{i,j} fm[b, c, y + i, x + j]·fk[b, c, i, j].
///
/// Per sample it is one matrix product: with the width unfold
/// U[(r, x), (c, j)] = fm[c, r, x + j] (H·ow × C·w) and
/// K[(c, j), i] = fk[c, i, j] (C·w × h), S = U·K holds every row
/// correlation, and out[y, x] = Σ_i S[(y + i, x), i]. The backward uses the
/// same U: dU = dS·Kᵀ folded back into fm's gradient, dK = Uᵀ·dS, with
/// dS[(r, x), i] = dout[r − i, x]. One task per sample, each with its own
/// buffers (U is 25 MB at thesis size), so no batch-sized unfold is ever
/// allocated.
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

/// U[(r, x), (c, j)] = fm[c, r, x + j] for one sample.
fn width_unfold(fm: &[f32], c: usize, hh: usize, ww: usize, w: usize, u: &mut [f32]) {
    let ow = ww - w + 1;
    let cw = c * w;
    for r in 0..hh {
        for ci in 0..c {
            let src = &fm[(ci * hh + r) * ww..][..ww];
            for x in 0..ow {
                u[(r * ow + x) * cw + ci * w..][..w].copy_from_slice(&src[x..x + w]);
            }
        }
    }
}

/// K[(c, j), i] = fk[c, i, j] for one sample.
fn kernel_matrix(fk: &[f32], c: usize, h: usize, w: usize) -> Vec<f32> {
    let mut k = vec![0.0f32; c * w * h];
    for ci in 0..c {
        for i in 0..h {
            for j in 0..w {
                k[(ci * w + j) * h + i] = fk[(ci * h + i) * w + j];
            }
        }
    }
    k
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
        let (oh, ow) = (hh - h + 1, ww - w + 1);
        let (rows, cw) = (hh * ow, c * w);
        let mut out = vec![0.0f32; b * oh * ow];
        out.par_chunks_mut(oh * ow)
            .enumerate()
            .map_init(Vec::new, |u: &mut Vec<f32>, (t, o)| {
                u.resize(rows * cw, 0.0);
                width_unfold(&fm[t * c * hh * ww..(t + 1) * c * hh * ww], c, hh, ww, w, u);
                let k = kernel_matrix(&fk[t * c * h * w..(t + 1) * c * h * w], c, h, w);
                let mut sm = Array2::<f32>::zeros((rows, h));
                general_mat_mul(
                    1.0,
                    &mat(u, rows, cw, cw)?,
                    &mat(&k, cw, h, h)?,
                    0.0,
                    &mut sm,
                );
                let sv = sm.as_slice().unwrap_or(&[]);
                for y in 0..oh {
                    let dst = &mut o[y * ow..(y + 1) * ow];
                    for i in 0..h {
                        for (x, d) in dst.iter_mut().enumerate() {
                            *d += sv[((y + i) * ow + x) * h + i];
                        }
                    }
                }
                Ok(())
            })
            .collect::<Result<()>>()?;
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
        let (oh, ow) = (hh - h + 1, ww - w + 1);
        let (rows, cw) = (hh * ow, c * w);
        let mut dfm = vec![0.0f32; b * c * hh * ww];
        let dks = with_f32(fm, |m| {
            with_f32(fk, |kv| {
                with_f32(dout, |g| {
                    dfm.par_chunks_mut(c * hh * ww)
                        .enumerate()
                        .map_init(
                            || (Vec::new(), Vec::new()),
                            |(u, ds): &mut (Vec<f32>, Vec<f32>), (t, dm)| {
                                u.resize(rows * cw, 0.0);
                                width_unfold(
                                    &m[t * c * hh * ww..(t + 1) * c * hh * ww],
                                    c,
                                    hh,
                                    ww,
                                    w,
                                    u,
                                );
                                let k =
                                    kernel_matrix(&kv[t * c * h * w..(t + 1) * c * h * w], c, h, w);
                                // dS[(r, x), i] = dout[r − i, x]
                                ds.clear();
                                ds.resize(rows * h, 0.0);
                                let gt = &g[t * oh * ow..(t + 1) * oh * ow];
                                for y in 0..oh {
                                    for i in 0..h {
                                        let r = y + i;
                                        for x in 0..ow {
                                            ds[(r * ow + x) * h + i] = gt[y * ow + x];
                                        }
                                    }
                                }
                                let dsm = mat(ds, rows, h, h)?;
                                let um = mat(u, rows, cw, cw)?;
                                // dK = Uᵀ · dS, then dfk[c, i, j] = dK[(c, j), i].
                                let mut dkm = Array2::<f32>::zeros((cw, h));
                                general_mat_mul(1.0, &um.reversed_axes(), &dsm, 0.0, &mut dkm);
                                let dkv = dkm.as_slice().unwrap_or(&[]);
                                let mut dk = vec![0.0f32; c * h * w];
                                for ci in 0..c {
                                    for i in 0..h {
                                        for j in 0..w {
                                            dk[(ci * h + i) * w + j] = dkv[(ci * w + j) * h + i];
                                        }
                                    }
                                }
                                // dU = dS · Kᵀ, folded back: dfm[c, r, x + j] += dU[(r, x), (c, j)].
                                let mut du = Array2::<f32>::zeros((rows, cw));
                                general_mat_mul(
                                    1.0,
                                    &dsm,
                                    &mat(&k, cw, h, h)?.reversed_axes(),
                                    0.0,
                                    &mut du,
                                );
                                let duv = du.as_slice().unwrap_or(&[]);
                                for r in 0..hh {
                                    for ci in 0..c {
                                        let dst = &mut dm[(ci * hh + r) * ww..][..ww];
                                        for x in 0..ow {
                                            let src = &duv[(r * ow + x) * cw + ci * w..][..w];
                                            for (d, s) in dst[x..x + w].iter_mut().zip(src) {
                                                *d += s;
                                            }
                                        }
                                    }
                                }
                                Ok(dk)
                            },
                        )
                        .collect::<Result<Vec<Vec<f32>>>>()
                })
            })
        })?;
        let dk: Vec<f32> = dks.into_iter().flatten().collect();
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
