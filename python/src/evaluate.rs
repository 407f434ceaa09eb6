//! Evaluations from Python: episodes of a policy or of the planner run here
//! or in another process (a Ray task), and Table 1 made from them exactly
//! as `drystack evaluate` makes it.
//!
//! Episodes cross process boundaries as JSON text (`EpisodeSummary`'s serde
//! form, which keeps every f64 bit for bit), so that the Python side only
//! moves strings and the summaries are made and read by the library alone.

use crate::config::make_config;
use crate::{env_error, invalid, policy_error};
use drystack::plan::{
    evaluate, EpisodeSummary, EvalOptions, Evaluation, LookaheadConfig, PlanError, PolicySource,
    Report,
};
use drystack::policy::qnet::QPolicy;
use drystack::policy::{Policy, PolicyError, PolicyName};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};

/// The exception of a failed plan or evaluation: the environment's own
/// classes for its errors, `InvalidArgumentError` for the rest.
pub(crate) fn plan_error(e: &PlanError) -> PyErr {
    match e {
        PlanError::Env(inner) => env_error(inner),
        _ => invalid(drystack::report(e)),
    }
}

/// A Python scalar as JSON (bool, int, float, str or None).
fn json_of(key: &str, v: &Bound<'_, PyAny>) -> PyResult<serde_json::Value> {
    use serde_json::Value;
    if v.is_none() {
        return Ok(Value::Null);
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        let n: i64 = v.extract()?;
        return Ok(Value::from(n));
    }
    if v.is_instance_of::<PyFloat>() {
        let x: f64 = v.extract()?;
        return serde_json::Number::from_f64(x)
            .map(Value::Number)
            .ok_or_else(|| invalid(format!("planner option {key} must be finite, got {x}")));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(Value::String(v.extract()?));
    }
    Err(invalid(format!(
        "planner option {key} must be a bool, int, float, str or None"
    )))
}

