//! Replay memory: prioritised (a sum tree, Schaul et al. 2016) or uniform,
//! with n-step returns, storing each state once, as bytes.
//!
//! Every slot of the ring holds one state: its overhead and object maps as
//! bytes (value · 255 / 0.375, the reference's uint8 observation), its goal
//! as a rectangle, and, once the agent has acted from it, the action, the
//! reward, whether the episode ended, and the id of the state that followed.
//! A transition is a slot with an action; its successor is the next slot of
//! the same episode, so a state is stored once and not twice per transition.
//! An n-step sample follows up to n links, summing γ^k·r_{t+k}; it stops
//! early at the end of an episode (terminal) or at a state whose successor is
//! not stored yet (then it bootstraps from there).

use super::dqn::Batch;
use super::store::StoreError;
use crate::env::observe::MAX_Z;
use crate::env::Observation;
use candle_core::{Device, Tensor};
use ndarray::Array2;
use rand::Rng;
use std::path::Path;

/// Metres per byte of a stored map.
pub const BYTE_STEP: f32 = (MAX_Z as f32).max(0.125) / 255.0;

/// A value in metres as a byte (rounded, clipped to 0..=255).
pub fn to_byte(v: f32) -> u8 {
    (v / BYTE_STEP).round().clamp(0.0, 255.0) as u8
}

/// A byte back to metres.
pub fn from_byte(b: u8) -> f32 {
    b as f32 * BYTE_STEP
}

/// A binary tree of sums over `capacity` leaves (priorities), for sampling
/// a leaf with probability proportional to its priority in O(log n).
#[derive(Clone, Debug)]
pub struct SumTree {
    leaves: usize,
    nodes: Vec<f64>,
}

impl SumTree {
    /// A tree over `capacity` leaves, all zero.
    pub fn new(capacity: usize) -> SumTree {
        let leaves = capacity.max(1).next_power_of_two();
        SumTree {
            leaves,
            nodes: vec![0.0; 2 * leaves],
        }
    }

    /// Sets leaf `i` to `p` (≥ 0, finite).
    pub fn set(&mut self, i: usize, p: f64) {
        let p = if p.is_finite() && p > 0.0 { p } else { 0.0 };
        let mut k = i + self.leaves;
        self.nodes[k] = p;
        while k > 1 {
            k /= 2;
            self.nodes[k] = self.nodes[2 * k] + self.nodes[2 * k + 1];
        }
    }

    /// Leaf `i`'s priority.
    pub fn get(&self, i: usize) -> f64 {
        self.nodes[i + self.leaves]
    }

    /// The sum of all priorities.
    pub fn total(&self) -> f64 {
        self.nodes[1]
    }

    /// The leaf where the cumulative sum passes `mass` (0 ≤ mass < total);
    /// never a zero leaf while the total is positive.
    pub fn find(&self, mass: f64) -> usize {
        let mut k = 1;
        let mut mass = mass.max(0.0);
        while k < self.leaves {
            let left = self.nodes[2 * k];
            if mass < left || self.nodes[2 * k + 1] <= 0.0 {
                k *= 2;
            } else {
                mass -= left;
                k = 2 * k + 1;
            }
        }
        k - self.leaves
    }
}

/// How a [`ReplayMemory`] samples.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReplayConfig {
    /// States held (the ring's length); the oldest are overwritten.
    pub capacity: usize,
    /// Priority exponent α; 0 samples uniformly (and with unit weights).
    pub alpha: f64,
    /// Added to |TD error| so that no transition's priority is zero.
    pub priority_epsilon: f64,
    /// Return steps n (1: one-step targets).
    pub n_step: usize,
    /// Discount γ.
    pub gamma: f64,
}

/// One state as the memory stores it.
#[derive(Clone, Debug, PartialEq)]
struct Slot {
    id: u64,
    action: Option<u32>,
    reward: f32,
    terminal: bool,
    next: Option<u64>,
    goal: [u16; 4],
    goal_byte: u8,
}

