//! STL reading (ASCII and binary), through the `stl_io` crate.
//!
//! STL stores each triangle's three corners on their own; `stl_io` joins
//! corners with the very same coordinates into one vertex, so a closed
//! surface reads as closed. The file's normals are ignored: a triangle's
//! orientation is its corners' order. Coordinates stay in the file's units.

use super::error::FileError;
use super::mesh::TriMesh;
use std::path::Path;

/// Reads an STL file into a triangle mesh, in the file's units.
pub fn read_stl(path: impl AsRef<Path>) -> Result<TriMesh, FileError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| FileError::io(path, "cannot read STL file", &e))?;
    parse_stl(&bytes, path)
}

/// Parses STL bytes; `path` only names the source in errors.
pub fn parse_stl(bytes: &[u8], path: impl AsRef<Path>) -> Result<TriMesh, FileError> {
    let path = path.as_ref();
    let err = |msg: String| FileError::new(path, None, msg);
    let mesh = stl_io::read_stl(&mut std::io::Cursor::new(bytes))
        .map_err(|e| err(format!("not a readable STL file: {e}")))?;
    let mut out = TriMesh {
        vertices: Vec::with_capacity(mesh.vertices.len()),
        triangles: Vec::with_capacity(mesh.faces.len()),
    };
    for (n, v) in mesh.vertices.iter().enumerate() {
        if v.0.iter().any(|c| !c.is_finite()) {
            return Err(err(format!("vertex {n} is not finite: {:?}", v.0)));
        }
        out.vertices.push(v.0.map(f64::from));
    }
    let count = out.vertices.len();
    for f in &mesh.faces {
        let t = f.vertices.map(|i| i as u32);
        if f.vertices
            .iter()
            .any(|&i| i >= count || i > u32::MAX as usize)
        {
            return Err(err(format!(
                "a triangle names a vertex beyond the {count} read"
            )));
        }
        out.triangles.push(t);
    }
    if out.triangles.is_empty() {
        return Err(err("no triangles".into()));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ascii_tetrahedron() -> String {
        let v = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        let faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let mut s = String::from("solid t\n");
        for f in faces {
            s += "facet normal 0 0 0\nouter loop\n";
            for i in f {
                let p: [f64; 3] = v[i];
                s += &format!("vertex {} {} {}\n", p[0], p[1], p[2]);
            }
            s += "endloop\nendfacet\n";
        }
        s + "endsolid t\n"
    }

    #[test]
    fn corners_are_joined_into_a_closed_mesh() {
        let m = parse_stl(ascii_tetrahedron().as_bytes(), "t.stl").unwrap();
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(m.triangles.len(), 4);
        assert!(m.is_closed());
        assert!((m.signed_volume() - 1.0 / 6.0).abs() < 1e-12);
    }

    #[test]
    fn binary_reads_as_ascii() {
        let ascii = parse_stl(ascii_tetrahedron().as_bytes(), "t.stl").unwrap();
        let mut b = vec![0u8; 80];
        b.extend((ascii.triangles.len() as u32).to_le_bytes());
        for t in &ascii.triangles {
            b.extend([0u8; 12]);
            for &i in t {
                for c in ascii.vertices[i as usize] {
                    b.extend((c as f32).to_le_bytes());
                }
            }
            b.extend([0u8; 2]);
        }
        let bin = parse_stl(&b, "t.stl").unwrap();
        assert!(bin.is_closed());
        assert!((bin.signed_volume() - ascii.signed_volume()).abs() < 1e-12);
    }

    #[test]
    fn garbage_is_refused_naming_the_file() {
        let e = parse_stl(
            b"solid x\nfacet normal 0 0 0\nouter loop\nvertex 1 2\n",
            "g.stl",
        )
        .unwrap_err();
        assert!(e.to_string().starts_with("g.stl: "), "{e}");
    }
}
