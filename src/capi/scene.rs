//! C ABI for physics-checked planning in a controller's own scene: the
//! controller adds the rocks it has built (meshes and resting poses), sets
//! its goal, and asks where to place the rock in its gripper; the planner
//! simulates proposals (position and yaw) on copies of the scene and
//! answers with a placing pose, as `drystack evaluate --policy lookahead`
//! does in an episode.

use super::config::{drystack_env_config, env_config_or_default};
use super::config_planner::{drystack_planner_config, planner_config_or_default};
use super::drystack_status;
use super::guard::{guard, guard_free, Failure};
use super::handles::{check, hand_out, take_back, Kind};
use super::physics::drystack_pose;
use crate::bullet::Pose;
use crate::plan::{Lookahead, PlanError, Scene, SceneError, ScenePlacement};

/// The answer of `drystack_scene_plan`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct drystack_placement {
    /// Which of the given rocks to place (0 unless `choose_rock`).
    pub rock: u32,
    /// The placing pose of its centre of mass: where to release it (m) and
    /// its orientation, the rock's mesh frame turned by `yaw` about the
    /// vertical through its centre of mass.
    pub pose: drystack_pose,
    /// The yaw, rad, counter-clockwise seen from above.
    pub yaw: f64,
    /// The placement as a flat action of the scene's site, i · action
    /// columns + j (i·97 + j at the thesis's site).
    pub action: u32,
    /// Where the simulation of this placement alone lets the rock rest.
    pub predicted_rest: drystack_pose,
    /// IoU_t of the scene after that simulation.
    pub predicted_iou: f64,
    /// AD_t after that simulation (1: nothing moved).
    pub predicted_ad: f64,
    /// The winning proposal's score (with its look-ahead).
    pub score: f64,
    /// Proposals simulated.
    pub proposals: u32,
    /// 1 when the simulation of the chosen placement blew up or ran past
    /// its time limit (every proposal's did): the predicted fields are then
    /// zero.
    pub truncated: i32,
}

/// An opaque scene: settings, a goal and the rocks built so far. Made by
/// `drystack_scene_new`, freed by `drystack_scene_free`. Use each from one
/// thread at a time.
pub struct drystack_scene {
    scene: Scene,
    /// The last plan's score and sampled outcomes (`None`: not planned yet).
    last_spread: Option<(f64, Option<crate::plan::Spread>)>,
}

/// A robust plan's sampled outcomes (`drystack_scene_last_spread`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct drystack_spread {
    /// Mean of the chosen placement's sampled scores.
    pub mean: f64,
    /// Their standard deviation.
    pub std: f64,
    /// Executions sampled (0: the plan simulated each proposal once, as
    /// commanded; mean is then its score and std 0).
    pub samples: u32,
}

fn invalid(msg: impl Into<String>) -> Failure {
    Failure::new(drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT, msg)
}

impl From<PlanError> for Failure {
    fn from(e: PlanError) -> Self {
        let status = match &e {
            PlanError::Env(inner) => return fail_ref(inner, &e),
            PlanError::NothingToPlace | PlanError::NoGoal => drystack_status::DRYSTACK_ERR_STATE,
            PlanError::NoValues | PlanError::Threads(_) => drystack_status::DRYSTACK_ERR_INTERNAL,
            PlanError::Config(_) | PlanError::Proposer(_) | PlanError::Policy(_) => {
                drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT
            }
        };
        Failure::new(status, crate::report(&e))
    }
}

/// An environment error inside a plan: its own status, the whole chain's message.
fn fail_ref(inner: &crate::env::EnvError, whole: &PlanError) -> Failure {
    Failure::new(super::env::status_of(inner), crate::report(whole))
}

/// # Safety
/// `scene` must be NULL or a pointer from `drystack_scene_new`.
unsafe fn scene_mut<'a>(scene: *mut drystack_scene) -> Result<&'a mut drystack_scene, Failure> {
    let scene = check(scene, Kind::Scene, "scene")?;
    // SAFETY: a live scene (checked), used from one thread at a time by contract.
    unsafe { scene.as_mut() }.ok_or_else(|| Failure::null("scene"))
}

