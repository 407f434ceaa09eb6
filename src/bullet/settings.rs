//! Engine settings. The defaults are PyBullet 3.2.7's, as recorded from the
//! bullet3 source its wheels were built from (the "exact mode").

use serde::{Deserialize, Serialize};

/// `btContactSolverInfo::m_solverMode` bit: warm starting.
pub const SOLVER_USE_WARMSTARTING: i32 = 4;
/// `btContactSolverInfo::m_solverMode` bit: two friction directions per contact
/// (with implicit cone friction, since `SOLVER_DISABLE_IMPLICIT_CONE_FRICTION` stays clear).
pub const SOLVER_USE_2_FRICTION_DIRECTIONS: i32 = 16;
/// `btContactSolverInfo::m_solverMode` bit: SIMD solver path (no effect in double precision).
pub const SOLVER_SIMD: i32 = 256;

/// Settings of one physics [`World`](super::World).
///
/// `PhysicsSettings::default()` is the exact mode: every value equals what
/// PyBullet's physics server uses, so drops end bit-for-bit as in PyBullet.
/// Only `num_solver_iterations` is meant to be lowered for a faster mode
/// (20 iterations keeps single drops within 0.025 mm of the exact mode).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PhysicsSettings {
    /// Length of one step, s. The thesis evaluates at 0.01 s and trained at 0.0125 s.
    pub time_step: f64,
    /// Gravity, m/s².
    pub gravity: [f64; 3],
    /// Solver iterations per step (PyBullet: 50).
    pub num_solver_iterations: i32,
    /// `m_solverMode` bits. PyBullet's effective value is warm starting | two
    /// friction directions | SIMD = 276, which turns on Bullet's implicit cone
    /// friction. (The struct default, 260, is what the fixtures' source notes
    /// list; with it all 24 recorded drops depart from PyBullet at their first
    /// contact, with 276 every step of every drop is bit-identical.)
    pub solver_mode: i32,
    /// Non-contact error reduction parameter.
    pub erp: f64,
    /// Contact error reduction parameter used by multibody contacts (PyBullet: 0.08).
    pub erp2: f64,
    /// Friction error reduction parameter.
    pub friction_erp: f64,
    /// Global constraint force mixing.
    pub global_cfm: f64,
    /// Contact slop, m.
    pub linear_slop: f64,
    /// Warm-starting factor of rigid-body contacts.
    pub warmstarting_factor: f64,
    /// Warm-starting factor of articulated contacts (unused unless enabled in `solver_mode`).
    pub articulated_warmstarting_factor: f64,
    /// Solver residual at which iterations stop early.
    pub least_squares_residual_threshold: f64,
    /// Restitution velocity threshold, m/s.
    pub restitution_velocity_threshold: f64,
    /// Split-impulse flag. PyBullet sets it; the multibody solver ignores it.
    pub split_impulse: bool,
    /// Split-impulse penetration threshold, m.
    pub split_impulse_penetration_threshold: f64,
    /// Split-impulse turn ERP.
    pub split_impulse_turn_erp: f64,
    /// Bound on the gyroscopic force.
    pub max_gyroscopic_force: f64,
    /// Linear damping of each body (btMultiBody default 0.04 in single precision).
    pub linear_damping: f64,
    /// Angular damping of each body.
    pub angular_damping: f64,
    /// Lateral friction of the ground (PyBullet's default 0.5). Contacts use the product.
    pub ground_friction: f64,
    /// Collision margin of the ground box, m.
    pub ground_margin: f64,
    /// Update every AABB each step, not only those of active bodies (PyBullet: false).
    pub force_update_all_aabbs: bool,
    /// A body moving faster than this after a step is a blow-up, m/s.
    pub max_linear_speed: f64,
    /// A body turning faster than this after a step is a blow-up, rad/s.
    pub max_angular_speed: f64,
}

impl Default for PhysicsSettings {
    fn default() -> Self {
        PhysicsSettings {
            time_step: 0.01,
            gravity: [0.0, 0.0, -9.8],
            num_solver_iterations: 50,
            solver_mode: SOLVER_USE_WARMSTARTING | SOLVER_USE_2_FRICTION_DIRECTIONS | SOLVER_SIMD,
            erp: 0.2,
            erp2: 0.08,
            friction_erp: 0.2,
            global_cfm: 0.0,
            linear_slop: 0.00001,
            warmstarting_factor: 0.1,
            articulated_warmstarting_factor: 0.85,
            least_squares_residual_threshold: 1e-7,
            // Bullet initialises these from float literals; widening keeps its exact values.
            restitution_velocity_threshold: f64::from(0.2f32),
            split_impulse: true,
            split_impulse_penetration_threshold: f64::from(-0.04f32),
            split_impulse_turn_erp: f64::from(0.1f32),
            max_gyroscopic_force: 100.0,
            linear_damping: f64::from(0.04f32),
            angular_damping: f64::from(0.04f32),
            ground_friction: 0.5,
            ground_margin: 0.001,
            force_update_all_aabbs: false,
            max_linear_speed: 50.0,
            max_angular_speed: 1000.0,
        }
    }
}

impl PhysicsSettings {
    /// The exact mode with a different solver iteration count: a faster mode
    /// when `iterations` < 50.
    pub fn with_solver_iterations(iterations: i32) -> Self {
        PhysicsSettings {
            num_solver_iterations: iterations,
            ..Self::default()
        }
    }

    /// Checks that every value is usable, naming the first that is not.
    pub fn validate(&self) -> Result<(), String> {
        let finite = [
            ("time_step", self.time_step),
            ("gravity[0]", self.gravity[0]),
            ("gravity[1]", self.gravity[1]),
            ("gravity[2]", self.gravity[2]),
            ("erp", self.erp),
            ("erp2", self.erp2),
            ("friction_erp", self.friction_erp),
            ("global_cfm", self.global_cfm),
            ("linear_slop", self.linear_slop),
            ("warmstarting_factor", self.warmstarting_factor),
            (
                "least_squares_residual_threshold",
                self.least_squares_residual_threshold,
            ),
            ("linear_damping", self.linear_damping),
            ("angular_damping", self.angular_damping),
            ("ground_friction", self.ground_friction),
            ("ground_margin", self.ground_margin),
        ];
        for (name, v) in finite {
            if !v.is_finite() {
                return Err(format!(
                    "physics setting {name} is {v}, not a finite number"
                ));
            }
        }
        if self.time_step <= 0.0 {
            return Err(format!(
                "physics setting time_step must be > 0 s, got {}",
                self.time_step
            ));
        }
        if self.num_solver_iterations < 1 {
            return Err(format!(
                "physics setting num_solver_iterations must be >= 1, got {}",
                self.num_solver_iterations
            ));
        }
        if self.max_linear_speed.is_nan()
            || self.max_linear_speed <= 0.0
            || self.max_angular_speed.is_nan()
            || self.max_angular_speed <= 0.0
        {
            return Err(
                "physics settings max_linear_speed and max_angular_speed must be > 0".into(),
            );
        }
        if self.ground_friction < 0.0 || self.ground_margin < 0.0 {
            return Err("physics settings ground_friction and ground_margin must be >= 0".into());
        }
        Ok(())
    }
}
