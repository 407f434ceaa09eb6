//! One episode's labels as a file: the states a rollout visited, each with
//! the teacher's choice and every candidate it simulated.
//!
//! Layout (little-endian): the magic `DSLABEL1`, the format version (u32),
//! a JSON header's length (u64) and the header ([`ShardHeader`]), the states
//! one after another, and an FNV-1a 64 hash (u64) of every byte before it.
//! A state: its overhead and object maps as bytes (the replay memory's
//! quantisation, [`super::super::replay::BYTE_STEP`] m per byte), its goal
//! rectangle (4 × u16) and height byte, then the step t (u16), the teacher's
//! choice (u16, an index into the candidates), the step taken (yaw f32 rad,
//! flat action u32), IoU_t and AD_t after it (2 × f32), and the candidates
//! (u16 count; each: yaw index u8, flat action u32, IoU_t, AD_t, score as
//! f32, NaN where the simulation blew up).

use crate::env::observe::{ACTION_SIDE, OBJECT_PIXELS, OVERHEAD_PIXELS};
use crate::env::Observation;
use crate::learn::replay::{from_byte, goal_rectangle, to_byte};
use crate::learn::StoreError;
use ndarray::Array2;
use std::path::Path;

/// Magic bytes at the start of a label shard.
pub const SHARD_MAGIC: &[u8; 8] = b"DSLABEL1";
/// The shard format's version; a file of another version is refused.
pub const SHARD_VERSION: u32 = 1;

/// What a shard says about how it was made. `settings` is the labelling
/// run's settings as JSON ([`super::LabelSettings`]), compared whole when a
/// run resumes, so that a folder never mixes labels of different settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ShardHeader {
    /// The episode's index in its run.
    pub episode: u64,
    /// The environment's seed for the episode.
    pub seed: u64,
    /// States in the shard.
    pub states: usize,
    /// The run's settings.
    pub settings: serde_json::Value,
}

/// A candidate placement the teacher simulated, and its outcome.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabeledCandidate {
    /// Its yaw: index k of the teacher's n yaws (yaw = 2πk / n).
    pub yaw_index: u8,
    /// Its flat action (i · 97 + j).
    pub action: u32,
    /// IoU_t the simulation predicts after the step (NaN: it blew up).
    pub iou: f32,
    /// AD_t likewise.
    pub ad: f32,
    /// The teacher's score of the outcome (NaN: it blew up).
    pub score: f32,
}

/// One visited state with its labels.
#[derive(Clone, Debug, PartialEq)]
pub struct LabeledState {
    /// The overhead map as bytes (128 × 128).
    pub overhead: Vec<u8>,
    /// The object map as bytes (32 × 32), at yaw 0.
    pub object: Vec<u8>,
    /// The goal rectangle [u0, v0, u1, v1) in overhead pixels.
    pub goal: [u16; 4],
    /// The goal's height as a byte.
    pub goal_byte: u8,
    /// The episode step (rocks placed before this state).
    pub t: u16,
    /// Index of the teacher's choice in `candidates`.
    pub teacher: u16,
    /// The yaw of the step the rollout took from here, rad.
    pub taken_yaw: f32,
    /// Its flat action.
    pub taken_action: u32,
    /// IoU_t after the step taken.
    pub iou_after: f32,
    /// AD_t after the step taken.
    pub ad_after: f32,
    /// Every candidate the teacher simulated, in its order.
    pub candidates: Vec<LabeledCandidate>,
}

/// Why a state cannot be stored in a shard.
#[derive(Debug, thiserror::Error)]
pub enum LabelError {
    /// The observation's maps are not the environment's sizes.
    #[error("a labelled state has the environment's maps (128 × 128 and 32 × 32)")]
    Shape,
    /// The goal map is not one rectangle of one height.
    #[error("the goal map is not a single rectangle of one height")]
    Goal,
    /// More candidates or steps than the format's fields hold.
    #[error("{0} does not fit the label format")]
    TooMany(&'static str),
}

impl LabeledState {
    /// The state's maps (m) and labels; the maps are stored as bytes.
    pub fn new(
        obs: &Observation,
        t: usize,
        teacher: usize,
        taken: (f64, usize),
        after: (f64, f64),
        candidates: Vec<LabeledCandidate>,
    ) -> Result<LabeledState, LabelError> {
        let (o, k) = (OVERHEAD_PIXELS, OBJECT_PIXELS);
        if obs.overhead.dim() != (o, o) || obs.goal.dim() != (o, o) || obs.object.dim() != (k, k) {
            return Err(LabelError::Shape);
        }
        let (goal, goal_byte) = goal_rectangle(&obs.goal).map_err(|_| LabelError::Goal)?;
        let small = |x: usize, what| u16::try_from(x).map_err(|_| LabelError::TooMany(what));
        small(candidates.len(), "the candidate count")?;
        Ok(LabeledState {
            overhead: obs.overhead.iter().map(|&v| to_byte(v)).collect(),
            object: obs.object.iter().map(|&v| to_byte(v)).collect(),
            goal,
            goal_byte,
            t: small(t, "the step")?,
            teacher: small(teacher, "the teacher's index")?,
            taken_yaw: taken.0 as f32,
            taken_action: taken.1 as u32,
            iou_after: after.0 as f32,
            ad_after: after.1 as f32,
            candidates,
        })
    }

