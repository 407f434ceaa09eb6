//! `drystack._drystack`: the Rust core of the Python package. The
//! Gymnasium classes and the exception hierarchy live in Python
//! (`python/drystack/`); this module holds the environment and raises the
//! library's errors as those exceptions.

use drystack::env::{Action, EnvError, Info, Observation, StackEnv, VecStackEnv};
use drystack::policy::PolicyError;
use drystack::rock::RockSet;
use drystack::rock::{Rock as CoreRock, RockParams, ScanOptions, TriMesh, Units};
use numpy::{PyArray1, PyArray2, PyArray3, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

mod config;
mod evaluate;
mod labels;
mod maps;
mod planner;
mod scene;

use scene::Scene;

// The base of every drystack exception is made here; its subclasses are
// Python's (`drystack/errors.py`), since each is also a builtin (ValueError,
// RuntimeError) and a class made in Rust has one base.
pyo3::create_exception!(
    _drystack,
    Error,
    pyo3::exceptions::PyException,
    "Base class of every error drystack raises, with the library's message."
);
pyo3::import_exception!(drystack.errors, InvalidArgumentError);
pyo3::import_exception!(drystack.errors, OutOfRangeError);
pyo3::import_exception!(drystack.errors, StateError);
pyo3::import_exception!(drystack.errors, PhysicsError);

/// The exception of an environment error.
fn env_error(e: &EnvError) -> PyErr {
    let message = drystack::report(e);
    match e {
        EnvError::InEnv(_, inner) => env_error(inner),
        EnvError::Action(_) | EnvError::Choice { .. } => OutOfRangeError::new_err(message),
        EnvError::EpisodeOver | EnvError::Pending => StateError::new_err(message),
        EnvError::Rock(_) | EnvError::Physics(_) => PhysicsError::new_err(message),
        _ => InvalidArgumentError::new_err(message),
    }
}

fn invalid(message: String) -> PyErr {
    InvalidArgumentError::new_err(message)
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
    if let Some(e) = &i.placement_error {
        let pe = PyDict::new(py);
        pe.set_item("dx", e.dx)?;
        pe.set_item("dy", e.dy)?;
        pe.set_item("dyaw", e.dyaw)?;
        pe.set_item("tilt", e.tilt)?;
        pe.set_item("tilt_axis", e.tilt_axis)?;
        d.set_item("placement_error", pe)?;
    }
    Ok(d)
}

/// The rocks an environment draws from: a set's name ("test", the
/// held-out standard rocks; "train"; "standard" or "all", the 5 500), a
/// folder of URDF rocks (str or path), or a list of [`Rock`]s.
fn rock_set(rocks: &Bound<'_, PyAny>) -> PyResult<RockSet> {
    let failed = |name: &str, e: drystack::rock::RockError| {
        invalid(format!(
            "rocks {name:?} (\"test\", \"train\", \"standard\" or a folder of URDF rocks): {}",
            drystack::report(&e)
        ))
    };
    let named = |name: &str| {
        let set = match name {
            "all" => Ok(RockSet::standard()),
            _ => RockSet::named(name),
        };
        set.map_err(|e| failed(name, e))
    };
    if let Ok(name) = rocks.extract::<String>() {
        return named(&name);
    }
    if let Ok(path) = rocks.extract::<std::path::PathBuf>() {
        // A path is a folder, even one called "test".
        return RockSet::from_dir(&path).map_err(|e| failed(&path.to_string_lossy(), e));
    }
    if let Ok(list) = rocks.extract::<Vec<PyRef<'_, Rock>>>() {
        if list.is_empty() {
            return Err(invalid("rocks must not be an empty list".into()));
        }
        return Ok(RockSet::from_rocks(
            list.iter().map(|r| r.inner.clone()).collect(),
        ));
    }
    Err(invalid(
        "rocks must be \"test\", \"train\", \"standard\", a folder of URDF rocks or a list of \
         drystack.Rock"
            .into(),
    ))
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
    /// Every option (`config::OPTIONS`) has the thesis's evaluation value
    /// by default.
    #[new]
    #[pyo3(signature = (**options))]
    fn new(options: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let config = config::make_config(options)?;
        let episode_length = config.episode_length;
        let env = StackEnv::new(config).map_err(|e| env_error(&e))?;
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
            .map_err(|e| env_error(&e))?;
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
            return Err(OutOfRangeError::new_err(format!(
                "action {action} is outside 0..{count}"
            )));
        }
        if !yaw.is_finite() {
            return Err(invalid(format!("yaw must be finite, got {yaw}")));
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
            .map_err(|e| env_error(&e))?;
        step_tuple(py, step)
    }

    /// The current maps, as `reset` and `step` return them.
    fn observation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let obs = self.env.observation().map_err(|e| env_error(&e))?;
        observation(py, obs)
    }

    /// The scene seen from above with the goal: an RGB image, `(h, w, 3)`
    /// uint8, `scale` pixels per map pixel.
    #[pyo3(signature = (scale=4))]
    fn render<'py>(&self, py: Python<'py>, scale: usize) -> PyResult<Bound<'py, PyArray3<u8>>> {
        if scale == 0 || scale > 16 {
            return Err(invalid(format!("scale must be 1 to 16, got {scale}")));
        }
        let scene = self.env.scene().map_err(|e| env_error(&e))?;
        let site = *self.env.site();
        let image = drystack::render::top_view_on(&site, &scene, &self.env.goal(), scale as f64);
        let flat: Vec<u8> = image.rgb.iter().flatten().copied().collect();
        let array = ndarray::Array3::from_shape_vec((image.height, image.width, 3), flat)
            .map_err(|e| invalid(e.to_string()))?;
        Ok(PyArray3::from_owned_array(py, array))
    }

    /// The site: its `pixel` (m), `rows`, `cols`, `object_pixels` and
    /// `max_z` (m), as `site=` takes it.
    #[getter]
    fn site<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        config::site_dict(py, self.env.site())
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

