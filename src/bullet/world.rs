//! The safe owning wrapper over the shim's `dsb_world`.

use super::ffi;
use super::settings::{Engine, PhysicsSettings};
use std::ptr::NonNull;
use std::sync::atomic::{AtomicU64, Ordering};

/// Collision margin of every rock shape, m (PyBullet's URDF default).
pub const ROCK_MARGIN: f64 = 0.001;

/// Tolerance on |q| − 1 for a quaternion to count as unit.
pub const UNIT_QUATERNION_TOLERANCE: f64 = 1e-6;

static NEXT_WORLD_ID: AtomicU64 = AtomicU64::new(1);

/// Errors of the physics layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PhysicsError {
    /// A hull needs at least 4 points that do not all lie in one plane.
    #[error("degenerate convex hull: {0}")]
    DegenerateHull(String),
    /// NaN or infinity where a finite number is required.
    #[error("{0} is not finite")]
    NonFinite(&'static str),
    /// Mass must be a positive number of kilograms.
    #[error("mass must be > 0 kg, got {0}")]
    NonPositiveMass(f64),
    /// Friction must be a finite number ≥ 0.
    #[error("friction must be >= 0, got {0}")]
    BadFriction(f64),
    /// Orientations are unit quaternions (x, y, z, w).
    #[error("orientation is not a unit quaternion: |q| = {0}")]
    NonUnitQuaternion(f64),
    /// The body handle belongs to another world, or to this world before a reset.
    #[error("body handle belongs to another world")]
    ForeignBody,
    /// The body was removed, or is the static ground where a dynamic body is needed.
    #[error("body {0} is not a dynamic body of this world (removed, or the ground)")]
    NoSuchBody(i32),
    /// The simulation produced a NaN pose or a speed beyond the settings' bounds.
    #[error("physics blow-up: body {body} has a non-finite state or a speed beyond the bound after step {step}")]
    BlowUp {
        /// Index of the first body found in a bad state.
        body: i32,
        /// Steps taken by this world since it was created or reset.
        step: u64,
    },
    /// One placement ran past the simulated-time limit.
    #[error("placement exceeded {limit_steps} steps ({limit_s} s of simulated time)")]
    TimeLimit {
        /// The step limit: ⌊limit_s / time_step⌋.
        limit_steps: u64,
        /// The limit in simulated seconds.
        limit_s: f64,
    },
    /// Settings that cannot be used.
    #[error("invalid physics settings: {0}")]
    BadSettings(String),
    /// The engine reported a failure (for example, out of memory).
    #[error("Bullet shim failed: {0}")]
    Engine(String),
}

/// A pose of a body's centre-of-mass frame: position in metres and a unit
/// quaternion stored as (x, y, z, w).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Pose {
    /// Position of the centre of mass, m.
    pub position: [f64; 3],
    /// Orientation as a unit quaternion, x y z w.
    pub orientation_xyzw: [f64; 4],
}

impl Pose {
    /// The identity orientation at `position` (m).
    pub fn at(position: [f64; 3]) -> Self {
        Pose {
            position,
            orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
        }
    }

    /// True when the position is finite and the quaternion finite and of
    /// unit length to 1e-6: a pose a caller may give as a rock's rest.
    pub fn is_finite_unit(&self) -> bool {
        let norm = self.quaternion_norm();
        self.position
            .iter()
            .chain(&self.orientation_xyzw)
            .all(|x| x.is_finite())
            && (norm - 1.0).abs() <= 1e-6
    }

    fn quaternion_norm(&self) -> f64 {
        self.orientation_xyzw
            .iter()
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt()
    }

    /// Distance between the two positions, m.
    pub fn distance_to(&self, other: &Pose) -> f64 {
        let d: f64 = (0..3)
            .map(|k| (self.position[k] - other.position[k]).powi(2))
            .sum();
        d.sqrt()
    }

    /// Angle of the rotation from this orientation to `other`'s, radians in [0, π].
    pub fn angle_to(&self, other: &Pose) -> f64 {
        let a = self.to_isometry().rotation;
        let b = other.to_isometry().rotation;
        a.angle_to(&b)
    }

