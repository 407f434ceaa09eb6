//! URDF reading, for rocks in the reference's layout: one link with
//! `<contact><lateral_friction>`, `<inertial>` (origin, mass, inertia) and a
//! collision mesh given by a path relative to the URDF file.

use super::error::FileError;
use super::mesh::TriMesh;
use super::obj::read_obj;
use std::path::{Path, PathBuf};

/// Lateral friction when a URDF does not give one (the thesis's rocks: 0.6).
pub const DEFAULT_ROCK_FRICTION: f64 = 0.6;

/// A rock as described by a URDF file.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfRock {
    /// The robot name.
    pub name: String,
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass (inertial origin) in the mesh frame, m.
    pub com: [f64; 3],
    /// Roll, pitch, yaw of the inertial frame, rad.
    pub inertial_rpy: [f64; 3],
    /// Inertia tensor ixx, ixy, ixz, iyy, iyz, izz, kg·m². PyBullet ignores
    /// it by default (it uses the AABB-box rule); it is kept for export.
    pub inertia: [f64; 6],
    /// Lateral friction coefficient.
    pub friction: f64,
    /// The collision mesh file, resolved against the URDF's folder.
    pub mesh_path: PathBuf,
    /// The collision mesh.
    pub mesh: TriMesh,
}

/// Reads a URDF file and the collision mesh it names.
pub fn read_urdf(path: impl AsRef<Path>) -> Result<UrdfRock, FileError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path)
        .map_err(|e| FileError::io(path, "cannot read URDF file", &e))?;
    parse_urdf(&text, path)
}

/// Parses URDF text; `path` names the file in errors and anchors the relative mesh path.
pub fn parse_urdf(text: &str, path: impl AsRef<Path>) -> Result<UrdfRock, FileError> {
    let path = path.as_ref();
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        let pos = e.pos();
        FileError::new(path, Some(pos.row as usize), format!("malformed XML: {e}"))
    })?;
    let line_of = |n: roxmltree::Node| Some(doc.text_pos_at(n.range().start).row as usize);
    let err = |n: roxmltree::Node, msg: String| FileError::new(path, line_of(n), msg);

    let robot = doc.root_element();
    if robot.tag_name().name() != "robot" {
        return Err(err(
            robot,
            format!(
                "root element is <{}>, expected <robot>",
                robot.tag_name().name()
            ),
        ));
    }
    let name = robot.attribute("name").unwrap_or("").to_string();
    let link = child(robot, "link").ok_or_else(|| err(robot, "<robot> has no <link>".into()))?;

    let friction = match child(link, "contact").and_then(|c| child(c, "lateral_friction")) {
        Some(f) => {
            let v = number_attr(f, "value", path, line_of(f))?;
            if v < 0.0 {
                return Err(err(f, format!("lateral friction must be >= 0, got {v}")));
            }
            v
        }
        None => DEFAULT_ROCK_FRICTION,
    };

    let inertial =
        child(link, "inertial").ok_or_else(|| err(link, "<link> has no <inertial>".into()))?;
    let mass_node =
        child(inertial, "mass").ok_or_else(|| err(inertial, "<inertial> has no <mass>".into()))?;
    let mass = number_attr(mass_node, "value", path, line_of(mass_node))?;
    if mass <= 0.0 {
        return Err(err(mass_node, format!("mass must be > 0 kg, got {mass}")));
    }
    let (com, inertial_rpy) = match child(inertial, "origin") {
        Some(o) => (
            vec3_attr(o, "xyz", path, line_of(o))?.unwrap_or([0.0; 3]),
            vec3_attr(o, "rpy", path, line_of(o))?.unwrap_or([0.0; 3]),
        ),
        None => ([0.0; 3], [0.0; 3]),
    };
    let mut inertia = [0.0; 6];
    if let Some(i) = child(inertial, "inertia") {
        for (k, key) in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]
            .iter()
            .enumerate()
        {
            inertia[k] = number_attr(i, key, path, line_of(i))?;
        }
    }

    let collision =
        child(link, "collision").ok_or_else(|| err(link, "<link> has no <collision>".into()))?;
    let mesh_node = child(collision, "geometry")
        .and_then(|g| child(g, "mesh"))
        .ok_or_else(|| err(collision, "<collision> has no <geometry><mesh>".into()))?;
    let file = mesh_node
        .attribute("filename")
        .ok_or_else(|| err(mesh_node, "<mesh> has no filename attribute".into()))?;
    let file = file.strip_prefix("file://").unwrap_or(file);
    let mesh_path = match path.parent() {
        Some(dir) if Path::new(file).is_relative() => dir.join(file),
        _ => PathBuf::from(file),
    };
    if !mesh_path.is_file() {
        return Err(err(
            mesh_node,
            format!("collision mesh {} does not exist", mesh_path.display()),
        ));
    }
    let mesh = read_obj(&mesh_path)?;
    Ok(UrdfRock {
        name,
        mass,
        com,
        inertial_rpy,
        inertia,
        friction,
        mesh_path,
        mesh,
    })
}

