//! The catalog manifest: the stones available, by id, each either a mesh file (paths relative
//! to the manifest) or a procedural boulder.
//!
//! ```yaml
//! version: 1
//! density: 2650              # kg/m³, the default for every stone
//! stones:
//!   - id: s150
//!     mesh: scans/stone_150.obj
//!     units: cm              # m | cm | mm; detected from the size when absent
//!     size: 1.1              # scale so the longest side is 1.1 m (or give `scale`)
//!   - id: b007
//!     procedural: {seed: 7}  # optionally `mass: 1200`
//!     surveyed:              # where it lay when scanned (optional)
//!       position: [5.0, -3.0, 0.4]
//!       rotation: {w: 1, x: 0, y: 0, z: 0}
//! ```

use super::pose::PoseDoc;
use super::{At, Checker, Document, check_version};
use crate::mesh::Units;
use crate::stone::StoneId;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;

/// A catalog manifest file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CatalogManifest {
    /// Format version, 1.
    pub version: At<u32>,
    /// Default density of the stones, kg/m³ (granite: 2650).
    #[serde(default = "default_density")]
    pub density: At<f64>,
    /// The stones.
    pub stones: Vec<CatalogEntry>,
}

fn default_density() -> At<f64> {
    At::new(crate::stone::GRANITE_DENSITY)
}

/// One stone of the catalog: exactly one of `mesh` and `procedural`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CatalogEntry {
    /// The stone's id, unique in the catalog.
    pub id: At<StoneId>,
    /// A mesh file (.obj or .ply), relative to the manifest.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<At<String>>,
    /// A procedural boulder instead of a mesh.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub procedural: Option<At<ProceduralStone>>,
    /// Units of the mesh file; detected from its size when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub units: Option<At<Units>>,
    /// Scale the mesh so its longest side is this many metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<At<f64>>,
    /// Multiply the mesh (after units) by this factor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<At<f64>>,
    /// Density of this stone, kg/m³ (default: the manifest's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density: Option<At<f64>>,
    /// Where the stone lay when it was scanned for the catalog (`T_world_stone`): perception
    /// looks for it there first, until the machine has moved it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surveyed: Option<PoseDoc>,
}

/// A procedural boulder's recipe.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ProceduralStone {
    /// Seed of the shape (and of the mass when `mass` is absent).
    pub seed: u64,
    /// Mass, kg; drawn from the paper's band when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
}

impl CatalogEntry {
    /// A procedural entry.
    pub fn procedural(id: StoneId, seed: u64, mass: Option<f64>) -> Self {
        CatalogEntry {
            id: At::new(id),
            mesh: None,
            procedural: Some(At::new(ProceduralStone { seed, mass })),
            units: None,
            size: None,
            scale: None,
            density: None,
            surveyed: None,
        }
    }

    /// A mesh entry scaled to a longest side of `size` metres.
    pub fn mesh(id: StoneId, path: String, size: Option<f64>) -> Self {
        CatalogEntry {
            id: At::new(id),
            mesh: Some(At::new(path)),
            procedural: None,
            units: None,
            size: size.map(At::new),
            scale: None,
            density: None,
            surveyed: None,
        }
    }
}

fn positive(c: &mut Checker<'_>, v: &At<f64>, field: String, what: &str) {
    if !(v.value > 0.0 && v.value.is_finite()) {
        c.error(v, field, format!("{what} must be a positive number, got {}", v.value));
    }
}

impl CatalogManifest {
    /// A manifest of `stones` at the current version and granite density.
    pub fn new(stones: Vec<CatalogEntry>) -> Self {
        CatalogManifest { version: At::new(super::FORMAT_VERSION), density: default_density(), stones }
    }
}

impl Document for CatalogManifest {
    /// Records every problem of the manifest in `c`.
    fn check(&self, c: &mut Checker<'_>) {
        check_version(c, &self.version);
        positive(c, &self.density, "density".into(), "density");
        let mut seen = HashSet::new();
        for (i, s) in self.stones.iter().enumerate() {
            let f = |name: &str| format!("stones[{i}].{name}");
            if !seen.insert(s.id.value.clone()) {
                c.error(&s.id, f("id"), format!("stone `{}` appears twice", s.id.value));
            }
            match (&s.mesh, &s.procedural) {
                (Some(_), Some(p)) => c.error(p, f("procedural"), "give either `mesh` or `procedural`, not both"),
                (None, None) => c.error(&s.id, f("mesh"), "give a `mesh` file or a `procedural` recipe"),
                (None, Some(p)) => {
                    if let Some(m) = p.mass
                        && !(m > 0.0 && m.is_finite())
                    {
                        c.error(p, f("procedural.mass"), format!("mass must be a positive number, got {m}"));
                    }
                    for (name, v) in
                        [("units", s.units.is_some()), ("size", s.size.is_some()), ("scale", s.scale.is_some())]
                    {
                        if v {
                            c.error(p, f(name), format!("`{name}` applies to mesh files only"));
                        }
                    }
                }
                (Some(_), None) => {}
            }
            if let (Some(_), Some(scale)) = (&s.size, &s.scale) {
                c.error(scale, f("scale"), "give either `size` or `scale`, not both");
            }
            if let Some(v) = &s.size {
                positive(c, v, f("size"), "size");
            }
            if let Some(v) = &s.scale {
                positive(c, v, f("scale"), "scale");
            }
            if let Some(v) = &s.density {
                positive(c, v, f("density"), "density");
            }
            if let Some(p) = &s.surveyed {
                p.check(c, &f("surveyed"));
            }
        }
    }
}