/// Creates an empty scene with the physics and placing settings of
/// `config` (NULL: the thesis's; its episode length, goal, reward and
/// rocks are not used; the configuration is copied). The scene's frame is the environment's: the
/// ground is z = 0 and the map covers the configuration's site (0 ≤ x, y <
/// 0.5 m by default; `drystack_env_config_set_site`). Set a goal with
/// `drystack_scene_set_goal` before planning; free with `drystack_scene_free`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `config` must be NULL or from `drystack_env_config_new`; `out` writable
/// storage for one pointer.
#[no_mangle]
pub unsafe extern "C" fn drystack_scene_new(
    config: *const drystack_env_config,
    out: *mut *mut drystack_scene,
) -> drystack_status {
    guard(|| {
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        // SAFETY: NULL or a live configuration by contract.
        let c = unsafe { env_config_or_default(config)? };
        let scene = drystack_scene {
            scene: Scene::new(c.env_config()?),
            last_spread: None,
        };
        // SAFETY: non-NULL and writable by contract.
        unsafe { out.write(hand_out(scene, Kind::Scene)) };
        Ok(())
    })
}

/// Sets the goal: the rectangle x_min ≤ x < x_max, y_min ≤ y < y_max (m)
/// of the site (0.5 m square by default), filled up to the site's goal
/// height (0.25 m by default), rounded to whole pixels (1/256 m by
/// default). Returns `DRYSTACK_OK`; `DRYSTACK_ERR_NULL_POINTER` for a NULL
/// `scene`; `DRYSTACK_ERR_HANDLE` for a `scene` that is not live;
/// `DRYSTACK_ERR_INVALID_ARGUMENT` for a rectangle off the site, not finite,
/// or narrower than one pixel along either side (checked before rounding),
/// and the goal stays as it was.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `scene` must be a live scene.
#[no_mangle]
pub unsafe extern "C" fn drystack_scene_set_goal(
    scene: *mut drystack_scene,
    x_min: f64,
    y_min: f64,
    x_max: f64,
    y_max: f64,
) -> drystack_status {
    guard(|| {
        // SAFETY: by contract.
        let s = unsafe { scene_mut(scene)? };
        s.scene
            .set_goal(x_min, y_min, x_max, y_max)
            .map_err(|e| invalid(e.to_string()))?;
        Ok(())
    })
}

/// Adds a rock the controller has built into the structure (copied: the
/// handle stays the caller's), resting with its centre of mass at `pose`
/// (as `drystack_rock_mass_properties` gives the centre of mass in the
/// mesh frame). A pose that is not finite or whose quaternion is not of
/// unit length (to 1e-6) is `DRYSTACK_ERR_INVALID_ARGUMENT` and the scene
/// stays as it was; so is a rock that reaches below the ground (z = 0),
/// outside the workspace (0 ≤ x, y ≤ 0.5 m) or into a rock already in the
/// scene by more than the scene's tolerance (5 mm,
/// `drystack_scene_set_tolerance`): the message names the rock (numbered
/// from 0 in the order added) and the depth.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `scene` a live scene; `rock` a live rock; `pose` NULL or readable.
#[no_mangle]
pub unsafe extern "C" fn drystack_scene_add_rock(
    scene: *mut drystack_scene,
    rock: *const super::rock::drystack_rock,
    pose: *const drystack_pose,
) -> drystack_status {
    guard(|| {
        // SAFETY: by contract.
        let s = unsafe { scene_mut(scene)? };
        // SAFETY: NULL or a live rock by contract.
        let r = unsafe { super::rock::rock_ref(rock)? };
        // SAFETY: NULL or readable by contract.
        let p = unsafe { pose.as_ref() }.ok_or_else(|| Failure::null("pose"))?;
        let p = Pose {
            position: p.position,
            orientation_xyzw: p.orientation_xyzw,
        };
        s.scene.add_rock(r, p).map_err(|e| invalid(e.to_string()))
    })
}

