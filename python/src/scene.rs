//! `drystack.Scene`: a controller's own scene (rocks at their measured
//! rests, a goal) and the planner over it, with the GIL released while it
//! simulates.

use super::*;

fn pose_arg(position: [f64; 3], orientation: [f64; 4]) -> PyResult<drystack::bullet::Pose> {
    let pose = drystack::bullet::Pose {
        position,
        orientation_xyzw: orientation,
    };
    if !pose.is_finite_unit() {
        return Err(invalid(format!("the pose must be a finite position (m) and a unit quaternion (x, y, z, w), got {pose:?}"),
        ));
    }
    Ok(pose)
}

pub(crate) fn pose_dict<'py>(
    py: Python<'py>,
    pose: &drystack::bullet::Pose,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("position", pose.position.to_vec())?;
    d.set_item("orientation", pose.orientation_xyzw.to_vec())?;
    Ok(d)
}

fn scene_error(e: &(dyn std::error::Error + 'static)) -> PyErr {
    invalid(drystack::report(e))
}

/// A controller's own scene: the rocks it has built at their measured
/// resting poses and its goal; `plan` answers where to place the next rock
/// (the planner simulating each proposal on a copy of the scene).
#[pyclass(module = "drystack._drystack", unsendable)]
pub(crate) struct Scene {
    inner: drystack::plan::Scene,
}

#[pymethods]
impl Scene {
    /// An empty scene. Its options are the environment's (`Env`'s
    /// keywords): `physics` ("exact" or "fast"), `site`, a scanned
    /// `ground` or `ground_points`, the placing procedure's.
    #[new]
    #[pyo3(signature = (**options))]
    fn new(options: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(Scene {
            inner: drystack::plan::Scene::new(config::make_config(options)?),
        })
    }

    /// The goal: the rectangle [x0, x1] × [y0, y1] (m) on the site.
    fn set_goal(&mut self, x0: f64, y0: f64, x1: f64, y1: f64) -> PyResult<()> {
        self.inner
            .set_goal(x0, y0, x1, y1)
            .map_err(|e| scene_error(&e))
    }

    /// Adds a rock resting with its centre of mass at `position` (m) and
    /// `orientation` (x, y, z, w); refused below the ground, off the site
    /// or inside another rock.
    #[pyo3(signature = (rock, position, orientation=[0.0, 0.0, 0.0, 1.0]))]
    fn add_rock(&mut self, rock: &Rock, position: [f64; 3], orientation: [f64; 4]) -> PyResult<()> {
        let pose = pose_arg(position, orientation)?;
        self.inner
            .add_rock(&rock.inner, pose)
            .map_err(|e| scene_error(&e))
    }

    /// Where to place `rocks[0]` (the rock in hand; the others are the
    /// ones after it): a dict with `rock`, `position`, `orientation` (its
    /// centre of mass's placing pose), `yaw` (rad), `action` (flat),
    /// `predicted_rest`, `predicted_iou`, `predicted_ad`, `score`, `spread`
    /// (a robust plan's (mean, std, samples), else None) and `proposals`;
    /// `face` and `source_pose` (the pose of the rock's source
    /// file's frame: a scan's, face and yaw included). With `faces` = n the
    /// planner also chooses which of `rocks[0]`'s n most probable stable
    /// poses it goes down on (`face`, 0 the most probable): for a scan,
    /// whose frame is the scanner's. `policy` names the planner's preset
    /// ("lookahead", "lookahead-learned", "lookahead-robust": that one
    /// samples the scene's `placement_noise` unless `noise` names a model).
    /// `options` are the planner's (`drystack.Planner`'s:
    /// `candidates` 6 proposals at each of `yaws` 8 yaws, ...; it sees all
    /// the rocks given unless `visible_rocks` says less); the GIL is
    /// released while it simulates.
    #[pyo3(signature = (rocks, *, seed=0, faces=None, policy="lookahead", **options))]
    fn plan<'py>(
        &self,
        py: Python<'py>,
        rocks: Vec<PyRef<'py, Rock>>,
        seed: u64,
        faces: Option<usize>,
        policy: &str,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        if faces == Some(0) {
            return Err(invalid("faces must be at least 1".into()));
        }
        if rocks.is_empty() {
            return Err(invalid("plan needs at least the rock to place".into()));
        }
        let queue: Vec<CoreRock> = rocks.iter().map(|r| r.inner.clone()).collect();
        // The planner sees every rock given unless told otherwise.
        let all = PyDict::new(py);
        all.set_item("visible_rocks", queue.len())?;
        if let Some(o) = options {
            all.update(o.as_mapping())?;
        }
        let config = evaluate::planner_config(policy, Some(&all))?;
        let planner = drystack::plan::Lookahead::new(config, seed).map_err(|e| scene_error(&e))?;
        let scene = &self.inner;
        let placed = py
            .allow_threads(|| match faces {
                None => scene.plan(queue, &planner),
                Some(n) => {
                    let mut queue = queue;
                    let rock = queue.remove(0);
                    scene.plan_faces(&rock, n, queue, &planner)
                }
            })
            .map_err(|e| scene_error(&e))?;
        let d = PyDict::new(py);
        d.set_item("rock", placed.rock)?;
        d.set_item("position", placed.pose.position.to_vec())?;
        d.set_item("orientation", placed.pose.orientation_xyzw.to_vec())?;
        d.set_item("face", placed.face)?;
        d.set_item("source_pose", pose_dict(py, &placed.source_pose)?)?;
        d.set_item("yaw", placed.yaw)?;
        d.set_item(
            "action",
            self.inner.site().flat(placed.pixel.0, placed.pixel.1),
        )?;
        match &placed.prediction {
            Some(p) => {
                d.set_item("predicted_rest", pose_dict(py, &p.rest)?)?;
                d.set_item("predicted_iou", p.iou)?;
                d.set_item("predicted_ad", p.ad)?;
            }
            None => {
                d.set_item("predicted_rest", py.None())?;
            }
        }
        d.set_item("score", placed.score)?;
        d.set_item("spread", placed.spread.map(|p| (p.mean, p.std, p.samples)))?;
        d.set_item("proposals", placed.proposals)?;
        Ok(d)
    }

    /// Corrects rock `index`'s resting pose to the one measured after it
    /// was placed (checked as `add_rock` checks it, against the others).
    #[pyo3(signature = (index, position, orientation=[0.0, 0.0, 0.0, 1.0]))]
    fn set_pose(
        &mut self,
        index: usize,
        position: [f64; 3],
        orientation: [f64; 4],
    ) -> PyResult<()> {
        let pose = pose_arg(position, orientation)?;
        self.inner
            .set_pose(index, pose)
            .map_err(|e| scene_error(&e))
    }

    /// IoU of the rocks built so far with the goal; None without a goal.
    fn iou(&self) -> Option<f64> {
        self.inner.iou()
    }

    /// Rocks in the scene.
    #[getter]
    fn rock_count(&self) -> usize {
        self.inner.rocks().len()
    }
}