/// Where a stored state came from: a `push` returns its id.
pub type StateId = u64;

/// Sampled transitions: their slots and importance weights.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Slots sampled.
    pub slots: Vec<usize>,
    /// Importance-sampling weights (max 1); all 1 for uniform sampling.
    pub weights: Vec<f32>,
}

/// A ring of states with their transitions (see the module docs).
pub struct ReplayMemory {
    config: ReplayConfig,
    overhead: usize,
    object: usize,
    maps: Vec<u8>,
    slots: Vec<Option<Slot>>,
    tree: SumTree,
    next_id: u64,
    max_priority: f64,
    transitions: usize,
}

/// Errors of storing a state.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    /// The observation's maps have other sides than the memory's.
    #[error("maps are {got:?}, the memory stores {expected:?} (overhead, object)")]
    Shape {
        /// (overhead side, object side) given.
        got: (usize, usize),
        /// (overhead side, object side) stored.
        expected: (usize, usize),
    },
    /// The goal map is not one rectangle of one value.
    #[error("the goal map is not a single rectangle of one height")]
    Goal,
    /// A state id that is no longer (or not yet) stored.
    #[error("state {0} is not in the memory")]
    Gone(u64),
    /// A value is not finite.
    #[error("the {0} map holds a non-finite value")]
    NonFinite(&'static str),
    /// The memory has nothing to sample.
    #[error("the memory holds no transition to sample")]
    Empty,
}

impl ReplayMemory {
    /// A memory of `config.capacity` states of `overhead`² and `object`² px.
    pub fn new(config: ReplayConfig, overhead: usize, object: usize) -> ReplayMemory {
        let capacity = config.capacity.max(2);
        let per = overhead * overhead + object * object;
        ReplayMemory {
            maps: vec![0; capacity * per],
            slots: vec![None; capacity],
            tree: SumTree::new(capacity),
            config: ReplayConfig { capacity, ..config },
            overhead,
            object,
            next_id: 0,
            max_priority: 1.0,
            transitions: 0,
        }
    }

    /// The settings.
    pub fn config(&self) -> &ReplayConfig {
        &self.config
    }

    /// Bytes the memory holds for its states at full capacity (maps plus bookkeeping).
    pub fn bytes(&self) -> usize {
        self.maps.len()
            + self.slots.len() * std::mem::size_of::<Option<Slot>>()
            + self.tree.nodes.len() * 8
    }

    /// A line describing the memory's size, for start-up output.
    pub fn describe(&self, name: &str) -> String {
        format!(
            "{name}: {} states of {}² + {}² bytes, {} sampling, {}-step returns: {:.1} MB",
            self.config.capacity,
            self.overhead,
            self.object,
            if self.config.alpha > 0.0 {
                format!("prioritised (α = {})", self.config.alpha)
            } else {
                "uniform".to_string()
            },
            self.config.n_step,
            self.bytes() as f64 / 1e6
        )
    }

    /// Transitions that can be sampled.
    pub fn len(&self) -> usize {
        self.transitions
    }

    /// True when nothing can be sampled.
    pub fn is_empty(&self) -> bool {
        self.transitions == 0
    }

    /// States stored so far, overwritten ones included.
    pub fn states_pushed(&self) -> u64 {
        self.next_id
    }

    fn slot_of(&self, id: u64) -> Option<usize> {
        let k = (id % self.config.capacity as u64) as usize;
        match &self.slots[k] {
            Some(s) if s.id == id => Some(k),
            _ => None,
        }
    }

    fn priority_of(&self, raw: f64) -> f64 {
        if self.config.alpha > 0.0 {
            raw.powf(self.config.alpha)
        } else {
            1.0
        }
    }

