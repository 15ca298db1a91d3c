//! Grasp planning as one function: the planning cloud at the desired pose, detection, force
//! closure, the way into the slot, collision at the pick pose, ranking. The result keeps every surviving grasp,
//! ranked, in the stone's frame (so that after a slip the next one can be re-checked at the
//! re-localized pose), with the counts and times per stage; or the reason nothing survived
//! (the trigger for reorientation).

use super::cells::PointCells;
use super::centre::{Surroundings, centred};
use super::closure::{ClosureParams, force_closure, ray_mesh};
use super::detect::{DetectError, DetectParams, Forbidden, Hypothesis, detect};
use super::gripper::{GripperBox, GripperModel, Jaws};
use super::image::ImageSource;
use super::learned::{GraspNet, LearnedError};
use super::rank::{Costs, RankParams, Tier, costs, rank};
use super::scene::{CloudError, CloudParams, PlanningCloud, planning_cloud};
use crate::kinematics::ArmIk;
use crate::parallel::par_chunks;
use crate::perception::index::PointIndex;
use cairn_drivers::geometry::{Point, Pose, Vector};
use cairn_drivers::machine::GripperDesc;
use cairn_drivers::stone::Stone;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Every setting of the planner.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanParams {
    /// The planning cloud.
    pub cloud: CloudParams,
    /// Detection.
    pub detect: DetectParams,
    /// Force closure.
    pub closure: ClosureParams,
    /// Ranking.
    pub rank: RankParams,
    /// Which force-closure test decides (analytic by default).
    pub classifier: Classifier,
    /// The arm's inverse kinematics: with it, grasps the arm cannot reach at the pick or at
    /// the desired pose are dropped (the tilt limit of ±0.70 rad rules out many).
    pub reach: Option<Arc<ArmIk>>,
    /// With `reach`, the pose this far back along the approach from a grasp at the pick must
    /// be reachable too, m: the arm comes down to it before it moves in (the motion's
    /// pre-distance). Far out, a tilted grasp the arm reaches can have its pre-pose out of
    /// reach: 30 of 43 grasps skipped at execution over ten builds were such, and a stone
    /// whose every grasp was so was given up where a reorientation could have taken it.
    pub pre_pose: f64,
    /// Least Ferrari–Canny epsilon a grasp must have (0.05): force closure with a margin. A
    /// grasp barely closed (epsilon near 0) holds in theory and drops in the simulator: on
    /// generated scenes, best grasps with epsilon 0.02–0.04 dropped their stones and those
    /// with 0.08–0.14 held.
    pub min_epsilon: f64,
    /// The jaws open this much wider than a grasp's opening for the approach at a pick, m
    /// ([`APPROACH_MARGIN`]); the pick check sweeps them so opened.
    pub approach_margin: f64,
    /// At a pick every part of the gripper stays this far above the ground plane, m (0.01):
    /// the ground beside a stone's foot is hidden from the scanners, so the map has no points
    /// there to stop a jaw, and jaw tips pressed into the ground cannot close.
    pub ground_clearance: f64,
    /// The way into the slot every grasp at the desired pose must be clear along (`None`: the
    /// desired pose alone is checked, as detection does).
    pub way_in: Option<WayIn>,
}

/// The way a held stone goes into its slot, as the set-down moves it: from the pre-place pose
/// along the placement direction to its place. Detection clears the gripper at the desired
/// pose itself, with nothing to spare beside the jaws; the stone arrives a centimetre or two
/// and a degree or two off its plan, and its neighbours are where they were localized, as
/// well. Over seeds 1–12, a jaw met a placed stone in 21 of 89 set-downs without this check
/// (12 placed stones were pushed out of place, 6 fell) and in 13 of 97 with it (8 and 4); a
/// 3 cm margin made it 8 of 83 but left 7 stones with no grasp at all, and placed 48 stones
/// where 1 cm placed 58.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WayIn {
    /// How far back from the desired pose against the placement direction, m: the
    /// pre-place pose's distance and the hover over the place (0.6 + 0.1).
    pub length: f64,
    /// How far every part of the gripper keeps from everything but the stone on the way, m.
    /// Points at the stone's own foot (within this of the constraint plane) do not count:
    /// the set-down stops where the stone meets its seat, before the jaws reach lower.
    pub margin: f64,
}

impl Default for WayIn {
    fn default() -> Self {
        WayIn { length: crate::motion::MotionParams::default().pre_distance + 0.1, margin: 0.01 }
    }
}

/// How much wider than a grasp's opening the jaws approach a stone, m: room for the error of
/// its localization.
pub const APPROACH_MARGIN: f64 = 0.15;

impl Default for PlanParams {
    fn default() -> Self {
        PlanParams {
            cloud: CloudParams::default(),
            detect: DetectParams::default(),
            closure: ClosureParams::default(),
            rank: RankParams::default(),
            classifier: Classifier::Analytic,
            reach: None,
            pre_pose: crate::motion::MotionParams::default().pre_distance,
            min_epsilon: 0.05,
            approach_margin: APPROACH_MARGIN,
            ground_clearance: 0.01,
            way_in: Some(WayIn::default()),
        }
    }
}

/// The force-closure test a plan uses.
#[derive(Debug, Clone, Default)]
pub enum Classifier {
    /// The analytic test on the mesh ([`super::closure`]): exact for the model, slower.
    #[default]
    Analytic,
    /// The learned classifier ([`super::learned`]), trained on the analytic test's labels:
    /// one batched ONNX Runtime call per plan.
    Learned(Arc<GraspNet>),
    /// The learned classifier as a sieve, then the analytic test on what passes it: exact
    /// verdicts on the survivors at a fraction of the analytic cost. Hypotheses with a
    /// probability below `sieve` are dropped unexamined.
    Cascade {
        /// The network.
        net: Arc<GraspNet>,
        /// Probability below which a hypothesis is not examined further (0.1 is a good value:
        /// far below the network's own threshold, so that the sieve loses few force-closed
        /// grasps).
        sieve: f32,
    },
}

