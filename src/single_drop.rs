//! One rock placed on empty ground with the placing procedure: the
//! `drystack drop` command and the parity fixtures' experiment.

use crate::bullet::{PhysicsError, PhysicsSettings, PlaceSettings, Placement, Pose, World};
use crate::env::observe::{object_map, placing_height_on_ground};
use crate::env::SPAWN_POSITION;
use crate::rock::Rock;

/// The centre-of-mass height at which the original places `rock` on empty
/// ground, from its object map (m). The map measures depth from the mesh
/// origin, so the lowest point touches the ground only when the centre of
/// mass is at the mesh origin's height; see [`object_map`].
pub fn resting_height(rock: &Rock) -> Option<f64> {
    placing_height_on_ground(&object_map(rock.shape()))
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
/// ([`resting_height`]).
pub fn drop_on_ground(
    rock: &Rock,
    x: f64,
    y: f64,
    z: Option<f64>,
    physics: &PhysicsSettings,
    place: &PlaceSettings,
) -> Result<DropOutcome, PhysicsError> {
    let hull = rock.hull_body()?;
    let z = match z {
        Some(z) => z,
        None => resting_height(rock).ok_or_else(|| {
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
