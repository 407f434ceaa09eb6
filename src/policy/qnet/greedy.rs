//! The greedy policy of a Q-network, and the shipped one.

use super::model::QModel;
use super::{QNet, QNetError};
use crate::env::observe::{object_map_centroid, turn_object_map, ACTION_SIDE};
use crate::env::Observation;
use crate::policy::baselines::cross_correlation_proposals;
use crate::policy::{check_map, resolution, Decision, Policy, PolicyError};
use candle_core::{Device, Tensor};
use ndarray::Array2;
use std::path::Path;

/// The bytes of `models/cpu-v2.safetensors`, the shipped network
/// ([`QPolicy::learned`]; `models/README.md` says how it was trained). Its
/// predecessor, `models/cpu-v1.safetensors`, is not embedded: it loads from
/// its file ([`QPolicy::load`]).
pub const CPU_V2: &[u8] = include_bytes!("../../../models/cpu-v2.safetensors");

/// The bytes of `models/cpu-v2-value.safetensors`, the shipped value
/// network ([`QPolicy::learned_value`]): cpu-v2 with its value stream
/// trained on what the next 3 placements add (`models/README.md`).
pub const CPU_V2_VALUE: &[u8] = include_bytes!("../../../models/cpu-v2-value.safetensors");

/// The greedy policy of a Q-network: the action of highest Q. Cloning
/// shares the weights.
#[derive(Clone, Debug)]
pub struct QPolicy {
    net: QNet,
    device: Device,
    name: String,
    /// Choose among cross-correlation's k best positions at each yaw
    /// instead of over every action ([`QPolicy::among_proposals`]).
    among: Option<usize>,
    /// The mirror images of the scene the network also scores
    /// ([`QPolicy::with_symmetries`]).
    symmetries: Symmetries,
}

/// Mirror images of a scene under which the physics is the same: flipping
/// the overhead, goal and object maps along rows or columns mirrors the
/// rocks and the site, and both flips together turn the scene by π about the
/// vertical. A placement's outcome in the image is its image's outcome, so a
/// network's Q of an action can be averaged over its images
/// ([`QPolicy::with_symmetries`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Symmetries {
    /// The scene as observed.
    #[default]
    None,
    /// The scene and the scene turned by π.
    Turn,
    /// The scene, its two mirror images and the scene turned by π.
    Mirrors,
}

impl Symmetries {
    /// The images by count: 1, 2 (with the turn by π) or 4 (with both mirrors too).
    pub fn from_count(n: usize) -> Option<Symmetries> {
        match n {
            1 => Some(Symmetries::None),
            2 => Some(Symmetries::Turn),
            4 => Some(Symmetries::Mirrors),
            _ => None,
        }
    }

    /// The number of images scored, the scene included.
    pub fn count(self) -> usize {
        self.flips().len()
    }

    /// Each image as (flip rows, flip columns).
    fn flips(self) -> &'static [(bool, bool)] {
        match self {
            Symmetries::None => &[(false, false)],
            Symmetries::Turn => &[(false, false), (true, true)],
            Symmetries::Mirrors => &[(false, false), (true, true), (true, false), (false, true)],
        }
    }
}

/// `map` with its rows (`.0`) and/or columns (`.1`) reversed: its image
/// under a mirror of the scene ([`Symmetries`]).
pub fn flip_map(map: &Array2<f32>, (rows, cols): (bool, bool)) -> Array2<f32> {
    let (r, c) = map.dim();
    Array2::from_shape_fn((r, c), |(i, j)| {
        map[(
            if rows { r - 1 - i } else { i },
            if cols { c - 1 - j } else { j },
        )]
    })
}

/// Action `a` (yaw-major, on an action grid of side `side`) in the image
/// of the scene under `(rows, cols)` flips ([`flip_map`]): the yaw keeps
/// its slot, row i becomes side − 1 − i under a flip of rows, and so on.
pub fn flip_action(a: usize, side: usize, (rows, cols): (bool, bool)) -> usize {
    let (yaw, i, j) = (a / (side * side), a / side % side, a % side);
    let i = if rows { side - 1 - i } else { i };
    let j = if cols { side - 1 - j } else { j };
    yaw * side * side + i * side + j
}

impl QPolicy {
    /// A greedy policy over `net` on `device`.
    pub fn new(net: QNet, device: Device) -> QPolicy {
        QPolicy {
            net,
            device,
            name: "q-network".into(),
            among: None,
            symmetries: Symmetries::None,
        }
    }

