//! The Q-network in candle: configuration, shapes, the dueling identity,
//! the cross-correlation against a grouped convolution, pooling gradients by
//! finite differences, He initialisation, and safetensors checkpoints.

use crate::common::small_qnet as small;
use candle_core::{Device, Tensor, Var};
use drystack::policy::qnet::{cross_correlate, max_pool2, QModel, QNetConfig, QNetError, QPolicy};
use drystack::policy::Policy;

fn inputs(cfg: &QNetConfig, b: usize, seed: u64) -> (Tensor, Tensor) {
    let dev = Device::Cpu;
    let mut s = seed;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 40) as f32 / (1u64 << 24) as f32 * 0.25
    };
    let (o, k) = (cfg.overhead, cfg.object);
    let m: Vec<f32> = (0..b * 2 * o * o).map(|_| next()).collect();
    let n: Vec<f32> = (0..b * k * k).map(|_| next()).collect();
    (
        Tensor::from_vec(m, (b, 2, o, o), &dev).unwrap(),
        Tensor::from_vec(n, (b, 1, k, k), &dev).unwrap(),
    )
}

fn max_abs_diff(a: &Tensor, b: &Tensor) -> f32 {
    (a - b)
        .unwrap()
        .abs()
        .unwrap()
        .flatten_all()
        .unwrap()
        .max(0)
        .unwrap()
        .to_scalar::<f32>()
        .unwrap()
}

#[test]
fn default_config_is_the_thesis_and_bad_configs_are_refused() {
    let c = QNetConfig::default();
    assert_eq!((c.overhead, c.object, c.filters), (128, 32, 16));
    assert_eq!((c.left_levels, c.right_levels), (5, 3));
    assert_eq!(
        (
            c.correlation_channels,
            c.post_filters,
            c.post_convs,
            c.dueling_units
        ),
        (16, 16, 2, 256)
    );
    assert_eq!(c.action_side(), 97);
    c.validate().unwrap();
    for bad in [
        QNetConfig {
            overhead: 100,
            ..QNetConfig::default()
        }, // not divisible by 16
        QNetConfig {
            object: 30,
            ..QNetConfig::default()
        }, // not divisible by 4
        QNetConfig {
            object: 256,
            ..QNetConfig::default()
        },
        QNetConfig {
            filters: 0,
            ..QNetConfig::default()
        },
        QNetConfig {
            left_levels: 0,
            ..QNetConfig::default()
        },
    ] {
        assert!(
            matches!(bad.validate(), Err(QNetError::Config(_))),
            "{bad:?}"
        );
        assert!(QModel::new(&bad, 0, &Device::Cpu).is_err());
    }
}

#[test]
fn cross_correlation_equals_a_grouped_convolution() {
    let dev = Device::Cpu;
    let (b, c, hh, ww, h, w) = (2, 3, 12, 10, 4, 3);
    let fm = Tensor::randn(0f32, 1.0, (b, c, hh, ww), &dev).unwrap();
    let fk = Tensor::randn(0f32, 1.0, (b, c, h, w), &dev).unwrap();
    let fast = cross_correlate(&fm, &fk).unwrap();
    assert_eq!(fast.dims(), &[b, 1, hh - h + 1, ww - w + 1]);
    let reference = fm
        .reshape((1, b * c, hh, ww))
        .unwrap()
        .conv2d(&fk, 0, 1, 1, b)
        .unwrap()
        .reshape((b, 1, hh - h + 1, ww - w + 1))
        .unwrap();
    assert!(max_abs_diff(&fast, &reference) < 1e-4);
}

