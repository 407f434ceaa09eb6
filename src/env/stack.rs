//! `StackEnv`: the thesis's stacking environment with a Gymnasium-style API.

use super::goal::Goal;
use super::metrics::{
    average_discount, discounted_iou, discounted_occupancy, iou, occupancy_ratio,
};
use super::observe::{
    object_map, placing_position, OverheadRaster, PlacedMesh, ACTION_SIDE, MAX_Z, OBJECT_PIXELS,
    OVERHEAD_PIXELS, PIXEL_SIZE,
};
use super::tinyrender::{reference_object_map, reference_placing_position};
use crate::bullet::{
    PhysicsError, PhysicsSettings, PlaceSettings, Placement, PlacementTask, Pose, World,
};
use crate::rock::{Rock, RockError, RockSet};
use ndarray::Array2;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Where a new rock waits before it is placed: stackrl's spawn position
/// (0, 0, max_z + 0.125) m with identity orientation, for the mesh frame.
pub const SPAWN_POSITION: [f64; 3] = [0.0, 0.0, 0.5];

/// Which metric the reward is the increment of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum RewardMetric {
    /// Intersection over union with the goal.
    Iou,
    /// Occupancy ratio of the goal.
    Or,
    /// Discounted IoU.
    Diou,
    /// Discounted occupancy ratio.
    Dor,
}

/// Every parameter of the environment. `EnvConfig::default()` is the
/// thesis's evaluation setting.
#[derive(Clone, Debug)]
pub struct EnvConfig {
    /// Rocks per episode, T.
    pub episode_length: usize,
    /// Area of the goal over the map's area.
    pub goal_ratio: f64,
    /// The reward's metric.
    pub reward_metric: RewardMetric,
    /// Reward scale: 1 for evaluation, T for training.
    pub reward_scale: f64,
    /// The rocks episodes draw from (the thesis evaluates on the held-out standard rocks).
    pub rocks: RockSet,
    /// Engine settings (time step 0.01 s by default).
    pub physics: PhysicsSettings,
    /// Placing procedure settings.
    pub place: PlaceSettings,
    /// Compute the placing formula's heights as the original does, bit for
    /// bit ([`super::tinyrender`]: PyBullet's TinyRenderer and stackrl's
    /// float32 conversion, over the 32 × 32 window the action covers). Off:
    /// the exact rasterised heights, which differ from the original's by up
    /// to about 1e-4 m. Observations use the exact maps either way.
    pub reference_heights: bool,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            episode_length: 30,
            goal_ratio: 0.25,
            reward_metric: RewardMetric::Iou,
            reward_scale: 1.0,
            rocks: RockSet::standard().test(),
            physics: PhysicsSettings::default(),
            place: PlaceSettings::default(),
            reference_heights: true,
        }
    }
}

/// What the agent sees: the overhead map o, the goal map g (128 × 128) and
/// the next rock's bottom view n (32 × 32), in metres, rows along x.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// Overhead elevation map, m.
    pub overhead: Array2<f32>,
    /// Goal map, m.
    pub goal: Array2<f32>,
    /// Object (bottom-view) map of the rock to place next, m; zeros after the last rock.
    pub object: Array2<f32>,
}

impl Observation {
    /// The maps as bytes: value · 255 / max(max_z, 0.125), clipped to [0, 255].
    pub fn to_u8(&self) -> [Array2<u8>; 3] {
        let s = 255.0 / MAX_Z.max(0.125) as f32;
        let f = |a: &Array2<f32>| a.mapv(|v| (v * s).round().clamp(0.0, 255.0) as u8);
        [f(&self.overhead), f(&self.goal), f(&self.object)]
    }
}

/// An action: a flat index `i·97 + j` or its (i, j).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// Flat index < 9409.
    Flat(usize),
    /// Row i and column j, each < 97.
    Pixel(usize, usize),
}

impl Action {
    /// (i, j) when in range.
    pub fn pixel(self) -> Option<(usize, usize)> {
        match self {
            Action::Flat(a) if a < ACTION_SIDE * ACTION_SIDE => {
                Some((a / ACTION_SIDE, a % ACTION_SIDE))
            }
            Action::Pixel(i, j) if i < ACTION_SIDE && j < ACTION_SIDE => Some((i, j)),
            _ => None,
        }
    }
}

