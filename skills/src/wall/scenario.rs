//! The default build scenario, seeded: procedural boulders in a dump area on the machine's
//! right, each dropped at a random orientation and settled in rapier (so the scenario's poses
//! are at rest, as a dump's are), a straight wall footprint in front, and the wall plan made
//! by [`super::planner`] for those stones.

use super::planner::{Footprint, PlannedWall, WallParams, plan_wall};
use crate::grasp::case::{GraspCase, ground_grid};
use crate::grasp::plan::PlanParams;
use crate::grasp::scene::surface_cloud;
use crate::kinematics::ArmIk;
use crate::physics::settle::{SettleParams, settle};
use cairn_drivers::format::catalog::{CatalogEntry, CatalogManifest};
use cairn_drivers::format::pose::PoseDoc;
use cairn_drivers::format::scenario::{Area, Physics, Scenario, SensorNoise, Source, Task, Terrain, World, WorldStone};
use cairn_drivers::format::{At, FORMAT_VERSION};
use cairn_drivers::geometry::{Pose, Rotation, UnitVector};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::stone::catalog::Catalog;
use cairn_drivers::stone::procedural::{BoulderParams, boulder};
use cairn_drivers::stone::{Stone, StoneId};
use rand::{Rng, SeedableRng};
use std::sync::Arc;

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildParams {
    /// Seed of the whole scenario.
    pub seed: u64,
    /// Stones in the dump (all go into the plan, if they fit).
    pub stones: usize,
    /// The wall's footprint.
    pub footprint: Footprint,
    /// The wall planner's settings.
    pub wall: WallParams,
}

impl Default for BuildParams {
    fn default() -> Self {
        BuildParams {
            seed: 1,
            stones: 10,
            // In front of the machine, along +y from y = -1 m, 5.5 m out: every slot within
            // 7.5 m of the turn axis. 6 m long: 5 m took only 95 of seeds 1-12's 120 stones
            // (seed 1: 7 of 10), 6 m takes 105, and four runs of the build placed 66-72 of them
            // (61-68 before).
            footprint: Footprint {
                start: [5.5, -1.0],
                heading: std::f64::consts::FRAC_PI_2,
                length: 6.0,
                courses: 3,
                ground: 0.0,
            },
            wall: WallParams { prefer_current: true, ..WallParams::default() },
        }
    }
}

/// How far the catalog's survey pose of a generated stone is off its true resting pose:
/// metres, degrees.
const SURVEY_ERROR: (f64, f64) = (0.03, 3.0);

/// Farthest a dropped stone may roll from its slot and still count as in the dump, m.
const MAX_ROLL: f64 = 0.5;

/// A generated build: the scenario (catalog and plan inline), its stones, and the planner's
/// answer.
#[derive(Debug, Clone)]
pub struct Build {
    /// The scenario document.
    pub scenario: Scenario,
    /// Its catalog.
    pub catalog: Catalog,
    /// The wall plan with its courses and left-out stones.
    pub wall: PlannedWall,
}

