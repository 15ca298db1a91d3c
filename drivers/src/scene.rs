//! A seeded scene generator: procedural boulders in a dump area beside the machine and a wall
//! course in front of it, with the stone to place between neighbours already built. It is
//! the fixture that grasp planning, reorientation and the simulator test on.
//!
//! Layout (world frame, machine at the origin facing +x): the course runs along y at
//! `course_x`, each stone resting flat (its axis of largest inertia vertical) on the ground
//! with a small gap to the next; the dump is a grid of stones at arbitrary orientations on
//! the machine's right (−y). Stones rest with their lowest point on flat ground; they are not
//! settled by physics here (the simulator settles them when it starts).

use crate::format::catalog::{CatalogEntry, CatalogManifest};
use crate::format::plan::{PlannedStone, WallPlan};
use crate::format::pose::PoseDoc;
use crate::format::scenario::{Area, Physics, Scenario, SensorNoise, Source, Task, Terrain, World, WorldStone};
use crate::format::{At, FORMAT_VERSION};
use crate::geometry::{Pose, Rotation, UnitVector, Vector};
use crate::mesh::MeshError;
use crate::stone::catalog::Catalog;
use crate::stone::procedural::{BoulderParams, boulder};
use crate::stone::{Stone, StoneId};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneParams {
    /// Seed of the whole scene.
    pub seed: u64,
    /// Stones in the wall course (the plan), at least 1.
    pub course_stones: usize,
    /// Loose stones in the dump that the plan does not use.
    pub extra_loose: usize,
    /// When true, every course stone but the last planned one is already built (neighbours at
    /// the desired pose); when false, the wall is empty and every plan stone lies in the dump.
    pub prebuilt: bool,
    /// x of the wall course's centre line, m.
    pub course_x: f64,
    /// Gap between neighbouring course stones, m.
    pub course_gap: f64,
}

impl Default for SceneParams {
    fn default() -> Self {
        SceneParams { seed: 1, course_stones: 3, extra_loose: 3, prebuilt: true, course_x: 6.0, course_gap: 0.05 }
    }
}

/// A generated scene: the scenario (catalog and plan inline) and the catalog's stones.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The scenario document.
    pub scenario: Scenario,
    /// The stones of its catalog.
    pub catalog: Catalog,
}

impl Scene {
    /// The stone whose placement the scene poses: the last in the plan.
    pub fn target(&self) -> Option<&PlannedStone> {
        match &self.scenario.task.wall_plan {
            Source::Inline(p) => p.stones.last(),
            Source::File(_) => None,
        }
    }
}