    /// Stores a state (maps at the memory's resolution, m) and returns its id.
    pub fn push_state(&mut self, obs: &Observation) -> Result<StateId, ReplayError> {
        let (o, k) = (self.overhead, self.object);
        let got = (obs.overhead.nrows(), obs.object.nrows());
        if obs.overhead.dim() != (o, o) || obs.goal.dim() != (o, o) || obs.object.dim() != (k, k) {
            return Err(ReplayError::Shape {
                got,
                expected: (o, k),
            });
        }
        for (name, m) in [
            ("overhead", &obs.overhead),
            ("goal", &obs.goal),
            ("object", &obs.object),
        ] {
            if m.iter().any(|v| !v.is_finite()) {
                return Err(ReplayError::NonFinite(name));
            }
        }
        let (goal, goal_byte) = goal_rectangle(&obs.goal)?;
        let id = self.next_id;
        let slot = (id % self.config.capacity as u64) as usize;
        if let Some(old) = &self.slots[slot] {
            if old.action.is_some() {
                self.transitions -= 1;
            }
        }
        self.tree.set(slot, 0.0);
        let per = o * o + k * k;
        let dst = &mut self.maps[slot * per..(slot + 1) * per];
        for (d, &v) in dst
            .iter_mut()
            .zip(obs.overhead.iter().chain(obs.object.iter()))
        {
            *d = to_byte(v);
        }
        self.slots[slot] = Some(Slot {
            id,
            action: None,
            reward: 0.0,
            terminal: false,
            next: None,
            goal,
            goal_byte,
        });
        self.next_id += 1;
        Ok(id)
    }

    /// Records that from state `id` the agent took `action`, got `reward`
    /// and reached `next` (a stored state), or ended the episode
    /// (`next = None`: a terminal transition). The transition becomes
    /// sampleable with the highest priority seen so far.
    pub fn record(
        &mut self,
        id: StateId,
        action: u32,
        reward: f32,
        next: Option<StateId>,
    ) -> Result<(), ReplayError> {
        let slot = self.slot_of(id).ok_or(ReplayError::Gone(id))?;
        if let Some(n) = next {
            self.slot_of(n).ok_or(ReplayError::Gone(n))?;
        }
        let p = self.max_priority;
        let s = self.slots[slot].as_mut().ok_or(ReplayError::Gone(id))?;
        let was = s.action.is_some();
        s.action = Some(action);
        s.reward = reward;
        s.terminal = next.is_none();
        s.next = next;
        if !was {
            self.transitions += 1;
        }
        self.tree.set(slot, self.priority_of(p));
        Ok(())
    }

    /// Samples `b` transitions: stratified over the priorities (uniform
    /// when α = 0), with importance weights (N·P(i))^−β / max.
    pub fn sample(&self, b: usize, beta: f64, rng: &mut impl Rng) -> Result<Sample, ReplayError> {
        let total = self.tree.total();
        if self.transitions == 0 || total <= 0.0 {
            return Err(ReplayError::Empty);
        }
        let mut slots = Vec::with_capacity(b);
        for k in 0..b {
            let lo = total * k as f64 / b as f64;
            let hi = total * (k + 1) as f64 / b as f64;
            let mass = lo + rng.random::<f64>() * (hi - lo);
            slots.push(self.tree.find(mass.min(total * (1.0 - 1e-12))));
        }
        let weights = if self.config.alpha > 0.0 {
            let n = self.transitions as f64;
            let w: Vec<f64> = slots
                .iter()
                .map(|&s| (n * self.tree.get(s) / total).powf(-beta))
                .collect();
            let max = w.iter().copied().fold(0.0, f64::max);
            w.iter().map(|&x| (x / max) as f32).collect()
        } else {
            vec![1.0; b]
        };
        Ok(Sample { slots, weights })
    }

