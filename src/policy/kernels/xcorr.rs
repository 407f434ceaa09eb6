//! The per-sample cross-correlation of the two branches, with its backward pass.

use super::*;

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
        while splits * 2 <= want && hh.is_multiple_of(splits * 2) {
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
        let dk = kernel_gradient(dks, b, c, h, w);
        let dfm = channels_first(&dt, b, c, hh, ww);
        let dev = fm.device();
        Ok((
            Some(Tensor::from_vec(dfm, (b, c, hh, ww), dev)?),
            Some(Tensor::from_vec(dk, (b, c, h, w), dev)?),
        ))
    }
}

/// dfk[c, i, j] = Σ over the sample's tasks of dK[i, (j, c)]: the tasks'
/// (sample, dK (h, w·c)) parts gathered into (B, C, h, w).
fn kernel_gradient(
    dks: Vec<(usize, Array2<f32>)>,
    b: usize,
    c: usize,
    h: usize,
    w: usize,
) -> Vec<f32> {
    let cw = w * c;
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
    dk
}

/// dfm[c, r, x] = dT[r, x, c]: (B, H, W, C) to (B, C, H, W), one task per
/// (sample, channel).
fn channels_first(dt: &[f32], b: usize, c: usize, hh: usize, ww: usize) -> Vec<f32> {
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
    dfm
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