    /// The same network scoring each action as the mean of its Q in the
    /// scene and in the scene's images ([`Symmetries`]), all in one batch:
    /// the decision costs about [`Symmetries::count`] forward passes.
    /// [`Symmetries::None`] is the plain network, bit for bit.
    pub fn with_symmetries(self, symmetries: Symmetries) -> QPolicy {
        QPolicy { symmetries, ..self }
    }

    /// The images the network's Q is averaged over.
    pub fn symmetries(&self) -> Symmetries {
        self.symmetries
    }

    /// The same network choosing the action of highest Q among the
    /// cross-correlation baseline's `k` best positions at each of its yaws
    /// (on the object map turned as the network sees it), instead of over
    /// every (yaw, i, j); `None`: over every action. The planner's labels
    /// are such proposals, so there the network's Q was taught most.
    pub fn among_proposals(self, k: Option<usize>) -> QPolicy {
        QPolicy {
            among: k.map(|k| k.max(1)),
            ..self
        }
    }

    /// Proposals per yaw the policy chooses among (`None`: every action).
    pub fn proposals(&self) -> Option<usize> {
        self.among
    }

    /// The same policy under another name (as tables print it).
    pub fn named(self, name: &str) -> QPolicy {
        QPolicy {
            name: name.into(),
            ..self
        }
    }

    /// The shipped learned policy (`models/cpu-v2.safetensors`, embedded
    /// in the library): a network of 8 yaws taught by the planner
    /// (`drystack imitate`), so its decisions carry a yaw. Named "learned".
    pub fn learned() -> Result<QPolicy, QNetError> {
        QPolicy::embedded(CPU_V2, "<embedded models/cpu-v2.safetensors>", "learned")
    }

    /// The shipped value network (`models/cpu-v2-value.safetensors`,
    /// embedded): its value V(s) of an overhead and goal map estimates
    /// what the next 3 placements add to IoU_t + AD_t from s on. The planner
    /// adds it to each candidate's score (`lookahead-learned`,
    /// [`crate::plan::LookaheadConfig::learned`]); its Q values are not a
    /// policy. Named "learned-value".
    pub fn learned_value() -> Result<QPolicy, QNetError> {
        QPolicy::embedded(
            CPU_V2_VALUE,
            "<embedded models/cpu-v2-value.safetensors>",
            "learned-value",
        )
    }

    /// A network embedded in the library, on the CPU, under `name`.
    fn embedded(bytes: &[u8], path: &str, name: &str) -> Result<QPolicy, QNetError> {
        let device = Device::Cpu;
        let model = QModel::from_bytes(bytes, Path::new(path), None, &device)?;
        Ok(QPolicy::new(model.net, device).named(name))
    }

    /// Loads a checkpoint (see [`QModel::load`]) on the CPU.
    pub fn load(path: &Path) -> Result<QPolicy, QNetError> {
        let device = Device::Cpu;
        Ok(QPolicy::new(QModel::load(path, None, &device)?.net, device))
    }

    /// The network.
    pub fn net(&self) -> &QNet {
        &self.net
    }
}

impl Policy for QPolicy {
    fn name(&self) -> &str {
        &self.name
    }

    fn decide(&mut self, full: &Observation) -> Result<Decision, PolicyError> {
        let cfg = self.net.config();
        let FullQ { q, factor, turned } = self.full_q(full)?;
        let s = cfg.action_side();
        let (yaw, action) = match self.among {
            Some(k) => {
                let (yaw, a) = self.best_proposal(full, &turned, &q, factor, k)?;
                (yaw, crate::env::Action::Flat(a))
            }
            None => {
                let best = argmax(&q);
                let cell = best % (s * s);
                (
                    best / (s * s),
                    resolution::to_env_action(cell / s, cell % s, factor),
                )
            }
        };
        Ok(Decision {
            action,
            yaw: cfg.yaw(yaw),
            values: Some(resolution::upsample_values(
                &q[yaw * s * s..(yaw + 1) * s * s],
                s,
                factor,
            )),
        })
    }
}

/// A forward pass over an observation at the environment's resolution.
struct FullQ {
    /// Q, yaw-major, on the network's own grid.
    q: Vec<f32>,
    /// The factor the network observes at.
    factor: usize,
    /// The object map at each of the network's yaws, at the environment's
    /// resolution ([`turned_objects`]).
    turned: Vec<Array2<f32>>,
}