    /// The state's maps in metres (as the replay memory returns them).
    pub fn observation(&self) -> Observation {
        let (o, k) = (OVERHEAD_PIXELS, OBJECT_PIXELS);
        let [u0, v0, u1, v1] = self.goal.map(usize::from);
        let g = from_byte(self.goal_byte);
        Observation {
            overhead: Array2::from_shape_fn((o, o), |(i, j)| from_byte(self.overhead[i * o + j])),
            goal: Array2::from_shape_fn((o, o), |(i, j)| {
                if (u0..u1).contains(&i) && (v0..v1).contains(&j) {
                    g
                } else {
                    0.0
                }
            }),
            object: Array2::from_shape_fn((k, k), |(i, j)| from_byte(self.object[i * k + j])),
            site: crate::env::Site::THESIS,
        }
    }

    /// The teacher's choice.
    pub fn chosen(&self) -> &LabeledCandidate {
        &self.candidates[self.teacher as usize]
    }
}

/// A shard: its header and states.
#[derive(Clone, Debug, PartialEq)]
pub struct Shard {
    /// How it was made.
    pub header: ShardHeader,
    /// The states, in episode order.
    pub states: Vec<LabeledState>,
}

/// FNV-1a, 64 bits: a checksum that catches a flipped or missing byte.
pub(super) fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

impl Shard {
    /// The shard's bytes (see the module docs).
    pub fn to_bytes(&self) -> Vec<u8> {
        let header = serde_json::to_vec(&self.header).unwrap_or_else(|_| unreachable!("JSON"));
        let per = OVERHEAD_PIXELS * OVERHEAD_PIXELS + OBJECT_PIXELS * OBJECT_PIXELS + 64;
        let mut out = Vec::with_capacity(24 + header.len() + self.states.len() * per);
        out.extend_from_slice(SHARD_MAGIC);
        out.extend_from_slice(&SHARD_VERSION.to_le_bytes());
        out.extend_from_slice(&(header.len() as u64).to_le_bytes());
        out.extend_from_slice(&header);
        for s in &self.states {
            out.extend_from_slice(&s.overhead);
            out.extend_from_slice(&s.object);
            for g in s.goal {
                out.extend_from_slice(&g.to_le_bytes());
            }
            out.push(s.goal_byte);
            out.extend_from_slice(&s.t.to_le_bytes());
            out.extend_from_slice(&s.teacher.to_le_bytes());
            out.extend_from_slice(&s.taken_yaw.to_le_bytes());
            out.extend_from_slice(&s.taken_action.to_le_bytes());
            out.extend_from_slice(&s.iou_after.to_le_bytes());
            out.extend_from_slice(&s.ad_after.to_le_bytes());
            out.extend_from_slice(&(s.candidates.len() as u16).to_le_bytes());
            for c in &s.candidates {
                out.push(c.yaw_index);
                out.extend_from_slice(&c.action.to_le_bytes());
                out.extend_from_slice(&c.iou.to_le_bytes());
                out.extend_from_slice(&c.ad.to_le_bytes());
                out.extend_from_slice(&c.score.to_le_bytes());
            }
        }
        let hash = fnv1a(&out);
        out.extend_from_slice(&hash.to_le_bytes());
        out
    }

    /// Writes the shard to `path` through a temporary file and a rename,
    /// so that a killed run leaves either the whole shard or none.
    pub fn write(&self, path: &Path) -> Result<(), StoreError> {
        crate::rock::write_atomic(path, &self.to_bytes()).map_err(|e| StoreError::write(path, e))
    }

    /// Reads a shard written by [`Shard::write`]. A truncated, corrupt
    /// (checksum), foreign or other-version file is an error naming it.
    pub fn read(path: &Path) -> Result<Shard, StoreError> {
        let buf = std::fs::read(path).map_err(|e| StoreError::read(path, e))?;
        Shard::from_bytes(path, &buf)
    }

