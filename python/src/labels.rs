//! The teacher's labels from Python: one episode's shard made anywhere (a
//! Ray task), and the folder that `drystack label` writes and the trainer
//! reads, which the shards join one by one.

use crate::evaluate::planner_from_dict;
use crate::invalid;
use drystack::bullet::PhysicsMode;
use drystack::learn::labels::{self, LabelRunError, LabelSettings, MakeRollout};
use drystack::policy::qnet::QPolicy;
use drystack::policy::{Policy, PolicyError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

/// The rollout description `drystack label --rollout learned` writes.
const LEARNED_ROLLOUT: &str = "learned (shipped)";

fn label_error(e: &LabelRunError) -> PyErr {
    invalid(drystack::report(e))
}

fn settings_of(json: &str) -> PyResult<LabelSettings> {
    serde_json::from_str(json).map_err(|e| invalid(format!("not label settings: {e}")))
}

/// A labelling run's settings as JSON, as `drystack label` makes them from
/// the same options: `rollout` is "teacher" (the planner takes every step)
/// or "learned" (the shipped network does, but for `teacher_share` of the
/// steps); `planner` holds the teacher's options (and `policy`).
#[pyfunction]
#[pyo3(signature = (*, seed=1_000_000, rocks="train", episode_length=30, physics="exact",
                    planner=None, rollout="teacher", teacher_share=0.0))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn label_settings(
    py: Python<'_>,
    seed: u64,
    rocks: &str,
    episode_length: usize,
    physics: &str,
    planner: Option<&Bound<'_, PyDict>>,
    rollout: &str,
    teacher_share: f64,
) -> PyResult<String> {
    let physics: PhysicsMode = physics
        .parse()
        .map_err(|e: drystack::bullet::UnknownMode| invalid(e.to_string()))?;
    let (rollout, teacher_share) = match rollout {
        "teacher" => ("teacher", 1.0),
        "learned" => (LEARNED_ROLLOUT, teacher_share),
        other => {
            return Err(invalid(format!(
                "rollout must be \"teacher\" or \"learned\", got {other:?}"
            )))
        }
    };
    if episode_length == 0 {
        return Err(invalid("episode_length must be at least 1".into()));
    }
    if !(0.0..=1.0).contains(&teacher_share) {
        return Err(invalid(format!(
            "teacher_share must be in [0, 1], got {teacher_share}"
        )));
    }
    let settings = LabelSettings {
        rocks: rocks.to_string(),
        episode_length,
        physics,
        planner: planner_from_dict(py, planner)?,
        teacher_network: None,
        placement_noise: None,
        rollout: rollout.to_string(),
        teacher_share,
        seed,
    };
    serde_json::to_string(&settings).map_err(|e| invalid(e.to_string()))
}

/// Episode `episode` of `settings` (JSON from [`label_settings`]) labelled
/// by the teacher on an environment of its own: the shard's bytes, for
/// [`LabelFolder::add`]. The teacher's simulations run on `threads` threads
/// (None: all cores; a shard does not depend on it), the GIL released.
#[pyfunction]
#[pyo3(signature = (settings, episode, threads=None))]
pub(crate) fn label_episode<'py>(
    py: Python<'py>,
    settings: &str,
    episode: usize,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyBytes>> {
    if threads == Some(0) {
        return Err(invalid("threads must be at least 1".into()));
    }
    let s = settings_of(settings)?;
    let learned = match s.rollout.as_str() {
        "teacher" => None,
        LEARNED_ROLLOUT => Some(QPolicy::learned().map_err(|e| invalid(drystack::report(&e)))?),
        other => {
            return Err(invalid(format!(
                "the rollout {other:?} is labelled by `drystack label`, not from Python"
            )))
        }
    };
    let make = |_seed: u64| -> Result<Box<dyn Policy>, PolicyError> {
        match &learned {
            Some(q) => Ok(Box::new(q.clone())),
            None => Err(PolicyError::Unknown("teacher".into())),
        }
    };
    let rollout: Option<&MakeRollout<'_>> = learned.as_ref().map(|_| &make as &MakeRollout<'_>);
    let run = || labels::label_one(&s, episode, rollout, None);
    let shard = py
        .allow_threads(|| match threads {
            None => run(),
            Some(n) => rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(LabelRunError::from)
                .and_then(|pool| pool.install(run)),
        })
        .map_err(|e| label_error(&e))?;
    Ok(PyBytes::new(py, &shard.to_bytes()))
}

/// A labelling run's folder (`drystack label --out`): the shards already
/// there are checked (whole, and made with these settings), and shards
/// join it one by one, each written atomically and the manifest after it.
#[pyclass(module = "drystack._drystack", unsendable)]
pub(crate) struct LabelFolder {
    inner: labels::LabelFolder,
}

#[pymethods]
impl LabelFolder {
    /// Opens (creating) `path` for episodes `0..episodes` of `settings`.
    #[new]
    fn new(path: std::path::PathBuf, settings: &str, episodes: usize) -> PyResult<Self> {
        let s = settings_of(settings)?;
        let inner = labels::LabelFolder::open(&path, &s, episodes).map_err(|e| label_error(&e))?;
        Ok(LabelFolder { inner })
    }

    /// The episodes without a shard yet, in order.
    fn todo(&self) -> Vec<usize> {
        self.inner.todo().to_vec()
    }

    /// Adds a shard's bytes (from [`label_episode`]): a dict with its
    /// `episode`, `seed` and `states`. Bytes that are no shard, or a shard
    /// of other settings, are refused and change nothing.
    fn add<'py>(&mut self, py: Python<'py>, shard: &[u8]) -> PyResult<Bound<'py, PyDict>> {
        let header = self.inner.add(shard).map_err(|e| label_error(&e))?;
        let d = PyDict::new(py);
        d.set_item("episode", header.episode)?;
        d.set_item("seed", header.seed)?;
        d.set_item("states", header.states)?;
        Ok(d)
    }

    /// States in the folder's shards.
    #[getter]
    fn states(&self) -> usize {
        self.inner.states()
    }
}