/// Adds a rock by simulation instead of trusting its pose: released with
/// its centre of mass at `pose`, lowered until it touches and let go among
/// the scene's rocks until all rest; the scene then holds every rock at its
/// rest pose (the others may have moved), and `*rest` gets the new rock's.
/// A pose that is not finite and unit or lies outside the workspace is
/// `DRYSTACK_ERR_INVALID_ARGUMENT`; a blow-up or the time limit
/// `DRYSTACK_ERR_PHYSICS`; either way the scene stays as it was.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_OUT_OF_RANGE`, `DRYSTACK_ERR_PHYSICS`, `DRYSTACK_ERR_TIME_LIMIT`,
/// `DRYSTACK_ERR_STATE`, `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `scene` a live scene; `rock` a live rock; `pose` readable; `rest` writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_scene_settle_rock(
    scene: *mut drystack_scene,
    rock: *const super::rock::drystack_rock,
    pose: *const drystack_pose,
    rest: *mut drystack_pose,
) -> drystack_status {
    guard(|| {
        // SAFETY: by contract.
        let s = unsafe { scene_mut(scene)? };
        // SAFETY: NULL or a live rock by contract.
        let r = unsafe { super::rock::rock_ref(rock)? };
        // SAFETY: NULL or readable by contract.
        let p = unsafe { pose.as_ref() }.ok_or_else(|| Failure::null("pose"))?;
        if rest.is_null() {
            return Err(Failure::null("rest"));
        }
        let p = Pose {
            position: p.position,
            orientation_xyzw: p.orientation_xyzw,
        };
        let settled = s.scene.settle_rock(r, p).map_err(|e| {
            let status = match &e {
                SceneError::Settle { .. } => drystack_status::DRYSTACK_ERR_PHYSICS,
                SceneError::Env { source, .. } => super::env::status_of(source),
                _ => drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
            };
            Failure::new(status, crate::report(&e))
        })?;
        // SAFETY: non-NULL and writable by contract.
        unsafe { rest.write(settled.into()) };
        Ok(())
    })
}

/// Sets how far a rock may reach below the ground, outside the workspace or
/// into another before `drystack_scene_add_rock` refuses it, m (default
/// 0.005). Rocks already added are not checked again. NaN or a negative
/// value is `DRYSTACK_ERR_INVALID_ARGUMENT`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `scene` a live scene.
#[no_mangle]
pub unsafe extern "C" fn drystack_scene_set_tolerance(
    scene: *mut drystack_scene,
    metres: f64,
) -> drystack_status {
    guard(|| {
        // SAFETY: by contract.
        let s = unsafe { scene_mut(scene)? };
        s.scene
            .set_tolerance(metres)
            .map_err(|e| invalid(e.to_string()))
    })
}

/// The resting pose (centre of mass) of the scene's rock `index`, numbered
/// from 0 in the order added. An index past the last is
/// `DRYSTACK_ERR_OUT_OF_RANGE`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_OUT_OF_RANGE`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `scene` a live scene; `pose` writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_scene_rock_pose(
    scene: *const drystack_scene,
    index: u32,
    pose: *mut drystack_pose,
) -> drystack_status {
    guard(|| {
        let scene = check(scene, Kind::Scene, "scene")?;
        // SAFETY: a live scene (checked), used from one thread at a time by contract.
        let s = unsafe { &*scene };
        if pose.is_null() {
            return Err(Failure::null("pose"));
        }
        let n = s.scene.rocks().len();
        let (_, p) = s.scene.rocks().nth(index as usize).ok_or_else(|| {
            Failure::new(
                drystack_status::DRYSTACK_ERR_OUT_OF_RANGE,
                format!("rock {index} is not in the scene (it holds {n})"),
            )
        })?;
        // SAFETY: non-NULL and writable by contract.
        unsafe { pose.write(p.into()) };
        Ok(())
    })
}

