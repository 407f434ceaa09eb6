//! `drystack._drystack`: the Rust core of the Python package. The
//! Gymnasium classes and the exception hierarchy live in Python
//! (`python/drystack/`); this module holds the environment and raises the
//! library's errors as those exceptions.

use drystack::bullet::PhysicsMode;
use drystack::env::{Action, EnvConfig, EnvError, Info, Observation, RewardMetric, StackEnv};
use drystack::rock::RockSet;
use numpy::{PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Raises `drystack.errors.<class>(message)`: the typed hierarchy is
/// Python's, so that it can subclass both `drystack.Error` and `ValueError`.
fn raise(py: Python<'_>, class: &str, message: String) -> PyErr {
    let made = py
        .import("drystack.errors")
        .and_then(|m| m.getattr(class))
        .and_then(|c| c.call1((message.clone(),)));
    match made {
        Ok(e) => PyErr::from_value(e),
        // The package is broken if its errors module is missing; say so.
        Err(e) => e,
    }
}

/// The exception class of an environment error.
fn env_error(py: Python<'_>, e: &EnvError) -> PyErr {
    let class = match e {
        EnvError::InEnv(_, inner) => return env_error(py, inner),
        EnvError::Action(_) | EnvError::Choice { .. } => "OutOfRangeError",
        EnvError::EpisodeOver | EnvError::Pending => "StateError",
        EnvError::Rock(_) | EnvError::Physics(_) => "PhysicsError",
        _ => "InvalidArgumentError",
    };
    raise(py, class, drystack::report(e))
}

fn invalid(py: Python<'_>, message: String) -> PyErr {
    raise(py, "InvalidArgumentError", message)
}

/// The maps as float32 numpy arrays (m), moved out of Rust without a copy.
fn observation<'py>(py: Python<'py>, o: Observation) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("overhead", PyArray2::from_owned_array(py, o.overhead))?;
    d.set_item("goal", PyArray2::from_owned_array(py, o.goal))?;
    d.set_item("object", PyArray2::from_owned_array(py, o.object))?;
    Ok(d)
}

fn info<'py>(py: Python<'py>, i: &Info) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", i.t)?;
    d.set_item("iou", i.iou)?;
    d.set_item("ad", i.ad)?;
    d.set_item("diou", i.diou)?;
    d.set_item("rocks_outside", i.rocks_outside)?;
    d.set_item("rocks_in_goal", i.rocks_in_goal)?;
    if let Some(why) = &i.truncation {
        d.set_item("truncation", why)?;
    }
    Ok(d)
}

/// The stacking environment (the thesis's, PyBullet-exact by default).
/// One per thread; `step` releases the GIL while it simulates.
#[pyclass(module = "drystack._drystack", unsendable)]
struct Env {
    env: StackEnv,
    episode_length: usize,
}