impl PartialEq for Classifier {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Classifier::Analytic, Classifier::Analytic) => true,
            (Classifier::Learned(a), Classifier::Learned(b)) => Arc::ptr_eq(a, b),
            (Classifier::Cascade { net: a, sieve: x }, Classifier::Cascade { net: b, sieve: y }) => {
                Arc::ptr_eq(a, b) && x == y
            }
            _ => false,
        }
    }
}

/// The stone where it lies now.
#[derive(Debug, Clone, Copy)]
pub struct PickSite<'a> {
    /// `T_world_stone` at the pick location (localized).
    pub pose: Pose,
    /// The scan around it, without the stone's own points.
    pub obstacles: &'a [Point],
    /// The height of the ground plane there, when known.
    pub ground: Option<f64>,
}

impl PickSite<'_> {
    /// Whether the gripper `m` (opened as it approaches), coming in along its approach from
    /// `back` before `t_world_grasp`, touches an obstacle on the way or reaches within
    /// `clearance` of the ground at either end (the lowest point of a straight sweep is at one
    /// of its ends). `index` is the index of the obstacles.
    pub fn blocks(
        &self,
        index: &Option<PointIndex>,
        m: &GripperModel,
        t_world_grasp: &Pose,
        back: f64,
        clearance: f64,
    ) -> bool {
        self.too_low(m, t_world_grasp, back, clearance) || collides(index, self.obstacles, m, t_world_grasp, back)
    }

    /// Whether the gripper `m` reaches within `clearance` of the ground at either end of its
    /// sweep (the lowest point of a straight sweep is at one of its ends).
    fn too_low(&self, m: &GripperModel, t_world_grasp: &Pose, back: f64, clearance: f64) -> bool {
        let low = |pose: &Pose| self.ground.is_some_and(|z| m.lowest(pose) < z + clearance);
        low(t_world_grasp) || low(&(t_world_grasp * Pose::translation(-back, 0.0, 0.0)))
    }

    /// The widest opening, from `aperture` plus the approach margin down to `aperture` itself
    /// (in thirds of the margin), at which the gripper can approach `t_world_grasp` here clear
    /// of everything: room for the stone's localization error where there is room (the
    /// wider jaws of a tilted grasp reach lower, towards the ground); `None` when even the
    /// grasp's own opening is blocked.
    pub fn approach_opening(
        &self,
        index: &Option<PointIndex>,
        g: &GripperDesc,
        aperture: f64,
        t_world_grasp: &Pose,
        p: &PlanParams,
    ) -> Option<f64> {
        let margin = p.approach_margin.max(0.0);
        let openings: Vec<(f64, GripperModel, f64)> = (0..=3)
            .rev()
            .filter_map(|k| {
                let opening = (aperture + margin * k as f64 / 3.0).min(g.max_aperture.value);
                let m = GripperModel::with_jaws(g, opening, p.detect.jaws).ok()?;
                let back = m.closing.x.1 + p.detect.stand_off;
                Some((opening, m, back))
            })
            .collect();
        // One neighbourhood query for every opening, made when the first one clear of the
        // ground needs it: a ball holding each one's sweep.
        let ball = || {
            let balls: Vec<(Point, f64)> =
                openings.iter().map(|(_, m, back)| sweep_ball(m, t_world_grasp, *back)).collect();
            let centre = balls.first().map_or(t_world_grasp * Point::origin(), |b| b.0);
            (centre, balls.iter().map(|(c, r)| (c - centre).norm() + r).fold(0.0, f64::max))
        };
        let mut near: Option<Vec<usize>> = None;
        for (opening, m, back) in &openings {
            if self.too_low(m, t_world_grasp, *back, p.ground_clearance) {
                continue;
            }
            let Some(index) = index else { return Some(*opening) };
            let near = near.get_or_insert_with(|| {
                let (centre, radius) = ball();
                index.within(&centre, radius)
            });
            if !collides_among(self.obstacles, near, m, t_world_grasp, *back) {
                return Some(*opening);
            }
        }
        None
    }
}

/// A planned grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedGrasp {
    /// `T_stone_grasp`: the TCP at the grasp in the stone's frame (x approach, y closing).
    pub t_stone_grasp: Pose,
    /// Opening, m.
    pub aperture: f64,
    /// The opening the jaws approach the stone with at the pick, m (at least `aperture`; as
    /// much wider as the pick site leaves room for).
    pub approach_aperture: f64,
    /// Jaw angle for it, rad.
    pub angle: f64,
    /// Its costs.
    pub costs: Costs,
    /// Where it left the ranking.
    pub tier: Tier,
    /// Ferrari–Canny epsilon, when the analytic test decided.
    pub epsilon: Option<f64>,
    /// The learned classifier's probability of force closure, when it decided.
    pub probability: Option<f64>,
}

/// Why no grasp survived.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoGrasp {
    /// Detection found no hypothesis.
    NoneDetected,
    /// None is force-closed (with the margin `min_epsilon`).
    NoneForceClosed,
    /// Every force-closed one collides at the pick pose.
    AllCollideAtPick,
    /// The arm reaches none of those free at the pick (at the pick or at the desired pose).
    NoneReachable,
    /// Every force-closed one meets something on its way into the slot ([`WayIn`]).
    NoneClearOnTheWayIn,
}

impl std::fmt::Display for NoGrasp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            NoGrasp::NoneDetected => "no grasp hypothesis fits the stone at its desired pose",
            NoGrasp::NoneForceClosed => "no hypothesis is force-closed",
            NoGrasp::AllCollideAtPick => "every force-closed grasp collides at the pick pose",
            NoGrasp::NoneReachable => {
                "the arm cannot reach any collision-free grasp at both the pick and the desired pose"
            }
            NoGrasp::NoneClearOnTheWayIn => "every force-closed grasp meets a neighbour on its way into the slot",
        })
    }
}

