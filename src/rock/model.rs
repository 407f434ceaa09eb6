//! The `Rock` type: a mesh with mass properties, and its files.

use super::error::FileError;
use super::generate::{generate, GenerateError, RockParams, ROCK_FRICTION};
use super::mass::{mass_properties, mass_properties_about, MassProperties};
use super::mesh::TriMesh;
use super::obb::{oriented_bounding_box, trimesh_obb, Obb};
use super::pieces::{decompose, ConvexPieces, Decomposition, DecompositionError};
use super::urdf::read_urdf;
use nalgebra::{UnitQuaternion, Vector3};
use std::io::Write;
use std::path::{Path, PathBuf};

/// A rock: a closed triangle mesh (m) in its own frame, with mass, centre
/// of mass, inertia and friction. The physics simulates it as its convex
/// hull or, when it is concave and decomposed, as its convex pieces.
#[derive(Clone, Debug, PartialEq)]
pub struct Rock {
    /// Name, e.g. `75_012` (irregularity group and index).
    pub name: String,
    /// The mesh, m; vertices hold single-precision values.
    pub mesh: TriMesh,
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the mesh frame, m.
    pub com: [f64; 3],
    /// Inertia tensor about the centre of mass, mesh axes, kg·m².
    pub inertia: [[f64; 3]; 3],
    /// Lateral friction coefficient.
    pub friction: f64,
    /// How it was generated, for generated rocks.
    pub params: Option<RockParams>,
    /// Where the mesh frame's origin lies in the frame of the file the rock
    /// was read from, m (that frame's axes): a vertex at p in the mesh frame
    /// is at p + `source_offset` in the file. Non-zero for scans, whose
    /// frame is moved to the stone ([`Rock::from_scan`]); zero otherwise.
    pub source_offset: [f64; 3],
    /// The rotation (x, y, z, w) from the source file's axes to the mesh
    /// frame's: a file point f (m) is at R·(f − `source_offset`) in the mesh
    /// frame. Identity unless the rock was turned onto one of its resting
    /// faces ([`Rock::resting_on`]).
    pub source_rotation: [f64; 4],
    /// The convex pieces the physics and the maps use for a concave rock
    /// ([`Rock::decomposed`]); `None` for a rock simulated as its convex
    /// hull, as every generated rock is.
    pub pieces: Option<ConvexPieces>,
}

/// Shape statistics of a rock, as the thesis reports them.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ShapeStats {
    /// Hull vertices.
    pub vertices: usize,
    /// Volume, m³.
    pub volume: f64,
    /// Volume over the minimum-volume bounding box's volume.
    pub rectangularity: f64,
    /// Largest over smallest bounding-box extent.
    pub aspect: f64,
    /// Largest bounding-box extent, m.
    pub largest_extent: f64,
    /// Mass, kg.
    pub mass: f64,
}

