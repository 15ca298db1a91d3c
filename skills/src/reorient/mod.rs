//! Object reorientation (the paper's Section IV): when no grasp is collision-free at both the
//! pick and the desired pose, the stone is moved to the flipping zone, turned over into a
//! settled intermediate pose from which a placement grasp exists, and grasped again.
//!
//! - Intermediate pose (IV-A): the nominal grasp is the best by cost with collisions at the
//!   pick allowed (the attempts take turns with the best few that approach from distinct
//!   directions, the one turning the stone least first: the paper takes the best alone, and
//!   a half turn is the hardest flip); the stone is settled in rapier from an orientation in
//!   which that grasp's approach points straight down, slightly above the zone's ground; the
//!   settled pose is
//!   accepted if a placement grasp from it is clear of the ground and reachable (the nominal
//!   one, carried there, mostly is; when its jaw tips graze the ground another ranked grasp
//!   serves); otherwise the initial orientation is perturbed (seeded) and the stone settled
//!   again, up to a bound.
//! - Reorientation grasp (IV-B): in the stone's frame, the ground planes at the zone pose and
//!   at the intermediate pose meet along the flip axis; the approach lies in their middle plane
//!   (along the flip axis, tilted down by at most π/4: it then has the same elevation at both
//!   poses). The paper closes the jaws in that plane; we also try closing across it and level
//!   at the zone, at each opening detection tries: for a flip under about 60° the middle plane
//!   stands nearly upright, and closing in it puts a jaw under the stone. The open gripper
//!   moves along the approach until it touches the ground or the stone, then closes.
//!   Those lines are few; the hypotheses that detection found in the zone (for the carry
//!   there, below) whose approach lies within 20° of the middle plane are tried after them.
//!   The grasp must hold the stone
//!   (closing region on the stone only, analytic force closure) and be reachable at the zone
//!   pose, lifted by `lift`, and at the release, which is raised as far as the jaws need to
//!   clear the ground. The flip is computed between the zone pose and the release orientation;
//!   physics then decides the intermediate pose (the paper lets the stone go slightly above the
//!   ground).
//! - The whole ([`plan_stone`]): a direct plan when one exists; else pick → flipping zone →
//!   reorientation grasp → intermediate pose → grasp for the final placement; or the reason.
//!   A stone lying in the zone already (set down there otherwise than planned, or flipped
//!   into a pose it cannot be placed from) is flipped where it lies ([`plan_flip_from`]),
//!   each flip grasp checked against the map around it.
//!   Detection and force closure run once at the desired pose and once in the zone: the
//!   zone is open flat ground, so every zone pose an attempt tries (the stone turned about
//!   the vertical) has the zone's hypotheses in the stone's frame, and each attempt only
//!   checks them at the pick and for reach.
//!
//! Joint-space motion between these poses is not planned here (see the issue notes): every
//! pose a plan names is checked by inverse kinematics, not the paths between them.

use crate::grasp::case::{GraspCase, ground_grid, resting};
use crate::grasp::closure::{force_closure, ray_mesh};
use crate::grasp::gripper::GripperModel;
use crate::grasp::plan::{AtPlace, GraspError, GraspPlan, NoGrasp, PickSite, PlanParams, PlannedGrasp, plan_grasps};
use crate::grasp::scene::surface_cloud;
use crate::kinematics::ArmIk;
use crate::physics::{SettleError, SettleParams, settle};
use cairn_drivers::format::scenario::Terrain;
use cairn_drivers::geometry::{Point, Pose, Rotation, Vector};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::stone::Stone;
use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use std::f64::consts::{FRAC_PI_4, FRAC_PI_8, PI};

/// Reorientation settings.
#[derive(Debug, Clone, PartialEq)]
pub struct ReorientParams {
    /// Every grasp plan's settings (its `reach` is set from the machine).
    pub grasp: PlanParams,
    /// Settling (up to 3 quiet releases: the intermediate pose must stay when let go again).
    pub settle: SettleParams,
    /// The stone is released this far above the zone's ground, m (0.05).
    pub drop_height: f64,
    /// Settling attempts before giving up (12).
    pub attempts: usize,
    /// How many of the best nominal grasps the attempts take turns with, the smallest flip
    /// first (3; the paper takes the best alone). A nominal grasp whose approach needs the
    /// stone turned less is the easier flip: a half turn puts a jaw against the ground.
    pub nominals: usize,
    /// Largest perturbation of the initial orientation, rad (0.6; the k-th of n rounds over
    /// the nominal grasps perturbs by up to k/n of it).
    pub perturbation: f64,
    /// Lift height for the flip, m (1.5).
    pub lift: f64,
    /// Seed of the perturbations and yaw.
    pub seed: u64,
}

impl Default for ReorientParams {
    fn default() -> Self {
        ReorientParams {
            grasp: PlanParams::default(),
            // The intermediate pose must stay when let go again.
            settle: SettleParams { quiet_releases: 3, ..SettleParams::default() },
            drop_height: 0.05,
            attempts: 12,
            nominals: 3,
            perturbation: 0.6,
            lift: 1.5,
            seed: 0,
        }
    }
}

/// The reorientation grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct FlipGrasp {
    /// `T_stone_grasp`.
    pub t_stone_grasp: Pose,
    /// Opening, m, and jaw angle, rad.
    pub aperture: f64,
    /// Jaw angle, rad.
    pub angle: f64,
    /// How far the approach points below horizontal at the zone pose, rad (0 to π/4).
    pub approach_down: f64,
    /// The flip: the angle between the two ground planes, rad.
    pub flip: f64,
    /// Ferrari–Canny epsilon of the analytic test.
    pub epsilon: f64,
}

