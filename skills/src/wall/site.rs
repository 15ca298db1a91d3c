//! The site: the excavator, the scene model and the tally, shared by the tree's skill nodes
//! (one `Arc<Site>` resource). Each method is one skill's work — what its node runs on a
//! worker — reading and updating the scene model through its one update rule and recording
//! what happened for the report. The nodes themselves ([`crate::nodes`]) only move values
//! between ports and these methods.

use super::model::{Outcome, SceneModel, Update, Whereabouts, default_placement};
use super::planner::{AsBuilt, AsBuiltParams, Footprint, WallParams, as_built, replan_on};
use super::tally::{Attempt, AttemptKind, AttemptOutcome, Tally};
use crate::excavator::{ActError, Cancelled, Excavator, Held};
use crate::grasp::case::GraspCase;
use crate::grasp::plan::{GraspPlan, PickSite, PlanParams, PlannedGrasp};
use crate::motion::{HeightMap, Load};
use crate::perception::icp::IcpParams;
use crate::perception::identify::Model;
use crate::perception::in_hand::refine_in_hand;
use crate::reorient::{FlipGrasp, ReorientParams, ReorientPlan, StonePlan, plan_flip_from, plan_stone, replan_flip};
use cairn_drivers::geometry::{Point, Pose, Vector, xyz_rpy_degrees};
use cairn_drivers::machine::JointState;
use cairn_drivers::stone::{Stone, StoneId};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Instant;

/// How [`Site::execute_grasp`] says that every grasp left was skipped before the arm moved.
const NO_GRASP_LEFT: &str = "no grasp left the arm can move to";
/// Settings of the site's skills.
#[derive(Debug, Clone)]
pub struct SiteConfig {
    /// Grasp planning.
    pub grasp: PlanParams,
    /// Reorientation planning.
    pub reorient: ReorientParams,
    /// Arm poses the scan takes its captures from.
    pub views: Vec<JointState>,
    /// Voxel of the map, m.
    pub voxel: f64,
    /// A placement counts when the stone rests within this distance (m) …
    pub place_distance: f64,
    /// … and this angle (rad) of its desired pose.
    pub place_angle: f64,
    /// The stone moving this much relative to the jaws (seen as a change of opening) is a
    /// slip, m.
    pub slip_distance: f64,
    /// A stone released into the wall but found out of tolerance within this (plan view, m) of
    /// its desired pose is left there (re-picking it sweeps the jaws between its neighbours).
    pub leave_within: f64,
    /// The arm pose that holds a stone before the cabin LiDARs for in-hand refinement.
    pub refine_view: JointState,
    /// Where stones are set down when they cannot go into the wall (world x, y).
    pub set_down_spots: Vec<[f64; 2]>,
    /// How far the wall as built may move a desired pose.
    pub as_built: AsBuiltParams,
    /// The wall's footprint and planner settings, when known: a stone whose place the wall as
    /// built no longer offers is planned a new one there (else it is given up).
    pub replan: Option<(Footprint, WallParams)>,
}

impl Default for SiteConfig {
    fn default() -> Self {
        let view = |turn: f64, boom: f64| JointState(vec![turn, boom, 1.2, 0.5, 0.6, 0.0, 0.0]);
        SiteConfig {
            grasp: PlanParams::default(),
            reorient: ReorientParams::default(),
            // High over the dump, the wall and the flipping zone: the tool centre 1.85 m up, clear
            // of the tallest boulder. (Views lower over the dump, with the tool 0.7 m up, swept
            // the gripper through the stones and knocked them metres away.) The last looks past
            // the zone, away from the wall: of the stones lost from the map in a 12-seed run, 5
            // of 8 lay there (turned 1.96–2.33 rad from the wall, 2–4 m out), rolled off the zone.
            views: vec![
                view(-2.2, -0.8),
                view(-1.5, -0.8),
                view(-0.8, -0.8),
                view(0.1, -0.8),
                view(1.2, -0.8),
                view(2.1, -0.8),
            ],
            voxel: 0.03,
            place_distance: 0.05,
            place_angle: 5f64.to_radians(),
            slip_distance: 0.03,
            leave_within: 0.5,
            refine_view: JointState(vec![0.0, -0.9, 1.6, 0.0, 1.3, 0.0, 0.0]),
            set_down_spots: vec![[2.5, 3.0], [3.5, -1.5], [1.5, -3.5]],
            as_built: AsBuiltParams::default(),
            replan: None,
        }
    }
}

/// The ranked grasps of one planning call, and which is next: what flows between PlanGrasp,
/// ExecuteGrasp, Place and NextGrasp on the blackboard (as the port type `Grasps`).
#[derive(Debug, Clone)]
pub struct Grasps {
    /// The stone.
    pub stone: StoneId,
    /// The plan (grasps in the stone's frame, best first).
    pub plan: Arc<GraspPlan>,
    /// Index of the grasp to try.
    pub next: usize,
    /// Where the grasp puts the stone and along which direction.
    pub target: Pose,
    /// Direction of the final motion into the target.
    pub placement: Vector,
    /// What the grasp is for.
    pub kind: AttemptKind,
}

impl Grasps {
    /// The grasp to try, if any is left.
    pub fn current(&self) -> Option<&PlannedGrasp> {
        self.plan.grasps.get(self.next)
    }

    /// The normalized costs of grasp `g`: each cost over its mean across the call's ranked
    /// grasps.
    pub fn normalized(&self, g: &PlannedGrasp) -> [f64; 3] {
        let n = self.plan.grasps.len().max(1) as f64;
        let mean = self
            .plan
            .grasps
            .iter()
            .fold([0.0; 3], |m, h| [m[0] + h.costs.align / n, m[1] + h.costs.enc / n, m[2] + h.costs.dist / n]);
        let div = |a: f64, b: f64| if b.abs() > 1e-12 { a / b } else { 1.0 };
        [div(g.costs.align, mean[0]), div(g.costs.enc, mean[1]), div(g.costs.dist, mean[2])]
    }
}

/// A reorientation in progress (the port type `Reorientation`).
#[derive(Debug, Clone)]
pub struct Reorientation {
    /// The stone.
    pub stone: StoneId,
    /// The plan.
    pub plan: Arc<ReorientPlan>,
}

/// What the machine is doing, for the progress display.
#[derive(Debug, Clone, Default)]
pub struct Activity {
    /// The running skill.
    pub skill: String,
    /// The stone it works on.
    pub stone: Option<StoneId>,
}

/// The site.
pub struct Site {
    /// The machine.
    pub excavator: Excavator,
    /// Beliefs.
    scene: Mutex<SceneModel>,
    /// The stone in the jaws.
    held: Mutex<Option<(StoneId, Held, Grasps)>>,
    /// The stone last lifted and how it sat (kept after its release): after a driver restart
    /// from a snapshot, it is what the jaws may hold again.
    last_held: Mutex<Option<(StoneId, Held)>>,
    /// What happened.
    tally: Mutex<Tally>,
    /// What runs now.
    activity: Mutex<Activity>,
    /// Held by the skill using the machine: a halted skill's work finishes stopping the
    /// machine before the next skill's commands go out.
    busy: Mutex<()>,
    /// Plans that failed, by stone and kind (direct or reorientation), until the scene
    /// changes: planning is deterministic, and the tree's retries on the same map repeated a
    /// failing reorientation plan (75 s in one build) to the same end.
    failed_plans: Mutex<std::collections::HashMap<(StoneId, bool), FailedPlan>>,
    /// Settings.
    pub config: SiteConfig,
}

