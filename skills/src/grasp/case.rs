//! A grasp planning case from a generated scene (the foundations' scene generator): the
//! plan's last stone, to be placed in the wall course between built neighbours, lying loose
//! in the dump; the map at both sites as the flat terrain sampled on a grid (what a scan of
//! bare ground gives) plus the models of the stones there. Optionally another stone replaces
//! the scene's: it takes the slot (neighbours moved apart along the course to keep the gap)
//! and the pick pose's orientation, resting on the ground.

use super::cells::PointCells;
use super::gripper::GripperModel;
use super::plan::{GraspError, GraspPlan, PickSite, PlanParams, WayIn, blocked_on_the_way_in, plan_grasps};
use super::scene::{planning_cloud, surface_cloud};
use cairn_drivers::format::scenario::Source;
use cairn_drivers::geometry::{Point, Pose, Vector};
use cairn_drivers::machine::GripperDesc;
use cairn_drivers::scene::Scene;
use cairn_drivers::stone::Stone;

/// Everything [`super::plan::plan_grasps`] needs, owned.
#[derive(Debug, Clone)]
pub struct GraspCase {
    /// The stone.
    pub stone: Stone,
    /// Its desired pose.
    pub place: Pose,
    /// Its pose where it lies now.
    pub pick: Pose,
    /// Built stones near the desired pose.
    pub neighbours: Vec<(Stone, Pose)>,
    /// The map around the desired pose (no stones).
    pub map: Vec<Point>,
    /// What lies around the pick pose (ground and other stones, not the stone itself).
    pub pick_obstacles: Vec<Point>,
    /// The ground plane's height at the pick site, when known.
    pub pick_ground: Option<f64>,
    /// The wall plan's placement direction, if it gives one.
    pub placement: Option<Vector>,
}

impl GraspCase {
    /// The pick site, borrowed.
    pub fn pick_site(&self) -> PickSite<'_> {
        PickSite { pose: self.pick, obstacles: &self.pick_obstacles, ground: self.pick_ground }
    }

    /// The test `ExecuteGrasp` makes before the arm moves, for gripper `g` at the pick:
    /// whether it approaches a world pose, opened to an aperture, clear of what lies around
    /// the stone. The point index is built once, for every pose tested.
    pub fn pick_clearance<'a>(&'a self, g: &'a GripperDesc, p: &'a PlanParams) -> impl Fn(&Pose, f64) -> bool + 'a {
        let site = self.pick_site();
        let index = crate::perception::index::PointIndex::new(&self.pick_obstacles);
        move |t_world_grasp: &Pose, aperture: f64| {
            site.approach_opening(&index, g, aperture, t_world_grasp, p).is_some()
        }
    }

    /// The neighbours as the planner takes them.
    pub fn neighbour_refs(&self) -> Vec<(&Stone, Pose)> {
        self.neighbours.iter().map(|(s, p)| (s, *p)).collect()
    }

    /// The ground height at the desired pose (the lowest point of the stone there).
    pub fn place_ground(&self) -> f64 {
        self.stone.lowest_at(&self.place)
    }

    /// Plans grasps for this case with gripper `g`.
    pub fn plan(&self, g: &GripperDesc, p: &PlanParams) -> Result<GraspPlan, GraspError> {
        plan_grasps(
            &self.stone,
            &self.place,
            &self.map,
            &self.neighbour_refs(),
            self.placement,
            &self.pick_site(),
            g,
            p,
        )
    }

    /// Whether gripper `m`, holding the stone so that its TCP is at `t_stone_tcp` in the
    /// stone's frame, meets a neighbour or the map on its way into the desired pose
    /// ([`WayIn`]): the check the plan made of each grasp, made again where the in-hand
    /// refinement found the stone in the jaws.
    pub fn way_in_blocked(
        &self,
        m: &GripperModel,
        t_stone_tcp: &Pose,
        way: &WayIn,
        p: &PlanParams,
    ) -> Result<bool, GraspError> {
        let cloud =
            planning_cloud(&self.stone, &self.place, &self.map, &self.neighbour_refs(), self.placement, &p.cloud)?;
        let Some(cells) = PointCells::new(&cloud.obstacles) else { return Ok(false) };
        let pose = self.place * t_stone_tcp;
        Ok(blocked_on_the_way_in(&cloud.obstacles, &cells, m, &pose, &-cloud.placement, way, Some(&cloud.forbidden)))
    }
}