/// A reorientation plan.
#[derive(Debug, Clone, PartialEq)]
pub struct ReorientPlan {
    /// Grasps from the pick to the flipping zone; `None` for a stone lying in the zone already
    /// (it is flipped where it lies).
    pub to_zone: Option<GraspPlan>,
    /// `T_world_stone` set down in the zone (its pick orientation), or where it lies there.
    pub zone: Pose,
    /// The nominal grasp (best by cost with collisions at the pick allowed).
    pub nominal: PlannedGrasp,
    /// `T_world_stone` where the flip lets the stone go (slightly above the ground, or as high
    /// as the jaws need to clear it).
    pub release: Pose,
    /// `T_world_stone` settled in the zone, turned over.
    pub intermediate: Pose,
    /// Settling attempts used.
    pub settle_attempts: usize,
    /// The grasp that turns the stone over: none when the intermediate pose needs no flip
    /// (its ground plane within 10° of the zone pose's), the stone only set down again.
    pub flip: Option<FlipGrasp>,
    /// Grasps from the intermediate pose to the desired pose.
    pub placement: GraspPlan,
}

/// What to do with a stone.
#[derive(Debug, Clone, PartialEq)]
pub enum StonePlan {
    /// Grasp at the pick, place: the ranked grasps.
    Direct(GraspPlan),
    /// Reorient first.
    Reorient(Box<ReorientPlan>),
}

/// Why neither a direct nor a reorientation plan exists.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NoPlan {
    /// Grasp planning could not run.
    #[error(transparent)]
    Grasp(#[from] GraspError),
    /// The machine's arm does not fit the IK solver.
    #[error("{0}")]
    Machine(String),
    /// No grasp at all at the desired pose (even allowing collisions at the pick).
    #[error("no nominal grasp: {0}")]
    NoNominal(NoGrasp),
    /// No settled pose kept the nominal grasp clear and reachable.
    #[error("no intermediate pose after {attempts} settling attempts: {why}")]
    NoIntermediate {
        /// Attempts made.
        attempts: usize,
        /// Why the releases tried were rejected: each kind with its count, the latest of
        /// each in full.
        why: String,
    },
    /// No grasp places the stone from the intermediate pose.
    #[error("no placement grasp from the intermediate pose: {0}")]
    NoPlacement(NoGrasp),
}

/// The zone's ground: flat at the pick's ground height, sampled where the planners look.
struct Zone {
    centre: Point,
    ground_z: f64,
    cloud: Vec<Point>,
}

/// Plans `case`: direct if a grasp is collision-free and reachable at both the pick and the
/// desired pose; else a reorientation through the machine's flipping zone.
pub fn plan_stone(case: &GraspCase, machine: &MachineDescription, p: &ReorientParams) -> Result<StonePlan, NoPlan> {
    let ik = std::sync::Arc::new(ArmIk::new(machine).map_err(|e| NoPlan::Machine(e.to_string()))?);
    let gp = PlanParams { reach: Some(ik.clone()), ..p.grasp.clone() };
    let g = &machine.gripper;
    // Detection and force closure at the desired pose, once: the direct plan, the nominal
    // grasps and every intermediate pose's placement grasps differ only in the pick site.
    let placing = AtPlace::plan(&case.stone, &case.place, &case.map, &case.neighbour_refs(), case.placement, g, &gp)?;
    let direct = placing.from_pick(&case.pick_site(), g, &gp);
    if direct.none.is_none() {
        return Ok(StonePlan::Direct(direct));
    }
    // A stone in the flipping zone already is flipped where it lies.
    let fz = &machine.flipping_zone;
    if fz.contains(case.pick.translation.x, case.pick.translation.y) {
        return flip_where_it_lies(case, &placing, &ik, machine, &gp, p).map(|r| StonePlan::Reorient(Box::new(r)));
    }
    let nominals = nominal_grasps(case, &placing, g, &gp, p)?;
    // The zone: the stone set down there as it lies at the pick.
    let ground_z = case.stone.lowest_at(&case.pick);
    let centre = Point::new(fz.center[0], fz.center[1], ground_z);
    let zone = Zone { centre, ground_z, cloud: ground_grid(centre.x, centre.y, ground_z, 2.2, 0.02) };
    let zone_pose = resting(
        &case.stone,
        &Pose::from_parts(Translation3::new(centre.x, centre.y, 0.0), case.pick.rotation),
        ground_z,
    );
    let radial = {
        let base = machine.kinematics().map_err(|e| NoPlan::Machine(e.to_string()))?.t_world_base();
        let d = Vector::new(centre.x - base.translation.vector.x, centre.y - base.translation.vector.y, 0.0);
        d.try_normalize(1e-6).unwrap_or_else(Vector::x)
    };
    // Detection and force closure in the zone, once: the zone is open flat ground (the
    // constraint plane at the stone's foot crops it), so every zone pose the attempts try,
    // the stone turned about the vertical, has the same hypotheses in the stone's frame. The
    // carries to the zone and the flip grasp's candidates come from it. (Every carry lifts
    // the stone at the pick: only the grasps the arm reaches there are classified.)
    let in_zone =
        AtPlace::plan_held_at(&case.stone, &zone_pose, &zone.cloud, &[], Some(-Vector::z()), g, &gp, &case.pick)?;
    let start = Start::Carried { in_zone: &in_zone, radial };
    let found = intermediate_pose(case, &placing, &start, &nominals, &zone, &ik, machine, &gp, p, &|_, _| true)?;
    Ok(StonePlan::Reorient(Box::new(found.into())))
}

