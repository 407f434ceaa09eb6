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
/// `btContactSolverInfo::m_solverMode` bit: the first friction direction of a
/// contact does not follow its sliding velocity. The rigid-body solver needs it
/// (with two friction directions) to keep single drops and pile statistics
/// close to the multibody solver's implicit cone friction.
pub const SOLVER_DISABLE_VELOCITY_DEPENDENT_FRICTION_DIRECTION: i32 = 64;

/// Which Bullet dynamics a [`World`](super::World) runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Engine {
    /// PyBullet's: every rock a `btMultiBody` base in a
    /// `btSoftMultiBodyDynamicsWorld` with the multibody constraint solver.
    #[default]
    Multibody,
    /// Plain `btRigidBody` rocks in a `btDiscreteDynamicsWorld` with the
    /// sequential-impulse solver: the same shapes, masses and inertias.
    Rigid,
}

/// The two physics modes a user picks from (`--physics exact|fast`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PhysicsMode {
    /// PyBullet bit for bit ([`PhysicsSettings::default`]).
    #[default]
    Exact,
    /// Faster, with the thesis's statistics ([`PhysicsSettings::fast`]).
    Fast,
}

impl PhysicsMode {
    /// The settings of this mode.
    pub fn settings(self) -> PhysicsSettings {
        match self {
            PhysicsMode::Exact => PhysicsSettings::default(),
            PhysicsMode::Fast => PhysicsSettings::fast(),
        }
    }

    /// The settings of this mode with `solver_iterations` instead of its
    /// own count (50 exact, 20 fast) when given.
    pub fn settings_with_iterations(self, solver_iterations: Option<i32>) -> PhysicsSettings {
        let own = self.settings();
        PhysicsSettings {
            num_solver_iterations: solver_iterations.unwrap_or(own.num_solver_iterations),
            ..own
        }
    }

    /// The mode's name on the command line and in files: `exact` or `fast`.
    pub fn name(self) -> &'static str {
        match self {
            PhysicsMode::Exact => "exact",
            PhysicsMode::Fast => "fast",
        }
    }
}

impl std::fmt::Display for PhysicsMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is not a [`PhysicsMode`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown physics mode {0:?} (expected exact or fast)")]
pub struct UnknownMode(pub String);

impl std::str::FromStr for PhysicsMode {
    type Err = UnknownMode;
    fn from_str(s: &str) -> Result<Self, UnknownMode> {
        match s {
            "exact" => Ok(PhysicsMode::Exact),
            "fast" => Ok(PhysicsMode::Fast),
            _ => Err(UnknownMode(s.to_string())),
        }
    }
}

/// A [`PhysicsSettings`] value that is not usable: the message names the
/// first such field and what it must be.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct SettingsError(pub String);

/// Settings of one physics [`World`](super::World).
///
/// `PhysicsSettings::default()` is the exact mode: every value equals what
/// PyBullet's physics server uses, so drops end bit-for-bit as in PyBullet.
/// [`PhysicsSettings::fast`] is the fast mode (the rigid engine and its
/// settings), faster per core with the thesis's statistics. Fewer
/// `num_solver_iterations` in the exact mode is a milder speed-up. Both are
/// measured in `docs/performance.md`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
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
    /// The dynamics (PyBullet's multibodies, or plain rigid bodies).
    pub engine: Engine,
    /// Rigid engine only: collide the bare hull (in the centre-of-mass frame)
    /// and the bare ground box instead of PyBullet's compound wrappers. Mass
    /// and inertia stay the same.
    pub bare_shapes: bool,
    /// Rigid engine only: how far each broadphase box reaches beyond its
    /// shape, m. Pairs whose boxes overlap go through the narrowphase (GJK)
    /// every step. The multibody engine always uses Bullet's process-wide
    /// 0.02 m, the default.
    pub aabb_padding: f64,
    /// Rigid engine only: a pair of bodies whose relative pose moved less
    /// than this since its last narrowphase query (the motion of a point
    /// 0.1 m from the origin, m) keeps its contact points, refreshed, without
    /// a new query. 0 queries every pair every step (Bullet's behaviour).
    pub contact_reuse: f64,
    /// Rigid engine only: every contact's friction coefficient times this.
    /// The rigid solver bounds friction by a square of two directions, which
    /// holds up to √2 times more than the multibody solver's cone in some
    /// directions; a scale below 1 gives back the cone's statistics.
    pub friction_scale: f64,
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
            engine: Engine::Multibody,
            bare_shapes: false,
            aabb_padding: 0.02,
            contact_reuse: 0.0,
            friction_scale: 1.0,
        }
    }
}