    /// As an nalgebra isometry (normalising the quaternion).
    pub fn to_isometry(&self) -> nalgebra::Isometry3<f64> {
        let [x, y, z, w] = self.orientation_xyzw;
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        nalgebra::Isometry3::from_parts(nalgebra::Translation3::from(self.position), q)
    }

    fn validate(&self) -> Result<(), PhysicsError> {
        if self.position.iter().any(|v| !v.is_finite()) {
            return Err(PhysicsError::NonFinite("pose position"));
        }
        if self.orientation_xyzw.iter().any(|v| !v.is_finite()) {
            return Err(PhysicsError::NonFinite("pose orientation"));
        }
        let n = self.quaternion_norm();
        if (n - 1.0).abs() > UNIT_QUATERNION_TOLERANCE {
            return Err(PhysicsError::NonUnitQuaternion(n));
        }
        Ok(())
    }

    fn to_ffi(self) -> ffi::dsb_pose {
        ffi::dsb_pose {
            position: self.position,
            orientation: self.orientation_xyzw,
        }
    }

    fn from_ffi(p: &ffi::dsb_pose) -> Self {
        Pose {
            position: p.position,
            orientation_xyzw: p.orientation,
        }
    }
}

/// Pose and velocities of a body, as PyBullet reports them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyState {
    /// Centre-of-mass pose.
    pub pose: Pose,
    /// Linear velocity of the centre of mass, m/s, world frame.
    pub linear_velocity: [f64; 3],
    /// Angular velocity, rad/s, world frame.
    pub angular_velocity: [f64; 3],
}

/// One contact point of a body, as PyBullet's `getContactPoints` reports it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// The other body, or `None` for the ground.
    pub other: Option<Body>,
    /// Point on the queried body, m, world frame.
    pub position_on_self: [f64; 3],
    /// Point on the other body, m, world frame.
    pub position_on_other: [f64; 3],
    /// Contact normal on the other body, pointing towards the queried body.
    pub normal_on_other: [f64; 3],
    /// Signed distance, m (negative = penetration). Points up to about 1.4 mm apart count.
    pub distance: f64,
    /// Normal impulse applied in the last step, N·s.
    pub normal_impulse: f64,
}

/// Handle to a body of one [`World`]. Copyable; every use is checked against
/// the world, so a stale or foreign handle gives an error, never a crash.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Body {
    world: u64,
    index: i32,
}

impl Body {
    /// Index of the body in its world, in creation order (the ground is 0).
    pub fn index(&self) -> i32 {
        self.index
    }
}

/// A convex rock to add to a world.
#[derive(Clone, Debug, PartialEq)]
pub struct HullBody {
    /// Hull points in the mesh frame, m. For parity with PyBullet, these are
    /// the three corners of every mesh face in face order (see [`HullBody::from_mesh`]),
    /// with coordinates rounded to single precision as Bullet's OBJ loader reads them.
    pub points: Vec<[f64; 3]>,
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the mesh frame, m.
    pub com: [f64; 3],
    /// Lateral friction coefficient (rocks: 0.6). Contacts use the product with the other body's.
    pub friction: f64,
    /// Empty: one convex hull of all of `points`. Otherwise the body is a
    /// compound of convex pieces (a concave stone): piece k is the hull of
    /// `points[piece_ends[k - 1]..piece_ends[k]]` (from 0 for k = 0); the
    /// ends rise strictly, by at least 4, and the last is `points.len()`.
    pub piece_ends: Vec<usize>,
}

impl HullBody {
    /// Builds the hull point list the way PyBullet's URDF importer does: the
    /// three corners of each triangle in order, duplicates included.
    pub fn from_mesh(
        vertices: &[[f64; 3]],
        triangles: &[[u32; 3]],
        mass: f64,
        com: [f64; 3],
        friction: f64,
    ) -> Result<Self, PhysicsError> {
        let mut points = Vec::with_capacity(triangles.len() * 3);
        for t in triangles {
            for &i in t {
                let v = vertices.get(i as usize).ok_or_else(|| {
                    PhysicsError::DegenerateHull(format!(
                        "triangle index {i} out of range ({} vertices)",
                        vertices.len()
                    ))
                })?;
                points.push(*v);
            }
        }
        if triangles.is_empty() {
            points.extend_from_slice(vertices);
        }
        Ok(HullBody {
            points,
            mass,
            com,
            friction,
            piece_ends: Vec::new(),
        })
    }