    /// Sets the priorities of sampled slots from their TD errors.
    pub fn update_priorities(&mut self, slots: &[usize], td_errors: &[f32]) {
        if self.config.alpha <= 0.0 {
            return;
        }
        for (&s, &e) in slots.iter().zip(td_errors) {
            if self.slots[s].as_ref().is_some_and(|x| x.action.is_some()) {
                let raw = e.abs() as f64 + self.config.priority_epsilon;
                if raw.is_finite() {
                    self.max_priority = self.max_priority.max(raw);
                    self.tree.set(s, self.priority_of(raw));
                }
            }
        }
    }

    /// The maps of the state in `slot`, in metres (overhead, goal, object).
    pub fn state(&self, slot: usize) -> Option<Observation> {
        let s = self.slots.get(slot)?.as_ref()?;
        let (o, k) = (self.overhead, self.object);
        let per = o * o + k * k;
        let bytes = &self.maps[slot * per..(slot + 1) * per];
        let overhead = Array2::from_shape_fn((o, o), |(i, j)| from_byte(bytes[i * o + j]));
        let object = Array2::from_shape_fn((k, k), |(i, j)| from_byte(bytes[o * o + i * k + j]));
        let [u0, v0, u1, v1] = s.goal.map(usize::from);
        let g = from_byte(s.goal_byte);
        let goal = Array2::from_shape_fn((o, o), |(i, j)| {
            if i >= u0 && i < u1 && j >= v0 && j < v1 {
                g
            } else {
                0.0
            }
        });
        Some(Observation {
            overhead,
            goal,
            object,
            site: crate::env::Site::THESIS,
        })
    }

    /// The n-step target pieces of the transition in `slot`: (action,
    /// return, discount of the bootstrap, slot of the bootstrap state).
    fn n_step(&self, slot: usize) -> Option<(u32, f32, f32, usize)> {
        let first = self.slots[slot].as_ref()?;
        let action = first.action?;
        let mut ret = 0.0f64;
        let mut disc = 1.0f64;
        let mut at = slot;
        for _ in 0..self.config.n_step.max(1) {
            let s = self.slots[at].as_ref()?;
            if s.action.is_none() {
                break;
            }
            ret += disc * s.reward as f64;
            disc *= self.config.gamma;
            if s.terminal {
                return Some((action, ret as f32, 0.0, at));
            }
            match s.next.and_then(|n| self.slot_of(n)) {
                Some(n) => at = n,
                None => return None,
            }
        }
        Some((action, ret as f32, disc as f32, at))
    }

    /// The minibatch of the transitions in `slots`; `demo` marks them all as
    /// demonstrations (or none). Slots that cannot be built are an error.
    pub fn batch(
        &self,
        slots: &[usize],
        demo: bool,
        device: &Device,
    ) -> candle_core::Result<Batch> {
        let mut parts = BatchParts::default();
        self.extend_parts(slots, demo, &mut parts)?;
        parts.into_batch(self.overhead, self.object, device)
    }

    /// Appends the transitions in `slots` to `parts` (for batches mixed from two memories).
    pub fn extend_parts(
        &self,
        slots: &[usize],
        demo: bool,
        parts: &mut BatchParts,
    ) -> candle_core::Result<()> {
        let put = |obs: &Observation, m: &mut Vec<f32>, n: &mut Vec<f32>| {
            m.extend(obs.overhead.iter());
            m.extend(obs.goal.iter());
            n.extend(obs.object.iter());
        };
        for &s in slots {
            let (action, ret, disc, boot) = self
                .n_step(s)
                .ok_or_else(|| candle_core::Error::Msg(format!("slot {s} holds no transition")))?;
            let (now, next) = match (self.state(s), self.state(boot)) {
                (Some(a), Some(b)) => (a, b),
                _ => return Err(candle_core::Error::Msg(format!("slot {s} lost its state"))),
            };
            put(&now, &mut parts.m, &mut parts.n);
            put(&next, &mut parts.m_next, &mut parts.n_next);
            parts.actions.push(action);
            parts.rewards.push(ret);
            parts.discounts.push(disc);
            parts.dones.push(if disc == 0.0 { 1.0 } else { 0.0 });
            parts.demo.push(if demo { 1.0 } else { 0.0 });
        }
        Ok(())
    }
}

