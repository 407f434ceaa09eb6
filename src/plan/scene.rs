//! A controller's own scene: the rocks it has built, at their measured
//! resting poses, and its goal; the planner answers where to place the rock
//! in its gripper (the C ABI's `drystack_scene_*`).
//!
//! A scene refuses what cannot be: a rock that reaches below the ground,
//! lies outside the workspace, or sits inside another rock, each by more
//! than [`Scene::tolerance`]. A scanner's poses are never exact, so the
//! tolerance is a few millimetres, not zero.

use super::{Lookahead, PlanError};
use crate::bullet::Pose;
use crate::env::goal::Goal;
use crate::env::observe::{PlacedMesh, OVERHEAD_PIXELS, PIXEL_SIZE};
use crate::env::{EnvConfig, EnvError, StackEnv};
use crate::rock::{Rock, RockSet};
use parry3d_f64::math::{Pose as ParryPose, Vector};
use parry3d_f64::query;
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
        "rock {rock} reaches {depth:.4} m below the ground (z = 0) at that pose, more than \
         the {tolerance} m allowed: is its pose the centre of mass's, in metres?"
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
        "rock {rock} reaches {distance:.4} m outside the workspace (0 ≤ x, y ≤ {side} m), \
         more than the {tolerance} m allowed"
    )]
    OutsideWorkspace {
        /// The rock's number.
        rock: usize,
        /// How far its farthest point lies outside, m.
        distance: f64,
        /// The workspace's side, m.
        side: f64,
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
    /// The placing pose of its centre of mass.
    pub pose: Pose,
    /// The yaw, rad, counter-clockwise seen from above.
    pub yaw: f64,
    /// The placement as the thesis's action pixel (i, j).
    pub pixel: (usize, usize),
    /// The chosen placement's simulation alone: its rest, IoU_t and AD_t;
    /// `None` when it blew up or ran past its time limit.
    pub prediction: Option<super::Prediction>,
    /// The winning proposal's score (with its look-ahead).
    pub score: f64,
    /// Proposals simulated.
    pub proposals: usize,
}

impl Scene {
    /// An empty scene with the physics and placing settings of `config`
    /// (its episode length, goal, reward and rocks are not used). The
    /// ground is z = 0 and the workspace 0 ≤ x, y ≤ 0.5 m.
    pub fn new(config: EnvConfig) -> Scene {
        Scene {
            config,
            goal: None,
            rocks: Vec::new(),
            tolerance: SCENE_TOLERANCE,
        }
    }

