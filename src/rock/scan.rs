//! Scanned stones: meshes as scanners and mesh tools write them (PLY, OBJ or
//! STL; metres or millimetres; anywhere in the scanner's frame), checked and
//! turned into rocks.
//!
//! A scan's coordinates may sit hundreds of metres from its origin, where
//! the moments about that origin cancel catastrophically (a 0.1 m box at
//! 500 m gets a negative inertia). The rock's frame is therefore put at the
//! centre of the scan's bounding box, the vertices are moved there in double
//! precision, and the offset is kept ([`Rock::source_offset`]) so that every
//! pose of the rock can be given back as the pose of the scan's frame
//! ([`Rock::source_pose`]): a robot grasps the stone it scanned.

use super::error::FileError;
use super::hull::convex_hull;
use super::mass::{mass_properties, principal_inertia};
use super::mesh::{EdgeDefects, TriMesh};
use super::model::Rock;
use super::obj::read_obj;
use super::pieces::{Decomposition, DecompositionError};
use super::ply::read_ply;
use super::stl::read_stl;
use std::fmt;
use std::path::{Path, PathBuf};

/// The length units of a mesh file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Units {
    /// Metres.
    M,
    /// Millimetres.
    Mm,
    /// Decided from the mesh's size ([`Units::resolve`]).
    Auto,
}

impl Units {
    /// Parses `m`, `mm` or `auto`.
    pub fn parse(s: &str) -> Option<Units> {
        match s {
            "m" => Some(Units::M),
            "mm" => Some(Units::Mm),
            "auto" => Some(Units::Auto),
            _ => None,
        }
    }

    /// Metres per file unit (`Auto`: none until resolved).
    pub fn metres(self) -> Option<f64> {
        match self {
            Units::M => Some(1.0),
            Units::Mm => Some(1e-3),
            Units::Auto => None,
        }
    }

    /// The units a mesh of largest extent `extent` (file units) is read in:
    /// `M` and `Mm` as given; `Auto` reads metres when the extent is a
    /// plausible stone in metres ([`STONE_SIZE`]), millimetres when it is one
    /// in millimetres (10 to 5 000), and `None` otherwise.
    pub fn resolve(self, extent: f64) -> Option<Units> {
        let plausible = |metres: f64| (STONE_SIZE.0..=STONE_SIZE.1).contains(&metres);
        match self {
            Units::Auto if plausible(extent) => Some(Units::M),
            Units::Auto if plausible(extent * 1e-3) => Some(Units::Mm),
            Units::Auto => None,
            u => Some(u),
        }
    }
}

impl fmt::Display for Units {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Units::M => "m",
            Units::Mm => "mm",
            Units::Auto => "auto",
        })
    }
}

/// The largest extent a stone may have, m: from 1 cm to 5 m. Outside it a
/// mesh is far more likely in other units than a real stone.
pub const STONE_SIZE: (f64, f64) = (0.01, 5.0);

/// The densities a stone may have, kg/m³ (pumice to the densest ores).
pub const STONE_DENSITY: (f64, f64) = (300.0, 8000.0);

/// How to read a scan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScanOptions {
    /// The file's length units.
    pub units: Units,
    /// Uniform density, kg/m³.
    pub density: f64,
    /// Lateral friction coefficient.
    pub friction: f64,
    /// When a concave stone is split into convex pieces.
    pub decomposition: Decomposition,
}

impl Default for ScanOptions {
    /// Units decided from the size, 2 700 kg/m³ (granite, limestone),
    /// friction 0.6 (the generated rocks').
    fn default() -> Self {
        ScanOptions {
            units: Units::Auto,
            density: 2700.0,
            friction: super::generate::ROCK_FRICTION,
            decomposition: Decomposition::default(),
        }
    }
}

/// The mesh file formats read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MeshFormat {
    /// Stanford PLY, ASCII or binary.
    Ply,
    /// Wavefront OBJ.
    Obj,
    /// STL, ASCII or binary.
    Stl,
}

impl MeshFormat {
    /// The format of a file name's extension (any case).
    pub fn of(path: &Path) -> Option<MeshFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "ply" => Some(MeshFormat::Ply),
            "obj" => Some(MeshFormat::Obj),
            "stl" => Some(MeshFormat::Stl),
            _ => None,
        }
    }
}