/// A plan that failed, and the scene it failed on: the map, the stone's pose, its desired pose.
struct FailedPlan {
    scan: usize,
    pick: Pose,
    place: Pose,
    why: String,
}

impl FailedPlan {
    fn same_scene(&self, scan: usize, case: &GraspCase) -> bool {
        let same = |a: &Pose, b: &Pose| {
            (a.translation.vector - b.translation.vector).norm() < 1e-3 && a.rotation.angle_to(&b.rotation) < 1e-3
        };
        self.scan == scan && same(&self.pick, &case.pick) && same(&self.place, &case.place)
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

fn act(e: ActError) -> String {
    e.to_string()
}

/// How far below the stone's bottom at its seat the jaws may reach, m: the grasp planner
/// allows 0.03 ([`crate::grasp::scene::PlanningCloud::forbidden`]), and the in-hand estimate
/// is good to about a centimetre.
const JAW_DEPTH_ALLOWED: f64 = 0.04;

/// How far below `floor` the `jaws` reach, past [`JAW_DEPTH_ALLOWED`], with the stone held at
/// `t_tcp_stone` brought to `target` (the grasp frame is the TCP frame); `None` above that.
fn jaws_below(
    jaws: &crate::grasp::gripper::GripperModel,
    t_tcp_stone: &Pose,
    target: &Pose,
    floor: f64,
) -> Option<f64> {
    let depth = floor - jaws.lowest(&(target * t_tcp_stone.inverse())) - JAW_DEPTH_ALLOWED;
    (depth > 0.0).then_some(depth)
}

/// How far the held stone reaches below the TCP with the tool at orientation `r` (negative:
/// the stone's lowest point in the TCP-centred world-aligned frame).
fn lowest(stone: &cairn_drivers::stone::Stone, held: &Held, r: &nalgebra::UnitQuaternion<f64>) -> f64 {
    stone.mesh().vertices().iter().map(|v| (r * (held.t_tcp_stone * v)).z).fold(f64::INFINITY, f64::min)
}

impl Site {
    /// A site.
    pub fn new(excavator: Excavator, scene: SceneModel, config: SiteConfig) -> Site {
        Site {
            excavator,
            scene: Mutex::new(scene),
            held: Mutex::new(None),
            last_held: Mutex::new(None),
            failed_plans: Mutex::new(Default::default()),
            tally: Mutex::new(Tally::default()),
            activity: Mutex::new(Activity::default()),
            busy: Mutex::new(()),
            config,
        }
    }

    /// The scene model (locked).
    pub fn scene(&self) -> MutexGuard<'_, SceneModel> {
        lock(&self.scene)
    }

    /// The tally so far.
    pub fn tally(&self) -> Tally {
        lock(&self.tally).clone()
    }

    /// What runs now.
    pub fn activity(&self) -> Activity {
        lock(&self.activity).clone()
    }

    /// Takes the machine for one skill's work (waits for a halted skill to let it go).
    pub fn take_machine(&self) -> MutexGuard<'_, ()> {
        lock(&self.busy)
    }

    /// Records the running skill.
    pub fn doing(&self, skill: &str, stone: Option<&StoneId>) {
        *lock(&self.activity) = Activity { skill: skill.into(), stone: stone.cloned() };
    }

    /// The next plan stone still pending, its desired pose re-settled on the wall as built; a
    /// stone whose place the wall as built no longer offers is given up with the reason.
    pub fn next_stone(&self) -> Option<StoneId> {
        loop {
            let (id, result) = {
                let scene = self.scene();
                let next = scene.next_pending()?;
                let id = next.id.value.clone();
                let built: Vec<(&Stone, Pose)> = scene
                    .stones
                    .iter()
                    .filter_map(|(o, w)| match w {
                        Whereabouts::Placed { pose } => Some((scene.stone(o)?, *pose)),
                        _ => None,
                    })
                    .collect();
                let result = match scene.stone(&id) {
                    Some(stone) => {
                        let planned = next.t_world_stone();
                        let current = match scene.stones.get(&id) {
                            Some(Whereabouts::Loose { pose, .. }) => Some(*pose),
                            _ => None,
                        };
                        as_built(stone, &planned, &built, scene.ground, &self.config.as_built).or_else(|why| {
                            let Some((fp, wp)) = &self.config.replan else { return Err(why) };
                            replan_on(stone, &planned, &built, fp, current.as_ref(), scene.ground, wp)
                                .map(AsBuilt::Moved)
                                .map_err(|e| format!("{why}; {e}"))
                        })
                    }
                    None => Err(format!("stone `{}` is not in the catalog", id.as_str())),
                };
                (id, result)
            };
            match result {
                Ok(AsBuilt::Planned) => return Some(id),
                Ok(AsBuilt::Moved(pose)) => {
                    tracing::info!(stone = id.as_str(), ?pose, "desired pose re-settled on the wall as built");
                    self.scene().apply(Update::Replanned(id.clone(), pose));
                    return Some(id);
                }
                Err(why) => self.mark_failed(&id, &why),
            }
        }
    }

    /// Puts a stone perception has not found back in the queue, behind the others: moving
    /// them may uncover it. Only once per stone, and only while another stone waits; `false`
    /// when it is not put back.
    pub fn defer(&self, id: &StoneId, reason: &str) -> bool {
        let mut scene = self.scene();
        let others = scene
            .plan
            .stones
            .iter()
            .zip(&scene.outcomes)
            .any(|(s, o)| *o == Outcome::Pending && s.id.value != *id && !scene.deferred.contains(&s.id.value));
        if scene.stones.contains_key(id) || scene.deferred.contains(id) || !others {
            return false;
        }
        tracing::info!(stone = id.as_str(), reason, "stone deferred");
        scene.apply(Update::Deferred(id.clone()));
        true
    }

    /// Gives up on a stone, with the reason.
    pub fn mark_failed(&self, id: &StoneId, reason: &str) {
        tracing::warn!(stone = id.as_str(), reason, "stone failed");
        self.scene().apply(Update::Failed(id.clone(), reason.into()));
    }

    /// Scans the site and makes the result the map.
    pub fn scan(&self, c: Cancelled<'_>) -> Result<(), String> {
        let hm = self.scene().height_map();
        let (map, time) = self.excavator.scan(&self.config.views, &hm, self.config.voxel, c).map_err(act)?;
        lock(&self.tally).machine_time.scan += time;
        self.scene().apply(Update::Scanned(map));
        Ok(())
    }

    /// Localizes a stone in the latest map ([`SceneModel::find`]).
    pub fn localize(&self, id: &StoneId) -> Result<(), String> {
        self.scene().find(id).map_err(|e| e.to_string())
    }