impl QPolicy {
    /// The checked observation's Q values (yaw-major, on the network's own
    /// grid), the factor it observes at, and the object map turned to each
    /// of its yaws at the environment's resolution ([`turned_objects`]).
    fn full_q(&self, full: &Observation) -> Result<FullQ, PolicyError> {
        let cfg = self.net.config();
        let (o, k) = (cfg.overhead, cfg.object);
        let factor = resolution::factor_for(o, k)?;
        // The network learnt the thesis's pixel size and height range.
        crate::policy::baselines::check_site(full, &crate::env::Site::THESIS)?;
        check_map(&full.overhead, "overhead", (o * factor, o * factor))?;
        check_map(&full.goal, "goal", (o * factor, o * factor))?;
        check_map(&full.object, "object", (k * factor, k * factor))?;
        let turned = turned_objects(&full.object, cfg.yaws);
        let objects: Vec<Array2<f32>> = turned
            .iter()
            .map(|m| resolution::downsample_max(m, factor))
            .collect();
        let coarse;
        let obs = if factor == 1 {
            full
        } else {
            coarse = resolution::downsample(full, factor);
            &coarse
        };
        let q = if self.symmetries == Symmetries::None {
            q_values_at(&self.net, obs, &objects, &self.device)
                .map_err(QNetError::from)?
                .0
        } else {
            q_values_symmetric(&self.net, obs, &objects, self.symmetries, &self.device)
                .map_err(QNetError::from)?
        };
        Ok(FullQ { q, factor, turned })
    }

    /// The (yaw index, flat environment action) of highest Q among
    /// cross-correlation's `k` best positions at each yaw (the first among
    /// equals), on `turned` (the object map at each yaw), `q` being the
    /// network's Q on its own grid at `factor`.
    fn best_proposal(
        &self,
        full: &Observation,
        turned: &[Array2<f32>],
        q: &[f32],
        factor: usize,
        k: usize,
    ) -> Result<(usize, usize), PolicyError> {
        let s = self.net.config().action_side();
        let mut at_yaw = full.clone();
        let mut best: Option<(f32, usize, usize)> = None;
        for (y, object) in turned.iter().enumerate() {
            at_yaw.object.assign(object);
            for a in cross_correlation_proposals(&at_yaw, k)? {
                let (i, j) = (a / ACTION_SIDE, a % ACTION_SIDE);
                let cell = (i / factor).min(s - 1) * s + (j / factor).min(s - 1);
                let v = q[y * s * s + cell];
                if best.is_none_or(|b| v > b.0) {
                    best = Some((v, y, a));
                }
            }
        }
        let (_, y, a) = best.ok_or(PolicyError::NoGoal)?;
        Ok((y, a))
    }

    /// The value map of every yaw the network scores (97 × 97 each, as
    /// [`Decision::values`]; yaw k is 2πk / yaws), from one forward pass.
    pub fn value_maps(&self, full: &Observation) -> Result<Vec<Array2<f32>>, PolicyError> {
        let FullQ { q, factor, .. } = self.full_q(full)?;
        let s = self.net.config().action_side();
        Ok(q.chunks_exact(s * s)
            .map(|m| resolution::upsample_values(m, s, factor))
            .collect())
    }

    /// The network's value V of a state: its overhead and goal maps
    /// (checked, the environment's sizes) through the left branch and the
    /// value stream; the object map is not used.
    pub fn state_value(&self, full: &Observation) -> Result<f32, PolicyError> {
        let cfg = self.net.config();
        let o = cfg.overhead;
        let factor = resolution::factor_for(o, cfg.object)?;
        check_map(&full.overhead, "overhead", (o * factor, o * factor))?;
        check_map(&full.goal, "goal", (o * factor, o * factor))?;
        let (overhead, goal) = (
            resolution::downsample_max(&full.overhead, factor),
            resolution::downsample_max(&full.goal, factor),
        );
        let mut m: Vec<f32> = overhead.iter().copied().collect();
        m.extend(goal.iter().copied());
        let v = Tensor::from_vec(m, (1, 2, o, o), &self.device)
            .and_then(|m| self.net.value(&m))
            .and_then(|v| v.flatten_all()?.to_vec1::<f32>())
            .map_err(QNetError::from)?;
        Ok(v[0])
    }
}

impl QPolicy {
    /// Q values of every action of the network's own grid, for maps already
    /// at the network's resolution, and the index of the highest (ties go to
    /// the first).
    pub fn q_values(&self, obs: &Observation) -> candle_core::Result<(Vec<f32>, usize)> {
        q_values(&self.net, obs, &self.device)
    }
}