/// One stage's figures.
#[derive(Debug, Clone, PartialEq)]
pub struct StageReport {
    /// Stage name.
    pub name: &'static str,
    /// What came out of it.
    pub count: usize,
    /// How long it took.
    pub time: Duration,
}

/// The planner's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspPlan {
    /// Surviving grasps, best first.
    pub grasps: Vec<PlannedGrasp>,
    /// Why there are none, if there are none.
    pub none: Option<NoGrasp>,
    /// The placement direction used.
    pub placement: Vector,
    /// Counts and times per stage, in order.
    pub stages: Vec<StageReport>,
    /// Detection's own drop counts: start collides, foreign points, too few, beyond the plane.
    pub dropped: [usize; 4],
    /// Hypotheses removed after detection: `T_stone_grasp` and the stage that removed them.
    pub removed: Vec<(Pose, Removed)>,
}

/// The stage that removed a detected hypothesis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Removed {
    /// Not force-closed (with the margin).
    NotForceClosed,
    /// Collides at the pick pose.
    CollidesAtPick,
    /// The arm cannot reach it at the pick or at the desired pose.
    Unreachable,
    /// It meets something on its way into the slot.
    BlocksWayIn,
}

/// Why planning could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GraspError {
    /// The planning cloud.
    #[error(transparent)]
    Cloud(#[from] CloudError),
    /// Detection.
    #[error(transparent)]
    Detect(#[from] DetectError),
    /// The learned classifier.
    #[error(transparent)]
    Learned(#[from] LearnedError),
    /// The stone's mesh cannot be ray cast.
    #[error("the stone's mesh is unusable for contact search")]
    Mesh,
}

/// Plans grasps for `stone`, to be placed at `place` among `map` points and `neighbours`
/// (localized stones there), lying now at `pick`; `placement` is the wall plan's direction if
/// it gives one.
#[allow(clippy::too_many_arguments)] // the scene's parts, each once
pub fn plan_grasps(
    stone: &Stone,
    place: &Pose,
    map: &[Point],
    neighbours: &[(&Stone, Pose)],
    placement: Option<Vector>,
    pick: &PickSite<'_>,
    g: &GripperDesc,
    p: &PlanParams,
) -> Result<GraspPlan, GraspError> {
    Ok(AtPlace::plan(stone, place, map, neighbours, placement, g, p)?.from_pick(pick, g, p))
}

/// The half of a grasp plan that depends on the desired pose alone: the planning cloud,
/// detection and force closure there. One placement planned from several pick sites (the
/// reorientation planner asks the direct pick, the nominal grasps and every intermediate
/// pose it settles) shares it, so detection and force closure run once.
#[derive(Debug, Clone)]
pub struct AtPlace {
    /// The desired pose.
    place: Pose,
    /// The force-closed hypotheses (world frame, the stone at `place`) with their scores.
    closed: Vec<(Hypothesis, f64)>,
    /// The hypotheses the classifier did not pass or did not see (world frame).
    open: Vec<Hypothesis>,
    /// Why there are none, when there are none.
    none: Option<NoGrasp>,
    placement: Vector,
    com: Point,
    stages: Vec<StageReport>,
    dropped: [usize; 4],
    removed: Vec<(Pose, Removed)>,
    learned: bool,
}

impl AtPlace {
    /// The planning cloud, detection and force closure for `stone` at `place` (the scene's
    /// parts as [`plan_grasps`] takes them).
    pub fn plan(
        stone: &Stone,
        place: &Pose,
        map: &[Point],
        neighbours: &[(&Stone, Pose)],
        placement: Option<Vector>,
        g: &GripperDesc,
        p: &PlanParams,
    ) -> Result<AtPlace, GraspError> {
        Self::plan_held_at(stone, place, map, neighbours, placement, g, p, place)
    }

    /// [`AtPlace::plan`], where every plan made from this one (and from it [`AtPlace::moved`])
    /// needs its grasps reachable with the stone at `held`: the desired pose itself, or the
    /// pick for a plan that is moved from place to place. With `p.reach`, the classifier
    /// then runs only on the hypotheses the arm reaches there (a few microseconds each
    /// against the force-closure test's ray casts and hull): the ranked grasps are the same,
    /// only the stages that drop the others differ.
    #[allow(clippy::too_many_arguments)] // `plan`'s, and where the stone is held
    pub fn plan_held_at(
        stone: &Stone,
        place: &Pose,
        map: &[Point],
        neighbours: &[(&Stone, Pose)],
        placement: Option<Vector>,
        g: &GripperDesc,
        p: &PlanParams,
        held: &Pose,
    ) -> Result<AtPlace, GraspError> {
        let mut stages = Vec::new();
        let mut clock = Instant::now();
        let mut lap = |name: &'static str, count: usize, stages: &mut Vec<StageReport>| {
            stages.push(StageReport { name, count, time: clock.elapsed() });
            clock = Instant::now();
        };
        let cloud = planning_cloud(stone, place, map, neighbours, placement, &p.cloud)?;
        lap("planning cloud", cloud.target.len() + cloud.obstacles.len(), &mut stages);
        let d = detect(&cloud.target, &cloud.obstacles, Some(&cloud.forbidden), g, &p.detect)?;
        let dropped = [d.start_collides, d.foreign_points, d.too_few_points, d.beyond_plane];
        lap("hypotheses", d.kept.len(), &mut stages);
        let to_stone = place.inverse();
        let learned = matches!(p.classifier, Classifier::Learned(_));
        let mut at = AtPlace {
            place: *place,
            closed: Vec::new(),
            open: Vec::new(),
            none: None,
            placement: cloud.placement,
            com: cloud.com,
            stages: Vec::new(),
            dropped,
            removed: Vec::new(),
            learned,
        };
        if d.kept.is_empty() {
            at.none = Some(NoGrasp::NoneDetected);
            at.stages = stages;
            return Ok(at);
        }
        // Those the arm reaches with the stone held at `held`, first.
        let (kept, unreached): (Vec<Hypothesis>, Vec<Hypothesis>) = match &p.reach {
            None => (d.kept, Vec::new()),
            Some(ik) => {
                let to_held = held * to_stone;
                let reached: Vec<bool> = par_chunks(d.kept.len(), 64, |r| {
                    d.kept[r].iter().map(|h| ik.reachable(&(to_held * h.pose))).collect::<Vec<_>>()
                })
                .into_iter()
                .flatten()
                .collect();
                let (a, b): (Vec<_>, Vec<_>) = d.kept.into_iter().zip(reached).partition(|(_, ok)| *ok);
                let name = if held == place { "reachable at place" } else { "reachable at pick" };
                lap(name, a.len(), &mut stages);
                (a.into_iter().map(|(h, _)| h).collect(), b.into_iter().map(|(h, _)| h).collect())
            }
        };
        at.removed.extend(unreached.iter().map(|h| (to_stone * h.pose, Removed::Unreachable)));
        at.open = unreached;
        if kept.is_empty() {
            at.none = Some(NoGrasp::NoneReachable);
            at.stages = stages;
            return Ok(at);
        }
        let models = Models::for_hypotheses(&kept, g, p.detect.jaws);
        // Each hypothesis' score: positive when force-closed.
        let verdicts = match &p.classifier {
            Classifier::Analytic => analytic_verdicts(stone, place, &kept, &models, g, p)?,
            Classifier::Learned(net) => learned_probabilities(net, stone, &cloud, &kept, &models, g)?
                .into_iter()
                .map(|q| if q >= net.threshold { f64::from(q) } else { 0.0 })
                .collect(),
            Classifier::Cascade { net, sieve } => {
                let q = learned_probabilities(net, stone, &cloud, &kept, &models, g)?;
                let pass: Vec<Hypothesis> =
                    kept.iter().zip(&q).filter(|(_, q)| **q >= *sieve).map(|(h, _)| h.clone()).collect();
                let mut analytic = analytic_verdicts(stone, place, &pass, &models, g, p)?.into_iter();
                q.iter().map(|q| if *q >= *sieve { analytic.next().unwrap_or(0.0) } else { 0.0 }).collect()
            }
        };
        let (closed, open): (Vec<(Hypothesis, f64)>, Vec<_>) =
            kept.into_iter().zip(verdicts).partition(|(_, e)| *e > 0.0);
        at.removed.extend(open.iter().map(|(h, _)| (to_stone * h.pose, Removed::NotForceClosed)));
        at.open.extend(open.into_iter().map(|(h, _)| h));
        lap("force-closed", closed.len(), &mut stages);
        // Centred between the jaws, as they will close on the stone (the verdict stands).
        let obstacle_cells = PointCells::new(&cloud.obstacles);
        let closed = centre_all(closed, &cloud, obstacle_cells.as_ref(), &models, p.detect.clearance);
        lap("centred", closed.len(), &mut stages);
        if closed.is_empty() {
            at.none = Some(NoGrasp::NoneForceClosed);
        }
        let closed = match (&p.way_in, &obstacle_cells) {
            (Some(way), Some(cells)) if !closed.is_empty() => {
                let out = -cloud.placement;
                let blocked: Vec<bool> = par_chunks(closed.len(), 16, |r| {
                    closed[r]
                        .iter()
                        .map(|(h, _)| {
                            models.of(h).is_some_and(|m| {
                                blocked_on_the_way_in(
                                    &cloud.obstacles,
                                    cells,
                                    m,
                                    &h.pose,
                                    &out,
                                    way,
                                    Some(&cloud.forbidden),
                                )
                            })
                        })
                        .collect::<Vec<_>>()
                })
                .into_iter()
                .flatten()
                .collect();
                let (clear, blocked): (Vec<_>, Vec<_>) = closed.into_iter().zip(blocked).partition(|(_, b)| !*b);
                at.removed.extend(blocked.iter().map(|((h, _), _)| (to_stone * h.pose, Removed::BlocksWayIn)));
                at.open.extend(blocked.into_iter().map(|((h, _), _)| h));
                lap("clear on the way in", clear.len(), &mut stages);
                if clear.is_empty() {
                    at.none = Some(NoGrasp::NoneClearOnTheWayIn);
                }
                clear.into_iter().map(|(c, _)| c).collect()
            }
            _ => closed,
        };
        at.closed = closed;
        at.stages = stages;
        Ok(at)
    }

    /// The same plan with the stone at `to` instead: every hypothesis and the placement
    /// direction carried with it. Sound only where the scene is the same in the stone's frame
    /// at both poses — a stone on open flat ground turned about the vertical, as in the
    /// flipping zone, where the constraint plane crops the ground from the planning cloud and
    /// detection sees the stone alone.
    pub fn moved(&self, to: &Pose) -> AtPlace {
        let carry = to * self.place.inverse();
        AtPlace {
            place: *to,
            closed: self.closed.iter().map(|(h, e)| (Hypothesis { pose: carry * h.pose, ..h.clone() }, *e)).collect(),
            open: self.open.iter().map(|h| Hypothesis { pose: carry * h.pose, ..h.clone() }).collect(),
            placement: carry.rotation * self.placement,
            com: carry * self.com,
            none: self.none,
            stages: self.stages.clone(),
            dropped: self.dropped,
            removed: self.removed.clone(),
            learned: self.learned,
        }
    }

    /// The desired pose.
    pub fn place(&self) -> &Pose {
        &self.place
    }

    /// Every detected hypothesis, force-closed or not, in the stone's frame: `T_stone_grasp`
    /// and the opening.
    pub fn detected_in_stone(&self) -> Vec<(Pose, f64)> {
        let to_stone = self.place.inverse();
        self.closed.iter().map(|(h, _)| h).chain(&self.open).map(|h| (to_stone * h.pose, h.aperture)).collect()
    }

    /// The plan for the stone lying at `pick`: the force-closed hypotheses carried there and
    /// swept in along their approach, those the arm reaches (with `p.reach`) at both ends,
    /// ranked. The stages of [`AtPlace::plan`] lead its stage list with the times they took
    /// when they ran.
    pub fn from_pick(&self, pick: &PickSite<'_>, g: &GripperDesc, p: &PlanParams) -> GraspPlan {
        let mut stages = self.stages.clone();
        let mut clock = Instant::now();
        let mut lap = |name: &'static str, count: usize, stages: &mut Vec<StageReport>| {
            stages.push(StageReport { name, count, time: clock.elapsed() });
            clock = Instant::now();
        };
        let place = &self.place;
        let to_stone = place.inverse();
        let mut removed = self.removed.clone();
        let done = |none, grasps, stages, removed| GraspPlan {
            grasps,
            none,
            placement: self.placement,
            stages,
            dropped: self.dropped,
            removed,
        };
        if self.none.is_some() {
            return done(self.none, Vec::new(), stages, removed);
        }
        // Carried to the pick pose and swept in along the approach there; each free one
        // with the opening it approaches with.
        let carry = pick.pose * place.inverse();
        let pick_index = PointIndex::new(pick.obstacles);
        let openings: Vec<Option<f64>> = par_chunks(self.closed.len(), 16, |r| {
            self.closed[r]
                .iter()
                .map(|(h, _)| pick.approach_opening(&pick_index, g, h.aperture, &(carry * h.pose), p))
                .collect::<Vec<_>>()
        })
        .into_iter()
        .flatten()
        .collect();
        let mut free: Vec<(&Hypothesis, f64, f64)> = Vec::new();
        for ((h, e), opening) in self.closed.iter().zip(openings) {
            match opening {
                Some(opening) => free.push((h, *e, opening)),
                None => removed.push((to_stone * h.pose, Removed::CollidesAtPick)),
            }
        }
        lap("free at pick", free.len(), &mut stages);
        if free.is_empty() {
            return done(Some(NoGrasp::AllCollideAtPick), Vec::new(), stages, removed);
        }
        let free = match &p.reach {
            None => free,
            Some(ik) => {
                let (ok, out): (Vec<(&Hypothesis, f64, f64)>, Vec<_>) = free.into_iter().partition(|(h, _, _)| {
                    let t_stone_grasp = to_stone * h.pose;
                    let pre = Pose::translation(-p.pre_pose, 0.0, 0.0);
                    ik.reachable(&(pick.pose * t_stone_grasp))
                        && ik.reachable(&(place * t_stone_grasp))
                        && ik.reachable(&(pick.pose * t_stone_grasp * pre))
                });
                removed.extend(out.iter().map(|(h, _, _)| (to_stone * h.pose, Removed::Unreachable)));
                lap("reachable", ok.len(), &mut stages);
                if ok.is_empty() {
                    return done(Some(NoGrasp::NoneReachable), Vec::new(), stages, removed);
                }
                ok
            }
        };
        let with_costs: Vec<((&Hypothesis, f64, f64), Costs)> = free
            .into_iter()
            .map(|(h, e, opening)| {
                let c = costs(h, &self.placement, &self.com);
                ((h, e, opening), c)
            })
            .collect();
        let ranked = rank(with_costs, &p.rank);
        let learned = self.learned;
        let grasps = ranked
            .into_iter()
            .map(|((h, score, opening), costs, tier)| PlannedGrasp {
                t_stone_grasp: to_stone * h.pose,
                aperture: h.aperture,
                approach_aperture: opening,
                angle: h.angle,
                costs,
                tier,
                epsilon: (!learned).then_some(score),
                probability: learned.then_some(score),
            })
            .collect::<Vec<_>>();
        lap("ranked", grasps.len(), &mut stages);
        done(None, grasps, stages, removed)
    }
}

