//! drystack's CPU kernels against candle's reference ops: forward values and
//! every gradient, to 1e-4 relative, on the shapes the network uses; then
//! the whole network with either set of kernels.

use candle_core::{Device, Tensor, Var};
use drystack::policy::kernels::{conv2d_same, conv_transpose2x2};
use drystack::policy::qnet::{Kernels, QModel};

fn rel(a: &Tensor, b: &Tensor) -> f32 {
    let d = (a - b)
        .unwrap()
        .sqr()
        .unwrap()
        .sum_all()
        .unwrap()
        .to_scalar::<f32>()
        .unwrap()
        .sqrt();
    let n = b
        .sqr()
        .unwrap()
        .sum_all()
        .unwrap()
        .to_scalar::<f32>()
        .unwrap()
        .sqrt();
    d / n.max(1e-12)
}

fn vars(shapes: &[&[usize]], seed: u64) -> Vec<Var> {
    let dev = Device::Cpu;
    let mut s = seed;
    shapes
        .iter()
        .map(|shape| {
            let n: usize = shape.iter().product();
            let v: Vec<f32> = (0..n)
                .map(|_| {
                    s = s
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    (s >> 40) as f32 / (1u64 << 24) as f32 - 0.5
                })
                .collect();
            Var::from_tensor(&Tensor::from_vec(v, shape.to_vec(), &dev).unwrap()).unwrap()
        })
        .collect()
}

/// candle's convolution plus bias (and ReLU): the reference for `conv2d_same`.
fn reference_conv(x: &Tensor, w: &Tensor, bias: &Tensor, relu: bool) -> Tensor {
    let k = w.dim(2).unwrap();
    let y = x
        .conv2d(w, k / 2, 1, 1, 1)
        .unwrap()
        .broadcast_add(&bias.reshape((1, (), 1, 1)).unwrap())
        .unwrap();
    if relu {
        y.relu().unwrap()
    } else {
        y
    }
}

/// candle's transposed convolution plus bias (and ReLU): the reference for
/// `conv_transpose2x2`.
fn reference_convt(x: &Tensor, w: &Tensor, bias: &Tensor, relu: bool) -> Tensor {
    let y = x
        .conv_transpose2d(w, 0, 0, 2, 1)
        .unwrap()
        .broadcast_add(&bias.reshape((1, (), 1, 1)).unwrap())
        .unwrap();
    if relu {
        y.relu().unwrap()
    } else {
        y
    }
}

/// Asserts that `fast` equals `reference` to 1e-5 and that the gradients of
/// Σ r·out with respect to `vars` agree to 1e-4 (relative); returns the
/// worst gradient error.
fn agree(fast: Tensor, reference: Tensor, r: &Tensor, vars: &[(&str, &Var)], case: &str) -> f32 {
    assert_eq!(fast.dims(), reference.dims(), "{case}");
    let e = rel(&fast, &reference);
    assert!(e < 1e-5, "forward {case}: relative error {e}");
    let gf = (fast * r).unwrap().sum_all().unwrap().backward().unwrap();
    let gr = (reference * r)
        .unwrap()
        .sum_all()
        .unwrap()
        .backward()
        .unwrap();
    vars.iter()
        .map(|(name, v)| {
            let e = rel(gf.get(v).unwrap(), gr.get(v).unwrap());
            assert!(e < 1e-4, "d{name} {case}: relative error {e}");
            e
        })
        .fold(0.0f32, f32::max)
}

#[test]
fn conv2d_same_equals_candles_conv2d_with_gradients() {
    let mut worst = 0.0f32;
    // (B, Cin, Cout, H, W, k): the network's 3×3 and 1×1 shapes, small and odd.
    for (b, cin, cout, h, w, k) in [
        (2, 3, 5, 9, 7, 3),
        (1, 2, 16, 32, 32, 3),
        (3, 16, 16, 16, 16, 3),
        (2, 16, 3, 8, 8, 1),
        (4, 1, 4, 13, 13, 3),
    ] {
        let v = vars(
            &[
                &[b, cin, h, w],
                &[cout, cin, k, k],
                &[cout],
                &[b, cout, h, w],
            ],
            7 + k as u64,
        );
        let (x, wt, bias, r) = (&v[0], &v[1], &v[2], v[3].as_tensor());
        for relu in [false, true] {
            let case = format!("{:?}", (b, cin, cout, h, w, k, relu));
            let (xt, wtt, bt) = (x.as_tensor(), wt.as_tensor(), bias.as_tensor());
            let fast = conv2d_same(xt, wtt, bt, relu).unwrap();
            let reference = reference_conv(xt, wtt, bt, relu);
            let wrt = [("x", x), ("w", wt), ("bias", bias)];
            worst = worst.max(agree(fast, reference, r, &wrt, &case));
        }
    }
    eprintln!("conv2d_same vs candle: worst gradient relative error {worst:.1e}");
}