    /// [`Shard::read`] of bytes already read from `path`.
    pub fn from_bytes(path: &Path, buf: &[u8]) -> Result<Shard, StoreError> {
        Shard::parse(buf).map_err(|problem| StoreError::invalid(path, problem))
    }

    /// [`Shard::read`] from bytes; the error says what is wrong.
    fn parse(buf: &[u8]) -> Result<Shard, ShardFormatError> {
        if buf.len() < 28 || &buf[..8] != SHARD_MAGIC {
            return Err(ShardFormatError::Foreign);
        }
        let (body, tail) = buf.split_at(buf.len() - 8);
        let version = u32::from_le_bytes(body[8..12].try_into().unwrap_or([0; 4]));
        if version != SHARD_VERSION {
            return Err(ShardFormatError::Version(version));
        }
        if fnv1a(body).to_le_bytes() != tail {
            return Err(ShardFormatError::Checksum);
        }
        let mut r = Reader { buf: body, at: 12 };
        let hl = r.u64()? as usize;
        let header: ShardHeader =
            serde_json::from_slice(r.take(hl)?).map_err(ShardFormatError::Header)?;
        let (o, k) = (OVERHEAD_PIXELS, OBJECT_PIXELS);
        let mut states = Vec::with_capacity(header.states.min(1 << 16));
        for _ in 0..header.states {
            let overhead = r.take(o * o)?.to_vec();
            let object = r.take(k * k)?.to_vec();
            let goal = [r.u16()?, r.u16()?, r.u16()?, r.u16()?];
            let goal_byte = r.take(1)?[0];
            let (t, teacher) = (r.u16()?, r.u16()?);
            let (taken_yaw, taken_action) = (r.f32()?, r.u32()?);
            let (iou_after, ad_after) = (r.f32()?, r.f32()?);
            let n = r.u16()? as usize;
            let mut candidates = Vec::with_capacity(n);
            for _ in 0..n {
                candidates.push(LabeledCandidate {
                    yaw_index: r.take(1)?[0],
                    action: r.u32()?,
                    iou: r.f32()?,
                    ad: r.f32()?,
                    score: r.f32()?,
                });
            }
            let bad_action = |a: u32| a as usize >= ACTION_SIDE * ACTION_SIDE;
            if teacher as usize >= n
                || bad_action(taken_action)
                || candidates.iter().any(|c| bad_action(c.action))
                || goal[0] > goal[2]
                || goal[1] > goal[3]
                || goal[2] as usize > o
                || goal[3] as usize > o
            {
                return Err(ShardFormatError::Inconsistent(states.len()));
            }
            states.push(LabeledState {
                overhead,
                object,
                goal,
                goal_byte,
                t,
                teacher,
                taken_yaw,
                taken_action,
                iou_after,
                ad_after,
                candidates,
            });
        }
        if r.at != body.len() {
            return Err(ShardFormatError::Trailing);
        }
        Ok(Shard { header, states })
    }
}

/// What is wrong with a shard's bytes (reported with the file's name as
/// [`StoreError::Invalid`]).
#[derive(Debug, thiserror::Error)]
enum ShardFormatError {
    #[error("not a drystack label shard")]
    Foreign,
    #[error("label shard format {0}, this build reads format {SHARD_VERSION}")]
    Version(u32),
    #[error("checksum mismatch: the shard is corrupt or truncated")]
    Checksum,
    #[error("bad header: {0}")]
    Header(serde_json::Error),
    #[error("state {0} is inconsistent")]
    Inconsistent(usize),
    #[error("trailing bytes after the last state")]
    Trailing,
    #[error("truncated label shard")]
    Truncated,
}

/// Reads little-endian fields off a byte slice.
struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], ShardFormatError> {
        let s = self
            .buf
            .get(self.at..self.at + n)
            .ok_or(ShardFormatError::Truncated)?;
        self.at += n;
        Ok(s)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], ShardFormatError> {
        let s = self.take(N)?;
        Ok(s.try_into().unwrap_or([0; N]))
    }

    fn u16(&mut self) -> Result<u16, ShardFormatError> {
        Ok(u16::from_le_bytes(self.array()?))
    }

    fn u32(&mut self) -> Result<u32, ShardFormatError> {
        Ok(u32::from_le_bytes(self.array()?))
    }

    fn u64(&mut self) -> Result<u64, ShardFormatError> {
        Ok(u64::from_le_bytes(self.array()?))
    }

    fn f32(&mut self) -> Result<f32, ShardFormatError> {
        Ok(f32::from_le_bytes(self.array()?))
    }
}