/// A minibatch being assembled on the host.
#[derive(Default, Debug, Clone)]
pub struct BatchParts {
    m: Vec<f32>,
    n: Vec<f32>,
    m_next: Vec<f32>,
    n_next: Vec<f32>,
    actions: Vec<u32>,
    rewards: Vec<f32>,
    discounts: Vec<f32>,
    dones: Vec<f32>,
    demo: Vec<f32>,
}

impl BatchParts {
    /// The tensors, for maps of `overhead`² and `object`² px.
    pub fn into_batch(
        self,
        overhead: usize,
        object: usize,
        dev: &Device,
    ) -> candle_core::Result<Batch> {
        let b = self.actions.len();
        let any_demo = self.demo.iter().any(|&d| d > 0.0);
        Ok(Batch {
            m: Tensor::from_vec(self.m, (b, 2, overhead, overhead), dev)?,
            n: Tensor::from_vec(self.n, (b, 1, object, object), dev)?,
            actions: Tensor::from_vec(self.actions, b, dev)?,
            rewards: Tensor::from_vec(self.rewards, b, dev)?,
            dones: Tensor::from_vec(self.dones, b, dev)?,
            m_next: Tensor::from_vec(self.m_next, (b, 2, overhead, overhead), dev)?,
            n_next: Tensor::from_vec(self.n_next, (b, 1, object, object), dev)?,
            discounts: Some(Tensor::from_vec(self.discounts, b, dev)?),
            demo: if any_demo {
                Some(Tensor::from_vec(self.demo, b, dev)?)
            } else {
                None
            },
        })
    }
}

/// The goal map as its rectangle [u0, u1) × [v0, v1) and its height as a
/// byte; an all-zero map is the empty rectangle.
pub(crate) fn goal_rectangle(g: &Array2<f32>) -> Result<([u16; 4], u8), ReplayError> {
    let (r, c) = g.dim();
    let (mut u0, mut v0, mut u1, mut v1) = (r, c, 0, 0);
    let mut value = None;
    for ((i, j), &v) in g.indexed_iter() {
        if v != 0.0 {
            u0 = u0.min(i);
            v0 = v0.min(j);
            u1 = u1.max(i + 1);
            v1 = v1.max(j + 1);
            match value {
                None => value = Some(v),
                Some(x) if x != v => return Err(ReplayError::Goal),
                _ => {}
            }
        }
    }
    let Some(value) = value else {
        return Ok(([0; 4], 0));
    };
    if (u1 - u0) * (v1 - v0) != g.iter().filter(|&&v| v != 0.0).count() {
        return Err(ReplayError::Goal);
    }
    let c16 = |x: usize| u16::try_from(x).map_err(|_| ReplayError::Goal);
    Ok(([c16(u0)?, c16(v0)?, c16(u1)?, c16(v1)?], to_byte(value)))
}

/// Magic bytes at the start of a saved memory.
const MEMORY_MAGIC: &[u8; 8] = b"DSREPLY1";