/// Each of `closed` moved to the centre between its jaws as far as the planning cloud lets it
/// ([`super::centre`]). In parallel.
fn centre_all(
    closed: Vec<(Hypothesis, f64)>,
    cloud: &PlanningCloud,
    obstacle_cells: Option<&PointCells>,
    models: &Models,
    clearance: f64,
) -> Vec<(Hypothesis, f64)> {
    let Some(target_cells) = PointCells::new(&cloud.target.points) else { return closed };
    let s = Surroundings {
        target: (&cloud.target.points, &target_cells),
        obstacles: (&cloud.obstacles, obstacle_cells),
        forbidden: Some(&cloud.forbidden),
        clearance,
    };
    par_chunks(closed.len(), 16, |r| {
        closed[r]
            .iter()
            .map(|(h, e)| (models.of(h).map_or_else(|| h.clone(), |m| centred(h, m, &s)), *e))
            .collect::<Vec<_>>()
    })
    .into_iter()
    .flatten()
    .collect()
}

/// The gripper models of a set of hypotheses, one per opening.
#[derive(Debug, Clone, Default)]
pub struct Models(Vec<GripperModel>);

impl Models {
    /// One model per distinct opening among `hypotheses`.
    pub fn for_hypotheses(hypotheses: &[Hypothesis], g: &GripperDesc, jaws: Jaws) -> Self {
        let mut a: Vec<f64> = hypotheses.iter().map(|h| h.aperture).collect();
        a.sort_by(f64::total_cmp);
        a.dedup();
        Models(a.iter().filter_map(|&x| GripperModel::with_jaws(g, x, jaws).ok()).collect())
    }

