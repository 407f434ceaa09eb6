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
        if settings.velocity_threshold.is_nan()
            || settings.velocity_threshold < 0.0
            || settings.max_time.is_nan()
            || settings.max_time <= 0.0
        {
            return Err(PhysicsError::BadSettings(
                "place settings need velocity_threshold >= 0 and max_time > 0".into(),
            ));
        }
        // stackrl: int(MAX_STEP_TIME / time_step), truncated like Python's int().
        let limit_steps = (settings.max_time / self.settings().time_step) as u64;
        let max_time = settings.max_time;
        let over_limit = |steps: u64| {
            if steps > limit_steps {
                Err(PhysicsError::TimeLimit {
                    limit_steps,
                    limit_s: max_time,
                })
            } else {
                Ok(())
            }
        };

        self.reset_pose(body, pose)?;
        self.step()?;
        observer(self, Phase::Controlled);
        let mut steps = 1u64;
        if settings.smooth {
            while !(self.contact_count(body)? >= settings.min_contacts
                || self.at_rest(settings.velocity_threshold)?)
            {
                self.set_velocity(body, [0.0; 3], [0.0; 3])?;
                self.step()?;
                observer(self, Phase::Controlled);
                steps += 1;
                over_limit(steps)?;
            }
        }
        let placed = self.pose(body)?;
        let steps_controlled = steps;
        let initial_poses = self.all_poses()?;
        while !self.at_rest(settings.velocity_threshold)? {
            self.step()?;
            observer(self, Phase::Free);
            steps += 1;
            over_limit(steps)?;
        }
        Ok(Placement {
            requested: pose,
            placed,
            initial_poses,
            final_poses: self.all_poses()?,
            steps_controlled,
            steps_free: steps - steps_controlled,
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
