//! The look-ahead planner on a Python environment: `drystack.Planner`.

use crate::evaluate::{plan_error, planner_config};
use crate::scene::pose_dict;
use crate::{invalid, step_tuple, Env};
use drystack::plan::{Lookahead, Plan};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// The physics-checked planner (`drystack evaluate --policy lookahead`):
/// each decision simulates its proposals on copies of the environment and
/// takes the best outcome. `policy` is "lookahead", "lookahead-learned"
/// (the shipped network proposing) or "lookahead-robust" (each proposal
/// over sampled placement errors); `options` are the fields of the Rust
/// `LookaheadConfig` (`candidates`, `yaws`, `depth`, `visible_rocks`,
/// `choose_rock`, the score's weights, `physics`, `jitter`,
/// `noise_samples`, `noise` as `(position m, yaw rad[, tilt rad])`, `risk`,
/// `screen_samples`, `screen_keep`). `seed` draws
/// the stand-in rocks of a look-ahead; `drystack evaluate` seeds episode e's
/// planner with its seed `seed + e`.
#[pyclass(module = "drystack._drystack", frozen)]
pub(crate) struct Planner {
    inner: Lookahead,
    policy: String,
}

/// A plan as a dict: where, at what yaw, the predicted outcome and every
/// candidate simulated.
fn plan_dict<'py>(py: Python<'py>, env: &Env, plan: &Plan) -> PyResult<Bound<'py, PyDict>> {
    let site = env.env.site();
    let flat = |a: drystack::env::Action| a.pixel().map(|(i, j)| site.flat(i, j));
    let d = PyDict::new(py);
    d.set_item("rock", plan.rock)?;
    d.set_item("action", flat(plan.action))?;
    d.set_item("yaw", plan.yaw)?;
    d.set_item("score", plan.score)?;
    d.set_item("proposals", plan.proposals)?;
    d.set_item("spread", plan.spread.map(|p| (p.mean, p.std, p.samples)))?;
    match &plan.prediction {
        Some(p) => {
            d.set_item("predicted_rest", pose_dict(py, &p.rest)?)?;
            d.set_item("predicted_iou", p.iou)?;
            d.set_item("predicted_ad", p.ad)?;
        }
        None => d.set_item("predicted_rest", py.None())?,
    }
    let candidates = PyList::empty(py);
    for c in &plan.candidates {
        let cd = PyDict::new(py);
        cd.set_item("rock", c.rock)?;
        cd.set_item("action", flat(c.action))?;
        cd.set_item("yaw", c.yaw)?;
        cd.set_item("yaw_index", c.yaw_index)?;
        cd.set_item("score", c.score)?;
        cd.set_item("predicted_iou", c.prediction.map(|p| p.iou))?;
        cd.set_item("predicted_ad", c.prediction.map(|p| p.ad))?;
        candidates.append(cd)?;
    }
    d.set_item("candidates", candidates)?;
    Ok(d)
}

#[pymethods]
impl Planner {
    #[new]
    #[pyo3(signature = (policy="lookahead", *, seed=0, **options))]
    fn new(policy: &str, seed: u64, options: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let config = planner_config(policy, options)?;
        let inner = Lookahead::new(config, seed).map_err(|e| plan_error(&e))?;
        Ok(Planner {
            inner,
            policy: policy.to_string(),
        })
    }

    /// Where to place the environment's next rock: a dict with `rock` (its
    /// place in the queue), `action` (flat), `yaw` (rad), `score`,
    /// `proposals`, `spread` (a robust plan's (mean, std, samples) of its
    /// sampled scores, or None), `predicted_rest`, `predicted_iou`, `predicted_ad` and
    /// `candidates` (each simulated proposal and its outcome). The
    /// environment is left as it is; the GIL is released while the planner
    /// simulates (on all cores).
    fn plan<'py>(
        &self,
        py: Python<'py>,
        mut env: PyRefMut<'py, Env>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let planner = &self.inner;
        let core = &mut env.env;
        let plan = py
            // Moved in as &mut: StackEnv is Send, not Sync.
            .allow_threads(move || planner.plan(core))
            .map_err(|e| plan_error(&e))?;
        plan_dict(py, &env, &plan)
    }

    /// Plans and takes the step: `(observation, reward, terminated,
    /// truncated, info, plan)`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        mut env: PyRefMut<'py, Env>,
    ) -> PyResult<(
        Bound<'py, PyDict>,
        f64,
        bool,
        bool,
        Bound<'py, PyDict>,
        Bound<'py, PyDict>,
    )> {
        let planner = &self.inner;
        let core = &mut env.env;
        let (plan, step) = py
            .allow_threads(|| planner.plan_and_step(core))
            .map_err(|e| plan_error(&e))?;
        let plan = plan_dict(py, &env, &plan)?;
        let (obs, reward, terminated, truncated, info) = step_tuple(py, step)?;
        Ok((obs, reward, terminated, truncated, info, plan))
    }

    /// The planner's settings, as a dict of the options.
    #[getter]
    fn options<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text =
            serde_json::to_string(self.inner.config()).map_err(|e| invalid(e.to_string()))?;
        py.import("json")?.call_method1("loads", (text,))
    }

    /// "lookahead", "lookahead-learned" or "lookahead-robust".
    #[getter]
    fn policy(&self) -> &str {
        &self.policy
    }
}