    fn case(&self, id: &StoneId) -> Result<(usize, GraspCase), String> {
        let scene = self.scene();
        let k = scene.plan_index(id).ok_or_else(|| format!("stone `{}` is not in the wall plan", id.as_str()))?;
        Ok((k, scene.grasp_case(k).map_err(|e| e.to_string())?))
    }

    /// A loose stone lying against a placed one (fallen off the wall, or set down beside it
    /// after a slip) is not grasped there: its grasps, and the stone they close on, took
    /// placed stones with them — up to several metres, in three builds of seed 1 — while the
    /// stone itself can be left where it lies. Dump and flipping-zone stones lie metres away.
    fn against_the_wall(&self, id: &StoneId, pick: &Pose) -> Result<(), String> {
        match self.scene().placed_beside(id, pick) {
            Some(other) => Err(format!(
                "it lies against the wall, beside `{}` (grasping it there would disturb the wall)",
                other.as_str()
            )),
            None => Ok(()),
        }
    }

    /// Plans grasps for placing a stone where it lies now: the ranked grasps, or the reason
    /// there are none (the trigger for reorientation).
    pub fn plan_grasp(&self, id: &StoneId) -> Result<Grasps, String> {
        let (_, case) = self.case(id)?;
        self.against_the_wall(id, &case.pick)?;
        self.failed_before(id, false, &case)?;
        let t = Instant::now();
        let plan = case.plan(&self.excavator.machine.gripper, &self.config.grasp);
        lock(&self.tally).planner_seconds.push(t.elapsed().as_secs_f64());
        let plan = plan.map_err(|e| e.to_string()).and_then(|p| match &p.none {
            Some(none) => Err(none.to_string()),
            None => Ok(p),
        });
        let plan = self.remember_failure(id, false, &case, plan)?;
        let placement = plan.placement;
        Ok(Grasps {
            stone: id.clone(),
            plan: Arc::new(plan),
            next: 0,
            target: case.place,
            placement,
            kind: AttemptKind::Placement,
        })
    }

    /// Plans a reorientation for a stone with no direct grasp.
    pub fn plan_reorientation(&self, id: &StoneId) -> Result<Reorientation, String> {
        let (_, case) = self.case(id)?;
        self.against_the_wall(id, &case.pick)?;
        self.failed_before(id, true, &case)?;
        let t = Instant::now();
        let p = ReorientParams { grasp: self.config.grasp.clone(), ..self.config.reorient.clone() };
        let r = plan_stone(&case, &self.excavator.machine, &p);
        lock(&self.tally).planner_seconds.push(t.elapsed().as_secs_f64());
        match self.remember_failure(id, true, &case, r.map_err(|e| e.to_string()))? {
            StonePlan::Reorient(plan) => Ok(Reorientation { stone: id.clone(), plan: Arc::from(plan) }),
            StonePlan::Direct(_) => Err("a direct grasp exists: no reorientation needed".into()),
        }
    }

    /// The reason a plan of this kind failed before for this stone on the same scene (the
    /// same map, the stone where it was, the same desired pose): it would fail again.
    fn failed_before(&self, id: &StoneId, reorient: bool, case: &GraspCase) -> Result<(), String> {
        let scan = self.scene().scans;
        match lock(&self.failed_plans).get(&(id.clone(), reorient)) {
            Some(f) if f.same_scene(scan, case) => {
                tracing::info!(stone = id.as_str(), "planned before on this scene: {}", f.why);
                Err(f.why.clone())
            }
            _ => Ok(()),
        }
    }

    /// Remembers a failed plan's reason with its scene; passes the result on.
    fn remember_failure<T>(
        &self,
        id: &StoneId,
        reorient: bool,
        case: &GraspCase,
        r: Result<T, String>,
    ) -> Result<T, String> {
        let key = (id.clone(), reorient);
        match &r {
            Ok(_) => {
                lock(&self.failed_plans).remove(&key);
            }
            Err(why) => {
                let f = FailedPlan { scan: self.scene().scans, pick: case.pick, place: case.place, why: why.clone() };
                lock(&self.failed_plans).insert(key, f);
            }
        }
        r
    }

    /// The grasps that carry a stone to the flipping zone; `None` when it lies there already.
    pub fn zone_grasps(&self, r: &Reorientation) -> Option<Grasps> {
        Some(Grasps {
            stone: r.stone.clone(),
            plan: Arc::new(r.plan.to_zone.clone()?),
            next: 0,
            target: r.plan.zone,
            placement: default_placement(),
            kind: AttemptKind::ToZone,
        })
    }

    /// The grasp that turns the stone over, releasing it at the plan's release pose; `None`
    /// when the plan needs no flip.
    pub fn flip_grasps(&self, r: &Reorientation) -> Option<Grasps> {
        Some(flip_grasps_of(r, r.plan.flip.as_ref()?, r.plan.release))
    }

    /// Approaches, closes and lifts by the current grasp (or, when the arm cannot move to
    /// it, the next one it can), and checks the hold.
    pub fn execute_grasp(&self, grasps: &Grasps, c: Cancelled<'_>) -> Result<(), String> {
        let id = &grasps.stone;
        let (pose, stone) = {
            let scene = self.scene();
            let pose = scene.loose_pose(id).ok_or_else(|| format!("stone `{}` is not localized", id.as_str()))?;
            (pose, scene.stone(id).ok_or("stone not in the catalog")?.clone())
        };
        // Planned elsewhere, it may lie against the wall now (fallen off its seat, found again
        // after a slip): seed 2's b005 rolled off its seat, and its next grasp there knocked
        // three placed stones off theirs.
        self.against_the_wall(id, &pose)?;
        let (hm, obstacles, ground) = {
            let scene = self.scene();
            let c = Point::from(pose.translation.vector);
            (scene.height_map(), scene.pick_obstacles(id, &pose, &c, 2.6), scene.ground)
        };
        let site = PickSite { pose, obstacles: &obstacles, ground: Some(ground) };
        let index = crate::perception::index::PointIndex::new(&obstacles);
        let mut grasps = grasps.clone();
        let mut motion_error = None;
        while let Some(g) = grasps.current().cloned() {
            // The grasps are kept in the stone's frame: after a slip or a failed placement the
            // stone lies elsewhere, among other things, so each is checked against the map
            // where it lies now before the arm moves.
            let gripper = &self.excavator.machine.gripper;
            let opening =
                site.approach_opening(&index, gripper, g.aperture, &(pose * g.t_stone_grasp), &self.config.grasp);
            let Some(opening) = opening else {
                tracing::debug!(
                    stone = id.as_str(),
                    rank = grasps.next,
                    "grasp skipped: it collides where the stone lies now"
                );
                motion_error
                    .get_or_insert_with(|| "the grasp collides with the map where the stone lies now".to_string());
                grasps.next += 1;
                continue;
            };
            let attempt = |outcome| Attempt {
                stone: id.clone(),
                kind: grasps.kind,
                rank: grasps.next,
                costs: grasps.normalized(&g),
                outcome,
            };
            match self.excavator.pick(&pose, &g.t_stone_grasp, g.aperture, opening, stone.mass(), &hm, c) {
                Ok((held, time)) => {
                    lock(&self.tally).machine_time.grasp += time;
                    self.scene().apply(Update::Picked(id.clone()));
                    lock(&self.tally).open(attempt(AttemptOutcome::Held));
                    *lock(&self.last_held) = Some((id.clone(), held.clone()));
                    *lock(&self.held) = Some((id.clone(), held, grasps));
                    return Ok(());
                }
                Err(e) if e.interrupted() => return Err(e.to_string()),
                Err(e @ ActError::Motion(_)) => {
                    // Nothing moved: try the next grasp.
                    tracing::debug!(stone = id.as_str(), rank = grasps.next, "grasp skipped: {e}");
                    motion_error.get_or_insert(e.to_string());
                    grasps.next += 1;
                }
                Err(e) => {
                    // The jaws closed on nothing or lost the stone: it may have moved.
                    lock(&self.tally).open(attempt(AttemptOutcome::NotHeld));
                    self.scene().apply(Update::SetDown(id.clone(), Some(Point::from(pose.translation.vector))));
                    let _ = self.excavator.release_wide_and_retreat(c);
                    return Err(e.to_string());
                }
            }
        }
        Err(format!("{NO_GRASP_LEFT} ({})", motion_error.unwrap_or_else(|| "none planned".into())))
    }