impl ReplayMemory {
    /// Writes the memory to `path` (through a temporary file and a rename),
    /// tagged with `tag` (the update count of the checkpoint it goes with).
    pub fn save(&self, path: &Path, tag: u64) -> Result<(), StoreError> {
        let header = serde_json::json!({
            "config": self.config,
            "overhead": self.overhead,
            "object": self.object,
            "next_id": self.next_id,
            "max_priority": self.max_priority,
            "transitions": self.transitions,
            "tag": tag,
        })
        .to_string();
        let mut out = Vec::with_capacity(self.maps.len() + self.slots.len() * 48 + 64);
        out.extend_from_slice(MEMORY_MAGIC);
        out.extend_from_slice(&(header.len() as u64).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        out.extend_from_slice(&self.maps);
        for (k, slot) in self.slots.iter().enumerate() {
            match slot {
                None => out.push(0),
                Some(s) => {
                    out.push(1);
                    out.extend_from_slice(&s.id.to_le_bytes());
                    out.extend_from_slice(&s.action.unwrap_or(u32::MAX).to_le_bytes());
                    out.extend_from_slice(&s.reward.to_le_bytes());
                    out.push(u8::from(s.terminal));
                    out.extend_from_slice(&s.next.unwrap_or(u64::MAX).to_le_bytes());
                    for g in s.goal {
                        out.extend_from_slice(&g.to_le_bytes());
                    }
                    out.push(s.goal_byte);
                    out.extend_from_slice(&self.tree.get(k).to_le_bytes());
                }
            }
        }
        crate::rock::write_atomic(path, &out).map_err(|e| StoreError::write(path, e))
    }

    /// Reads a memory written by [`ReplayMemory::save`] and its tag. A
    /// truncated or foreign file is an error naming it.
    pub fn load(path: &Path) -> Result<(ReplayMemory, u64), StoreError> {
        let err = |m: &str| StoreError::invalid(path, m);
        let buf = std::fs::read(path).map_err(|e| StoreError::read(path, e))?;
        let mut at = 0usize;
        let mut take = |n: usize| -> Result<&[u8], StoreError> {
            let s = buf
                .get(at..at + n)
                .ok_or_else(|| err("truncated replay memory"))?;
            at += n;
            Ok(s)
        };
        if take(8)? != MEMORY_MAGIC {
            return Err(err("not a drystack replay memory"));
        }
        let hl = u64::from_le_bytes(take(8)?.try_into().map_err(|_| err("bad header"))?) as usize;
        let header: serde_json::Value =
            serde_json::from_slice(take(hl)?).map_err(|e| err(&format!("bad header: {e}")))?;
        let config: ReplayConfig = serde_json::from_value(header["config"].clone())
            .map_err(|e| err(&format!("bad settings: {e}")))?;
        let num = |k: &str| header[k].as_u64().ok_or_else(|| err(&format!("no {k}")));
        let (overhead, object) = (num("overhead")? as usize, num("object")? as usize);
        let mut mem = ReplayMemory::new(config, overhead, object);
        let maps = take(mem.maps.len())?.to_vec();
        mem.maps = maps;
        let u64_at = |b: &[u8]| u64::from_le_bytes(b.try_into().unwrap_or([0; 8]));
        for k in 0..mem.slots.len() {
            if take(1)?[0] == 0 {
                continue;
            }
            let id = u64_at(take(8)?);
            let action = u32::from_le_bytes(take(4)?.try_into().map_err(|_| err("bad slot"))?);
            let reward = f32::from_le_bytes(take(4)?.try_into().map_err(|_| err("bad slot"))?);
            let terminal = take(1)?[0] != 0;
            let next = u64_at(take(8)?);
            let mut goal = [0u16; 4];
            for g in &mut goal {
                *g = u16::from_le_bytes(take(2)?.try_into().map_err(|_| err("bad slot"))?);
            }
            let goal_byte = take(1)?[0];
            let p = f64::from_le_bytes(take(8)?.try_into().map_err(|_| err("bad slot"))?);
            mem.slots[k] = Some(Slot {
                id,
                action: (action != u32::MAX).then_some(action),
                reward,
                terminal,
                next: (next != u64::MAX).then_some(next),
                goal,
                goal_byte,
            });
            mem.tree.set(k, p);
        }
        if at != buf.len() {
            return Err(err("trailing bytes after the replay memory"));
        }
        mem.next_id = num("next_id")?;
        mem.transitions = num("transitions")? as usize;
        mem.max_priority = header["max_priority"]
            .as_f64()
            .ok_or_else(|| err("no max_priority"))?;
        Ok((mem, num("tag")?))
    }
}