/// Metrics and bookkeeping after a step.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Info {
    /// Steps taken in the episode, t.
    pub t: usize,
    /// IoU_t.
    pub iou: f64,
    /// AD_t.
    pub ad: f64,
    /// DIoU_t.
    pub diou: f64,
    /// The pose given to the pose reset (placing formula).
    pub placing_pose: Option<Pose>,
    /// The pose after the controlled descent.
    pub placed_pose: Option<Pose>,
    /// Controlled-phase steps of the last placement.
    pub steps_controlled: u64,
    /// Free-phase steps of the last placement.
    pub steps_free: u64,
    /// Rocks whose centre of mass is outside the 0.5 m map.
    pub rocks_outside: usize,
    /// Rocks whose centre of mass lies over the goal.
    pub rocks_in_goal: usize,
    /// Why the episode was truncated, when it was.
    pub truncation: Option<String>,
}

/// The result of [`StackEnv::step`].
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The next observation.
    pub observation: Observation,
    /// Increment of the reward metric, times the scale.
    pub reward: f64,
    /// The episode placed its T rocks.
    pub terminated: bool,
    /// The episode ended early (physics blow-up or time limit); see `info.truncation`.
    pub truncated: bool,
    /// Metrics.
    pub info: Info,
}

/// Errors of the environment API.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// The action is not a placement on the map.
    #[error("action out of range: {0:?} (flat < 9409, or i, j < 97)")]
    Action(Action),
    /// `step` before `reset` or after the episode ended.
    #[error("the episode is over (or was never started); call reset")]
    EpisodeOver,
    /// A vectorised step got a different number of actions than environments.
    #[error("{got} actions for {expected} environments")]
    ActionCount {
        /// Environments.
        expected: usize,
        /// Actions given.
        got: usize,
    },
    /// The rock set has no rock.
    #[error("the rock set is empty")]
    NoRocks,
    /// A rock could not be made or read.
    #[error("{0}")]
    Rock(#[from] RockError),
    /// The physics could not be set up.
    #[error("{0}")]
    Physics(#[from] PhysicsError),
    /// [`StackEnv::set_upcoming`] got more rocks than the episode has left.
    #[error("{got} upcoming rocks given; the episode places {room} after the next")]
    Upcoming {
        /// Rocks the episode places after the next one.
        room: usize,
        /// Rocks given.
        got: usize,
    },
    /// [`StackEnv::choose_next`] was asked for a rock past the episode's end.
    #[error("rock {offset} of the queue asked for; the episode has {left} left to place")]
    Choice {
        /// The offset asked for.
        offset: usize,
        /// Rocks left to place, the next one included.
        left: usize,
    },
    /// [`StackEnv::reset_with_scene`] got a scene it cannot build.
    #[error("scene: {0}")]
    Scene(String),
    /// [`StackEnv::fork`] between a placement's start and its end.
    #[error("a placement is under way")]
    Pending,
    /// A placing yaw that is not a finite angle.
    #[error("the placing yaw must be finite, got {0} rad")]
    Yaw(f64),
    /// Environment `0` of a vectorised step refused its action (nothing moved).
    #[error("environment {0}: {1}")]
    InEnv(usize, Box<EnvError>),
}

/// An environment's state without its physics world ([`StackEnv::snapshot`]):
/// `Sync`, so that planner threads make their forks from one snapshot.
#[derive(Clone, Debug)]
pub struct Snapshot {
    config: EnvConfig,
    rng: ChaCha8Rng,
    goal: Goal,
    episode: Vec<usize>,
    placed_rocks: Vec<Rock>,
    poses: Vec<Pose>,
    placed_poses: Vec<Pose>,
    metric: f64,
    t: usize,
    over: bool,
    overhead_cache: Option<Vec<f64>>,
}

impl Snapshot {
    /// Makes the forks run with other physics settings (e.g. the fast mode's
    /// for a planner's trial placements). The placed rocks keep their poses.
    pub fn set_physics(&mut self, physics: PhysicsSettings) {
        self.config.physics = physics;
    }

    /// A new environment in this state ([`StackEnv::fork`]): a new physics
    /// world holding the placed rocks at their poses, at rest.
    pub fn fork(&self) -> Result<StackEnv, EnvError> {
        let mut world = World::new(self.config.physics.clone())?;
        let mut bodies = Vec::with_capacity(self.placed_rocks.len());
        for (rock, pose) in self.placed_rocks.iter().zip(&self.poses) {
            // add_hull takes the mesh frame's pose; reset_pose the centre of mass's.
            let b = world.add_hull(&rock.hull_body()?, *pose)?;
            world.reset_pose(b, *pose)?;
            bodies.push(b);
        }
        Ok(StackEnv {
            config: self.config.clone(),
            world,
            rng: self.rng.clone(),
            goal: self.goal,
            episode: self.episode.clone(),
            placed_rocks: self.placed_rocks.clone(),
            bodies,
            placed_poses: self.placed_poses.clone(),
            metric: self.metric,
            t: self.t,
            over: self.over,
            overhead_cache: self.overhead_cache.clone(),
            raster: Default::default(),
            pending: None,
        })
    }
}

/// The stacking environment. `Send`; one per thread.
pub struct StackEnv {
    config: EnvConfig,
    world: World,
    rng: ChaCha8Rng,
    goal: Goal,
    episode: Vec<usize>,
    placed_rocks: Vec<Rock>,
    bodies: Vec<crate::bullet::Body>,
    placed_poses: Vec<Pose>,
    metric: f64,
    t: usize,
    over: bool,
    /// Overhead map of the scene as the last reset or step left it; `None`
    /// after anything else may have moved the rocks.
    overhead_cache: Option<Vec<f64>>,
    /// Per-rock patches of the overhead map, redrawn only for rocks that moved.
    raster: std::cell::RefCell<OverheadRaster>,
    /// The placement begun by [`StackEnv::begin_step`] and its placing pose.
    pending: Option<(Pose, Result<PlacementTask, PhysicsError>)>,
}

impl StackEnv {
    /// Creates an environment; call [`StackEnv::reset`] before stepping.
    pub fn new(config: EnvConfig) -> Result<StackEnv, EnvError> {
        if config.rocks.is_empty() {
            return Err(EnvError::NoRocks);
        }
        let world = World::new(config.physics.clone())?;
        Ok(StackEnv {
            config,
            world,
            rng: ChaCha8Rng::seed_from_u64(0),
            goal: Goal {
                u0: 0,
                v0: 0,
                u1: 0,
                v1: 0,
                rows: OVERHEAD_PIXELS,
                cols: OVERHEAD_PIXELS,
            },
            episode: Vec::new(),
            placed_rocks: Vec::new(),
            bodies: Vec::new(),
            placed_poses: Vec::new(),
            metric: 0.0,
            t: 0,
            overhead_cache: None,
            raster: Default::default(),
            pending: None,
            over: true,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// The physics world (for tools and benchmarks).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The physics world, mutably (for tools and benchmarks; stepping it
    /// outside [`StackEnv::step`] changes the scene).
    pub fn world_mut(&mut self) -> &mut World {
        self.overhead_cache = None;
        &mut self.world
    }

    /// A copy of the environment as it is now, for trying placements without
    /// touching this one: the same settings, goal, episode, counters and
    /// random stream, and a new physics world holding the placed rocks at
    /// their current poses, at rest. Stepping the copy predicts a step here
    /// rather than repeating it bit for bit: Bullet's contact caches and the
    /// rocks' residual speeds start afresh (`drystack bench fork` measures
    /// the difference). Refused while a placement is under way.
    pub fn fork(&self) -> Result<StackEnv, EnvError> {
        self.snapshot()?.fork()
    }

    /// What [`StackEnv::fork`] copies, without a physics world: a value
    /// that threads may share, so that each makes its own forks.
    pub fn snapshot(&self) -> Result<Snapshot, EnvError> {
        if self.pending.is_some() {
            return Err(EnvError::Pending);
        }
        Ok(Snapshot {
            config: self.config.clone(),
            rng: self.rng.clone(),
            goal: self.goal,
            episode: self.episode.clone(),
            placed_rocks: self.placed_rocks.clone(),
            poses: self.current_poses()?,
            placed_poses: self.placed_poses.clone(),
            metric: self.metric,
            t: self.t,
            over: self.over,
            overhead_cache: self.overhead_cache.clone(),
        })
    }

    /// Recomputes the current observation (maps of the scene as it is now).
    pub fn observation(&self) -> Result<Observation, EnvError> {
        let overhead = self.overhead(&self.current_poses()?);
        self.observation_with(&overhead)
    }

    /// The current goal.
    pub fn goal(&self) -> Goal {
        self.goal
    }

    /// Starts an episode: an empty scene, T rocks drawn from the set (without
    /// replacement when it has at least T), a new goal. A seed makes the
    /// episode reproducible bit for bit; `None` continues the current stream.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<(Observation, Info), EnvError> {
        if let Some(s) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(s);
        }
        let n = self.config.rocks.len();
        let t = self.config.episode_length;
        let episode: Vec<usize> = if n >= t {
            let mut all: Vec<usize> = (0..n).collect();
            // rand's partial_shuffle permutes the *end* of the slice and
            // returns it first; the rest is left nearly in order.
            let (drawn, _) = all.partial_shuffle(&mut self.rng, t);
            drawn.to_vec()
        } else {
            (0..t).map(|_| self.rng.random_range(0..n)).collect()
        };
        let goal = Goal::sample(
            &mut self.rng,
            OVERHEAD_PIXELS,
            OBJECT_PIXELS,
            self.config.goal_ratio,
        );
        self.start(episode, goal)
    }

    /// Starts an episode with a given rock list (indices into the rock set)
    /// and goal, e.g. to replay a recorded one.
    pub fn reset_with(
        &mut self,
        rocks: Vec<usize>,
        goal: Goal,
    ) -> Result<(Observation, Info), EnvError> {
        if let Some(&bad) = rocks.iter().find(|&&k| k >= self.config.rocks.len()) {
            return Err(EnvError::Rock(RockError::Index {
                index: bad,
                len: self.config.rocks.len(),
            }));
        }
        self.start(rocks, goal)
    }

    /// Starts an episode in a scene that is already built: `rocks` (indices
    /// into the rock set) is the whole episode, and its first
    /// `resting.len()` rocks stand at `resting` (centre-of-mass poses, m and
    /// unit quaternions), at rest, counted as placed there (a rock that
    /// moves later is discounted from that pose). The next step places
    /// `rocks[resting.len()]`. For a controller that knows the structure it
    /// has built and asks where to place the next rock.
    pub fn reset_with_scene(
        &mut self,
        rocks: Vec<usize>,
        goal: Goal,
        resting: &[Pose],
    ) -> Result<(Observation, Info), EnvError> {
        if resting.len() > rocks.len() {
            return Err(EnvError::Scene(format!(
                "{} resting poses for an episode of {} rocks",
                resting.len(),
                rocks.len()
            )));
        }
        if goal.u0 >= goal.u1 || goal.v0 >= goal.v1 || goal.u1 > goal.rows || goal.v1 > goal.cols {
            return Err(EnvError::Scene(format!(
                "the goal {goal:?} is empty or off the map"
            )));
        }
        for (k, p) in resting.iter().enumerate() {
            if !p.is_finite_unit() {
                return Err(EnvError::Scene(format!(
                    "resting pose {k} is not a finite position and unit quaternion: {p:?}"
                )));
            }
        }
        let (_, info) = self.reset_with(rocks, goal)?;
        for &pose in resting {
            let rock = self.next_rock()?.ok_or(EnvError::EpisodeOver)?.clone();
            // add_hull takes the mesh frame's pose; reset_pose the centre of mass's.
            let body = self.world.add_hull(&rock.hull_body()?, pose)?;
            self.world.reset_pose(body, pose)?;
            self.placed_rocks.push(rock);
            self.bodies.push(body);
            self.placed_poses.push(pose);
            self.t += 1;
        }
        self.over = self.t >= self.episode.len();
        let current = self.current_poses()?;
        let overhead = self.overhead(&current);
        let t_len = self.config.episode_length;
        self.metric = self.reward_metric_value(
            &overhead,
            &current,
            iou(&overhead, &self.goal),
            discounted_iou(&self.placed_poses, &current, &self.goal, t_len),
        );
        let observation = self.observation_with(&overhead)?;
        self.overhead_cache = Some(overhead);
        Ok((observation, Info { t: self.t, ..info }))
    }

    /// Lets the next step place the rock `offset` places further down the
    /// episode's queue (0: the next one, unchanged) by swapping the two in
    /// the episode's order: a robot picking which of its scanned rocks to
    /// place. The episode's rocks stay the same; only their order changes.
    pub fn choose_next(&mut self, offset: usize) -> Result<(), EnvError> {
        if self.over {
            return Err(EnvError::EpisodeOver);
        }
        if self.pending.is_some() {
            return Err(EnvError::Pending);
        }
        let left = self.episode.len() - self.t;
        if offset >= left {
            return Err(EnvError::Choice { offset, left });
        }
        self.episode.swap(self.t, self.t + offset);
        Ok(())
    }

    fn start(&mut self, episode: Vec<usize>, goal: Goal) -> Result<(Observation, Info), EnvError> {
        self.world.reset()?;
        self.goal = goal;
        self.episode = episode;
        self.placed_rocks.clear();
        self.bodies.clear();
        self.placed_poses.clear();
        self.raster.get_mut().clear();
        self.pending = None;
        self.metric = 0.0;
        self.t = 0;
        self.over = self.episode.is_empty();
        let overhead = self.overhead(&[]);
        let observation = self.observation_with(&overhead)?;
        self.overhead_cache = Some(overhead);
        Ok((observation, Info::default()))
    }

    fn current_poses(&self) -> Result<Vec<Pose>, EnvError> {
        Ok(self
            .bodies
            .iter()
            .map(|&b| self.world.pose(b))
            .collect::<Result<_, _>>()?)
    }

    fn placed_meshes(&self, poses: &[Pose]) -> Vec<PlacedMesh<'_>> {
        PlacedMesh::scene(&self.placed_rocks, poses)
    }

    /// The current centre-of-mass poses of the rocks placed so far, in
    /// placing order (m, unit quaternions x, y, z, w).
    pub fn poses(&self) -> Result<Vec<Pose>, EnvError> {
        self.current_poses()
    }

    /// The rocks placed so far, at their current poses (for drawing the scene).
    pub fn scene(&self) -> Result<Vec<PlacedMesh<'_>>, EnvError> {
        Ok(self.placed_meshes(&self.current_poses()?))
    }

    /// How many rocks the last overhead map rasterised again (the others had not moved).
    pub fn overhead_redrawn(&self) -> usize {
        self.raster.borrow().redrawn()
    }

    fn overhead(&self, poses: &[Pose]) -> Vec<f64> {
        self.raster.borrow_mut().map(&self.placed_meshes(poses))
    }

    /// The episode's rocks: indices into the configuration's rock set, in placing order.
    pub fn episode_rocks(&self) -> &[usize] {
        &self.episode
    }

    /// Rocks placed so far in the episode, t.
    pub fn placed(&self) -> usize {
        self.t
    }

    /// Replaces the rocks the episode places after the next one (indices
    /// into the rock set, from position t + 1 on) with `rocks`, keeping the
    /// episode's length; for a planner's fork, which must not know the rocks
    /// to come. `rocks` may be shorter than what remains (the rest stay).
    pub fn set_upcoming(&mut self, rocks: &[usize]) -> Result<(), EnvError> {
        if let Some(&bad) = rocks.iter().find(|&&k| k >= self.config.rocks.len()) {
            return Err(EnvError::Rock(RockError::Index {
                index: bad,
                len: self.config.rocks.len(),
            }));
        }
        let from = self.t + 1;
        let room = self.episode.len().saturating_sub(from);
        if rocks.len() > room {
            return Err(EnvError::Upcoming {
                room,
                got: rocks.len(),
            });
        }
        self.episode[from..from + rocks.len()].copy_from_slice(rocks);
        Ok(())
    }

    /// The rock the next step places; `None` once the episode has placed all its rocks.
    pub fn next_rock(&self) -> Result<Option<&Rock>, EnvError> {
        match self.episode.get(self.t) {
            Some(&k) => Ok(Some(self.config.rocks.get(k)?)),
            None => Ok(None),
        }
    }

    /// The observation of a scene whose overhead map is `overhead`.
    fn observation_with(&self, overhead: &[f64]) -> Result<Observation, EnvError> {
        let to2 = |v: Vec<f64>, n: usize| {
            Array2::from_shape_vec((n, n), v.into_iter().map(|x| x as f32).collect())
                .unwrap_or_else(|_| unreachable!("map sizes are fixed"))
        };
        let object = match self.next_rock()? {
            Some(r) => object_map(&r.mesh),
            None => vec![0.0; OBJECT_PIXELS * OBJECT_PIXELS],
        };
        Ok(Observation {
            overhead: to2(overhead.to_vec(), OVERHEAD_PIXELS),
            goal: to2(self.goal.map(), OVERHEAD_PIXELS),
            object: to2(object, OBJECT_PIXELS),
        })
    }

    /// Places the next rock at `action` and simulates until everything rests.
    pub fn step(&mut self, action: Action) -> Result<Step, EnvError> {
        self.step_with_pose(action, None)
    }

    /// [`StackEnv::step`] with the rock turned by `yaw` (rad, counter-
    /// clockwise seen from above) about the vertical through its centre of
    /// mass before it is placed: the placing formula works on the turned
    /// rock's object map ([`StackEnv::object_map_at`]) and the rock goes
    /// down at that orientation. Yaw 0 is [`StackEnv::step`] bit for bit.
    pub fn step_with_yaw(&mut self, action: Action, yaw: f64) -> Result<Step, EnvError> {
        let prepared = self.prepare_turned_step(action, None, yaw)?;
        self.step_prepared(prepared)
    }

    /// The object map (m, 32 × 32, as in observations) of the next rock
    /// turned by `yaw` (rad) about the vertical through its centre of mass;
    /// yaw 0 is the observation's object map. `None` once the episode has
    /// placed all its rocks.
    pub fn object_map_at(&self, yaw: f64) -> Result<Option<Array2<f32>>, EnvError> {
        self.queued_object_map(0, yaw)
    }

    /// The rock `offset` places down the episode's queue (0: the next one);
    /// `None` past the episode's end.
    pub fn queued_rock(&self, offset: usize) -> Result<Option<&Rock>, EnvError> {
        match self.episode.get(self.t + offset) {
            Some(&k) => Ok(Some(self.config.rocks.get(k)?)),
            None => Ok(None),
        }
    }

    /// [`StackEnv::object_map_at`] for the rock `offset` places down the
    /// queue ([`StackEnv::queued_rock`]), as it would look placed next.
    pub fn queued_object_map(
        &self,
        offset: usize,
        yaw: f64,
    ) -> Result<Option<Array2<f32>>, EnvError> {
        if !yaw.is_finite() {
            return Err(EnvError::Yaw(yaw));
        }
        let Some(rock) = self.queued_rock(offset)? else {
            return Ok(None);
        };
        let map = object_map(&turned(rock, yaw));
        Ok(Some(
            Array2::from_shape_vec(
                (OBJECT_PIXELS, OBJECT_PIXELS),
                map.into_iter().map(|x| x as f32).collect(),
            )
            .unwrap_or_else(|_| unreachable!("map sizes are fixed")),
        ))
    }

    /// [`StackEnv::step`], optionally forcing the placing pose (e.g. a
    /// recorded one) instead of the placing formula's.
    pub fn step_with_pose(
        &mut self,
        action: Action,
        forced: Option<Pose>,
    ) -> Result<Step, EnvError> {
        let prepared = self.prepare_step(action, forced)?;
        self.step_prepared(prepared)
    }

    /// Runs a step that [`StackEnv::prepare_step`] accepted, to its end.
    pub(crate) fn step_prepared(&mut self, prepared: PreparedStep) -> Result<Step, EnvError> {
        self.begin_step(prepared)?;
        loop {
            if let Some(step) = self.advance_step(u64::MAX)? {
                return Ok(step);
            }
        }
    }

    /// Checks `action` and computes its placing pose without changing
    /// anything, so that a vectorised step can refuse a bad action in one
    /// environment before any other moves.
    pub(crate) fn prepare_step(
        &self,
        action: Action,
        forced: Option<Pose>,
    ) -> Result<PreparedStep, EnvError> {
        self.prepare_turned_step(action, forced, 0.0)
    }

    /// [`StackEnv::prepare_step`] for the rock turned by `yaw` (rad).
    pub(crate) fn prepare_turned_step(
        &self,
        action: Action,
        forced: Option<Pose>,
        yaw: f64,
    ) -> Result<PreparedStep, EnvError> {
        if !yaw.is_finite() {
            return Err(EnvError::Yaw(yaw));
        }
        if self.over {
            return Err(EnvError::EpisodeOver);
        }
        let (i, j) = action.pixel().ok_or(EnvError::Action(action))?;
        let rock = self.next_rock()?.ok_or(EnvError::EpisodeOver)?;
        let mesh = turned(rock, yaw);
        let at = |p: [f64; 3]| {
            if yaw == 0.0 {
                Pose::at(p)
            } else {
                let (s, c) = (yaw / 2.0).sin_cos();
                Pose {
                    position: p,
                    orientation_xyzw: [0.0, 0.0, s, c],
                }
            }
        };
        let pose = match forced {
            Some(p) => p,
            None if self.config.reference_heights => {
                let scene = self.placed_meshes(&self.current_poses()?);
                let n = reference_object_map(&mesh, rock.com);
                let p =
                    reference_placing_position(&scene, &n, i, j).ok_or(EnvError::Action(action))?;
                at(p)
            }
            None => {
                let computed;
                // The scene has not moved since the last step rasterised it.
                let o = match &self.overhead_cache {
                    Some(o) => o,
                    None => {
                        computed = self.overhead(&self.current_poses()?);
                        &computed
                    }
                };
                let n = object_map(&mesh);
                let p = placing_position(o, &n, i, j).ok_or(EnvError::Action(action))?;
                at(p)
            }
        };
        Ok(PreparedStep { pose })
    }

    /// Adds the next rock and starts its placement; [`StackEnv::advance_step`] runs it.
    pub(crate) fn begin_step(&mut self, prepared: PreparedStep) -> Result<(), EnvError> {
        let rock = self.next_rock()?.ok_or(EnvError::EpisodeOver)?.clone();
        let pose = prepared.pose;
        let hull = rock.hull_body()?;
        let body = self.world.add_hull(&hull, Pose::at(SPAWN_POSITION))?;
        let task = self.world.begin_place(body, pose, &self.config.place);
        self.placed_rocks.push(rock);
        self.bodies.push(body);
        self.t += 1;
        self.overhead_cache = None;
        self.pending = Some((pose, task));
        Ok(())
    }

    /// The configured reward metric of the scene with `overhead` and
    /// `current` poses, given its IoU_t and DIoU_t (computed already).
    fn reward_metric_value(&self, overhead: &[f64], current: &[Pose], iou: f64, diou: f64) -> f64 {
        let t_len = self.config.episode_length;
        match self.config.reward_metric {
            RewardMetric::Iou => iou,
            RewardMetric::Or => occupancy_ratio(overhead, &self.goal),
            RewardMetric::Diou => diou,
            RewardMetric::Dor => {
                discounted_occupancy(&self.placed_poses, current, &self.goal, t_len)
            }
        }
    }

    /// Runs the placement begun by [`StackEnv::begin_step`] for at most
    /// `max_physics_steps` more physics steps; `Some` with the step once it
    /// has finished.
    pub(crate) fn advance_step(
        &mut self,
        max_physics_steps: u64,
    ) -> Result<Option<Step>, EnvError> {
        let (pose, task) = self.pending.as_mut().ok_or(EnvError::EpisodeOver)?;
        let pose = *pose;
        let result = match task {
            Ok(task) => match task.advance(&mut self.world, max_physics_steps) {
                Ok(None) => return Ok(None),
                Ok(Some(p)) => Ok(p),
                Err(e) => Err(e),
            },
            Err(e) => Err(e.clone()),
        };
        self.pending = None;
        let mut info = Info {
            t: self.t,
            placing_pose: Some(pose),
            ..Info::default()
        };
        let placement: Placement = match result {
            Ok(p) => p,
            Err(e) => {
                // The scene is unusable; end the episode and say why.
                self.over = true;
                self.placed_poses.push(pose);
                info.truncation = Some(e.to_string());
                let observation = self.observation().unwrap_or_else(|_| Observation {
                    overhead: Array2::zeros((OVERHEAD_PIXELS, OVERHEAD_PIXELS)),
                    goal: Array2::zeros((OVERHEAD_PIXELS, OVERHEAD_PIXELS)),
                    object: Array2::zeros((OBJECT_PIXELS, OBJECT_PIXELS)),
                });
                return Ok(Some(Step {
                    observation,
                    reward: 0.0,
                    terminated: false,
                    truncated: true,
                    info,
                }));
            }
        };
        self.placed_poses.push(placement.placed);
        info.placed_pose = Some(placement.placed);
        info.steps_controlled = placement.steps_controlled;
        info.steps_free = placement.steps_free;

        let current = self.current_poses()?;
        let overhead = self.overhead(&current);
        let t_len = self.config.episode_length;
        info.iou = iou(&overhead, &self.goal);
        info.ad = average_discount(&self.placed_poses, &current);
        info.diou = discounted_iou(&self.placed_poses, &current, &self.goal, t_len);
        for p in &current {
            let [x, y, _] = p.position;
            let size = OVERHEAD_PIXELS as f64 * PIXEL_SIZE;
            if !(0.0..size).contains(&x) || !(0.0..size).contains(&y) {
                info.rocks_outside += 1;
            } else if self.goal.contains(
                (x / PIXEL_SIZE).floor() as i64,
                (y / PIXEL_SIZE).floor() as i64,
            ) {
                info.rocks_in_goal += 1;
            }
        }
        let metric = self.reward_metric_value(&overhead, &current, info.iou, info.diou);
        let reward = (metric - self.metric) * self.config.reward_scale;
        self.metric = metric;
        let terminated = self.t >= self.episode.len();
        self.over = terminated;
        let observation = self.observation_with(&overhead)?;
        self.overhead_cache = Some(overhead);
        Ok(Some(Step {
            observation,
            reward,
            terminated,
            truncated: false,
            info,
        }))
    }
}

