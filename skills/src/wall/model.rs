//! The scene model: what the skills believe about the site — the latest map, where each
//! stone is (localized loose, held, or placed), and the wall plan's progress. One owner (the
//! run, shared with the tree's nodes) and one update rule ([`SceneModel::apply`]) after each
//! scan, pick, place and set-down, so that no node edits beliefs on its own.

use crate::grasp::case::GraspCase;
use crate::motion::HeightMap;
use crate::perception::icp::{IcpParams, point_to_plane};
use crate::perception::identify::Model;
use crate::perception::localize::{LocalizeParams, localize};
use crate::perception::segment::{Segment, ransac_plane, segment_objects};
use cairn_drivers::cloud::PointCloud;
use cairn_drivers::format::plan::{PlannedStone, WallPlan};
use cairn_drivers::geometry::{Point, Pose, Vector};
use cairn_drivers::mesh::sample::sample_surface;
use cairn_drivers::stone::catalog::Catalog;
use cairn_drivers::stone::{Stone, StoneId};
use rand::SeedableRng;
use std::collections::BTreeMap;

/// Where a stone is believed to be.
#[derive(Debug, Clone, PartialEq)]
pub enum Whereabouts {
    /// Lying loose, localized at this pose with this fitness.
    Loose {
        /// `T_world_stone`.
        pose: Pose,
        /// ICP fitness of the localization.
        fitness: f64,
    },
    /// In the jaws.
    Held,
    /// In the wall, at this pose (as measured after placing, then tracked in each scan).
    Placed {
        /// `T_world_stone`.
        pose: Pose,
    },
}

/// How one plan stone ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Not yet done.
    Pending,
    /// In the wall.
    Placed,
    /// Given up, with the reason.
    Failed(String),
}

/// A change to the scene model.
#[derive(Debug, Clone)]
pub enum Update {
    /// A new map from a scan.
    Scanned(PointCloud),
    /// A stone localized where it lies (loose: a placed stone's plan stone is pending again).
    Localized(StoneId, Pose, f64),
    /// A stone lifted into the jaws.
    Picked(StoneId),
    /// A stone released in the wall, at the measured pose.
    Placed(StoneId, Pose),
    /// A stone set down somewhere other than the wall (after a slip or a failed placement),
    /// or lost by the jaws, or not found where it was placed: its pose is unknown until it is
    /// localized again, near the point given when one is known (a placed stone's plan stone is
    /// pending again).
    SetDown(StoneId, Option<Point>),
    /// A plan stone given up.
    Failed(StoneId, String),
    /// A plan stone's desired pose re-settled on the wall as built.
    Replanned(StoneId, Pose),
    /// A plan stone put back in the queue, behind every other pending stone (once).
    Deferred(StoneId),
}

/// How much better a segment's own localization must fit to replace a fit from the belief.
const BELIEF_MARGIN: f64 = 0.05;

/// Settings of the scene model's perception.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerceptionParams {
    /// Points more than this above the ground are object candidates, m (0.08: noisy ground
    /// returns at grazing angles reach 5 cm and would bridge neighbouring stones).
    pub clearance: f64,
    /// Clustering distance, m (0.15: the LiDAR rings lie 0.1–0.2 m apart on a stone 5 m out,
    /// and dump stones lie more than 0.3 m apart).
    pub tolerance: f64,
    /// Fewest points of a segment.
    pub min_points: usize,
    /// Least fitness of a localization.
    pub min_fitness: f64,
    /// Points of the map within this of a stone's surface are that stone's, m.
    pub own_distance: f64,
    /// Fewest points of a segment identification names a stone from.
    pub survey_points: usize,
    /// Least score (fitness less the resting penalties) of an identification: pairs are
    /// assigned best first, each segment and stone once, so a lower bar than a lone
    /// localization's holds.
    pub survey_score: f64,
    /// A stone localized from a belief is found within this of it, m (0.5).
    pub prior_gate: f64,
    /// A placed stone is tracked in each new map when its fit from the belief ends within
    /// this distance, m, and this angle, rad, of it (0.15 m, 15°); else the belief is kept.
    pub track_gate: (f64, f64),
}

impl Default for PerceptionParams {
    fn default() -> Self {
        PerceptionParams {
            clearance: 0.08,
            tolerance: 0.15,
            min_points: 30,
            min_fitness: 0.5,
            own_distance: 0.05,
            survey_points: 100,
            survey_score: 0.45,
            prior_gate: 0.5,
            track_gate: (0.15, 15f64.to_radians()),
        }
    }
}

/// The scene model.
pub struct SceneModel {
    /// The catalog (every stone's mesh).
    pub catalog: Catalog,
    /// The wall plan.
    pub plan: WallPlan,
    /// The latest map (world frame).
    pub map: PointCloud,
    /// Ground height from the latest map.
    pub ground: f64,
    /// Beliefs by stone.
    pub stones: BTreeMap<StoneId, Whereabouts>,
    /// Each plan stone's outcome, in plan order.
    pub outcomes: Vec<Outcome>,
    /// Stones the machine has moved (picked, or lost from the jaws): the catalog's survey pose
    /// no longer says where they are.
    pub touched: std::collections::BTreeSet<StoneId>,
    /// Where a stone set down or lost was last known to be, until it is localized again.
    pub near: BTreeMap<StoneId, Point>,
    /// The pose a loose stone was believed at when its belief was dropped (a grasp that
    /// closed on it and did not hold it, a belief the map did not bear out), until it is
    /// localized or picked: fitted from, it is found where a segment alone does not say
    /// which stone it is (in a heap, beside others).
    pub last_pose: BTreeMap<StoneId, Pose>,
    /// Plan stones put back in the queue.
    pub deferred: std::collections::BTreeSet<StoneId>,
    /// Each plan stone's desired pose as the wall plan gave it (the plan's poses follow the
    /// wall as built).
    pub first_plan: Vec<Pose>,
    /// Maps taken so far (which map the beliefs stand on).
    pub scans: usize,
    ids: Vec<StoneId>,
    models: Vec<Model>,
    /// Settings.
    pub params: PerceptionParams,
}

/// Why perception could not say where a stone is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LocateError {
    /// The stone is not in the catalog.
    #[error("stone `{0}` is not in the catalog")]
    Unknown(String),
    /// No segment of the map matches it.
    #[error("stone `{0}` was not found in the map{1}")]
    NotFound(String, String),
    /// The map is empty or unusable.
    #[error("map: {0}")]
    Map(String),
}

