//! A controller's own scene: the rocks it has built, at their measured
//! resting poses, and its goal; the planner answers where to place the rock
//! in its gripper (the C ABI's `drystack_scene_*`).
//!
//! A scene refuses what cannot be: a rock that reaches below the ground,
//! lies outside the workspace, or sits inside another rock, each by more
//! than [`Scene::tolerance`]. A scanner's poses are never exact, so the
//! tolerance is a few millimetres, not zero.

use super::overlap::{
    convex_polyhedra, ground_penetration, penetration, polyhedra, within, world_pieces,
};
use super::{Lookahead, PlanError};
use crate::bullet::Pose;
use crate::env::goal::Goal;
use crate::env::observe::PlacedMesh;
use crate::env::stack::Execution;
use crate::env::{EnvConfig, EnvError, Site, StackEnv};
use crate::rock::{Rock, RockSet};
use parry3d_f64::shape::ConvexPolyhedron;

/// How far a rock may reach below the ground, beyond the workspace or into
/// another rock before the scene refuses it, m.
pub const SCENE_TOLERANCE: f64 = 0.005;

/// Why a scene refused a rock or a goal. Rocks are numbered in the order
/// they were added, from 0.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// A pose that is not finite or whose quaternion is not of unit length.
    #[error("rock {rock}: the pose must be a finite position and a unit quaternion, got {pose:?}")]
    BadPose {
        /// The rock's number.
        rock: usize,
        /// The pose given.
        pose: Pose,
    },
    /// Part of the rock lies below the ground.
    #[error(
        "rock {rock} reaches {depth:.4} m below the ground (z = 0, or a scanned ground's \
         surface) at that pose, more than the {tolerance} m allowed: is its pose the centre \
         of mass's, in metres?"
    )]
    BelowGround {
        /// The rock's number.
        rock: usize,
        /// How far below the ground its lowest point is, m.
        depth: f64,
        /// The tolerance, m.
        tolerance: f64,
    },
    /// Part of the rock lies outside the workspace.
    #[error(
        "rock {rock} reaches {distance:.4} m outside the workspace (0 ≤ x ≤ {width} m, \
         0 ≤ y ≤ {depth} m), more than the {tolerance} m allowed"
    )]
    OutsideWorkspace {
        /// The rock's number.
        rock: usize,
        /// How far its farthest point lies outside, m.
        distance: f64,
        /// The workspace's extent along x, m.
        width: f64,
        /// The workspace's extent along y, m.
        depth: f64,
        /// The tolerance, m.
        tolerance: f64,
    },
    /// The rock overlaps one already in the scene.
    #[error(
        "rock {rock} lies {depth:.4} m deep inside rock {other}, more than the {tolerance} m \
         allowed"
    )]
    Overlap {
        /// The rock's number.
        rock: usize,
        /// The rock it overlaps.
        other: usize,
        /// Penetration depth, m.
        depth: f64,
        /// The tolerance, m.
        tolerance: f64,
    },
    /// A goal rectangle off the map, not finite, or under a pixel wide.
    #[error("{0}")]
    Goal(String),
    /// [`Scene::set_pose`] for a rock the scene does not hold.
    #[error("rock {index} is not in the scene (it holds {count})")]
    NoRock {
        /// The index asked for.
        index: usize,
        /// Rocks in the scene.
        count: usize,
    },
    /// A tolerance that is not finite and ≥ 0.
    #[error("the tolerance must be finite and ≥ 0 m, got {0}")]
    Tolerance(f64),
    /// The settling simulation blew up or ran past its time limit; the
    /// scene stays as it was.
    #[error("rock {rock} could not settle: {why}")]
    Settle {
        /// The rock's number.
        rock: usize,
        /// What stopped the simulation.
        why: String,
    },
    /// The environment the settling runs in refused it.
    #[error("rock {rock} could not settle")]
    Env {
        /// The rock's number.
        rock: usize,
        /// The environment's error.
        #[source]
        source: EnvError,
    },
}

