//! The double-DQN update: it learns a fixed batch, terminal targets are the
//! rewards, importance weights scale the loss, and the target network only
//! moves when synchronised.

use candle_core::{DType, Device, Tensor};
use drystack::learn::dqn::{Batch, DqnConfig, DqnLearner};
use drystack::policy::qnet::{QModel, QNetConfig};

fn small() -> QNetConfig {
    QNetConfig {
        overhead: 16,
        object: 4,
        filters: 4,
        left_levels: 2,
        right_levels: 1,
        correlation_channels: 2,
        post_filters: 4,
        post_convs: 1,
        dueling_units: 8,
        ..QNetConfig::default()
    }
}

fn batch(cfg: &QNetConfig, dones: f32) -> Batch {
    let dev = Device::Cpu;
    let b = 8;
    let (o, k) = (cfg.overhead, cfg.object);
    let ramp = |n: usize, scale: f32, shift: usize| -> Vec<f32> {
        (0..n)
            .map(|i| scale * (((i * 7 + shift) % 13) as f32 / 13.0))
            .collect()
    };
    let a = cfg.action_side() * cfg.action_side();
    Batch {
        m: Tensor::from_vec(ramp(b * 2 * o * o, 0.25, 0), (b, 2, o, o), &dev).unwrap(),
        n: Tensor::from_vec(ramp(b * k * k, 0.1, 3), (b, 1, k, k), &dev).unwrap(),
        actions: Tensor::from_vec(
            (0..b as u32)
                .map(|i| (i * 37) % a as u32)
                .collect::<Vec<_>>(),
            b,
            &dev,
        )
        .unwrap(),
        rewards: Tensor::from_vec(ramp(b, 0.5, 5), b, &dev).unwrap(),
        dones: Tensor::full(dones, b, &dev).unwrap(),
        m_next: Tensor::from_vec(ramp(b * 2 * o * o, 0.25, 1), (b, 2, o, o), &dev).unwrap(),
        n_next: Tensor::from_vec(ramp(b * k * k, 0.1, 4), (b, 1, k, k), &dev).unwrap(),
        discounts: None,
        demo: None,
    }
}

fn q_of(learner: &DqnLearner, b: &Batch) -> Vec<f32> {
    learner
        .online()
        .net
        .forward(&b.m, &b.n)
        .unwrap()
        .gather(&b.actions.unsqueeze(1).unwrap(), 1)
        .unwrap()
        .squeeze(1)
        .unwrap()
        .to_vec1()
        .unwrap()
}

#[test]
fn updates_fit_terminal_targets_to_the_rewards() {
    let cfg = small();
    let dev = Device::Cpu;
    let config = DqnConfig {
        learning_rate: 3e-3,
        ..DqnConfig::default()
    };
    let mut learner = DqnLearner::new(QModel::new(&cfg, 1, &dev).unwrap(), config, &dev).unwrap();
    let b = batch(&cfg, 1.0);
    let rewards: Vec<f32> = b.rewards.to_vec1().unwrap();
    let first = learner.update(&b, None).unwrap();
    // With done = 1 the target is the reward: the TD errors are |Q(s, a) − r|.
    let q0 = q_of(&learner, &b);
    assert_eq!(first.td_errors.len(), 8);
    let mut last = first.loss;
    for _ in 0..150 {
        last = learner.update(&b, None).unwrap().loss;
    }
    assert_eq!(learner.updates(), 151);
    assert!(last < 0.05 * first.loss, "loss {} -> {last}", first.loss);
    let q = q_of(&learner, &b);
    for ((q, r), q0) in q.iter().zip(&rewards).zip(&q0) {
        assert!(
            (q - r).abs() < 0.05 + 0.1 * (q0 - r).abs(),
            "Q {q} vs r {r}"
        );
    }
}

#[test]
fn zero_importance_weights_leave_the_network_alone() {
    let cfg = small();
    let dev = Device::Cpu;
    let mut learner = DqnLearner::new(
        QModel::new(&cfg, 2, &dev).unwrap(),
        DqnConfig::default(),
        &dev,
    )
    .unwrap();
    let b = batch(&cfg, 0.0);
    let before = q_of(&learner, &b);
    let r = learner
        .update(&b, Some(&Tensor::zeros(8, DType::F32, &dev).unwrap()))
        .unwrap();
    assert_eq!(r.loss, 0.0);
    assert!(r.td_errors.iter().all(|e| e.is_finite() && *e >= 0.0));
    assert_eq!(q_of(&learner, &b), before);
}

#[test]
fn bootstrapped_targets_use_the_target_network_until_it_is_synchronised() {
    let cfg = small();
    let dev = Device::Cpu;
    let config = DqnConfig {
        learning_rate: 1e-2,
        ..DqnConfig::default()
    };
    let mut learner = DqnLearner::new(QModel::new(&cfg, 3, &dev).unwrap(), config, &dev).unwrap();
    let b = batch(&cfg, 0.0);
    // With γ and done = 0, the TD error depends on the target network: two
    // learners that differ only in when they synchronise disagree.
    let mut other =
        DqnLearner::new(QModel::new(&cfg, 3, &dev).unwrap(), learner_config(), &dev).unwrap();
    for _ in 0..5 {
        learner.update(&b, None).unwrap();
        other.update(&b, None).unwrap();
    }
    assert_eq!(q_of(&learner, &b), q_of(&other, &b), "the same so far");
    other.sync_target(&dev).unwrap();
    let a = learner.update(&b, None).unwrap();
    let c = other.update(&b, None).unwrap();
    assert_ne!(a.td_errors, c.td_errors);
}

fn learner_config() -> DqnConfig {
    DqnConfig {
        learning_rate: 1e-2,
        ..DqnConfig::default()
    }
}

/// The margin table spares the demonstrated action, and with a radius its
/// neighbours within that Chebyshev distance (clipped at the grid's edge).
#[test]
fn margins_spare_the_demonstrated_neighbourhood() {
    use drystack::learn::dqn::margins;
    // A 5 × 5 action grid; sample 0 demonstrated (2, 2), sample 1 (0, 4).
    let acts = [2 * 5 + 2, 4];
    let plain = margins(&acts, 25, 0.8, 0);
    assert_eq!(plain.iter().filter(|&&x| x == 0.0).count(), 2);
    assert_eq!(plain[12], 0.0);
    assert_eq!(plain[25 + 4], 0.0);
    assert_eq!(plain[13], 0.8);
    let wide = margins(&acts, 25, 0.8, 1);
    let zeros = |row: &[f32]| -> Vec<usize> {
        row.iter()
            .enumerate()
            .filter(|(_, &x)| x == 0.0)
            .map(|(k, _)| k)
            .collect()
    };
    assert_eq!(zeros(&wide[..25]), vec![6, 7, 8, 11, 12, 13, 16, 17, 18]);
    // At the corner only the 2 × 2 block inside the grid is spared.
    assert_eq!(zeros(&wide[25..]), vec![3, 4, 8, 9]);
    assert!(wide.iter().all(|&x| x == 0.0 || x == 0.8));
}
