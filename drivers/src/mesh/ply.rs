//! Stanford PLY: ASCII, binary little- and big-endian. Reads the `vertex` element's `x y z`
//! (float or double) and the `face` element's `vertex_indices` (or `vertex_index`) list,
//! skipping every other property and element; fan-triangulates polygons. Writes binary
//! little-endian with double coordinates (exact round trip) or ASCII.

use super::{MeshError, TriMesh};
use crate::format::Location;
use crate::geometry::Point;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

#[derive(Debug, Clone)]
enum Property {
    Scalar(Scalar, String),
    List(Scalar, Scalar, String),
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

/// Parses PLY bytes. `file` names the source in errors (line:column in the header and ASCII
/// bodies, byte offsets in binary bodies).
pub fn parse(bytes: &[u8], file: &str) -> Result<TriMesh, MeshError> {
    let text_err = |line: usize, column: usize, message: String| MeshError::Parse {
        location: Location { file: file.to_owned(), line: line as u64, column: column as u64 },
        message,
    };
    // Header: lines up to and including `end_header`.
    let mut pos = 0;
    let mut line_no = 0;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let Some(len) = bytes[pos..].iter().position(|&b| b == b'\n') else {
            return Err(text_err(line_no + 1, 1, "header has no `end_header` line".into()));
        };
        line_no += 1;
        let line = std::str::from_utf8(&bytes[pos..pos + len])
            .map_err(|_| text_err(line_no, 1, "header is not text".into()))?
            .trim_end_matches('\r');
        pos += len + 1;
        let words: Vec<&str> = line.split_ascii_whitespace().collect();
        if line_no == 1 {
            if words != ["ply"] {
                return Err(text_err(1, 1, "not a PLY file (first line must be `ply`)".into()));
            }
            continue;
        }
        match words.as_slice() {
            ["format", f, _version] => {
                encoding = Some(match *f {
                    "ascii" => Encoding::Ascii,
                    "binary_little_endian" => Encoding::Little,
                    "binary_big_endian" => Encoding::Big,
                    _ => return Err(text_err(line_no, 8, format!("unknown format `{f}`"))),
                })
            }
            ["comment", ..] | ["obj_info", ..] | [] => {}
            ["element", name, count] => {
                let count = count
                    .parse()
                    .map_err(|_| text_err(line_no, 10 + name.len(), format!("bad element count `{count}`")))?;
                elements.push(Element { name: (*name).to_owned(), count, properties: Vec::new() });
            }
            ["property", "list", ct, it, name] => {
                let (Some(c), Some(i)) = (Scalar::parse(ct), Scalar::parse(it)) else {
                    return Err(text_err(line_no, 15, format!("unknown list types `{ct} {it}`")));
                };
                let el =
                    elements.last_mut().ok_or_else(|| text_err(line_no, 1, "property before any element".into()))?;
                el.properties.push(Property::List(c, i, (*name).to_owned()));
            }
            ["property", ty, name] => {
                let t = Scalar::parse(ty).ok_or_else(|| text_err(line_no, 10, format!("unknown type `{ty}`")))?;
                let el =
                    elements.last_mut().ok_or_else(|| text_err(line_no, 1, "property before any element".into()))?;
                el.properties.push(Property::Scalar(t, (*name).to_owned()));
            }
            ["end_header"] => break,
            _ => {
                return Err(text_err(line_no, 1, format!("unexpected header line `{line}`")));
            }
        }
    }
    let encoding = encoding.ok_or_else(|| text_err(line_no, 1, "header has no `format` line".into()))?;
    let vertex_el = elements
        .iter()
        .position(|e| e.name == "vertex")
        .ok_or_else(|| text_err(line_no, 1, "no `vertex` element".into()))?;
    let coord_index = |name: &str| {
        elements[vertex_el].properties.iter().position(|p| matches!(p, Property::Scalar(_, n) if n == name))
    };
    let (Some(ix), Some(iy), Some(iz)) = (coord_index("x"), coord_index("y"), coord_index("z")) else {
        return Err(text_err(line_no, 1, "vertex element lacks x, y or z".into()));
    };