impl SceneModel {
    /// A model with nothing seen yet.
    pub fn new(catalog: Catalog, plan: WallPlan, params: PerceptionParams) -> SceneModel {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (ids, models) = catalog
            .iter()
            .filter_map(|s| Some((s.id().clone(), Model::new(sample_surface(s.mesh(), 6000, &mut rng))?)))
            .unzip();
        let outcomes = vec![Outcome::Pending; plan.stones.len()];
        let first_plan = plan.stones.iter().map(|s| s.t_world_stone()).collect();
        SceneModel {
            catalog,
            plan,
            map: PointCloud::default(),
            ground: 0.0,
            stones: BTreeMap::new(),
            outcomes,
            first_plan,
            deferred: Default::default(),
            scans: 0,
            touched: Default::default(),
            near: BTreeMap::new(),
            last_pose: BTreeMap::new(),
            ids,
            models,
            params,
        }
    }

    /// The one update rule.
    pub fn apply(&mut self, u: Update) {
        match u {
            Update::Scanned(map) => {
                if let Ok((plane, _)) = ransac_plane(&map, self.params.clearance.max(0.005), 200, 1) {
                    self.ground = plane.offset / plane.normal.z.max(1e-6);
                }
                self.map = map;
                self.scans += 1;
                self.track_placed();
            }
            Update::Localized(id, pose, fitness) => {
                self.unplace(&id);
                self.near.remove(&id);
                self.last_pose.remove(&id);
                self.stones.insert(id, Whereabouts::Loose { pose, fitness });
            }
            Update::Picked(id) => {
                // Where it was picked from: where to look for it should the pick be undone (a
                // driver restarted from a snapshot older than the pick).
                if let Some(Whereabouts::Loose { pose, .. }) = self.stones.get(&id) {
                    self.near.insert(id.clone(), Point::from(pose.translation.vector));
                }
                self.touched.insert(id.clone());
                self.last_pose.remove(&id);
                self.stones.insert(id, Whereabouts::Held);
            }
            Update::Placed(id, pose) => {
                // A stone given up stays given up (one left in the wall out of tolerance).
                if let Some(k) = self.plan_index(&id)
                    && self.outcomes[k] == Outcome::Pending
                {
                    self.outcomes[k] = Outcome::Placed;
                }
                self.stones.insert(id, Whereabouts::Placed { pose });
            }
            Update::SetDown(id, near) => {
                self.unplace(&id);
                self.touched.insert(id.clone());
                match self.stones.remove(&id) {
                    Some(Whereabouts::Loose { pose, .. }) => self.last_pose.insert(id.clone(), pose),
                    _ => self.last_pose.remove(&id),
                };
                match near {
                    Some(p) => self.near.insert(id, p),
                    None => self.near.remove(&id),
                };
            }
            Update::Failed(id, why) => {
                if let Some(k) = self.plan_index(&id) {
                    self.outcomes[k] = Outcome::Failed(why);
                }
            }
            Update::Deferred(id) => {
                self.deferred.insert(id);
            }
            Update::Replanned(id, pose) => {
                if let Some(k) = self.plan_index(&id) {
                    self.plan.stones[k].pose = cairn_drivers::format::pose::PoseDoc::from_pose(&pose);
                }
            }
        }
    }

    /// A stone believed loose is not in the wall: its plan stone is pending again (a placement
    /// that failed its check, a placed stone found elsewhere).
    fn unplace(&mut self, id: &StoneId) {
        if let Some(k) = self.plan_index(id)
            && self.outcomes[k] == Outcome::Placed
        {
            self.outcomes[k] = Outcome::Pending;
        }
    }

    /// The plan's index of a stone.
    pub fn plan_index(&self, id: &StoneId) -> Option<usize> {
        self.plan.stones.iter().position(|s| s.id.value == *id)
    }

    /// The next plan stone still pending: in plan order, deferred stones after the others, and
    /// a stone whose seat rests on one still pending ([`SceneModel::rests_on_pending`]) after
    /// both. A stone is deferred when it was not found or its set-down was not executed; the
    /// stones planned over it, fetched meanwhile, found their seats over a gap and were given
    /// up (seeds 1, 4, 8, 11 and 12 of one 12-seed run: 7 upper stones), or were re-planned into
    /// its place, which then was taken when its turn came.
    pub fn next_pending(&self) -> Option<&PlannedStone> {
        let pending = || (0..self.plan.stones.len()).filter(|k| self.outcomes[*k] == Outcome::Pending);
        let deferred = |k: &usize| self.deferred.contains(&self.plan.stones[*k].id.value);
        let ready = |k: &usize| !self.rests_on_pending(*k);
        pending()
            .find(|k| !deferred(k) && ready(k))
            .or_else(|| pending().find(ready))
            .or_else(|| pending().next())
            .map(|k| &self.plan.stones[k])
    }

    /// Whether plan stone `k`'s seat, as the wall plan gave it, rests on a stone still
    /// pending: one planned before it, lower, whose planned pose comes within 3 cm of it.
    pub fn rests_on_pending(&self, k: usize) -> bool {
        let shape_at = |j: usize| {
            let stone = self.stone(&self.plan.stones[j].id.value)?;
            Some((stone, self.first_plan.get(j)?))
        };
        let Some((stone, pose)) = shape_at(k) else { return false };
        (0..k).filter(|j| self.outcomes[*j] == Outcome::Pending).any(|j| {
            let Some((other, at)) = shape_at(j) else { return false };
            at.translation.z < pose.translation.z && crate::physics::within(stone, pose, other, at, 0.03)
        })
    }

    fn model(&self, id: &StoneId) -> Option<&Model> {
        self.ids.iter().position(|i| i == id).map(|k| &self.models[k])
    }

    /// The stone's mesh.
    pub fn stone(&self, id: &StoneId) -> Option<&Stone> {
        self.catalog.get(id)
    }

    /// A placed stone that stone `id`, lying at `at`, may touch: their surfaces, as believed,
    /// less than 10 cm apart. (Their centres closer than their bounding radii and 10 cm
    /// together, the test this replaces, took in stones half a metre from an elongated
    /// neighbour's face, and gave them up.)
    pub fn placed_beside(&self, id: &StoneId, at: &Pose) -> Option<&StoneId> {
        let stone = self.stone(id)?;
        self.stones.iter().find_map(|(other, w)| {
            let (Whereabouts::Placed { pose }, Some(o)) = (w, self.stone(other)) else { return None };
            (other != id && crate::physics::within(stone, at, o, pose, 0.1)).then_some(other)
        })
    }

    /// Where the stone is believed to lie loose.
    pub fn loose_pose(&self, id: &StoneId) -> Option<Pose> {
        match self.stones.get(id) {
            Some(Whereabouts::Loose { pose, .. }) => Some(*pose),
            _ => None,
        }
    }

