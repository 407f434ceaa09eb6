//! Stepping: a placement checked, prepared (its placing pose and the
//! executed error), begun, advanced and finished with its reward and info;
//! [`StackEnv::step`] and its variants run them in one go.

use super::*;

impl StackEnv {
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
        let prepared = self.prepare_turned_step(action, None, yaw, Execution::Configured)?;
        self.step_prepared(prepared)
    }

    /// [`StackEnv::step_with_yaw`] executed with the placement error `error`
    /// instead of a draw of [`EnvConfig::placement_noise`] (whose stream is
    /// left as it is): a planner's trial of how a placement ends when the
    /// robot misses by that much, or a recorded error replayed. The rock
    /// goes down at the commanded place moved by (dx, dy), turned by
    /// yaw + dyaw and tilted, lowered until it touches; the step's
    /// [`Info::placement_error`] is the error executed (the position's
    /// clamped to the action grid's extent).
    pub fn step_with_error(
        &mut self,
        action: Action,
        yaw: f64,
        error: crate::env::noise::PlacementError,
    ) -> Result<Step, EnvError> {
        let prepared = self.prepare_turned_step(action, None, yaw, Execution::Given(error))?;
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
        match self.state.episode.get(self.state.t + offset) {
            Some(&k) => Ok(Some(self.state.config.rocks.get(k)?)),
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
        Ok(Some(self.object_array(rock, yaw)))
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
        let execution = match forced {
            Some(_) => Execution::Exact,
            None => Execution::Configured,
        };
        self.prepare_turned_step(action, forced, 0.0, execution)
    }

    /// [`StackEnv::prepare_step`] for the rock turned by `yaw` (rad),
    /// executed as `execution` says (a forced pose is executed as given).
    pub(crate) fn prepare_turned_step(
        &self,
        action: Action,
        forced: Option<Pose>,
        yaw: f64,
        execution: Execution,
    ) -> Result<PreparedStep, EnvError> {
        if !yaw.is_finite() {
            return Err(EnvError::Yaw(yaw));
        }
        let noise = self.state.config.placement_noise;
        let (error, noise_rng) = match (forced, execution) {
            (Some(_), _) | (None, Execution::Exact) => (None, None),
            (None, Execution::Given(e)) if !e.is_finite() => {
                return Err(EnvError::PlacementError(e))
            }
            (None, Execution::Given(e)) => (Some(e), None),
            (None, Execution::Configured) if noise.is_none() => (None, None),
            (None, Execution::Configured) => {
                // Drawn on a copy, committed by begin_step: a refused step
                // (here or in a vectorised step's other environment) draws nothing.
                let mut rng = self.state.noise_rng.clone();
                (Some(noise.draw(&mut rng)), Some(rng))
            }
        };
        if self.state.over {
            return Err(EnvError::EpisodeOver);
        }
        let site = &self.state.config.site;
        let (i, j) = site.action_pixel(action).ok_or(EnvError::Action(action))?;
        let rock = self.next_rock()?.ok_or(EnvError::EpisodeOver)?;
        if let Some(e) = error {
            let (pose, executed) = self.erroneous_pose(rock, action, (i, j), yaw, e)?;
            return Ok(PreparedStep {
                pose,
                error: Some(executed),
                noise_rng,
            });
        }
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
            None if self.state.config.reference_heights
                && *site == Site::THESIS
                && self.state.ground_base.is_none() =>
            {
                let scene = self.placed_meshes(&self.current_poses()?);
                let n = reference_object_map(&mesh, rock.com);
                let p =
                    reference_placing_position(&scene, &n, i, j).ok_or(EnvError::Action(action))?;
                at(p)
            }
            None => {
                let o = self.current_overhead()?;
                let n = site.object_map(&mesh);
                let p = site
                    .placing_position(&o, &n, i, j)
                    .ok_or(EnvError::Action(action))?;
                at(p)
            }
        };
        Ok(PreparedStep {
            pose,
            error: None,
            noise_rng: None,
        })
    }

    /// The overhead map of the scene as it is: the last step's, borrowed,
    /// when the scene has not moved since it was rasterised.
    fn current_overhead(&self) -> Result<std::borrow::Cow<'_, [f64]>, EnvError> {
        Ok(match &self.state.overhead_cache {
            Some(o) => std::borrow::Cow::Borrowed(o.as_slice()),
            None => std::borrow::Cow::Owned(self.overhead(&self.current_poses()?)),
        })
    }

    /// The placing pose of `rock` commanded at action pixel (i, j) and `yaw`
    /// but executed with `e`, on the scene as it is
    /// ([`crate::env::noise::executed_placement`]), and the error executed.
    fn erroneous_pose(
        &self,
        rock: &Rock,
        action: Action,
        (i, j): (usize, usize),
        yaw: f64,
        e: crate::env::noise::PlacementError,
    ) -> Result<(Pose, crate::env::noise::PlacementError), EnvError> {
        let o = self.current_overhead()?;
        crate::env::noise::executed_placement(&self.state.config.site, &o, rock, (i, j), yaw, e)
            .ok_or(EnvError::Action(action))
    }

    /// Adds the next rock and starts its placement; [`StackEnv::advance_step`] runs it.
    pub(crate) fn begin_step(&mut self, prepared: PreparedStep) -> Result<(), EnvError> {
        let rock = self.next_rock()?.ok_or(EnvError::EpisodeOver)?.clone();
        let pose = prepared.pose;
        if let Some(rng) = prepared.noise_rng {
            self.state.noise_rng = rng;
        }
        let hull = rock.hull_body()?;
        let spawn = self.state.config.site.spawn_position();
        let body = self.world.add_hull(&hull, Pose::at(spawn))?;
        let task = self.world.begin_place(body, pose, &self.state.config.place);
        self.state.placed_rocks.push(rock);
        self.bodies.push(body);
        self.state.t += 1;
        self.state.overhead_cache = None;
        self.pending = Some(Pending {
            pose,
            error: prepared.error,
            task,
        });
        Ok(())
    }

    /// The configured reward metric of the scene with `overhead` and
    /// `current` poses, given its IoU_t and DIoU_t (computed already).
    pub(super) fn reward_metric_value(
        &self,
        overhead: &[f64],
        current: &[Pose],
        iou: f64,
        diou: f64,
    ) -> f64 {
        let t_len = self.state.config.episode_length;
        let site = &self.state.config.site;
        match self.state.config.reward_metric {
            RewardMetric::Iou => iou,
            RewardMetric::Or => occupancy_ratio(&self.built(overhead), &self.state.goal, site),
            RewardMetric::Diou => diou,
            RewardMetric::Dor => discounted_occupancy(
                &self.state.placed_poses,
                current,
                &self.state.goal,
                t_len,
                site,
            ),
        }
    }

    /// Runs the placement begun by [`StackEnv::begin_step`] for at most
    /// `max_physics_steps` more physics steps; `Some` with the step once it
    /// has finished.
    pub(crate) fn advance_step(
        &mut self,
        max_physics_steps: u64,
    ) -> Result<Option<Step>, EnvError> {
        let Pending { pose, error, task } = self.pending.as_mut().ok_or(EnvError::EpisodeOver)?;
        let (pose, error) = (*pose, *error);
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
            t: self.state.t,
            placing_pose: Some(pose),
            placement_error: error,
            ..Info::default()
        };
        let placement: Placement = match result {
            Ok(p) => p,
            Err(e) => {
                // The scene is unusable; end the episode and say why.
                self.state.over = true;
                self.state.placed_poses.push(pose);
                info.truncation = Some(e.to_string());
                let site = self.state.config.site;
                let observation = self.observation().unwrap_or_else(|_| Observation {
                    overhead: Array2::zeros((site.rows, site.cols)),
                    goal: Array2::zeros((site.rows, site.cols)),
                    object: Array2::zeros((site.object_pixels, site.object_pixels)),
                    site,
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
        self.state.placed_poses.push(placement.placed);
        info.placed_pose = Some(placement.placed);
        info.steps_controlled = placement.steps_controlled;
        info.steps_free = placement.steps_free;

        let current = self.current_poses()?;
        let overhead = self.overhead(&current);
        let t_len = self.state.config.episode_length;
        let site = self.state.config.site;
        info.iou = iou(&self.built(&overhead), &self.state.goal, &site);
        info.ad = average_discount(&self.state.placed_poses, &current, &site);
        info.diou = discounted_iou(
            &self.state.placed_poses,
            &current,
            &self.state.goal,
            t_len,
            &site,
        );
        for p in &current {
            let [x, y, _] = p.position;
            if !site.contains(x, y) {
                info.rocks_outside += 1;
            } else {
                let (u, v) = site.pixel_of(x, y);
                if self.state.goal.contains(u, v) {
                    info.rocks_in_goal += 1;
                }
            }
        }
        let metric = self.reward_metric_value(&overhead, &current, info.iou, info.diou);
        let reward = (metric - self.state.metric) * self.state.config.reward_scale;
        self.state.metric = metric;
        let terminated = self.state.t >= self.state.episode.len();
        self.state.over = terminated;
        let observation = self.observation_with(&overhead)?;
        self.state.overhead_cache = Some(overhead);
        Ok(Some(Step {
            observation,
            reward,
            terminated,
            truncated: false,
            info,
        }))
    }
}

/// A checked action and its placing pose ([`StackEnv::prepare_step`]).
pub(crate) struct PreparedStep {
    pose: Pose,
    /// The placement error executed, when placing is not exact.
    error: Option<crate::env::noise::PlacementError>,
    /// The error stream after this step's draw, committed when it begins.
    noise_rng: Option<ChaCha8Rng>,
}

/// A placement under way: its placing pose, the error it was executed
/// with, and the physics task.
pub(super) struct Pending {
    pose: Pose,
    error: Option<crate::env::noise::PlacementError>,
    task: Result<PlacementTask, PhysicsError>,
}

impl PreparedStep {
    /// The placing pose (the pose given to the pose reset).
    pub(crate) fn pose(&self) -> Pose {
        self.pose
    }
}