/// A rock of the scene with its convex pieces in world coordinates (m), to
/// test overlaps against.
#[derive(Clone, Debug)]
struct Placed {
    rock: Rock,
    pose: Pose,
    pieces: Vec<ConvexPolyhedron>,
}

/// A controller's scene: physics and placing settings, a goal, and the
/// rocks built so far at their resting poses (centre of mass, m).
#[derive(Clone, Debug)]
pub struct Scene {
    config: EnvConfig,
    goal: Option<Goal>,
    rocks: Vec<Placed>,
    tolerance: f64,
}

/// Where the planner would place a rock, and what its simulation predicts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScenePlacement {
    /// Which of the given rocks to place (0 unless the planner chooses).
    pub rock: usize,
    /// The placing pose of its centre of mass, for the rock as given (its
    /// own mesh frame): what [`Scene::add_rock`] takes once it rests there.
    pub pose: Pose,
    /// The same placing pose as the transform of the rock's source file's
    /// frame ([`Rock::source_pose`]): for a scan, where the scanned stone's
    /// frame goes, in 6 DoF, face and yaw included.
    pub source_pose: Pose,
    /// For [`Scene::plan_faces`]: which of the rock's stable poses
    /// ([`Rock::stable_poses`], most probable first) it goes down on;
    /// `None` for [`Scene::plan`].
    pub face: Option<usize>,
    /// The yaw, rad, counter-clockwise seen from above.
    pub yaw: f64,
    /// The placement as an action pixel (i, j) of the site's action grid.
    pub pixel: (usize, usize),
    /// The chosen placement's simulation alone: its rest (the rock as given's
    /// centre-of-mass pose, as `pose`), IoU_t and AD_t; `None` when it blew
    /// up or ran past its time limit.
    pub prediction: Option<super::Prediction>,
    /// The winning proposal's score (with its look-ahead).
    pub score: f64,
    /// A robust plan's sampled outcomes under placement error (their mean
    /// and spread, [`super::Plan::spread`]); `None` when planned exactly.
    pub spread: Option<super::Spread>,
    /// Proposals simulated.
    pub proposals: usize,
}

impl Scene {
    /// An empty scene with the physics, placing and site settings of
    /// `config` (its episode length, goal, reward and rocks are not used).
    /// The ground is z = 0 and the workspace the site: 0 ≤ x ≤
    /// [`Site::width`], 0 ≤ y ≤ [`Site::depth`] (0.5 m square by default).
    /// A site that cannot be observed ([`Site::check`]) makes planning and
    /// settling fail with [`EnvError::Site`].
    pub fn new(config: EnvConfig) -> Scene {
        Scene {
            config,
            goal: None,
            rocks: Vec::new(),
            tolerance: SCENE_TOLERANCE,
        }
    }

    /// The site's scale (the configuration's).
    pub fn site(&self) -> &Site {
        &self.config.site
    }

    /// The robot's placement-error model of the configuration: what a
    /// robust planner samples unless it names its own, and what
    /// [`super::build_wall`] places with.
    pub fn placement_noise(&self) -> crate::env::PlacementNoise {
        self.config.placement_noise
    }

    /// Sets how far a rock may reach below the ground, outside the
    /// workspace or into another before [`Scene::add_rock`] refuses it, m
    /// (default [`SCENE_TOLERANCE`]). Rocks already added are not checked again.
    pub fn set_tolerance(&mut self, metres: f64) -> Result<(), SceneError> {
        if !(metres.is_finite() && metres >= 0.0) {
            return Err(SceneError::Tolerance(metres));
        }
        self.tolerance = metres;
        Ok(())
    }