#[test]
fn transposed_convolution_equals_candles_with_gradients() {
    let mut worst = 0.0f32;
    for (b, cin, cout, h, w) in [
        (2, 4, 3, 5, 6),
        (1, 32, 16, 8, 8),
        (3, 256, 128, 4, 4),
        // The thesis U-Net's top level at B = 1 (split by channels) and B = 2.
        (1, 32, 16, 64, 64),
        (2, 32, 16, 64, 64),
    ] {
        let v = vars(
            &[
                &[b, cin, h, w],
                &[cin, cout, 2, 2],
                &[cout],
                &[b, cout, 2 * h, 2 * w],
            ],
            3,
        );
        let (x, wt, bias, r) = (&v[0], &v[1], &v[2], v[3].as_tensor());
        for relu in [false, true] {
            let case = format!("{:?}", (b, cin, cout, h, w, relu));
            let (xt, wtt, bt) = (x.as_tensor(), wt.as_tensor(), bias.as_tensor());
            let fast = conv_transpose2x2(xt, wtt, bt, relu).unwrap();
            let reference = reference_convt(xt, wtt, bt, relu);
            let wrt = [("x", x), ("w", wt), ("bias", bias)];
            worst = worst.max(agree(fast, reference, r, &wrt, &case));
        }
    }
    eprintln!("conv_transpose2x2 vs candle: worst gradient relative error {worst:.1e}");
}

#[test]
fn the_network_with_fast_kernels_equals_the_pure_candle_network() {
    let cfg = crate::common::small_qnet();
    let model = QModel::new(&cfg, 4, &Device::Cpu).unwrap();
    let fast = model.net.clone().with_kernels(Kernels::Fast);
    let reference = model.net.clone().with_kernels(Kernels::Candle);
    let v = vars(&[&[2, 2, 32, 32], &[2, 1, 8, 8]], 11);
    let (m, n) = (
        v[0].as_tensor().affine(0.25, 0.125).unwrap(),
        v[1].as_tensor().affine(0.1, 0.05).unwrap(),
    );
    let qf = fast.forward(&m, &n).unwrap();
    let qr = reference.forward(&m, &n).unwrap();
    assert!(rel(&qf, &qr) < 1e-5);
    let gf = qf.sum_all().unwrap().backward().unwrap();
    let gr = qr.sum_all().unwrap().backward().unwrap();
    let data = model.varmap.data().lock().unwrap();
    let mut checked = 0;
    let mut worst = 0.0f32;
    for (name, var) in data.iter() {
        if name == "post.out.bias" {
            continue; // its true gradient is 0 (A − mean(A))
        }
        let e = rel(gf.get(var).unwrap(), gr.get(var).unwrap());
        worst = worst.max(e);
        assert!(e < 1e-4, "{name}: relative error {e}");
        checked += 1;
    }
    eprintln!(
        "whole network, fast kernels vs candle ops: {checked} parameter gradients, worst relative error {worst:.1e}"
    );
    assert!(checked > 40, "{checked}");
}

#[test]
fn cross_correlation_kernel_equals_the_unfold_version_with_gradients() {
    let mut worst = 0.0f32;
    use drystack::policy::kernels::cross_correlate_cpu;
    use drystack::policy::qnet::cross_correlate;
    for (b, c, hh, ww, h, w) in [
        (2, 3, 12, 10, 4, 3),
        (1, 16, 32, 32, 8, 8),
        (3, 2, 16, 16, 16, 16),
        // The network's shapes: 64/16 at B = 2, thesis size at B = 1 (split by rows).
        (2, 16, 64, 64, 16, 16),
        (1, 16, 128, 128, 32, 32),
        (1, 3, 13, 9, 4, 5),
    ] {
        let v = vars(
            &[
                &[b, c, hh, ww],
                &[b, c, h, w],
                &[b, 1, hh - h + 1, ww - w + 1],
            ],
            5,
        );
        let (fm, fk, r) = (&v[0], &v[1], v[2].as_tensor());
        let fast = cross_correlate_cpu(fm.as_tensor(), fk.as_tensor())
            .unwrap()
            .unwrap();
        let reference = cross_correlate(fm.as_tensor(), fk.as_tensor()).unwrap();
        let case = format!("{:?}", (b, c, hh, ww, h, w));
        worst = worst.max(agree(fast, reference, r, &[("fm", fm), ("fk", fk)], &case));
    }
    eprintln!("cross-correlation vs the unfold version: worst gradient relative error {worst:.1e}");
    // Other dtypes are left to the candle-op version.
    let f64m = Tensor::zeros((1, 1, 4, 4), candle_core::DType::F64, &Device::Cpu).unwrap();
    let f64k = Tensor::zeros((1, 1, 2, 2), candle_core::DType::F64, &Device::Cpu).unwrap();
    assert!(cross_correlate_cpu(&f64m, &f64k).unwrap().is_none());
}

