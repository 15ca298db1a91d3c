//! The scenario, in two parts. `world` is the simulator's ground truth: terrain, the stones
//! and their true poses, physics parameters, sensor noise, seed. `task` is what the skills
//! read: the catalog, the wall plan (each inline or a file relative to the scenario), which
//! plan entries are already built, and the dump and flipping areas. Skills never read `world`.
//!
//! ```yaml
//! version: 1
//! world:
//!   seed: 1
//!   terrain: {flat: {height: 0.0}}
//!   stones:
//!     - {id: b001, pose: {position: [3.1, -3.6, 0.41], rotation: {w: 1, x: 0, y: 0, z: 0}}}
//! task:
//!   catalog: {file: catalog.yaml}
//!   wall_plan: {file: plan.yaml}
//!   dump_area: {min: [2.5, -7.0], max: [6.5, -3.0]}
//! ```

use super::catalog::CatalogManifest;
use super::plan::WallPlan;
use super::pose::PoseDoc;
use super::{At, Checker, Document, FormatError, check_version, read_text};
use crate::stone::StoneId;
use crate::stone::catalog::Catalog;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::path::Path;

/// A scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Format version, 1.
    pub version: At<u32>,
    /// Ground truth, for the simulator and evaluation only.
    pub world: World,
    /// What the skills are told.
    pub task: Task,
}

/// The simulator's ground truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct World {
    /// Seed of everything random in the simulation (sensor noise, ...).
    pub seed: u64,
    /// The ground.
    #[serde(default)]
    pub terrain: Terrain,
    /// Physics parameters.
    #[serde(default)]
    pub physics: Physics,
    /// LiDAR noise.
    #[serde(default)]
    pub sensor_noise: SensorNoise,
    /// Every stone in the world (loose and built) at its true pose.
    pub stones: Vec<WorldStone>,
}

/// The ground.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Terrain {
    /// A horizontal plane.
    Flat {
        /// Its height, m.
        height: f64,
    },
    /// A height field on a regular grid (rows along y, columns along x).
    Heightfield {
        /// World (x, y) of the first sample, m.
        origin: [f64; 2],
        /// Grid spacing, m.
        spacing: At<f64>,
        /// Heights, m: `heights[row][column]`, every row the same length.
        heights: At<Vec<Vec<f64>>>,
    },
}

impl Default for Terrain {
    fn default() -> Self {
        Terrain::Flat { height: 0.0 }
    }
}

/// Physics parameters of the simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Physics {
    /// Gravity, m/s² (downwards).
    pub gravity: f64,
    /// Coulomb friction coefficient of stone on stone, ground and jaws.
    pub friction: f64,
    /// Restitution.
    pub restitution: f64,
    /// Physics steps per simulated second.
    pub step_hz: f64,
    /// Solver iterations per step.
    pub solver_iterations: u32,
    /// Angular damping of a stone resting on the ground or on stones (not in the air, not in
    /// the jaws), 1/s: rolling resistance, which rapier lacks (a rounded boulder on flat
    /// ground otherwise rocks for tens of seconds, as none on a real site does).
    pub rolling_damping: f64,
}

impl Default for Physics {
    fn default() -> Self {
        Physics {
            gravity: 9.81,
            friction: 0.6,
            restitution: 0.0,
            step_hz: 240.0,
            solver_iterations: 4,
            rolling_damping: 1.0,
        }
    }
}

/// LiDAR noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct SensorNoise {
    /// Standard deviation of range noise, m.
    pub range_sigma: f64,
    /// Probability that a return is lost.
    pub dropout: f64,
}

impl Default for SensorNoise {
    fn default() -> Self {
        SensorNoise { range_sigma: 0.01, dropout: 0.02 }
    }
}

/// A stone in the world at its true pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WorldStone {
    /// Catalog id.
    pub id: At<StoneId>,
    /// True pose, `T_world_stone`.
    pub pose: PoseDoc,
}

/// A document given inline or as a file relative to the scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Source<T> {
    /// A file, relative to the scenario file.
    File(At<String>),
    /// The document itself.
    Inline(T),
}

/// A rectangle on the ground, world frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Area {
    /// Lower (x, y) corner, m.
    pub min: At<[f64; 2]>,
    /// Upper (x, y) corner, m.
    pub max: [f64; 2],
}

impl Area {
    /// Whether (x, y) is inside.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.min.value[0] && x <= self.max[0] && y >= self.min.value[1] && y <= self.max[1]
    }
}

/// What the skills are told.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Task {
    /// The catalog.
    pub catalog: Source<CatalogManifest>,
    /// The wall plan.
    pub wall_plan: Source<WallPlan>,
    /// Plan entries already in the wall at their planned poses.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub built: Vec<At<StoneId>>,
    /// Where the loose stones lie.
    pub dump_area: Area,
    /// Where stones are turned over (default: the machine description's flipping zone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flipping_area: Option<Area>,
}

/// A scenario with its catalog and plan loaded.
#[derive(Debug, Clone)]
pub struct LoadedScenario {
    /// The scenario as written.
    pub scenario: Scenario,
    /// Its catalog's stones.
    pub catalog: Catalog,
    /// Its wall plan.
    pub plan: WallPlan,
}