    /// Whether a stone is in the jaws and still held as it was closed on.
    pub fn holding(&self) -> bool {
        lock(&self.held).as_ref().is_some_and(|(_, h, _)| self.excavator.holding(h, self.config.slip_distance))
    }

    /// Whether the held stone slipped (load below half the expected, or the stone moved by
    /// more than the slip distance relative to the jaws): what was seen, when it did. A slip
    /// is recorded once.
    pub fn detect_slip(&self) -> Option<String> {
        let h = lock(&self.held).as_ref().map(|h| (h.1.expected_load, h.1.closed_opening))?;
        if self.holding() {
            return None;
        }
        let g = self.excavator.client.gripper();
        tracing::info!(?g, ?h, "slip detected");
        lock(&self.tally).mark_slip();
        let seen = g.map_or_else(String::new, |g| {
            format!(
                ": the load {:.1} kN of the {:.1} kN expected, the jaws {:+.0} mm from where they closed",
                g.load / 1e3,
                h.0 / 1e3,
                (g.opening - h.1) * 1e3
            )
        });
        Some(format!("the stone slipped in the jaws{seen}"))
    }

    /// Refines how the held stone sits in the jaws: holds it before the cabin LiDARs and
    /// registers its model to their scan. Keeps the belief when the scan says too little.
    pub fn in_hand_refine(&self, c: Cancelled<'_>) -> Result<(), String> {
        let Some((id, held, grasps)) = lock(&self.held).clone() else { return Err("nothing is held".into()) };
        let stone = self.scene().stone(&id).cloned().ok_or("stone not in the catalog")?;
        let hm = self.scene().height_map();
        // A flip's stone is looked at where the arm is turned now, over the flipping zone:
        // at the configured view, towards the wall, a flipped stone knocked a placed one.
        let turn = match grasps.kind {
            AttemptKind::Flip => self.excavator.joints().ok().and_then(|q| q.0.first().copied()),
            _ => None,
        };
        let view = self.refine_view(&held, &stone, &hm, turn);
        let time = self.excavator.move_joints(&view, &hm, held.carry(&stone), c).map_err(act)?;
        lock(&self.tally).machine_time.refine += time;
        let ex = &self.excavator;
        let mut scan = cairn_drivers::cloud::PointCloud::default();
        for l in ["cabin_left", "cabin_right"] {
            ex.client.acknowledge(ex.now() + 0.2);
            if let Ok((cloud, _, _)) = ex.client.scan(l, std::time::Duration::from_secs(20)) {
                scan.extend(&cloud);
            }
        }
        let q = ex.joints().map_err(act)?;
        let kin = ex.motion.kinematics();
        let t_world_tcp = ex.motion.tcp(&q).map_err(|e| e.to_string())?;
        let t_world_gripper = kin.link_pose(&q, &ex.machine.gripper.link.value).map_err(|e| e.to_string())?;
        let jaw = ex.jaw_angle();
        // The jaws as they move in the simulator and as the planner models them (parallel
        // plates at the opening), 5 cm grown: the self-filter knows HEAP's pivoting jaws,
        // which leave the plates' points in the scan (41 % of seed 3's first in-hand scan,
        // whose fit then stayed under the bar and the stone was set 15 cm off its seat).
        let opening = ex.client.gripper().map_or(0.0, |g| g.opening);
        let plates = crate::grasp::gripper::GripperModel::new(
            &ex.machine.gripper,
            opening.clamp(0.0, ex.machine.gripper.max_aperture.value),
        )
        .map(|m| {
            [m.parts[1], m.parts[2]].map(|b| crate::grasp::gripper::GripperBox { half: b.half.add_scalar(0.05), ..b })
        })
        .ok();
        let on_plates = |p: &Point| {
            let local = t_world_tcp.inverse_transform_point(p);
            plates.as_ref().is_some_and(|ps| ps.iter().any(|b| b.contains(&local)))
        };
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
        let Some(model) = Model::new(cairn_drivers::mesh::sample::sample_surface(stone.mesh(), 6000, &mut rng)) else {
            self.refined_in_hand(None);
            return Ok(());
        };
        let params = IcpParams { max_iterations: 30, ..IcpParams::default() };
        let r = stone.bounding_radius() + 0.15;
        // The stone's model registered to the scan points near where `t_tcp_stone` puts it:
        // the refined `T_tcp_stone` when the fit holds (fitness 0.6 and more).
        let fit = |t_tcp_stone: &Pose| -> Option<Pose> {
            let believed = t_world_tcp * t_tcp_stone;
            let near = scan.filtered(|_, p| (p - Point::from(believed.translation.vector)).norm() < r && !on_plates(p));
            let t_gripper_stone = t_world_gripper.inverse() * believed;
            let refined = (near.len() >= 100)
                .then(|| {
                    refine_in_hand(
                        &near,
                        &t_world_gripper,
                        &t_gripper_stone,
                        jaw,
                        &model.cloud,
                        &model.index,
                        &ex.filter,
                        &params,
                    )
                })
                .transpose();
            let fitness = refined.as_ref().ok().and_then(|r| r.as_ref()).map(|r| r.icp.fitness);
            tracing::debug!(stone = id.as_str(), points = near.len(), fitness, "in-hand scan");
            let r = refined.ok().flatten().filter(|r| r.icp.fitness >= 0.6)?;
            Some(t_world_tcp.inverse() * t_world_gripper * r.t_gripper_stone)
        };
        let Some(first) = fit(&held.t_tcp_stone) else {
            self.refined_in_hand(None);
            return Ok(());
        };
        let moved = (first.translation.vector - held.t_tcp_stone.translation.vector).norm();
        tracing::debug!(stone = id.as_str(), moved, "in-hand refinement");
        // A small correction is taken. A large one (over 0.3 m: the stone was picked where it
        // was not believed to lie) was fitted to the points cropped around the wrong belief, so
        // it is fitted again from where it landed and taken only if that fit agrees within
        // 3 cm and 3° (seed 1's b010 sat 0.41 m off in the jaws; the fit found it, was refused
        // as implausible, and the stone was set down 0.65 m from its seat against a neighbour).
        let refined = if moved < 0.3 {
            Some(first)
        } else {
            fit(&first).filter(|again| {
                let (d, a) = (
                    (again.translation.vector - first.translation.vector).norm(),
                    again.rotation.angle_to(&first.rotation),
                );
                tracing::debug!(stone = id.as_str(), moved = d, turned = a.to_degrees(), "in-hand refinement, again");
                d < 0.03 && a < 3f64.to_radians()
            })
        };
        self.refined_in_hand(refined);
        Ok(())
    }

