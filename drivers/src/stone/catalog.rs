//! The catalog: stones by id, loaded from a manifest ([`crate::format::catalog`]). Mesh files
//! are read, repaired ([`crate::mesh::repair`]), converted to metres and scaled; a file that
//! is missing, malformed or unusable is reported against the manifest's line and field.

use super::procedural::{BoulderParams, boulder, boulder_with_mass};
use super::{Stone, StoneId};
use crate::format::catalog::{CatalogEntry, CatalogManifest};
use crate::format::{Checker, Document, FormatError};
use crate::mesh::repair::{RepairOptions, RepairReport, repair};
use crate::mesh::{self, Units};
use std::collections::BTreeMap;
use std::path::Path;

/// Stones by id.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Catalog {
    stones: BTreeMap<StoneId, Stone>,
    surveyed: BTreeMap<StoneId, crate::geometry::Pose>,
}

/// What loading one mesh entry did.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshLoad {
    /// The stone's id.
    pub id: StoneId,
    /// The mesh file as resolved.
    pub file: String,
    /// Units used, and whether they were detected rather than given.
    pub units: (Units, bool),
    /// Overall factor from file units to metres.
    pub scale: f64,
    /// The repair report.
    pub repair: RepairReport,
}

impl Catalog {
    /// A catalog of `stones` (later ones with the same id replace earlier ones).
    pub fn from_stones(stones: impl IntoIterator<Item = Stone>) -> Self {
        Catalog { stones: stones.into_iter().map(|s| (s.id().clone(), s)).collect(), surveyed: BTreeMap::new() }
    }

    /// Records where stone `id` lay when it was scanned for the catalog.
    pub fn set_surveyed(&mut self, id: StoneId, t_world_stone: crate::geometry::Pose) {
        self.surveyed.insert(id, t_world_stone);
    }

    /// Where stone `id` lay when it was scanned for the catalog, if recorded.
    pub fn surveyed(&self, id: &StoneId) -> Option<crate::geometry::Pose> {
        self.surveyed.get(id).copied()
    }

    /// Reads a manifest and every stone it names.
    pub fn load(path: &Path) -> Result<(Catalog, Vec<MeshLoad>), FormatError> {
        let manifest = CatalogManifest::read(path)?;
        let base = path.parent().unwrap_or(Path::new("."));
        Self::from_manifest(&manifest, base, &path.display().to_string())
    }

    /// Builds the stones of a validated manifest; mesh paths are relative to `base`, and
    /// `file` names the manifest in errors. Every failing entry is reported.
    pub fn from_manifest(
        manifest: &CatalogManifest,
        base: &Path,
        file: &str,
    ) -> Result<(Catalog, Vec<MeshLoad>), FormatError> {
        let mut c = Checker::new(file);
        let mut stones = Vec::new();
        let mut loads = Vec::new();
        for (i, e) in manifest.stones.iter().enumerate() {
            let density = e.density.as_ref().map_or(manifest.density.value, |d| d.value);
            match load_entry(e, density, base) {
                Ok((stone, load)) => {
                    stones.push(stone);
                    loads.extend(load);
                }
                Err((field, message)) => {
                    let (line, column) = match field {
                        "mesh" => e.mesh.as_ref().map_or((e.id.line, e.id.column), |m| (m.line, m.column)),
                        _ => e.procedural.as_ref().map_or((e.id.line, e.id.column), |p| (p.line, p.column)),
                    };
                    c.error_at(line, column, format!("stones[{i}].{field}"), message);
                }
            }
        }
        let mut catalog = Catalog::from_stones(stones);
        for e in &manifest.stones {
            if let Some(p) = &e.surveyed {
                catalog.set_surveyed(e.id.value.clone(), p.to_pose());
            }
        }
        c.finish((catalog, loads))
    }

    /// The stone with `id`.
    pub fn get(&self, id: &StoneId) -> Option<&Stone> {
        self.stones.get(id)
    }

    /// All stones, by id.
    pub fn iter(&self) -> impl Iterator<Item = &Stone> {
        self.stones.values()
    }

    /// Number of stones.
    pub fn len(&self) -> usize {
        self.stones.len()
    }

    /// Whether the catalog is empty.
    pub fn is_empty(&self) -> bool {
        self.stones.is_empty()
    }
}

type EntryError = (&'static str, String);

fn load_entry(e: &CatalogEntry, density: f64, base: &Path) -> Result<(Stone, Option<MeshLoad>), EntryError> {
    let id = e.id.value.clone();
    if let Some(p) = &e.procedural {
        let params = BoulderParams { density, ..BoulderParams::default() };
        let stone = match p.mass {
            Some(m) => boulder_with_mass(id, p.seed, m, &params),
            None => boulder(id, p.seed, &params),
        }
        .map_err(|err| ("procedural", err.to_string()))?;
        return Ok((stone, None));
    }
    let Some(rel) = &e.mesh else {
        return Err(("mesh", "no mesh given".into()));
    };
    let path = base.join(&rel.value);
    let file = path.display().to_string();
    let raw = mesh::read(&path).map_err(|err| ("mesh", format!("cannot load `{}`: {err}", rel.value)))?;
    let (fixed, report) = repair(&raw, &RepairOptions::default())
        .map_err(|err| ("mesh", format!("cannot use `{}`: {err}", rel.value)))?;
    let raw_longest = fixed.longest_side();
    let (units, detected) = match &e.units {
        Some(u) => (u.value, false),
        None => (Units::detect(raw_longest), true),
    };
    let mut scale = units.to_metres();
    if let Some(size) = &e.size {
        scale = size.value / raw_longest;
    }
    if let Some(s) = &e.scale {
        scale *= s.value;
    }
    let (stone, _) = Stone::from_mesh(id.clone(), fixed.scaled(scale), density)
        .map_err(|err| ("mesh", format!("cannot use `{}`: {err}", rel.value)))?;
    Ok((stone, Some(MeshLoad { id, file, units: (units, detected), scale, repair: report })))
}
