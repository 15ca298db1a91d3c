//! Triangle meshes: the type, file formats ([`obj`], [`ply`]), hygiene for real scans
//! ([`repair`]), mass properties ([`mass`]) and surface sampling ([`sample`]).
//!
//! A [`TriMesh`] always holds finite vertices and in-range indices; whether it is closed,
//! manifold and consistently oriented is what [`repair::topology`] tells and
//! [`repair::repair`] establishes.

pub mod mass;
pub mod obj;
pub mod ply;
pub mod repair;
pub mod sample;

use crate::format::Location;
use crate::geometry::{Aabb, Point, Pose, Vector, is_finite_point};
use std::path::Path;

/// Why a mesh could not be read, written or accepted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// The file could not be read or written.
    #[error("{file}: {message}")]
    Io {
        /// The file.
        file: String,
        /// What the OS said.
        message: String,
    },
    /// A text file (OBJ, PLY header or ASCII body) is malformed at `location`.
    #[error("{location}: {message}")]
    Parse {
        /// File, line and column.
        location: Location,
        /// What is wrong.
        message: String,
    },
    /// A binary PLY body is malformed at byte `offset`.
    #[error("{file}: byte {offset}: {message}")]
    Binary {
        /// The file.
        file: String,
        /// Byte offset from the start of the file.
        offset: usize,
        /// What is wrong.
        message: String,
    },
    /// Vertices or triangles given in code are invalid (non-finite, index out of range).
    #[error("invalid mesh: {0}")]
    Invalid(String),
    /// The mesh cannot be made usable; the reason says why.
    #[error("mesh rejected: {0}")]
    Rejected(String),
    /// The file extension names no format we read.
    #[error("{0}: unknown mesh format (expected .obj or .ply)")]
    UnknownFormat(String),
}

/// An indexed triangle mesh, f64, in its own frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriMesh {
    vertices: Vec<Point>,
    triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// A mesh from vertices and triangles; every vertex must be finite and every index in range.
    pub fn new(vertices: Vec<Point>, triangles: Vec<[u32; 3]>) -> Result<Self, MeshError> {
        if let Some(i) = vertices.iter().position(|p| !is_finite_point(p)) {
            return Err(MeshError::Invalid(format!("vertex {i} is not finite")));
        }
        if u32::try_from(vertices.len()).is_err() {
            return Err(MeshError::Invalid("more than 2^32 vertices".into()));
        }
        let n = vertices.len() as u32;
        if let Some(t) = triangles.iter().position(|t| t.iter().any(|&i| i >= n)) {
            return Err(MeshError::Invalid(format!(
                "triangle {t} indexes vertex {:?}, but there are {n} vertices",
                triangles[t]
            )));
        }
        Ok(TriMesh { vertices, triangles })
    }

    /// The vertices.
    pub fn vertices(&self) -> &[Point] {
        &self.vertices
    }

    /// The triangles, as counter-clockwise (outward-normal) index triples when oriented.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Takes the mesh apart.
    pub fn into_parts(self) -> (Vec<Point>, Vec<[u32; 3]>) {
        (self.vertices, self.triangles)
    }

    /// Whether the mesh has no triangles.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The three corners of triangle `i`.
    pub fn corners(&self, i: usize) -> [Point; 3] {
        let [a, b, c] = self.triangles[i];
        [self.vertices[a as usize], self.vertices[b as usize], self.vertices[c as usize]]
    }

    /// The area-weighted normal of triangle `i` (length = twice its area).
    pub fn scaled_normal(&self, i: usize) -> Vector {
        let [a, b, c] = self.corners(i);
        (b - a).cross(&(c - a))
    }

    /// Total surface area, m².
    pub fn area(&self) -> f64 {
        (0..self.triangles.len()).map(|i| 0.5 * self.scaled_normal(i).norm()).sum()
    }

    /// The bounding box, `None` for a mesh without vertices.
    pub fn aabb(&self) -> Option<Aabb> {
        Aabb::around(&self.vertices)
    }

    /// The longest side of the bounding box (0 for an empty mesh).
    pub fn longest_side(&self) -> f64 {
        self.aabb().map_or(0.0, |b| b.extents().max())
    }

    /// The mesh with every vertex mapped by `t` (`t_a_b` takes a mesh in b to a).
    pub fn transformed(&self, t: &Pose) -> TriMesh {
        TriMesh { vertices: self.vertices.iter().map(|p| t * p).collect(), triangles: self.triangles.clone() }
    }

    /// The mesh scaled by `s` about the origin.
    pub fn scaled(&self, s: f64) -> TriMesh {
        TriMesh { vertices: self.vertices.iter().map(|p| p * s).collect(), triangles: self.triangles.clone() }
    }

    /// The mesh with every triangle's winding reversed (normals flipped).
    pub fn flipped(&self) -> TriMesh {
        TriMesh {
            vertices: self.vertices.clone(),
            triangles: self.triangles.iter().map(|&[a, b, c]| [a, c, b]).collect(),
        }
    }

    /// parry's f32 triangle mesh, for ray and shape casts.
    pub fn to_parry(&self) -> Result<parry3d::shape::TriMesh, MeshError> {
        parry3d::shape::TriMesh::new(crate::geometry::convert::to_glam_points(&self.vertices), self.triangles.clone())
            .map_err(|e| MeshError::Invalid(format!("parry rejected the mesh: {e}")))
    }
}