    /// A compound of convex pieces, each given by its points in the mesh
    /// frame (m): a concave stone's decomposition.
    pub fn from_pieces(
        pieces: &[&[[f64; 3]]],
        mass: f64,
        com: [f64; 3],
        friction: f64,
    ) -> HullBody {
        let mut points = Vec::new();
        let mut piece_ends = Vec::with_capacity(pieces.len());
        for p in pieces {
            points.extend_from_slice(p);
            piece_ends.push(points.len());
        }
        HullBody {
            points,
            mass,
            com,
            friction,
            piece_ends,
        }
    }

    /// Checks the body description: finite values, positive mass, a 3-D hull.
    pub fn validate(&self) -> Result<(), PhysicsError> {
        if self.points.iter().flatten().any(|v| !v.is_finite()) {
            return Err(PhysicsError::NonFinite("hull point"));
        }
        if self.com.iter().any(|v| !v.is_finite()) {
            return Err(PhysicsError::NonFinite("centre of mass"));
        }
        if !self.mass.is_finite() {
            return Err(PhysicsError::NonFinite("mass"));
        }
        if self.mass <= 0.0 {
            return Err(PhysicsError::NonPositiveMass(self.mass));
        }
        if !self.friction.is_finite() || self.friction < 0.0 {
            return Err(PhysicsError::BadFriction(self.friction));
        }
        if self.piece_ends.is_empty() {
            return check_spans_3d(&self.points);
        }
        if self.piece_ends.last() != Some(&self.points.len()) {
            return Err(PhysicsError::DegenerateHull(format!(
                "the last piece ends at point {:?}, not at the last of {} points",
                self.piece_ends.last(),
                self.points.len()
            )));
        }
        let mut start = 0;
        for (k, &end) in self.piece_ends.iter().enumerate() {
            if end < start + 4 {
                return Err(PhysicsError::DegenerateHull(format!(
                    "piece {k} holds {} points, at least 4 are needed",
                    end.saturating_sub(start)
                )));
            }
            check_spans_3d(&self.points[start..end]).map_err(|e| match e {
                PhysicsError::DegenerateHull(m) => {
                    PhysicsError::DegenerateHull(format!("piece {k}: {m}"))
                }
                other => other,
            })?;
            start = end;
        }
        Ok(())
    }
}

/// Rejects point sets with fewer than 4 points or all within one plane
/// (relative to their size).
fn check_spans_3d(points: &[[f64; 3]]) -> Result<(), PhysicsError> {
    use nalgebra::Vector3;
    if points.len() < 4 {
        return Err(PhysicsError::DegenerateHull(format!(
            "{} points given, at least 4 non-coplanar points are needed",
            points.len()
        )));
    }
    let p: Vec<Vector3<f64>> = points.iter().map(|a| Vector3::from(*a)).collect();
    let a = p[0];
    let (b, ab) = p
        .iter()
        .map(|q| (q, (q - a).norm()))
        .fold((&a, 0.0), |m, x| if x.1 > m.1 { x } else { m });
    if ab <= 0.0 {
        return Err(PhysicsError::DegenerateHull("all points coincide".into()));
    }
    let dir = (b - a) / ab;
    let (c, dc) = p
        .iter()
        .map(|q| (q, ((q - a) - dir * (q - a).dot(&dir)).norm()))
        .fold((&a, 0.0), |m, x| if x.1 > m.1 { x } else { m });
    if dc <= 1e-9 * ab {
        return Err(PhysicsError::DegenerateHull(
            "all points lie on one line".into(),
        ));
    }
    let n = dir.cross(&(c - a)).normalize();
    let dp = p.iter().map(|q| (q - a).dot(&n).abs()).fold(0.0, f64::max);
    if dp <= 1e-9 * ab {
        return Err(PhysicsError::DegenerateHull(
            "all points lie in one plane".into(),
        ));
    }
    Ok(())
}

/// A Bullet world with the static ground (half extents 10 × 10 × 1 m, top
/// face at z = 0) and any number of convex rocks.
///
/// It owns the C++ world and frees it, with every body in it, on drop.
/// `Send`, not `Sync`: see the [module docs](super).
pub struct World {
    raw: NonNull<ffi::dsb_world>,
    id: u64,
    settings: PhysicsSettings,
    dynamic: Vec<Body>,
    steps: u64,
    stepping: std::time::Duration,
}

