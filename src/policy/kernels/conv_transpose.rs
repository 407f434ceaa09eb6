//! The 2×2 stride-2 transposed convolution with its backward pass.

use super::*;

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
/// `out[b, o, 2i + a, 2j + c] = Σ_ci x[b, ci, i, j]·w[ci, o, a, c] + bias[o]`.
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
