//! Rocks: triangle meshes with mass properties, and their OBJ / URDF files.
//!
//! Readers accept the stackrl originals as they are (trimesh-written OBJ,
//! URDF with a relative mesh path, `<inertial>` and `<lateral_friction>`).

mod error;
mod mesh;
mod obj;
mod urdf;

pub use error::FileError;
pub use mesh::TriMesh;
pub use obj::{parse_obj, read_obj};
pub use urdf::{parse_urdf, read_urdf, UrdfRock};