#[pymethods]
impl Env {
    /// Every option has the thesis's evaluation value by default.
    #[new]
    #[pyo3(signature = (*, episode_length=30, goal_ratio=0.25, reward="iou", reward_scale=1.0,
                        physics="exact", rocks="test", reference_heights=true,
                        place_time_limit=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        episode_length: usize,
        goal_ratio: f64,
        reward: &str,
        reward_scale: f64,
        physics: &str,
        rocks: &str,
        reference_heights: bool,
        place_time_limit: Option<f64>,
    ) -> PyResult<Self> {
        if episode_length == 0 {
            return Err(invalid(py, "episode_length must be at least 1".into()));
        }
        if !(goal_ratio.is_finite() && goal_ratio > 0.0 && goal_ratio <= 1.0) {
            return Err(invalid(
                py,
                format!("goal_ratio must be in (0, 1], got {goal_ratio}"),
            ));
        }
        if !reward_scale.is_finite() {
            return Err(invalid(
                py,
                format!("reward_scale must be finite, got {reward_scale}"),
            ));
        }
        let reward_metric = match reward {
            "iou" => RewardMetric::Iou,
            "or" => RewardMetric::Or,
            "diou" => RewardMetric::Diou,
            "dor" => RewardMetric::Dor,
            other => {
                return Err(invalid(
                    py,
                    format!("reward must be iou, or, diou or dor, got {other:?}"),
                ))
            }
        };
        let mode: PhysicsMode = physics
            .parse()
            .map_err(|e: drystack::bullet::UnknownMode| invalid(py, e.to_string()))?;
        let rocks = match rocks {
            "test" => RockSet::standard().test(),
            "train" => RockSet::standard().train(),
            "all" => RockSet::standard(),
            other => {
                return Err(invalid(
                    py,
                    format!("rocks must be test, train or all, got {other:?}"),
                ))
            }
        };
        let mut config = EnvConfig {
            episode_length,
            goal_ratio,
            reward_metric,
            reward_scale,
            rocks,
            physics: mode.settings(),
            reference_heights,
            ..EnvConfig::default()
        };
        if let Some(limit) = place_time_limit {
            if !(limit.is_finite() && limit > 0.0) {
                return Err(invalid(
                    py,
                    format!("place_time_limit must be > 0 s, got {limit}"),
                ));
            }
            config.place.max_time = limit;
        }
        let env = StackEnv::new(config).map_err(|e| env_error(py, &e))?;
        Ok(Env {
            env,
            episode_length,
        })
    }

    /// Starts an episode: `(observation, info)`. `seed` draws the goal and
    /// the rocks (None: the environment's own stream goes on).
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        let env = &mut self.env;
        let (obs, i) = py
            .allow_threads(|| env.reset(seed))
            .map_err(|e| env_error(py, &e))?;
        Ok((observation(py, obs)?, info(py, &i)?))
    }

    /// Places the next rock at flat action `action` (i · 97 + j), turned by
    /// `yaw` (rad): `(observation, reward, terminated, truncated, info)`.
    /// The GIL is released while the placement is simulated.
    #[pyo3(signature = (action, yaw=0.0))]
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: i64,
        yaw: f64,
    ) -> PyResult<(Bound<'py, PyDict>, f64, bool, bool, Bound<'py, PyDict>)> {
        let count = self.env.site().actions();
        if action < 0 || action as u64 >= count as u64 {
            return Err(raise(
                py,
                "OutOfRangeError",
                format!("action {action} is outside 0..{count}"),
            ));
        }
        if !yaw.is_finite() {
            return Err(invalid(py, format!("yaw must be finite, got {yaw}")));
        }
        let env = &mut self.env;
        let a = Action::Flat(action as usize);
        let step = py
            .allow_threads(|| {
                if yaw == 0.0 {
                    env.step(a)
                } else {
                    env.step_with_yaw(a, yaw)
                }
            })
            .map_err(|e| env_error(py, &e))?;
        Ok((
            observation(py, step.observation)?,
            step.reward,
            step.terminated,
            step.truncated,
            info(py, &step.info)?,
        ))
    }

    /// The current maps, as `reset` and `step` return them.
    fn observation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let obs = self.env.observation().map_err(|e| env_error(py, &e))?;
        observation(py, obs)
    }

    /// The scene seen from above with the goal: an RGB image, `(h, w, 3)`
    /// uint8, `scale` pixels per map pixel.
    #[pyo3(signature = (scale=4))]
    fn render<'py>(&self, py: Python<'py>, scale: usize) -> PyResult<Bound<'py, PyArray3<u8>>> {
        if scale == 0 || scale > 16 {
            return Err(invalid(py, format!("scale must be 1 to 16, got {scale}")));
        }
        let scene = self.env.scene().map_err(|e| env_error(py, &e))?;
        let site = *self.env.site();
        let image = drystack::render::top_view_on(&site, &scene, &self.env.goal(), scale as f64);
        let flat: Vec<u8> = image.rgb.iter().flatten().copied().collect();
        let array = ndarray::Array3::from_shape_vec((image.height, image.width, 3), flat)
            .map_err(|e| invalid(py, e.to_string()))?;
        Ok(PyArray3::from_owned_array(py, array))
    }

    /// Flat actions: rows × columns of the action grid (9 409 at the thesis's site).
    #[getter]
    fn action_count(&self) -> usize {
        self.env.site().actions()
    }

    /// The overhead and goal maps' shape, (rows, cols).
    #[getter]
    fn map_shape(&self) -> (usize, usize) {
        let s = self.env.site();
        (s.rows, s.cols)
    }

    /// The object map's side, px.
    #[getter]
    fn object_side(&self) -> usize {
        self.env.site().object_pixels
    }

    /// The highest height the maps hold, m.
    #[getter]
    fn max_z(&self) -> f64 {
        self.env.site().max_z
    }

    /// Rocks per episode, T.
    #[getter]
    fn episode_length(&self) -> usize {
        self.episode_length
    }
}

/// The library's version.
#[pyfunction]
fn version() -> &'static str {
    drystack::VERSION
}

#[pymodule]
fn _drystack(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Env>()?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    Ok(())
}