#[test]
fn forward_has_the_dueling_shapes_and_identity() {
    let cfg = small();
    let model = QModel::new(&cfg, 1, &Device::Cpu).unwrap();
    let (m, n) = inputs(&cfg, 3, 7);
    let out = model.net.forward_parts(&m, &n).unwrap();
    let s = cfg.action_side();
    assert_eq!(out.q.dims(), &[3, s * s]);
    assert_eq!(out.advantage.dims(), &[3, s, s]);
    assert_eq!(out.value.dims(), &[3, 1]);
    // Q − V has zero mean per sample, and Q − V − A is a constant per sample.
    let v = out.value.broadcast_as((3, s * s)).unwrap();
    let centred = (&out.q - &v).unwrap();
    let means: Vec<f32> = centred.mean(1).unwrap().to_vec1().unwrap();
    assert!(means.iter().all(|m| m.abs() < 1e-5), "{means:?}");
    let a = out.advantage.reshape((3, s * s)).unwrap();
    let shift = (&centred - &a).unwrap();
    let spread = max_abs_diff(
        &shift,
        &shift
            .mean_keepdim(1)
            .unwrap()
            .broadcast_as((3, s * s))
            .unwrap(),
    );
    assert!(spread < 1e-5);
    // Samples are independent: sample 1 alone gives its row of the batch.
    let alone = model
        .net
        .forward(&m.narrow(0, 1, 1).unwrap(), &n.narrow(0, 1, 1).unwrap())
        .unwrap();
    assert!(max_abs_diff(&alone, &out.q.narrow(0, 1, 1).unwrap()) < 1e-5);
}

