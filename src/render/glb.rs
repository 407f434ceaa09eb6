//! A built wall as a glTF 2.0 binary (`.glb`): the ground and each stone
//! in its rest pose, one node each, which common viewers (Blender, three.js,
//! a robot's digital twin) open.
//!
//! Coordinates are the site's: metres, z up. glTF's own convention is y up,
//! so the scene's root node turns z up onto y (a −90° turn about x); a
//! viewer shows the wall standing on its ground.

use crate::bullet::Pose;
use crate::rock::TriMesh;
use gltf::json;
use json::accessor::{ComponentType as Component, Type};
use json::validation::{Checked, USize64};

/// One mesh of the picture: its triangles in its own frame (m), where that
/// frame lies in the world, and its colour.
#[derive(Clone, Copy, Debug)]
pub struct GlbMesh<'a> {
    /// The node's name (a stone's, or "ground").
    pub name: &'a str,
    /// The triangles, in the mesh's own frame, m.
    pub mesh: &'a TriMesh,
    /// The pose of the mesh's frame in the world (m, unit quaternion x, y, z, w).
    pub frame: Pose,
    /// Base colour, linear RGBA in [0, 1].
    pub colour: [f32; 4],
}

/// Why a wall could not be written as glTF.
#[derive(Debug, thiserror::Error)]
pub enum GlbError {
    /// A mesh has more vertices or triangles than a glTF accessor indexes.
    #[error(
        "mesh {name} has {vertices} vertices and {triangles} triangles: too many for one glTF mesh"
    )]
    TooLarge {
        /// The mesh's name.
        name: String,
        /// Its vertex count.
        vertices: usize,
        /// Its triangle count.
        triangles: usize,
    },
    /// The JSON or the binary container could not be written.
    #[error("the glTF container could not be written: {0}")]
    Container(String),
}

/// The pose of a rock's mesh frame when its centre of mass (`com`, in the
/// mesh frame, m) rests at `pose`: what a [`GlbMesh`] of the rock's mesh takes.
pub fn mesh_frame(pose: &Pose, com: [f64; 3]) -> Pose {
    let iso = pose.to_isometry();
    let c = iso.rotation * nalgebra::Vector3::from(com);
    Pose {
        position: std::array::from_fn(|k| pose.position[k] - c[k]),
        orientation_xyzw: pose.orientation_xyzw,
    }
}

/// The meshes as one glTF binary: a node per mesh under a root node that
/// turns the site's z-up frame into glTF's y-up one, each with its own
/// material; positions as 32-bit floats, indices as 32-bit integers.
pub fn glb_bytes(meshes: &[GlbMesh]) -> Result<Vec<u8>, GlbError> {
    let mut root = json::Root::default();
    let mut bin: Vec<u8> = Vec::new();
    let buffer = root.push(json::Buffer {
        byte_length: USize64(0),
        name: None,
        uri: None,
        extensions: None,
        extras: Default::default(),
    });
    let children = meshes
        .iter()
        .map(|m| push_node(&mut root, &mut bin, buffer, m))
        .collect::<Result<Vec<_>, _>>()?;
    let half = std::f32::consts::FRAC_1_SQRT_2;
    let up = root.push(json::Node {
        children: Some(children),
        name: Some("site (z up)".into()),
        rotation: Some(json::scene::UnitQuaternion([-half, 0.0, 0.0, half])),
        ..Default::default()
    });
    let scene = root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        name: Some("wall".into()),
        nodes: vec![up],
    });
    root.scene = Some(scene);
    root.asset.generator = Some(format!("drystack {}", env!("CARGO_PKG_VERSION")));
    root.buffers[0].byte_length = USize64::from(bin.len());
    let json = json::serialize::to_vec(&root).map_err(|e| GlbError::Container(e.to_string()))?;
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            // to_vec writes the length it computes.
            length: 0,
        },
        json: json.into(),
        bin: Some(bin.into()),
    };
    glb.to_vec().map_err(|e| GlbError::Container(e.to_string()))
}