/// Errors of reading, generating and writing rocks.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RockError {
    /// A file could not be read, parsed or written.
    #[error(transparent)]
    File(#[from] FileError),
    /// Generation failed.
    #[error(transparent)]
    Generate(#[from] GenerateError),
    /// Decomposition settings out of range.
    #[error(transparent)]
    Decomposition(#[from] DecompositionError),
    /// An index past the end of a rock set.
    #[error("rock index {index} is out of range (the set has {len} rocks)")]
    Index {
        /// The index asked for.
        index: usize,
        /// The set's size.
        len: usize,
    },
    /// A caller's mesh or material is not usable as a rock.
    #[error("{0}")]
    Invalid(String),
    /// A mesh is not usable as a rock.
    #[error("{path}: {message}")]
    Mesh {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl Rock {
    /// Generates a rock named `name` from `params`.
    pub fn generate(name: impl Into<String>, params: &RockParams) -> Result<Rock, RockError> {
        let g = generate(params)?;
        let mp = mass_properties(&g.mesh, g.density);
        Ok(Rock {
            name: name.into(),
            mesh: g.mesh,
            mass: mp.mass,
            com: mp.com,
            inertia: mp.inertia,
            friction: ROCK_FRICTION,
            params: Some(*params),
            source_offset: [0.0; 3],
            source_rotation: [0.0, 0.0, 0.0, 1.0],
            pieces: None,
        })
    }

    /// A rock from a caller's mesh (vertices in m, e.g. a scan of the rock in
    /// a gripper; a closed triangle mesh, its triangles counter-clockwise
    /// seen from outside), of uniform `density` (kg/m³) and lateral
    /// `friction`: its mass, centre of mass and inertia are computed from the
    /// mesh. The physics uses the mesh's convex hull, or convex pieces for a
    /// concave mesh ([`Decomposition::default`], [`Rock::decomposed`]).
    pub fn from_mesh(
        name: impl Into<String>,
        mesh: TriMesh,
        density: f64,
        friction: f64,
    ) -> Result<Rock, RockError> {
        let bad = |m: String| Err(RockError::Invalid(m));
        if !(density.is_finite() && density > 0.0) {
            return bad(format!("the density must be positive, got {density} kg/m³"));
        }
        if !(friction.is_finite() && friction >= 0.0) {
            return bad(format!(
                "the friction must be finite and ≥ 0, got {friction}"
            ));
        }
        if mesh.vertices.len() < 4 || mesh.triangles.len() < 4 {
            return bad(format!(
                "a rock needs at least 4 vertices and 4 triangles, got {} and {}",
                mesh.vertices.len(),
                mesh.triangles.len()
            ));
        }
        if let Some(v) = mesh
            .vertices
            .iter()
            .find(|v| v.iter().any(|c| !c.is_finite()))
        {
            return bad(format!("a vertex is not finite: {v:?}"));
        }
        if let Some(t) = mesh
            .triangles
            .iter()
            .find(|t| t.iter().any(|&k| k as usize >= mesh.vertices.len()))
        {
            return bad(format!(
                "triangle {t:?} names a vertex beyond the {} given",
                mesh.vertices.len()
            ));
        }
        if !mesh.is_closed() {
            return bad("the mesh is not closed (every edge must join exactly two faces)".into());
        }
        // About the mesh's own centre: a scan far from its frame's origin
        // would otherwise lose its inertia to cancellation.
        let (lo, hi) = mesh.bounds();
        let centre = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
        let mp = mass_properties_about(&mesh, density, centre);
        if !(mp.mass.is_finite() && mp.mass > 0.0) {
            return bad(format!(
                "the mesh encloses no volume (mass {} kg): are its triangles counter-clockwise from outside?",
                mp.mass
            ));
        }
        Ok(
            Rock::with_properties(name, mesh, &mp, friction)
                .decomposed(&Decomposition::default())?,
        )
    }

    /// A rock of `mesh` (m) with the mass properties computed from it, in
    /// the mesh frame.
    pub(crate) fn with_properties(
        name: impl Into<String>,
        mesh: TriMesh,
        mp: &MassProperties,
        friction: f64,
    ) -> Rock {
        Rock {
            name: name.into(),
            mesh,
            mass: mp.mass,
            com: mp.com,
            inertia: mp.inertia,
            friction,
            params: None,
            source_offset: [0.0; 3],
            source_rotation: [0.0, 0.0, 0.0, 1.0],
            pieces: None,
        }
    }

    /// The pose of the source file's frame (the scan's, in metres) when the
    /// rock's centre of mass is at `com_pose`, as the physics and the
    /// environment report it: what a robot that scanned the stone needs to
    /// place it. For a rock not read from a scan, the mesh frame's pose.
    pub fn source_pose(&self, com_pose: &crate::bullet::Pose) -> crate::bullet::Pose {
        let quat = |[x, y, z, w]: [f64; 4]| {
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z))
        };
        let (q, r) = (quat(com_pose.orientation_xyzw), quat(self.source_rotation));
        // A file point f is at p + q·(R·(f − offset) − com) in the world.
        let back = -(Vector3::from(self.com) + r * Vector3::from(self.source_offset));
        let p = Vector3::from(com_pose.position) + q * back;
        let o = (q * r).into_inner();
        crate::bullet::Pose {
            position: p.into(),
            orientation_xyzw: [o.i, o.j, o.k, o.w],
        }
    }

    /// The rock turned so that it rests on the face of `pose` (one of
    /// [`Rock::stable_poses`]): its mesh, pieces, centre of mass and inertia
    /// rotated by `pose.rotation_xyzw` about the mesh frame's origin, and
    /// the rotation kept in [`Rock::source_rotation`], so that
    /// [`Rock::source_pose`] still gives the scan's pose. Placed unrotated
    /// (or at any yaw), the turned rock lies on that face.
    pub fn resting_on(&self, pose: &super::poses::StablePose) -> Rock {
        let [x, y, z, w] = pose.rotation_xyzw;
        let s = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        let turn = |v: &[f64; 3]| -> [f64; 3] { (s * Vector3::from(*v)).into() };
        let turn_mesh = |m: &TriMesh| TriMesh {
            vertices: m.vertices.iter().map(turn).collect(),
            triangles: m.triangles.clone(),
        };
        let m = s.to_rotation_matrix().into_inner();
        let i = nalgebra::Matrix3::from_fn(|r, c| self.inertia[r][c]);
        let i = m * i * m.transpose();
        let [rx, ry, rz, rw] = self.source_rotation;
        let r = s * UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(rw, rx, ry, rz));
        let r = r.into_inner();
        Rock {
            name: self.name.clone(),
            mesh: turn_mesh(&self.mesh),
            mass: self.mass,
            com: turn(&self.com),
            inertia: std::array::from_fn(|a| std::array::from_fn(|b| i[(a, b)])),
            friction: self.friction,
            params: self.params,
            source_offset: self.source_offset,
            source_rotation: [r.i, r.j, r.k, r.w],
            pieces: self.pieces.as_ref().map(|p| ConvexPieces {
                mesh: turn_mesh(&p.mesh),
                ends: p.ends.clone(),
            }),
        }
    }

    /// The rock with every length times `factor` (> 0) about the mesh
    /// frame's origin, at the same density: mesh, pieces, centre of mass and
    /// source offset × factor, mass × factor³, inertia × factor⁵. Vertices
    /// are scaled in double precision (a generated rock's no longer hold
    /// single-precision values). For sites at another scale ([`crate::env::Site::scaled`]).
    pub fn scaled(&self, factor: f64) -> Rock {
        let scale = |v: &[f64; 3]| v.map(|x| x * factor);
        let scale_mesh = |m: &TriMesh| TriMesh {
            vertices: m.vertices.iter().map(scale).collect(),
            triangles: m.triangles.clone(),
        };
        Rock {
            name: self.name.clone(),
            mesh: scale_mesh(&self.mesh),
            mass: self.mass * factor.powi(3),
            com: scale(&self.com),
            inertia: self.inertia.map(|row| row.map(|x| x * factor.powi(5))),
            friction: self.friction,
            params: self.params,
            source_offset: scale(&self.source_offset),
            source_rotation: self.source_rotation,
            pieces: self.pieces.as_ref().map(|p| ConvexPieces {
                mesh: scale_mesh(&p.mesh),
                ends: p.ends.clone(),
            }),
        }
    }

    /// A rock whose mass (kg), centre of mass (m, mesh frame) and friction
    /// are given rather than computed: a recording's, or a URDF's. Nothing
    /// is checked here; the physics checks them when it builds the body
    /// ([`Rock::hull_body`]). The inertia (not used by the physics, which
    /// computes its own from the hull) is the mesh's at the uniform density
    /// that gives `mass`, about `com` by the parallel-axis theorem; zero for
    /// a mesh that encloses no volume or names vertices it does not have.
    pub fn with_mass(
        name: impl Into<String>,
        mesh: TriMesh,
        mass: f64,
        com: [f64; 3],
        friction: f64,
    ) -> Rock {
        let n = mesh.vertices.len();
        let usable = mesh.triangles.iter().flatten().all(|&k| (k as usize) < n)
            && mesh.vertices.iter().flatten().all(|c| c.is_finite());
        // At unit density; the inertia scales with the density, the centroid not.
        let unit = usable.then(|| mass_properties(&mesh, 1.0));
        let inertia = if let Some(unit) = unit.filter(|u| u.volume > 0.0 && mass.is_finite()) {
            let density = mass / unit.volume;
            let d: [f64; 3] = std::array::from_fn(|k| com[k] - unit.com[k]);
            let d2 = d.iter().map(|x| x * x).sum::<f64>();
            std::array::from_fn(|r| {
                std::array::from_fn(|c| {
                    let delta = if r == c { d2 } else { 0.0 };
                    density * unit.inertia[r][c] + mass * (delta - d[r] * d[c])
                })
            })
        } else {
            [[0.0; 3]; 3]
        };
        Rock {
            name: name.into(),
            mesh,
            mass,
            com,
            inertia,
            friction,
            params: None,
            source_offset: [0.0; 3],
            source_rotation: [0.0, 0.0, 0.0, 1.0],
            pieces: None,
        }
    }

    /// Reads a rock from a URDF file and the OBJ mesh it names. The mass,
    /// centre of mass, inertia and friction are the ones written in the URDF.
    /// The mesh must be closed; `require_convex` also demands convexity.
    pub fn from_urdf(path: impl AsRef<Path>, require_convex: bool) -> Result<Rock, RockError> {
        let path = path.as_ref();
        let u = read_urdf(path)?;
        let bad = |message: String| RockError::Mesh {
            path: u.mesh_path.clone(),
            message,
        };
        if !u.mesh.is_closed() {
            return Err(bad(
                "mesh is not closed (every edge must join exactly two faces)".into(),
            ));
        }
        let size = {
            let (lo, hi) = u.mesh.bounds();
            (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max)
        };
        if require_convex && !u.mesh.is_convex(1e-6 * size.max(1e-3)) {
            return Err(bad("mesh is not convex".into()));
        }
        let i = u.inertia;
        Ok(Rock {
            name: u.name.clone(),
            mesh: u.mesh,
            mass: u.mass,
            com: u.com,
            inertia: [[i[0], i[1], i[2]], [i[1], i[3], i[4]], [i[2], i[4], i[5]]],
            friction: u.friction,
            params: None,
            source_offset: [0.0; 3],
            source_rotation: [0.0, 0.0, 0.0, 1.0],
            pieces: None,
        })
    }

    /// The minimum-volume oriented bounding box of the mesh (every face normal tried).
    pub fn obb(&self) -> Obb {
        oriented_bounding_box(&self.mesh)
    }

    /// Shape statistics (rectangularity, aspect ratio, ...) with the
    /// minimum-volume bounding box ([`Rock::obb`]).
    pub fn stats(&self) -> ShapeStats {
        let obb = self.obb();
        let volume = self.mesh.signed_volume();
        ShapeStats {
            vertices: self.mesh.vertices.len(),
            volume,
            rectangularity: volume / obb.volume(),
            aspect: obb.extents[0] / obb.extents[2],
            largest_extent: obb.extents[0],
            mass: self.mass,
        }
    }

    /// Shape statistics measured as the reference measured them, with
    /// trimesh's `bounding_box_oriented` ([`trimesh_obb`]): rectangularity
    /// from its volume, aspect ratio and largest extent from its `extents`,
    /// which are those of the axis-aligned box around its corners. These are
    /// the figures of the thesis's shape table.
    pub fn reference_stats(&self) -> ShapeStats {
        let hull =
            super::hull::convex_hull(&self.mesh.vertices).unwrap_or_else(|_| self.mesh.clone());
        let obb = trimesh_obb(&hull);
        let e = obb.corner_aabb_extents();
        let (lo, hi) = (
            e.iter().copied().fold(f64::INFINITY, f64::min),
            e.iter().copied().fold(0.0, f64::max),
        );
        let volume = self.mesh.signed_volume();
        ShapeStats {
            vertices: self.mesh.vertices.len(),
            volume,
            rectangularity: volume / obb.volume(),
            aspect: hi / lo,
            largest_extent: hi,
            mass: self.mass,
        }
    }

    /// The rock as the physics and the maps see it, m, mesh frame: the
    /// convex pieces' hulls for a decomposed rock, else the mesh (whose
    /// convex hull the physics uses).
    pub fn shape(&self) -> &TriMesh {
        self.pieces.as_ref().map_or(&self.mesh, |p| &p.mesh)
    }

    /// Volume over the convex hull's volume: 1 for a convex rock, below for
    /// a concave one. NaN when the hull cannot be built.
    pub fn hull_ratio(&self) -> f64 {
        super::hull::convex_hull(&self.mesh.vertices)
            .map_or(f64::NAN, |h| self.mesh.signed_volume() / h.signed_volume())
    }

    /// The rock split into convex pieces ([`ConvexPieces`]) when its
    /// volume is below `d.below_hull_ratio` of its hull's; unchanged
    /// otherwise, and when the decomposition finds a single piece. The mass
    /// properties stay the mesh's.
    pub fn decomposed(self, d: &Decomposition) -> Result<Rock, DecompositionError> {
        let ratio = self.hull_ratio();
        self.decomposed_at(d, ratio)
    }

    /// [`Rock::decomposed`] for a rock whose [`Rock::hull_ratio`] is
    /// already known.
    pub(crate) fn decomposed_at(
        mut self,
        d: &Decomposition,
        hull_ratio: f64,
    ) -> Result<Rock, DecompositionError> {
        d.validate()?;
        self.pieces = None;
        if d.below_hull_ratio > 0.0 && hull_ratio < d.below_hull_ratio {
            self.pieces = decompose(&self.mesh, d).filter(|p| p.len() > 1);
        }
        Ok(self)
    }

    /// How many convex pieces the physics simulates the rock as: 1 for its
    /// convex hull.
    pub fn piece_count(&self) -> usize {
        self.pieces.as_ref().map_or(1, ConvexPieces::len)
    }

    /// A copy whose physics and maps shape is simplified: each convex piece
    /// (or, for a rock simulated as its hull, the hull) re-made as the
    /// convex hull of its points clustered in cubes of side `cell` (m,
    /// [`TriMesh::clustered`]), so that every point moves by less than
    /// √3·cell. The mesh itself, the mass properties, the stable poses and
    /// the scan's frame stay the original's. A piece whose clustered points
    /// no longer span a volume keeps its own hull.
    pub fn simplified(&self, cell: f64) -> Rock {
        let hull_of = |pts: &[[f64; 3]]| -> Option<TriMesh> {
            let (means, _) = super::mesh::cluster_points(pts, cell);
            super::hull::convex_hull(&means)
                .ok()
                .or_else(|| super::hull::convex_hull(pts).ok())
        };
        let pieces: Vec<&[[f64; 3]]> = match &self.pieces {
            Some(p) => (0..p.len()).map(|k| p.piece(k)).collect(),
            None => vec![&self.mesh.vertices],
        };
        let out = ConvexPieces::from_hulls(pieces.into_iter().filter_map(hull_of));
        let mut rock = self.clone();
        if !out.is_empty() {
            rock.pieces = Some(out);
        }
        rock
    }

    /// The rock's stable resting orientations on a plane, most probable
    /// first ([`stable_poses`](super::stable_poses)).
    pub fn stable_poses(&self) -> Vec<super::poses::StablePose> {
        super::poses::stable_poses(&self.mesh, self.com)
    }

    /// The physics body of this rock: its convex hull, or the compound of
    /// its convex pieces.
    pub fn hull_body(&self) -> Result<crate::bullet::HullBody, crate::bullet::PhysicsError> {
        if let Some(p) = &self.pieces {
            let pieces: Vec<&[[f64; 3]]> = (0..p.len()).map(|k| p.piece(k)).collect();
            return Ok(crate::bullet::HullBody::from_pieces(
                &pieces,
                self.mass,
                self.com,
                self.friction,
            ));
        }
        crate::bullet::HullBody::from_mesh(
            &self.mesh.vertices,
            &self.mesh.triangles,
            self.mass,
            self.com,
            self.friction,
        )
    }

    /// The OBJ text: vertices, one unit normal per vertex (the area-weighted
    /// mean of its faces' normals), faces `v//n` with the same index.
    pub fn obj_text(&self) -> String {
        let mut normals = vec![nalgebra::Vector3::<f64>::zeros(); self.mesh.vertices.len()];
        for t in &self.mesh.triangles {
            let [a, b, c] = t.map(|i| nalgebra::Vector3::from(self.mesh.vertices[i as usize]));
            let n = (b - a).cross(&(c - a));
            for &i in t {
                normals[i as usize] += n;
            }
        }
        let mut s = format!("# drystack {} rock {}\n", crate::VERSION, self.name);
        for v in &self.mesh.vertices {
            // Vertices hold single-precision values; their shortest f32 form reads back exactly.
            s += &format!("v {} {} {}\n", v[0] as f32, v[1] as f32, v[2] as f32);
        }
        for n in &normals {
            let n = n.try_normalize(0.0).unwrap_or_else(nalgebra::Vector3::z);
            s += &format!("vn {} {} {}\n", n.x as f32, n.y as f32, n.z as f32);
        }
        for t in &self.mesh.triangles {
            let [a, b, c] = t.map(|i| i + 1);
            s += &format!("f {a}//{a} {b}//{b} {c}//{c}\n");
        }
        s
    }

    /// The URDF text in the reference's layout, naming `mesh_file` (relative).
    pub fn urdf_text(&self, mesh_file: &str) -> String {
        let i = &self.inertia;
        let density = self.mass / self.mesh.signed_volume().max(f64::MIN_POSITIVE);
        // Grey by density, as the reference colours its rocks.
        let g = (0.6 - 0.2 * (density - 2200.0) / 400.0).clamp(0.2, 0.8);
        format!(
            r#"<?xml version="1.0"?>
<robot name="{name}">
  <link name="link">
    <contact>
      <lateral_friction value="{friction}"/>
    </contact>
    <inertial>
      <origin xyz="{x} {y} {z}" rpy="0 0 0"/>
      <mass value = "{mass}"/>
      <inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}" />
    </inertial>
    <visual name="visual">
      <geometry>
        <mesh filename="{mesh}"/>
      </geometry>
      <material name="material">
        <color rgba="{g} {g} {g} 1.0"/>
      </material>
    </visual>
    <collision name="collision">
      <geometry>
        <mesh filename="{mesh}"/>
      </geometry>
    </collision>
  </link>
</robot>
"#,
            name = self.name,
            friction = self.friction,
            x = self.com[0],
            y = self.com[1],
            z = self.com[2],
            mass = self.mass,
            ixx = i[0][0],
            ixy = i[0][1],
            ixz = i[0][2],
            iyy = i[1][1],
            iyz = i[1][2],
            izz = i[2][2],
            mesh = mesh_file,
            g = g,
        )
    }

    /// Writes `DIR/NAME.obj` and `DIR/NAME.urdf`, each through a temporary
    /// file and a rename, so no half-written file is ever left behind.
    pub fn write_files(&self, dir: impl AsRef<Path>) -> Result<(PathBuf, PathBuf), RockError> {
        let dir = dir.as_ref();
        let obj = dir.join(format!("{}.obj", self.name));
        let urdf = dir.join(format!("{}.urdf", self.name));
        write_atomic(&obj, self.obj_text().as_bytes())?;
        write_atomic(
            &urdf,
            self.urdf_text(&format!("{}.obj", self.name)).as_bytes(),
        )?;
        Ok((obj, urdf))
    }
}