    /// The height map the arm moves over: the latest map, and every stone believed in the wall
    /// or loose at its believed pose (its model's points). A stone placed since the last scan is
    /// not in the map: the scan after run 25's b008 swept the gripper through it and off the
    /// wall, taking b003 with it.
    pub fn height_map(&self) -> HeightMap {
        let mut points = self.map.points.clone();
        for (id, w) in &self.stones {
            let (Whereabouts::Placed { pose } | Whereabouts::Loose { pose, .. }, Some(m)) = (w, self.model(id)) else {
                continue;
            };
            points.extend(m.cloud.points.iter().map(|p| pose * p));
        }
        HeightMap::new(&points, 0.25)
    }

    /// Segments of the latest map (object candidates above the ground).
    pub fn segments(&self) -> Result<Vec<Segment>, LocateError> {
        if self.map.is_empty() {
            return Err(LocateError::Map("nothing scanned yet".into()));
        }
        segment_objects(&self.map, None, self.params.clearance, self.params.tolerance, self.params.min_points)
            .map(|(_, s)| s)
            .map_err(|e| LocateError::Map(e.to_string()))
    }

    /// Localizes stone `id` in the latest map: from its last belief when it has one (ICP on
    /// the segment nearest it), else by identification among the catalog over the segments
    /// not explained by other stones. Returns the pose and the fitness.
    pub fn locate(&self, id: &StoneId, near: Option<Point>) -> Result<(Pose, f64), LocateError> {
        let model = self.model(id).ok_or_else(|| LocateError::Unknown(id.as_str().into()))?;
        let stone = self.stone(id).ok_or_else(|| LocateError::Unknown(id.as_str().into()))?;
        let segments = self.segments()?;
        let prior = self.prior(id);
        let hint = prior.map(|p| Point::from(p.translation.vector)).or(near).or_else(|| self.near.get(id).copied());
        let r = stone.bounding_radius();
        // Without a belief or a hint, only identification can say which segment it is.
        let Some(hint) = hint else {
            return Err(LocateError::NotFound(id.as_str().into(), " (not identified in the dump)".into()));
        };
        // The segments near the belief, nearest first; without a belief, not those another
        // stone's belief explains: a stone lost beside a placed one and looked for near where
        // it was lost was fitted to the placed one's segment (fitness 0.51, test
        // `a_stone_lost_beside_a_placed_one_is_not_found_as_it`), and its grasps would close
        // on the wall.
        let mut order: Vec<(f64, &Segment)> = segments
            .iter()
            .filter(|s| s.len() >= self.params.min_points)
            .filter(|s| prior.is_some() || !self.explained(&s.centroid, Some(id)))
            .map(|s| ((s.centroid - hint).xy().norm(), s))
            .filter(|(d, _)| *d < r + 1.0)
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut best = prior.and_then(|p| self.fit_from(id, &p));
        let mut from_belief = best.is_some();
        for (_, seg) in order.iter().take(2) {
            let cloud = seg.cloud(&self.map);
            let size = cloud.aabb().map_or(0.0, |b| b.extents().norm());
            tracing::debug!(
                stone = id.as_str(),
                points = seg.len(),
                size,
                diameter = model.diameter,
                "segment near the belief"
            );
            if size > model.diameter * 1.2 {
                continue;
            }
            let found = match prior {
                Some(p) => point_to_plane(&cloud, &model.cloud, &model.index, &p.inverse(), &IcpParams::default())
                    .ok()
                    .filter(|icp| icp.fitness >= self.params.min_fitness)
                    .map(|icp| (icp.t_target_source.inverse(), icp.fitness)),
                None => None,
            };
            // Else a global alignment. A stone known only to lie loose near the hint (set down,
            // or dropped by a flip) has its pose chosen as the survey chooses (`plausible`: on
            // the ground, its top the segment's): one dropped by a flip and identified afresh
            // was found turned over, 168° off, by the best fit alone.
            let found = found.or_else(|| {
                let lp = LocalizeParams { refine: if prior.is_none() { 6 } else { 3 }, ..LocalizeParams::default() };
                let l = localize(&cloud, &model.cloud, &model.index, &lp).ok()?;
                let score = |pose: &Pose, fit: f64| {
                    if prior.is_none() { self.plausible(model, pose, &cloud, fit) } else { fit }
                };
                std::iter::once(&l.icp)
                    .chain(l.runner_up.as_ref())
                    .map(|icp| {
                        let pose = icp.t_target_source.inverse();
                        (score(&pose, icp.fitness), pose, icp.fitness)
                    })
                    .max_by(|a, b| a.0.total_cmp(&b.0))
                    .map(|(_, pose, fitness)| (pose, fitness))
            });
            // From a belief, only a pose near it: a neighbour's segment fits a partial view too.
            let near_prior = |pose: &Pose| {
                prior.is_none_or(|p| (pose.translation.vector - p.translation.vector).norm() < self.params.prior_gate)
            };
            // A fit from the belief stands unless a segment's own fits clearly better: a
            // global alignment of a partial view finds wrong poses that fit about as well
            // (IsPlaced saw a stone lying 16 mm and 0.5° from its pose 85 mm and 10.5° off).
            if let Some((pose, fit)) = found
                && near_prior(&pose)
                && best.as_ref().is_none_or(|b| fit > b.1 + if from_belief { BELIEF_MARGIN } else { 0.0 })
            {
                from_belief = false;
                best = Some((pose, fit));
            }
        }
        match best {
            Some((p, f)) if f >= self.params.min_fitness => Ok((p, f)),
            Some((_, f)) => Err(LocateError::NotFound(id.as_str().into(), format!(" (best fitness {f:.2})"))),
            None => Err(LocateError::NotFound(id.as_str().into(), String::new())),
        }
    }

    /// Stone `id` fitted to the latest map from `belief` (its pose, believed): ICP on the
    /// points around it, segments or not (stones in the wall touch, and their segments merge),
    /// each nearer its surface than any other believed stone's. The pose and the fitness,
    /// when enough points fit well enough. The fitness counts points of the neighbours too, so
    /// the share is taken of the points the model explains at its own scale.
    fn fit_from(&self, id: &StoneId, belief: &Pose) -> Option<(Pose, f64)> {
        let (model, stone) = (self.model(id)?, self.stone(id)?);
        let c = Point::from(belief.translation.vector);
        let r = stone.bounding_radius();
        let around = self.map.filtered(|_, q| (q - c).norm() < r + 0.1 && q.z > self.ground + self.params.clearance);
        // A point nearer another believed stone's surface than this one's is that stone's:
        // a placed stone's neighbours touch it, and their faces within 15 cm pulled
        // IsPlaced's fit off by 5 cm and 9° on a stone lying 2 cm from its pose (run 27).
        let local = around.filtered(|_, q| {
            let own = model.index.nearest(&belief.inverse_transform_point(q)).1;
            own < 0.15 * 0.15 && !self.nearer_another(id, q, own)
        });
        if local.len() < self.params.min_points {
            tracing::debug!(
                stone = id.as_str(),
                around = around.len(),
                local = local.len(),
                "too few points to fit from the belief"
            );
            return None;
        }
        let icp = point_to_plane(&local, &model.cloud, &model.index, &belief.inverse(), &IcpParams::default()).ok()?;
        (icp.fitness >= self.params.min_fitness).then(|| (icp.t_target_source.inverse(), icp.fitness))
    }