#[test]
fn weights_are_he_normal_and_reproducible_from_the_seed() {
    let cfg = QNetConfig::default();
    let a = QModel::new(&cfg, 3, &Device::Cpu).unwrap();
    let b = QModel::new(&cfg, 3, &Device::Cpu).unwrap();
    let c = QModel::new(&cfg, 4, &Device::Cpu).unwrap();
    let get = |m: &QModel, name: &str| -> Vec<f32> {
        m.varmap.data().lock().unwrap()[name]
            .as_tensor()
            .flatten_all()
            .unwrap()
            .to_vec1()
            .unwrap()
    };
    let w = get(&a, "left.up3.c1.weight"); // 128 → ... : (128, 256, 3, 3)
    assert_eq!(w, get(&b, "left.up3.c1.weight"));
    assert_ne!(w, get(&c, "left.up3.c1.weight"));
    let n = w.len() as f64;
    let mean = w.iter().map(|&x| f64::from(x)).sum::<f64>() / n;
    let std = (w
        .iter()
        .map(|&x| (f64::from(x) - mean).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    let fan_in = 256.0 * 9.0;
    assert!(
        mean.abs() < 3e-3 && (std / (2.0f64 / fan_in).sqrt() - 1.0).abs() < 0.02,
        "mean {mean}, std {std}"
    );
    assert!(get(&a, "value.fc1.bias").iter().all(|&x| x == 0.0));
    // Every tensor of the yardstick's names is there.
    let names: Vec<String> = a.varmap.data().lock().unwrap().keys().cloned().collect();
    for k in [
        "left.down0.c1.weight",
        "left.bottom.c2.bias",
        "left.up0.t.weight",
        "left.out.weight",
        "right.up1.c2.weight",
        "post.c1.weight",
        "post.out.bias",
        "value.fc2.weight",
    ] {
        assert!(names.iter().any(|n| n == k), "{k} missing");
    }
    assert!(
        !names.iter().any(|n| n.starts_with("right.up2")),
        "the right U-Net has 3 levels"
    );
}

#[test]
fn pooling_gradient_routes_to_the_maximum() {
    // The network pools by reshape + max (candle's own max_pool2d gradient
    // is 4x too small). Its gradient, against central finite differences.
    let dev = Device::Cpu;
    // Deterministic inputs whose values in any 2×2 window differ by ≥ 0.01,
    // far more than the step, so no difference quotient straddles a kink.
    let xs: Vec<f32> = (0..2 * 3 * 8 * 6)
        .map(|k| ((k * 7919) % 97) as f32 * 0.01)
        .collect();
    let x = Var::from_tensor(&Tensor::from_vec(xs, (2, 3, 8, 6), &dev).unwrap()).unwrap();
    let rs: Vec<f32> = (0..2 * 3 * 4 * 3)
        .map(|k| ((k * 31) % 17) as f32 * 0.1 - 0.75)
        .collect();
    let r = Tensor::from_vec(rs, (2, 3, 4, 3), &dev).unwrap();
    let f = |t: &Tensor| (max_pool2(t).unwrap() * &r).unwrap().sum_all().unwrap();
    let g: Vec<f32> = f(x.as_tensor())
        .backward()
        .unwrap()
        .get(&x)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap();
    let base: Vec<f32> = x.as_tensor().flatten_all().unwrap().to_vec1().unwrap();
    let eps = 1e-3f32;
    for k in 0..base.len() {
        let at = |d: f32| {
            let mut v = base.clone();
            v[k] += d;
            f(&Tensor::from_vec(v, (2, 3, 8, 6), &dev).unwrap())
                .to_scalar::<f32>()
                .unwrap()
        };
        let fd = (at(eps) - at(-eps)) / (2.0 * eps);
        assert!(
            (fd - g[k]).abs() < 1e-2,
            "input {k}: autograd {} vs fd {fd}",
            g[k]
        );
    }
    // A quarter of the inputs (one per window) carry the whole gradient.
    assert_eq!(g.iter().filter(|v| **v != 0.0).count(), base.len() / 4);
}

/// Every parameter tensor of the f64 network `weights` (of `cfg`), one
/// entry each: autograd against central differences of step `eps`.
fn parameter_gradients_match_finite_differences(
    cfg: &drystack::policy::qnet::QNetConfig,
    weights: &std::collections::HashMap<String, Tensor>,
    m: &Tensor,
    n: &Tensor,
    eps: f64,
) {
    use candle_core::DType;
    use drystack::policy::qnet::QNet;
    let loss = |net: &QNet, x: &Tensor| net.forward(x, n).unwrap().sum_all().unwrap();
    let vars: std::collections::HashMap<String, Var> = weights
        .iter()
        .map(|(k, t)| (k.clone(), Var::from_tensor(t).unwrap()))
        .collect();
    let tensors = |over: Option<(&str, usize, f64)>| {
        vars.iter()
            .map(|(k, v)| {
                let mut t = v.as_tensor().clone();
                if let Some((name, idx, d)) = over {
                    if name == k {
                        let mut flat: Vec<f64> = t.flatten_all().unwrap().to_vec1().unwrap();
                        flat[idx] += d;
                        t = Tensor::from_vec(flat, t.dims(), &Device::Cpu).unwrap();
                    }
                }
                (k.clone(), t)
            })
            .collect::<std::collections::HashMap<_, _>>()
    };
    let build = |map| {
        QNet::new(
            cfg,
            candle_nn::VarBuilder::from_tensors(map, DType::F64, &Device::Cpu),
        )
        .unwrap()
    };
    // Autograd through Vars: build over the Vars' tensors.
    let var_net = build(
        vars.iter()
            .map(|(k, v)| (k.clone(), v.as_tensor().clone()))
            .collect(),
    );
    let grads = loss(&var_net, m).backward().unwrap();
    let mut names: Vec<&String> = vars.keys().collect();
    names.sort();
    let mut checked = 0;
    let mut worst = 0.0f64;
    for name in names {
        if name == "post.out.bias" {
            continue; // A − mean(A) cancels it: its true gradient is 0
        }
        let v = &vars[name];
        let g: Vec<f64> = grads
            .get(v)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1()
            .unwrap();
        let idx = (g.len() / 2 + 1) % g.len();
        let at = |d: f64| {
            loss(&build(tensors(Some((name, idx, d)))), m)
                .to_scalar::<f64>()
                .unwrap()
        };
        let fd = (at(eps) - at(-eps)) / (2.0 * eps);
        let rel = (fd - g[idx]).abs() / fd.abs().max(g[idx].abs()).max(1e-3);
        assert!(rel < 1e-4, "{name}[{idx}]: autograd {} vs fd {fd}", g[idx]);
        worst = worst.max(rel);
        checked += 1;
    }
    eprintln!(
        "{checked} parameter gradients vs central differences: worst relative error {worst:.1e}"
    );
    assert!(checked > 30, "{checked} parameter tensors checked");
}

#[test]
fn network_gradients_match_finite_differences_in_double_precision() {
    // The same network in f64 (weights converted), so that a small step
    // rarely crosses a ReLU or max kink and rounding stays far below it.
    use candle_core::DType;
    use drystack::policy::qnet::QNet;
    let cfg = small();
    let model = QModel::new(&cfg, 2, &Device::Cpu).unwrap();
    let weights: std::collections::HashMap<String, Tensor> = model
        .varmap
        .data()
        .lock()
        .unwrap()
        .iter()
        .map(|(k, v)| (k.clone(), v.as_tensor().to_dtype(DType::F64).unwrap()))
        .collect();
    let vb = candle_nn::VarBuilder::from_tensors(weights.clone(), DType::F64, &Device::Cpu);
    let net = QNet::new(&cfg, vb).unwrap();
    let (m, n) = inputs(&cfg, 1, 3);
    let (m, n) = (
        m.to_dtype(DType::F64).unwrap(),
        n.to_dtype(DType::F64).unwrap(),
    );
    let mv = Var::from_tensor(&m).unwrap();
    let loss = |net: &QNet, x: &Tensor| net.forward(x, &n).unwrap().sum_all().unwrap();
    let g: Vec<f64> = loss(&net, mv.as_tensor())
        .backward()
        .unwrap()
        .get(&mv)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap();
    let base: Vec<f64> = m.flatten_all().unwrap().to_vec1().unwrap();
    let eps = 1e-6;
    let mut worst = 0.0f64;
    for k in (0..base.len()).step_by(37).take(40) {
        let at = |d: f64| {
            let mut v = base.clone();
            v[k] += d;
            let t = Tensor::from_vec(v, m.dims(), &Device::Cpu).unwrap();
            loss(&net, &t).to_scalar::<f64>().unwrap()
        };
        let fd = (at(eps) - at(-eps)) / (2.0 * eps);
        worst = worst.max((fd - g[k]).abs() / fd.abs().max(g[k].abs()).max(1e-3));
    }
    assert!(
        worst < 1e-4,
        "worst relative error of an input gradient: {worst}"
    );

    parameter_gradients_match_finite_differences(&cfg, &weights, &m, &n, eps);
}

#[test]
fn checkpoints_round_trip_and_bad_files_are_refused() {
    let dir = std::env::temp_dir().join(format!("drystack-qnet-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = small();
    let model = QModel::new(&cfg, 5, &Device::Cpu).unwrap();
    let path = dir.join("net.safetensors");
    model.save(&path).unwrap();
    assert!(
        std::fs::read_dir(&dir).unwrap().count() == 1,
        "no temporary file left"
    );
    let back = QModel::load(&path, Some(&cfg), &Device::Cpu).unwrap();
    let (m, n) = inputs(&cfg, 2, 9);
    let q0 = model.net.forward(&m, &n).unwrap();
    let q1 = back.net.forward(&m, &n).unwrap();
    assert_eq!(max_abs_diff(&q0, &q1), 0.0);
    assert_eq!(back.net.config(), &cfg);

    let err = |p: &std::path::Path, want: Option<&QNetConfig>| match QModel::load(
        p,
        want,
        &Device::Cpu,
    ) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("{} loaded", p.display()),
    };
    // A different expected configuration.
    let other = QNetConfig {
        dueling_units: 16,
        ..cfg.clone()
    };
    assert!(err(&path, Some(&other)).contains("differs"));
    // Truncated.
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.safetensors");
    std::fs::write(&cut, &bytes[..bytes.len() - 100]).unwrap();
    assert!(err(&cut, None).contains("truncated"), "{}", err(&cut, None));
    // Not a safetensors file at all, and a missing file.
    let junk = dir.join("junk.safetensors");
    std::fs::write(&junk, b"hello").unwrap();
    assert!(err(&junk, None).contains("junk.safetensors"));
    assert!(err(&dir.join("absent.safetensors"), None).contains("cannot read"));
    // A file whose tensors do not fit its configuration: a bigger network's
    // config over the small one's weights -> missing or mis-shaped tensors.
    let mismatched = dir.join("mismatched.safetensors");
    // The config sits in the header as an escaped JSON string.
    let escaped = |c: &QNetConfig| {
        let inner = serde_json::to_string(&serde_json::to_string(c).unwrap()).unwrap();
        inner.as_bytes()[1..inner.len() - 1].to_vec()
    };
    let (from, to) = (
        escaped(&cfg),
        escaped(&QNetConfig {
            filters: 8,
            ..cfg.clone()
        }),
    );
    assert_eq!(from.len(), to.len(), "same length keeps the header valid");
    let at = bytes
        .windows(from.len())
        .position(|w| w == from.as_slice())
        .unwrap();
    let mut changed = bytes.clone();
    changed[at..at + to.len()].copy_from_slice(&to);
    std::fs::write(&mismatched, &changed).unwrap();
    let e = err(&mismatched, None);
    assert!(e.contains("shape") || e.contains("missing"), "{e}");
    // Safetensors without drystack's metadata.
    let plain = dir.join("plain.safetensors");
    let data = vec![0u8; 16];
    let view =
        safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![4], &data).unwrap();
    std::fs::write(
        &plain,
        safetensors::serialize(vec![("x", view)], None).unwrap(),
    )
    .unwrap();
    assert!(err(&plain, None).contains("not a drystack Q-network"));
    // An unwritable destination.
    assert!(model
        .save(std::path::Path::new("/proc/drystack/net.safetensors"))
        .is_err());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_greedy_policy_acts_on_environment_observations() {
    let model = QModel::new(&QNetConfig::default(), 1, &Device::Cpu).unwrap();
    let mut policy = QPolicy::new(model.net.clone(), Device::Cpu);
    let mut env = drystack::env::StackEnv::new(drystack::env::EnvConfig::default()).unwrap();
    let (obs, _) = env.reset(Some(2)).unwrap();
    let d = policy.decide(&obs).unwrap();
    let (i, j) = d.action.pixel().unwrap();
    let v = d.values.unwrap();
    assert_eq!(v.dim(), (97, 97));
    let best = v.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    assert_eq!(v[[i, j]], best);
    assert!(env.step(d.action).is_ok());
    // Maps of the wrong size are refused.
    let mut bad = obs.clone();
    bad.object = ndarray::Array2::zeros((16, 16));
    assert!(policy.decide(&bad).is_err());
}

#[test]
fn devices_are_named_and_cuda_needs_the_feature() {
    use drystack::policy::qnet::device;
    assert!(device("cpu").unwrap().is_cpu());
    assert!(device("tpu")
        .unwrap_err()
        .to_string()
        .contains("unknown device"));
    if !cfg!(feature = "cuda") {
        assert!(device("cuda")
            .unwrap_err()
            .to_string()
            .contains("--features cuda"));
    }
}

#[test]
fn input_and_correlation_scales_act_where_they_say() {
    let base = small();
    let dev = Device::Cpu;
    let (m, n) = inputs(&base, 2, 8);
    let plain = QModel::new(&base, 4, &dev).unwrap();
    // input_scale s on x is the thesis's network on s·x (the same weights).
    let scaled_cfg = QNetConfig {
        input_scale: 4.0,
        ..base.clone()
    };
    let scaled = QModel::new(&scaled_cfg, 4, &dev).unwrap();
    let a = scaled.net.forward_parts(&m, &n).unwrap();
    let b = plain
        .net
        .forward_parts(&m.affine(4.0, 0.0).unwrap(), &n.affine(4.0, 0.0).unwrap())
        .unwrap();
    assert!(max_abs_diff(&a.q, &b.q) < 1e-4 * (1.0 + max_abs_diff(&b.q, &(&b.q * 0.0).unwrap())));
    // correlation_scale changes the advantage map, not the value stream.
    let corr = QModel::new(
        &QNetConfig {
            correlation_scale: 0.01,
            ..base.clone()
        },
        4,
        &dev,
    )
    .unwrap();
    let (c, p) = (
        corr.net.forward_parts(&m, &n).unwrap(),
        plain.net.forward_parts(&m, &n).unwrap(),
    );
    assert_eq!(max_abs_diff(&c.value, &p.value), 0.0);
    assert!(max_abs_diff(&c.advantage, &p.advantage) > 0.0);
    for bad in [0.0f32, -1.0, f32::NAN, f32::INFINITY] {
        let cfg = QNetConfig {
            input_scale: bad,
            ..base.clone()
        };
        assert!(matches!(cfg.validate(), Err(QNetError::Config(_))), "{bad}");
    }
}

#[test]
fn each_yaw_of_a_yawed_network_is_the_one_yaw_network_on_that_map() {
    // (A one-yaw network runs the thesis's network's operations unchanged,
    // so its outputs are today's bit for bit: `learned_scores_as_before`.)
    let one = small();
    let many = QNetConfig {
        yaws: 4,
        ..one.clone()
    };
    let dev = Device::Cpu;
    // The weights do not depend on the yaw count: the same seed, the same net.
    let a = QModel::new(&one, 7, &dev).unwrap();
    let b = QModel::new(&many, 7, &dev).unwrap();
    let (m, _) = inputs(&one, 2, 3);
    let maps: Vec<Tensor> = (0..4).map(|k| inputs(&one, 2, 10 + k).1).collect();
    let n = Tensor::cat(&maps, 1).unwrap(); // (2, 4, h, h)
    let yawed = b.net.forward_parts(&m, &n).unwrap();
    let s = one.action_side();
    assert_eq!(yawed.q.dims(), &[2, 4 * s * s]);
    assert_eq!(yawed.advantage.dims(), &[2, 4 * s, s]);
    let bits = |t: &Tensor| -> Vec<u32> {
        t.flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap()
            .iter()
            .map(|x| x.to_bits())
            .collect()
    };
    for (k, map) in maps.iter().enumerate() {
        let single = a.net.forward_parts(&m, map).unwrap();
        let slice = yawed.advantage.narrow(1, k * s, s).unwrap();
        // The same numbers, summed in blocks that depend on the batch size.
        let d = max_abs_diff(&slice, &single.advantage);
        assert!(d < 1e-5, "yaw {k}'s advantage map differs by {d}");
        assert_eq!(
            bits(&yawed.value),
            bits(&single.value),
            "the value sees no object map"
        );
    }
    // The value alone is the forward's value, and Q's mean over all yaws' actions is V.
    assert_eq!(bits(&b.net.value(&m).unwrap()), bits(&yawed.value));
    let mean = yawed.q.mean(1).unwrap();
    let v = yawed.value.flatten_all().unwrap();
    assert!(max_abs_diff(&mean, &v) < 1e-4);
    // The wrong number of object maps is an error, not a silent broadcast.
    assert!(b.net.forward(&m, &maps[0]).is_err());
    assert!(QNetConfig {
        yaws: 0,
        ..one.clone()
    }
    .validate()
    .is_err());
}

#[test]
fn a_yawed_policy_decides_its_yaw_from_the_map_alone() {
    let cfg = QNetConfig {
        yaws: 8,
        ..QNetConfig::default()
    };
    let model = QModel::new(&cfg, 3, &Device::Cpu).unwrap();
    let mut policy = QPolicy::new(model.net.clone(), Device::Cpu);
    let mut env = drystack::env::StackEnv::new(drystack::env::EnvConfig::default()).unwrap();
    let (obs, _) = env.reset(Some(2)).unwrap();
    let d = policy.decide(&obs).unwrap();
    let k = (d.yaw / (std::f64::consts::TAU / 8.0)).round() as usize;
    assert!(
        k < 8 && (d.yaw - cfg.yaw(k)).abs() < 1e-12,
        "yaw {} is one of the eight",
        d.yaw
    );
    // Its values are the chosen yaw's map, the best of which is the action.
    let (i, j) = d.action.pixel().unwrap();
    let v = d.values.unwrap();
    assert_eq!(
        v[[i, j]],
        v.iter().copied().fold(f32::NEG_INFINITY, f32::max)
    );
    // The same maps, the same decision: it needs nothing but the observation.
    let again = QPolicy::new(model.net.clone(), Device::Cpu)
        .decide(&obs)
        .unwrap();
    assert_eq!((again.action, again.yaw), (d.action, d.yaw));
    assert!(env.step_with_yaw(d.action, d.yaw).is_ok());
}

#[test]
fn learned_scores_as_before() {
    // cpu-v1's decisions and value maps on the first steps of episode 5,
    // recorded before the network learned yaws and while cpu-v1 was the
    // shipped network; it now loads from its file (the hashes of the maps'
    // bits matched too on the recording machine; another CPU's kernels may
    // round differently, hence the tolerance here).
    let recorded = [
        ((54, 30), 75816.602054596),
        ((54, 62), 71140.420278549),
        ((54, 18), 63366.836503506),
    ];
    let cpu_v1 = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/cpu-v1.safetensors");
    let mut p = QPolicy::load(&cpu_v1).unwrap();
    let mut env = drystack::env::StackEnv::new(drystack::env::EnvConfig::default()).unwrap();
    let (mut obs, _) = env.reset(Some(5)).unwrap();
    for (t, (pixel, sum)) in recorded.into_iter().enumerate() {
        let d = p.decide(&obs).unwrap();
        assert_eq!((d.action.pixel(), d.yaw), (Some(pixel), 0.0), "step {t}");
        let got: f64 = d.values.unwrap().iter().map(|&x| x as f64).sum();
        assert!(
            (got - sum).abs() < 1e-6 * sum,
            "step {t}: {got} against {sum}"
        );
        obs = env.step(d.action).unwrap().observation;
    }
}

/// Choosing among proposals: with one yaw and one proposal it is the
/// cross-correlation baseline's own choice whatever the weights; with more,
/// it is one of the baseline's proposals at the chosen yaw (on the object
/// map turned as the network sees it), the one of highest Q.
#[test]
fn a_network_among_proposals_picks_one_of_the_baselines_proposals() {
    use drystack::env::observe::{object_map_centroid, turn_object_map};
    use drystack::policy::baselines::cross_correlation_proposals;
    use drystack::policy::{Baseline, BaselineKind};
    let mut env = drystack::env::StackEnv::new(drystack::env::EnvConfig::default()).unwrap();
    let (obs, _) = env.reset(Some(4)).unwrap();
    let one = QModel::new(&QNetConfig::default(), 5, &Device::Cpu).unwrap();
    let mut p = QPolicy::new(one.net.clone(), Device::Cpu).among_proposals(Some(1));
    assert_eq!(p.proposals(), Some(1));
    let cc = Baseline::new(BaselineKind::CrossCorrelation, 0)
        .decide(&obs)
        .unwrap();
    let d = p.decide(&obs).unwrap();
    assert_eq!((d.action.pixel(), d.yaw), (cc.action.pixel(), 0.0));

    let cfg = QNetConfig {
        yaws: 4,
        ..QNetConfig::default()
    };
    let model = QModel::new(&cfg, 6, &Device::Cpu).unwrap();
    let mut p = QPolicy::new(model.net.clone(), Device::Cpu).among_proposals(Some(3));
    let d = p.decide(&obs).unwrap();
    let k = (d.yaw / (std::f64::consts::TAU / 4.0)).round() as usize;
    assert!(k < 4 && (d.yaw - cfg.yaw(k)).abs() < 1e-12);
    let flat: Vec<f32> = obs.object.iter().copied().collect();
    let centre = object_map_centroid(&flat);
    let values = d.values.as_ref().unwrap();
    let maps = p.value_maps(&obs).unwrap();
    let mut best = f32::NEG_INFINITY;
    let mut chosen_is_a_proposal = false;
    for (y, map) in maps.iter().enumerate() {
        let mut turned = obs.clone();
        turned.object =
            ndarray::Array2::from_shape_vec((32, 32), turn_object_map(&flat, cfg.yaw(y), centre))
                .unwrap();
        for a in cross_correlation_proposals(&turned, 3).unwrap() {
            best = best.max(map[[a / 97, a % 97]]);
            chosen_is_a_proposal |= y == k && d.action.pixel() == Some((a / 97, a % 97));
        }
    }
    assert!(chosen_is_a_proposal, "{:?} at yaw {k}", d.action);
    let (i, j) = d.action.pixel().unwrap();
    assert_eq!(values[[i, j]], best);
    assert!(env.step_with_yaw(d.action, d.yaw).is_ok());
}