    /// The tolerance of [`Scene::set_tolerance`], m.
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// Sets the goal: the rectangle x_min ≤ x < x_max, y_min ≤ y < y_max (m)
    /// of the workspace, filled up to the site's [`Site::goal_z`] (0.25 m
    /// by default), rounded to whole pixels of the site (1/256 m by
    /// default). A rectangle narrower than one pixel along either side
    /// (before rounding) is refused. On error the goal stays as it was.
    pub fn set_goal(
        &mut self,
        x_min: f64,
        y_min: f64,
        x_max: f64,
        y_max: f64,
    ) -> Result<(), SceneError> {
        let site = self.config.site;
        let px = |x: f64, side: f64, what: &str| {
            if x.is_finite() && (0.0..=side).contains(&x) {
                Ok((x / site.pixel).round() as usize)
            } else {
                Err(SceneError::Goal(format!(
                    "{what} must lie in [0, {side}] m, got {x}"
                )))
            }
        };
        let (w, d) = (site.width(), site.depth());
        let (u0, u1) = (px(x_min, w, "x_min")?, px(x_max, w, "x_max")?);
        let (v0, v1) = (px(y_min, d, "y_min")?, px(y_max, d, "y_max")?);
        // Checked before rounding too: a goal under a pixel wide may round to one.
        let narrow = x_max - x_min < site.pixel || y_max - y_min < site.pixel;
        if narrow || u1 <= u0 || v1 <= v0 {
            return Err(SceneError::Goal(format!(
                "the goal [{x_min}, {x_max}) × [{y_min}, {y_max}) m is less than one pixel wide"
            )));
        }
        self.goal = Some(Goal {
            u0,
            v0,
            u1,
            v1,
            rows: site.rows,
            cols: site.cols,
        });
        Ok(())
    }

    /// The goal, once set.
    pub fn goal(&self) -> Option<Goal> {
        self.goal
    }

    /// The overhead map of the rocks built so far on the site (rows × cols,
    /// m, row-major, rows along x; see [`Site::overhead_map`]), over the
    /// scanned ground when the configuration has one.
    pub fn overhead_map(&self) -> Vec<f64> {
        self.overhead_over(self.ground_heights().as_deref().map(Vec::as_slice))
    }

    /// The rocks' overhead map raised to `base` (the ground's heights), if any.
    fn overhead_over(&self, base: Option<&[f64]>) -> Vec<f64> {
        let mut map = self.rocks_map();
        if let Some(base) = base {
            for (o, b) in map.iter_mut().zip(base) {
                *o = o.max(*b);
            }
        }
        map
    }

    /// The scanned ground under the rocks, if the configuration has one.
    pub fn ground(&self) -> Option<&crate::env::ground::Ground> {
        self.config.ground.as_ref()
    }

    /// The scanned ground's heights over the site's grid (m), if any.
    pub fn ground_heights(&self) -> Option<std::sync::Arc<Vec<f64>>> {
        let g = self.config.ground.as_ref()?;
        Some(g.heights(&self.config.site))
    }

    fn rocks_map(&self) -> Vec<f64> {
        let meshes: Vec<PlacedMesh> = self
            .rocks
            .iter()
            .map(|p| PlacedMesh {
                mesh: p.rock.shape(),
                com: p.rock.com,
                pose: p.pose,
            })
            .collect();
        self.config.site.overhead_map(&meshes)
    }

    /// IoU of the rocks built so far with the goal (the thesis's
    /// metric); `None` without a goal.
    pub fn iou(&self) -> Option<f64> {
        let goal = self.goal?;
        let base = self.ground_heights();
        let map = self.overhead_over(base.as_deref().map(Vec::as_slice));
        let built = match base {
            Some(base) => crate::env::ground::above(&map, &base),
            None => map,
        };
        Some(crate::env::metrics::iou(&built, &goal, &self.config.site))
    }

    /// The rocks built so far and their resting poses, in the order added.
    pub fn rocks(&self) -> impl ExactSizeIterator<Item = (&Rock, Pose)> {
        self.rocks.iter().map(|p| (&p.rock, p.pose))
    }