// SAFETY: the C++ world is owned exclusively by this value and reached only
// through `&self`/`&mut self`; Bullet keeps no per-thread state for it (the one
// global, gDbvtMargin, is written once under std::call_once with the same value).
// Moving the owner to another thread is therefore sound. `World` stays !Sync
// (the raw pointer), since Bullet's const queries are not safe to run concurrently.
unsafe impl Send for World {}

pub(super) fn status(s: ffi::dsb_status, what: &str) -> Result<(), PhysicsError> {
    match s {
        ffi::dsb_status::DSB_OK => Ok(()),
        ffi::dsb_status::DSB_ERR_NULL => Err(PhysicsError::Engine(format!("{what}: null pointer"))),
        ffi::dsb_status::DSB_ERR_BAD_BODY => {
            Err(PhysicsError::Engine(format!("{what}: no such body")))
        }
        ffi::dsb_status::DSB_ERR_BAD_ARGUMENT => {
            Err(PhysicsError::Engine(format!("{what}: argument rejected")))
        }
        ffi::dsb_status::DSB_ERR_BLOW_UP => Err(PhysicsError::Engine(format!("{what}: blow-up"))),
        ffi::dsb_status::DSB_ERR_EXCEPTION => Err(PhysicsError::Engine(format!(
            "{what}: C++ exception (out of memory?)"
        ))),
    }
}

impl World {
    /// Creates a world with the ground in it. `PhysicsSettings::default()` is
    /// PyBullet's exact mode.
    pub fn new(settings: PhysicsSettings) -> Result<World, PhysicsError> {
        settings
            .validate()
            .map_err(|e| PhysicsError::BadSettings(e.0))?;
        static LAYOUT_OK: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        if !*LAYOUT_OK.get_or_init(layout_matches) {
            return Err(PhysicsError::Engine(
                "the shim was built with a different struct layout or a single-precision Bullet"
                    .into(),
            ));
        }
        let raw = Self::create_raw(&settings)?;
        Ok(World {
            raw,
            id: NEXT_WORLD_ID.fetch_add(1, Ordering::Relaxed),
            settings,
            dynamic: Vec::new(),
            steps: 0,
            stepping: std::time::Duration::ZERO,
        })
    }

    /// Wall time spent inside Bullet's stepping since the world was created
    /// (not reset by [`World::reset`]); for profiling.
    pub fn stepping_time(&self) -> std::time::Duration {
        self.stepping
    }

    fn create_raw(s: &PhysicsSettings) -> Result<NonNull<ffi::dsb_world>, PhysicsError> {
        let fs = ffi::dsb_settings {
            time_step: s.time_step,
            gravity: s.gravity,
            num_solver_iterations: s.num_solver_iterations,
            solver_mode: s.solver_mode,
            erp: s.erp,
            erp2: s.erp2,
            friction_erp: s.friction_erp,
            global_cfm: s.global_cfm,
            linear_slop: s.linear_slop,
            warmstarting_factor: s.warmstarting_factor,
            articulated_warmstarting_factor: s.articulated_warmstarting_factor,
            least_squares_residual_threshold: s.least_squares_residual_threshold,
            restitution_velocity_threshold: s.restitution_velocity_threshold,
            split_impulse_penetration_threshold: s.split_impulse_penetration_threshold,
            split_impulse_turn_erp: s.split_impulse_turn_erp,
            max_gyroscopic_force: s.max_gyroscopic_force,
            linear_damping: s.linear_damping,
            angular_damping: s.angular_damping,
            ground_friction: s.ground_friction,
            ground_margin: s.ground_margin,
            aabb_padding: s.aabb_padding,
            contact_reuse: s.contact_reuse,
            friction_scale: s.friction_scale,
            split_impulse: i32::from(s.split_impulse),
            force_update_all_aabbs: i32::from(s.force_update_all_aabbs),
            engine: match s.engine {
                Engine::Multibody => ffi::DSB_ENGINE_MULTIBODY as i32,
                Engine::Rigid => ffi::DSB_ENGINE_RIGID as i32,
            },
            bare_shapes: i32::from(s.bare_shapes),
        };
        let mut out: *mut ffi::dsb_world = std::ptr::null_mut();
        // SAFETY: both pointers are valid for the call; the shim writes `out`
        // only on success and copies the settings.
        let st = unsafe { ffi::dsb_world_new(&fs, &mut out) };
        status(st, "creating the world")?;
        NonNull::new(out).ok_or_else(|| PhysicsError::Engine("world creation returned null".into()))
    }