/// Q values of every action of `net`'s own grid for maps already at its
/// resolution (a network of one yaw), and the index of the highest (ties go
/// to the first).
pub fn q_values(
    net: &QNet,
    obs: &Observation,
    device: &Device,
) -> candle_core::Result<(Vec<f32>, usize)> {
    q_values_at(net, obs, std::slice::from_ref(&obs.object), device)
}

/// [`q_values`] with the object map at each of the network's yaws
/// (`objects`, as [`yaw_objects`] makes them); Q is yaw-major.
pub fn q_values_at(
    net: &QNet,
    obs: &Observation,
    objects: &[Array2<f32>],
    device: &Device,
) -> candle_core::Result<(Vec<f32>, usize)> {
    let cfg = net.config();
    let (o, k) = (cfg.overhead, cfg.object);
    let mut m: Vec<f32> = obs.overhead.iter().copied().collect();
    m.extend(obs.goal.iter().copied());
    let m = Tensor::from_vec(m, (1, 2, o, o), device)?;
    let n: Vec<f32> = objects.iter().flat_map(|x| x.iter().copied()).collect();
    let n = Tensor::from_vec(n, (1, objects.len(), k, k), device)?;
    let q: Vec<f32> = net.forward(&m, &n)?.flatten_all()?.to_vec1()?;
    let best = argmax(&q);
    Ok((q, best))
}

/// [`q_values_at`] averaged over the scene's `symmetries`: each image of the
/// maps in one batch, each image's Q mapped back onto the scene's actions
/// (an action's image under a flip of rows is row side − 1 − i), the mean
/// of the images in the order [`Symmetries`] lists them.
pub fn q_values_symmetric(
    net: &QNet,
    obs: &Observation,
    objects: &[Array2<f32>],
    symmetries: Symmetries,
    device: &Device,
) -> candle_core::Result<Vec<f32>> {
    let cfg = net.config();
    let (o, k, s) = (cfg.overhead, cfg.object, cfg.action_side());
    let flips = symmetries.flips();
    let (mut m, mut n) = (Vec::new(), Vec::new());
    for &f in flips {
        m.extend(flip_map(&obs.overhead, f).iter().copied());
        m.extend(flip_map(&obs.goal, f).iter().copied());
        for x in objects {
            n.extend(flip_map(x, f).iter().copied());
        }
    }
    let b = flips.len();
    let m = Tensor::from_vec(m, (b, 2, o, o), device)?;
    let n = Tensor::from_vec(n, (b, objects.len(), k, k), device)?;
    let q: Vec<f32> = net.forward(&m, &n)?.flatten_all()?.to_vec1()?;
    let per = q.len() / b;
    let mut mean = vec![0f32; per];
    for (image, &f) in q.chunks_exact(per).zip(flips) {
        for (cell, v) in mean.iter_mut().enumerate() {
            *v += image[flip_action(cell, s, f)];
        }
    }
    let scale = 1.0 / b as f32;
    mean.iter_mut().for_each(|v| *v *= scale);
    Ok(mean)
}

/// The object map `full` (the environment's 32 × 32, m) at each of `yaws`
/// yaws (2πk / yaws), turned from the map itself ([`turn_object_map`])
/// about its footprint's centroid ([`object_map_centroid`]: the map alone
/// does not give the centre of mass), each reduced to a network at `factor`
/// ([`resolution::downsample_max`]). A controller with only the map gets
/// the same inputs, hence the same decision.
pub fn yaw_objects(full: &Array2<f32>, yaws: usize, factor: usize) -> Vec<Array2<f32>> {
    turned_objects(full, yaws)
        .iter()
        .map(|m| resolution::downsample_max(m, factor))
        .collect()
}

/// The object map `full` at each of `yaws` yaws (2πk / yaws), turned from
/// the map about its footprint's centroid, at its own resolution: what
/// [`yaw_objects`] reduces for the network.
pub fn turned_objects(full: &Array2<f32>, yaws: usize) -> Vec<Array2<f32>> {
    let flat: Vec<f32> = full.iter().copied().collect();
    let centre = object_map_centroid(&flat);
    (0..yaws)
        .map(|k| {
            let yaw = std::f64::consts::TAU * k as f64 / yaws as f64;
            Array2::from_shape_vec(full.dim(), turn_object_map(&flat, yaw, centre))
                .unwrap_or_else(|_| unreachable!("the same shape"))
        })
        .collect()
}

/// Index of the largest value (the first among equals; 0 for an empty slice).
pub fn argmax(q: &[f32]) -> usize {
    q.iter()
        .enumerate()
        .fold(
            (0, f32::NEG_INFINITY),
            |b, (i, &v)| if v > b.1 { (i, v) } else { b },
        )
        .0
}