/// Every layer shape of the thesis-size network (128/32 maps, 16 filters,
/// 5 and 3 levels) at B = 1, where the kernels split work by rows and
/// channels: forward and gradients equal candle's ops.
#[test]
fn every_layer_shape_of_the_thesis_network_matches_candle() {
    use drystack::policy::kernels::cross_correlate_cpu;
    use drystack::policy::qnet::{cross_correlate, QNetConfig};
    let cfg = QNetConfig::default();
    let f = cfg.filters;
    // (Cin, Cout, side, k) of the stride-1 convolutions; (Cin, Cout, input side) of the
    // transposed ones.
    let mut convs: Vec<(usize, usize, usize, usize)> = Vec::new();
    let mut ups: Vec<(usize, usize, usize)> = Vec::new();
    for (cin, levels, side) in [
        (2, cfg.left_levels, cfg.overhead),
        (1, cfg.right_levels, cfg.object),
    ] {
        let mut ch = cin;
        for l in 0..levels {
            let (c, s) = (f << l, side >> l);
            convs.push((ch, c, s, 3));
            convs.push((c, c, s, 3));
            ch = c;
        }
        for l in 0..levels - 1 {
            let (c, s) = (f << l, side >> l);
            ups.push((f << (l + 1), c, s / 2));
            convs.push((2 * c, c, s, 3));
            convs.push((c, c, s, 3));
        }
        convs.push((f, cfg.correlation_channels, side, 1));
    }
    let s = cfg.action_side();
    convs.push((1, cfg.post_filters, s, 3));
    convs.push((cfg.post_filters, cfg.post_filters, s, 3));
    convs.push((cfg.post_filters, 1, s, 1));
    convs.sort();
    convs.dedup();
    let mut worst = 0.0f32;
    for &(cin, cout, side, k) in &convs {
        let v = vars(
            &[
                &[1, cin, side, side],
                &[cout, cin, k, k],
                &[cout],
                &[1, cout, side, side],
            ],
            (cin * 131 + cout * 7 + side) as u64,
        );
        let (x, wt, bias) = (v[0].as_tensor(), v[1].as_tensor(), v[2].as_tensor());
        let fast = conv2d_same(x, wt, bias, true).unwrap();
        let reference = reference_conv(x, wt, bias, true);
        let wrt = [("x", &v[0]), ("w", &v[1]), ("b", &v[2])];
        let case = format!("conv {:?}", (cin, cout, side, k));
        worst = worst.max(agree(fast, reference, v[3].as_tensor(), &wrt, &case));
    }
    for &(cin, cout, side) in &ups {
        let v = vars(
            &[
                &[1, cin, side, side],
                &[cin, cout, 2, 2],
                &[cout],
                &[1, cout, 2 * side, 2 * side],
            ],
            (cin * 17 + side) as u64,
        );
        let (x, wt, bias) = (v[0].as_tensor(), v[1].as_tensor(), v[2].as_tensor());
        let fast = conv_transpose2x2(x, wt, bias, true).unwrap();
        let reference = reference_convt(x, wt, bias, true);
        let wrt = [("x", &v[0]), ("w", &v[1]), ("b", &v[2])];
        let case = format!("transposed {:?}", (cin, cout, side));
        worst = worst.max(agree(fast, reference, v[3].as_tensor(), &wrt, &case));
    }
    let (c, hh, h) = (cfg.correlation_channels, cfg.overhead, cfg.object);
    let v = vars(&[&[1, c, hh, hh], &[1, c, h, h], &[1, 1, s, s]], 99);
    let fast = cross_correlate_cpu(v[0].as_tensor(), v[1].as_tensor())
        .unwrap()
        .unwrap();
    let reference = cross_correlate(v[0].as_tensor(), v[1].as_tensor()).unwrap();
    let wrt = [("fm", &v[0]), ("fk", &v[1])];
    worst = worst.max(agree(
        fast,
        reference,
        v[2].as_tensor(),
        &wrt,
        "correlation",
    ));
    eprintln!(
        "thesis network, B = 1: {} convolution, {} transposed and 1 correlation shapes, worst gradient relative error {worst:.1e}",
        convs.len(),
        ups.len()
    );
    assert!(convs.len() >= 20 && ups.len() == 6);
}