    let mut body = Body { bytes, pos, encoding, line: line_no, file, column: 1 };
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for (ei, el) in elements.iter().enumerate() {
        // Every instance takes at least one byte (binary) or one line (ASCII): reject counts
        // the rest of the file cannot hold before reserving anything.
        if el.count > bytes.len().saturating_sub(body.pos) {
            return Err(
                body.error(format!("element `{}` claims {} instances, more than the file holds", el.name, el.count))
            );
        }
        let is_face = el.name == "face";
        for _ in 0..el.count {
            body.start_record()?;
            let mut xyz = [0.0; 3];
            for (pi, prop) in el.properties.iter().enumerate() {
                match prop {
                    Property::Scalar(t, _) => {
                        let v = body.scalar(*t)?;
                        if ei == vertex_el {
                            let slot = [ix, iy, iz].iter().position(|&k| k == pi);
                            if let Some(s) = slot {
                                if !v.is_finite() {
                                    return Err(body.error("vertex coordinate is not finite".into()));
                                }
                                xyz[s] = v;
                            }
                        }
                    }
                    Property::List(ct, it, name) => {
                        let n = body.scalar(*ct)?;
                        if !(0.0..=1e6).contains(&n) || n.fract() != 0.0 {
                            return Err(body.error(format!("bad list length {n}")));
                        }
                        let n = n as usize;
                        let wanted = is_face && (name == "vertex_indices" || name == "vertex_index");
                        let mut face = Vec::with_capacity(if wanted { n.min(64) } else { 0 });
                        for _ in 0..n {
                            let v = body.scalar(*it)?;
                            if wanted {
                                if v < 0.0 || v.fract() != 0.0 || v >= u32::MAX as f64 {
                                    return Err(body.error(format!("bad vertex index {v}")));
                                }
                                face.push(v as u32);
                            }
                        }
                        if wanted {
                            if face.len() < 3 {
                                return Err(body.error(format!("face needs at least 3 vertices, found {}", face.len())));
                            }
                            for k in 1..face.len() - 1 {
                                triangles.push([face[0], face[k], face[k + 1]]);
                            }
                        }
                    }
                }
            }
            if ei == vertex_el {
                vertices.push(Point::from(xyz));
            }
            body.end_record()?;
        }
    }
    if triangles.is_empty() {
        return Err(body.error("no faces in file".into()));
    }
    TriMesh::new(vertices, triangles)
}

/// A cursor over the body, in either encoding.
struct Body<'a> {
    bytes: &'a [u8],
    pos: usize,
    encoding: Encoding,
    line: usize,
    column: usize,
    file: &'a str,
}

impl Body<'_> {
    fn error(&self, message: String) -> MeshError {
        match self.encoding {
            Encoding::Ascii => MeshError::Parse {
                location: Location { file: self.file.to_owned(), line: self.line as u64, column: self.column as u64 },
                message,
            },
            _ => MeshError::Binary { file: self.file.to_owned(), offset: self.pos, message },
        }
    }

    fn start_record(&mut self) -> Result<(), MeshError> {
        if self.encoding == Encoding::Ascii {
            // Skip blank lines; each record sits on its own line.
            loop {
                if self.pos >= self.bytes.len() {
                    self.line += 1;
                    self.column = 1;
                    return Err(self.error("file ends before all elements were read".into()));
                }
                self.line += 1;
                self.column = 1;
                let rest = &self.bytes[self.pos..];
                let len = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
                if rest[..len].iter().all(u8::is_ascii_whitespace) {
                    self.pos += (len + 1).min(rest.len());
                    continue;
                }
                return Ok(());
            }
        }
        Ok(())
    }

    fn end_record(&mut self) -> Result<(), MeshError> {
        if self.encoding == Encoding::Ascii {
            let rest = &self.bytes[self.pos..];
            let len = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
            if !rest[..len].iter().all(u8::is_ascii_whitespace) {
                return Err(self.error("more values on the line than the element declares".into()));
            }
            self.pos += (len + 1).min(rest.len());
        }
        Ok(())
    }

    fn scalar(&mut self, t: Scalar) -> Result<f64, MeshError> {
        match self.encoding {
            Encoding::Ascii => {
                let rest = &self.bytes[self.pos..];
                let line_len = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
                let skip = rest[..line_len].iter().take_while(|b| b.is_ascii_whitespace()).count();
                self.column += skip;
                self.pos += skip;
                let rest = &self.bytes[self.pos..];
                let len = rest[..line_len - skip].iter().take_while(|b| !b.is_ascii_whitespace()).count();
                if len == 0 {
                    return Err(self.error("line ends before all properties were read".into()));
                }
                let tok = std::str::from_utf8(&rest[..len]).unwrap_or("?");
                let v: f64 = tok.parse().map_err(|_| self.error(format!("`{tok}` is not a number")))?;
                self.pos += len;
                self.column += len;
                Ok(v)
            }
            Encoding::Little | Encoding::Big => {
                let n = t.size();
                if self.pos + n > self.bytes.len() {
                    return Err(self.error("file ends before all elements were read".into()));
                }
                let mut b = [0u8; 8];
                b[..n].copy_from_slice(&self.bytes[self.pos..self.pos + n]);
                if self.encoding == Encoding::Big {
                    b[..n].reverse();
                }
                self.pos += n;
                Ok(match t {
                    Scalar::I8 => f64::from(b[0] as i8),
                    Scalar::U8 => f64::from(b[0]),
                    Scalar::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
                    Scalar::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
                    Scalar::I32 => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    Scalar::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    Scalar::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    Scalar::F64 => f64::from_le_bytes(b),
                })
            }
        }
    }
}