/// The planner's settings: the preset of `name` ("lookahead" or
/// "lookahead-learned") with `overrides` (the fields of `LookaheadConfig`
/// by name: `candidates`, `yaws`, `depth`, `visible_rocks`, ...), checked.
pub(crate) fn planner_config(
    name: &str,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<LookaheadConfig> {
    let preset = PolicyName::parse(name)
        .ok()
        .and_then(LookaheadConfig::preset)
        .ok_or_else(|| {
            invalid(format!(
                "{name:?} is no planner (lookahead, lookahead-learned or lookahead-robust)"
            ))
        })?;
    let Some(overrides) = overrides else {
        return Ok(preset);
    };
    let mut value = serde_json::to_value(&preset).map_err(|e| invalid(e.to_string()))?;
    let fields = value
        .as_object_mut()
        .ok_or_else(|| invalid("the planner's settings are not an object".into()))?;
    // Options at their zero are left out of the JSON.
    for key in ["jitter", "noise_samples", "screen_samples", "screen_keep"] {
        fields
            .entry(key)
            .or_insert_with(|| serde_json::Value::from(0));
    }
    fields
        .entry("risk")
        .or_insert_with(|| serde_json::Value::from(0.0));
    fields.entry("noise").or_insert(serde_json::Value::Null);
    for (k, v) in overrides.iter() {
        let key: String = k
            .extract()
            .map_err(|_| invalid("planner options are named by str".into()))?;
        if !fields.contains_key(&key) {
            let mut known: Vec<&String> = fields.keys().collect();
            known.sort();
            return Err(invalid(format!(
                "unknown planner option {key:?}; the options are {known:?}"
            )));
        }
        let json = if key == "noise" && !v.is_none() {
            let n = crate::config::noise_of("planner option noise", &v)?;
            serde_json::to_value(n).map_err(|e| invalid(e.to_string()))?
        } else {
            json_of(&key, &v)?
        };
        fields.insert(key, json);
    }
    let config: LookaheadConfig =
        serde_json::from_value(value).map_err(|e| invalid(format!("planner options: {e}")))?;
    config.validate().map_err(|e| plan_error(&e))?;
    Ok(config)
}

/// The planner's settings from a dict of options, with the preset named by
/// its `policy` key ("lookahead" when it has none, or without a dict).
pub(crate) fn planner_from_dict(
    py: Python<'_>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<LookaheadConfig> {
    let Some(d) = options else {
        return planner_config("lookahead", None);
    };
    let name = d
        .get_item("policy")?
        .map(|v| v.extract::<String>())
        .transpose()?
        .unwrap_or_else(|| "lookahead".into());
    let rest = PyDict::new(py);
    for (k, v) in d.iter() {
        if k.extract::<String>().ok().as_deref() != Some("policy") {
            rest.set_item(k, v)?;
        }
    }
    planner_config(&name, Some(&rest))
}

/// Episodes `first .. first + episodes` of `policy` (episode e seeded
/// `seed + e`, as `drystack evaluate --seed seed` seeds it), run on
/// `threads` threads (None: all cores): their summaries as a JSON list.
/// `policy` is a name of `drystack evaluate --policy`; a planner's takes
/// `planner`, its options.
#[pyfunction]
#[pyo3(signature = (policy, *, episodes, first=0, seed=1, rocks=None, physics="exact",
                    threads=None, planner=None, placement_noise=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn evaluate_episodes(
    py: Python<'_>,
    policy: &str,
    episodes: usize,
    first: usize,
    seed: u64,
    rocks: Option<&Bound<'_, PyAny>>,
    physics: &str,
    threads: Option<usize>,
    planner: Option<&Bound<'_, PyDict>>,
    placement_noise: Option<&Bound<'_, PyAny>>,
) -> PyResult<String> {
    if episodes == 0 {
        return Err(invalid("episodes must be at least 1".into()));
    }
    let options = PyDict::new(py);
    options.set_item("physics", physics)?;
    options.set_item("rocks", rocks)?;
    options.set_item("placement_noise", placement_noise)?;
    let config = make_config(Some(&options))?;
    let name = PolicyName::parse(policy).map_err(|e| policy_error(&e))?;
    // The network is loaded once and its weights shared by the episodes.
    let network = match name {
        PolicyName::Learned | PolicyName::LookaheadLearned => {
            Some(QPolicy::learned().map_err(|e| invalid(drystack::report(&e)))?)
        }
        _ => None,
    };
    let make = |s: u64| -> Result<Box<dyn Policy>, PolicyError> {
        match &network {
            Some(q) => Ok(Box::new(q.clone())),
            None => name.make(s),
        }
    };
    let source = match LookaheadConfig::preset(name) {
        Some(_) => {
            let cfg = planner_config(policy, planner)?;
            match network.clone() {
                Some(q) => PolicySource::NetworkPlanner {
                    name: policy.to_string(),
                    config: cfg,
                    network: Box::new(q),
                    value_network: None,
                },
                None => PolicySource::Planner {
                    name: policy.to_string(),
                    config: cfg,
                },
            }
        }
        None => {
            if planner.is_some() {
                return Err(invalid(format!(
                        "planner options are for lookahead, lookahead-learned and lookahead-robust, not {policy:?}"
                    ),
                ));
            }
            PolicySource::Policy {
                name: policy.to_string(),
                make: &make,
            }
        }
    };
    let opts = EvalOptions {
        episodes,
        seed: seed.wrapping_add(first as u64),
        threads,
    };
    let ran = py.allow_threads(|| evaluate(&config, &source, opts, &()));
    let mut evaluation = ran.map_err(|e| plan_error(&e))?;
    for e in &mut evaluation.episodes {
        e.index += first;
    }
    serde_json::to_string(&evaluation.episodes).map_err(|e| invalid(e.to_string()))
}

/// The report of `policy` over the episodes (JSON lists from
/// [`evaluate_episodes`], in any order and split in any way): Table 1's row
/// and the timings, as JSON (`drystack evaluate --json`'s fields).
/// `planner` names the planner's settings when the episodes are a planner's
/// (for its prediction errors); `wall_s` is the evaluation's wall time.
#[pyfunction]
#[pyo3(signature = (policy, episodes, wall_s, planner=None))]
pub(crate) fn evaluation_report(
    py: Python<'_>,
    policy: &str,
    episodes: Vec<String>,
    wall_s: f64,
    planner: Option<&Bound<'_, PyDict>>,
) -> PyResult<String> {
    let mut all: Vec<EpisodeSummary> = Vec::new();
    for part in &episodes {
        let mut some: Vec<EpisodeSummary> = serde_json::from_str(part)
            .map_err(|e| invalid(format!("not episodes from evaluate_episodes: {e}")))?;
        all.append(&mut some);
    }
    if all.is_empty() {
        return Err(invalid("a report needs at least one episode".into()));
    }
    all.sort_by_key(|e| e.index);
    if let Some(w) = all.windows(2).find(|w| w[0].index == w[1].index) {
        return Err(invalid(format!("episode {} is given twice", w[0].index)));
    }
    let planner = planner
        .map(|d| planner_from_dict(py, Some(d)))
        .transpose()?;
    let evaluation = Evaluation {
        policy: policy.to_string(),
        planner,
        episodes: all,
        wall_s,
    };
    serde_json::to_string(&evaluation.report()).map_err(|e| invalid(e.to_string()))
}

/// Table 1 of reports (JSON from [`evaluation_report`]), as `drystack
/// evaluate` prints it.
#[pyfunction]
pub(crate) fn evaluation_table(reports: Vec<String>) -> PyResult<String> {
    let parsed: Result<Vec<Report>, _> = reports.iter().map(|r| serde_json::from_str(r)).collect();
    Ok(drystack::plan::evaluate::table(
        &parsed.map_err(|e| invalid(format!("not a report: {e}")))?,
    ))
}

/// For the benchmark of the Python step's cost (`python/bench/bench_python.py`):
/// the wall time, s, of the Rust `StackEnv::step` alone over `actions` (flat),
/// from a reset with `seed`, resetting again with `seed + 1, …` after each
/// episode's end, in an environment of `physics`.
#[pyfunction]
#[pyo3(signature = (actions, seed, physics="exact"))]
pub(crate) fn rust_step_seconds(
    py: Python<'_>,
    actions: Vec<usize>,
    seed: u64,
    physics: &str,
) -> PyResult<f64> {
    let options = PyDict::new(py);
    options.set_item("physics", physics)?;
    let config = make_config(Some(&options))?;
    let mut env = drystack::env::StackEnv::new(config).map_err(|e| env_error(&e))?;
    py.allow_threads(|| {
        let mut next = seed;
        env.reset(Some(next))?;
        let mut total = 0.0;
        for a in actions {
            let t0 = std::time::Instant::now();
            let step = env.step(drystack::env::Action::Flat(a))?;
            total += t0.elapsed().as_secs_f64();
            if step.terminated || step.truncated {
                next += 1;
                env.reset(Some(next))?;
            }
        }
        Ok(total)
    })
    .map_err(|e: drystack::env::EnvError| env_error(&e))
}