impl PhysicsSettings {
    /// The fast mode: plain rigid bodies with bare shapes, whose resting
    /// contact pairs skip the narrowphase, with 5 mm broadphase padding
    /// instead of 20 mm, 20 solver iterations, and with friction scaled by 0.89
    /// (the mean reach of the rigid solver's friction square over the
    /// multibody cone's is 1.12; unscaled, rocks slide less than in the exact
    /// mode). Chosen by measurement: `drystack bench physics-modes`, with the
    /// figures in `docs/performance.md`.
    pub fn fast() -> Self {
        PhysicsSettings {
            engine: Engine::Rigid,
            bare_shapes: true,
            contact_reuse: 1e-5,
            friction_scale: 0.89,
            aabb_padding: 0.005,
            num_solver_iterations: 20,
            solver_mode: SOLVER_USE_WARMSTARTING
                | SOLVER_USE_2_FRICTION_DIRECTIONS
                | SOLVER_DISABLE_VELOCITY_DEPENDENT_FRICTION_DIRECTION
                | SOLVER_SIMD,
            ..Self::default()
        }
    }

    /// The exact mode with a different solver iteration count: a faster mode
    /// when `iterations` < 50.
    pub fn with_solver_iterations(iterations: i32) -> Self {
        PhysicsSettings {
            num_solver_iterations: iterations,
            ..Self::default()
        }
    }

    /// Checks that every value is usable, naming the first that is not.
    pub fn validate(&self) -> Result<(), SettingsError> {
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
                return Err(SettingsError(format!(
                    "physics setting {name} is {v}, not a finite number"
                )));
            }
        }
        if self.time_step <= 0.0 {
            return Err(SettingsError(format!(
                "physics setting time_step must be > 0 s, got {}",
                self.time_step
            )));
        }
        if self.num_solver_iterations < 1 {
            return Err(SettingsError(format!(
                "physics setting num_solver_iterations must be >= 1, got {}",
                self.num_solver_iterations
            )));
        }
        if self.max_linear_speed.is_nan()
            || self.max_linear_speed <= 0.0
            || self.max_angular_speed.is_nan()
            || self.max_angular_speed <= 0.0
        {
            return Err(SettingsError(
                "physics settings max_linear_speed and max_angular_speed must be > 0".into(),
            ));
        }
        if self.bare_shapes && self.engine != Engine::Rigid {
            return Err(SettingsError(
                "physics setting bare_shapes needs the rigid engine".into(),
            ));
        }
        if self.aabb_padding.is_nan() || self.aabb_padding < 0.0 {
            return Err(SettingsError(format!(
                "physics setting aabb_padding must be >= 0 m, got {}",
                self.aabb_padding
            )));
        }
        if self.contact_reuse.is_nan() || self.contact_reuse < 0.0 {
            return Err(SettingsError(format!(
                "physics setting contact_reuse must be >= 0 m, got {}",
                self.contact_reuse
            )));
        }
        if self.contact_reuse > 0.0 && self.engine != Engine::Rigid {
            return Err(SettingsError(
                "physics setting contact_reuse needs the rigid engine".into(),
            ));
        }
        if !(self.friction_scale > 0.0 && self.friction_scale.is_finite()) {
            return Err(SettingsError(format!(
                "physics setting friction_scale must be a finite number > 0, got {}",
                self.friction_scale
            )));
        }
        if self.friction_scale != 1.0 && self.engine != Engine::Rigid {
            return Err(SettingsError(
                "physics setting friction_scale needs the rigid engine".into(),
            ));
        }
        if self.aabb_padding != 0.02 && self.engine != Engine::Rigid {
            return Err(SettingsError(
                "physics setting aabb_padding other than 0.02 m needs the rigid engine".into(),
            ));
        }
        if self.ground_friction < 0.0 || self.ground_margin < 0.0 {
            return Err(SettingsError(
                "physics settings ground_friction and ground_margin must be >= 0".into(),
            ));
        }
        Ok(())
    }
}