    /// The model at `h`'s opening.
    pub fn of(&self, h: &Hypothesis) -> Option<&GripperModel> {
        self.0.iter().find(|m| m.aperture == h.aperture)
    }
}

/// The learned classifier's probability for each hypothesis: the scalars (and the images,
/// if the model takes them) over the target cloud, one batched call.
fn learned_probabilities(
    net: &GraspNet,
    stone: &Stone,
    cloud: &PlanningCloud,
    hypotheses: &[Hypothesis],
    models: &Models,
    g: &GripperDesc,
) -> Result<Vec<f32>, GraspError> {
    let cells = PointCells::new(&cloud.target.points).ok_or(GraspError::Detect(DetectError::NoTarget))?;
    let src = ImageSource::for_plan(cloud, &cells, stone, g);
    Ok(net.classify(&src, hypotheses, |h| models.of(h))?)
}

/// The analytic verdict on each hypothesis (cloud frame = world, the stone at `place`): its
/// Ferrari–Canny epsilon when it is force-closed with the margin `min_epsilon`, else 0. In
/// parallel.
pub fn analytic_verdicts(
    stone: &Stone,
    place: &Pose,
    hypotheses: &[Hypothesis],
    models: &Models,
    g: &GripperDesc,
    p: &PlanParams,
) -> Result<Vec<f64>, GraspError> {
    let mesh = ray_mesh(stone.mesh()).ok_or(GraspError::Mesh)?;
    let rho = stone.mass_properties().radius_of_gyration();
    Ok(par_chunks(hypotheses.len(), 16, |r| {
        hypotheses[r]
            .iter()
            .map(|h| {
                let Some(m) = models.of(h) else { return 0.0 };
                let c = force_closure(&mesh, &(h.pose.inverse() * place), &Point::origin(), rho, g, m, &p.closure);
                if c.force_closed() && c.epsilon >= p.min_epsilon { c.epsilon } else { 0.0 }
            })
            .collect::<Vec<_>>()
    })
    .into_iter()
    .flatten()
    .collect())
}

