//! The placing procedure of the thesis (stackrl's `Simulator.step` with
//! smooth placing): pose reset, controlled descent, free phase.

use super::world::{Body, PhysicsError, Pose, World};
use serde::{Deserialize, Serialize};

/// Parameters of [`World::place`]. The defaults are the thesis's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlaceSettings {
    /// A placement ends when every rock's centre-of-mass speed is at most this, m/s.
    pub velocity_threshold: f64,
    /// The controlled descent ends once the new rock has this many contact points.
    pub min_contacts: usize,
    /// Simulated-time limit of one placement, s. Going past it is an error.
    pub max_time: f64,
    /// Controlled descent on (the thesis's smooth placing). Off: the rock is
    /// released right after the first step.
    pub smooth: bool,
}

impl Default for PlaceSettings {
    fn default() -> Self {
        PlaceSettings {
            velocity_threshold: 0.01,
            min_contacts: 3,
            max_time: 300.0,
            smooth: true,
        }
    }
}

/// Which phase of a placement a step belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// The first step after the pose reset and the controlled descent.
    Controlled,
    /// The free phase, until everything rests.
    Free,
}

/// The outcome of one placement.
#[derive(Clone, Debug, PartialEq)]
pub struct Placement {
    /// The pose given to the pose reset (the fixtures' `placing_pose`).
    pub requested: Pose,
    /// The new rock's pose after the controlled descent: the thesis's
    /// "placing pose", which the AD metric measures displacement from
    /// (the fixtures' `pose_after_controlled`).
    pub placed: Pose,
    /// Pose of every dynamic body at the start of the free phase, in creation order.
    pub initial_poses: Vec<(Body, Pose)>,
    /// Pose of every dynamic body at the end, in creation order.
    pub final_poses: Vec<(Body, Pose)>,
    /// Steps of the controlled phase, counting the first step after the reset.
    pub steps_controlled: u64,
    /// Steps of the free phase.
    pub steps_free: u64,
}

impl Placement {
    /// The new rock's final pose.
    pub fn final_pose_of(&self, body: Body) -> Option<Pose> {
        self.final_poses
            .iter()
            .find(|(b, _)| *b == body)
            .map(|(_, p)| *p)
    }
}

impl World {
    /// Places `body` at `pose` (its centre-of-mass pose) and simulates until
    /// everything rests:
    ///
    /// 1. reset the body's pose (velocities zeroed) and take one step;
    /// 2. while it has fewer than `min_contacts` contact points and some rock
    ///    moves faster than the threshold, zero its velocities and step;
    /// 3. record its pose (the placing pose);
    /// 4. step until every rock's linear speed is at most the threshold.
    ///
    /// More than ⌊max_time / time_step⌋ steps in total is
    /// [`PhysicsError::TimeLimit`]; a NaN state or runaway speed is
    /// [`PhysicsError::BlowUp`]. After either, [`World::reset`] makes the
    /// world usable again.
    pub fn place(
        &mut self,
        body: Body,
        pose: Pose,
        settings: &PlaceSettings,
    ) -> Result<Placement, PhysicsError> {
        self.place_observed(body, pose, settings, |_, _| {})
    }

    /// [`World::place`], calling `observer(world, phase)` after every step.
    pub fn place_observed(
        &mut self,
        body: Body,
        pose: Pose,
        settings: &PlaceSettings,
        mut observer: impl FnMut(&World, Phase),
    ) -> Result<Placement, PhysicsError> {
        let mut task = self.begin_place(body, pose, settings)?;
        loop {
            if let Some(p) = task.advance_observed(self, u64::MAX, &mut observer)? {
                return Ok(p);
            }
        }
    }

    /// Starts [`World::place`] without stepping: the returned task runs the
    /// placement a few physics steps at a time ([`PlacementTask::advance`]),
    /// so that a scheduler can interleave placements in several worlds.
    /// Run in one go or in slices, a placement gives the same result bit
    /// for bit: it pauses only between physics steps.
    pub fn begin_place(
        &mut self,
        body: Body,
        pose: Pose,
        settings: &PlaceSettings,
    ) -> Result<PlacementTask, PhysicsError> {
        if settings.velocity_threshold.is_nan()
            || settings.velocity_threshold < 0.0
            || settings.max_time.is_nan()
            || settings.max_time <= 0.0
        {
            return Err(PhysicsError::BadSettings(
                "place settings need velocity_threshold >= 0 and max_time > 0".into(),
            ));
        }
        // A body of another world fails here rather than midway.
        self.pose(body)?;
        Ok(PlacementTask {
            body,
            requested: pose,
            settings: settings.clone(),
            // stackrl: int(MAX_STEP_TIME / time_step), truncated like Python's int().
            limit_steps: (settings.max_time / self.settings().time_step) as u64,
            steps: 0,
            stage: Stage::Start,
        })
    }

