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
//!   col2im(Wᵀ · dY), with the block's buffers in cache. (candle's own
//!   conv2d and its input gradient are much slower on these shapes:
//!   `docs/qnet.md` has the measurements.)
//! - [`conv_transpose2x2`]: the 2×2 stride-2 transposed convolution as one
//!   matrix product per sample and a pixel shuffle, with bias and ReLU fused.
//! - [`cross_correlate_cpu`]: the per-sample correlation as one small matrix
//!   product per input row over a strided (never copied) width unfold.
//!
//! The matrix products are ndarray's (matrixmultiply, one thread per task,
//! rayon across tasks); the loops are plain safe Rust over slices. Scratch
//! buffers live per thread between calls: fresh large buffers cost page
//! faults and zeroing.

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
        && channels.is_multiple_of(groups * 2)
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

mod conv;
mod conv_transpose;
mod xcorr;

pub use conv::conv2d_same;
pub use conv_transpose::conv_transpose2x2;
pub use xcorr::cross_correlate_cpu;