/// Whether the gripper, coming in along its approach from `back` before `pose`, touches one of
/// `points` before it gets there.
pub fn collides(index: &Option<PointIndex>, points: &[Point], m: &GripperModel, pose: &Pose, back: f64) -> bool {
    let Some(index) = index else { return false };
    let (centre, radius) = sweep_ball(m, pose, back);
    collides_among(points, &index.within(&centre, radius), m, pose, back)
}

/// Whether gripper `m`, its grasp frame at `pose`, meets one of `points` (bucketed in `cells`)
/// on its way into the slot: moved back from there along `out` (world, unit: against the
/// placement direction) up to `way.length`, every part grown by `way.margin`. With `floor`
/// (the constraint plane), points within `way.margin` of it or beyond it are left out: the
/// ground the stone is set on, which the set-down stops short of.
pub fn blocked_on_the_way_in(
    points: &[Point],
    cells: &PointCells,
    m: &GripperModel,
    pose: &Pose,
    out: &Vector,
    way: &WayIn,
    floor: Option<&Forbidden>,
) -> bool {
    let v = pose.inverse_transform_vector(out);
    let length = way.length.max(0.0);
    m.parts.iter().any(|part| {
        let b = GripperBox { half: part.half.add_scalar(way.margin.max(0.0)), ..*part };
        let corners = b.corners();
        let (mut lo, mut hi) = (corners[0], corners[0]);
        for c in corners.iter().flat_map(|c| [*c, c + v * length]) {
            (lo, hi) = (lo.inf(&c), hi.sup(&c));
        }
        let mut hit = false;
        cells.near_box(pose, &lo, &hi, |i| {
            let w = &points[i];
            if floor.is_some_and(|f| (w - f.point).dot(&f.normal) > -way.margin) {
                return true;
            }
            let q = pose.inverse_transform_point(w);
            hit = b.interval_along(&q, &v).is_some_and(|(a, z)| a <= length && z >= 0.0);
            !hit
        });
        hit
    })
}

/// A ball (centre, radius) holding every part of gripper `m` on its way in along its approach
/// from `back` before `pose`.
fn sweep_ball(m: &GripperModel, pose: &Pose, back: f64) -> (Point, f64) {
    (pose * Point::new(-back / 2.0, 0.0, 0.0), m.reach() + back / 2.0)
}