    /// Each placed stone fitted to the latest map from its belief, lowest first, and believed
    /// where it fits (within [`PerceptionParams::track_gate`] of the belief; else the belief
    /// stands). Later placements nudge placed stones, and the stones above are seated on these
    /// beliefs: never updated after a stone's own placement check, a quarter to a third of
    /// the placed stones were believed more than 2 cm from where they lay by the end of a
    /// build (seeds 13–24 and 1–12 at stop 37).
    fn track_placed(&mut self) {
        let mut placed: Vec<(StoneId, Pose)> = self
            .stones
            .iter()
            .filter_map(|(id, w)| match w {
                Whereabouts::Placed { pose } => Some((id.clone(), *pose)),
                _ => None,
            })
            .collect();
        placed.sort_by(|a, b| a.1.translation.z.total_cmp(&b.1.translation.z));
        let (gate, turn) = self.params.track_gate;
        let (clock, n) = (std::time::Instant::now(), placed.len());
        for (id, belief) in placed {
            let Some((pose, fitness)) = self.fit_from(&id, &belief) else { continue };
            let moved = (pose.translation.vector - belief.translation.vector).norm();
            let turned = pose.rotation.angle_to(&belief.rotation);
            if moved <= gate && turned <= turn {
                tracing::debug!(
                    stone = id.as_str(),
                    moved,
                    turned = turned.to_degrees(),
                    fitness,
                    "placed stone tracked"
                );
                self.stones.insert(id, Whereabouts::Placed { pose });
            } else {
                tracing::debug!(
                    stone = id.as_str(),
                    moved,
                    turned = turned.to_degrees(),
                    "placed stone's fit beyond the gate: belief kept"
                );
            }
        }
        tracing::debug!(stones = n, seconds = clock.elapsed().as_secs_f64(), "placed stones tracked in the new map");
    }

    /// Where stone `id` is believed to lie loose, or else where the catalog's survey saw it
    /// (as long as the machine has not moved it).
    pub fn prior(&self, id: &StoneId) -> Option<Pose> {
        self.loose_pose(id).or_else(|| {
            if self.stones.contains_key(id) || self.touched.contains(id) { None } else { self.catalog.surveyed(id) }
        })
    }

    /// Finds the catalog stones not believed anywhere: those with a survey pose by ICP from it
    /// first; the rest, and those not found there, by identification among the segments of the latest map that no stone explains —
    /// every size-compatible (segment, stone) pair is localized, and pairs are assigned best
    /// score first, each segment and stone once. Returns (stone, pose, fitness) for each stone
    /// found.
    pub fn survey(&self) -> Result<Vec<(StoneId, Pose, f64)>, LocateError> {
        let segments = self.segments()?;
        let mut found = Vec::new();
        let mut free = Vec::new();
        for k in (0..self.ids.len()).filter(|&k| !self.stones.contains_key(&self.ids[k])) {
            let id = &self.ids[k];
            // A stone with a survey pose is looked for there only: named elsewhere, it would
            // take another stone's segment.
            if self.prior(id).is_none() {
                free.push(k);
                continue;
            }
            match self.locate(id, None) {
                Ok((pose, fit)) => found.push((id.clone(), pose, fit)),
                // Moved since (knocked by the machine's work): identified among the rest.
                Err(e) => {
                    tracing::debug!(stone = id.as_str(), "not where the survey saw it: {e}");
                    free.push(k);
                }
            }
        }
        let explained_here = |c: &Point| {
            found.iter().any(|(id, pose, _): &(StoneId, Pose, f64)| {
                self.stone(id)
                    .is_some_and(|s| (pose.translation.vector - c.coords).xy().norm() < s.bounding_radius() * 0.8)
            })
        };
        let mut pairs: Vec<(f64, usize, usize, Pose)> = Vec::new();
        for (si, seg) in segments.iter().enumerate() {
            // Fragments (a stone's far side seen through a gap) say too little to name a stone.
            if seg.len() < self.params.survey_points
                || self.explained(&seg.centroid, None)
                || explained_here(&seg.centroid)
            {
                continue;
            }
            let cloud = seg.cloud(&self.map);
            let size = cloud.aabb().map_or(0.0, |b| b.extents().norm());
            tracing::debug!(segment = si, points = seg.len(), size, centroid = ?seg.centroid.coords.as_slice(), "survey segment");
            for &k in &free {
                let m = &self.models[k];
                if size > m.diameter * 1.2 {
                    continue;
                }
                let lp = LocalizeParams { refine: 6, ..LocalizeParams::default() };
                if let Ok(l) = localize(&cloud, &m.cloud, &m.index, &lp) {
                    let best = std::iter::once(&l.icp)
                        .chain(l.runner_up.as_ref())
                        .map(|icp| {
                            let pose = icp.t_target_source.inverse();
                            (self.plausible(m, &pose, &cloud, icp.fitness), pose)
                        })
                        .max_by(|a, b| a.0.total_cmp(&b.0));
                    if let Some((score, pose)) = best {
                        pairs.push((score, si, k, pose));
                    }
                }
            }
        }
        pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
        let (mut used_seg, mut used_model) = (Vec::new(), Vec::new());
        for (fit, si, k, pose) in pairs {
            tracing::debug!(segment = si, stone = self.ids[k].as_str(), score = fit, "survey pair");
            if fit < self.params.survey_score || used_seg.contains(&si) || used_model.contains(&k) {
                continue;
            }
            used_seg.push(si);
            used_model.push(k);
            found.push((self.ids[k].clone(), pose, fit));
        }
        Ok(found)
    }

