//! The stride-1 "same" convolution with its backward pass.

use super::*;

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
