//! Stanford PLY reading (ASCII and binary, either byte order), through the
//! `ply-rs-bw` crate.
//!
//! Scanners and mesh tools write more than the geometry (normals, colours,
//! confidences, texture coordinates): every property but a vertex's `x`,
//! `y`, `z` and a face's index list is ignored. Polygons are split into
//! triangle fans, as in the OBJ reader. Coordinates are kept in the file's
//! own units and frame; [`super::scan`] decides what they mean.

use super::error::FileError;
use super::mesh::TriMesh;
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};
use std::path::Path;

/// Reads a PLY file into a triangle mesh, in the file's units.
pub fn read_ply(path: impl AsRef<Path>) -> Result<TriMesh, FileError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| FileError::io(path, "cannot read PLY file", &e))?;
    parse_ply(&bytes, path)
}

/// Parses PLY bytes; `path` only names the source in errors.
pub fn parse_ply(bytes: &[u8], path: impl AsRef<Path>) -> Result<TriMesh, FileError> {
    let path = path.as_ref();
    let err = |msg: String| FileError::new(path, None, msg);
    let (ply, vertices) = parse_vertices(bytes, path)?;
    let mut mesh = TriMesh {
        vertices,
        triangles: Vec::new(),
    };
    let faces = ply
        .payload
        .get("face")
        .ok_or_else(|| err("no `face` element: a point cloud is not a mesh".into()))?;
    let count = mesh.vertices.len();
    for (n, f) in faces.iter().enumerate() {
        let indices = f
            .get("vertex_indices")
            .or_else(|| f.get("vertex_index"))
            .and_then(list)
            .ok_or_else(|| err(format!("face {n} has no `vertex_indices` list")))?;
        if indices.len() < 3 {
            return Err(err(format!(
                "face {n} has {} vertices, at least 3 are needed",
                indices.len()
            )));
        }
        if let Some(&bad) = indices.iter().find(|&&i| i < 0 || i as usize >= count) {
            return Err(err(format!(
                "face {n} names vertex {bad}, but the file has {count} vertices"
            )));
        }
        let idx: Vec<u32> = indices.iter().map(|&i| i as u32).collect();
        for k in 1..idx.len() - 1 {
            mesh.triangles.push([idx[0], idx[k], idx[k + 1]]);
        }
    }
    Ok(mesh)
}

/// Reads a PLY file's vertices (a point cloud; faces, if any, ignored), in
/// the file's units.
pub fn read_ply_points(path: impl AsRef<Path>) -> Result<Vec<[f64; 3]>, FileError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| FileError::io(path, "cannot read PLY file", &e))?;
    Ok(parse_vertices(&bytes, path)?.1)
}

/// The parsed file and its vertices' x, y, z, every one finite.
fn parse_vertices(
    bytes: &[u8],
    path: &Path,
) -> Result<(ply_rs_bw::ply::Ply<DefaultElement>, Vec<[f64; 3]>), FileError> {
    let err = |msg: String| FileError::new(path, None, msg);
    let parser = Parser::<DefaultElement>::new();
    let ply = parser
        .read_ply(&mut &bytes[..])
        .map_err(|e| err(format!("not a readable PLY file: {e}")))?;
    let elements = ply
        .payload
        .get("vertex")
        .ok_or_else(|| err("no `vertex` element".into()))?;
    let mut vertices = Vec::with_capacity(elements.len());
    for (n, v) in elements.iter().enumerate() {
        let mut c = [0.0; 3];
        for (slot, key) in c.iter_mut().zip(["x", "y", "z"]) {
            let value = v
                .get(key)
                .and_then(scalar)
                .ok_or_else(|| err(format!("vertex {n} has no numeric `{key}`")))?;
            if !value.is_finite() {
                return Err(err(format!("vertex {n}: `{key}` is {value}, not finite")));
            }
            *slot = value;
        }
        vertices.push(c);
    }
    Ok((ply, vertices))
}