/// Corrects the resting pose of the scene's rock `index` (numbered from 0
/// in the order added) to `pose`, the one the controller measured once the
/// rock rests: a robot places with an error, so the next plan must start
/// from the scene as it is (`docs/c-api.md`, "The loop a robot runs"). The
/// pose is checked as `drystack_scene_add_rock` checks it, against every
/// other rock: a pose that is not finite and unit, or a rock below the
/// ground, outside the workspace or inside another rock by more than the
/// tolerance is `DRYSTACK_ERR_INVALID_ARGUMENT`; an index past the last is
/// `DRYSTACK_ERR_OUT_OF_RANGE`; either way the scene stays as it was.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_OUT_OF_RANGE`, `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `scene` a live scene; `pose` readable.
#[no_mangle]
pub unsafe extern "C" fn drystack_scene_set_rock_pose(
    scene: *mut drystack_scene,
    index: u32,
    pose: *const drystack_pose,
) -> drystack_status {
    guard(|| {
        // SAFETY: by contract.
        let s = unsafe { scene_mut(scene)? };
        // SAFETY: NULL or readable by contract.
        let p = unsafe { pose.as_ref() }.ok_or_else(|| Failure::null("pose"))?;
        let p = Pose {
            position: p.position,
            orientation_xyzw: p.orientation_xyzw,
        };
        s.scene.set_pose(index as usize, p).map_err(|e| {
            let status = match e {
                SceneError::NoRock { .. } => drystack_status::DRYSTACK_ERR_OUT_OF_RANGE,
                _ => drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
            };
            Failure::new(status, e.to_string())
        })
    })
}

/// The sampled outcomes of the scene's last plan (`drystack_scene_plan` or
/// `_plan_faces`): with robust planning (`drystack_planner_config_set_robust`
/// or the `"lookahead-robust"` preset, under a placement-error model) the
/// mean and standard deviation of the chosen placement's score over its
/// sampled executions; `samples` 0 when the plan simulated each proposal
/// once. Before any plan it is `DRYSTACK_ERR_STATE`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_STATE`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `scene` a live scene; `out` writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_scene_last_spread(
    scene: *const drystack_scene,
    out: *mut drystack_spread,
) -> drystack_status {
    guard(|| {
        let scene = check(scene, Kind::Scene, "scene")?;
        // SAFETY: a live scene (checked), used from one thread at a time by contract.
        let s = unsafe { &*scene };
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        let spread = s.last_spread.ok_or_else(|| {
            Failure::new(
                drystack_status::DRYSTACK_ERR_STATE,
                "the scene has not planned yet: call drystack_scene_plan first",
            )
        })?;
        let r = match spread.1 {
            Some(p) => drystack_spread {
                mean: p.mean,
                std: p.std,
                samples: p.samples as u32,
            },
            None => drystack_spread {
                mean: spread.0,
                std: 0.0,
                samples: 0,
            },
        };
        // SAFETY: non-NULL and writable by contract.
        unsafe { out.write(r) };
        Ok(())
    })
}

/// The number of rocks in the scene.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `scene` a live scene; `out` writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_scene_rock_count(
    scene: *const drystack_scene,
    out: *mut u32,
) -> drystack_status {
    guard(|| {
        let scene = check(scene, Kind::Scene, "scene")?;
        // SAFETY: a live scene (checked), used from one thread at a time by contract.
        let s = unsafe { &*scene };
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        // SAFETY: non-NULL and writable by contract.
        unsafe { out.write(s.scene.rocks().len() as u32) };
        Ok(())
    })
}