/// Why a scan is not a usable stone. Every variant names the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScanError {
    /// The file could not be read or parsed.
    #[error(transparent)]
    File(#[from] FileError),
    /// Not a format read here.
    #[error("{}: not a mesh format drystack reads (.ply, .obj, .stl)", .0.display())]
    Format(PathBuf),
    /// Not a point-cloud format read here.
    #[error(
        "{}: not a point-cloud format drystack reads (.ply, or x y z text: .xyz, .txt, .pts)",
        .0.display()
    )]
    PointFormat(PathBuf),
    /// `Auto` units could not be decided.
    #[error(
        "{}: the mesh is {extent} file units across: as metres or as millimetres that is not \
         a stone of 1 cm to 5 m; give the units (m or mm), or rescale the file",
        path.display()
    )]
    Units {
        /// The file.
        path: PathBuf,
        /// Largest extent, file units.
        extent: f64,
    },
    /// The stone's size in the given units is not a stone's.
    #[error(
        "{}: read in {units} the stone is {size} m across, outside the 1 cm to 5 m a stone \
         may be{hint}",
        path.display(),
        hint = size_hint(*units, *size)
    )]
    Size {
        /// The file.
        path: PathBuf,
        /// The units it was read in.
        units: Units,
        /// Largest extent, m.
        size: f64,
    },
    /// Not a closed surface.
    #[error(
        "{}: the mesh is not closed: {} edges bound a single triangle and {} are shared by \
         more than two or run the same way twice; a solid needs every edge in exactly two \
         triangles, in opposite directions (close the scan's holes in its meshing tool first)",
        path.display(), defects.boundary, defects.non_manifold
    )]
    Open {
        /// The file.
        path: PathBuf,
        /// Its edge defects.
        defects: EdgeDefects,
    },
    /// Closed, but enclosing no positive volume.
    #[error(
        "{}: the mesh encloses {volume} m³: are its triangles counter-clockwise seen from \
         outside?",
        path.display()
    )]
    Inverted {
        /// The file.
        path: PathBuf,
        /// Signed volume, m³.
        volume: f64,
    },
    /// Decomposition settings out of range.
    #[error("{}: {source}", path.display())]
    Decomposition {
        /// The file.
        path: PathBuf,
        /// What is out of range.
        #[source]
        source: DecompositionError,
    },
    /// A density or friction a stone cannot have.
    #[error("{}: {what} {value} is outside {lo} to {hi}", path.display())]
    Material {
        /// The file.
        path: PathBuf,
        /// `density (kg/m³)` or `friction`.
        what: &'static str,
        /// The value given.
        value: f64,
        /// Least allowed.
        lo: f64,
        /// Most allowed.
        hi: f64,
    },
}

fn size_hint(units: Units, size: f64) -> &'static str {
    match units {
        Units::M if size > STONE_SIZE.1 => " (is the file in millimetres? read it with units mm)",
        Units::Mm if size < STONE_SIZE.0 => " (is the file in metres? read it with units m)",
        _ => "",
    }
}

/// Reads a mesh file by its extension, in the file's units.
pub fn read_mesh(path: impl AsRef<Path>) -> Result<(TriMesh, MeshFormat), ScanError> {
    let path = path.as_ref();
    let format = MeshFormat::of(path).ok_or_else(|| ScanError::Format(path.to_path_buf()))?;
    let mesh = match format {
        MeshFormat::Ply => read_ply(path)?,
        MeshFormat::Obj => read_obj(path)?,
        MeshFormat::Stl => read_stl(path)?,
    };
    Ok((mesh, format))
}

/// A surface scan (a site's ground: open meshes are fine) read in `units`
/// (`Auto`: metres when its largest extent is 0.01–5, else millimetres when
/// 10–5000), welded, in metres in the file's frame.
pub fn read_surface(path: impl AsRef<Path>, units: Units) -> Result<TriMesh, ScanError> {
    let path = path.as_ref();
    let (raw, _) = read_mesh(path)?;
    let welded = raw.welded();
    let s = metres_per_unit(path, units, &welded.vertices)?;
    Ok(TriMesh {
        vertices: welded.vertices.iter().map(|v| v.map(|x| x * s)).collect(),
        triangles: welded.triangles,
    })
}

/// A point cloud (a site seen by a depth camera or a laser scanner) read in
/// `units` (`Auto` as for [`read_surface`]), in metres in the file's frame:
/// a PLY file's vertices (faces, if any, ignored), or an XYZ text file
/// (`.xyz`, `.txt`, `.pts`: `x y z` per line, separated by spaces, tabs or
/// commas; further columns, blank lines and lines starting with `#` are
/// skipped).
pub fn read_points(path: impl AsRef<Path>, units: Units) -> Result<Vec<[f64; 3]>, ScanError> {
    let path = path.as_ref();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let raw = match ext.as_deref() {
        Some("ply") => super::ply::read_ply_points(path)?,
        Some("xyz" | "txt" | "pts") => read_xyz(path)?,
        _ => return Err(ScanError::PointFormat(path.to_path_buf())),
    };
    let s = metres_per_unit(path, units, &raw)?;
    Ok(raw.into_iter().map(|p| p.map(|x| x * s)).collect())
}