/// [`collides`] over the points `near` (indices into `points`) of a ball holding the sweep.
fn collides_among(points: &[Point], near: &[usize], m: &GripperModel, pose: &Pose, back: f64) -> bool {
    let start = pose * Pose::translation(-back, 0.0, 0.0);
    let local: Vec<Point> = near.iter().map(|&i| start.inverse_transform_point(&points[i])).collect();
    match m.free_advance(&local) {
        None => true,
        Some(d) => d < back - 1e-9,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_drivers::machine::MachineDescription;

    use crate::grasp::fixtures::{block, ground};

    fn params() -> PlanParams {
        PlanParams { detect: DetectParams { samples: 150, ..DetectParams::default() }, ..PlanParams::default() }
    }

    #[test]
    fn the_approach_opening_is_the_widest_one_that_nothing_blocks() {
        use rand::{Rng, SeedableRng};
        let g = MachineDescription::heap().unwrap().gripper;
        let p = PlanParams::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        // Ground with boulder-sized lumps of points on it.
        let mut points = ground(0.0);
        for _ in 0..6 {
            let c = Point::new(rng.random_range(-1.5..1.5), rng.random_range(-1.5..1.5), 0.3);
            points.extend((0..200).map(|_| {
                c + Vector::new(rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3))
            }));
        }
        let index = PointIndex::new(&points);
        let site = PickSite { pose: Pose::identity(), obstacles: &points, ground: Some(0.0) };
        let mut seen = [0usize; 5];
        for case in 0..300 {
            let aperture = rng.random_range(0.3..1.6);
            let pose = Pose::from_parts(
                nalgebra::Translation3::new(
                    rng.random_range(-1.5..1.5),
                    rng.random_range(-1.5..1.5),
                    rng.random_range(0.2..1.5),
                ),
                nalgebra::UnitQuaternion::from_euler_angles(
                    rng.random_range(-3.0..3.0),
                    rng.random_range(-3.0..3.0),
                    rng.random_range(-3.0..3.0),
                ),
            );
            // Each opening on its own, widest first.
            let want = (0..=3).rev().find_map(|k| {
                let opening = (aperture + p.approach_margin * k as f64 / 3.0).min(g.max_aperture.value);
                let m = GripperModel::with_jaws(&g, opening, p.detect.jaws).ok()?;
                let back = m.closing.x.1 + p.detect.stand_off;
                (!site.blocks(&index, &m, &pose, back, p.ground_clearance)).then_some((k, opening))
            });
            assert_eq!(site.approach_opening(&index, &g, aperture, &pose, &p), want.map(|w| w.1), "case {case}");
            seen[want.map_or(4, |w| w.0)] += 1;
        }
        assert!(seen.iter().filter(|n| **n > 0).count() >= 3, "too few kinds of case: {seen:?}");
    }

    #[test]
    fn a_block_between_two_neighbours_gets_only_grasps_whose_jaws_clear_them() {
        let g = MachineDescription::heap().unwrap().gripper;
        let s = block("t", [0.8, 0.6, 0.5]);
        let n = block("n", [0.8, 0.6, 0.9]);
        let place = Pose::translation(0.0, 0.0, 0.25);
        let (left, right) = (Pose::translation(0.0, 0.65, 0.45), Pose::translation(0.0, -0.65, 0.45));
        let pick_ground: Vec<Point> = ground(0.0).into_iter().map(|p| p + Vector::new(4.0, 0.0, 0.0)).collect();
        let pick = PickSite { pose: Pose::translation(4.0, 0.0, 0.25), obstacles: &pick_ground, ground: Some(0.0) };
        // Few grasps fit between the neighbours: more samples than the other tests take.
        let p =
            PlanParams { detect: DetectParams { samples: 500, ..DetectParams::default() }, ..PlanParams::default() };
        let plan = plan_grasps(&s, &place, &ground(0.0), &[(&n, left), (&n, right)], None, &pick, &g, &p).unwrap();
        for st in &plan.stages {
            eprintln!("{:>15}: {:5} in {:?}", st.name, st.count, st.time);
        }
        eprintln!("dropped (start collides, foreign, too few, beyond plane): {:?}", plan.dropped);
        assert_eq!(plan.none, None);
        assert!(!plan.grasps.is_empty());
        for gr in &plan.grasps {
            let closing = place.rotation * (gr.t_stone_grasp.rotation * Vector::y());
            // The jaws (0.3 m thick) cannot go into the 5 cm gaps: they close along x.
            assert!(closing.y.abs() < 0.5, "closing {closing}");
            assert!(gr.epsilon.is_some_and(|e| e > 0.0));
        }
        // The best comes from above.
        let best = &plan.grasps[0];
        assert!((place.rotation * (best.t_stone_grasp.rotation * Vector::x())).z < -0.8);
        // Without neighbours, grasps closing along y exist too.
        let free = plan_grasps(&s, &place, &ground(0.0), &[], None, &pick, &g, &params()).unwrap();
        assert!(free.grasps.iter().any(|gr| (gr.t_stone_grasp.rotation * Vector::y()).y.abs() > 0.8));
    }

    /// The way in, point by point: the gripper pointing down with its TCP at 0.5 m, moved up
    /// 0.7 m out of the slot.
    #[test]
    fn the_way_in_is_blocked_by_what_the_gripper_meets_on_its_way_down_and_beside_its_jaws() {
        let g = MachineDescription::heap().unwrap().gripper;
        let m = GripperModel::new(&g, 0.8).unwrap();
        let pose = crate::kinematics::tool_pose(Point::new(0.0, 0.0, 0.5), -Vector::z(), Vector::y()).unwrap();
        let up = Vector::z();
        let way = WayIn { length: 0.7, margin: 0.03 };
        let floor = Forbidden { point: Point::new(0.0, 0.0, 0.1), normal: -Vector::z(), margin: 0.03 };
        let blocked = |q: Point, way: WayIn| {
            let points = [q];
            let cells = PointCells::new(&points).unwrap();
            blocked_on_the_way_in(&points, &cells, &m, &pose, &up, &way, Some(&floor))
        };
        // Jaw 0's outer face, halfway down its length, in the world.
        let jaw = m.parts[1];
        let face = |out: f64| pose * (jaw.pose * Point::new(0.0, jaw.half.y + out, 0.0));
        let top = m.parts.iter().flat_map(|b| b.corners()).map(|c| (pose * c).z).fold(f64::NEG_INFINITY, f64::max);
        // Beside the jaw: within the margin, and beyond it.
        assert!(blocked(face(0.02), way));
        assert!(!blocked(face(0.05), way));
        assert!(!blocked(face(0.02), WayIn { margin: 0.01, ..way }));
        // Above the gripper: in the way of a long way out, not of a short one.
        let above = Point::new(face(0.0).x, face(0.0).y, top + 0.3);
        assert!(blocked(above, way));
        assert!(!blocked(above, WayIn { length: 0.2, ..way }));
        // Below the jaws and beside them at the stone's foot: the ground, left out.
        let tip = m.parts.iter().flat_map(|b| b.corners()).map(|c| (pose * c).z).fold(f64::INFINITY, f64::min);
        assert!(tip > 0.1 - 0.03, "the jaws reach past the floor: {tip}");
        assert!(!blocked(Point::new(face(0.02).x, face(0.02).y, 0.11), way));
    }

    /// A neighbour's slab overhanging the slot from one side: a grasp from that side, its
    /// palm and jaws clear of everything where the stone sits, would meet the slab on the way
    /// down. Without the way-in check such grasps are ranked; with it, none is.
    #[test]
    fn grasps_under_an_overhang_are_dropped_though_clear_at_the_desired_pose() {
        let g = MachineDescription::heap().unwrap().gripper;
        let s = block("t", [0.8, 0.6, 0.5]);
        let place = Pose::translation(0.0, 0.0, 0.25);
        // A slab 0.4 m over the top of the stone, from 0.5 m beside its +y face outwards.
        let slab = block("n", [2.0, 1.2, 0.1]);
        let at = Pose::translation(0.0, 1.4, 0.95);
        let pick_ground: Vec<Point> = ground(0.0).into_iter().map(|p| p + Vector::new(4.0, 0.0, 0.0)).collect();
        let pick = PickSite { pose: Pose::translation(4.0, 0.0, 0.25), obstacles: &pick_ground, ground: Some(0.0) };
        let p =
            PlanParams { detect: DetectParams { samples: 400, ..DetectParams::default() }, ..PlanParams::default() };
        let plan = |way_in| {
            let p = PlanParams { way_in, ..p.clone() };
            plan_grasps(&s, &place, &ground(0.0), &[(&slab, at)], None, &pick, &g, &p).unwrap()
        };
        // Some part of the gripper, at the desired pose, under the slab's footprint.
        let under = |gr: &PlannedGrasp| {
            let m = GripperModel::with_jaws(&g, gr.aperture, p.detect.jaws).unwrap();
            let t = place * gr.t_stone_grasp;
            m.parts.iter().flat_map(|b| b.corners()).any(|c| {
                let w = t * c;
                w.y > 0.8 + 0.03 && w.y < 2.0 && w.x.abs() < 1.0 && w.z < 0.9
            })
        };
        let without = plan(None);
        let with = plan(Some(WayIn::default()));
        assert!(without.grasps.iter().any(under), "no grasp reaches under the slab: the test shows nothing");
        assert!(!with.grasps.is_empty());
        assert!(!with.grasps.iter().any(under));
        assert!(with.stages.iter().any(|st| st.name == "clear on the way in"));
        assert!(with.removed.iter().any(|(_, why)| *why == Removed::BlocksWayIn));
    }

    /// The scanners do not see the ground beside a stone's foot: with only the ground farther
    /// out in the map, the jaws of some grasps would end in the ground there (tips pressed into
    /// it cannot close); the ground plane keeps every part of the opened gripper clear of it.
    #[test]
    fn at_a_pick_the_opened_jaws_stay_clear_of_the_ground_the_scan_did_not_see() {
        let g = MachineDescription::heap().unwrap().gripper;
        let s = block("t", [0.8, 0.6, 0.5]);
        let place = Pose::translation(0.0, 0.0, 0.25);
        let at = Pose::translation(4.0, 0.0, 0.25);
        let seen: Vec<Point> = ground(0.0)
            .into_iter()
            .map(|p| p + Vector::new(4.0, 0.0, 0.0))
            .filter(|p| (p - Point::new(4.0, 0.0, 0.0)).norm() > 0.9)
            .collect();
        let p = params();
        let lowest = |site: &PickSite<'_>| {
            let plan = plan_grasps(&s, &place, &ground(0.0), &[], None, site, &g, &p).unwrap();
            assert!(!plan.grasps.is_empty(), "{:?}", plan.none);
            plan.grasps
                .iter()
                .map(|gr| {
                    assert!(gr.approach_aperture >= gr.aperture);
                    let m = GripperModel::with_jaws(&g, gr.approach_aperture, p.detect.jaws).unwrap();
                    m.lowest(&(at * gr.t_stone_grasp))
                })
                .fold(f64::INFINITY, f64::min)
        };
        let blind = lowest(&PickSite { pose: at, obstacles: &seen, ground: None });
        assert!(blind < 0.0, "without the plane a jaw reaches {blind:.3} m");
        let known = lowest(&PickSite { pose: at, obstacles: &seen, ground: Some(0.0) });
        assert!(known >= p.ground_clearance - 1e-9, "{known:.3} m");
    }

    /// The set-down ends straight down, so along a slanted placement direction too no part of
    /// the gripper at the desired pose may reach more than the margin below the stone's
    /// bottom, even where the scanners did not see the ground beside the seat (here nothing
    /// within 1 m of it): the constraint plane and the stone itself keep the jaws up.
    #[test]
    fn along_a_slanted_placement_direction_the_jaws_stay_above_the_stones_bottom() {
        let g = MachineDescription::heap().unwrap().gripper;
        let s = block("t", [0.8, 0.6, 0.5]);
        let place = Pose::translation(0.0, 0.0, 0.25);
        let seen: Vec<Point> = ground(0.0).into_iter().filter(|p| p.coords.xy().norm() > 1.0).collect();
        // Nothing at the pick (no ground plane either): the placement's constraints alone.
        let pick = PickSite { pose: Pose::translation(4.0, 0.0, 2.0), obstacles: &[], ground: None };
        let slanted = Vector::new(1.0, 0.3, -1.0).normalize();
        let p = params();
        let plan = plan_grasps(&s, &place, &seen, &[], Some(slanted), &pick, &g, &p).unwrap();
        assert!(!plan.grasps.is_empty(), "{:?}", plan.none);
        for gr in &plan.grasps {
            let m = GripperModel::with_jaws(&g, gr.aperture, p.detect.jaws).unwrap();
            let low = m.lowest(&(place * gr.t_stone_grasp));
            assert!(low >= -0.03 - 0.02, "a part reaches {low:.3} m");
        }
    }

    #[test]
    fn a_pick_site_that_blocks_every_grasp_is_the_reason_given() {
        let g = MachineDescription::heap().unwrap().gripper;
        let s = block("t", [0.8, 0.6, 0.5]);
        let place = Pose::translation(0.0, 0.0, 0.25);
        // At the pick the stone lies under a low roof of points just above it.
        let roof: Vec<Point> = (0..81)
            .flat_map(|i| (0..81).map(move |k| Point::new(4.0 - 2.0 + i as f64 * 0.05, -2.0 + k as f64 * 0.05, 0.55)))
            .chain(ground(0.0).into_iter().map(|p| p + Vector::new(4.0, 0.0, 0.0)))
            .collect();
        let pick = PickSite { pose: Pose::translation(4.0, 0.0, 0.25), obstacles: &roof, ground: None };
        let plan = plan_grasps(&s, &place, &ground(0.0), &[], None, &pick, &g, &params()).unwrap();
        assert_eq!(plan.none, Some(NoGrasp::AllCollideAtPick));
        assert!(plan.grasps.is_empty());
    }
}