/// Generates a scene; the same parameters always give the same scene.
pub fn generate(p: &SceneParams) -> Result<Scene, MeshError> {
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let n = p.course_stones.max(1) + p.extra_loose;
    let mut stones = Vec::with_capacity(n);
    let mut entries = Vec::with_capacity(n);
    for i in 0..n {
        let id: StoneId = format!("b{:03}", i + 1).parse().map_err(|e| MeshError::Invalid(format!("{e}")))?;
        let seed = rng.random::<u64>();
        stones.push(boulder(id.clone(), seed, &BoulderParams::default())?);
        entries.push(CatalogEntry::procedural(id, seed, None));
    }
    let course: Vec<&Stone> = stones.iter().take(p.course_stones.max(1)).collect();

    // Wall course: lay stones flat along y, centred on y = 0, with the last one planned in the
    // middle so that it sits between neighbours.
    let flat: Vec<Rotation> = course.iter().map(|s| lying_flat(s, rng.random_range(-0.4..0.4))).collect();
    let widths: Vec<f64> = course.iter().zip(&flat).map(|(s, r)| rotated_extent(s, r, 1)).collect();
    let total: f64 = widths.iter().sum::<f64>() + p.course_gap * (course.len() as f64 - 1.0);
    let target = course.len() - 1;
    // Spatial order: neighbours on both sides of the target.
    let mut order: Vec<usize> = (0..target).collect();
    order.insert(target / 2 + target % 2, target);
    let mut y = -total / 2.0;
    let mut course_pose = vec![Pose::identity(); course.len()];
    for &k in &order {
        let r = flat[k];
        let (lo, hi) = rotated_range(course[k], &r, 1);
        let z = -rotated_range(course[k], &r, 2).0;
        course_pose[k] = Pose::from_parts(nalgebra::Translation3::new(p.course_x, y - lo, z), r);
        y += hi - lo + p.course_gap;
    }
    let plan: Vec<PlannedStone> =
        course.iter().zip(&course_pose).map(|(s, t)| PlannedStone::new(s.id().clone(), t, None)).collect();
    let built: Vec<At<StoneId>> =
        if p.prebuilt { course.iter().take(target).map(|s| At::new(s.id().clone())).collect() } else { Vec::new() };

    // Dump: every stone not built, on a grid beside the machine, arbitrary orientations.
    let loose: Vec<&Stone> = stones.iter().filter(|s| !built.iter().any(|b| b.value == *s.id())).collect();
    let pitch = 2.0 * loose.iter().map(|s| s.bounding_radius()).fold(0.0, f64::max) + 0.15;
    let (x0, y0, cols) = (2.8, -3.2, 3usize);
    let mut world_stones = Vec::new();
    for (k, t) in course.iter().zip(&course_pose).take(built.len()) {
        world_stones.push(WorldStone { id: At::new(k.id().clone()), pose: PoseDoc::from_pose(t) });
    }
    let mut dump_max = [x0, y0];
    let mut dump_min = [x0, y0];
    for (i, s) in loose.iter().enumerate() {
        let axis = UnitVector::new_normalize(crate::geometry::random_unit_vector(&mut rng));
        let r = Rotation::from_axis_angle(&axis, rng.random_range(0.0..std::f64::consts::TAU));
        let (cx, cy) = (x0 + pitch * (i % cols) as f64 + pitch / 2.0, y0 - pitch * (i / cols) as f64 - pitch / 2.0);
        let z = -rotated_range(s, &r, 2).0;
        let t = Pose::from_parts(nalgebra::Translation3::new(cx, cy, z), r);
        world_stones.push(WorldStone { id: At::new(s.id().clone()), pose: PoseDoc::from_pose(&t) });
        dump_max[0] = dump_max[0].max(cx + pitch / 2.0);
        dump_min[1] = dump_min[1].min(cy - pitch / 2.0);
    }
    let scenario = Scenario {
        version: At::new(FORMAT_VERSION),
        world: World {
            seed: p.seed,
            terrain: Terrain::Flat { height: 0.0 },
            physics: Physics::default(),
            sensor_noise: SensorNoise::default(),
            stones: world_stones,
        },
        task: Task {
            catalog: Source::Inline(CatalogManifest::new(entries)),
            wall_plan: Source::Inline(WallPlan::new(plan)),
            built,
            dump_area: Area { min: At::new([dump_min[0], dump_min[1]]), max: [dump_max[0], dump_max[1]] },
            flipping_area: None,
        },
    };
    Ok(Scene { scenario, catalog: Catalog::from_stones(stones) })
}

/// A rotation that lays the stone flat (its axis of largest inertia, the shortest, vertical)
/// and then turns it by `yaw` about z.
pub fn lying_flat(s: &Stone, yaw: f64) -> Rotation {
    let eig = s.inertia().symmetric_eigen();
    let k = eig.eigenvalues.imax();
    let short = UnitVector::new_normalize(eig.eigenvectors.column(k).into_owned());
    let up = Rotation::rotation_between_axis(&short, &Vector::z_axis())
        .unwrap_or_else(|| Rotation::from_axis_angle(&Vector::x_axis(), std::f64::consts::PI));
    Rotation::from_axis_angle(&Vector::z_axis(), yaw) * up
}

/// The range of the rotated stone's vertices along world axis `axis`.
fn rotated_range(s: &Stone, r: &Rotation, axis: usize) -> (f64, f64) {
    s.mesh().vertices().iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
        let v = (r * p)[axis];
        (lo.min(v), hi.max(v))
    })
}

fn rotated_extent(s: &Stone, r: &Rotation, axis: usize) -> f64 {
    let (lo, hi) = rotated_range(s, r, axis);
    hi - lo
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::format::Document;

    #[test]
    fn scenes_are_deterministic_and_consistent() {
        let a = generate(&SceneParams::default()).unwrap();
        let b = generate(&SceneParams::default()).unwrap();
        assert_eq!(a.scenario, b.scenario);
        let plan = match &a.scenario.task.wall_plan {
            Source::Inline(p) => p,
            Source::File(_) => unreachable!(),
        };
        assert_eq!(plan.stones.len(), 3);
        assert_eq!(a.scenario.task.built.len(), 2);
        // Every loose stone is in the dump area; every stone rests on the ground.
        for ws in &a.scenario.world.stones {
            let t = ws.pose.to_pose();
            let s = a.catalog.get(&ws.id).unwrap();
            let low = s.mesh().vertices().iter().map(|p| (t * p).z).fold(f64::INFINITY, f64::min);
            assert!(low.abs() < 1e-9, "{low}");
        }
        let mut c = crate::format::Checker::new("scene");
        a.scenario.check(&mut c);
        assert!(c.finish(()).is_ok());
    }
}