/// A scalar property as f64 (integer coordinates are allowed by the format).
fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Float(x) => f64::from(x),
        Property::Double(x) => x,
        Property::Char(x) => f64::from(x),
        Property::UChar(x) => f64::from(x),
        Property::Short(x) => f64::from(x),
        Property::UShort(x) => f64::from(x),
        Property::Int(x) => f64::from(x),
        Property::UInt(x) => f64::from(x),
        _ => return None,
    })
}

/// An integer list property as i64.
fn list(p: &Property) -> Option<Vec<i64>> {
    Some(match p {
        Property::ListChar(v) => v.iter().map(|&x| i64::from(x)).collect(),
        Property::ListUChar(v) => v.iter().map(|&x| i64::from(x)).collect(),
        Property::ListShort(v) => v.iter().map(|&x| i64::from(x)).collect(),
        Property::ListUShort(v) => v.iter().map(|&x| i64::from(x)).collect(),
        Property::ListInt(v) => v.iter().map(|&x| i64::from(x)).collect(),
        Property::ListUInt(v) => v.iter().map(|&x| i64::from(x)).collect(),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const ASCII: &str = "ply\nformat ascii 1.0\ncomment made by hand\n\
element vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
property uchar red\nproperty uchar green\nproperty uchar blue\n\
element face 2\nproperty list uchar int vertex_indices\nend_header\n\
0 0 0 255 0 0\n1 0 0 0 255 0\n1 1 0 0 0 255\n0 1 0 9 9 9\n\
4 0 1 2 3\n3 0 2 1\n";

    #[test]
    fn ascii_with_colours_and_a_quad() {
        let m = parse_ply(ASCII.as_bytes(), "quad.ply").unwrap();
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(m.vertices[2], [1.0, 1.0, 0.0]);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 2, 1]]);
    }

    #[test]
    fn binary_little_and_big_endian_read_the_same() {
        let header = |fmt: &str| {
            format!(
                "ply\nformat {fmt} 1.0\nelement vertex 3\nproperty double x\n\
property double y\nproperty double z\nproperty float nx\nelement face 1\n\
property list uchar uint vertex_indices\nend_header\n"
            )
        };
        let verts = [[0.5f64, -1.25, 3.0], [1e-3, 2.0, 0.0], [7.0, 8.0, 9.0]];
        for (fmt, big) in [("binary_little_endian", false), ("binary_big_endian", true)] {
            let mut b = header(fmt).into_bytes();
            for v in verts {
                for c in v {
                    b.extend(if big {
                        c.to_be_bytes()
                    } else {
                        c.to_le_bytes()
                    });
                }
                b.extend(if big {
                    1f32.to_be_bytes()
                } else {
                    1f32.to_le_bytes()
                });
            }
            b.push(3);
            for i in [0u32, 1, 2] {
                b.extend(if big {
                    i.to_be_bytes()
                } else {
                    i.to_le_bytes()
                });
            }
            let m = parse_ply(&b, "b.ply").unwrap();
            assert_eq!(m.vertices, verts.to_vec(), "{fmt}");
            assert_eq!(m.triangles, vec![[0, 1, 2]]);
        }
    }

    #[test]
    fn bad_files_name_the_problem() {
        let cases = [
            (ASCII.replace("4 0 1 2 3", "4 0 1 2 9"), "names vertex 9"),
            (ASCII.replace("3 0 2 1", "2 0 2"), "at least 3"),
            (
                ASCII.replace("property float y", "property float w"),
                "no numeric `y`",
            ),
            (ASCII.replace("ply\n", "obj\n"), "not a readable PLY"),
            (
                ASCII.replace("1 1 0 0 0 255", "1 1e39 0 0 0 255"),
                "not finite",
            ),
            (
                ASCII.replace("element face 2", "element edge 2"),
                "no `face` element",
            ),
        ];
        for (text, want) in cases {
            let e = parse_ply(text.as_bytes(), "bad.ply").unwrap_err();
            assert!(e.to_string().contains(want), "{e} lacks {want:?}");
            assert!(e.to_string().starts_with("bad.ply: "), "{e}");
        }
    }
}