/// Metres per file unit of a surface or cloud whose points are `points`
/// (`Auto` decided from their largest extent).
fn metres_per_unit(path: &Path, units: Units, points: &[[f64; 3]]) -> Result<f64, ScanError> {
    let (lo, hi) = super::mesh::point_bounds(points);
    let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    let units = units.resolve(extent).ok_or(ScanError::Units {
        path: path.to_path_buf(),
        extent,
    })?;
    Ok(units.metres().expect("resolved units have a scale"))
}

fn read_xyz(path: &Path) -> Result<Vec<[f64; 3]>, FileError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| FileError::io(path, "cannot read point file", &e))?;
    let mut points = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut fields = line
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|f| !f.is_empty());
        let mut p = [0.0; 3];
        for (slot, axis) in p.iter_mut().zip(["x", "y", "z"]) {
            let field = fields.next().ok_or_else(|| {
                FileError::new(path, Some(n + 1), format!("no {axis} coordinate"))
            })?;
            *slot = field
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    FileError::new(
                        path,
                        Some(n + 1),
                        format!("{axis} is `{field}`, not a finite number"),
                    )
                })?;
        }
        points.push(p);
    }
    Ok(points)
}

/// What the library makes of a mesh file: its geometry, whether it is a
/// solid, and the solid's mass properties. Lengths in metres, positions in
/// the file's frame (its axes and origin, converted to metres).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ScanReport {
    /// The file.
    pub path: PathBuf,
    /// Its format.
    pub format: MeshFormat,
    /// The units it was read in (`Auto` resolved).
    pub units: Units,
    /// Vertices in the file.
    pub file_vertices: usize,
    /// Distinct vertices used by a triangle (repeats along seams joined).
    pub vertices: usize,
    /// Triangles (polygons split into fans).
    pub triangles: usize,
    /// Edges that keep it from being closed.
    pub defects: EdgeDefects,
    /// Bounding box extents, m.
    pub extents: [f64; 3],
    /// Bounding box centre, m: the origin of the rock's frame.
    pub centre: [f64; 3],
    /// The solid's properties, when the mesh is closed and outward.
    pub solid: Option<SolidReport>,
}

/// Mass properties of a closed scan ([`ScanReport::solid`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SolidReport {
    /// Volume, m³.
    pub volume: f64,
    /// Volume over the convex hull's volume (1 for a convex stone).
    pub hull_ratio: f64,
    /// Mass at the density given, kg.
    pub mass: f64,
    /// Centre of mass in the file's frame, m.
    pub com: [f64; 3],
    /// Principal moments of inertia about the centre of mass, ascending, kg·m².
    pub principal_inertia: [f64; 3],
    /// Convex pieces the physics uses: 1 for a stone simulated as its hull.
    pub pieces: usize,
    /// The pieces' volumes summed (overlaps twice), over the stone's
    /// volume: how much the physics' shape adds (1 = none). The hull's is
    /// `1 / hull_ratio`.
    pub pieces_volume_ratio: f64,
}

/// A mesh read, welded and in metres, about its bounding box's centre.
struct Local {
    report: ScanReport,
    mesh: TriMesh,
}