/// Plans where to place `rocks[0]`, the rock in the gripper: `rocks[1..n]`
/// are the next rocks the controller will place, if it knows them (its
/// scanned pile), and with `drystack_planner_config_set_choose_rock` the
/// planner may pick any of the n instead. The planner proposes its
/// proposer's best placements at each of the configuration's yaws,
/// simulates each on a copy of the scene with the other known rocks
/// (`rocks[1..n]`) placed after it, then stand-ins up to the configuration's
/// depth, and answers with the best (`config`
/// NULL: the defaults). A placement whose simulation blew up is still an
/// answer: `DRYSTACK_OK` with `truncated` 1 (the one rule for a blow-up,
/// as in `drystack_env_step` and `drystack_drop`). The scene itself does not
/// change: add the rock with its measured resting pose once it is placed.
/// The simulations run on rayon's global pool (all cores, or
/// `RAYON_NUM_THREADS`). A scene without a goal is `DRYSTACK_ERR_STATE`;
/// bad settings `DRYSTACK_ERR_INVALID_ARGUMENT`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_OUT_OF_RANGE`, `DRYSTACK_ERR_PHYSICS`, `DRYSTACK_ERR_STATE`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `scene` a live scene; `rocks` `n_rocks` live rock pointers; `config`
/// NULL or from `drystack_planner_config_new`; `out` writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_scene_plan(
    scene: *mut drystack_scene,
    rocks: *const *const super::rock::drystack_rock,
    n_rocks: usize,
    config: *const drystack_planner_config,
    out: *mut drystack_placement,
) -> drystack_status {
    guard(|| {
        // SAFETY: by contract.
        let s = unsafe { scene_mut(scene)? };
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        if n_rocks == 0 {
            return Err(invalid("n_rocks must be at least 1 (the rock to place)"));
        }
        // SAFETY: n_rocks live rock pointers by contract.
        let queue = unsafe { super::rock::rock_list(rocks, n_rocks, "rocks")? };
        // SAFETY: NULL or a live planner configuration by contract.
        let p = unsafe { planner_config_or_default(config)? };
        need_goal(s)?;
        let planner = p.lookahead(n_rocks);
        let planner = Lookahead::new(planner, p.seed)?;
        let planned = s.scene.plan(queue, &planner)?;
        s.last_spread = Some((planned.score, planned.spread));
        let placement = placement_of(&planned, s.scene.site());
        // SAFETY: non-NULL and writable by contract.
        unsafe { out.write(placement) };
        Ok(())
    })
}

/// Plans where, and on which face, to place `rock`, a scan whose frame is
/// the scanner's: the planner tries it on each of its `faces` most probable
/// stable poses (`drystack_rock_stable_poses`) at every yaw and simulates
/// each proposal as `drystack_scene_plan` does (`config` NULL: the
/// defaults; `choose_rock` is refused here). `*out` is the answer for the
/// rock as given: its `pose` is the centre of mass's placing pose, face
/// turn and yaw included, for `drystack_scene_add_rock(scene, rock, ...)`
/// once it rests; `*face` (may be NULL) which stable pose it goes down on,
/// 0 the most probable; `*source_pose` (may be NULL) the same pose as the
/// 6-DoF pose of the scan's frame (`drystack_rock_source_pose`). A scene
/// without a goal is `DRYSTACK_ERR_STATE`; `faces` 0 or bad settings
/// `DRYSTACK_ERR_INVALID_ARGUMENT`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_OUT_OF_RANGE`, `DRYSTACK_ERR_PHYSICS`, `DRYSTACK_ERR_STATE`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `scene` a live scene; `rock` a live rock; `config` NULL or from
/// `drystack_planner_config_new`; `out` writable; `face` and `source_pose`
/// NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_scene_plan_faces(
    scene: *mut drystack_scene,
    rock: *const super::rock::drystack_rock,
    faces: u32,
    config: *const drystack_planner_config,
    out: *mut drystack_placement,
    face: *mut u32,
    source_pose: *mut drystack_pose,
) -> drystack_status {
    guard(|| {
        // SAFETY: by contract.
        let s = unsafe { scene_mut(scene)? };
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        if faces == 0 {
            return Err(invalid("faces must be at least 1"));
        }
        // SAFETY: a live rock by contract.
        let r = unsafe { super::rock::rock_ref(rock)? }.clone();
        // SAFETY: NULL or a live planner configuration by contract.
        let p = unsafe { planner_config_or_default(config)? };
        need_goal(s)?;
        let planner = Lookahead::new(p.lookahead(1), p.seed)?;
        let plan = s
            .scene
            .plan_faces(&r, faces as usize, Vec::new(), &planner)?;
        // SAFETY: out non-NULL and writable, face and source_pose NULL or writable, by contract.
        unsafe { answer_faced(s, &plan, out, face, source_pose) };
        Ok(())
    })
}

