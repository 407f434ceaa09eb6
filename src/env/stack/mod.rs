//! `StackEnv`: the thesis's stacking environment with a Gymnasium-style API.

mod placing;

use crate::bullet::{PhysicsError, PhysicsSettings, Placement, PlacementTask, Pose, World};
use crate::env::goal::Goal;
use crate::env::metrics::{
    average_discount, discounted_iou, discounted_occupancy, iou, occupancy_ratio,
};
use crate::env::observe::{OverheadRaster, PlacedMesh};
use crate::env::site::Site;
use crate::env::tinyrender::{reference_object_map, reference_placing_position};
use crate::rock::{Rock, RockError};
use ndarray::Array2;
use placing::Pending;
pub(crate) use placing::PreparedStep;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub use crate::env::config::{EnvConfig, RewardMetric, SPAWN_POSITION};
pub use crate::env::error::EnvError;
pub(crate) use crate::env::noise::{noise_stream, Execution};
pub use crate::env::step::{Action, Info, Observation, Step};

/// Everything an environment is besides its physics world: settings,
/// random stream, goal, episode, counters and the placed rocks.
#[derive(Clone, Debug)]
struct EpisodeState {
    config: EnvConfig,
    rng: ChaCha8Rng,
    /// The placement error's stream ([`EnvConfig::placement_noise`]): the
    /// episode's seed on a stream of its own, so that the rocks and the goal
    /// do not depend on whether placing is exact.
    noise_rng: ChaCha8Rng,
    goal: Goal,
    episode: Vec<usize>,
    placed_rocks: Vec<Rock>,
    placed_poses: Vec<Pose>,
    metric: f64,
    t: usize,
    over: bool,
    /// Overhead map of the scene as the last reset or step left it; `None`
    /// after anything else may have moved the rocks.
    overhead_cache: Option<Vec<f64>>,
    /// The scanned ground's heights over the overhead grid, when there is one.
    ground_base: Option<std::sync::Arc<Vec<f64>>>,
}

/// Adds the configuration's scanned ground, if any, to a fresh `world`.
fn add_ground(world: &mut World, config: &EnvConfig) -> Result<(), EnvError> {
    if let Some(g) = &config.ground {
        world.add_mesh(g.physics())?;
    }
    Ok(())
}

/// An environment's state without its physics world ([`StackEnv::snapshot`]):
/// `Sync`, so that planner threads make their forks from one snapshot.
#[derive(Clone, Debug)]
pub struct Snapshot {
    state: EpisodeState,
    /// The placed rocks' current centre-of-mass poses.
    poses: Vec<Pose>,
}

impl Snapshot {
    /// The site's scale.
    pub fn site(&self) -> &Site {
        &self.state.config.site
    }

    /// Makes the forks run with other physics settings (e.g. the fast mode's
    /// for a planner's trial placements). The placed rocks keep their poses.
    pub fn set_physics(&mut self, physics: PhysicsSettings) {
        self.state.config.physics = physics;
    }

    /// A new environment in this state ([`StackEnv::fork`]): a new physics
    /// world holding the placed rocks at their poses, at rest.
    pub fn fork(&self) -> Result<StackEnv, EnvError> {
        let mut world = World::new(self.state.config.physics.clone())?;
        add_ground(&mut world, &self.state.config)?;
        let bodies = self
            .state
            .placed_rocks
            .iter()
            .zip(&self.poses)
            .map(|(rock, pose)| add_resting(&mut world, rock, *pose))
            .collect::<Result<_, _>>()?;
        Ok(StackEnv {
            state: self.state.clone(),
            world,
            bodies,
            raster: std::cell::RefCell::new(self.state.config.site.raster()),
            pending: None,
        })
    }
}

/// Adds `rock` to `world` resting with its centre of mass at `pose`: the one
/// way a scene is rebuilt (forks, and scenes a controller describes).
fn add_resting(
    world: &mut World,
    rock: &Rock,
    pose: Pose,
) -> Result<crate::bullet::Body, EnvError> {
    // add_hull takes the mesh frame's pose; reset_pose the centre of mass's.
    let body = world.add_hull(&rock.hull_body()?, pose)?;
    world.reset_pose(body, pose)?;
    Ok(body)
}