    /// After the in-hand refinement: how the stone sits in the jaws, when it was measured; from
    /// here a slip is the stone moving from there (from where it was closed on, when the
    /// scan said too little).
    fn refined_in_hand(&self, t_tcp_stone: Option<Pose>) {
        if let Some(h) = lock(&self.held).as_mut() {
            if let Some(t) = t_tcp_stone {
                h.1.t_tcp_stone = t;
                h.1.closed_opening = self.excavator.client.gripper().map_or(h.1.closed_opening, |g| g.opening);
            }
            h.1.refined = true;
        }
    }

    /// The view the held stone is refined at: the configured one (turned to `turn` when
    /// given), or where the stone would
    /// meet what the map holds there, the same turned by 0.35 or 0.7 rad either way (the cabin
    /// LiDARs turn with it), or with the boom raised: the first where the stone's lowest point
    /// clears the map under it by 0.15 m. A stone that slipped at the view is set down right
    /// there, and every later stone pressed on it (seed 3: the map 0.8 m high where the held
    /// stones reached down to 0.56 m), its load fell to nothing, and it was set down too.
    fn refine_view(&self, held: &Held, stone: &Stone, hm: &HeightMap, turn: Option<f64>) -> JointState {
        let mut base = self.config.refine_view.clone();
        if let Some(t) = turn {
            base.0[0] = t;
        }
        let base = &base;
        let clear = |q: &JointState| {
            self.excavator.motion.tcp(q).is_ok_and(|t| {
                let at = t * held.t_tcp_stone;
                let low = stone.lowest_at(&at);
                low > hm.top(at.translation.x, at.translation.y, stone.bounding_radius()) + 0.15
            })
        };
        let turned = [0.0, 0.35, -0.35, 0.7, -0.7].into_iter().map(|d| {
            let mut q = base.clone();
            q.0[0] += d;
            q
        });
        let raised = [0.15, 0.3].into_iter().map(|d| {
            let mut q = base.clone();
            q.0[1] -= d; // boom up
            q
        });
        turned.chain(raised).find(|q| clear(q)).unwrap_or_else(|| base.clone())
    }

    /// Carries the held stone to the pre-place pose of its grasps' target. A placement whose
    /// motion cannot be planned is an out-of-wall placement: the stone is set down and the
    /// reason returned.
    pub fn carry(&self, c: Cancelled<'_>) -> Result<(), String> {
        let Some((id, held, grasps)) = lock(&self.held).clone() else { return Err("nothing is held".into()) };
        let stone = self.scene().stone(&id).cloned().ok_or("stone not in the catalog")?;
        let out_of_wall = |why: String| {
            lock(&self.tally).close(AttemptOutcome::OutOfWall);
            self.set_down(&id, &held, &stone, c)?;
            Err(format!("placement not executed ({why}); the stone was set down"))
        };
        // A flip drops the stone from where the jaws clear the zone's ground, and its grasp
        // may hold the stone with a jaw below it there: the floor is the ground. Elsewhere it
        // is the stone's own bottom at the seat (all 9 flips set down over seeds 1–12 failed
        // on the seat's rule before, their jaws as planned in the air at the release).
        let (floor, at) = match grasps.kind {
            AttemptKind::Flip => (Some(self.scene().ground), "into the ground at the release"),
            _ => (None, "below it at its seat and meet what it rests on first"),
        };
        if let Some(depth) = self.jaws_under_seat(&held, &grasps.target, &stone, floor) {
            return out_of_wall(format!("as the stone sits in the jaws, they would reach {:.0} mm {at}", depth * 1e3));
        }
        if grasps.kind == AttemptKind::Placement && self.jaws_meet_neighbours(&id, &held, &grasps.target) {
            return out_of_wall(
                "as the stone sits in the jaws, a jaw would meet a neighbour on the way into its slot".into(),
            );
        }
        let hm = self.scene().height_map();
        match self.excavator.carry_to_pre_place(&held, &grasps.target, grasps.placement, &hm, held.carry(&stone), c) {
            Ok(time) => {
                lock(&self.tally).machine_time.place += time;
                Ok(())
            }
            Err(e) if e.interrupted() => Err(e.to_string()),
            Err(e) => out_of_wall(e.to_string()),
        }
    }

    /// How far below `floor` (the stone's bottom at `target` when `None`) the jaws would
    /// reach, as the stone sits in them now, past [`JAW_DEPTH_ALLOWED`] (m); `None` when they
    /// stay above that. The grasp was checked as planned; an in-hand refinement that finds the
    /// stone elsewhere in the jaws moves the jaws at the seat with it (seed 2: found 22 cm from
    /// its plan in the jaws, a stone set down with a jaw on the ground beside it hung off its
    /// seat, and toppled when let go).
    fn jaws_under_seat(
        &self,
        held: &Held,
        target: &Pose,
        stone: &cairn_drivers::stone::Stone,
        floor: Option<f64>,
    ) -> Option<f64> {
        let g = &self.excavator.machine.gripper;
        let opening = self.excavator.client.gripper().map_or(held.closed_opening, |s| s.opening);
        let jaws = crate::grasp::gripper::GripperModel::new(g, opening.clamp(0.0, g.max_aperture.value)).ok()?;
        let floor = floor.unwrap_or_else(|| stone.lowest_at(target));
        jaws_below(&jaws, &held.t_tcp_stone, target, floor)
    }

    /// Whether the gripper, as the stone sits in the jaws now, meets a placed stone or the map
    /// on its way into the stone's desired pose, with a third of the plan's margin
    /// ([`crate::grasp::plan::WayIn`]): the plan left the full margin with the stone where it
    /// planned it; this is what is left of it once the in-hand refinement has found the
    /// stone, and the error of that fit and of the neighbours' poses is about a centimetre.
    fn jaws_meet_neighbours(&self, id: &StoneId, held: &Held, target: &Pose) -> bool {
        let p = &self.config.grasp;
        let Some(way) = p.way_in else { return false };
        let way = crate::grasp::plan::WayIn { margin: way.margin / 3.0, ..way };
        let Ok((_, mut case)) = self.case(id) else { return false };
        case.place = *target;
        let g = &self.excavator.machine.gripper;
        let Ok(m) = crate::grasp::gripper::GripperModel::with_jaws(
            g,
            held.planned_opening.clamp(0.0, g.max_aperture.value),
            p.detect.jaws,
        ) else {
            return false;
        };
        let blocked = case.way_in_blocked(&m, &held.t_tcp_stone.inverse(), &way, p).unwrap_or(false);
        if blocked {
            tracing::debug!(stone = id.as_str(), "the jaws as the stone sits in them meet a neighbour on the way in");
        }
        blocked
    }