/// `DRYSTACK_ERR_STATE` for a scene without a goal.
fn need_goal(s: &drystack_scene) -> Result<(), Failure> {
    if s.scene.goal().is_none() {
        return Err(Failure::new(
            drystack_status::DRYSTACK_ERR_STATE,
            "the scene has no goal: call drystack_scene_set_goal first",
        ));
    }
    Ok(())
}

/// Plans which stone of a pile goes next, on which face, at what yaw and
/// where: `rocks` are the `n_rocks` stones not yet placed (scans, each in
/// its file's frame), tried each on its `faces` most probable stable poses.
/// A dry pass on the maps alone (the cross-correlation baseline's place for
/// each stone and face at each yaw, scored by the IoU it would give) keeps
/// the `keep` most promising (stone, face) forms (0: the default, 1), and
/// only those are simulated, each at every yaw, as `drystack_scene_plan`
/// simulates (`config` NULL: the defaults; `choose_rock` is refused). `out->rock`
/// is the chosen stone's index in `rocks`, `out->pose` its centre of mass's
/// placing pose for the stone as given (face turn and yaw included);
/// `*face` (may be NULL) the stable pose it goes down on, 0 the most
/// probable; `*source_pose` (may be NULL) the same pose as the 6-DoF pose of
/// the scan's frame. The scene does not change. Returns `DRYSTACK_OK`;
/// `DRYSTACK_ERR_NULL_POINTER` for a NULL `scene`, `rocks`, `rocks[k]` or
/// `out`; `DRYSTACK_ERR_HANDLE` for a handle that is not live;
/// `DRYSTACK_ERR_INVALID_ARGUMENT` for `n_rocks` or `faces` 0 or bad
/// settings; `DRYSTACK_ERR_STATE` for a scene without a goal;
/// `DRYSTACK_ERR_PHYSICS` or `DRYSTACK_ERR_INTERNAL` when planning fails.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_INVALID_ARGUMENT`,
/// `DRYSTACK_ERR_OUT_OF_RANGE`, `DRYSTACK_ERR_PHYSICS`, `DRYSTACK_ERR_STATE`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `scene` a live scene; `rocks` `n_rocks` live rock pointers; `config` NULL
/// or from `drystack_planner_config_new`; `out` writable; `face` and
/// `source_pose` NULL or writable.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn drystack_scene_plan_pile(
    scene: *mut drystack_scene,
    rocks: *const *const super::rock::drystack_rock,
    n_rocks: usize,
    faces: u32,
    keep: u32,
    config: *const drystack_planner_config,
    out: *mut drystack_placement,
    face: *mut u32,
    source_pose: *mut drystack_pose,
) -> drystack_status {
    guard(|| {
        // SAFETY: by contract.
        let s = unsafe { scene_mut(scene)? };
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        if n_rocks == 0 || faces == 0 {
            return Err(invalid(format!(
                "n_rocks and faces must be at least 1, got {n_rocks} and {faces}"
            )));
        }
        // SAFETY: n_rocks live rock pointers by contract.
        let pile = unsafe { super::rock::rock_list(rocks, n_rocks, "rocks")? };
        // SAFETY: NULL or a live planner configuration by contract.
        let p = unsafe { planner_config_or_default(config)? };
        need_goal(s)?;
        let planner = Lookahead::new(p.lookahead(1), p.seed)?;
        let keep = match keep {
            0 => crate::plan::pile::PILE_KEEP,
            k => k as usize,
        };
        let plan = s.scene.plan_pile(&pile, faces as usize, keep, &planner)?;
        // SAFETY: out non-NULL and writable, face and source_pose NULL or writable, by contract.
        unsafe { answer_faced(s, &plan, out, face, source_pose) };
        Ok(())
    })
}