/// IV-A: the nominal grasps, collisions at the pick allowed (reachable at the desired pose):
/// the best few by cost that approach from directions 30° apart or more (the best grasps are
/// often one grasp shifted a little), the one that turns the stone least from `case.pick`
/// first.
fn nominal_grasps(
    case: &GraspCase,
    placing: &AtPlace,
    g: &cairn_drivers::machine::GripperDesc,
    gp: &PlanParams,
    p: &ReorientParams,
) -> Result<Vec<PlannedGrasp>, NoPlan> {
    let at_place = PickSite { pose: case.place, obstacles: &[], ground: None };
    let nominal_plan = placing.from_pick(&at_place, g, gp);
    if nominal_plan.grasps.is_empty() {
        return Err(NoPlan::NoNominal(nominal_plan.none.unwrap_or(NoGrasp::NoneDetected)));
    }
    let up_at_pick = case.pick.rotation.inverse() * Vector::z();
    let flip_of = |g: &PlannedGrasp| up_at_pick.dot(&-(g.t_stone_grasp.rotation * Vector::x())).clamp(-1.0, 1.0).acos();
    let approach_of = |g: &PlannedGrasp| g.t_stone_grasp.rotation * Vector::x();
    let mut nominals: Vec<PlannedGrasp> = Vec::new();
    for g in &nominal_plan.grasps {
        if nominals.len() >= p.nominals.max(1) {
            break;
        }
        if nominals.iter().all(|n| approach_of(n).dot(&approach_of(g)) < 30f64.to_radians().cos()) {
            nominals.push(g.clone());
        }
    }
    nominals.sort_by(|a, b| flip_of(a).total_cmp(&flip_of(b)));
    Ok(nominals)
}

/// A flip planned for a stone lying at `case.pick` in the flipping zone already: set down
/// there otherwise than its plan set it (the carry's release lets it settle its own way),
/// or given up there, or flipped into a pose it cannot be placed from. The
/// intermediate-pose search of [`plan_stone`] with the flip starting where the stone lies,
/// each flip grasp checked against what lies around it (`case.pick_site()`: the search's
/// zone is flat ground), and no carry (`to_zone` is `None`).
/// - Replanned only towards its plan's release orientation, 6 of the 29 flips of a 12-seed
///   run found no grasp, and 5 more only grasps the map blocked; each of those flips
///   failed, and three of the stones were given up in the zone.
/// - Planned as from the dump, a stone flipped into a pose it could not be placed from was
///   carried from the zone into the zone before its next flip.
pub fn plan_flip_from(
    case: &GraspCase,
    machine: &MachineDescription,
    p: &ReorientParams,
) -> Result<ReorientPlan, NoPlan> {
    let ik = std::sync::Arc::new(ArmIk::new(machine).map_err(|e| NoPlan::Machine(e.to_string()))?);
    let gp = PlanParams { reach: Some(ik.clone()), ..p.grasp.clone() };
    let g = &machine.gripper;
    let placing = AtPlace::plan(&case.stone, &case.place, &case.map, &case.neighbour_refs(), case.placement, g, &gp)?;
    flip_where_it_lies(case, &placing, &ik, machine, &gp, p)
}

/// [`plan_flip_from`] with detection at the desired pose done.
fn flip_where_it_lies(
    case: &GraspCase,
    placing: &AtPlace,
    ik: &ArmIk,
    machine: &MachineDescription,
    gp: &PlanParams,
    p: &ReorientParams,
) -> Result<ReorientPlan, NoPlan> {
    let g = &machine.gripper;
    let nominals = nominal_grasps(case, placing, g, gp, p)?;
    let ground_z = case.stone.lowest_at(&case.pick);
    let t = case.pick.translation.vector;
    let centre = Point::new(t.x, t.y, ground_z);
    let zone = Zone { centre, ground_z, cloud: ground_grid(centre.x, centre.y, ground_z, 2.2, 0.02) };
    let detected =
        AtPlace::plan(&case.stone, &case.pick, &zone.cloud, &[], Some(-Vector::z()), g, &p.grasp)?.detected_in_stone();
    let start = Start::Lying { pose: case.pick, detected };
    let clear = case.pick_clearance(g, gp);
    Ok(intermediate_pose(case, placing, &start, &nominals, &zone, ik, machine, gp, p, &clear)?.into())
}

/// Where an intermediate-pose search starts the flip from.
enum Start<'a> {
    /// The stone carried to the zone from its pick and set down as it lay there, turned about
    /// the vertical so that the flip axis points along `radial` (away from the machine);
    /// `in_zone` is detection in the zone, from which the carry is planned.
    Carried { in_zone: &'a AtPlace, radial: Vector },
    /// The stone lying in the zone at `pose` already; `detected` is detection there, in
    /// the stone's frame.
    Lying { pose: Pose, detected: Vec<(Pose, f64)> },
}

/// `pose` turned about the vertical through its origin so that the stone-frame direction
/// `axis` points along the horizontal `dir` (a settled stone stays settled).
fn align(pose: &Pose, axis: &Vector, dir: &Vector) -> Pose {
    let v = pose.rotation * axis;
    let turn = dir.y.atan2(dir.x) - v.y.atan2(v.x);
    Pose::from_parts(pose.translation, UnitQuaternion::from_axis_angle(&Vector::z_axis(), turn) * pose.rotation)
}