    /// The pairs (a, b), a < b, of scene rocks (numbered in the order added)
    /// whose shapes come within `gap` m of each other: the wall's contact
    /// graph, the ground not counted.
    pub fn contacts(&self, gap: f64) -> Vec<(usize, usize)> {
        let mut pairs = Vec::new();
        for (a, pa) in self.rocks.iter().enumerate() {
            for (b, pb) in self.rocks.iter().enumerate().skip(a + 1) {
                if within(&pa.pieces, &pb.pieces, gap) {
                    pairs.push((a, b));
                }
            }
        }
        pairs
    }

    /// Adds a rock resting with its centre of mass at `pose` (copied). It is
    /// refused, and the scene stays as it was, when the pose is not finite
    /// and unit, or the rock's shape ([`Rock::shape`]) reaches below the
    /// ground, outside the workspace, or into a rock already in the scene
    /// by more than the tolerance.
    pub fn add_rock(&mut self, rock: &Rock, pose: Pose) -> Result<(), SceneError> {
        let placed = self.checked(rock, pose, self.rocks.len())?;
        self.rocks.push(placed);
        Ok(())
    }

    /// Corrects the resting pose of rock `index` (numbered from 0 in the
    /// order added) to `pose`, the one the controller measured after it was
    /// placed: a robot's placement is never exact, and the next plan must
    /// start from the scene as it is. The pose is checked as
    /// [`Scene::add_rock`] checks (against every other rock); on error the
    /// scene stays as it was. An index past the last is
    /// [`SceneError::NoRock`].
    pub fn set_pose(&mut self, index: usize, pose: Pose) -> Result<(), SceneError> {
        let count = self.rocks.len();
        let rock = self
            .rocks
            .get(index)
            .ok_or(SceneError::NoRock { index, count })?
            .rock
            .clone();
        self.rocks[index] = self.checked(&rock, pose, index)?;
        Ok(())
    }

    /// `rock` at `pose` as scene rock `n`, checked against the ground, the
    /// workspace and every other rock of the scene (all but rock `n`).
    fn checked(&self, rock: &Rock, pose: Pose, n: usize) -> Result<Placed, SceneError> {
        if !pose.is_finite_unit() {
            return Err(SceneError::BadPose { rock: n, pose });
        }
        let tolerance = self.tolerance;
        let world = world_pieces(rock, pose);
        let points = || world.iter().flatten();
        let low = points().map(|p| p[2]).fold(f64::INFINITY, f64::min);
        let pieces = polyhedra(&world);
        let depth = match &self.config.ground {
            Some(ground) => {
                let all: Vec<[f64; 3]> = points().copied().collect();
                let under = ground.depth_under(&all);
                // A ridge of the ground can poke into a piece between its points.
                (-low)
                    .max(under)
                    .max(ground_penetration(ground, &pieces, tolerance))
            }
            None => -low,
        };
        if depth > tolerance {
            return Err(SceneError::BelowGround {
                rock: n,
                depth,
                tolerance,
            });
        }
        self.check_inside(n, points())?;
        for (k, other) in self.rocks.iter().enumerate().filter(|(k, _)| *k != n) {
            let depth = penetration(&pieces, &other.pieces, tolerance);
            if depth > tolerance {
                return Err(SceneError::Overlap {
                    rock: n,
                    other: k,
                    depth,
                    tolerance,
                });
            }
        }
        Ok(Placed {
            rock: rock.clone(),
            pose,
            pieces,
        })
    }