    /// Localizes stone `id` in the latest map and believes it there: from its belief, or
    /// from the pose it was believed at when its belief was dropped ([`Self::last_pose`]); else
    /// (no belief, or not found near it: knocked further than the belief's gate) by the
    /// survey of the stones not believed anywhere, which takes only well-seen segments; else
    /// near where it was last believed, which takes a partial view (a stone rolled in
    /// towards the machine, where the cabin LiDARs see only its top): forgotten there, such a
    /// stone was given up as "not identified in the dump".
    pub fn find(&mut self, id: &StoneId) -> Result<(), LocateError> {
        // Fitted from where it was last believed (a grasp that did not hold it moved it by
        // centimetres): seed 2's b006, let go on the check lift, lay 9 cm from there among
        // other stones and was not identified by its segment.
        if let Some(was) = self.last_pose.get(id).copied()
            && let Some((pose, fit)) = self.fit_from(id, &was)
            && (pose.translation.vector - was.translation.vector).norm() < self.params.prior_gate
        {
            self.apply(Update::Localized(id.clone(), pose, fit));
            return Ok(());
        }
        if self.loose_pose(id).is_some() || self.near.contains_key(id) {
            match self.locate(id, None) {
                Ok((pose, fit)) => {
                    self.apply(Update::Localized(id.clone(), pose, fit));
                    return Ok(());
                }
                Err(e) => {
                    tracing::info!(stone = id.as_str(), "not where it was believed ({e}): identifying it afresh");
                    let was = self.loose_pose(id).map(|p| Point::from(p.translation.vector));
                    self.apply(Update::SetDown(id.clone(), was));
                }
            }
        }
        let found = self.survey()?;
        let named = found.iter().any(|f| f.0 == *id);
        for (sid, pose, fit) in found {
            self.apply(Update::Localized(sid, pose, fit));
        }
        if !named {
            let (pose, fit) = self.locate(id, None)?;
            self.apply(Update::Localized(id.clone(), pose, fit));
        }
        Ok(())
    }

    /// A loose stone's registration score: its fitness, less what the pose gets physically
    /// wrong — a loose stone rests on the ground (its lowest point there), and its top is the
    /// segment's top (the top is what the elevated LiDARs always see). A partial view fits
    /// many stones; these two tell the floating or sunken wrong ones apart.
    fn plausible(&self, m: &Model, pose: &Pose, segment: &PointCloud, fitness: f64) -> f64 {
        let (lo, hi) = m.cloud.points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            let z = (pose * p).z;
            (lo.min(z), hi.max(z))
        });
        let seg_top = segment.points.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max);
        let off = |d: f64| (d.abs() - 0.03).max(0.0);
        fitness - 3.0 * off(lo - self.ground) - 3.0 * off(hi - seg_top)
    }

    /// Whether point `q` lies nearer the surface of a stone believed somewhere (other than
    /// `id`, at its believed pose) than `own`, a squared distance.
    fn nearer_another(&self, id: &StoneId, q: &Point, own: f64) -> bool {
        self.stones.iter().any(|(other, w)| {
            let (Whereabouts::Placed { pose } | Whereabouts::Loose { pose, .. }) = w else { return false };
            let (Some(m), Some(s)) = (self.model(other), self.stone(other)) else { return false };
            other != id
                && (q - Point::from(pose.translation.vector)).norm() < s.bounding_radius() + 0.15
                && m.index.nearest(&pose.inverse_transform_point(q)).1 < own
        })
    }

    /// Whether a point is explained by a stone believed somewhere (other than `except`).
    fn explained(&self, c: &Point, except: Option<&StoneId>) -> bool {
        self.stones.iter().any(|(id, w)| {
            let pose = match w {
                Whereabouts::Loose { pose, .. } | Whereabouts::Placed { pose } => pose,
                Whereabouts::Held => return false,
            };
            Some(id) != except
                && self
                    .stone(id)
                    .is_some_and(|s| (pose.translation.vector - c.coords).xy().norm() < s.bounding_radius() * 0.8)
        })
    }

    /// The map's points that are not stone `id`'s (at `pose`), within `radius` of `centre`.
    pub fn obstacles_around(&self, id: &StoneId, pose: &Pose, centre: &Point, radius: f64) -> Vec<Point> {
        let own = self.model(id);
        self.map
            .points
            .iter()
            .filter(|p| (*p - centre).norm() <= radius)
            .filter(|p| {
                own.is_none_or(|m| {
                    let local = pose.inverse_transform_point(p);
                    m.index.nearest(&local).1.sqrt() > self.params.own_distance
                })
            })
            .copied()
            .collect()
    }

    /// What lies around stone `id` at `pose` for a pick there, within `radius` of `centre`: the
    /// map's points that are not the stone's, and the models of the other loose stones
    /// localized there at their poses — the scanners see a dump stone from above and one side,
    /// and a jaw going down beside it meets the sides they did not see.
    pub fn pick_obstacles(&self, id: &StoneId, pose: &Pose, centre: &Point, radius: f64) -> Vec<Point> {
        let mut points = self.obstacles_around(id, pose, centre, radius);
        for (other, w) in &self.stones {
            let (Whereabouts::Loose { pose: at, .. }, Some(m)) = (w, self.model(other)) else { continue };
            if other == id || (at.translation.vector - centre.coords).norm() > radius + m.diameter {
                continue;
            }
            points.extend(m.cloud.points.iter().map(|p| at * p).filter(|p| (p - centre).norm() <= radius));
        }
        points
    }

    /// The grasp planning case of plan stone `k`, from the beliefs: the stone where it was
    /// localized, its desired pose, the placed stones near it as neighbours, and the map
    /// around both sites.
    pub fn grasp_case(&self, k: usize) -> Result<GraspCase, LocateError> {
        let planned = &self.plan.stones[k];
        let id = &planned.id.value;
        let stone = self.stone(id).ok_or_else(|| LocateError::Unknown(id.as_str().into()))?.clone();
        let pick =
            self.loose_pose(id).ok_or_else(|| LocateError::NotFound(id.as_str().into(), " (not localized)".into()))?;
        let place = planned.t_world_stone();
        let place_c = Point::from(place.translation.vector);
        let neighbours: Vec<(Stone, Pose)> = self
            .stones
            .iter()
            .filter_map(|(other, w)| match w {
                Whereabouts::Placed { pose } if (pose.translation.vector - place_c.coords).norm() < 3.0 => {
                    Some((self.stone(other)?.clone(), *pose))
                }
                _ => None,
            })
            .collect();
        // The map at the desired pose: the ground there, without the slot's own future points
        // (none yet) and without the placed stones (they come as neighbours).
        let map: Vec<Point> = self
            .map
            .points
            .iter()
            .filter(|p| (p.coords - place_c.coords).xy().norm() <= 1.9 && p.z < self.ground + self.params.clearance)
            .copied()
            .collect();
        let pick_c = Point::from(pick.translation.vector);
        let pick_obstacles = self.pick_obstacles(id, &pick, &pick_c, 2.6);
        Ok(GraspCase {
            stone,
            place,
            pick,
            neighbours,
            map,
            pick_obstacles,
            pick_ground: Some(self.ground),
            placement: planned.placement_direction().map(|d| d.into_inner()),
        })
    }
}