    /// The workspace's side, m.
    pub fn side() -> f64 {
        OVERHEAD_PIXELS as f64 * PIXEL_SIZE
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
    /// of the workspace, filled up to 0.25 m, rounded to whole pixels of
    /// 1/256 m. On error the goal stays as it was.
    pub fn set_goal(
        &mut self,
        x_min: f64,
        y_min: f64,
        x_max: f64,
        y_max: f64,
    ) -> Result<(), SceneError> {
        let side = Scene::side();
        let px = |x: f64, what: &str| {
            if x.is_finite() && (0.0..=side).contains(&x) {
                Ok((x / PIXEL_SIZE).round() as usize)
            } else {
                Err(SceneError::Goal(format!(
                    "{what} must lie in [0, {side}] m, got {x}"
                )))
            }
        };
        let (u0, u1) = (px(x_min, "x_min")?, px(x_max, "x_max")?);
        let (v0, v1) = (px(y_min, "y_min")?, px(y_max, "y_max")?);
        if u1 <= u0 || v1 <= v0 {
            return Err(SceneError::Goal(format!(
                "the goal [{x_min}, {x_max}) × [{y_min}, {y_max}) m is less than one pixel wide"
            )));
        }
        self.goal = Some(Goal {
            u0,
            v0,
            u1,
            v1,
            rows: OVERHEAD_PIXELS,
            cols: OVERHEAD_PIXELS,
        });
        Ok(())
    }

    /// The goal, once set.
    pub fn goal(&self) -> Option<Goal> {
        self.goal
    }

    /// The rocks built so far and their resting poses, in the order added.
    pub fn rocks(&self) -> impl ExactSizeIterator<Item = (&Rock, Pose)> {
        self.rocks.iter().map(|p| (&p.rock, p.pose))
    }

    /// Adds a rock resting with its centre of mass at `pose` (copied). It is
    /// refused, and the scene stays as it was, when the pose is not finite
    /// and unit, or the rock's shape ([`Rock::shape`]) reaches below the
    /// ground, outside the workspace, or into a rock already in the scene
    /// by more than the tolerance.
    pub fn add_rock(&mut self, rock: &Rock, pose: Pose) -> Result<(), SceneError> {
        let n = self.rocks.len();
        if !pose.is_finite_unit() {
            return Err(SceneError::BadPose { rock: n, pose });
        }
        let tolerance = self.tolerance;
        let world = world_pieces(rock, pose);
        let points = || world.iter().flatten();
        let low = points().map(|p| p[2]).fold(f64::INFINITY, f64::min);
        if -low > tolerance {
            return Err(SceneError::BelowGround {
                rock: n,
                depth: -low,
                tolerance,
            });
        }
        self.check_inside(n, points())?;
        let pieces = polyhedra(&world);
        for (k, other) in self.rocks.iter().enumerate() {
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
        self.rocks.push(Placed {
            rock: rock.clone(),
            pose,
            pieces,
        });
        Ok(())
    }

    /// Refuses rock `rock` when the farthest of `points` (m) lies more than
    /// the tolerance outside the workspace.
    fn check_inside<'p>(
        &self,
        rock: usize,
        points: impl IntoIterator<Item = &'p [f64; 3]>,
    ) -> Result<(), SceneError> {
        let side = Scene::side();
        let distance = points
            .into_iter()
            .flat_map(|p| [-p[0], p[0] - side, -p[1], p[1] - side])
            .fold(0.0, f64::max);
        if distance > self.tolerance {
            return Err(SceneError::OutsideWorkspace {
                rock,
                distance,
                side,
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
        let env_err = |source| SceneError::Env { rock: n, source };
        let mut all: Vec<Rock> = self.rocks.iter().map(|p| p.rock.clone()).collect();
        all.push(rock.clone());
        let config = EnvConfig {
            rocks: RockSet::from_rocks(all),
            episode_length: n + 1,
            ..self.config.clone()
        };
        let mut env = StackEnv::new(config).map_err(env_err)?;
        let resting: Vec<Pose> = self.rocks.iter().map(|p| p.pose).collect();
        // The goal only scores the step; any goal on the map will do.
        let goal = self.goal.unwrap_or(Goal {
            u0: 0,
            v0: 0,
            u1: OVERHEAD_PIXELS,
            v1: OVERHEAD_PIXELS,
            rows: OVERHEAD_PIXELS,
            cols: OVERHEAD_PIXELS,
        });
        env.reset_with_scene((0..=n).collect(), goal, &resting)
            .map_err(env_err)?;
        let step = env
            .step_with_pose(crate::env::Action::Pixel(0, 0), Some(pose))
            .map_err(env_err)?;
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
            let r = if k < n {
                self.rocks[k].rock.clone()
            } else {
                rock.clone()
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
        let goal = self.goal.ok_or(PlanError::NoGoal)?;
        if queue.is_empty() {
            return Err(PlanError::NothingToPlace);
        }
        let built = self.rocks.len();
        let given = queue.len();
        let mut all: Vec<Rock> = self.rocks.iter().map(|p| p.rock.clone()).collect();
        all.extend(queue);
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
        let plan = planner.plan(&env)?;
        // The plan carries its step's simulation; only the placing pose is
        // still to compute (the placing formula, no physics).
        env.choose_next(plan.rock)?;
        let pose = env.prepare_turned_step(plan.action, None, plan.yaw)?.pose();
        let pixel = plan
            .action
            .pixel()
            .ok_or(PlanError::Env(EnvError::Action(plan.action)))?;
        Ok(ScenePlacement {
            rock: plan.rock,
            pose,
            yaw: plan.yaw,
            pixel,
            prediction: plan.prediction,
            score: plan.score,
            proposals: plan.proposals,
        })
    }
}

/// Each convex piece's points of `rock` (its hull's: all of its shape) with
/// its centre of mass at `pose`, in world coordinates, m.
fn world_pieces(rock: &Rock, pose: Pose) -> Vec<Vec<[f64; 3]>> {
    let world = PlacedMesh {
        mesh: rock.shape(),
        com: rock.com,
        pose,
    }
    .world_vertices();
    match &rock.pieces {
        Some(p) => {
            let starts = std::iter::once(0).chain(p.ends.iter().copied());
            starts
                .zip(&p.ends)
                .map(|(a, &b)| world[a..b].to_vec())
                .collect()
        }
        None => vec![world],
    }
}

/// The rock's convex pieces at `pose`, for overlap queries.
fn convex_polyhedra(rock: &Rock, pose: Pose) -> Vec<ConvexPolyhedron> {
    polyhedra(&world_pieces(rock, pose))
}

fn polyhedra(world: &[Vec<[f64; 3]>]) -> Vec<ConvexPolyhedron> {
    world
        .iter()
        .filter_map(|pts| {
            let v: Vec<Vector> = pts.iter().map(|p| Vector::new(p[0], p[1], p[2])).collect();
            ConvexPolyhedron::from_convex_hull(&v)
        })
        .collect()
}

/// The deepest penetration between any piece of `a` and any of `b`, m (0
/// when apart). Pairs whose penetration stays under `tolerance` are not
/// refined further than parry's contact query.
fn penetration(a: &[ConvexPolyhedron], b: &[ConvexPolyhedron], tolerance: f64) -> f64 {
    let id = ParryPose::IDENTITY;
    let mut deepest: f64 = 0.0;
    for pa in a {
        for pb in b {
            // Only a failed query for an unsupported pair of shapes is an
            // error, and convex polyhedra are always supported.
            if let Ok(Some(c)) = query::contact(&id, pa, &id, pb, 0.0) {
                deepest = deepest.max(-c.dist);
            }
        }
        if deepest > tolerance {
            break;
        }
    }
    deepest
}