/// An accepted intermediate pose with what was planned for it.
struct Intermediate {
    pose: Pose,
    /// The nominal grasp it was settled for.
    nominal: PlannedGrasp,
    /// The zone pose the flip starts from, and the grasps that carry the stone there (none
    /// for a stone lying in the zone already).
    zone: Pose,
    to_zone: Option<GraspPlan>,
    /// Where the flip releases the stone.
    release: Pose,
    attempts: usize,
    /// The flip grasp and the flip axis (stone frame), if a flip is needed.
    flip: Option<(FlipGrasp, Vector)>,
    placement: GraspPlan,
}

impl From<Intermediate> for ReorientPlan {
    fn from(found: Intermediate) -> Self {
        ReorientPlan {
            to_zone: found.to_zone,
            zone: found.zone,
            nominal: found.nominal,
            intermediate: found.pose,
            release: found.release,
            settle_attempts: found.attempts,
            flip: found.flip.map(|(f, _)| f),
            placement: found.placement,
        }
    }
}

/// The rotation taking unit `from` to unit `to` (any half turn when they are opposite).
fn turn_between(from: &Vector, to: &Vector) -> Rotation {
    UnitQuaternion::rotation_between(from, to).unwrap_or_else(|| {
        let side = if from.x.abs() < 0.9 { Vector::x() } else { Vector::y() };
        UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(from.cross(&side)), PI)
    })
}

