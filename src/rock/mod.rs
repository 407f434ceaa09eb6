//! Rocks: triangle meshes with mass properties, and their OBJ / URDF files.
//!
//! Scans (PLY, OBJ, STL, in metres or millimetres, anywhere in their
//! scanner's frame) become rocks through [`Rock::from_scan`].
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
mod pieces;
mod ply;
mod poses;
mod scan;
mod set;
mod stl;
mod urdf;

pub use error::FileError;
pub use generate::{
    generate, subdivide, GenerateError, Generated, RockParams, DENSITY_RANGE, ROCK_FRICTION,
};
pub use hull::{convex_hull, HullError, HULL_TOLERANCE};
pub use mass::{mass_properties, mass_properties_about, principal_inertia, MassProperties};
pub use mesh::{point_bounds, EdgeDefects, TriMesh};
pub use model::{write_atomic, Rock, RockError, ShapeStats};
pub use obb::{oriented_bounding_box, trimesh_obb, Obb};
pub use obj::{parse_obj, read_obj};
pub use pieces::{decompose, ConvexPieces, Decomposition, DecompositionError};
pub use ply::{parse_ply, read_ply, read_ply_points};
pub use poses::{stable_poses, StablePose};
pub use scan::{
    inspect, read_mesh, read_points, read_surface, MeshFormat, ScanError, ScanOptions, ScanReport,
    SolidReport, Units, STONE_DENSITY, STONE_SIZE,
};
pub use set::{
    group_of, index_digits, rock_seed, standard_irregularities, RockSet, HELD_OUT_PER_500,
    STANDARD_GROUP_SIZE, STANDARD_SEED,
};
pub use stl::{parse_stl, read_stl};
pub use urdf::{parse_urdf, read_urdf, UrdfRock};