/// The direction a stone is lowered into its slot when the plan gives none: straight down.
pub fn default_placement() -> Vector {
    -Vector::z()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grasp::case::resting;
    use crate::wall::scenario::{BuildParams, generate};

    /// A stone planned on one that was deferred waits for it: fetched first, it would find
    /// its seat over a gap and be given up (seed 1's `b007`, on `b005`, which a carry to the
    /// flipping zone had lost from the map).
    #[test]
    fn a_stone_waits_for_a_deferred_stone_under_it() {
        let b = generate(&BuildParams { stones: 3, ..BuildParams::default() }).unwrap();
        let ids: Vec<StoneId> = b.catalog.iter().map(|s| s.id().clone()).take(3).collect();
        let stone = |k: usize| b.catalog.get(&ids[k]).unwrap();
        let under = resting(stone(0), &Pose::translation(5.0, 0.0, 0.0), 0.0);
        let aside = resting(stone(1), &Pose::translation(5.0, 4.0, 0.0), 0.0);
        // The third stone lowered onto the first until less than 2 cm apart.
        let over = (0..600)
            .map(|i| Pose::translation(0.0, 0.0, 3.0 - i as f64 * 0.005) * under)
            .find(|p| crate::physics::gap(stone(2), p, stone(0), &under) < 0.02)
            .unwrap();
        let poses = [under, aside, over];
        let plan = WallPlan::new((0..3).map(|k| PlannedStone::new(ids[k].clone(), &poses[k], None)).collect());
        let mut m = SceneModel::new(b.catalog.clone(), plan, PerceptionParams::default());
        let next = |m: &SceneModel| m.next_pending().map(|s| s.id.value.clone());
        assert!(m.rests_on_pending(2) && !m.rests_on_pending(1) && !m.rests_on_pending(0));
        assert_eq!(next(&m), Some(ids[0].clone()));
        m.apply(Update::Deferred(ids[0].clone()));
        assert_eq!(next(&m), Some(ids[1].clone()), "the stone aside goes first");
        m.apply(Update::Placed(ids[1].clone(), aside));
        assert_eq!(next(&m), Some(ids[0].clone()), "the deferred stone before the one on it");
        m.apply(Update::Failed(ids[0].clone(), "not found".into()));
        assert!(!m.rests_on_pending(2));
        assert_eq!(next(&m), Some(ids[2].clone()), "given up under it: its turn comes");
    }

    #[test]
    fn the_update_rule_keeps_each_stones_outcome_with_its_belief() {
        let b = generate(&BuildParams { stones: 2, ..BuildParams::default() }).unwrap();
        let mut m = SceneModel::new(b.catalog.clone(), b.wall.plan.clone(), PerceptionParams::default());
        let id = m.plan.stones[0].id.value.clone();
        let (loose, desired) = (Pose::translation(1.0, -5.0, 0.3), m.plan.stones[0].t_world_stone());
        assert_eq!(m.prior(&id), m.catalog.surveyed(&id), "untouched: the survey's pose");
        m.apply(Update::Localized(id.clone(), loose, 0.9));
        m.apply(Update::Picked(id.clone()));
        // Where it was picked from is kept: should the pick be undone, it is looked for there.
        assert_eq!(m.near.get(&id), Some(&Point::new(1.0, -5.0, 0.3)));
        assert_eq!(m.prior(&id), None, "held, and touched: no survey pose any more");
        m.apply(Update::Placed(id.clone(), desired));
        assert_eq!(m.outcomes[0], Outcome::Placed);
        assert_eq!(m.next_pending().map(|s| s.id.value.clone()), Some(m.plan.stones[1].id.value.clone()));
        // Found loose (a placement that failed its check): not in the wall.
        m.apply(Update::Localized(id.clone(), loose, 0.8));
        assert_eq!(m.outcomes[0], Outcome::Pending);
        // Not found where it was placed (a driver resumed from an older snapshot): pending.
        m.apply(Update::Placed(id.clone(), desired));
        m.apply(Update::SetDown(id.clone(), None));
        assert_eq!(m.outcomes[0], Outcome::Pending);
        assert!(!m.stones.contains_key(&id) && !m.near.contains_key(&id));
        // A stone given up stays given up, wherever it is seen.
        m.apply(Update::Failed(id.clone(), "why".into()));
        m.apply(Update::Localized(id.clone(), loose, 0.8));
        m.apply(Update::Placed(id.clone(), desired));
        assert!(matches!(&m.outcomes[0], Outcome::Failed(w) if w == "why"));
        assert_eq!(m.stones.get(&id), Some(&Whereabouts::Placed { pose: desired }), "in the wall as built");
        // Another stone lying against it is beside the wall; one a hand's breadth off its face,
        // though within its bounding radius, is not, nor is one in the dump.
        let other = m.plan.stones[1].id.value.clone();
        let (a, b) = (m.stone(&id).unwrap(), m.stone(&other).unwrap());
        let r = a.bounding_radius() + b.bounding_radius();
        let slid = |gap: f64| {
            (0..600)
                .map(|i| Pose::translation(r + 0.5 - i as f64 * 0.005, 0.0, 0.0) * desired)
                .find(|p| crate::physics::gap(b, p, a, &desired) < gap)
                .unwrap()
        };
        assert_eq!(m.placed_beside(&other, &slid(0.03)), Some(&id));
        let off_its_face = slid(0.2);
        assert!((off_its_face.translation.vector - desired.translation.vector).norm() < r + 0.1);
        assert_eq!(m.placed_beside(&other, &off_its_face), None);
        let apart = Pose::translation(desired.translation.x + r + 0.5, desired.translation.y, 0.3);
        assert_eq!(m.placed_beside(&other, &apart), None);
        assert_eq!(m.placed_beside(&id, &desired), None, "not beside itself");
    }

    /// A map of `stone` lying at `truth` on flat ground at z = 0, as vertical rays every 2 cm
    /// see it from above: its top and the ground around it.
    fn seen_from_above(stone: &Stone, truth: &Pose) -> PointCloud {
        use cairn_drivers::geometry::convert::{to_glam_point, to_glam_pose, to_glam_vector};
        use parry3d::query::{Ray, RayCast};
        let mesh = crate::grasp::closure::ray_mesh(stone.mesh()).unwrap();
        let (pose, c) = (to_glam_pose(truth), truth.translation.vector);
        let mut points = Vec::new();
        for i in -60..=60 {
            for j in -60..=60 {
                let (x, y) = (c.x + i as f64 * 0.02, c.y + j as f64 * 0.02);
                let ray = Ray::new(to_glam_point(&Point::new(x, y, 5.0)), to_glam_vector(&-Vector::z()));
                let z = mesh.cast_ray(&pose, &ray, 10.0, true).map_or(0.0, |t| 5.0 - t as f64);
                points.push(Point::new(x, y, z));
            }
        }
        PointCloud { points, ..Default::default() }
    }

    /// [`seen_from_above`] of several stones, around `centre`.
    fn heap_seen_from_above(stones: &[(&Stone, Pose)], centre: &Point) -> PointCloud {
        use cairn_drivers::geometry::convert::{to_glam_point, to_glam_pose, to_glam_vector};
        use parry3d::query::{Ray, RayCast};
        let meshes: Vec<_> = stones
            .iter()
            .map(|(s, pose)| (crate::grasp::closure::ray_mesh(s.mesh()).unwrap(), to_glam_pose(pose)))
            .collect();
        let mut points = Vec::new();
        for i in -80..=80 {
            for j in -80..=80 {
                let (x, y) = (centre.x + i as f64 * 0.02, centre.y + j as f64 * 0.02);
                let ray = Ray::new(to_glam_point(&Point::new(x, y, 5.0)), to_glam_vector(&-Vector::z()));
                let t = meshes.iter().filter_map(|(m, pose)| m.cast_ray(pose, &ray, 10.0, true)).fold(5.0, f32::min);
                points.push(Point::new(x, y, 5.0 - t as f64));
            }
        }
        PointCloud { points, ..Default::default() }
    }

    /// A stone whose grasp did not hold it (its belief dropped, as `ExecuteGrasp` drops it)
    /// and that lies a few centimetres from where it was, against another stone of the heap
    /// — one segment for the two, too big to be either — is found fitted from its last pose.
    #[test]
    fn a_stone_a_grasp_let_go_in_a_heap_is_found_from_where_it_was() {
        let b = generate(&BuildParams { stones: 3, ..BuildParams::default() }).unwrap();
        let ids: Vec<StoneId> = b.catalog.iter().map(|s| s.id().clone()).collect();
        for (k, id) in ids.iter().enumerate() {
            let other = &ids[(k + 1) % ids.len()];
            let mut m = SceneModel::new(b.catalog.clone(), b.wall.plan.clone(), PerceptionParams::default());
            let (stone, beside) = (m.stone(id).unwrap().clone(), m.stone(other).unwrap().clone());
            let lying = |s: &Stone, x: f64, yaw: f64| {
                let r = nalgebra::UnitQuaternion::from_axis_angle(&Vector::z_axis(), yaw)
                    * cairn_drivers::scene::lying_flat(s, 0.3);
                let lowest = s.mesh().vertices().iter().map(|v| (r * v).z).fold(f64::INFINITY, f64::min);
                Pose::from_parts(nalgebra::Translation3::new(x, 3.0, -lowest), r)
            };
            let believed = lying(&stone, 2.0, 0.0);
            // Pushed 8 cm towards its neighbour and turned 6°; the neighbour's near side 5 cm
            // from its own.
            let truth = lying(&stone, 2.08, 6f64.to_radians());
            let reach = |s: &Stone, pose: &Pose, dir: f64| {
                s.mesh().vertices().iter().map(|v| dir * (pose * v).x).fold(f64::NEG_INFINITY, f64::max)
            };
            let mut neighbour = lying(&beside, 0.0, 0.0);
            let gap = reach(&stone, &truth, 1.0) + 0.05 + reach(&beside, &neighbour, -1.0);
            neighbour.translation.vector.x = gap;
            m.apply(Update::Localized(id.clone(), believed, 0.9));
            m.apply(Update::Localized(other.clone(), neighbour, 0.9));
            m.apply(Update::SetDown(id.clone(), Some(Point::from(believed.translation.vector))));
            let centre = Point::new(2.5, 3.0, 0.0);
            m.apply(Update::Scanned(heap_seen_from_above(&[(&stone, truth), (&beside, neighbour)], &centre)));
            let joined = m.segments().unwrap().iter().any(|s| {
                let size = s.cloud(&m.map).aabb().map_or(0.0, |b| b.extents().norm());
                size > m.model(id).unwrap().diameter * 1.2
                    && (s.centroid - Point::from(truth.translation.vector)).xy().norm() < 1.0
            });
            assert!(joined, "{}: the two stones are not one segment", id.as_str());
            m.find(id).unwrap_or_else(|e| panic!("{}: {e}", id.as_str()));
            let pose = m.loose_pose(id).unwrap();
            let off = (pose.translation.vector - truth.translation.vector).norm();
            let turned = pose.rotation.angle_to(&truth.rotation).to_degrees();
            assert!(off < 0.02 && turned < 2.0, "{}: found {off:.3} m and {turned:.1}° off", id.as_str());
            assert!(m.last_pose.is_empty());
        }
    }

    #[test]
    fn a_stone_known_only_to_lie_near_a_point_is_found_the_right_way_up() {
        let b = generate(&BuildParams { stones: 3, ..BuildParams::default() }).unwrap();
        for k in 0..b.wall.plan.stones.len() {
            let mut m = SceneModel::new(b.catalog.clone(), b.wall.plan.clone(), PerceptionParams::default());
            let id = m.plan.stones[k].id.value.clone();
            let stone = m.stone(&id).unwrap().clone();
            // Lying flat, and the same turned over (what a flip's drop leaves).
            for over in [0.0, std::f64::consts::PI] {
                let r = cairn_drivers::geometry::Rotation::from_axis_angle(&Vector::x_axis(), over)
                    * cairn_drivers::scene::lying_flat(&stone, 0.4);
                let lowest = stone.mesh().vertices().iter().map(|v| (r * v).z).fold(f64::INFINITY, f64::min);
                let truth = Pose::from_parts(nalgebra::Translation3::new(2.0, 3.0, -lowest), r);
                m.apply(Update::Scanned(seen_from_above(&stone, &truth)));
                m.apply(Update::SetDown(id.clone(), Some(Point::new(2.1, 3.1, 0.5))));
                let (found, _) = m.locate(&id, None).unwrap();
                let (d, a) = (
                    (found.translation.vector - truth.translation.vector).norm(),
                    found.rotation.angle_to(&truth.rotation).to_degrees(),
                );
                assert!(d < 0.05 && a < 10.0, "stone {k}, turned over by {over}: found {d:.3} m, {a:.0}° off");
            }
        }
    }

    /// A stone lost beside a placed one (a slip over the wall) is not found as the placed one:
    /// where the map shows only the placed stone, it is not found at all. (Found so, its next
    /// grasp closes on the wall.)
    #[test]
    fn a_stone_lost_beside_a_placed_one_is_not_found_as_it() {
        let b = generate(&BuildParams { stones: 3, ..BuildParams::default() }).unwrap();
        let mut m = SceneModel::new(b.catalog.clone(), b.wall.plan.clone(), PerceptionParams::default());
        let ids: Vec<StoneId> = b.catalog.iter().map(|s| s.id().clone()).collect();
        for (placed, lost) in [(0, 1), (1, 2), (2, 0)] {
            let (a, lost) = (ids[placed].clone(), ids[lost].clone());
            let stone = m.stone(&a).unwrap().clone();
            let r = cairn_drivers::scene::lying_flat(&stone, 0.3);
            let lowest = stone.mesh().vertices().iter().map(|v| (r * v).z).fold(f64::INFINITY, f64::min);
            let at = Pose::from_parts(nalgebra::Translation3::new(2.0, 3.0, -lowest), r);
            m.stones.clear();
            m.apply(Update::Picked(a.clone()));
            m.apply(Update::Placed(a.clone(), at));
            m.apply(Update::Scanned(seen_from_above(&stone, &at)));
            m.apply(Update::Picked(lost.clone()));
            m.apply(Update::SetDown(lost.clone(), Some(Point::new(2.2, 3.1, 0.5))));
            let found = m.locate(&lost, None);
            assert!(found.is_err(), "{} found as {}: {found:?}", lost.as_str(), a.as_str());
        }
    }

    /// A stone knocked further than its belief's gate, and seen only in part (fewer points
    /// than the survey takes: a stone rolled in towards the machine, its top alone in the
    /// cabin LiDARs' beams), is found near where it was believed, not forgotten.
    #[test]
    fn a_stone_knocked_past_its_belief_and_seen_in_part_is_found_near_it() {
        let b = generate(&BuildParams { stones: 3, ..BuildParams::default() }).unwrap();
        let mut found = 0;
        for id in b.catalog.iter().map(|s| s.id().clone()) {
            let mut m = SceneModel::new(b.catalog.clone(), b.wall.plan.clone(), PerceptionParams::default());
            let stone = m.stone(&id).unwrap().clone();
            let r = cairn_drivers::scene::lying_flat(&stone, 0.3);
            let lowest = stone.mesh().vertices().iter().map(|v| (r * v).z).fold(f64::INFINITY, f64::min);
            let believed = Pose::from_parts(nalgebra::Translation3::new(2.0, 3.0, -lowest), r);
            let truth = Pose::from_parts(nalgebra::Translation3::new(2.7, 3.0, -lowest), r);
            m.apply(Update::Localized(id.clone(), believed, 0.9));
            // The stone's points thinned to about 70, the ground's kept.
            let full = seen_from_above(&stone, &truth);
            let on = full.points.iter().filter(|q| q.z > 0.02).count();
            let every = (on / 70).max(1);
            let mut n = 0;
            let points = full
                .points
                .into_iter()
                .filter(|q| {
                    if q.z <= 0.02 {
                        return true;
                    }
                    n += 1;
                    n % every == 0
                })
                .collect();
            m.apply(Update::Scanned(PointCloud { points, ..Default::default() }));
            let seen = m.segments().unwrap().iter().map(|s| s.len()).max().unwrap_or(0);
            assert!(seen < m.params.survey_points, "{}: {seen} points, enough for the survey", id.as_str());
            if seen < m.params.min_points {
                continue;
            }
            m.find(&id).unwrap_or_else(|e| panic!("{}: {e}", id.as_str()));
            let pose = m.loose_pose(&id).unwrap();
            let off = (pose.translation.vector - truth.translation.vector).norm();
            let turned = pose.rotation.angle_to(&truth.rotation).to_degrees();
            assert!(off < 0.05 && turned < 5.0, "{}: found {off:.3} m and {turned:.1}° off", id.as_str());
            found += 1;
        }
        assert!(found >= 2, "{found} of 3 stones tried");
    }

    /// A placed stone nudged since its placement is believed where the next scan sees it; one
    /// the scan does not show where it was believed keeps its belief.
    #[test]
    fn each_scan_tracks_the_placed_stones_it_sees() {
        let b = generate(&BuildParams { stones: 2, ..BuildParams::default() }).unwrap();
        let mut m = SceneModel::new(b.catalog.clone(), b.wall.plan.clone(), PerceptionParams::default());
        let id = m.plan.stones[0].id.value.clone();
        let stone = m.stone(&id).unwrap().clone();
        let r = cairn_drivers::scene::lying_flat(&stone, 0.3);
        let lowest = stone.mesh().vertices().iter().map(|v| (r * v).z).fold(f64::INFINITY, f64::min);
        let believed = Pose::from_parts(nalgebra::Translation3::new(2.0, 3.0, -lowest), r);
        m.apply(Update::Picked(id.clone()));
        m.apply(Update::Placed(id.clone(), believed));
        // Pushed 4 cm along x and turned 3° about the vertical.
        let nudge = nalgebra::UnitQuaternion::from_axis_angle(&Vector::z_axis(), 3f64.to_radians());
        let truth = Pose::from_parts(nalgebra::Translation3::new(2.04, 3.0, -lowest), nudge * r);
        m.apply(Update::Scanned(seen_from_above(&stone, &truth)));
        let Some(Whereabouts::Placed { pose }) = m.stones.get(&id) else { panic!("not placed") };
        let (d, a) = (
            (pose.translation.vector - truth.translation.vector).norm(),
            pose.rotation.angle_to(&truth.rotation).to_degrees(),
        );
        assert!(d < 0.01 && a < 1.0, "tracked {d:.3} m and {a:.2}° from where it lies");
        assert_eq!(m.outcomes[0], Outcome::Placed, "still placed");
        // A map without it (the ground only): the belief stands.
        let tracked = *pose;
        m.apply(Update::Scanned(PointCloud {
            points: (0..400)
                .map(|i| Point::new(1.0 + (i % 20) as f64 * 0.1, 2.0 + (i / 20) as f64 * 0.1, 0.0))
                .collect(),
            ..Default::default()
        }));
        assert_eq!(m.stones.get(&id), Some(&Whereabouts::Placed { pose: tracked }));
    }

    /// The arm moves over a stone placed since the last scan: the height map holds it.
    #[test]
    fn the_height_map_holds_a_stone_placed_since_the_last_scan() {
        let b = generate(&BuildParams { stones: 2, ..BuildParams::default() }).unwrap();
        let mut m = SceneModel::new(b.catalog.clone(), b.wall.plan.clone(), PerceptionParams::default());
        m.apply(Update::Scanned(PointCloud {
            points: vec![Point::new(0.0, 0.0, 0.0), Point::new(9.0, 9.0, 0.0)],
            ..Default::default()
        }));
        let id = m.plan.stones[0].id.value.clone();
        let desired = m.plan.stones[0].t_world_stone();
        let (x, y) = (desired.translation.x, desired.translation.y);
        assert!(m.height_map().top(x, y, 0.3) < 0.1, "only the ground before");
        m.apply(Update::Picked(id.clone()));
        assert!(m.height_map().top(x, y, 0.3) < 0.1, "held: not in the map");
        m.apply(Update::Placed(id.clone(), desired));
        let top = m.stone(&id).unwrap().mesh().vertices().iter().map(|v| (desired * v).z).fold(0.0, f64::max);
        assert!((m.height_map().top(x, y, 0.3) - top).abs() < 0.05, "placed: its top, {top:.2} m");
    }
}