fn header(mesh: &TriMesh, format: &str) -> String {
    format!(
        "ply\nformat {format} 1.0\ncomment written by cairn\nelement vertex {}\nproperty double x\nproperty double y\nproperty double z\nelement face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        mesh.vertices().len(),
        mesh.triangles().len()
    )
}

/// Writes binary little-endian PLY with double coordinates.
pub fn write_binary(mesh: &TriMesh) -> Vec<u8> {
    let mut out = header(mesh, "binary_little_endian").into_bytes();
    out.reserve(mesh.vertices().len() * 24 + mesh.triangles().len() * 13);
    for p in mesh.vertices() {
        for c in [p.x, p.y, p.z] {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    for t in mesh.triangles() {
        out.push(3);
        for i in t {
            out.extend_from_slice(&i.to_le_bytes());
        }
    }
    out
}

/// Writes ASCII PLY; coordinates in Rust's shortest round-trip form.
pub fn write_ascii(mesh: &TriMesh) -> String {
    use std::fmt::Write;
    let mut s = header(mesh, "ascii");
    for p in mesh.vertices() {
        let _ = writeln!(s, "{} {} {}", p.x, p.y, p.z);
    }
    for [a, b, c] in mesh.triangles() {
        let _ = writeln!(s, "3 {a} {b} {c}");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::box_mesh;

    #[test]
    fn binary_and_ascii_round_trips_are_exact() {
        let m = box_mesh([0.1, 1.0 / 7.0, 3.0]);
        assert_eq!(parse(&write_binary(&m), "b.ply").unwrap(), m);
        assert_eq!(parse(write_ascii(&m).as_bytes(), "a.ply").unwrap(), m);
    }

    #[test]
    fn reads_float_big_endian_with_extra_properties() {
        let mut b = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
        for (x, y, z) in [(0.0f32, 0.0f32, 0.0f32), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)] {
            b.extend_from_slice(&x.to_be_bytes());
            b.extend_from_slice(&y.to_be_bytes());
            b.extend_from_slice(&z.to_be_bytes());
            b.push(200);
        }
        b.push(3);
        for i in [0i32, 1, 2] {
            b.extend_from_slice(&i.to_be_bytes());
        }
        let m = parse(&b, "be.ply").unwrap();
        assert_eq!(m.vertices()[1], Point::new(1.0, 0.0, 0.0));
        assert_eq!(m.triangles(), &[[0, 1, 2]]);
    }

    #[test]
    fn truncated_bodies_are_errors() {
        let full = write_binary(&box_mesh([1.0; 3]));
        let e = parse(&full[..full.len() - 5], "cut.ply").unwrap_err();
        assert!(matches!(e, MeshError::Binary { .. }), "{e}");
        let text = write_ascii(&box_mesh([1.0; 3]));
        let cut = &text[..text.len() - 12];
        let e = parse(cut.as_bytes(), "cut.ply").unwrap_err();
        assert!(e.to_string().starts_with("cut.ply:"), "{e}");
    }

    #[test]
    fn huge_counts_are_rejected_before_allocating() {
        let b = b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
        assert!(parse(b, "big.ply").is_err());
    }
}