impl Scenario {
    /// Reads a scenario file with the catalog and plan it names, and checks that they agree:
    /// every stone of the world and plan is in the catalog, every plan stone is in the world,
    /// built stones are plan stones.
    pub fn load(path: &Path) -> Result<LoadedScenario, FormatError> {
        let file = path.display().to_string();
        let scenario = Scenario::from_yaml(&read_text(path)?, &file)?;
        let base = path.parent().unwrap_or(Path::new("."));
        let mut c = Checker::new(&file);
        let (manifest, manifest_base, manifest_file) = match &scenario.task.catalog {
            Source::Inline(m) => (Some(m.clone()), base.to_path_buf(), file.clone()),
            Source::File(f) => {
                let p = base.join(&f.value);
                match CatalogManifest::read(&p) {
                    Ok(m) => (Some(m), p.parent().unwrap_or(Path::new(".")).to_path_buf(), p.display().to_string()),
                    Err(e) => {
                        c.error(f, "task.catalog.file", format!("cannot load the catalog: {e}"));
                        (None, base.to_path_buf(), file.clone())
                    }
                }
            }
        };
        let catalog = match manifest {
            Some(m) => match Catalog::from_manifest(&m, &manifest_base, &manifest_file) {
                Ok((cat, _)) => Some(cat),
                Err(e) => {
                    c.extend(e);
                    None
                }
            },
            None => None,
        };
        let plan = match &scenario.task.wall_plan {
            Source::Inline(p) => Some(p.clone()),
            Source::File(f) => match WallPlan::read(&base.join(&f.value)) {
                Ok(p) => Some(p),
                Err(e) => {
                    c.error(f, "task.wall_plan.file", format!("cannot load the wall plan: {e}"));
                    None
                }
            },
        };
        let (Some(catalog), Some(plan)) = (catalog, plan) else {
            return Err(c.finish(()).err().unwrap_or(FormatError::Invalid(Vec::new())));
        };
        let world: HashSet<&StoneId> = scenario.world.stones.iter().map(|s| &s.id.value).collect();
        let planned: HashSet<&StoneId> = plan.stones.iter().map(|s| &s.id.value).collect();
        for (i, s) in scenario.world.stones.iter().enumerate() {
            if catalog.get(&s.id).is_none() {
                c.error(
                    &s.id,
                    format!("world.stones[{i}].id"),
                    format!("stone `{}` is not in the catalog", s.id.value),
                );
            }
        }
        for (i, s) in plan.stones.iter().enumerate() {
            if catalog.get(&s.id).is_none() {
                c.error(
                    &s.id,
                    format!("task.wall_plan.stones[{i}].id"),
                    format!("stone `{}` is not in the catalog", s.id.value),
                );
            }
            if !world.contains(&s.id.value) {
                c.error(
                    &s.id,
                    format!("task.wall_plan.stones[{i}].id"),
                    format!("stone `{}` is not in the world", s.id.value),
                );
            }
        }
        for (i, b) in scenario.task.built.iter().enumerate() {
            if !planned.contains(&b.value) {
                c.error(b, format!("task.built[{i}]"), format!("stone `{}` is not in the wall plan", b.value));
            }
        }
        c.finish(LoadedScenario { scenario, catalog, plan })
    }
}

impl Document for Scenario {
    /// Records the problems visible in the scenario alone (inline parts included).
    fn check(&self, c: &mut Checker<'_>) {
        check_version(c, &self.version);
        let mut seen = HashSet::new();
        for (i, s) in self.world.stones.iter().enumerate() {
            if !seen.insert(s.id.value.clone()) {
                c.error(
                    &s.id,
                    format!("world.stones[{i}].id"),
                    format!("stone `{}` is in the world twice", s.id.value),
                );
            }
            s.pose.check(c, &format!("world.stones[{i}].pose"));
        }
        if let Terrain::Heightfield { spacing, heights, .. } = &self.world.terrain {
            if !(spacing.value > 0.0) {
                c.error(spacing, "world.terrain.heightfield.spacing", "spacing must be positive");
            }
            let cols = heights.first().map_or(0, Vec::len);
            if heights.len() < 2 || cols < 2 || heights.iter().any(|r| r.len() != cols) {
                c.error(
                    heights,
                    "world.terrain.heightfield.heights",
                    "need at least 2×2 samples, every row the same length",
                );
            } else if heights.iter().flatten().any(|h| !h.is_finite()) {
                c.error(heights, "world.terrain.heightfield.heights", "heights must be finite");
            }
        }
        let p = &self.world.physics;
        if !(p.gravity >= 0.0
            && p.friction >= 0.0
            && p.restitution >= 0.0
            && p.rolling_damping >= 0.0
            && p.step_hz > 0.0
            && p.solver_iterations > 0)
        {
            c.error_at(
                0,
                0,
                "world.physics",
                "gravity, friction, restitution, rolling_damping must be >= 0; step_hz, solver_iterations > 0",
            );
        }
        let n = &self.world.sensor_noise;
        if !(n.range_sigma >= 0.0 && (0.0..=1.0).contains(&n.dropout)) {
            c.error_at(0, 0, "world.sensor_noise", "range_sigma must be >= 0 and dropout in [0, 1]");
        }
        for (name, a) in
            [("task.dump_area", Some(&self.task.dump_area)), ("task.flipping_area", self.task.flipping_area.as_ref())]
        {
            if let Some(a) = a
                && !(a.min.value[0] < a.max[0] && a.min.value[1] < a.max[1])
            {
                c.error(&a.min, name, "min must be below max in x and y");
            }
        }
        if let Source::Inline(m) = &self.task.catalog {
            m.check(c);
        }
        if let Source::Inline(p) = &self.task.wall_plan {
            p.check(c);
        }
    }
}