/// Generates a build scenario; the same parameters always give the same scenario.
pub fn generate(p: &BuildParams) -> Result<Build, String> {
    if p.stones == 0 {
        return Err("a build needs at least one stone".into());
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(p.seed);
    let mut stones = Vec::new();
    let mut entries = Vec::new();
    for i in 0..p.stones {
        let id: StoneId = format!("b{:03}", i + 1).parse().map_err(|e| format!("{e}"))?;
        let seed = rng.random::<u64>();
        stones.push(boulder(id.clone(), seed, &BoulderParams::default()).map_err(|e| e.to_string())?);
        entries.push(CatalogEntry::procedural(id, seed, None));
    }
    // The dump: two rings on the machine's right (−y), arcs from −35° to −145° of heading,
    // 5 to 7 m out — where the cabin LiDARs see stones well and the arm reaches them from
    // above (closer in, the LiDARs' lowest beams pass over them).
    let pitch = 2.0 * stones.iter().map(Stone::bounding_radius).fold(0.0, f64::max) + 0.5;
    let mut slots = Vec::new();
    for r in [5.0, (5.0 + pitch).min(7.0), (5.0 + 2.0 * pitch).min(7.4)] {
        let span = 110f64.to_radians();
        let n = ((span * r) / pitch).floor() as usize + 1;
        for k in 0..n {
            let a = -35f64.to_radians() - span * k as f64 / (n - 1).max(1) as f64;
            slots.push([r * a.cos(), r * a.sin()]);
        }
    }
    if slots.len() < stones.len() {
        return Err(format!("the dump holds {} stones, not {}", slots.len(), stones.len()));
    }
    let terrain = Terrain::Flat { height: p.footprint.ground };
    let physics = Physics::default();
    let mut world = Vec::new();
    let mut current = Vec::new();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut slots = slots.into_iter();
    // Its own stream, so that the survey's errors leave the dump as it was.
    let mut survey_rng = rand_chacha::ChaCha8Rng::seed_from_u64(p.seed.wrapping_add(0x5eed));
    for s in &stones {
        // Dropped at a random orientation at the next free slot; a drop that keeps rocking,
        // moves on when released again where it came to rest (settling can end at the end of a
        // rock, where the stone is still for a moment: one such rolled 0.6 m in the simulator),
        // or rolls against a neighbour (one segment for perception) is tried again, four times
        // a slot, then at the next slot.
        let mut rest = Err(String::new());
        'slots: for [x, y] in slots.by_ref() {
            for _ in 0..4 {
                let axis = UnitVector::new_normalize(cairn_drivers::geometry::random_unit_vector(&mut rng));
                let r = Rotation::from_axis_angle(&axis, rng.random_range(0.0..std::f64::consts::TAU));
                let release = Pose::from_parts(nalgebra::Translation3::new(x, y, s.bounding_radius() + 0.05), r);
                // The simulator's rolling resistance, no more: at rest here is at rest there.
                let free = SettleParams {
                    damping: (physics.rolling_damping, 0.0),
                    max_time: 30.0,
                    confirm: None,
                    ..SettleParams::default()
                };
                rest = settle(s, &release, &terrain, &[], &free).map_err(|e| e.to_string()).and_then(|st| {
                    let t = st.pose.translation.vector;
                    // Rolled out of its ring: towards the machine the cabin's LiDARs no longer
                    // see it (seed 1's b006 came to rest 1.4 m in from its slot, never scanned).
                    let rolled = (t.xy() - nalgebra::Vector2::new(x, y)).norm();
                    if rolled > MAX_ROLL {
                        return Err(format!("rolled {rolled:.2} m out of its slot"));
                    }
                    let near = current.iter().any(|(o, p): &(Stone, Option<Pose>)| {
                        p.is_some_and(|p| {
                            (p.translation.vector - t).xy().norm() < o.bounding_radius() + s.bounding_radius() + 0.3
                        })
                    });
                    if near {
                        return Err("rolled against a neighbour".to_string());
                    }
                    let again = settle(s, &st.pose, &terrain, &[], &free).map_err(|e| e.to_string())?;
                    if again.travel > 0.01 { Err(format!("moved on {:.2} m", again.travel)) } else { Ok(st.pose) }
                });
                if rest.is_ok() {
                    break 'slots;
                }
            }
        }
        let rest = rest.map_err(|e| format!("stone {}: {e}", s.id().as_str()))?;
        world.push(WorldStone { id: At::new(s.id().clone()), pose: PoseDoc::from_pose(&rest) });
        // The catalog's survey registered the stone where it lies, up to a few centimetres
        // and degrees: perception starts from there and must still localize it.
        let error = Pose::from_parts(
            nalgebra::Translation3::from(cairn_drivers::geometry::random_unit_vector(&mut survey_rng) * SURVEY_ERROR.0),
            Rotation::from_axis_angle(
                &UnitVector::new_normalize(cairn_drivers::geometry::random_unit_vector(&mut survey_rng)),
                SURVEY_ERROR.1.to_radians(),
            ),
        );
        let surveyed = Pose::from_parts(error.translation * rest.translation, error.rotation * rest.rotation);
        if let Some(e) = entries.iter_mut().find(|e| e.id.value == *s.id()) {
            e.surveyed = Some(PoseDoc::from_pose(&surveyed));
        }
        current.push((s.clone(), Some(rest)));
        let t = rest.translation.vector;
        let rad = s.bounding_radius();
        lo = [lo[0].min(t.x - rad), lo[1].min(t.y - rad)];
        hi = [hi[0].max(t.x + rad), hi[1].max(t.y + rad)];
    }
    // Largest first: the big stones make the lower courses.
    current.sort_by(|a, b| b.0.mass().total_cmp(&a.0.mass()));
    let wall = plan_wall(&current, &p.footprint, &p.wall)?;
    let scenario = Scenario {
        version: At::new(FORMAT_VERSION),
        world: World { seed: p.seed, terrain, physics, sensor_noise: SensorNoise::default(), stones: world },
        task: Task {
            catalog: Source::Inline(CatalogManifest::new(entries)),
            wall_plan: Source::Inline(wall.plan.clone()),
            built: Vec::new(),
            dump_area: Area { min: At::new(lo), max: hi },
            flipping_area: None,
        },
    };
    let mut catalog = Catalog::from_stones(stones);
    if let Source::Inline(m) = &scenario.task.catalog {
        for e in &m.stones {
            if let Some(p) = &e.surveyed {
                catalog.set_surveyed(e.id.value.clone(), p.to_pose());
            }
        }
    }
    Ok(Build { scenario, catalog, wall })
}

