//! Rocks: triangle meshes with mass properties, and their OBJ / URDF files.
//!
//! Readers accept the stackrl originals as they are (trimesh-written OBJ,
//! URDF with a relative mesh path, `<inertial>` and `<lateral_friction>`).

mod error;
mod generate;
mod hull;
mod mass;
mod mesh;
mod model;
mod obb;
mod obj;
mod urdf;

pub use error::FileError;
pub use generate::{
    generate, subdivide, GenerateError, Generated, RockParams, DENSITY_RANGE, ROCK_FRICTION,
};
pub use hull::{convex_hull, HullError, HULL_TOLERANCE};
pub use mass::{mass_properties, MassProperties};
pub use mesh::TriMesh;
pub use model::{write_atomic, Rock, RockError, ShapeStats};
pub use obb::{oriented_bounding_box, Obb};
pub use obj::{parse_obj, read_obj};
pub use urdf::{parse_urdf, read_urdf, UrdfRock};