fn policy_error(e: &PolicyError) -> PyErr {
    InvalidArgumentError::new_err(drystack::report(e))
}

/// A float32 map from Python: a 2-D numpy array of float32, or an error
/// naming the map.
fn map_arg(value: &Bound<'_, PyAny>, name: &str) -> PyResult<ndarray::Array2<f32>> {
    let array: PyReadonlyArray2<'_, f32> = value
        .extract()
        .map_err(|_| invalid(format!("{name} must be a 2-D numpy array of float32")))?;
    Ok(array.as_array().to_owned())
}

/// A policy by name, as `drystack evaluate --policy` names it: "learned"
/// (the shipped network), "cross-correlation", "random-goal", "random" and
/// the others the registry knows. `seed` seeds its random choices.
#[pyclass(module = "drystack._drystack")]
struct Policy {
    inner: std::sync::Mutex<Box<dyn drystack::policy::Policy>>,
    name: String,
}

#[pymethods]
impl Policy {
    #[new]
    #[pyo3(signature = (name, seed=0))]
    fn new(name: &str, seed: u64) -> PyResult<Self> {
        let inner = drystack::policy::by_name(name, seed).map_err(|e| policy_error(&e))?;
        Ok(Policy {
            inner: std::sync::Mutex::new(inner),
            name: name.to_string(),
        })
    }