fn local(path: &Path, opts: &ScanOptions) -> Result<Local, ScanError> {
    let (raw, format) = read_mesh(path)?;
    let file_vertices = raw.vertices.len();
    let welded = raw.welded();
    let (lo, hi) = welded.bounds();
    let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    let units = opts.units.resolve(extent).ok_or(ScanError::Units {
        path: path.to_path_buf(),
        extent,
    })?;
    let s = units.metres().expect("resolved units have a scale");
    let size = extent * s;
    if !(STONE_SIZE.0..=STONE_SIZE.1).contains(&size) {
        return Err(ScanError::Size {
            path: path.to_path_buf(),
            units,
            size,
        });
    }
    // The centre in file units, so that moving there is exact before scaling.
    let c: [f64; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
    let mesh = TriMesh {
        vertices: welded
            .vertices
            .iter()
            .map(|v| std::array::from_fn(|k| (v[k] - c[k]) * s))
            .collect(),
        triangles: welded.triangles,
    };
    let report = ScanReport {
        path: path.to_path_buf(),
        format,
        units,
        file_vertices,
        vertices: mesh.vertices.len(),
        triangles: mesh.triangles.len(),
        defects: mesh.edge_defects(),
        extents: std::array::from_fn(|k| (hi[k] - lo[k]) * s),
        centre: c.map(|x| x * s),
        solid: None,
    };
    Ok(Local { report, mesh })
}

fn check_material(path: &Path, opts: &ScanOptions) -> Result<(), ScanError> {
    let bad = |what, value, (lo, hi): (f64, f64)| ScanError::Material {
        path: path.to_path_buf(),
        what,
        value,
        lo,
        hi,
    };
    if !(opts.density >= STONE_DENSITY.0 && opts.density <= STONE_DENSITY.1) {
        return Err(bad("density (kg/m³)", opts.density, STONE_DENSITY));
    }
    if !(opts.friction >= 0.0 && opts.friction <= 10.0) {
        return Err(bad("friction", opts.friction, (0.0, 10.0)));
    }
    opts.decomposition
        .validate()
        .map_err(|source| ScanError::Decomposition {
            path: path.to_path_buf(),
            source,
        })
}

/// Reports what a mesh file is ([`ScanReport`]); an open mesh is reported,
/// not refused. Unreadable files, undecidable units, implausible sizes and
/// materials are errors.
pub fn inspect(path: impl AsRef<Path>, opts: &ScanOptions) -> Result<ScanReport, ScanError> {
    let path = path.as_ref();
    check_material(path, opts)?;
    let Local { mut report, mesh } = local(path, opts)?;
    if report.defects.total() == 0 {
        let mp = mass_properties(&mesh, opts.density);
        if mp.volume > 0.0 {
            let hull = convex_hull(&mesh.vertices).map(|h| h.signed_volume());
            let hull_ratio = hull.map_or(f64::NAN, |h| mp.volume / h);
            let rock = Rock::with_properties("scan", mesh, &mp, opts.friction)
                .decomposed_at(&opts.decomposition, hull_ratio)
                .map_err(|source| ScanError::Decomposition {
                    path: path.to_path_buf(),
                    source,
                })?;
            let (pieces, pieces_volume) = rock
                .pieces
                .as_ref()
                .map_or((1, 1.0 / hull_ratio), |p| (p.len(), p.volume() / mp.volume));
            report.solid = Some(SolidReport {
                volume: mp.volume,
                hull_ratio,
                mass: mp.mass,
                com: std::array::from_fn(|k| mp.com[k] + report.centre[k]),
                principal_inertia: principal_inertia(&mp.inertia).0,
                pieces,
                pieces_volume_ratio: pieces_volume,
            });
        }
    }
    Ok(report)
}

impl Rock {
    /// A rock from a scan file (PLY, OBJ or STL by its extension): the mesh
    /// in metres, its frame at the centre of the scan's bounding box (the
    /// offset kept in [`Rock::source_offset`]), its mass properties from the
    /// mesh at `opts.density`. Refused with [`ScanError`]: an unreadable
    /// file, undecidable units, a stone outside 1 cm to 5 m, an open or
    /// non-manifold mesh (with its counts of bad edges), an inside-out one.
    pub fn from_scan(path: impl AsRef<Path>, opts: &ScanOptions) -> Result<Rock, ScanError> {
        let path = path.as_ref();
        check_material(path, opts)?;
        let Local { report, mesh } = local(path, opts)?;
        if report.defects.total() > 0 {
            return Err(ScanError::Open {
                path: path.to_path_buf(),
                defects: report.defects,
            });
        }
        let mp = mass_properties(&mesh, opts.density);
        if mp.volume.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return Err(ScanError::Inverted {
                path: path.to_path_buf(),
                volume: mp.volume,
            });
        }
        let name = path
            .file_stem()
            .map_or_else(|| "scan".into(), |s| s.to_string_lossy().into_owned());
        let mut rock = Rock::with_properties(name, mesh, &mp, opts.friction)
            .decomposed(&opts.decomposition)
            .map_err(|source| ScanError::Decomposition {
                path: path.to_path_buf(),
                source,
            })?;
        rock.source_offset = report.centre;
        Ok(rock)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_units_follow_the_stated_rule() {
        assert_eq!(Units::Auto.resolve(0.2), Some(Units::M));
        assert_eq!(Units::Auto.resolve(5.0), Some(Units::M));
        assert_eq!(Units::Auto.resolve(300.0), Some(Units::Mm));
        assert_eq!(Units::Auto.resolve(7.0), None);
        assert_eq!(Units::Auto.resolve(0.001), None);
        assert_eq!(Units::Auto.resolve(9000.0), None);
        assert_eq!(Units::Mm.resolve(0.2), Some(Units::Mm));
    }
}