/// Ground points every `step` over the square of half-size `half` around `(x, y)` at `z`.
pub fn ground_grid(x: f64, y: f64, z: f64, half: f64, step: f64) -> Vec<Point> {
    let n = (2.0 * half / step).round() as usize;
    (0..=n)
        .flat_map(|i| (0..=n).map(move |k| Point::new(x - half + i as f64 * step, y - half + k as f64 * step, z)))
        .collect()
}

/// `pose` moved so that `stone`'s lowest point is at height `z`, keeping x, y and rotation.
pub fn resting(stone: &Stone, pose: &Pose, z: f64) -> Pose {
    let low = stone.mesh().vertices().iter().map(|v| (pose.rotation * v).z).fold(f64::INFINITY, f64::min);
    let mut t = *pose;
    t.translation.vector.z = z - low;
    t
}

/// World y-range of `stone` at `pose`.
fn y_range(stone: &Stone, pose: &Pose) -> (f64, f64) {
    stone
        .mesh()
        .vertices()
        .iter()
        .map(|v| (pose * v).y)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)))
}

/// The case the scene poses; `replace` takes the target's place.
pub fn case_from_scene(scene: &Scene, replace: Option<Stone>) -> Result<GraspCase, String> {
    let target = scene.target().ok_or("the scene's wall plan is not inline")?;
    let id = target.id.value.clone();
    let original = scene.catalog.get(&id).ok_or_else(|| format!("stone {} is not in the catalog", id.as_str()))?;
    let world = &scene.scenario.world;
    let ground_z = match &world.terrain {
        cairn_drivers::format::scenario::Terrain::Flat { height } => *height,
        cairn_drivers::format::scenario::Terrain::Heightfield { .. } => {
            return Err("grasp cases are built on flat terrain".into());
        }
    };
    let pick0 = world
        .stones
        .iter()
        .find(|s| s.id.value == id)
        .map(|s| s.pose.to_pose())
        .ok_or("the target is not in the world")?;
    let place0 = target.t_world_stone();
    let (stone, place, pick) = match replace {
        None => (original.clone(), place0, pick0),
        Some(s) => {
            let place =
                resting(&s, &Pose::from_parts(place0.translation, nalgebra::UnitQuaternion::identity()), ground_z);
            let pick = resting(&s, &pick0, ground_z);
            (s, place, pick)
        }
    };
    let (y0, y1) = y_range(&stone, &place);
    let built: Vec<&cairn_drivers::stone::StoneId> = scene.scenario.task.built.iter().map(|b| &b.value).collect();
    let mut neighbours = Vec::new();
    for ws in &world.stones {
        if ws.id.value == id || !built.contains(&&ws.id.value) {
            continue;
        }
        let Some(s) = scene.catalog.get(&ws.id.value) else { continue };
        let mut pose = ws.pose.to_pose();
        if (pose.translation.vector - place.translation.vector).norm() > 3.0 {
            continue;
        }
        // Keep the course's gap to a replacement of another size.
        let gap = 0.05;
        let (n0, n1) = y_range(s, &pose);
        if pose.translation.vector.y > place.translation.vector.y {
            pose.translation.vector.y += (y1 + gap - n0).max(0.0);
        } else {
            pose.translation.vector.y -= (n1 - (y0 - gap)).max(0.0);
        }
        neighbours.push((s.clone(), pose));
    }
    let placement = match &scene.scenario.task.wall_plan {
        Source::Inline(p) => p.stones.last().and_then(|s| s.placement_direction()).map(|d| d.into_inner()),
        Source::File(_) => None,
    };
    let map = ground_grid(place.translation.vector.x, place.translation.vector.y, ground_z, 1.8, 0.02);
    let mut pick_obstacles = ground_grid(pick.translation.vector.x, pick.translation.vector.y, ground_z, 2.2, 0.02);
    for ws in &world.stones {
        let pose = ws.pose.to_pose();
        if ws.id.value == id || (pose.translation.vector - pick.translation.vector).norm() > 4.0 {
            continue;
        }
        if let Some(s) = scene.catalog.get(&ws.id.value) {
            let c = surface_cloud(s, &pose, 0.02, 7).map_err(|e| e.to_string())?;
            pick_obstacles.extend(c.points);
        }
    }
    Ok(GraspCase { stone, place, pick, neighbours, map, pick_obstacles, pick_ground: Some(ground_z), placement })
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_drivers::scene::{SceneParams, generate};

    #[test]
    fn a_scene_gives_a_case_with_neighbours_and_a_replacement_keeps_the_gap() {
        let scene = generate(&SceneParams { seed: 4, ..SceneParams::default() }).unwrap();
        let case = case_from_scene(&scene, None).unwrap();
        assert_eq!(case.neighbours.len(), 2);
        assert!(case.map.len() > 10_000 && case.pick_obstacles.len() > case.map.len());
        let big =
            Stone::from_mesh("big".parse().unwrap(), cairn_drivers::mesh::box_mesh([1.0, 1.6, 0.8]), 2700.0).unwrap().0;
        let c2 = case_from_scene(&scene, Some(big)).unwrap();
        let (t0, t1) = y_range(&c2.stone, &c2.place);
        for (s, p) in &c2.neighbours {
            let (n0, n1) = y_range(s, p);
            assert!(n0 >= t1 + 0.05 - 1e-9 || n1 <= t0 - 0.05 + 1e-9, "{n0}..{n1} vs {t0}..{t1}");
        }
        let low = c2.stone.lowest_at(&c2.pick);
        assert!(low.abs() < 1e-9);
    }

    /// The plan's best grasp is clear on the way in as the stone was planned in the jaws;
    /// held so that the gripper sits in a neighbour's place instead, it is not.
    #[test]
    fn the_way_in_is_checked_again_as_the_stone_sits_in_the_jaws() {
        let scene = generate(&SceneParams { seed: 4, ..SceneParams::default() }).unwrap();
        let mut case = case_from_scene(&scene, None).unwrap();
        // Picked from open ground 4 m off, lying as it will in the wall: a direct case.
        case.pick = Pose::translation(-4.0, 0.0, 0.0) * case.place;
        let (x, y) = (case.pick.translation.x, case.pick.translation.y);
        case.pick_obstacles = ground_grid(x, y, case.pick_ground.unwrap_or(0.0), 2.2, 0.02);
        let g = cairn_drivers::machine::MachineDescription::heap().unwrap().gripper;
        let p = PlanParams {
            detect: super::super::detect::DetectParams { samples: 300, ..Default::default() },
            ..PlanParams::default()
        };
        let plan = case.plan(&g, &p).unwrap();
        let best = plan.grasps.first().expect("a grasp");
        let m = GripperModel::with_jaws(&g, best.aperture, p.detect.jaws).unwrap();
        let way = WayIn { margin: 0.0, ..WayIn::default() };
        assert!(!case.way_in_blocked(&m, &best.t_stone_grasp, &way, &p).unwrap());
        // The TCP moved, in the world, to a neighbour's centre: the jaws about it meet its
        // faces, and on the way out its top.
        let tcp = case.place * best.t_stone_grasp;
        let (_, n) = case.neighbours.first().unwrap();
        let shift = n.translation.vector - tcp.translation.vector;
        let over = Pose::translation(shift.x, shift.y, shift.z) * tcp;
        assert!(case.way_in_blocked(&m, &(case.place.inverse() * over), &way, &p).unwrap());
    }
}