    /// The decision for an observation (the dict `reset` and `step`
    /// return, maps in m) of an environment at `site` (its `site` dict;
    /// None: the thesis's): `(action, yaw)`, the flat action i · n + j on an
    /// action grid n columns wide
    /// (i · 97 + j at the thesis's site) and the yaw in rad (0 for the
    /// thesis's unrotated policies). The GIL is released while it thinks.
    #[pyo3(signature = (observation, site=None))]
    fn act(
        &self,
        py: Python<'_>,
        observation: &Bound<'_, PyAny>,
        site: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<(usize, f64)> {
        let site = config::site_arg(site)?;
        let get = |key: &str| -> PyResult<ndarray::Array2<f32>> {
            let value = observation
                .get_item(key)
                .map_err(|_| invalid(format!("the observation has no {key:?} map")))?;
            map_arg(&value, key)
        };
        let obs = Observation {
            overhead: get("overhead")?,
            goal: get("goal")?,
            object: get("object")?,
            site,
        };
        let inner = &self.inner;
        let decided = py.allow_threads(|| {
            let mut policy = inner
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            policy.act_with_yaw(&obs)
        });
        let (action, yaw) = decided.map_err(|e| policy_error(&e))?;
        let (i, j) = action
            .pixel()
            .ok_or_else(|| invalid(format!("the policy chose {action:?}, off the action grid")))?;
        Ok((site.flat(i, j), yaw))
    }

    /// The greedy policy of a Q-network saved as safetensors (a `drystack
    /// train` or `drystack imitate` checkpoint; the shipped
    /// `models/cpu-v1.safetensors`). A file that is not such a network is an
    /// `InvalidArgumentError` naming it.
    #[staticmethod]
    fn from_checkpoint(path: std::path::PathBuf) -> PyResult<Policy> {
        let q = drystack::policy::qnet::QPolicy::load(&path)
            .map_err(|e| invalid(format!("{}: {}", path.display(), drystack::report(&e))))?;
        let name = drystack::policy::Policy::name(&q).to_string();
        Ok(Policy {
            inner: std::sync::Mutex::new(Box::new(q)),
            name,
        })
    }

    /// The policy's name.
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }
}

/// Observations of several environments stacked along a first axis (a copy).
fn stacked<'py>(py: Python<'py>, obs: &[&Observation]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for key in ["overhead", "goal", "object"] {
        let views: Vec<ndarray::ArrayView2<'_, f32>> = obs
            .iter()
            .map(|o| match key {
                "overhead" => o.overhead.view(),
                "goal" => o.goal.view(),
                _ => o.object.view(),
            })
            .collect();
        let array = ndarray::stack(ndarray::Axis(0), &views)
            .map_err(|e| invalid(format!("stacking the {key} maps: {e}")))?;
        d.set_item(key, PyArray3::from_owned_array(py, array))?;
    }
    Ok(d)
}

/// N environments stepped together on Rust threads ([`VecStackEnv`]), the
/// GIL released while they simulate. Environment k is seeded `seed + k`.
#[pyclass(module = "drystack._drystack", unsendable)]
struct VecEnv {
    envs: VecStackEnv,
}

type VecStep<'py> = (
    Bound<'py, PyDict>,
    Vec<f64>,
    Vec<bool>,
    Vec<bool>,
    Vec<Bound<'py, PyDict>>,
);

#[pymethods]
impl VecEnv {
    /// `num_envs` environments of the same options as [`Env`]'s.
    #[new]
    #[pyo3(signature = (num_envs, **options))]
    fn new(num_envs: usize, options: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        if num_envs == 0 || num_envs > 1024 {
            return Err(invalid(format!(
                "num_envs must be 1 to 1024, got {num_envs}"
            )));
        }
        let config = config::make_config(options)?;
        let envs = VecStackEnv::new(config, num_envs).map_err(|e| env_error(&e))?;
        Ok(VecEnv { envs })
    }

