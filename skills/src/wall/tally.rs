//! What happened during a build, grasp by grasp, for the report's tables: every grasp
//! attempt with what it was for, its normalized costs and how it ended; each placement's
//! measured error; the machine time per activity; the planner's time per call.

use cairn_drivers::stone::StoneId;
use serde::Serialize;

/// What a grasp is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum AttemptKind {
    /// Into the wall.
    Placement,
    /// To the flipping zone.
    ToZone,
    /// Turning the stone over in the zone.
    Flip,
}

/// How a grasp attempt ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum AttemptOutcome {
    /// Lifted and held; still in the jaws.
    Held,
    /// Not held after closing and the check lift.
    NotHeld,
    /// Released at its wall pose.
    Released,
    /// Released where it was carried (flipping zone, intermediate pose).
    Moved,
    /// Lifted, but the placement was not executed; set down.
    OutOfWall,
    /// Slipped between closing and release.
    Slipped,
    /// Released at its wall pose, but the check found it out of tolerance (or not at all).
    Misplaced,
    /// Halted before it ended.
    Halted,
}

/// One grasp attempt.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Attempt {
    /// The stone.
    #[serde(serialize_with = "id")]
    pub stone: StoneId,
    /// What for.
    pub kind: AttemptKind,
    /// Rank of the grasp in its planning call (0: the best).
    pub rank: usize,
    /// Normalized costs (align, enc, dist): each over its mean across the call's ranked grasps.
    pub costs: [f64; 3],
    /// How it ended.
    pub outcome: AttemptOutcome,
}

fn id<S: serde::Serializer>(id: &StoneId, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(id.as_str())
}

/// Machine time by activity, s.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct MachineTime {
    /// Scanning.
    pub scan: f64,
    /// Approach, close, check lift.
    pub grasp: f64,
    /// In-hand refinement.
    pub refine: f64,
    /// Transit, set-down, release, retreat.
    pub place: f64,
    /// Recovery (set-downs after slips, parking).
    pub recover: f64,
}

impl MachineTime {
    /// All of it.
    pub fn total(&self) -> f64 {
        self.scan + self.grasp + self.refine + self.place + self.recover
    }
}

/// A measured placement.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlacementCheck {
    /// The stone.
    #[serde(serialize_with = "id")]
    pub stone: StoneId,
    /// Distance from the desired pose, m (as localized).
    pub distance: f64,
    /// Angle from the desired pose, rad (as localized).
    pub angle: f64,
}

/// The tally of a build.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Tally {
    /// Every grasp attempt, in order.
    pub attempts: Vec<Attempt>,
    /// Placement checks, in order.
    pub checks: Vec<PlacementCheck>,
    /// Machine time.
    pub machine_time: MachineTime,
    /// Wall time of each planning call, s.
    pub planner_seconds: Vec<f64>,
    /// Times the driver went away and came back (the site was found out again each time).
    pub restarts: usize,
    #[serde(skip)]
    open: Option<usize>,
}

impl Tally {
    /// A grasp closed on its stone (or failed to): the attempt stays open while it is held.
    pub fn open(&mut self, a: Attempt) {
        let held = a.outcome == AttemptOutcome::Held;
        self.attempts.push(a);
        self.open = held.then_some(self.attempts.len() - 1);
    }

    /// The held attempt ends.
    pub fn close(&mut self, outcome: AttemptOutcome) {
        if let Some(k) = self.open.take() {
            self.attempts[k].outcome = outcome;
        }
    }

    /// The held stone slipped.
    pub fn mark_slip(&mut self) {
        self.close(AttemptOutcome::Slipped);
    }

    /// The last released placement of `id` failed its check.
    pub fn misplaced(&mut self, id: &StoneId) {
        if let Some(a) =
            self.attempts.iter_mut().rev().find(|a| a.stone == *id && a.outcome == AttemptOutcome::Released)
        {
            a.outcome = AttemptOutcome::Misplaced;
        }
    }

    /// The last released placement of `id` was undone (the driver restarted from a snapshot
    /// older than it): it counts as halted, not as a placement.
    pub fn undone(&mut self, id: &StoneId) {
        if let Some(a) =
            self.attempts.iter_mut().rev().find(|a| a.stone == *id && a.outcome == AttemptOutcome::Released)
        {
            a.outcome = AttemptOutcome::Halted;
        }
    }

    /// A placement was measured.
    pub fn record_placement(&mut self, id: &StoneId, distance: f64, angle: f64) {
        self.checks.push(PlacementCheck { stone: id.clone(), distance, angle });
    }

    /// Attempts whose stone was lifted and held (every outcome but "not held").
    pub fn succeeded(&self) -> usize {
        self.attempts.iter().filter(|a| a.outcome != AttemptOutcome::NotHeld).count()
    }

    /// Attempts that ended so.
    pub fn count(&self, kind: Option<AttemptKind>, outcome: AttemptOutcome) -> usize {
        self.attempts.iter().filter(|a| kind.is_none_or(|k| a.kind == k) && a.outcome == outcome).count()
    }

    /// Whether stone `id` was turned over in the flipping zone: a flip set it down there. A
    /// stone dropped on the way to the zone, then placed from where it fell, was not.
    pub fn reoriented(&self, id: &StoneId) -> bool {
        self.attempts
            .iter()
            .any(|a| a.stone == *id && a.kind == AttemptKind::Flip && a.outcome == AttemptOutcome::Moved)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_undone_placement_counts_as_halted_not_placed() {
        let id: StoneId = "b1".parse().unwrap();
        let mut t = Tally::default();
        let a =
            |outcome| Attempt { stone: id.clone(), kind: AttemptKind::Placement, rank: 0, costs: [1.0; 3], outcome };
        t.open(a(AttemptOutcome::Held));
        t.close(AttemptOutcome::Released);
        assert_eq!(t.count(None, AttemptOutcome::Released), 1);
        t.undone(&id);
        assert_eq!(t.count(None, AttemptOutcome::Released), 0);
        assert_eq!(t.count(None, AttemptOutcome::Halted), 1);
        assert_eq!(t.succeeded(), 1, "it was lifted and held all the same");
        // Nothing released: nothing to undo.
        t.undone(&id);
        assert_eq!(t.count(None, AttemptOutcome::Halted), 1);
    }

    #[test]
    fn a_stone_is_reoriented_once_a_flip_set_it_down_not_when_it_fell_on_the_way() {
        let id: StoneId = "b1".parse().unwrap();
        let mut t = Tally::default();
        let a = |kind, outcome| Attempt { stone: id.clone(), kind, rank: 0, costs: [1.0; 3], outcome };
        t.open(a(AttemptKind::ToZone, AttemptOutcome::Held));
        t.close(AttemptOutcome::OutOfWall);
        assert!(!t.reoriented(&id), "dropped on the way to the zone");
        t.open(a(AttemptKind::ToZone, AttemptOutcome::Held));
        t.close(AttemptOutcome::Moved);
        t.open(a(AttemptKind::Flip, AttemptOutcome::NotHeld));
        assert!(!t.reoriented(&id), "in the zone, not yet turned");
        t.open(a(AttemptKind::Flip, AttemptOutcome::Held));
        t.close(AttemptOutcome::Moved);
        assert!(t.reoriented(&id));
        assert!(!t.reoriented(&"b2".parse().unwrap()));
    }
}
