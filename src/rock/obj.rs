//! Wavefront OBJ reading.
//!
//! Coordinates are parsed in single precision and widened, as Bullet's OBJ
//! loader (tinyobj) reads them, so a rock loaded here has the very vertices
//! PyBullet simulates. Polygons are split into triangle fans.

use super::error::FileError;
use super::mesh::TriMesh;
use std::path::Path;

/// Reads an OBJ file into a triangle mesh.
pub fn read_obj(path: impl AsRef<Path>) -> Result<TriMesh, FileError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path)
        .map_err(|e| FileError::io(path, "cannot read OBJ file", &e))?;
    parse_obj(&text, path)
}

/// Parses OBJ text; `path` only names the source in errors.
pub fn parse_obj(text: &str, path: impl AsRef<Path>) -> Result<TriMesh, FileError> {
    let path = path.as_ref();
    let err = |line: usize, msg: String| FileError::new(path, Some(line), msg);
    let mut mesh = TriMesh::default();
    // Raw (possibly negative, 1-based) indices, resolved once all vertices are known
    // would break relative indices, so resolve as we go like tinyobj does.
    for (n, raw) in text.lines().enumerate() {
        let line_no = n + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        let mut it = line.split_whitespace();
        let Some(tag) = it.next() else { continue };
        match tag {
            "v" => {
                let mut c = [0.0f64; 3];
                for (k, slot) in c.iter_mut().enumerate() {
                    let tok = it.next().ok_or_else(|| {
                        err(line_no, format!("vertex has {k} coordinates, 3 are needed"))
                    })?;
                    let v: f32 = tok.parse().map_err(|_| {
                        err(
                            line_no,
                            format!("vertex coordinate {tok:?} is not a number"),
                        )
                    })?;
                    if !v.is_finite() {
                        return Err(err(
                            line_no,
                            format!("vertex coordinate {tok:?} is not finite"),
                        ));
                    }
                    *slot = f64::from(v);
                }
                mesh.vertices.push(c);
            }
            "f" => {
                let mut idx = Vec::new();
                for tok in it {
                    let first = tok.split('/').next().unwrap_or("");
                    let i: i64 = first.parse().map_err(|_| {
                        err(line_no, format!("face index {tok:?} is not an integer"))
                    })?;
                    let nv = mesh.vertices.len() as i64;
                    let resolved = if i > 0 {
                        i - 1
                    } else if i < 0 {
                        nv + i
                    } else {
                        return Err(err(
                            line_no,
                            "face index 0 is invalid (OBJ indices start at 1)".into(),
                        ));
                    };
                    if resolved < 0 || resolved >= nv {
                        return Err(err(
                            line_no,
                            format!(
                                "face index {i} refers to a missing vertex ({nv} defined so far)"
                            ),
                        ));
                    }
                    idx.push(resolved as u32);
                }
                if idx.len() < 3 {
                    return Err(err(
                        line_no,
                        format!("face has {} vertices, at least 3 are needed", idx.len()),
                    ));
                }
                for k in 1..idx.len() - 1 {
                    mesh.triangles.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            // Normals, texture coordinates, groups and materials carry no geometry we use.
            _ => {}
        }
    }
    if mesh.vertices.is_empty() {
        return Err(FileError::new(path, None, "OBJ file has no vertices"));
    }
    if mesh.triangles.is_empty() {
        return Err(FileError::new(path, None, "OBJ file has no faces"));
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_faces_with_slashes_and_negative_indices() {
        let m = parse_obj(
            "# t\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvn 0 0 1\nf 1//1 3//1 2//1\nf -4/1/1 -3 -1\nf 2 3 4\n",
            "mem.obj",
        )
        .unwrap();
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(m.triangles, vec![[0, 2, 1], [0, 1, 3], [1, 2, 3]]);
    }

    #[test]
    fn coordinates_are_single_precision() {
        let m = parse_obj("v 0.1 0.2 0.3\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "mem.obj").unwrap();
        assert_eq!(m.vertices[0][0], f64::from(0.1f32));
        assert_ne!(m.vertices[0][0], 0.1f64);
    }

    #[test]
    fn bad_input_names_the_line() {
        let e = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "bad.obj").unwrap_err();
        assert_eq!(e.line, Some(4));
        assert!(e.to_string().starts_with("bad.obj:4:"), "{e}");
        let e = parse_obj("v 0 nan 0\n", "bad.obj").unwrap_err();
        assert_eq!(e.line, Some(1));
        let e = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "bad.obj").unwrap_err();
        assert!(e.message.contains("no faces"));
        let e = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "bad.obj").unwrap_err();
        assert_eq!(e.line, Some(4));
        let e = parse_obj("v 0 0\n", "bad.obj").unwrap_err();
        assert!(e.message.contains("coordinates"));
    }
}