/// Writes `bytes` to `path` through `path.tmp-PID` and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    let tmp = path.with_extension(format!(
        "{}.tmp-{}",
        path.extension().and_then(|e| e.to_str()).unwrap_or(""),
        std::process::id()
    ));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        FileError::io(path, "cannot write", &e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_and_urdf_round_trip_exactly() {
        let dir = std::env::temp_dir().join(format!("drystack-rock-rt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (k, s) in [0.5, 0.75, 1.0].iter().enumerate() {
            let rock = Rock::generate(
                format!("{}_{k:03}", (s * 100.0) as u32),
                &RockParams::thesis(*s, k as u64),
            )
            .unwrap();
            let (_, urdf) = rock.write_files(&dir).unwrap();
            let back = Rock::from_urdf(&urdf, true).unwrap();
            assert_eq!(back.name, rock.name);
            assert_eq!(back.mesh, rock.mesh);
            assert_eq!(back.mass, rock.mass);
            assert_eq!(back.com, rock.com);
            assert_eq!(back.inertia, rock.inertia);
            assert_eq!(back.friction, rock.friction);
        }
        // No temporary files are left behind.
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
            .collect();
        assert!(leftovers.is_empty());
    }

    #[test]
    fn generated_rocks_are_closed_convex_and_aligned() {
        for seed in 0..20 {
            let s = 0.5 + 0.025 * seed as f64;
            let rock = Rock::generate("r", &RockParams::thesis(s, seed)).unwrap();
            assert!(rock.mesh.is_closed(), "seed {seed}");
            assert!(rock.mesh.is_convex(1e-7), "seed {seed}");
            assert!(rock.mesh.signed_volume() > 0.0);
            // Aligned with the generator's bounding box: its axis-aligned box is that
            // box, centred at the origin, within 2·r_max, largest along x, smallest along z.
            let (lo, hi) = rock.mesh.bounds();
            assert!(
                (0..3).all(|k| hi[k] - lo[k] <= 2.0 * 0.0625 * (1.0 + 1e-6)),
                "{lo:?} {hi:?}"
            );
            for k in 0..3 {
                assert!((lo[k] + hi[k]).abs() < 1e-6, "seed {seed}: {lo:?} {hi:?}");
            }
            let e = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
            assert!(
                e[0] >= e[1] - 1e-6 && e[1] >= e[2] - 1e-6,
                "seed {seed}: {e:?}"
            );
            let density = rock.mass / rock.mesh.signed_volume();
            assert!((2200.0..=2600.0).contains(&density));
        }
    }

    #[test]
    fn unwritable_directories_are_clear_errors() {
        let rock = Rock::generate("x", &RockParams::thesis(0.5, 1)).unwrap();
        let err = rock.write_files("/nonexistent/dir").unwrap_err();
        assert!(err.to_string().contains("/nonexistent/dir/x.obj"), "{err}");
    }
}