/// IV-A: settles the stone with a nominal grasp's approach pointing down (taking turns with
/// `nominals`, each unperturbed first), perturbing until
/// the settled pose (turned about the vertical so that the flip axis points along `radial`)
/// keeps the nominal grasp clear of the ground and reachable — or, failing that, until a
/// placement grasp from it exists — and a reorientation grasp reaches it from the zone pose.
/// Each attempt tries the flip axis either way round, the first with a flip grasp (one
/// `clear` passes), a placement grasp from where it settles and a grasp that carries the
/// stone to the zone winning. A stone lying in the zone already (`Start::Lying`) is flipped
/// from where it lies, about its own flip axis, and needs no carry.
#[allow(clippy::too_many_arguments)] // the plan's parts, each once
fn intermediate_pose(
    case: &GraspCase,
    placing: &AtPlace,
    start: &Start<'_>,
    nominals: &[PlannedGrasp],
    zone: &Zone,
    ik: &ArmIk,
    machine: &MachineDescription,
    gp: &PlanParams,
    p: &ReorientParams,
    clear: &dyn Fn(&Pose, f64) -> bool,
) -> Result<Intermediate, NoPlan> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(p.seed);
    let index = crate::perception::index::PointIndex::new(&zone.cloud);
    let terrain = Terrain::Flat { height: zone.ground_z };
    let (zone_rotation, detected) = match start {
        Start::Carried { in_zone, .. } => (in_zone.place().rotation, in_zone.detected_in_stone()),
        Start::Lying { pose, detected } => (pose.rotation, detected.clone()),
    };
    let n0 = zone_rotation.inverse() * Vector::z();
    let mut rejected = Rejections::default();
    // The carries to the zone planned so far, by zone pose: attempts without a flip, or with
    // the same flip axis, set the stone down in the zone the same way.
    let mut carries: Vec<(Pose, GraspPlan)> = Vec::new();
    let attempts = p.attempts.max(1);
    let rounds = attempts.div_ceil(nominals.len().max(1));
    for attempt in 0..attempts {
        let Some(nominal) = nominals.get(attempt % nominals.len().max(1)) else { break };
        let round = attempt / nominals.len();
        let approach = nominal.t_stone_grasp.rotation * Vector::x();
        let down = turn_between(&approach, &-Vector::z());
        let model = GripperModel::with_jaws(&machine.gripper, nominal.aperture, p.grasp.detect.jaws)
            .map_err(|e| NoPlan::Machine(e.to_string()))?;
        let yaw = UnitQuaternion::from_axis_angle(&Vector::z_axis(), rng.random_range(-PI..PI));
        let perturb = if round == 0 {
            UnitQuaternion::identity()
        } else {
            let axis = Vector::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), 0.0);
            let angle = p.perturbation * round as f64 / rounds as f64;
            match nalgebra::Unit::try_new(axis, 1e-6) {
                Some(a) => UnitQuaternion::from_axis_angle(&a, rng.random_range(-angle..angle)),
                None => UnitQuaternion::identity(),
            }
        };
        let r = yaw * perturb * down;
        let at_zone = |rot: Rotation| {
            resting(
                &case.stone,
                &Pose::from_parts(Translation3::new(zone.centre.x, zone.centre.y, 0.0), rot),
                zone.ground_z,
            )
        };
        // The flip axis between the zone pose and the release orientation, pointed away from
        // the machine at both (the flip is then a turn of the rotator).
        let n1 = r.inverse() * Vector::z();
        // The flip axis either way round: carried to the zone with it pointing away from the
        // machine, as at the intermediate pose, the flip is a turn of the rotator; the two
        // ways set the stone down in the zone half a turn apart, and the arm may reach it
        // only one way.
        let axes: Vec<Option<Vector>> = match flip_axis(&case.stone, &n0, &n1) {
            Some(a) => vec![Some(a), Some(-a)],
            None => vec![None],
        };
        for axis in axes {
            let (zone_pose, mut release) = match (start, axis) {
                (Start::Carried { radial, .. }, Some(a)) => {
                    (align(&at_zone(zone_rotation), &a, radial), align(&at_zone(r), &a, radial))
                }
                (Start::Carried { .. }, None) => (at_zone(zone_rotation), at_zone(r)),
                // Where it lies, the flip axis is where the stone's pose puts it: the release
                // is the stone turned about it until `n1` points up, over where it lies.
                (Start::Lying { pose, .. }, Some(a)) => {
                    // (`a` is across both normals, so the shortest turn is about it; a half
                    // turn has no shortest one.)
                    let up = pose.rotation * n1;
                    let turn = UnitQuaternion::rotation_between(&up, &Vector::z()).unwrap_or_else(|| {
                        UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(pose.rotation * a), PI)
                    });
                    (
                        *pose,
                        resting(&case.stone, &Pose::from_parts(pose.translation, turn * pose.rotation), zone.ground_z),
                    )
                }
                // Already lying as the release would leave it: nothing to flip from here.
                (Start::Lying { .. }, None) => continue,
            };
            release.translation.vector.z += p.drop_height;
            // IV-B: the reorientation grasp; the stone is released from it high enough for
            // the jaws to clear the ground.
            let flip = match axis {
                None => None,
                Some(a) => {
                    match flip_grasp(&case.stone, &zone_pose, &release, &a, zone, &detected, ik, machine, p, clear) {
                        Ok((f, raise)) => {
                            release.translation.vector.z += raise;
                            Some((f, a))
                        }
                        Err(e) => {
                            rejected.note(e);
                            continue;
                        }
                    }
                }
            };
            // The intermediate pose and a placement grasp from it before the carry to the
            // zone: settling and the placement check take milliseconds, the carry a whole
            // grasp plan, made only for a release the stone can be placed from (planned
            // first, it was most of the time of plans that found no intermediate pose).
            let pose = match settle(&case.stone, &release, &terrain, &[], &p.settle) {
                Ok(s) => s.pose,
                Err(e @ (SettleError::Ground(_) | SettleError::Invalid(_))) => {
                    return Err(NoPlan::NoIntermediate { attempts: attempt + 1, why: e.to_string() });
                }
                Err(e) => {
                    rejected.note(e.to_string());
                    continue;
                }
            };
            let grasp = pose * nominal.t_stone_grasp;
            let back = model.closing.x.1 + p.grasp.detect.stand_off;
            let nominal_ok =
                !crate::grasp::plan::collides(&index, &zone.cloud, &model, &grasp, back) && ik.reachable(&grasp);
            let site = PickSite { pose, obstacles: &zone.cloud, ground: Some(zone.ground_z) };
            let placement = placing.from_pick(&site, &machine.gripper, gp);
            if let Some(why) = placement.none {
                rejected.note(if nominal_ok {
                    format!("no placement grasp: {why}")
                } else {
                    format!("the nominal grasp is blocked and {why}")
                });
                continue;
            }
            let same = |a: &Pose| {
                (a.translation.vector - zone_pose.translation.vector).norm() < 1e-6
                    && a.rotation.angle_to(&zone_pose.rotation) < 1e-6
            };
            let to_zone = match (start, carries.iter().find(|(z, _)| same(z))) {
                (Start::Lying { .. }, _) => None,
                (_, Some((_, plan))) => Some(plan.clone()),
                (Start::Carried { in_zone, .. }, None) => {
                    // The zone's plan carried to this zone pose; it is one draw of detection's
                    // samples, so where it finds no carry, a plan made afresh here (the stone
                    // sampled anew) has a second.
                    let mut plan = in_zone.moved(&zone_pose).from_pick(&case.pick_site(), &machine.gripper, gp);
                    if plan.none.is_some() {
                        plan = plan_grasps(
                            &case.stone,
                            &zone_pose,
                            &zone.cloud,
                            &[],
                            Some(-Vector::z()),
                            &case.pick_site(),
                            &machine.gripper,
                            gp,
                        )?;
                    }
                    carries.push((zone_pose, plan.clone()));
                    Some(plan)
                }
            };
            if let Some(why) = to_zone.as_ref().and_then(|t| t.none.as_ref()) {
                rejected.note(format!("no grasp moves the stone to the flipping zone: {why}"));
                continue;
            }
            return Ok(Intermediate {
                pose,
                nominal: nominal.clone(),
                zone: zone_pose,
                to_zone,
                release,
                attempts: attempt + 1,
                flip,
                placement,
            });
        }
    }
    Err(NoPlan::NoIntermediate { attempts, why: rejected.to_string() })
}

/// Why the releases an intermediate-pose search tried (each attempt's flip axis either way
/// round) were rejected, by kind (a message's
/// text before its first colon), most frequent first, the latest of each kind in full: the
/// last rejection alone hid that most attempts failed otherwise.
#[derive(Debug, Default)]
struct Rejections {
    /// Kind, how often, the latest message.
    kinds: Vec<(String, usize, String)>,
}

impl Rejections {
    fn note(&mut self, message: String) {
        let kind = message.split(':').next().unwrap_or_default().to_string();
        match self.kinds.iter_mut().find(|(k, _, _)| *k == kind) {
            Some((_, n, last)) => {
                *n += 1;
                *last = message;
            }
            None => self.kinds.push((kind, 1, message)),
        }
    }
}

