//! One rock placed on empty ground with the placing procedure: the
//! `drystack drop` command and the parity fixtures' experiment.

use crate::bullet::{
    HullBody, PhysicsError, PhysicsSettings, PlaceSettings, Placement, Pose, World,
};
use crate::env::observe::{object_map, placing_height_on_ground};
use crate::rock::TriMesh;

/// Where a new rock waits before it is placed: stackrl's spawn position
/// (0, 0, max_z + 0.125) m with identity orientation, for the mesh frame.
pub const SPAWN_POSITION: [f64; 3] = [0.0, 0.0, 0.5];

/// A rock to drop: its mesh (m), mass (kg), centre of mass (m, mesh frame)
/// and lateral friction.
#[derive(Clone, Debug, PartialEq)]
pub struct RockSpec {
    /// The closed convex mesh, m.
    pub mesh: TriMesh,
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the mesh frame, m.
    pub com: [f64; 3],
    /// Lateral friction coefficient.
    pub friction: f64,
}

impl From<&crate::rock::Rock> for RockSpec {
    /// A generated or loaded rock's mesh, mass, centre of mass and friction.
    fn from(r: &crate::rock::Rock) -> Self {
        RockSpec {
            mesh: r.mesh.clone(),
            mass: r.mass,
            com: r.com,
            friction: r.friction,
        }
    }
}

impl RockSpec {
    /// The physics body of this rock (hull points as PyBullet builds them).
    pub fn hull(&self) -> Result<HullBody, PhysicsError> {
        HullBody::from_mesh(
            &self.mesh.vertices,
            &self.mesh.triangles,
            self.mass,
            self.com,
            self.friction,
        )
    }

    /// The centre-of-mass height at which the original places this rock on
    /// empty ground, from its object map (m). The map measures depth from the
    /// mesh origin, so the lowest point touches the ground only when the centre
    /// of mass is at the mesh origin's height; see [`object_map`].
    pub fn resting_height(&self) -> Option<f64> {
        placing_height_on_ground(&object_map(&self.mesh))
    }
}

/// Result of [`drop_on_ground`].
#[derive(Clone, Debug, PartialEq)]
pub struct DropOutcome {
    /// The placing procedure's result.
    pub placement: Placement,
    /// The rock's final pose.
    pub final_pose: Pose,
    /// Contact points of the rock at the end.
    pub final_contacts: usize,
}

/// Places `rock` on empty ground with its centre of mass at (x, y, z) (m),
/// identity orientation. Without `z`, the rock starts touching the ground
/// ([`RockSpec::resting_height`]).
pub fn drop_on_ground(
    rock: &RockSpec,
    x: f64,
    y: f64,
    z: Option<f64>,
    physics: &PhysicsSettings,
    place: &PlaceSettings,
) -> Result<DropOutcome, PhysicsError> {
    let hull = rock.hull()?;
    let z = match z {
        Some(z) => z,
        None => rock.resting_height().ok_or_else(|| {
            PhysicsError::DegenerateHull("the rock covers no pixel of the object map".into())
        })?,
    };
    let mut world = World::new(physics.clone())?;
    let body = world.add_hull(&hull, Pose::at(SPAWN_POSITION))?;
    let placement = world.place(body, Pose::at([x, y, z]), place)?;
    let final_pose = world.pose(body)?;
    let final_contacts = world.contact_count(body)?;
    Ok(DropOutcome {
        placement,
        final_pose,
        final_contacts,
    })
}