    /// The settings this world was made with.
    pub fn settings(&self) -> &PhysicsSettings {
        &self.settings
    }

    /// Steps taken since the world was created or last reset.
    pub fn step_count(&self) -> u64 {
        self.steps
    }

    /// Simulated time since the world was created or last reset, s.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.settings.time_step
    }

    /// The dynamic bodies, in creation order.
    pub fn bodies(&self) -> &[Body] {
        &self.dynamic
    }

    /// Empties the world back to the ground alone, like PyBullet's
    /// `resetSimulation` followed by the ground's creation. Handles of the old
    /// bodies become foreign.
    pub fn reset(&mut self) -> Result<(), PhysicsError> {
        let fresh = Self::create_raw(&self.settings)?;
        let old = std::mem::replace(&mut self.raw, fresh);
        // SAFETY: `old` came from dsb_world_new and is freed exactly once here.
        unsafe { ffi::dsb_world_free(old.as_ptr()) };
        self.id = NEXT_WORLD_ID.fetch_add(1, Ordering::Relaxed);
        self.dynamic.clear();
        self.steps = 0;
        Ok(())
    }

    fn check(&self, body: Body) -> Result<i32, PhysicsError> {
        if body.world != self.id {
            return Err(PhysicsError::ForeignBody);
        }
        Ok(body.index)
    }

    fn body_status(&self, s: ffi::dsb_status, index: i32, what: &str) -> Result<(), PhysicsError> {
        match s {
            ffi::dsb_status::DSB_ERR_BAD_BODY => Err(PhysicsError::NoSuchBody(index)),
            other => status(other, what),
        }
    }

    /// Adds a convex rock, or a compound of convex pieces. `spawn` is the pose of its mesh frame (PyBullet's
    /// `loadURDF` base position), so its centre of mass starts at
    /// `spawn.position + R·com`. Rocks are usually moved with
    /// [`reset_pose`](World::reset_pose) or [`place`](World::place) next.
    pub fn add_hull(&mut self, hull: &HullBody, spawn: Pose) -> Result<Body, PhysicsError> {
        hull.validate()?;
        spawn.validate()?;
        let desc = ffi::dsb_hull_desc {
            points: hull.points.as_ptr().cast::<f64>(),
            n_points: hull.points.len(),
            mass: hull.mass,
            com: hull.com,
            friction: hull.friction,
            margin: ROCK_MARGIN,
            spawn: spawn.to_ffi(),
            piece_ends: hull.piece_ends.as_ptr(),
            n_pieces: hull.piece_ends.len(),
        };
        let mut id = -1;
        // SAFETY: `desc.points` points at `hull.points`, which holds exactly
        // 3 * n_points contiguous f64 ([f64; 3] has no padding), and
        // `desc.piece_ends` at the n_pieces usize (= size_t) of
        // `hull.piece_ends`; both outlive the call, which only reads them.
        let st = unsafe { ffi::dsb_world_add_hull(self.raw.as_ptr(), &desc, &mut id) };
        status(st, "adding a hull")?;
        let body = Body {
            world: self.id,
            index: id,
        };
        self.dynamic.push(body);
        Ok(body)
    }

    /// Adds a static triangle mesh (e.g. a scanned ground surface) with the
    /// ground's friction and margin. The world shares the mesh's tree and
    /// keeps it alive. It stays until [`World::reset`], which leaves only the
    /// flat ground.
    pub fn add_mesh(&mut self, mesh: &super::StaticMesh) -> Result<(), PhysicsError> {
        let mut id = -1;
        // SAFETY: both pointers are valid (each owner outlives the call); the
        // shim takes its own reference to the mesh's data.
        let st = unsafe { ffi::dsb_world_add_mesh(self.raw.as_ptr(), mesh.as_ptr(), &mut id) };
        status(st, "adding a static mesh")
    }

    /// Removes a dynamic body and frees it. Its handle becomes invalid.
    pub fn remove(&mut self, body: Body) -> Result<(), PhysicsError> {
        let i = self.check(body)?;
        // SAFETY: the world pointer is valid; the shim checks the index.
        let st = unsafe { ffi::dsb_world_remove_body(self.raw.as_ptr(), i) };
        self.body_status(st, i, "removing a body")?;
        self.dynamic.retain(|b| *b != body);
        Ok(())
    }

    /// Advances the simulation by one time step. A NaN state or a speed
    /// beyond the settings' bounds afterwards is [`PhysicsError::BlowUp`].
    pub fn step(&mut self) -> Result<(), PhysicsError> {
        let mut bad = -1;
        let t0 = std::time::Instant::now();
        // SAFETY: the world pointer is valid and `bad` is a valid out-pointer.
        let st = unsafe {
            ffi::dsb_world_step(
                self.raw.as_ptr(),
                self.settings.max_linear_speed,
                self.settings.max_angular_speed,
                &mut bad,
            )
        };
        self.stepping += t0.elapsed();
        self.steps += 1;
        if st == ffi::dsb_status::DSB_ERR_BLOW_UP {
            return Err(PhysicsError::BlowUp {
                body: bad,
                step: self.steps,
            });
        }
        status(st, "stepping")
    }

    /// Sets a body's pose and zeroes its velocities, like PyBullet's
    /// `resetBasePositionAndOrientation`. The quaternion must be unit.
    pub fn reset_pose(&mut self, body: Body, pose: Pose) -> Result<(), PhysicsError> {
        let i = self.check(body)?;
        pose.validate()?;
        let p = pose.to_ffi();
        // SAFETY: valid world pointer and a pose that lives for the call.
        let st = unsafe { ffi::dsb_world_reset_pose(self.raw.as_ptr(), i, &p) };
        self.body_status(st, i, "resetting a pose")
    }

    /// Sets a body's linear (m/s) and angular (rad/s) velocity, like PyBullet's `resetBaseVelocity`.
    pub fn set_velocity(
        &mut self,
        body: Body,
        linear: [f64; 3],
        angular: [f64; 3],
    ) -> Result<(), PhysicsError> {
        let i = self.check(body)?;
        if linear.iter().chain(angular.iter()).any(|v| !v.is_finite()) {
            return Err(PhysicsError::NonFinite("velocity"));
        }
        // SAFETY: valid world pointer; both arrays hold 3 f64 and outlive the call.
        let st = unsafe {
            ffi::dsb_world_set_velocity(self.raw.as_ptr(), i, linear.as_ptr(), angular.as_ptr())
        };
        self.body_status(st, i, "setting a velocity")
    }

    /// Pose and velocities of a body.
    pub fn state(&self, body: Body) -> Result<BodyState, PhysicsError> {
        let i = self.check(body)?;
        let mut s = ffi::dsb_state::default();
        // SAFETY: valid world pointer and out-struct.
        let st = unsafe { ffi::dsb_world_get_state(self.raw.as_ptr(), i, &mut s) };
        self.body_status(st, i, "reading a state")?;
        Ok(BodyState {
            pose: Pose::from_ffi(&s.pose),
            linear_velocity: s.linear_velocity,
            angular_velocity: s.angular_velocity,
        })
    }

    /// Centre-of-mass pose of a body.
    pub fn pose(&self, body: Body) -> Result<Pose, PhysicsError> {
        Ok(self.state(body)?.pose)
    }

    /// Linear velocity of a body's centre of mass, m/s.
    pub fn linear_velocity(&self, body: Body) -> Result<[f64; 3], PhysicsError> {
        Ok(self.state(body)?.linear_velocity)
    }

    /// Angular velocity of a body, rad/s.
    pub fn angular_velocity(&self, body: Body) -> Result<[f64; 3], PhysicsError> {
        Ok(self.state(body)?.angular_velocity)
    }

    /// Number of contact points of a body (every point of every manifold
    /// touching it, as PyBullet counts them).
    pub fn contact_count(&self, body: Body) -> Result<usize, PhysicsError> {
        let i = self.check(body)?;
        let mut n = 0;
        // SAFETY: valid world pointer and out-pointer.
        let st = unsafe { ffi::dsb_world_contact_count(self.raw.as_ptr(), i, &mut n) };
        self.body_status(st, i, "counting contacts")?;
        Ok(n.max(0) as usize)
    }

    /// The contact points of a body.
    pub fn contacts(&self, body: Body) -> Result<Vec<Contact>, PhysicsError> {
        let i = self.check(body)?;
        let n = self.contact_count(body)?;
        let mut buf = vec![ffi::dsb_contact::default(); n];
        let mut total = 0usize;
        // SAFETY: `buf` holds `n` writable contacts and the shim writes at most `cap` of them.
        let st = unsafe {
            ffi::dsb_world_contacts(
                self.raw.as_ptr(),
                i,
                buf.as_mut_ptr(),
                buf.len(),
                &mut total,
            )
        };
        self.body_status(st, i, "reading contacts")?;
        buf.truncate(total.min(n));
        Ok(buf
            .iter()
            .map(|c| Contact {
                other: (c.body_b > 0).then_some(Body {
                    world: self.id,
                    index: c.body_b,
                }),
                position_on_self: c.position_on_a,
                position_on_other: c.position_on_b,
                normal_on_other: c.normal_on_b,
                distance: c.distance,
                normal_impulse: c.normal_impulse,
            })
            .collect())
    }

    /// Largest linear speed of any dynamic body, m/s (0 with none).
    pub fn max_linear_speed(&self) -> Result<f64, PhysicsError> {
        let mut v = 0.0;
        // SAFETY: valid world pointer and out-pointer.
        let st = unsafe { ffi::dsb_world_max_linear_speed(self.raw.as_ptr(), &mut v) };
        status(st, "reading speeds")?;
        Ok(v)
    }

    /// Mass (kg) and principal inertia (kg·m², diagonal in the mesh axes) that
    /// Bullet uses for a body. The inertia follows PyBullet's rule: a solid box
    /// the size of the collision shape's AABB, margins included.
    pub fn mass_properties(&self, body: Body) -> Result<(f64, [f64; 3]), PhysicsError> {
        let i = self.check(body)?;
        let mut m = 0.0;
        let mut inertia = [0.0; 3];
        // SAFETY: valid world pointer; `inertia` holds 3 writable f64.
        let st = unsafe {
            ffi::dsb_world_mass_properties(self.raw.as_ptr(), i, &mut m, inertia.as_mut_ptr())
        };
        self.body_status(st, i, "reading mass properties")?;
        Ok((m, inertia))
    }
}