/// One mesh's node: its positions and indices appended to `bin`, their
/// accessors, its material and mesh, and the node at its frame.
fn push_node(
    root: &mut json::Root,
    bin: &mut Vec<u8>,
    buffer: json::Index<json::Buffer>,
    m: &GlbMesh,
) -> Result<json::Index<json::Node>, GlbError> {
    let (vertices, triangles) = (m.mesh.vertices.len(), m.mesh.triangles.len());
    if vertices > u32::MAX as usize || triangles > (u32::MAX / 3) as usize {
        return Err(GlbError::TooLarge {
            name: m.name.to_string(),
            vertices,
            triangles,
        });
    }
    let positions: Vec<[f32; 3]> = m
        .mesh
        .vertices
        .iter()
        .map(|v| v.map(|x| x as f32))
        .collect();
    let (lo, hi) = positions.iter().fold(
        ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]),
        |(lo, hi), p| {
            (
                std::array::from_fn(|k| lo[k].min(p[k])),
                std::array::from_fn(|k| hi[k].max(p[k])),
            )
        },
    );
    let bytes = positions.iter().flatten().flat_map(|x| x.to_le_bytes());
    let view = push_view(root, bin, buffer, bytes, json::buffer::Target::ArrayBuffer);
    // glTF requires the bounds of a POSITION accessor.
    let bounds = Some((
        json::Value::from(lo.to_vec()),
        json::Value::from(hi.to_vec()),
    ));
    let position = accessor(root, view, vertices, Component::F32, Type::Vec3, bounds);
    let bytes = m
        .mesh
        .triangles
        .iter()
        .flatten()
        .flat_map(|i| i.to_le_bytes());
    let view = push_view(
        root,
        bin,
        buffer,
        bytes,
        json::buffer::Target::ElementArrayBuffer,
    );
    let indices = accessor(
        root,
        view,
        3 * triangles,
        Component::U32,
        Type::Scalar,
        None,
    );
    let material = root.push(json::Material {
        name: Some(m.name.to_string()),
        pbr_metallic_roughness: json::material::PbrMetallicRoughness {
            base_color_factor: json::material::PbrBaseColorFactor(m.colour),
            metallic_factor: json::material::StrengthFactor(0.0),
            roughness_factor: json::material::StrengthFactor(0.9),
            ..Default::default()
        },
        // A scanned ground is an open surface: seen from both sides.
        double_sided: true,
        ..Default::default()
    });
    let mesh = root.push(json::Mesh {
        extensions: None,
        extras: Default::default(),
        name: Some(m.name.to_string()),
        primitives: vec![json::mesh::Primitive {
            attributes: [(Checked::Valid(json::mesh::Semantic::Positions), position)].into(),
            extensions: None,
            extras: Default::default(),
            indices: Some(indices),
            material: Some(material),
            mode: Checked::Valid(json::mesh::Mode::Triangles),
            targets: None,
        }],
        weights: None,
    });
    let [x, y, z, w] = m.frame.orientation_xyzw.map(|q| q as f32);
    Ok(root.push(json::Node {
        mesh: Some(mesh),
        name: Some(m.name.to_string()),
        rotation: Some(json::scene::UnitQuaternion([x, y, z, w])),
        translation: Some(m.frame.position.map(|p| p as f32)),
        ..Default::default()
    }))
}

/// An accessor of `count` elements of `type_` over the whole of `view`,
/// with its (min, max) bounds when given.
fn accessor(
    root: &mut json::Root,
    view: json::Index<json::buffer::View>,
    count: usize,
    component: Component,
    type_: Type,
    bounds: Option<(json::Value, json::Value)>,
) -> json::Index<json::Accessor> {
    let (min, max) = bounds.unzip();
    root.push(json::Accessor {
        buffer_view: Some(view),
        byte_offset: Some(USize64(0)),
        count: USize64::from(count),
        component_type: Checked::Valid(json::accessor::GenericComponentType(component)),
        extensions: None,
        extras: Default::default(),
        type_: Checked::Valid(type_),
        min,
        max,
        name: None,
        normalized: false,
        sparse: None,
    })
}

/// Appends `bytes` to `bin` (padded to 4 bytes, as accessors of 4-byte
/// components need) as a new buffer view of `target`.
fn push_view(
    root: &mut json::Root,
    bin: &mut Vec<u8>,
    buffer: json::Index<json::Buffer>,
    bytes: impl Iterator<Item = u8>,
    target: json::buffer::Target,
) -> json::Index<json::buffer::View> {
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let start = bin.len();
    bin.extend(bytes);
    root.push(json::buffer::View {
        buffer,
        byte_length: USize64::from(bin.len() - start),
        byte_offset: Some(USize64::from(start)),
        byte_stride: None,
        name: None,
        target: Some(Checked::Valid(target)),
        extensions: None,
        extras: Default::default(),
    })
}