    /// From the pre-place pose: sets the held stone into its target and releases it.
    pub fn place(&self, c: Cancelled<'_>) -> Result<(), String> {
        let Some((id, held, grasps)) = lock(&self.held).clone() else { return Err("nothing is held".into()) };
        let set = match grasps.kind {
            AttemptKind::Flip => self.excavator.release_in_air(&held, &grasps.target, c),
            _ => self.excavator.set_in_place(&held, &grasps.target, c),
        };
        match set {
            Ok(time) => {
                lock(&self.tally).machine_time.place += time;
                *lock(&self.held) = None;
                let mut scene = self.scene();
                let (outcome, update) = match grasps.kind {
                    AttemptKind::Placement => (AttemptOutcome::Released, Update::Placed(id.clone(), grasps.target)),
                    // Let go in the air, it falls and turns its own way: only where it went
                    // down is known, and the scan that follows identifies it there afresh.
                    // Believed at its release pose instead, it was localized from there 0.14 to
                    // 0.8 m or 165° to 175° off in 6 of the 8 flips of two 12-seed runs, and
                    // none of those stones was placed.
                    AttemptKind::Flip => (
                        AttemptOutcome::Moved,
                        Update::SetDown(id.clone(), Some(Point::from(grasps.target.translation.vector))),
                    ),
                    _ => (AttemptOutcome::Moved, Update::Localized(id.clone(), grasps.target, 0.0)),
                };
                lock(&self.tally).close(outcome);
                scene.apply(update);
                Ok(())
            }
            Err(e) if e.interrupted() => Err(e.to_string()),
            Err(ActError::LetGo(why)) => {
                // Let go where it caught, beside its place: found afresh by the next scan.
                lock(&self.tally).close(AttemptOutcome::OutOfWall);
                *lock(&self.held) = None;
                self.scene().apply(Update::SetDown(id, Some(Point::from(grasps.target.translation.vector))));
                Err(format!("set-down not executed ({why})"))
            }
            Err(e) => {
                let stone = self.scene().stone(&id).cloned().ok_or("stone not in the catalog")?;
                lock(&self.tally).close(AttemptOutcome::OutOfWall);
                self.set_down(&id, &held, &stone, c)?;
                Err(format!("set-down not executed ({e}); the stone was set down elsewhere"))
            }
        }
    }

    /// Sets the held stone down beside the machine (where it can be grasped again).
    fn set_down(
        &self,
        id: &StoneId,
        held: &Held,
        stone: &cairn_drivers::stone::Stone,
        c: Cancelled<'_>,
    ) -> Result<(), String> {
        let hm = self.scene().height_map();
        let spot = self
            .config
            .set_down_spots
            .iter()
            .find(|s| hm.top(s[0], s[1], stone.bounding_radius() + 0.3) < self.scene().ground + 0.1)
            .copied();
        let ground = self.scene().ground;
        let ex = &self.excavator;
        let mut time = 0.0;
        if let Some([x, y]) = spot {
            // Over the spot, the stone's lowest point a little above the ground.
            let t_world_tcp = ex.motion.tcp(&ex.joints().map_err(act)?).map_err(|e| e.to_string())?;
            let lowest = lowest(stone, held, &t_world_tcp.rotation);
            let target =
                Pose::from_parts(nalgebra::Translation3::new(x, y, ground - lowest + 0.05), t_world_tcp.rotation);
            let q0 = ex.joints().map_err(act)?;
            if let Ok(traj) = ex.motion.via(&q0, &target, Some(-Vector::z()), &hm, held.carry(stone), false) {
                match ex.follow(&traj, c) {
                    Ok(t) => time += t,
                    // Refused under an overload: `set_down` lets it go where it is.
                    Err(e) if ex.refused_for_overload(&e) => {}
                    Err(e) => return Err(act(e)),
                }
            }
        }
        let tcp = ex.motion.tcp(&ex.joints().map_err(act)?).map_err(|e| e.to_string())?;
        let lowest = lowest(stone, held, &tcp.rotation);
        // Where it goes down: straight below the tool (set_down lowers vertically).
        let at = self.held_stone_centre(held).ok();
        time += ex.set_down(-lowest, ground, c).map_err(act)?;
        lock(&self.tally).machine_time.recover += time;
        *lock(&self.held) = None;
        self.scene().apply(Update::SetDown(id.clone(), at));
        Ok(())
    }

    /// Checks a placement: scans, localizes the stone near its desired pose, and accepts it
    /// when within the tolerances (the scene model then holds it as placed); out of tolerance
    /// but still in the wall, it is left there and given up with its error (Ok: nothing more
    /// is done with it); else the stone is loose again where it was found.
    pub fn is_placed(&self, id: &StoneId, c: Cancelled<'_>) -> Result<(), String> {
        self.scan(c)?;
        let mut scene = self.scene();
        let k = scene.plan_index(id).ok_or("not in the plan")?;
        let desired = scene.plan.stones[k].t_world_stone();
        // Locate as a loose stone starting from the desired pose.
        scene.apply(Update::Localized(id.clone(), desired, 0.0));
        let found = scene.locate(id, None);
        let (pose, fit) = match found {
            Ok(f) => f,
            Err(e) => {
                scene.apply(Update::SetDown(id.clone(), Some(Point::from(desired.translation.vector))));
                lock(&self.tally).misplaced(id);
                return Err(format!("the placed stone was not found: {e}"));
            }
        };
        let d = (pose.translation.vector - desired.translation.vector).norm();
        let a = pose.rotation.angle_to(&desired.rotation);
        lock(&self.tally).record_placement(id, d, a);
        let off = format!("{:.0} mm and {:.1}° from its desired pose", d * 1e3, a.to_degrees());
        tracing::debug!(
            stone = id.as_str(),
            found = ?xyz_rpy_degrees(&pose),
            desired = ?xyz_rpy_degrees(&desired),
            "placement check"
        );
        if d <= self.config.place_distance && a <= self.config.place_angle {
            scene.apply(Update::Placed(id.clone(), pose));
            Ok(())
        } else if (pose.translation.vector - desired.translation.vector).xy().norm() <= self.config.leave_within {
            // In the wall, out of tolerance: picking it out again swept its neighbours off the
            // wall (the jaws open wider than the grasp and come down between them). It stays as
            // part of the wall as built — the next stones settle on it — and is given up.
            let why = format!("left in the wall {off} (re-picking it there would disturb its neighbours)");
            tracing::warn!(stone = id.as_str(), "{why}");
            scene.apply(Update::Placed(id.clone(), pose));
            scene.apply(Update::Failed(id.clone(), why));
            lock(&self.tally).misplaced(id);
            Ok(())
        } else {
            scene.apply(Update::Localized(id.clone(), pose, fit));
            lock(&self.tally).misplaced(id);
            Err(format!("placed {off}"))
        }
    }