impl Drop for World {
    fn drop(&mut self) {
        // SAFETY: `raw` came from dsb_world_new and is freed exactly once.
        unsafe { ffi::dsb_world_free(self.raw.as_ptr()) };
    }
}

/// Layout agreement between the C++ and Rust views of the shared structs.
pub(crate) fn layout_matches() -> bool {
    use std::mem::size_of;
    // SAFETY: these shim functions take no arguments and only return constants.
    unsafe {
        ffi::dsb_scalar_is_double() == 1
            && ffi::dsb_sizeof_settings() == size_of::<ffi::dsb_settings>()
            && ffi::dsb_sizeof_pose() == size_of::<ffi::dsb_pose>()
            && ffi::dsb_sizeof_state() == size_of::<ffi::dsb_state>()
            && ffi::dsb_sizeof_hull_desc() == size_of::<ffi::dsb_hull_desc>()
            && ffi::dsb_sizeof_contact() == size_of::<ffi::dsb_contact>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_struct_layouts_agree() {
        assert!(layout_matches());
    }

    #[test]
    fn degenerate_point_sets_are_rejected() {
        let flat = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ];
        assert!(matches!(
            check_spans_3d(&flat),
            Err(PhysicsError::DegenerateHull(_))
        ));
        let line = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [3.0, 0.0, 0.0],
        ];
        assert!(matches!(
            check_spans_3d(&line),
            Err(PhysicsError::DegenerateHull(_))
        ));
        assert!(matches!(
            check_spans_3d(&flat[..3]),
            Err(PhysicsError::DegenerateHull(_))
        ));
        let tet = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        assert!(check_spans_3d(&tet).is_ok());
    }
}