/// The stacking environment. `Send`; one per thread.
pub struct StackEnv {
    state: EpisodeState,
    world: World,
    bodies: Vec<crate::bullet::Body>,
    /// Per-rock patches of the overhead map, redrawn only for rocks that moved.
    raster: std::cell::RefCell<OverheadRaster>,
    /// The placement begun by [`StackEnv::begin_step`].
    pending: Option<Pending>,
}

impl StackEnv {
    /// Creates an environment; call [`StackEnv::reset`] before stepping.
    pub fn new(config: EnvConfig) -> Result<StackEnv, EnvError> {
        if config.rocks.is_empty() {
            return Err(EnvError::NoRocks);
        }
        config.site.check()?;
        let site = config.site;
        config
            .placement_noise
            .validate(site.width().min(site.depth()))?;
        let mut world = World::new(config.physics.clone())?;
        add_ground(&mut world, &config)?;
        let ground_base = config.ground.as_ref().map(|g| g.heights(&site));
        Ok(StackEnv {
            state: EpisodeState {
                config,
                rng: ChaCha8Rng::seed_from_u64(0),
                noise_rng: noise_stream(0),
                goal: Goal {
                    u0: 0,
                    v0: 0,
                    u1: 0,
                    v1: 0,
                    rows: site.rows,
                    cols: site.cols,
                },
                episode: Vec::new(),
                placed_rocks: Vec::new(),
                placed_poses: Vec::new(),
                metric: 0.0,
                t: 0,
                over: true,
                overhead_cache: None,
                ground_base,
            },
            world,
            bodies: Vec::new(),
            raster: std::cell::RefCell::new(site.raster()),
            pending: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.state.config
    }

    /// The site's scale ([`EnvConfig::site`]).
    pub fn site(&self) -> &Site {
        &self.state.config.site
    }

    /// The physics world (for tools and benchmarks).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The physics world, mutably (for tools and benchmarks; stepping it
    /// outside [`StackEnv::step`] changes the scene).
    pub fn world_mut(&mut self) -> &mut World {
        self.state.overhead_cache = None;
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
    /// that threads may share, so that each makes its own forks. A fork
    /// places exactly: it has no placement-error model, so that no
    /// simulation can see the environment's next error draw; a planner
    /// gives its forks errors of its own ([`StackEnv::step_with_error`]).
    pub fn snapshot(&self) -> Result<Snapshot, EnvError> {
        if self.pending.is_some() {
            return Err(EnvError::Pending);
        }
        let mut state = self.state.clone();
        state.config.placement_noise = crate::env::noise::PlacementNoise::NONE;
        state.noise_rng = noise_stream(0);
        Ok(Snapshot {
            state,
            poses: self.current_poses()?,
        })
    }

    /// Recomputes the current observation (maps of the scene as it is now).
    pub fn observation(&self) -> Result<Observation, EnvError> {
        let overhead = self.overhead(&self.current_poses()?);
        self.observation_with(&overhead)
    }

    /// The current goal.
    pub fn goal(&self) -> Goal {
        self.state.goal
    }

    /// Starts an episode: an empty scene, T rocks drawn from the set (without
    /// replacement when it has at least T), a new goal. A seed makes the
    /// episode reproducible bit for bit; `None` continues the current stream.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<(Observation, Info), EnvError> {
        if let Some(s) = seed {
            self.state.rng = ChaCha8Rng::seed_from_u64(s);
            self.state.noise_rng = noise_stream(s);
        }
        let n = self.state.config.rocks.len();
        let t = self.state.config.episode_length;
        let episode: Vec<usize> = if n >= t {
            let mut all: Vec<usize> = (0..n).collect();
            // rand's partial_shuffle permutes the *end* of the slice and
            // returns it first; the rest is left nearly in order.
            let (drawn, _) = all.partial_shuffle(&mut self.state.rng, t);
            drawn.to_vec()
        } else {
            (0..t).map(|_| self.state.rng.random_range(0..n)).collect()
        };
        let site = self.state.config.site;
        let goal = Goal::sample_on(
            &mut self.state.rng,
            site.rows,
            site.cols,
            site.object_pixels,
            self.state.config.goal_ratio,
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
        if let Some(&bad) = rocks.iter().find(|&&k| k >= self.state.config.rocks.len()) {
            return Err(EnvError::Rock(RockError::Index {
                index: bad,
                len: self.state.config.rocks.len(),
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
        let site = self.state.config.site;
        if goal.u0 >= goal.u1
            || goal.v0 >= goal.v1
            || goal.u1 > goal.rows
            || goal.v1 > goal.cols
            || (goal.rows, goal.cols) != (site.rows, site.cols)
        {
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
            let body = add_resting(&mut self.world, &rock, pose)?;
            self.state.placed_rocks.push(rock);
            self.bodies.push(body);
            self.state.placed_poses.push(pose);
            self.state.t += 1;
        }
        self.state.over = self.state.t >= self.state.episode.len();
        let current = self.current_poses()?;
        let overhead = self.overhead(&current);
        let t_len = self.state.config.episode_length;
        self.state.metric = self.reward_metric_value(
            &overhead,
            &current,
            iou(&self.built(&overhead), &self.state.goal, &site),
            discounted_iou(
                &self.state.placed_poses,
                &current,
                &self.state.goal,
                t_len,
                &site,
            ),
        );
        let observation = self.observation_with(&overhead)?;
        self.state.overhead_cache = Some(overhead);
        Ok((
            observation,
            Info {
                t: self.state.t,
                ..info
            },
        ))
    }

    /// Lets the next step place the rock `offset` places further down the
    /// episode's queue (0: the next one, unchanged) by swapping the two in
    /// the episode's order: a robot picking which of its scanned rocks to
    /// place. The episode's rocks stay the same; only their order changes.
    pub fn choose_next(&mut self, offset: usize) -> Result<(), EnvError> {
        if self.state.over {
            return Err(EnvError::EpisodeOver);
        }
        if self.pending.is_some() {
            return Err(EnvError::Pending);
        }
        let left = self.state.episode.len() - self.state.t;
        if offset >= left {
            return Err(EnvError::Choice { offset, left });
        }
        self.state.episode.swap(self.state.t, self.state.t + offset);
        Ok(())
    }

    /// Makes the next step place rock `rock` of the rock set (an index into
    /// [`EnvConfig::rocks`]) instead of the one queued: a planner trying
    /// another form of the same stone (one of its resting faces). The rest
    /// of the episode stays as it is.
    pub fn replace_next(&mut self, rock: usize) -> Result<(), EnvError> {
        if self.state.over {
            return Err(EnvError::EpisodeOver);
        }
        if self.pending.is_some() {
            return Err(EnvError::Pending);
        }
        let len = self.state.config.rocks.len();
        if rock >= len {
            return Err(EnvError::Rock(RockError::Index { index: rock, len }));
        }
        self.state.episode[self.state.t] = rock;
        Ok(())
    }

    /// The object map (m, as in observations) of rock `rock` of the rock set
    /// turned by `yaw` (rad) about the vertical through its centre of mass,
    /// as it would look placed next.
    pub fn object_map_of(&self, rock: usize, yaw: f64) -> Result<Array2<f32>, EnvError> {
        if !yaw.is_finite() {
            return Err(EnvError::Yaw(yaw));
        }
        let rock = self.state.config.rocks.get(rock)?;
        Ok(self.object_array(rock, yaw))
    }

    fn object_array(&self, rock: &Rock, yaw: f64) -> Array2<f32> {
        let site = &self.state.config.site;
        let map = site.object_map(&turned(rock, yaw));
        let n = site.object_pixels;
        Array2::from_shape_vec((n, n), map.into_iter().map(|x| x as f32).collect())
            .unwrap_or_else(|_| unreachable!("map sizes are the site's"))
    }

    fn start(&mut self, episode: Vec<usize>, goal: Goal) -> Result<(Observation, Info), EnvError> {
        self.world.reset()?;
        add_ground(&mut self.world, &self.state.config)?;
        self.state.goal = goal;
        self.state.episode = episode;
        self.state.placed_rocks.clear();
        self.bodies.clear();
        self.state.placed_poses.clear();
        self.raster.get_mut().clear();
        self.pending = None;
        self.state.metric = 0.0;
        self.state.t = 0;
        self.state.over = self.state.episode.is_empty();
        let overhead = self.overhead(&[]);
        let observation = self.observation_with(&overhead)?;
        self.state.overhead_cache = Some(overhead);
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
        PlacedMesh::scene(&self.state.placed_rocks, poses)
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
        let mut map = self.raster.borrow_mut().map(&self.placed_meshes(poses));
        if let Some(base) = &self.state.ground_base {
            for (o, b) in map.iter_mut().zip(base.iter()) {
                *o = o.max(*b);
            }
        }
        map
    }

    /// What the metrics compare with the goal: the overhead map's heights
    /// above the scanned ground (the map itself on flat ground).
    fn built<'o>(&self, overhead: &'o [f64]) -> std::borrow::Cow<'o, [f64]> {
        match &self.state.ground_base {
            Some(base) => std::borrow::Cow::Owned(crate::env::ground::above(overhead, base)),
            None => std::borrow::Cow::Borrowed(overhead),
        }
    }

    /// The scanned ground's heights over the overhead grid (m, row-major),
    /// when the configuration has a ground.
    pub fn ground_heights(&self) -> Option<&[f64]> {
        self.state.ground_base.as_deref().map(Vec::as_slice)
    }

    /// The episode's rocks: indices into the configuration's rock set, in placing order.
    pub fn episode_rocks(&self) -> &[usize] {
        &self.state.episode
    }

    /// Rocks placed so far in the episode, t.
    pub fn placed(&self) -> usize {
        self.state.t
    }

    /// Replaces the rocks the episode places after the next one (indices
    /// into the rock set, from position t + 1 on) with `rocks`, keeping the
    /// episode's length; for a planner's fork, which must not know the rocks
    /// to come. `rocks` may be shorter than what remains (the rest stay).
    pub fn set_upcoming(&mut self, rocks: &[usize]) -> Result<(), EnvError> {
        if let Some(&bad) = rocks.iter().find(|&&k| k >= self.state.config.rocks.len()) {
            return Err(EnvError::Rock(RockError::Index {
                index: bad,
                len: self.state.config.rocks.len(),
            }));
        }
        let from = self.state.t + 1;
        let room = self.state.episode.len().saturating_sub(from);
        if rocks.len() > room {
            return Err(EnvError::Upcoming {
                room,
                got: rocks.len(),
            });
        }
        self.state.episode[from..from + rocks.len()].copy_from_slice(rocks);
        Ok(())
    }

    /// The rock the next step places; `None` once the episode has placed all its rocks.
    pub fn next_rock(&self) -> Result<Option<&Rock>, EnvError> {
        match self.state.episode.get(self.state.t) {
            Some(&k) => Ok(Some(self.state.config.rocks.get(k)?)),
            None => Ok(None),
        }
    }

    /// The observation of a scene whose overhead map is `overhead`.
    fn observation_with(&self, overhead: &[f64]) -> Result<Observation, EnvError> {
        let site = &self.state.config.site;
        let to2 = |v: Vec<f64>, shape: (usize, usize)| {
            Array2::from_shape_vec(shape, v.into_iter().map(|x| x as f32).collect())
                .unwrap_or_else(|_| unreachable!("map sizes are the site's"))
        };
        let n = site.object_pixels;
        let object = match self.next_rock()? {
            Some(r) => site.object_map(r.shape()),
            None => vec![0.0; n * n],
        };
        let big = (site.rows, site.cols);
        let mut goal = self.state.goal.map_at(site.goal_z());
        if let Some(base) = &self.state.ground_base {
            // The goal is given over the ground.
            for (g, b) in goal.iter_mut().zip(base.iter()) {
                if *g > 0.0 {
                    *g += b;
                }
            }
        }
        Ok(Observation {
            overhead: to2(overhead.to_vec(), big),
            goal: to2(goal, big),
            object: to2(object, (n, n)),
            site: *site,
        })
    }
}

/// The rock's mesh turned by `yaw` (rad) about the vertical through its
/// centre of mass, in the mesh frame: what the placing formula sees of the
/// rock placed at that yaw (a body at orientation yaw turns about its centre
/// of mass). Yaw 0 borrows the mesh unchanged.
pub(crate) fn turned(rock: &Rock, yaw: f64) -> std::borrow::Cow<'_, crate::rock::TriMesh> {
    if yaw == 0.0 {
        return std::borrow::Cow::Borrowed(rock.shape());
    }
    let shape = rock.shape();
    let (s, c) = yaw.sin_cos();
    let [cx, cy, _] = rock.com;
    let vertices = shape
        .vertices
        .iter()
        .map(|v| {
            let (x, y) = (v[0] - cx, v[1] - cy);
            [cx + c * x - s * y, cy + s * x + c * y, v[2]]
        })
        .collect();
    std::borrow::Cow::Owned(crate::rock::TriMesh {
        vertices,
        triangles: shape.triangles.clone(),
    })
}