fn child<'a, 'i>(n: roxmltree::Node<'a, 'i>, tag: &str) -> Option<roxmltree::Node<'a, 'i>> {
    n.children()
        .find(|c| c.is_element() && c.tag_name().name() == tag)
}

fn number_attr(
    n: roxmltree::Node,
    key: &str,
    path: &Path,
    line: Option<usize>,
) -> Result<f64, FileError> {
    let s = n.attribute(key).ok_or_else(|| {
        FileError::new(
            path,
            line,
            format!("<{}> has no {key} attribute", n.tag_name().name()),
        )
    })?;
    let v: f64 = s.trim().parse().map_err(|_| {
        FileError::new(
            path,
            line,
            format!("{key}={s:?} of <{}> is not a number", n.tag_name().name()),
        )
    })?;
    if !v.is_finite() {
        return Err(FileError::new(
            path,
            line,
            format!("{key}={s:?} is not finite"),
        ));
    }
    Ok(v)
}

fn vec3_attr(
    n: roxmltree::Node,
    key: &str,
    path: &Path,
    line: Option<usize>,
) -> Result<Option<[f64; 3]>, FileError> {
    let Some(s) = n.attribute(key) else {
        return Ok(None);
    };
    let parts: Vec<&str> = s.split_whitespace().collect();
    if parts.len() != 3 {
        return Err(FileError::new(
            path,
            line,
            format!("{key}={s:?} needs 3 numbers"),
        ));
    }
    let mut out = [0.0; 3];
    for (k, p) in parts.iter().enumerate() {
        out[k] = p
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                FileError::new(
                    path,
                    line,
                    format!("{key}={s:?}: {p:?} is not a finite number"),
                )
            })?;
    }
    Ok(Some(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_pair(dir: &Path, urdf: &str) -> PathBuf {
        std::fs::write(
            dir.join("r.obj"),
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
        )
        .unwrap();
        let p = dir.join("r.urdf");
        std::fs::write(&p, urdf).unwrap();
        p
    }

    fn tmpdir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("drystack-urdf-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    const GOOD: &str = r#"<?xml version="1.0"?>
<robot name="r"><link name="link">
 <contact><lateral_friction value="0.6"/></contact>
 <inertial><origin xyz="0.1 0.2 0.3" rpy="0 0 0"/><mass value = "2.5"/>
  <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
 <collision><geometry><mesh filename="r.obj"/></geometry></collision>
</link></robot>"#;

    #[test]
    fn reads_mass_com_friction_and_mesh() {
        let d = tmpdir("good");
        let r = read_urdf(write_pair(&d, GOOD)).unwrap();
        assert_eq!(r.mass, 2.5);
        assert_eq!(r.com, [0.1, 0.2, 0.3]);
        assert_eq!(r.friction, 0.6);
        assert_eq!(r.mesh.triangles.len(), 4);
    }

    #[test]
    fn bad_urdfs_are_clear_errors() {
        let d = tmpdir("bad");
        let e = read_urdf(write_pair(&d, &GOOD.replace("2.5", "-1"))).unwrap_err();
        assert!(e.message.contains("mass must be > 0"), "{e}");
        assert_eq!(e.line, Some(4));
        let e = read_urdf(write_pair(&d, &GOOD.replace("r.obj", "missing.obj"))).unwrap_err();
        assert!(e.message.contains("does not exist"), "{e}");
        let e = read_urdf(write_pair(&d, &GOOD.replace("</link>", ""))).unwrap_err();
        assert!(e.message.contains("malformed XML"), "{e}");
        assert!(e.line.is_some());
    }
}