/// The grasp planning case of plan stone `k` from the build's ground truth: the stone where
/// the scenario has it, its desired pose, the plan stones before it as built neighbours, and
/// flat ground plus the other loose stones as the map (what a perfect scan would give).
pub fn truth_case(b: &Build, k: usize) -> Result<GraspCase, String> {
    let planned = b.wall.plan.stones.get(k).ok_or("no such plan stone")?;
    let id = &planned.id.value;
    let stone = b.catalog.get(id).ok_or("not in the catalog")?.clone();
    let pose_of = |id: &StoneId| b.scenario.world.stones.iter().find(|w| w.id.value == *id).map(|w| w.pose.to_pose());
    let pick = pose_of(id).ok_or("not in the world")?;
    let place = planned.t_world_stone();
    let neighbours: Vec<(Stone, Pose)> = b.wall.plan.stones[..k]
        .iter()
        .filter(|o| (o.t_world_stone().translation.vector - place.translation.vector).norm() < 3.0)
        .filter_map(|o| Some((b.catalog.get(&o.id.value)?.clone(), o.t_world_stone())))
        .collect();
    let ground = match b.scenario.world.terrain {
        Terrain::Flat { height } => height,
        Terrain::Heightfield { .. } => return Err("truth cases need flat ground".into()),
    };
    let map = ground_grid(place.translation.vector.x, place.translation.vector.y, ground, 1.8, 0.02);
    let mut pick_obstacles = ground_grid(pick.translation.vector.x, pick.translation.vector.y, ground, 2.2, 0.02);
    for ws in &b.scenario.world.stones {
        let pose = ws.pose.to_pose();
        if ws.id.value == *id || (pose.translation.vector - pick.translation.vector).norm() > 4.0 {
            continue;
        }
        if let Some(s) = b.catalog.get(&ws.id.value) {
            pick_obstacles.extend(surface_cloud(s, &pose, 0.02, 7).map_err(|e| e.to_string())?.points);
        }
    }
    Ok(GraspCase { stone, place, pick, neighbours, map, pick_obstacles, pick_ground: Some(ground), placement: None })
}

/// For each plan stone, whether it needs a reorientation: no grasp is force-closed,
/// collision-free and reachable at both its pick and its desired pose (on the ground truth).
pub fn reorientation_census(b: &Build, machine: &MachineDescription, grasp: &PlanParams) -> Result<Vec<bool>, String> {
    let ik = Arc::new(ArmIk::new(machine).map_err(|e| e.to_string())?);
    let p = PlanParams { reach: Some(ik), ..grasp.clone() };
    (0..b.wall.plan.stones.len())
        .map(|k| {
            let case = truth_case(b, k)?;
            let plan = case.plan(&machine.gripper, &p).map_err(|e| e.to_string())?;
            Ok(plan.grasps.is_empty())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_drivers::format::Document;

    #[test]
    fn a_build_is_deterministic_at_rest_and_checks() {
        let p = BuildParams { stones: 4, ..BuildParams::default() };
        let a = generate(&p).unwrap();
        let b = generate(&p).unwrap();
        assert_eq!(a.scenario, b.scenario);
        assert_eq!(a.wall.plan.stones.len() + a.wall.left_out.len(), 4);
        let mut c = cairn_drivers::format::Checker::new("build");
        a.scenario.check(&mut c);
        assert!(c.finish(()).is_ok());
        // Every dump stone is within the arm's reach and off the wall's footprint.
        for ws in &a.scenario.world.stones {
            let t = ws.pose.to_pose().translation.vector;
            assert!(t.xy().norm() < 8.0 && t.y < -1.0, "{t}");
        }
    }

    /// Every dump stone lies at rest: released again where it lies, as the simulator holds
    /// it (its rolling resistance only), it stays. (A boulder caught at the end of a rock once passed for
    /// settled, rocked on in the simulator and rolled 0.6 m during the first scan.) And it lies
    /// in the dump's rings, where the scanners see it: none rolled in towards the machine. And
    /// the wall planner finds a seat for all but at most two of them.
    #[test]
    fn dump_stones_stay_where_they_lie_and_the_wall_takes_most() {
        for (seed, stones) in [(5, 4), (1, 10), (2, 10), (3, 10)] {
            let b = generate(&BuildParams { seed, stones, ..BuildParams::default() }).unwrap();
            // The planner seats most of the dump (it seated 5 to 7 of 10 before it tried eighths
            // of a turn, the quarters between joints and, failing those, the stone laid flat;
            // 8 of seed 1's before its seats had to forgive tilts about eight axes, not four).
            assert!(b.wall.plan.stones.len() + 3 >= stones, "seed {seed}: {:?}", b.wall.left_out);
            let stones = cairn_drivers::sim::world_stones(&b.scenario.world, &b.catalog).unwrap();
            let d = b.scenario.world.physics.rolling_damping;
            let free = SettleParams { damping: (d, 0.0), max_time: 30.0, confirm: None, ..SettleParams::default() };
            for (s, pose) in &stones {
                let r = pose.translation.vector.xy().norm();
                assert!((5.0 - MAX_ROLL..7.4 + MAX_ROLL).contains(&r), "seed {seed} {}: {r:.2} m out", s.id().as_str());
                let again = settle(s, pose, &b.scenario.world.terrain, &[], &free).unwrap();
                let moved = (again.pose.translation.vector - pose.translation.vector).norm();
                let turned = again.pose.rotation.angle_to(&pose.rotation).to_degrees();
                assert!(moved < 0.02 && turned < 3.0, "seed {seed} {}: {moved:.3} m {turned:.1}°", s.id().as_str());
            }
        }
    }
}