    /// True when every dynamic body's centre-of-mass speed is at most `threshold` (m/s).
    pub fn at_rest(&self, threshold: f64) -> Result<bool, PhysicsError> {
        let v = self.max_linear_speed()?;
        if v.is_nan() {
            return Err(PhysicsError::BlowUp {
                body: -1,
                step: self.step_count(),
            });
        }
        Ok(v <= threshold)
    }

    fn all_poses(&self) -> Result<Vec<(Body, Pose)>, PhysicsError> {
        self.bodies()
            .iter()
            .map(|&b| Ok((b, self.pose(b)?)))
            .collect()
    }
}

/// A placement in progress, made by [`World::begin_place`]. It belongs to
/// the world that made it; advance it only with that world.
#[derive(Clone, Debug)]
pub struct PlacementTask {
    body: Body,
    requested: Pose,
    settings: PlaceSettings,
    limit_steps: u64,
    steps: u64,
    stage: Stage,
}

#[derive(Clone, Debug)]
enum Stage {
    /// Before the pose reset.
    Start,
    /// The controlled descent.
    Controlled,
    /// The free phase, after the placing pose was recorded.
    Free {
        placed: Pose,
        steps_controlled: u64,
        initial_poses: Vec<(Body, Pose)>,
    },
    /// Finished or failed.
    Done,
}

impl PlacementTask {
    /// Physics steps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Runs at most `max_steps` more physics steps: `Some` once the
    /// placement has finished, `None` when it needs more steps. An error
    /// ends the task (see [`World::place`]); advancing a finished task is
    /// [`PhysicsError::BadSettings`].
    pub fn advance(
        &mut self,
        world: &mut World,
        max_steps: u64,
    ) -> Result<Option<Placement>, PhysicsError> {
        self.advance_observed(world, max_steps, &mut |_, _| {})
    }

    /// [`PlacementTask::advance`], calling `observer(world, phase)` after every step.
    pub fn advance_observed(
        &mut self,
        world: &mut World,
        max_steps: u64,
        observer: &mut dyn FnMut(&World, Phase),
    ) -> Result<Option<Placement>, PhysicsError> {
        let result = self.run(world, max_steps, observer);
        if !matches!(result, Ok(None)) {
            self.stage = Stage::Done;
        }
        result
    }

    fn run(
        &mut self,
        world: &mut World,
        max_steps: u64,
        observer: &mut dyn FnMut(&World, Phase),
    ) -> Result<Option<Placement>, PhysicsError> {
        let body = self.body;
        let mut budget = max_steps;
        loop {
            // Every check below is a query; pausing before a step changes nothing.
            let phase = match &self.stage {
                Stage::Start => {
                    if budget == 0 {
                        return Ok(None);
                    }
                    world.reset_pose(body, self.requested)?;
                    Phase::Controlled
                }
                Stage::Controlled => {
                    let descending = self.settings.smooth
                        && !(world.contact_count(body)? >= self.settings.min_contacts
                            || world.at_rest(self.settings.velocity_threshold)?);
                    if !descending {
                        self.stage = Stage::Free {
                            placed: world.pose(body)?,
                            steps_controlled: self.steps,
                            initial_poses: world.all_poses()?,
                        };
                        continue;
                    }
                    Phase::Controlled
                }
                Stage::Free {
                    placed,
                    steps_controlled,
                    initial_poses,
                } => {
                    if world.at_rest(self.settings.velocity_threshold)? {
                        return Ok(Some(Placement {
                            requested: self.requested,
                            placed: *placed,
                            initial_poses: initial_poses.clone(),
                            final_poses: world.all_poses()?,
                            steps_controlled: *steps_controlled,
                            steps_free: self.steps - steps_controlled,
                        }));
                    }
                    Phase::Free
                }
                Stage::Done => {
                    return Err(PhysicsError::BadSettings(
                        "this placement has already ended".into(),
                    ))
                }
            };
            if budget == 0 {
                return Ok(None);
            }
            if matches!(self.stage, Stage::Controlled) {
                world.set_velocity(body, [0.0; 3], [0.0; 3])?;
            }
            world.step()?;
            observer(world, phase);
            self.steps += 1;
            budget -= 1;
            if matches!(self.stage, Stage::Start) {
                self.stage = Stage::Controlled;
            } else if self.steps > self.limit_steps {
                return Err(PhysicsError::TimeLimit {
                    limit_steps: self.limit_steps,
                    limit_s: self.settings.max_time,
                });
            }
        }
    }
}