/// The scene's site (`drystack_env_config_set_site`): pixel side (m),
/// overhead rows and columns, object-map side (px) and highest height (m).
/// Any output may be NULL to skip it.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_HANDLE`;
/// `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `scene` a live scene; each non-NULL output writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_scene_site(
    scene: *mut drystack_scene,
    pixel: *mut f64,
    rows: *mut usize,
    cols: *mut usize,
    object_pixels: *mut usize,
    max_z: *mut f64,
) -> drystack_status {
    guard(|| {
        // SAFETY: by contract.
        let s = unsafe { scene_mut(scene)? };
        // SAFETY: each non-NULL output writable by contract.
        unsafe {
            super::config::write_site(s.scene.site(), pixel, rows, cols, object_pixels, max_z)
        };
        Ok(())
    })
}

/// IoU of the rocks in the scene with its goal (the thesis's metric, at the
/// scene's site). A scene without a goal is `DRYSTACK_ERR_STATE`.
///
/// Statuses: `DRYSTACK_OK`, `DRYSTACK_ERR_NULL_POINTER`, `DRYSTACK_ERR_STATE`,
/// `DRYSTACK_ERR_HANDLE`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `scene` a live scene; `out` writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_scene_iou(
    scene: *mut drystack_scene,
    out: *mut f64,
) -> drystack_status {
    guard(|| {
        // SAFETY: by contract.
        let s = unsafe { scene_mut(scene)? };
        if out.is_null() {
            return Err(Failure::null("out"));
        }
        let iou = s.scene.iou().ok_or_else(|| {
            Failure::new(
                drystack_status::DRYSTACK_ERR_STATE,
                "the scene has no goal: call drystack_scene_set_goal first",
            )
        })?;
        // SAFETY: non-NULL and writable by contract.
        unsafe { out.write(iou) };
        Ok(())
    })
}

/// Records `plan` as the scene's last and writes its answer: the placement,
/// the face it goes down on and the scan frame's pose.
///
/// # Safety
/// `out` non-NULL and writable; `face` and `source_pose` NULL or writable.
unsafe fn answer_faced(
    s: &mut drystack_scene,
    plan: &ScenePlacement,
    out: *mut drystack_placement,
    face: *mut u32,
    source_pose: *mut drystack_pose,
) {
    s.last_spread = Some((plan.score, plan.spread));
    let placement = placement_of(plan, s.scene.site());
    // SAFETY: as this function's contract.
    unsafe {
        out.write(placement);
        if !face.is_null() {
            face.write(plan.face.unwrap_or(0) as u32);
        }
        if !source_pose.is_null() {
            source_pose.write(plan.source_pose.into());
        }
    }
}

/// The C form of a plan's answer.
fn placement_of(p: &ScenePlacement, site: &crate::env::Site) -> drystack_placement {
    let (i, j) = p.pixel;
    drystack_placement {
        rock: p.rock as u32,
        pose: p.pose.into(),
        yaw: p.yaw,
        action: site.flat(i, j) as u32,
        predicted_rest: p
            .prediction
            .map_or_else(Default::default, |p| p.rest.into()),
        predicted_iou: p.prediction.map_or(0.0, |p| p.iou),
        predicted_ad: p.prediction.map_or(0.0, |p| p.ad),
        truncated: i32::from(p.prediction.is_none()),
        score: p.score,
        proposals: p.proposals as u32,
    }
}

/// Frees a scene. NULL, and a pointer that is not a live scene (freed
/// already), are accepted and ignored.
///
/// # Safety
/// `scene` must be NULL or from `drystack_scene_new`.
#[no_mangle]
pub unsafe extern "C" fn drystack_scene_free(scene: *mut drystack_scene) {
    guard_free(|| {
        // SAFETY: scenes are handed out as drystack_scene only.
        drop(unsafe { take_back(scene, Kind::Scene) });
    });
}