    /// Refuses rock `rock` when the farthest of `points` (m) lies more than
    /// the tolerance outside the workspace.
    fn check_inside<'p>(
        &self,
        rock: usize,
        points: impl IntoIterator<Item = &'p [f64; 3]>,
    ) -> Result<(), SceneError> {
        let (width, depth) = (self.config.site.width(), self.config.site.depth());
        let distance = points
            .into_iter()
            .flat_map(|p| [-p[0], p[0] - width, -p[1], p[1] - depth])
            .fold(0.0, f64::max);
        if distance > self.tolerance {
            return Err(SceneError::OutsideWorkspace {
                rock,
                distance,
                width,
                depth,
                tolerance: self.tolerance,
            });
        }
        Ok(())
    }

    /// Adds a rock by simulation instead of trusting its pose: released
    /// with its centre of mass at `pose`, lowered until it touches (the
    /// placing procedure's controlled descent) and let go among the scene's
    /// rocks until all rest. The scene then holds every rock at its rest
    /// pose (the others may have moved), and the new rock's is returned.
    /// Only a pose that is not finite and unit, or one outside the
    /// workspace, is refused before simulating; a blow-up or the time
    /// limit leaves the scene as it was.
    pub fn settle_rock(&mut self, rock: &Rock, pose: Pose) -> Result<Pose, SceneError> {
        let n = self.rocks.len();
        if !pose.is_finite_unit() {
            return Err(SceneError::BadPose { rock: n, pose });
        }
        self.check_inside(n, [&pose.position])?;
        self.settle_with(rock, rock.clone(), None, |env| {
            env.step_with_pose(crate::env::Action::Pixel(0, 0), Some(pose))
        })
    }

    /// Places `rock` as `placement` (this scene's plan for it, face and yaw
    /// included) says, executed with a robot's placement `error`: the rock
    /// goes down at the planned place moved by (dx, dy), turned by the yaw
    /// plus dyaw and tilted, lowered until it touches as in
    /// [`crate::env::StackEnv::step_with_error`], then let go among the
    /// scene's rocks until all rest. The scene then holds every rock at
    /// rest, and the new rock's pose is returned (for the rock as given). A
    /// blow-up or the time limit leaves the scene as it was.
    pub fn place_planned(
        &mut self,
        rock: &Rock,
        placement: &ScenePlacement,
        error: crate::env::PlacementError,
    ) -> Result<Pose, SceneError> {
        let (placed, back) = match placement.face {
            Some(f) => {
                let poses = rock.stable_poses();
                let face = poses.get(f).ok_or_else(|| SceneError::Settle {
                    rock: self.rocks.len(),
                    why: format!("face {f} of {} stable poses", poses.len()),
                })?;
                (rock.resting_on(face), Some(face.rotation_xyzw))
            }
            None => (rock.clone(), None),
        };
        let (i, j) = placement.pixel;
        self.settle_with(rock, placed, back, |env| {
            env.step_with_error(crate::env::Action::Pixel(i, j), placement.yaw, error)
        })
    }

    /// Runs `step` on an environment of this scene whose next rock is
    /// `placed` (`rock` turned by `back` onto a face, or `rock` itself),
    /// then holds every rock at rest, `rock` at the pose `placed` came to.
    fn settle_with(
        &mut self,
        rock: &Rock,
        placed: Rock,
        back: Option<[f64; 4]>,
        step: impl FnOnce(&mut StackEnv) -> Result<crate::env::Step, EnvError>,
    ) -> Result<Pose, SceneError> {
        let n = self.rocks.len();
        let env_err = |source| SceneError::Env { rock: n, source };
        let mut all: Vec<Rock> = self.rocks.iter().map(|p| p.rock.clone()).collect();
        all.push(placed);
        let config = EnvConfig {
            rocks: RockSet::from_rocks(all),
            episode_length: n + 1,
            ..self.config.clone()
        };
        let mut env = StackEnv::new(config).map_err(env_err)?;
        let resting: Vec<Pose> = self.rocks.iter().map(|p| p.pose).collect();
        // The goal only scores the step; any goal on the map will do.
        let site = self.config.site;
        let goal = self.goal.unwrap_or(Goal {
            u0: 0,
            v0: 0,
            u1: site.rows,
            v1: site.cols,
            rows: site.rows,
            cols: site.cols,
        });
        env.reset_with_scene((0..=n).collect(), goal, &resting)
            .map_err(env_err)?;
        let step = step(&mut env).map_err(env_err)?;
        if step.truncated {
            return Err(SceneError::Settle {
                rock: n,
                why: step
                    .info
                    .truncation
                    .unwrap_or_else(|| "the simulation stopped".into()),
            });
        }
        let poses = env.poses().map_err(env_err)?;
        if poses.len() != n + 1 {
            return Err(SceneError::Settle {
                rock: n,
                why: format!("{} rocks came back from {}", poses.len(), n + 1),
            });
        }
        let mut placed: Vec<Placed> = Vec::with_capacity(n + 1);
        for (k, p) in poses.into_iter().enumerate() {
            let (r, p) = if k < n {
                (self.rocks[k].rock.clone(), p)
            } else {
                // The turned copy's pose q is the given rock's q·s.
                let p = match back {
                    Some(s) => Pose {
                        position: p.position,
                        orientation_xyzw: quat_mul(p.orientation_xyzw, s),
                    },
                    None => p,
                };
                (rock.clone(), p)
            };
            let pieces = convex_polyhedra(&r, p);
            placed.push(Placed {
                rock: r,
                pose: p,
                pieces,
            });
        }
        self.rocks = placed;
        Ok(self.rocks[n].pose)
    }

    /// Plans where to place `queue[0]`, the rock in the gripper; the rest of
    /// `queue` are the next rocks, if known (a scanned pile). The scene does
    /// not change. See [`Lookahead::plan`]; a scene without a goal is
    /// [`PlanError::NoGoal`].
    pub fn plan(&self, queue: Vec<Rock>, planner: &Lookahead) -> Result<ScenePlacement, PlanError> {
        self.plan_turned(queue, &[], None, planner)
    }

    /// [`Scene::plan`] for a rock whose faces the planner chooses: a scan,
    /// whose frame is the scanner's, so that placing it unturned would put
    /// an arbitrary face down. The planner tries the rock on each of its
    /// `faces` most probable stable poses ([`Rock::stable_poses`]) at every
    /// yaw, and answers with [`ScenePlacement::face`] and the full 6-DoF
    /// pose. `next` are the rocks to come, if known (placed unturned in the
    /// look-ahead). The scene does not change.
    pub fn plan_faces(
        &self,
        rock: &Rock,
        faces: usize,
        next: Vec<Rock>,
        planner: &Lookahead,
    ) -> Result<ScenePlacement, PlanError> {
        let turns = super::pile::turns(std::slice::from_ref(rock), faces);
        let mut queue = vec![rock.clone()];
        queue.extend(next);
        self.plan_turned(queue, &turns, None, planner)
    }

    /// Plans which stone of `pile` (a scanned pile, each stone as given, in
    /// its file's frame) goes next, on which of its `faces` most probable
    /// stable poses, at what yaw and where: [`ScenePlacement::rock`] is its
    /// index in `pile` and [`ScenePlacement::face`] its face. A dry pass on
    /// the maps alone ([`super::pile`]) keeps the `keep` most promising
    /// (stone, face) forms (at least one; [`super::pile::PILE_KEEP`] by
    /// default), and only those are simulated, each at every yaw. The scene
    /// does not change.
    pub fn plan_pile(
        &self,
        pile: &[Rock],
        faces: usize,
        keep: usize,
        planner: &Lookahead,
    ) -> Result<ScenePlacement, PlanError> {
        let turns = super::pile::turns(pile, faces);
        self.plan_pile_turned(pile, &turns, keep, planner)
    }

    /// [`Scene::plan_pile`] with the pile's turned copies made already
    /// (`turns`, numbered by their stone's place in `pile`), for a caller
    /// that plans the same stones again ([`super::build_pile`]).
    pub(crate) fn plan_pile_turned(
        &self,
        pile: &[Rock],
        turns: &[super::pile::Turn],
        keep: usize,
        planner: &Lookahead,
    ) -> Result<ScenePlacement, PlanError> {
        self.plan_turned(pile.to_vec(), turns, Some(keep), planner)
    }

    /// Plans one of `queue` (`queue[0]` when `turns` is empty; otherwise one
    /// of `turns`, the queued rocks' turned copies, of which the dry pass
    /// keeps the best `keep` when given).
    fn plan_turned(
        &self,
        queue: Vec<Rock>,
        turns: &[super::pile::Turn],
        keep: Option<usize>,
        planner: &Lookahead,
    ) -> Result<ScenePlacement, PlanError> {
        let goal = self.goal.ok_or(PlanError::NoGoal)?;
        if queue.is_empty() {
            return Err(PlanError::NothingToPlace);
        }
        let built = self.rocks.len();
        let given = queue.len();
        let mut all: Vec<Rock> = self.rocks.iter().map(|p| p.rock.clone()).collect();
        all.extend(queue);
        let first = all.len();
        all.extend(turns.iter().map(|t| t.rock.clone()));
        // Slots past the queue are only ever filled by the planner's stand-ins
        // (drawn from all the scene's rocks); the gripper's rock marks them.
        let room = planner.config().depth.saturating_sub(given - 1);
        let mut episode: Vec<usize> = (0..built + given).collect();
        episode.extend(std::iter::repeat_n(built, room));
        let config = EnvConfig {
            rocks: RockSet::from_rocks(all),
            episode_length: episode.len(),
            ..self.config.clone()
        };
        let mut env = StackEnv::new(config)?;
        let resting: Vec<Pose> = self.rocks.iter().map(|p| p.pose).collect();
        env.reset_with_scene(episode, goal, &resting)?;
        let kept: Vec<usize> = match keep {
            Some(keep) => super::pile::prune(&env, turns, planner.config().yaws, keep)?,
            None => (0..turns.len()).collect(),
        };
        let forms: Vec<(usize, usize)> =
            kept.iter().map(|&k| (turns[k].queued, first + k)).collect();
        let plan = planner.plan_forms(&env, &forms)?;
        // The plan carries its step's simulation; only the placing pose is
        // still to compute (the placing formula, no physics).
        env.choose_next(plan.rock)?;
        if let Some(face) = plan.face_rock {
            env.replace_next(face)?;
        }
        let placed = env
            .prepare_turned_step(plan.action, None, plan.yaw, Execution::Exact)?
            .pose();
        let pixel = env
            .site()
            .action_pixel(plan.action)
            .ok_or(PlanError::Env(EnvError::Action(plan.action)))?;
        let given_rock = env
            .config()
            .rocks
            .get(built + plan.rock)
            .map_err(EnvError::from)?
            .clone();
        // A turned copy's pose q is the given rock's q·s: the copy is the
        // rock turned by s about its mesh origin, and both poses are of the
        // same physical centre of mass.
        let (face, back) = match plan.face_rock.map(|_| &turns[kept[plan.face]]) {
            Some(t) => (Some(t.face), Some(t.rotation)),
            None => (None, None),
        };
        let as_given = |p: Pose| match back {
            Some(s) => Pose {
                position: p.position,
                orientation_xyzw: quat_mul(p.orientation_xyzw, s),
            },
            None => p,
        };
        let pose = as_given(placed);
        Ok(ScenePlacement {
            rock: plan.rock,
            pose,
            source_pose: given_rock.source_pose(&pose),
            face,
            yaw: plan.yaw,
            pixel,
            prediction: plan.prediction.map(|p| super::Prediction {
                rest: as_given(p.rest),
                ..p
            }),
            score: plan.score,
            spread: plan.spread,
            proposals: plan.proposals,
        })
    }
}

/// The Hamilton product a·b of quaternions (x, y, z, w): b first, then a.
fn quat_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}