/// Length units a mesh file may be written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Units {
    /// Metres.
    M,
    /// Centimetres.
    Cm,
    /// Millimetres.
    Mm,
}

impl Units {
    /// Metres per unit.
    pub fn to_metres(self) -> f64 {
        match self {
            Units::M => 1.0,
            Units::Cm => 0.01,
            Units::Mm => 0.001,
        }
    }

    /// The unit that makes a stone whose longest side reads `longest` (in file units) closest
    /// to a boulder's size (1 m, judged on a log scale). Scans carry no unit; this is the
    /// guess `stones inspect` reports, and a catalog entry can override it.
    pub fn detect(longest: f64) -> Units {
        let score = |u: Units| (longest * u.to_metres()).ln().abs();
        [Units::M, Units::Cm, Units::Mm].into_iter().min_by(|a, b| score(*a).total_cmp(&score(*b))).unwrap_or(Units::M)
    }
}

impl std::fmt::Display for Units {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Units::M => "m",
            Units::Cm => "cm",
            Units::Mm => "mm",
        })
    }
}

/// Reads an OBJ or PLY file, chosen by extension.
pub fn read(path: &Path) -> Result<TriMesh, MeshError> {
    let file = path.display().to_string();
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let io = |e: std::io::Error| MeshError::Io { file: file.clone(), message: e.to_string() };
    let len = std::fs::metadata(path).map_err(io)?.len();
    if len > crate::format::MAX_FILE_BYTES {
        return Err(MeshError::Io { file, message: format!("file is {len} bytes, more than a loader reads") });
    }
    match ext.as_deref() {
        Some("obj") => {
            let bytes = std::fs::read(path).map_err(io)?;
            obj::parse(&bytes, &file)
        }
        Some("ply") => {
            let bytes = std::fs::read(path).map_err(io)?;
            ply::parse(&bytes, &file)
        }
        _ => Err(MeshError::UnknownFormat(file)),
    }
}

/// Writes an OBJ (text) or PLY (binary little-endian) file, chosen by extension.
pub fn write(path: &Path, mesh: &TriMesh) -> Result<(), MeshError> {
    let file = path.display().to_string();
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let bytes = match ext.as_deref() {
        Some("obj") => obj::write(mesh).into_bytes(),
        Some("ply") => ply::write_binary(mesh),
        _ => return Err(MeshError::UnknownFormat(file)),
    };
    std::fs::write(path, bytes).map_err(|e| MeshError::Io { file, message: e.to_string() })
}

/// A closed, outward-oriented axis-aligned box mesh of edge lengths `size` centred at the
/// origin: a fixture with known area, volume and inertia.
pub fn box_mesh(size: [f64; 3]) -> TriMesh {
    let [hx, hy, hz] = size.map(|s| s / 2.0);
    let vertices = (0..8)
        .map(|i| {
            Point::new(
                if i & 1 == 0 { -hx } else { hx },
                if i & 2 == 0 { -hy } else { hy },
                if i & 4 == 0 { -hz } else { hz },
            )
        })
        .collect();
    let triangles = vec![
        [0, 2, 1],
        [1, 2, 3], // z-
        [4, 5, 6],
        [5, 7, 6], // z+
        [0, 1, 4],
        [1, 5, 4], // y-
        [2, 6, 3],
        [3, 6, 7], // y+
        [0, 4, 2],
        [2, 4, 6], // x-
        [1, 3, 5],
        [3, 7, 5], // x+
    ];
    TriMesh { vertices, triangles }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn new_rejects_nan_and_out_of_range() {
        let p = Point::origin();
        assert!(TriMesh::new(vec![p, p, Point::new(f64::NAN, 0.0, 0.0)], vec![[0, 1, 2]]).is_err());
        assert!(TriMesh::new(vec![p, p, p], vec![[0, 1, 3]]).is_err());
        assert!(TriMesh::new(vec![p, p, p], vec![[0, 1, 2]]).is_ok());
    }

    #[test]
    fn box_area_and_extents() {
        let m = box_mesh([1.0, 2.0, 3.0]);
        assert!((m.area() - 22.0).abs() < 1e-12);
        assert_eq!(m.aabb().unwrap().extents(), Vector::new(1.0, 2.0, 3.0));
        assert_eq!(m.longest_side(), 3.0);
    }

    #[test]
    fn units_are_detected_from_size() {
        assert_eq!(Units::detect(1.1), Units::M);
        assert_eq!(Units::detect(14.0), Units::Cm);
        assert_eq!(Units::detect(90.0), Units::Cm);
        assert_eq!(Units::detect(1200.0), Units::Mm);
    }
}