/// The rock's mesh turned by `yaw` (rad) about the vertical through its
/// centre of mass, in the mesh frame: what the placing formula sees of the
/// rock placed at that yaw (a body at orientation yaw turns about its centre
/// of mass). Yaw 0 borrows the mesh unchanged.
fn turned(rock: &Rock, yaw: f64) -> std::borrow::Cow<'_, crate::rock::TriMesh> {
    if yaw == 0.0 {
        return std::borrow::Cow::Borrowed(&rock.mesh);
    }
    let (s, c) = yaw.sin_cos();
    let [cx, cy, _] = rock.com;
    let vertices = rock
        .mesh
        .vertices
        .iter()
        .map(|v| {
            let (x, y) = (v[0] - cx, v[1] - cy);
            [cx + c * x - s * y, cy + s * x + c * y, v[2]]
        })
        .collect();
    std::borrow::Cow::Owned(crate::rock::TriMesh {
        vertices,
        triangles: rock.mesh.triangles.clone(),
    })
}

/// A checked action and its placing pose ([`StackEnv::prepare_step`]).
pub(crate) struct PreparedStep {
    pose: Pose,
}

impl PreparedStep {
    /// The placing pose (the pose given to the pose reset).
    pub(crate) fn pose(&self) -> Pose {
        self.pose
    }
}