impl std::fmt::Display for Rejections {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.kinds.is_empty() {
            return write!(f, "nothing tried");
        }
        let total: usize = self.kinds.iter().map(|(_, n, _)| n).sum();
        let mut kinds: Vec<&(String, usize, String)> = self.kinds.iter().collect();
        kinds.sort_by_key(|(_, n, _)| std::cmp::Reverse(*n));
        for (i, (_, n, last)) in kinds.into_iter().enumerate() {
            if i > 0 {
                write!(f, "; ")?;
            }
            write!(f, "{n} of {total} tries: {last}")?;
        }
        Ok(())
    }
}

/// The flip grasp planned again for a stone found at `zone_pose` in the flipping zone, not
/// where `plan` set it down (it settles a little differently from the carry's release): from
/// there to the plan's release orientation, so the intermediate pose stays the plan's; only
/// grasps `clear` passes (the gripper at a world pose and opening clear of the map). The
/// grasp and the release pose (raised as far as the jaws need), or why there is none.
pub fn replan_flip(
    stone: &Stone,
    zone_pose: &Pose,
    plan: &ReorientPlan,
    machine: &MachineDescription,
    p: &ReorientParams,
    clear: &dyn Fn(&Pose, f64) -> bool,
) -> Result<(FlipGrasp, Pose), String> {
    let ik = ArmIk::new(machine).map_err(|e| e.to_string())?;
    let ground_z = stone.lowest_at(zone_pose);
    let fz = &machine.flipping_zone;
    let centre = Point::new(fz.center[0], fz.center[1], ground_z);
    let zone = Zone { centre, ground_z, cloud: ground_grid(centre.x, centre.y, ground_z, 2.2, 0.02) };
    let n0 = zone_pose.rotation.inverse() * Vector::z();
    let n1 = plan.release.rotation.inverse() * Vector::z();
    let axis = flip_axis(stone, &n0, &n1).ok_or("the stone already lies as the flip would leave it")?;
    let detected = AtPlace::plan(stone, zone_pose, &zone.cloud, &[], Some(-Vector::z()), &machine.gripper, &p.grasp)
        .map_err(|e| e.to_string())?
        .detected_in_stone();
    // The plan's release was raised for the plan's flip grasp: lowered again to `drop_height`
    // over the ground, then raised for the grasp planned here.
    let bottom = stone.lowest_at(&plan.release);
    let release = Pose::translation(0.0, 0.0, ground_z + p.drop_height - bottom) * plan.release;
    let mut last = String::new();
    for a in [axis, -axis] {
        match flip_grasp(stone, zone_pose, &release, &a, &zone, &detected, &ik, machine, p, clear) {
            Ok((f, raise)) => return Ok((f, Pose::translation(0.0, 0.0, raise) * release)),
            Err(e) => last = e,
        }
    }
    Err(last)
}

/// The axis (stone frame) about which the stone turns from ground normal `n0` to `n1` (both
/// in its frame), or none when they are within 10°. For a half turn, the stone's longest
/// horizontal extent, so that the jaws close across the narrower side.
fn flip_axis(stone: &Stone, n0: &Vector, n1: &Vector) -> Option<Vector> {
    if n0.dot(n1).clamp(-1.0, 1.0).acos() < 10f64.to_radians() {
        return None;
    }
    n0.cross(n1).try_normalize(1e-6).or_else(|| {
        let e = stone.extents();
        let long = if e.x >= e.y { Vector::x() } else { Vector::y() };
        (long - n0 * n0.dot(&long)).try_normalize(1e-6).or_else(|| n0.cross(&Vector::x()).try_normalize(1e-6))
    })
}

/// IV-B: the grasp that turns the stone from `zone_pose` to `intermediate`.
/// `t_stone_grasp` (the stone at `zone_pose`), backed off along its approach as little as
/// needed for every part of `model` to clear the ground at `ground_z` by the pick check's
/// clearance: at most 0.15 m, and only an approach that points down can rise so; `None` when
/// it cannot.
fn clear_of_ground(
    t_stone_grasp: &Pose,
    model: &GripperModel,
    zone_pose: &Pose,
    ground_z: f64,
    p: &ReorientParams,
) -> Option<Pose> {
    let world = zone_pose * t_stone_grasp;
    let need = ground_z + p.grasp.ground_clearance - model.lowest(&world);
    if need <= 0.0 {
        return Some(*t_stone_grasp);
    }
    let down = -(world.rotation * Vector::x()).z;
    let back = need / down.max(1e-9) + 1e-3;
    (down > 0.05 && back <= 0.15).then(|| t_stone_grasp * Pose::translation(-back, 0.0, 0.0))
}