    /// Resets every environment, k with `seed + k`: the stacked
    /// observation and one info dict per environment.
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: u64,
    ) -> PyResult<(Bound<'py, PyDict>, Vec<Bound<'py, PyDict>>)> {
        let envs = &mut self.envs;
        let out = py
            .allow_threads(|| envs.reset(seed))
            .map_err(|e| env_error(&e))?;
        let obs: Vec<&Observation> = out.iter().map(|(o, _)| o).collect();
        let infos = out
            .iter()
            .map(|(_, i)| info(py, i))
            .collect::<PyResult<_>>()?;
        Ok((stacked(py, &obs)?, infos))
    }

    /// Resets environment `k` alone with `seed`: its observation and info.
    fn reset_one<'py>(
        &mut self,
        py: Python<'py>,
        k: usize,
        seed: Option<u64>,
    ) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        let n = self.envs.len();
        let env = self.envs.env_mut(k).ok_or_else(|| {
            OutOfRangeError::new_err(format!("environment {k} is outside 0..{n}"))
        })?;
        let (obs, i) = py
            .allow_threads(|| env.reset(seed))
            .map_err(|e| env_error(&e))?;
        Ok((observation(py, obs)?, info(py, &i)?))
    }

    /// Steps environment k with `actions[k]` (flat, i · 97 + j), all at
    /// once; an action of -1 leaves that environment as it is (its entries
    /// are then its current observation, reward 0, not ended). A bad action
    /// anywhere moves none of them.
    fn step<'py>(&mut self, py: Python<'py>, actions: Vec<i64>) -> PyResult<VecStep<'py>> {
        let n = self.envs.len();
        if actions.len() != n {
            return Err(invalid(format!(
                "{} actions for {n} environments",
                actions.len()
            )));
        }
        let count = self.envs.envs()[0].site().actions();
        let mut chosen = Vec::with_capacity(n);
        for (k, &a) in actions.iter().enumerate() {
            chosen.push(match a {
                -1 => None,
                a if a >= 0 && (a as u64) < count as u64 => Some(Action::Flat(a as usize)),
                a => {
                    return Err(OutOfRangeError::new_err(format!(
                        "environment {k}: action {a} is outside 0..{count} (or -1)"
                    )))
                }
            });
        }
        let envs = &mut self.envs;
        let steps = py
            .allow_threads(|| envs.step_some(&chosen))
            .map_err(|e| env_error(&e))?;
        let mut current = Vec::with_capacity(n);
        for (k, s) in steps.iter().enumerate() {
            current.push(match s {
                Some(_) => None,
                None => Some(
                    self.envs.envs()[k]
                        .observation()
                        .map_err(|e| env_error(&e))?,
                ),
            });
        }
        let obs: Vec<&Observation> = steps
            .iter()
            .zip(&current)
            .map(|(s, c)| match (s, c) {
                (Some(s), _) => &s.observation,
                (None, Some(c)) => c,
                (None, None) => unreachable!("a skipped environment has its observation"),
            })
            .collect();
        let mut rewards = Vec::with_capacity(n);
        let mut terminated = Vec::with_capacity(n);
        let mut truncated = Vec::with_capacity(n);
        let mut infos = Vec::with_capacity(n);
        for s in &steps {
            match s {
                Some(s) => {
                    rewards.push(s.reward);
                    terminated.push(s.terminated);
                    truncated.push(s.truncated);
                    infos.push(info(py, &s.info)?);
                }
                None => {
                    rewards.push(0.0);
                    terminated.push(false);
                    truncated.push(false);
                    infos.push(PyDict::new(py));
                }
            }
        }
        Ok((stacked(py, &obs)?, rewards, terminated, truncated, infos))
    }

    /// The number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.envs.len()
    }
}

/// Triangles of vertex indices (an (m, 3) int64 view), each below `n`:
/// an index outside is an `OutOfRangeError` naming `what` k and the index.
fn triangle_indices(
    t: ndarray::ArrayView2<'_, i64>,
    n: usize,
    what: &str,
) -> PyResult<Vec<[u32; 3]>> {
    let mut tris = Vec::with_capacity(t.nrows());
    for (k, row) in t.rows().into_iter().enumerate() {
        let mut tri = [0u32; 3];
        for (slot, &i) in tri.iter_mut().zip(row) {
            if i < 0 || i as usize >= n {
                return Err(OutOfRangeError::new_err(format!(
                    "{what} {k} names vertex {i}, outside 0..{n}"
                )));
            }
            *slot = i as u32;
        }
        tris.push(tri);
    }
    Ok(tris)
}

