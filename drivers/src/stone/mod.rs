//! Stones: an id, a mesh in the stone's frame (origin at the centre of mass, axes of the
//! source mesh), a density and the mass properties that follow. [`procedural`] makes seeded
//! boulders; [`catalog`] loads a manifest of meshes and procedural stones.

pub mod catalog;
pub mod procedural;

use crate::geometry::{Pose, Vector};
use crate::mesh::mass::{MassProperties, mass_properties};
use crate::mesh::{MeshError, TriMesh};
use std::fmt;
use std::str::FromStr;

/// Granite, kg/m³: the default density.
pub const GRANITE_DENSITY: f64 = 2650.0;

/// A stone's id: 1–64 characters of `A–Z a–z 0–9 _ - .`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct StoneId(String);

/// Why a string is not a [`StoneId`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{0}` is not a stone id (1-64 characters of A-Z a-z 0-9 _ - .)")]
pub struct BadStoneId(pub String);

impl StoneId {
    /// The id as text.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl FromStr for StoneId {
    type Err = BadStoneId;
    fn from_str(s: &str) -> Result<Self, BadStoneId> {
        let ok = !s.is_empty()
            && s.len() <= 64
            && s.bytes().all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'));
        if ok { Ok(StoneId(s.to_owned())) } else { Err(BadStoneId(s.to_owned())) }
    }
}

impl TryFrom<String> for StoneId {
    type Error = BadStoneId;
    fn try_from(s: String) -> Result<Self, BadStoneId> {
        s.parse()
    }
}

impl From<StoneId> for String {
    fn from(id: StoneId) -> String {
        id.0
    }
}

impl fmt::Display for StoneId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl schemars::JsonSchema for StoneId {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "StoneId".into()
    }
    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "type": "string",
            "pattern": "^[A-Za-z0-9_.-]{1,64}$",
            "description": "A stone's id: 1-64 characters of A-Z a-z 0-9 _ - ."
        })
    }
}

/// A stone of uniform density.
#[derive(Debug, Clone, PartialEq)]
pub struct Stone {
    id: StoneId,
    mesh: TriMesh,
    density: f64,
    props: MassProperties,
}

impl Stone {
    /// A stone from a mesh in metres, in any frame. The mesh is moved so that the centre of
    /// mass is the origin; the returned pose `t_source_stone` maps the stone frame back to
    /// the mesh's original frame.
    pub fn from_mesh(id: StoneId, mesh: TriMesh, density: f64) -> Result<(Stone, Pose), MeshError> {
        if !(density > 0.0 && density.is_finite()) {
            return Err(MeshError::Invalid(format!("density {density} kg/m³ must be positive")));
        }
        let props = mass_properties(&mesh)?;
        let t_source_stone = Pose::translation(props.center_of_mass.x, props.center_of_mass.y, props.center_of_mass.z);
        let mesh = mesh.transformed(&t_source_stone.inverse());
        let props = MassProperties { center_of_mass: nalgebra::Point3::origin(), ..props };
        Ok((Stone { id, mesh, density, props }, t_source_stone))
    }

    /// The id.
    pub fn id(&self) -> &StoneId {
        &self.id
    }

    /// The mesh in the stone frame.
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    /// Density, kg/m³.
    pub fn density(&self) -> f64 {
        self.density
    }

    /// Mass, kg.
    pub fn mass(&self) -> f64 {
        self.props.mass(self.density)
    }

    /// Volume, m³.
    pub fn volume(&self) -> f64 {
        self.props.volume
    }

    /// Mass properties (centre of mass at the origin by construction).
    pub fn mass_properties(&self) -> &MassProperties {
        &self.props
    }

    /// Inertia about the centre of mass, kg·m², stone axes.
    pub fn inertia(&self) -> nalgebra::Matrix3<f64> {
        self.props.inertia(self.density)
    }

    /// Bounding-box edge lengths in the stone frame, m.
    pub fn extents(&self) -> Vector {
        self.mesh.aabb().map_or(Vector::zeros(), |b| b.extents())
    }

    /// The largest distance from the centre of mass to a vertex, m (a bounding sphere).
    pub fn bounding_radius(&self) -> f64 {
        self.mesh.vertices().iter().map(|p| p.coords.norm()).fold(0.0, f64::max)
    }

    /// The height of its lowest vertex with the stone at `pose` (`T_world_stone`), m.
    pub fn lowest_at(&self, pose: &crate::geometry::Pose) -> f64 {
        self.mesh.vertices().iter().map(|v| (pose * v).z).fold(f64::INFINITY, f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::box_mesh;

    #[test]
    fn ids_are_validated() {
        assert!("b-001.x_2".parse::<StoneId>().is_ok());
        assert!("".parse::<StoneId>().is_err());
        assert!("has space".parse::<StoneId>().is_err());
        assert!("x".repeat(65).parse::<StoneId>().is_err());
    }

    #[test]
    fn stones_are_centred_on_their_centre_of_mass() {
        let m = box_mesh([1.0, 1.0, 1.0]).transformed(&Pose::translation(5.0, 0.0, 0.0));
        let (s, t_source_stone) = Stone::from_mesh("a".parse().unwrap(), m, GRANITE_DENSITY).unwrap();
        assert!((s.mass() - 2650.0).abs() < 1e-9);
        assert!((t_source_stone.translation.vector.x - 5.0).abs() < 1e-12);
        assert!(s.mesh().aabb().unwrap().center().coords.norm() < 1e-12);
        assert!((s.bounding_radius() - 0.75f64.sqrt()).abs() < 1e-12);
    }
}