#[allow(clippy::too_many_arguments)] // the plan's parts, each once
fn flip_grasp(
    stone: &Stone,
    zone_pose: &Pose,
    release: &Pose,
    axis: &Vector,
    zone: &Zone,
    detected: &[(Pose, f64)],
    ik: &ArmIk,
    machine: &MachineDescription,
    p: &ReorientParams,
    clear: &dyn Fn(&Pose, f64) -> bool,
) -> Result<(FlipGrasp, f64), String> {
    // The ground's normal in the stone's frame, before and after.
    let n0 = zone_pose.rotation.inverse() * Vector::z();
    let n1 = release.rotation.inverse() * Vector::z();
    let flip = n0.dot(&n1).clamp(-1.0, 1.0).acos();
    // The middle plane's normal: a rotation about any axis in the plane can take n0 to n1,
    // and an approach in it has the same elevation at the zone and at the release.
    let axis = *axis;
    let m = (n0 - n1).normalize();
    let g = &machine.gripper;
    // Every opening detection tries: a narrower one keeps the lower jaw out of the ground
    // when the stone is narrower than the full aperture across the jaws.
    let models: Vec<GripperModel> = crate::grasp::detect::openings(g, p.grasp.detect.openings.max(1))
        .into_iter()
        .map(|a| GripperModel::with_jaws(g, a, p.grasp.detect.jaws))
        .collect::<Result<_, _>>()
        .map_err(|e| e.to_string())?;
    let reach = models.iter().map(GripperModel::reach).fold(0.0, f64::max);
    let cloud = surface_cloud(stone, &Pose::identity(), p.grasp.cloud.voxel, 3).map_err(|e| e.to_string())?;
    let stone_pts = cloud.points;
    // The zone is flat: its ground is the plane z = ground_z, tested against the gripper's
    // corners (a grid of its points cost most of this search).
    let ground_z = zone.ground_z;
    // At the release, the heights tried above it.
    let raises = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5];
    let mesh = ray_mesh(stone.mesh()).ok_or("the stone's mesh is unusable for contact search")?;
    let rho = stone.mass_properties().radius_of_gyration();
    let radius = stone_pts.iter().map(|q| q.coords.norm()).fold(0.0, f64::max);
    let mut reasons: std::collections::BTreeMap<&'static str, usize> = Default::default();
    // Why the jaws of `model` at `t_stone_grasp` (stone at the zone pose) do not hold enough
    // of the stone and no ground, if they do not.
    let enclosure = |t_stone_grasp: &Pose, model: &GripperModel| -> Result<(), &'static str> {
        let world = zone_pose * t_stone_grasp;
        if model.closing.corners().iter().any(|c| (world * c).z < ground_z) {
            return Err("encloses ground");
        }
        // Counted only as far as enough.
        let to_grasp = t_stone_grasp.inverse().to_homogeneous();
        let need = p.grasp.detect.min_points;
        let inside =
            stone_pts.iter().filter(|q| model.closing.contains(&to_grasp.transform_point(q))).take(need).count();
        if inside < need { Err("encloses too little of the stone") } else { Ok(()) }
    };
    // Candidates, nearest the paper's first: the approach along the flip axis (either way),
    // tilted down by up to π/4 in the middle plane. The jaws close in the middle plane (the
    // paper's; a half turn then closes them across the stone's sides), across it (a small
    // flip: the middle plane stands nearly upright, and closing in it would put a jaw under
    // the stone), or level at the zone. The TCP's line runs through the centre of mass or is
    // shifted towards the upper jaw and across the jaws' width.
    // The in-plane direction across the flip axis that points up at the zone.
    let mut up = axis.cross(&m);
    if up.dot(&n0) < 0.0 {
        up = -up;
    }
    let mut rotations: Vec<(Matrix3<f64>, f64)> = Vec::new();
    for tilt in [0.0, FRAC_PI_8 / 2.0, FRAC_PI_8, 3.0 * FRAC_PI_8 / 2.0, FRAC_PI_4] {
        for side in [1.0, -1.0] {
            let a = (axis * side * tilt.cos() - up * tilt.sin()).normalize();
            let in_plane = m.cross(&a);
            let level = (-in_plane.dot(&n0)).atan2(m.dot(&n0));
            let mut rolls = vec![0.0, std::f64::consts::FRAC_PI_2];
            if rolls
                .iter()
                .all(|r: &f64| ((level - r).rem_euclid(PI)).min(PI - (level - r).rem_euclid(PI)) > 5f64.to_radians())
            {
                rolls.push(level);
            }
            for roll in rolls {
                let mut y = in_plane * roll.cos() + m * roll.sin();
                if y.dot(&n0) < 0.0 {
                    y = -y;
                }
                rotations.push((Matrix3::from_columns(&[a, y, a.cross(&y)]), tilt));
            }
        }
    }
    // (T_stone_grasp, gripper, approach below horizontal) of each candidate that encloses
    // the stone at the zone pose without touching the ground.
    // (On both cores: a few hundred sweeps over the stone's points.)
    // What any part of any opening covers across the approach (grasp frame, y and z): a
    // stone point outside it is never touched by the sweep, so the sweeps skip it.
    let across_bounds = models
        .iter()
        .flat_map(|m| m.parts.iter().flat_map(|b| b.corners()))
        .fold([f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY], |b, c| {
            [b[0].min(c.y), b[1].max(c.y), b[2].min(c.z), b[3].max(c.z)]
        });
    let in_path = |q: &Point| {
        let b = &across_bounds;
        q.y >= b[0] && q.y <= b[1] && q.z >= b[2] && q.z <= b[3]
    };
    let lines = crate::parallel::par_chunks(rotations.len(), 4, |range| {
        let mut found: Vec<(Pose, GripperModel, f64)> = Vec::new();
        let mut reasons: std::collections::BTreeMap<&'static str, usize> = Default::default();
        for (r, tilt) in &rotations[range] {
            let rot = Rotation::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
            let (a, y, z) = (r.column(0).into_owned(), r.column(1).into_owned(), r.column(2).into_owned());
            // The stone's points in the rotated frame, once per rotation.
            let turned: Vec<Point> = stone_pts.iter().map(|q| Point::from(r.transpose() * q.coords)).collect();
            for higher in [0.0, 0.15, 0.3] {
                for across in [0.0, 0.15, -0.15] {
                    // Start well outside; sweep in.
                    let origin: Vector = y * higher + z * across - a * (radius + reach);
                    let shift = r.transpose() * origin;
                    let local: Vec<Point> = turned.iter().map(|q| q - shift).filter(in_path).collect();
                    let start = Pose::from_parts(origin.into(), rot);
                    let world = zone_pose * start;
                    let down = -(world.rotation * Vector::x()).z;
                    for model in &models {
                        let clearance = model.lowest(&world) - ground_z;
                        if clearance < 0.0 {
                            *reasons.entry("starts in the ground").or_default() += 1;
                            continue;
                        }
                        let to_ground = if down > 1e-9 { clearance / down } else { f64::INFINITY };
                        let Some(d) = model.free_advance(&local).map(|d| d.min(to_ground)) else {
                            *reasons.entry("starts in the stone").or_default() += 1;
                            continue;
                        };
                        if !d.is_finite() {
                            continue;
                        }
                        let t_stone_grasp = start * Pose::translation(d, 0.0, 0.0);
                        if let Err(why) = enclosure(&t_stone_grasp, model) {
                            *reasons.entry(why).or_default() += 1;
                            continue;
                        }
                        found.push((t_stone_grasp, model.clone(), *tilt));
                    }
                }
            }
        }
        (found, reasons)
    });
    let mut found: Vec<(Pose, GripperModel, f64)> = Vec::new();
    for (f, r) in lines {
        found.extend(f);
        for (why, n) in r {
            *reasons.entry(why).or_default() += n;
        }
    }
    // Then detection's hypotheses in the zone (`detected`, stone frame) whose
    // approach lies within 20° of the middle plane and within π/4 below horizontal, any
    // closing direction: the lines are few, detection finds the places where the jaws fit.
    // (In the stone's frame the ground's normal is `n0` and the middle plane's `m`.)
    let mut near: Vec<(f64, f64, &(Pose, f64))> = detected
        .iter()
        .map(|d| (d, d.0.rotation * Vector::x()))
        .filter(|(_, a)| a.dot(&n0) <= 0.0 && a.dot(&n0) >= -FRAC_PI_4.sin())
        .map(|(d, a)| (a.dot(&m).abs(), (-a.dot(&n0)).asin(), d))
        .filter(|(c, _, _)| *c <= 20f64.to_radians().sin())
        .collect();
    near.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (_, tilt, (t_stone_grasp, aperture)) in near.into_iter().take(400) {
        if let Ok(hm) = GripperModel::with_jaws(g, *aperture, p.grasp.detect.jaws) {
            found.push((*t_stone_grasp, hm, tilt));
        }
    }
    for (t_stone_grasp, model, tilt) in found {
        // Jaws on the zone's ground cannot close (the same clearance as at any pick): a
        // downward approach backs off until every part clears it, if the jaws still hold the
        // stone then.
        let Some(t_stone_grasp) = clear_of_ground(&t_stone_grasp, &model, zone_pose, zone.ground_z, p)
            .filter(|t| enclosure(t, &model).is_ok())
        else {
            *reasons.entry("jaws on the ground at the zone").or_default() += 1;
            continue;
        };
        // At the release the gripper must clear the ground: raised as little as needed.
        let Some(raise) = raises
            .iter()
            .copied()
            .find(|h| model.lowest(&(Pose::translation(0.0, 0.0, *h) * release * t_stone_grasp)) >= ground_z)
        else {
            *reasons.entry("jaws in the ground at the release").or_default() += 1;
            continue;
        };
        // Reachability first: a few microseconds against the force-closure test's hull.
        let lifted = |pose: &Pose, h: f64| Pose::translation(0.0, 0.0, h) * pose * t_stone_grasp;
        let poses =
            [lifted(zone_pose, 0.0), lifted(zone_pose, p.lift), lifted(release, p.lift), lifted(release, raise)];
        if poses.iter().any(|t| !ik.reachable(t)) {
            *reasons.entry("unreachable").or_default() += 1;
            continue;
        }
        if !clear(&(zone_pose * t_stone_grasp), model.aperture) {
            *reasons.entry("blocked in the map").or_default() += 1;
            continue;
        }
        let c = force_closure(&mesh, &t_stone_grasp.inverse(), &Point::origin(), rho, g, &model, &p.grasp.closure);
        if !(c.force_closed() && c.epsilon >= p.grasp.min_epsilon) {
            *reasons.entry("not force-closed").or_default() += 1;
            continue;
        }
        let f = FlipGrasp {
            t_stone_grasp,
            aperture: model.aperture,
            angle: model.angle,
            approach_down: tilt,
            flip,
            epsilon: c.epsilon,
        };
        return Ok((f, raise));
    }
    Err(format!(
        "no reorientation grasp: {}",
        reasons.iter().map(|(k, n)| format!("{n} {k}")).collect::<Vec<_>>().join(", ")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejections_are_told_by_kind_most_frequent_first_with_the_latest_of_each() {
        assert_eq!(Rejections::default().to_string(), "nothing tried");
        let mut r = Rejections::default();
        r.note("no reorientation grasp: 3 unreachable".into());
        r.note("the nominal grasp is blocked and every force-closed grasp collides at the pick pose".into());
        r.note("no reorientation grasp: 5 unreachable, 1 not force-closed".into());
        assert_eq!(
            r.to_string(),
            "2 of 3 tries: no reorientation grasp: 5 unreachable, 1 not force-closed; 1 of 3 tries: the nominal \
             grasp is blocked and every force-closed grasp collides at the pick pose"
        );
    }
}