    /// After a slip: lowers the stone to the ground (one the jaws still bear, on a spot beside
    /// the machine), opens, backs off; the stone must then be localized again (its old belief
    /// is dropped).
    pub fn relocalize_after_slip(&self, c: Cancelled<'_>) -> Result<(), String> {
        let held = lock(&self.held).clone();
        if let Some((id, h, _)) = held {
            let stone = self.scene().stone(&id).cloned().ok_or("stone not in the catalog")?;
            let ex = &self.excavator;
            // Still borne by the jaws (it moved in them, as the opening showed): set down on a
            // spot beside the machine, not below the tool. A slip seen on the way into the
            // wall set its stone down against the wall, where its next grasp knocked a placed
            // stone 13 cm off its seat (seed 12).
            if ex.client.gripper().is_some_and(|g| ex.bears(&h, g.load)) {
                tracing::info!(stone = id.as_str(), "slipped but still held: set down on a spot beside the machine");
                return self.set_down(&id, &h, &stone, c);
            }
            let tcp = ex.motion.tcp(&ex.joints().map_err(act)?).map_err(|e| e.to_string())?;
            let lowest = lowest(&stone, &h, &tcp.rotation);
            let ground = self.scene().ground;
            let at = self.held_stone_centre(&h).ok();
            let time = ex.let_go_after_slip(&h, -lowest, ground, c).map_err(act)?;
            lock(&self.tally).machine_time.recover += time;
            *lock(&self.held) = None;
            self.scene().apply(Update::SetDown(id, at));
        }
        Ok(())
    }

    /// The held stone and where it is believed to be now (the tool's pose and the grasp, as
    /// last refined); `None` when nothing is held.
    pub fn held_pose(&self) -> Option<(StoneId, Pose)> {
        let (id, held, _) = lock(&self.held).clone()?;
        let ex = &self.excavator;
        let tcp = ex.motion.tcp(&ex.joints().ok()?).ok()?;
        Some((id, tcp * held.t_tcp_stone))
    }

    /// Where the held stone's centre is believed to be now (under the tool, by the grasp).
    fn held_stone_centre(&self, held: &Held) -> Result<Point, String> {
        let ex = &self.excavator;
        let tcp = ex.motion.tcp(&ex.joints().map_err(act)?).map_err(|e| e.to_string())?;
        Ok(Point::from((tcp * held.t_tcp_stone).translation.vector))
    }

    /// Moves the arm to the carry pose high above the site (after a skill left it low).
    pub fn park(&self, c: Cancelled<'_>) -> Result<(), String> {
        let hm = self.scene().height_map();
        let carry = match lock(&self.held).as_ref() {
            Some((id, h, _)) => self.scene().stone(id).map_or(Load::EMPTY, |s| h.carry(s)),
            None => Load::EMPTY,
        };
        let t = self.excavator.move_joints(&cairn_drivers::sim::carry_pose(), &hm, carry, c).map_err(act)?;
        lock(&self.tally).machine_time.recover += t;
        Ok(())
    }

    /// Carries the stone to the flipping zone by the plan's zone grasps and sets it down there.
    pub fn move_to_flipping_zone(&self, r: &Reorientation, c: Cancelled<'_>) -> Result<(), String> {
        let Some(grasps) = self.zone_grasps(r) else {
            tracing::debug!(stone = r.stone.as_str(), "it lies in the flipping zone already");
            return Ok(());
        };
        // ExecuteGrasp goes down the ranked zone grasps itself while the arm cannot move to
        // one; any other failure (not held: the stone is then localized afresh) ends the move.
        self.execute_grasp(&grasps, c)?;
        self.carry(c)?;
        self.place(c)
    }

    /// In the flipping zone: localizes the stone, grasps it by the flip grasp, lifts, turns
    /// and releases it at the plan's release pose (nothing to do when the plan needs no flip).
    pub fn reorient(&self, r: &Reorientation, c: Cancelled<'_>) -> Result<(), String> {
        self.scan(c)?;
        self.localize(&r.stone)?;
        match self.flip_grasps(r) {
            Some(mut g) => {
                // Set down off the planned zone pose (the carry's release lets it settle its
                // own way), the planned flip grasp may not fit: plan it for where it lies.
                // The stone where it lies (localized just now), and what lies around it there.
                let case = self.case(&r.stone).map(|(_, case)| case);
                let pose = case.as_ref().ok().map(|case| case.pick);
                let m = &self.excavator.machine;
                // Planned again where the stone lies: towards the plan's release orientation,
                // else afresh (a release the stone can be flipped into from there). A flip
                // grasp is planned on the zone's flat ground; the map says what else is there
                // (a stone given up earlier, a neighbour the carry set it against).
                let replan = |g: &mut Grasps| {
                    let case = match &case {
                        Ok(case) => case,
                        Err(e) => {
                            tracing::info!(stone = r.stone.as_str(), "flip grasp not planned again: {e}");
                            return false;
                        }
                    };
                    let p = &self.config.reorient;
                    let clear = case.pick_clearance(&m.gripper, &self.config.grasp);
                    let why = match replan_flip(&case.stone, &case.pick, &r.plan, m, p, &clear) {
                        Ok((f, release)) => {
                            tracing::info!(stone = r.stone.as_str(), "flip grasp planned again where the stone lies");
                            *g = flip_grasps_of(r, &f, release);
                            return true;
                        }
                        Err(e) => e,
                    };
                    let afresh = plan_flip_from(case, m, p)
                        .map_err(|e| e.to_string())
                        .and_then(|plan| Ok((plan.flip.ok_or("no flip from where it lies")?, plan.release)));
                    match afresh {
                        Ok((f, release)) => {
                            tracing::info!(
                                stone = r.stone.as_str(),
                                "flip planned afresh where the stone lies ({why})"
                            );
                            *g = flip_grasps_of(r, &f, release);
                            true
                        }
                        Err(e) => {
                            tracing::info!(
                                stone = r.stone.as_str(),
                                "flip grasp not planned again: {why}; afresh: {e}"
                            );
                            false
                        }
                    }
                };
                let off = pose.is_some_and(|pose| {
                    (pose.translation.vector - r.plan.zone.translation.vector).norm() > 0.02
                        || pose.rotation.angle_to(&r.plan.zone.rotation) > 3f64.to_radians()
                });
                let replanned = off.then(|| replan(&mut g));
                // Within a few centimetres of the zone pose the planned flip grasp is kept,
                // unless the map there now blocks it (seed 3: its one grasp collided, and the
                // stone was given up in the zone).
                if let Err(e) = self.execute_grasp(&g, c) {
                    if replanned.is_some() || !e.starts_with(NO_GRASP_LEFT) || !replan(&mut g) {
                        return Err(e);
                    }
                    self.execute_grasp(&g, c)?;
                }
                // Where the stone sits in the jaws (closing on it moves it: 10–15 cm in builds),
                // so that it reaches the release as planned. Flown in the simulator's world and
                // let go with the jaws opened at once, 5 flips of 10 landed within 10 cm and
                // 10° of their intermediate pose with the tool turned for where the stone sat,
                // none with the tool as planned.
                self.in_hand_refine(c)?;
                self.carry(c)?;
                self.place(c)
            }
            None => Ok(()),
        }
    }

    /// Whether the driver is there (its liveliness token).
    pub fn driver_alive(&self) -> bool {
        self.excavator.client.driver_alive()
    }

