//! Wavefront OBJ: `v` and `f` records (faces as `i`, `i/t`, `i//n` or `i/t/n`, negative
//! indices relative, polygons fan-triangulated). Normals, texture coordinates, groups and
//! materials are read past; vertex colours after x y z are ignored.

use super::{MeshError, TriMesh};
use crate::format::Location;
use crate::geometry::Point;

/// Parses OBJ text. `file` names the source in errors, which give line and column.
pub fn parse(bytes: &[u8], file: &str) -> Result<TriMesh, MeshError> {
    let err = |line: usize, column: usize, message: String| MeshError::Parse {
        location: Location { file: file.to_owned(), line: line as u64, column: column as u64 },
        message,
    };
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()].iter().filter(|&&b| b == b'\n').count() + 1;
        err(line, 1, "not UTF-8 text".into())
    })?;
    let mut vertices: Vec<Point> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let line_no = n + 1;
        let line = raw.split('#').next().unwrap_or("");
        let mut tokens = tokens_with_columns(line);
        let Some((_, keyword)) = tokens.next() else {
            continue;
        };
        match keyword {
            "v" => {
                let mut xyz = [0.0; 3];
                for (k, c) in xyz.iter_mut().enumerate() {
                    let (col, tok) = tokens
                        .next()
                        .ok_or_else(|| err(line_no, raw.len() + 1, format!("vertex needs 3 coordinates, found {k}")))?;
                    let v: f64 = tok.parse().map_err(|_| err(line_no, col, format!("`{tok}` is not a number")))?;
                    if !v.is_finite() {
                        return Err(err(line_no, col, format!("vertex coordinate `{tok}` is not finite")));
                    }
                    *c = v;
                }
                vertices.push(Point::from(xyz));
            }
            "f" => {
                let mut face: Vec<u32> = Vec::new();
                for (col, tok) in tokens {
                    let index_text = tok.split('/').next().unwrap_or("");
                    let i: i64 = index_text
                        .parse()
                        .map_err(|_| err(line_no, col, format!("`{tok}` is not a vertex reference")))?;
                    let count = vertices.len() as i64;
                    let resolved = if i > 0 { i - 1 } else { count + i };
                    if i == 0 || resolved < 0 || resolved >= count {
                        return Err(err(
                            line_no,
                            col,
                            format!("vertex {i} does not exist ({count} vertices defined so far)"),
                        ));
                    }
                    face.push(resolved as u32);
                }
                if face.len() < 3 {
                    return Err(err(line_no, 1, format!("face needs at least 3 vertices, found {}", face.len())));
                }
                for k in 1..face.len() - 1 {
                    triangles.push([face[0], face[k], face[k + 1]]);
                }
            }
            _ => {}
        }
    }
    if triangles.is_empty() {
        return Err(err(text.lines().count().max(1), 1, "no faces in file".into()));
    }
    TriMesh::new(vertices, triangles)
}

/// Whitespace-separated tokens with their 1-based byte columns.
fn tokens_with_columns(line: &str) -> impl Iterator<Item = (usize, &str)> {
    line.split_ascii_whitespace().map(move |t| (t.as_ptr() as usize - line.as_ptr() as usize + 1, t))
}

/// Writes OBJ text; coordinates in Rust's shortest round-trip form, so reading back is exact.
pub fn write(mesh: &TriMesh) -> String {
    use std::fmt::Write;
    let mut s = String::with_capacity(mesh.vertices().len() * 40 + mesh.triangles().len() * 24);
    s.push_str("# written by cairn\n");
    for p in mesh.vertices() {
        let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
    }
    for [a, b, c] in mesh.triangles() {
        let _ = writeln!(s, "f {} {} {}", a + 1, b + 1, c + 1);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::box_mesh;

    #[test]
    fn round_trip_is_exact() {
        let m = box_mesh([0.3, 1.0 / 3.0, 2.0]);
        assert_eq!(parse(write(&m).as_bytes(), "x.obj").unwrap(), m);
    }

    #[test]
    fn reads_slashed_negative_and_polygon_faces() {
        let t =
            "v 0 0 0 0.1 0.2 0.3\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1 4//1\nf -4/1/1 -2/1/1 -1/1/1\n";
        let m = parse(t.as_bytes(), "x.obj").unwrap();
        assert_eq!(m.triangles(), &[[0, 1, 2], [0, 2, 3], [0, 2, 3]]);
    }

    #[test]
    fn truncated_file_names_line_and_column() {
        let t = "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\nv 0 1";
        let e = parse(t.as_bytes(), "cut.obj").unwrap_err();
        assert_eq!(e.to_string(), "cut.obj:5:6: vertex needs 3 coordinates, found 2");
        let e = parse(b"v 0 0 0\nv 1 0 0\nf 1 2 7\n", "cut.obj").unwrap_err();
        assert_eq!(e.to_string(), "cut.obj:3:7: vertex 7 does not exist (2 vertices defined so far)");
    }

    #[test]
    fn nan_vertices_are_rejected_with_position() {
        let e = parse(b"v 0 nan 0\n", "nan.obj").unwrap_err();
        assert_eq!(e.to_string(), "nan.obj:1:5: vertex coordinate `nan` is not finite");
    }
}