/// A step as Gymnasium's five values.
#[allow(clippy::type_complexity)]
fn step_tuple<'py>(
    py: Python<'py>,
    step: drystack::env::Step,
) -> PyResult<(Bound<'py, PyDict>, f64, bool, bool, Bound<'py, PyDict>)> {
    Ok((
        observation(py, step.observation)?,
        step.reward,
        step.terminated,
        step.truncated,
        info(py, &step.info)?,
    ))
}

fn rock_error(e: &(dyn std::error::Error + 'static)) -> PyErr {
    invalid(drystack::report(e))
}

/// A rock: its mesh (m, its own frame), mass properties and friction.
#[pyclass(module = "drystack._drystack", frozen)]
struct Rock {
    inner: CoreRock,
}

#[pymethods]
impl Rock {
    /// Rock `index` of the standard set the thesis evaluates on (5 500
    /// rocks; 0–4 949 train, 4 950–5 499 held out).
    #[staticmethod]
    fn standard(index: usize) -> PyResult<Rock> {
        let set = drystack::rock::RockSet::standard();
        let rock = set
            .get(index)
            .map_err(|e| OutOfRangeError::new_err(drystack::report(&e)))?;
        Ok(Rock {
            inner: rock.clone(),
        })
    }

    /// A generated rock of the thesis's kind: `irregularity` in [0, 1],
    /// `seed` for its shape.
    #[staticmethod]
    #[pyo3(signature = (irregularity, seed))]
    fn generate(irregularity: f64, seed: u64) -> PyResult<Rock> {
        let params = RockParams::thesis(irregularity, seed);
        let inner =
            CoreRock::generate(format!("rock_{seed}"), &params).map_err(|e| rock_error(&e))?;
        Ok(Rock { inner })
    }

    /// A rock from a closed mesh: `vertices` an (n, 3) float64 array (m) and
    /// `triangles` an (m, 3) integer array, counter-clockwise seen from
    /// outside; uniform `density` (kg/m³) and `friction`.
    #[staticmethod]
    #[pyo3(signature = (vertices, triangles, density=2700.0, friction=0.6))]
    fn from_mesh(
        vertices: &Bound<'_, PyAny>,
        triangles: &Bound<'_, PyAny>,
        density: f64,
        friction: f64,
    ) -> PyResult<Rock> {
        let v: PyReadonlyArray2<'_, f64> = vertices
            .extract()
            .map_err(|_| invalid("vertices must be an (n, 3) float64 array".into()))?;
        let t: PyReadonlyArray2<'_, i64> = triangles
            .extract()
            .map_err(|_| invalid("triangles must be an (m, 3) int64 array".into()))?;
        let (v, t) = (v.as_array(), t.as_array());
        if v.ncols() != 3 || t.ncols() != 3 {
            return Err(invalid(format!(
                "vertices are {:?} and triangles {:?}: both need 3 columns",
                v.dim(),
                t.dim()
            )));
        }
        let tris = triangle_indices(t, v.nrows(), "triangle")?;
        let mesh = TriMesh {
            vertices: v.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect(),
            triangles: tris,
        };
        let inner =
            CoreRock::from_mesh("mesh", mesh, density, friction).map_err(|e| rock_error(&e))?;
        Ok(Rock { inner })
    }

    /// A scanned stone from a mesh file (PLY, OBJ, STL) in `units` ("m",
    /// "mm" or "auto"), of uniform `density` (kg/m³); concave stones are
    /// decomposed into convex pieces.
    #[staticmethod]
    #[pyo3(signature = (path, units="auto", density=2700.0))]
    fn from_file(
        py: Python<'_>,
        path: std::path::PathBuf,
        units: &str,
        density: f64,
    ) -> PyResult<Rock> {
        let units = Units::parse(units)
            .ok_or_else(|| invalid(format!("units must be m, mm or auto, got {units:?}")))?;
        let opts = ScanOptions {
            units,
            density,
            ..ScanOptions::default()
        };
        let inner = py
            .allow_threads(|| CoreRock::from_scan(&path, &opts))
            .map_err(|e| rock_error(&e))?;
        Ok(Rock { inner })
    }

    /// Mass, kg.
    #[getter]
    fn mass(&self) -> f64 {
        self.inner.mass
    }

    /// Centre of mass in the rock's frame, m.
    #[getter]
    fn com<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.com)
    }

    /// Inertia tensor about the centre of mass, the rock's axes, kg·m² (3 × 3).
    #[getter]
    fn inertia<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let m = self.inner.inertia;
        let array = ndarray::Array2::from_shape_fn((3, 3), |(i, j)| m[i][j]);
        PyArray2::from_owned_array(py, array)
    }

    /// Lateral friction coefficient.
    #[getter]
    fn friction(&self) -> f64 {
        self.inner.friction
    }

    /// The mesh's vertices, (n, 3) float64, m.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let v = &self.inner.mesh.vertices;
        let array = ndarray::Array2::from_shape_fn((v.len(), 3), |(i, j)| v[i][j]);
        PyArray2::from_owned_array(py, array)
    }

    /// The mesh's triangles, (m, 3) uint32 vertex indices.
    #[getter]
    fn triangles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u32>> {
        let t = &self.inner.mesh.triangles;
        let array = ndarray::Array2::from_shape_fn((t.len(), 3), |(i, j)| t[i][j]);
        PyArray2::from_owned_array(py, array)
    }

    /// Convex pieces the physics uses (1 for a convex rock).
    #[getter]
    fn convex_pieces(&self) -> usize {
        self.inner.piece_count()
    }

    /// Writes the mesh as OBJ to `path` (atomically).
    fn write_obj(&self, path: std::path::PathBuf) -> PyResult<()> {
        drystack::rock::write_atomic(&path, self.inner.obj_text().as_bytes())
            .map_err(|e| rock_error(&e))
    }

    /// Writes a URDF naming `mesh_file` (the OBJ beside it) to `path` (atomically).
    fn write_urdf(&self, path: std::path::PathBuf, mesh_file: &str) -> PyResult<()> {
        drystack::rock::write_atomic(&path, self.inner.urdf_text(mesh_file).as_bytes())
            .map_err(|e| rock_error(&e))
    }

    fn __repr__(&self) -> String {
        format!(
            "Rock({:?}, mass {:.4} kg, {} vertices)",
            self.inner.name,
            self.inner.mass,
            self.inner.mesh.vertices.len()
        )
    }
}

/// The library's version.
#[pyfunction]
fn version() -> &'static str {
    drystack::VERSION
}

#[pymodule]
fn _drystack(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("Error", m.py().get_type::<Error>())?;
    m.add_class::<Env>()?;
    m.add_class::<Policy>()?;
    m.add_class::<VecEnv>()?;
    m.add_class::<Rock>()?;
    m.add_class::<Scene>()?;
    m.add_class::<planner::Planner>()?;
    m.add_class::<labels::LabelFolder>()?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    m.add_function(wrap_pyfunction!(config::site_for_stones, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::evaluate_episodes, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::evaluation_report, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::evaluation_table, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::rust_step_seconds, m)?)?;
    m.add_function(wrap_pyfunction!(labels::label_settings, m)?)?;
    m.add_function(wrap_pyfunction!(maps::rock_object_map, m)?)?;
    m.add_function(wrap_pyfunction!(maps::elevation_map, m)?)?;
    m.add_function(wrap_pyfunction!(maps::turned_object_map, m)?)?;
    m.add_function(wrap_pyfunction!(labels::label_episode, m)?)?;
    Ok(())
}