    /// Waits up to `timeout` for the driver to come back (restarted, perhaps from a snapshot).
    pub fn wait_for_driver(&self, timeout: std::time::Duration, c: Cancelled<'_>) -> Result<(), String> {
        let deadline = Instant::now() + timeout;
        loop {
            if c() {
                return Err("halted".into());
            }
            let left = deadline.saturating_duration_since(Instant::now());
            match self.excavator.client.wait_for_driver(left.min(std::time::Duration::from_secs(1))) {
                Ok(_) => return Ok(()),
                Err(e) if left.is_zero() => return Err(format!("the driver did not come back: {e}")),
                Err(_) => {}
            }
        }
    }

    /// After the driver came back — restarted, perhaps from a snapshot some seconds older than
    /// what the skills saw — finds out how the site is now: whatever the jaws hold is set down
    /// beside the machine, the arm parks, the site is scanned, and every stone believed
    /// somewhere is looked for there. A placed stone not found where it was placed is pending
    /// again (its release is counted as halted, not placed); a loose stone not found where it
    /// was believed is identified afresh.
    pub fn recover(&self, c: Cancelled<'_>) -> Result<(), String> {
        let ex = &self.excavator;
        lock(&self.tally).restarts += 1;
        lock(&self.tally).close(AttemptOutcome::Halted);
        let believed_held = lock(&self.held).take();
        let in_jaws =
            believed_held.as_ref().map(|(id, h, _)| (id.clone(), h.clone())).or_else(|| lock(&self.last_held).clone());
        let load = ex.client.gripper().map_or(0.0, |g| g.load);
        match in_jaws {
            Some((id, held)) if load > 0.25 * held.expected_load => {
                tracing::info!(stone = id.as_str(), load, "after the restart the jaws hold a stone: setting it down");
                if matches!(self.scene().stones.get(&id), Some(Whereabouts::Placed { .. })) {
                    lock(&self.tally).undone(&id);
                }
                let stone = self.scene().stone(&id).cloned().ok_or("stone not in the catalog")?;
                self.set_down(&id, &held, &stone, c)?;
            }
            _ => {
                if let Some((id, _, _)) = believed_held {
                    // Not in the jaws: it is where it was picked from, or near it.
                    let near = self.scene().near.get(&id).copied();
                    self.scene().apply(Update::SetDown(id, near));
                }
                // Open jaws clear the next approach.
                ex.open(ex.machine.gripper.max_aperture.value, c).map_err(act)?;
            }
        }
        self.park(c)?;
        self.scan(c)?;
        let mut scene = self.scene();
        let believed: Vec<(StoneId, Whereabouts)> = scene.stones.iter().map(|(i, w)| (i.clone(), w.clone())).collect();
        for (id, w) in believed {
            match w {
                Whereabouts::Placed { pose } => {
                    scene.apply(Update::Localized(id.clone(), pose, 0.0));
                    let here = scene.locate(&id, None).ok().filter(|(p, _)| {
                        (p.translation.vector - pose.translation.vector).norm() <= self.config.place_distance
                            && p.rotation.angle_to(&pose.rotation) <= self.config.place_angle
                    });
                    match here {
                        Some((p, _)) => scene.apply(Update::Placed(id, p)),
                        None => {
                            tracing::warn!(
                                stone = id.as_str(),
                                "after the restart the stone is not where it was placed"
                            );
                            lock(&self.tally).undone(&id);
                            let near = scene.near.get(&id).copied();
                            scene.apply(Update::SetDown(id, near));
                        }
                    }
                }
                Whereabouts::Loose { .. } => match scene.locate(&id, None) {
                    Ok((p, fit)) => scene.apply(Update::Localized(id, p, fit)),
                    Err(e) => {
                        tracing::info!(stone = id.as_str(), "after the restart the stone is not where it was: {e}");
                        scene.apply(Update::SetDown(id, None));
                    }
                },
                Whereabouts::Held => {}
            }
        }
        Ok(())
    }

    /// Stops the machine (a node was halted).
    pub fn stop(&self) {
        self.excavator.stop();
    }
}

/// Flip grasp `f` as the list ExecuteGrasp goes down, the stone released at `release`.
fn flip_grasps_of(r: &Reorientation, f: &FlipGrasp, release: Pose) -> Grasps {
    let g = PlannedGrasp {
        t_stone_grasp: f.t_stone_grasp,
        aperture: f.aperture,
        approach_aperture: f.aperture,
        angle: f.angle,
        costs: r.plan.nominal.costs,
        tier: r.plan.nominal.tier,
        epsilon: Some(f.epsilon),
        probability: None,
    };
    let plan = GraspPlan { grasps: vec![g], ..r.plan.placement.clone() };
    Grasps {
        stone: r.stone.clone(),
        plan: Arc::new(plan),
        next: 0,
        target: release,
        placement: default_placement(),
        kind: AttemptKind::Flip,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grasp::gripper::GripperModel;
    use cairn_drivers::geometry::Rotation;
    use cairn_drivers::machine::MachineDescription;

    /// A 0.6 m cube held from the side, the approach horizontal, the TCP 0.15 m below its
    /// centre: the jaws (0.6 m wide) reach below its bottom.
    fn side_grasp() -> (GripperModel, Pose, cairn_drivers::stone::Stone) {
        let g = MachineDescription::heap().unwrap().gripper;
        let jaws = GripperModel::new(&g, 0.7).unwrap();
        let (stone, _) = cairn_drivers::stone::Stone::from_mesh(
            "c".parse().unwrap(),
            cairn_drivers::mesh::box_mesh([0.6; 3]),
            2700.0,
        )
        .unwrap();
        // Grasp frame: approach x along world x, closing y along world y.
        let t_stone_tcp = Pose::from_parts(nalgebra::Translation3::new(-0.2, 0.0, -0.15), Rotation::identity());
        (jaws, t_stone_tcp.inverse(), stone)
    }

    #[test]
    fn jaws_below_the_stone_are_refused_at_a_seat_and_allowed_at_a_raised_release() {
        let (jaws, t_tcp_stone, stone) = side_grasp();
        let on_ground = Pose::translation(0.0, 0.0, 0.3);
        let reach = stone.lowest_at(&on_ground) - jaws.lowest(&(on_ground * t_tcp_stone.inverse()));
        assert!(reach > JAW_DEPTH_ALLOWED, "the jaws reach {reach} m below the cube");
        // Set on the ground (a seat, or the floor of the zone at once): the jaws meet it.
        let depth = jaws_below(&jaws, &t_tcp_stone, &on_ground, stone.lowest_at(&on_ground)).unwrap();
        assert!((depth - (reach - JAW_DEPTH_ALLOWED)).abs() < 1e-9);
        // Dropped from high enough that the jaws clear the ground: a flip's release.
        let raised = Pose::translation(0.0, 0.0, reach) * on_ground;
        assert_eq!(jaws_below(&jaws, &t_tcp_stone, &raised, 0.0), None);
        // The seat's rule at that height would still refuse it (9 flips of seeds 1–12).
        assert!(jaws_below(&jaws, &t_tcp_stone, &raised, stone.lowest_at(&raised)).is_some());
    }
}
