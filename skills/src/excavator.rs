//! The excavator's physical skills over a [`MachineClient`]: move the arm along a planned
//! trajectory, open and close the jaws, scan with the LiDARs, pick a stone by a planned grasp
//! and verify the hold, place it, set it down. Every command goes through the driver (which
//! checks it before anything moves); a cancelled skill stops the machine.
//!
//! Time: the client paces the driver ([`cairn_drivers::client::Pacing::Acknowledged`]): the machine's clock runs
//! while a command runs and waits while the skills think, so that machine time measures the
//! machine's work and planning costs none of it.

use crate::kinematics::ArmIk;
use crate::motion::{HeightMap, Load, MotionError, MotionPlanner, Trajectory};
use crate::perception::accumulate::{Capture, SelfFilter, accumulate};
use cairn_drivers::client::{ClientError, MachineClient};
use cairn_drivers::cloud::{PointCloud, SourceLabel};
use cairn_drivers::geometry::{Point, Pose, Vector, xyz_rpy_degrees};
use cairn_drivers::machine::{JointState, MachineDescription};
use cairn_drivers::wire::messages::Action;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Why a skill did not complete.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ActError {
    /// No safe motion exists.
    #[error("motion: {0}")]
    Motion(#[from] MotionError),
    /// The driver refused or aborted a command, or is gone.
    #[error("machine: {0}")]
    Machine(#[from] ClientError),
    /// The skill was halted; the machine was stopped.
    #[error("halted")]
    Halted,
    /// The machine state is unknown (no joint state received).
    #[error("no joint state from the machine")]
    NoState,
    /// The jaws closed on nothing, or the stone is not held after the lift.
    #[error("{0}")]
    NotHeld(String),
    /// Perception failed.
    #[error("perception: {0}")]
    Perception(String),
    /// The set-down met nothing that bears the stone, or what it met bears too little of it
    /// ([`ActParams::release_load_share`]); it is still held.
    #[error("{0}")]
    NoSeat(String),
    /// The stone caught on its way into its slot (the jaws bore far more than its weight:
    /// something pressed down on it) and the arm backed out with it; it is still held.
    #[error("{0}")]
    Caught(String),
    /// The stone caught and could not be backed out (the driver moves no arm under more than
    /// the machine's payload): it was let go where it caught, and the jaws backed off.
    #[error("{0}")]
    LetGo(String),
}

impl ActError {
    /// Whether the skill was cut off rather than failed — halted, or its driver went away —
    /// so that no recovery of its own (a set-down, a release) should follow.
    pub fn interrupted(&self) -> bool {
        matches!(self, ActError::Halted | ActError::Machine(ClientError::DriverLost))
    }
}

/// Polled by long skills: true when they must stop.
pub type Cancelled<'a> = &'a (dyn Fn() -> bool + Sync);

/// A stone in the jaws: which, how it sits in them, what load it gives.
#[derive(Debug, Clone, PartialEq)]
pub struct Held {
    /// `T_tcp_stone` as believed (from the grasp, then in-hand refinement).
    pub t_tcp_stone: Pose,
    /// The load the stone should give, N.
    pub expected_load: f64,
    /// The jaw opening right after closing, m.
    pub closed_opening: f64,
    /// The opening the grasp was planned at, m: at the desired pose the jaws are clear of the
    /// neighbours that wide, so the stone is released by opening no wider.
    pub planned_opening: f64,
    /// Whether the in-hand refinement has measured how the stone sits since the jaws closed
    /// (`closed_opening` is then the opening it was measured at).
    pub refined: bool,
}

/// How much a release opens the jaws beyond where they hold the stone, at most, m: each jaw
/// backs 7.5 cm off its face, enough to back out along the approach past a stone that lay
/// between them. Opening to the planned opening (up to the full 1.8 m) swung the jaws into
/// the neighbours wherever the stone sat in the jaws away from its plan: seed 5's `b009`, set
/// 0.29 m along the jaws from where it was planned and opened from 1.0 m to 1.8 m, pushed two
/// placed stones 10 and 12 cm off their seats.
pub const RELEASE_GAP: f64 = 0.15;

/// Jaws bearing less than this share of a held stone's weight hold none of it.
const EMPTY_SHARE: f64 = 0.1;

/// The set-down stops when the jaws bear more than this many times the stone's weight: the
/// stone caught on its way in (seed 8's `b010`, moved into its slot under a neighbour's edge,
/// read 1.5 MN, and with the driver refusing every motion under more than the machine's
/// payload, the machine stood there for the rest of the build).
const CAUGHT_LOAD: f64 = 2.0;

/// How many gripper states in a row must read the stone borne before the press stops.
const STEADY_READINGS: usize = 3;

/// The opening a release of `held`, holding at `opening`, opens to: [`RELEASE_GAP`] wider,
/// no wider than planned, and at least 5 cm wider.
fn release_opening(held: &Held, opening: f64) -> f64 {
    (opening + RELEASE_GAP).min(held.planned_opening).max(opening + 0.05)
}

/// Why a stone whose jaws still bear `load` of its `expected` weight after the press is not
/// let go in its seat: more than `share` of it is still in the jaws; `None` when the seat
/// bears enough of it.
fn borne_too_little(load: f64, expected: f64, share: f64) -> Option<String> {
    (load > share * expected).then(|| {
        format!(
            "after the press the seat bears only {:.0} % of the stone (the jaws still bear {:.1} kN of {:.1} kN); \
             it was not let go",
            (1.0 - load / expected.max(1e-9)).max(0.0) * 100.0,
            load / 1e3,
            expected / 1e3
        )
    })
}

impl Held {
    /// What hangs below the tool with this stone in the jaws (conservative: the stone's
    /// centre from the TCP plus its bounding radius, whatever the tool's orientation).
    pub fn carry(&self, stone: &cairn_drivers::stone::Stone) -> Load {
        let r = stone.bounding_radius();
        Load { below: self.t_tcp_stone.translation.vector.norm() + r, radius: r + 0.3, opening: self.closed_opening }
    }
}

/// How far the tool lifts to free a jaw that did not open (m).
const UNBLOCK_LIFT: f64 = 0.03;

/// Settings of the physical skills.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActParams {
    /// Clamp force, N (the gripper's full 60 kN: at 30 kN stones gripped off their centre of
    /// mass turned in the jaws on the swing; at 45 kN seed 1's heaviest boulder, 1.25 t,
    /// slipped out on the swing to the in-hand view in three builds of three).
    pub clamp_force: f64,
    /// Lift after closing before the hold is checked, m.
    pub check_lift: f64,
    /// A hold needs at least this share of the expected load.
    pub min_load_share: f64,
    /// How far the stone may give way in the jaws on the check lift, m (each face follows it
    /// by half the change of the opening): past it the stone is set back down and the grasp
    /// counts as not held (the paper's slip: 3 cm relative to the tool). In a 12-seed run, 8
    /// lifts gave way 4–15 cm with the load borne, and 6 of those stones slipped or fell
    /// later: two fell off the carry to the flipping zone and were lost from the map.
    pub lift_give: f64,
    /// Height over the desired pose at which the stone arrives along the placement
    /// direction before the descent straight down, m.
    pub hover_height: f64,
    /// How far past its desired pose the guarded set-down may push a stone that has not met
    /// its seat, m (the held pose is known to a few centimetres).
    pub overshoot: f64,
    /// The set-down's fast descent stops when the load falls below this share of the
    /// expected: the stone has met its seat (at 0.7 a stone touching down on an edge had
    /// turned 30° in the jaws before the set-down stopped).
    pub seated_load_share: f64,
    /// Then the stone is pressed on, at most `press_depth`, until the load falls below this
    /// share: the seat bears the stone before the jaws open (opened at 0.85, a stone dropped
    /// the last millimetres onto its seat, rolled and pushed its neighbours).
    pub pressed_load_share: f64,
    /// How far past the touch the press may go, m (a straight 3 cm stroke takes 2.7 s at the
    /// machine's acceleration limits: slow enough to stop on the load).
    pub press_depth: f64,
    /// How much further down than `overshoot` a stone that has not met its seat is lowered,
    /// guarded, before it is given up as seatless, m: the stone under it lies lower than
    /// believed. A stone still borne by the jaws is never let go there (released so, 5 of
    /// 283 set-downs over the stop-32 builds dropped their stone from up to a metre, and
    /// it rolled off the wall).
    pub seek_depth: f64,
    /// Before the jaws open on a stone, the clamp is eased to this force, N (5 kN, a twelfth
    /// of the clamp): the stone takes its seat under its own weight, the jaws still on it,
    /// instead of at once as they let go. Opened straight from the clamp, seeds 1–12 placed
    /// 52 of 103 stones and left 16 in the wall off their seats; eased first, 58 and 10. On
    /// seeds 13–24, not looked at before, 49 and 50 of 97 placed, 14 left in the wall each:
    /// over the 24, 101 and 108 of 200, a small gain at most.
    pub release_clamp: f64,
    /// A stone is let go in its seat only when, after the press, the jaws bear at most this
    /// share of it (0.5); else it is not let go ([`ActError::NoSeat`]): a seat bearing a
    /// fifth to a half of the stone is the flank of a neighbour or an edge it hangs on, not
    /// a seat. Let go at 0.55–0.8 of its weight (13 of 420 set-downs on a seat over 60
    /// builds), such a stone rolled off and pushed its neighbours: five placed stones moved,
    /// one 1.08 m off the wall (seed 5); others were left 6–13 cm and up to 24° off their seats.
    pub release_load_share: f64,
    /// Wall-time limit on one command beyond its own duration, s.
    pub command_slack: f64,
}

/// What the check lift says of a grasp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LiftCheck {
    /// The jaws bear the stone as they closed on it.
    Held,
    /// They bear less than [`ActParams::min_load_share`] of it.
    Light,
    /// They bear it, but it gave way in them this far (m): past [`ActParams::lift_give`].
    GaveWay(f64),
}

impl ActParams {
    /// The check lift's verdict: the jaws closed to `closed_at` on the ground and `opening`
    /// after the lift, bearing `load` of the `expected` (N). Each jaw face follows the stone
    /// by half the change of the opening.
    pub fn lift_check(&self, closed_at: f64, opening: f64, load: f64, expected: f64) -> LiftCheck {
        let give = (closed_at - opening).abs() / 2.0;
        if load < self.min_load_share * expected {
            LiftCheck::Light
        } else if give > self.lift_give {
            LiftCheck::GaveWay(give)
        } else {
            LiftCheck::Held
        }
    }
}

impl Default for ActParams {
    fn default() -> Self {
        ActParams {
            clamp_force: 60_000.0,
            check_lift: 0.3,
            min_load_share: 0.5,
            lift_give: 0.03,
            overshoot: 0.03,
            hover_height: 0.1,
            seated_load_share: 0.85,
            pressed_load_share: 0.3,
            press_depth: 0.03,
            seek_depth: 0.05,
            release_clamp: 5_000.0,
            release_load_share: 0.5,
            command_slack: 120.0,
        }
    }
}

/// The machine and what the skills need to drive it.
pub struct Excavator {
    /// The connection to the driver.
    pub client: MachineClient,
    /// The machine.
    pub machine: MachineDescription,
    /// Motion planning.
    pub motion: MotionPlanner,
    /// The machine's own points, for scans.
    pub filter: SelfFilter,
    /// Settings.
    pub params: ActParams,
}

impl Excavator {
    /// The skills for `machine` over `client`, with the default motion, self-filter and act
    /// settings; `ik` is shared with the planners that need reach.
    pub fn new(client: MachineClient, machine: MachineDescription, ik: Arc<ArmIk>) -> Result<Self, String> {
        Ok(Excavator {
            client,
            motion: MotionPlanner::new(&machine, ik, crate::motion::MotionParams::default())
                .map_err(|e| e.to_string())?,
            filter: SelfFilter::new(&machine, 0.1).map_err(|e| e.to_string())?,
            machine,
            params: ActParams::default(),
        })
    }

    /// The latest joint state.
    pub fn joints(&self) -> Result<JointState, ActError> {
        let js = self.client.joints().ok_or(ActError::NoState)?;
        let q: Option<Vec<f64>> = self
            .motion
            .ik()
            .joint_names()
            .iter()
            .map(|n| js.name.iter().position(|m| m == n).and_then(|k| js.position.get(k).copied()))
            .collect();
        q.map(JointState).ok_or(ActError::NoState)
    }

    /// Machine time now, s.
    pub fn now(&self) -> f64 {
        self.client.clock().unwrap_or(0.0)
    }

    /// Runs one command to its end, letting the machine clock run meanwhile; stops the
    /// machine when `cancelled` turns true. Returns the machine time it took.
    pub fn execute(&self, action: Action, expected: f64, cancelled: Cancelled<'_>) -> Result<f64, ActError> {
        self.execute_until(action, expected, 0.2, &|| false, cancelled).map(|(t, _)| t)
    }

    /// [`Self::execute`], ended early where `stop` turns true: the machine stops where it is
    /// and that is no error. The machine clock runs at most `lookahead` seconds ahead of what
    /// has been checked (a guard needs it short). Returns the machine time it took and
    /// whether `stop` ended it.
    fn execute_until(
        &self,
        action: Action,
        expected: f64,
        lookahead: f64,
        stop: &dyn Fn() -> bool,
        cancelled: Cancelled<'_>,
    ) -> Result<(f64, bool), ActError> {
        let t0 = self.now();
        let handle = self.client.send(action)?;
        let deadline = Instant::now() + Duration::from_secs_f64(expected.max(0.0) + self.params.command_slack);
        let mut stopped = false;
        loop {
            self.client.acknowledge(self.now() + lookahead);
            match handle.status() {
                Some(s) if s.is_final() => break,
                _ => {}
            }
            if stop() {
                handle.cancel()?;
                stopped = true;
                break;
            }
            if cancelled() {
                let _ = handle.cancel();
                return Err(ActError::Halted);
            }
            if !self.client.driver_alive() {
                return Err(ActError::Machine(ClientError::DriverLost));
            }
            if Instant::now() > deadline {
                let _ = handle.cancel();
                return Err(ActError::Machine(ClientError::Timeout(
                    Duration::from_secs_f64(expected + self.params.command_slack),
                    format!("command {}", handle.id),
                )));
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        match handle.wait(Duration::from_secs(1)) {
            Err(ClientError::Aborted { .. }) if stopped => {}
            r => r?,
        }
        // Let the state after the command arrive (the joint and gripper states follow it).
        let end = self.now();
        self.client.acknowledge(end + 0.1);
        let _ = self.client.wait_until(end + 0.05, Duration::from_secs(5));
        Ok((self.now() - t0, stopped))
    }

    /// Follows a trajectory.
    pub fn follow(&self, traj: &Trajectory, cancelled: Cancelled<'_>) -> Result<f64, ActError> {
        if traj.duration() <= 0.0 {
            return Ok(0.0);
        }
        let ros = traj.to_ros(self.motion.ik().joint_names());
        self.execute(Action::Trajectory(ros), traj.duration(), cancelled)
    }

    /// Opens the jaws to `aperture` (clamped to the gripper's).
    pub fn open(&self, aperture: f64, cancelled: Cancelled<'_>) -> Result<f64, ActError> {
        let a = aperture.min(self.machine.gripper.max_aperture.value);
        self.execute(Action::Open { aperture: a }, 5.0, cancelled)
    }

    /// Closes the jaws with the clamp force.
    pub fn close(&self, cancelled: Cancelled<'_>) -> Result<f64, ActError> {
        self.execute(Action::Close { force: self.params.clamp_force }, 5.0, cancelled)
    }

    /// Moves the arm to `q` (its turn and rotator the short way round) in joint space:
    /// directly when that stays clear of the map (the scan views, parking), else by way of a
    /// lift and a transit at a safe height.
    pub fn move_joints(
        &self,
        q: &JointState,
        map: &HeightMap,
        carry: Load,
        cancelled: Cancelled<'_>,
    ) -> Result<f64, ActError> {
        let q0 = self.joints()?;
        // A fixed pose the site has grown into since it was chosen is taken higher: the scan
        // view over the wall and the parking pose hold the tool 1.85 m up over it, and once the
        // wall stands that high, the via move there would lower the open jaws into its top
        // course (its last strokes, straight down to the pose, are not checked against the
        // map; the jaws went 0.29 m into a 1.9 m wall in a planner-level trial), and the next
        // move, allowed the depth it starts at, could drag them along it.
        let asked = q;
        let q = self.motion.clear_above(asked, map, carry)?;
        if q != *asked {
            let up = self.motion.tcp(&q)?.translation.z - self.motion.tcp(asked)?.translation.z;
            tracing::debug!(up, "the pose asked for meets the map: taken higher");
        }
        // The same pose the short way round: a view asked for at turn −2.2 from a turn of 2.5
        // is met at 4.08, not by a turn the long way (the via move ends at 4.08 anyway, and
        // its last leg swung the lowered arm a whole revolution through the wall).
        let q = &self.motion.unwrap_near(q, &q0);
        let direct = self.motion.time(&[q0.clone(), q.clone()]);
        if self.motion.check(&direct, map, carry, "the move").is_ok() {
            return self.follow(&direct, cancelled);
        }
        let target = self.motion.tcp(q)?;
        let mut traj = match self.motion.via(&q0, &target, Some(-Vector::z()), map, carry, false) {
            Ok(t) => t,
            Err(e) => {
                // No lift from here (the arm set a stone down far out and low, where neither a
                // straight lift nor the boom alone raises the tool): fold the arm first — boom,
                // dipper and telescope as the target holds them — if that never takes the tool
                // below where it starts, then the rest clear of the map. Without this the
                // machine stays where it is, and every later skill fails on the same lift.
                let mut mid = q0.clone();
                for j in 1..=3.min(q.0.len() - 1) {
                    mid.0[j] = q.0[j];
                }
                let fold = self.motion.time(&[q0.clone(), mid.clone()]);
                let rest = self.motion.time(&[mid, q.clone()]);
                if !self.motion.never_lower(&fold, 0.02)? || self.motion.check(&rest, map, carry, "the move").is_err() {
                    return Err(e.into());
                }
                return self.follow(&fold.then(rest), cancelled);
            }
        };
        // The via move ends at the pose, maybe with the arm's redundancy resolved otherwise;
        // end exactly at the requested joints when the way there is clear too.
        let end = traj.end().cloned().unwrap_or(q0);
        let last = self.motion.time(&[end, q.clone()]);
        if self.motion.check(&last, map, carry, "the move").is_ok() {
            traj = traj.then(last);
        }
        self.follow(&traj, cancelled)
    }

    /// The jaw angle now, from the reported opening (the nearest angle within the jaws'
    /// limits: opened past the rated aperture, they are at their outer limit).
    pub fn jaw_angle(&self) -> f64 {
        let g = &self.machine.gripper;
        let [lo, hi] = g.jaw_angle_limits.value;
        let opening = self.client.gripper().map_or(0.0, |s| s.opening);
        if opening >= g.aperture_at(hi).min(g.max_aperture.value) {
            return hi;
        }
        g.angle_for_aperture(opening.max(g.aperture_at(lo)).max(0.0)).unwrap_or(lo)
    }

    /// Scans: the arm LiDAR and the cabin LiDARs at each of `views` (joint states the arm
    /// moves to in turn), merged into one world map without the machine's own points, voxel
    /// `voxel`.
    pub fn scan(
        &self,
        views: &[JointState],
        map: &HeightMap,
        voxel: f64,
        cancelled: Cancelled<'_>,
    ) -> Result<(PointCloud, f64), ActError> {
        let mut captures = Vec::new();
        let mut machine_time = 0.0;
        // Up first from a low tool (the retreat after a placement, beside the stone just set
        // down): the move to the first view is checked at the tool only, and a direct one from
        // down there swung the arm through the wall (a placed stone flung 14 m in one build).
        let q0 = self.joints()?;
        let tcp = self.motion.tcp(&q0)?.translation.vector;
        let safe = map.top(tcp.x, tcp.y, Load::EMPTY.radius) + Load::EMPTY.below + self.motion.params.clearance;
        if tcp.z < safe
            && let Ok(up) = self.motion.raise(&q0, safe)
        {
            machine_time += self.follow(&up, cancelled)?;
        }
        let lidars: Vec<String> = self.machine.lidars.iter().map(|l| l.name.value.clone()).collect();
        for (k, q) in views.iter().enumerate() {
            machine_time += self.move_joints(q, map, Load::EMPTY, cancelled)?;
            let q_now = self.joints()?;
            let jaw = self.jaw_angle();
            // The roto-tilt and gripper are bigger than the boxes the self-filter knows: at a
            // scan view (tool high, nothing in the jaws) drop everything near the tool.
            let tcp = Point::from(self.motion.tcp(&q_now)?.translation.vector);
            for (l, name) in lidars.iter().enumerate() {
                self.client.acknowledge(self.now() + 0.2);
                let (cloud, t_world_sensor, _) = self.client.scan(name, Duration::from_secs(20))?;
                let cloud = cloud.filtered(|_, p| (p - tcp).norm() > 1.6);
                let label = SourceLabel((k * lidars.len() + l).min(u16::MAX as usize) as u16);
                captures.push(Capture {
                    cloud: cloud.transformed(&t_world_sensor.inverse()),
                    t_world_sensor,
                    joints: q_now.clone(),
                    jaw_angle: jaw,
                    label,
                });
            }
        }
        let map = accumulate(&captures, self.motion.kinematics(), &self.filter, voxel)
            .map_err(|e| ActError::Perception(e.to_string()))?;
        Ok((map, machine_time))
    }

    /// Picks the stone at `t_world_stone` by the grasp `t_stone_grasp` (opening `aperture`):
    /// open to `approach` (the planner's approach opening), move there (lift, transit,
    /// pre-grasp, approach), close, lift `check_lift` and check the load. `mass` is the
    /// stone's, kg.
    #[allow(clippy::too_many_arguments)] // the grasp's parts, each once
    pub fn pick(
        &self,
        t_world_stone: &Pose,
        t_stone_grasp: &Pose,
        aperture: f64,
        approach: f64,
        mass: f64,
        map: &HeightMap,
        cancelled: Cancelled<'_>,
    ) -> Result<(Held, f64), ActError> {
        // Plan the whole approach before anything moves: an unreachable pre-grasp costs no
        // machine time.
        let q0 = self.joints()?;
        let target = t_world_stone * t_stone_grasp;
        let traj = self.motion.via(&q0, &target, None, map, Load::EMPTY, true)?;
        let mut time = self.open(approach.max(aperture), cancelled)?;
        time += self.follow(&traj, cancelled)?;
        // The tool may have turned half a turn about the approach (the symmetric gripper).
        let t_world_tcp = self.motion.tcp(&self.joints()?)?;
        time += self.close(cancelled)?;
        let g = self.client.gripper().ok_or(ActError::NoState)?;
        tracing::debug!(?g, tcp = ?t_world_tcp.translation.vector, want = ?target.translation.vector, "closed");
        if g.opening < 0.05 {
            return Err(ActError::NotHeld(format!("the jaws closed to {:.3} m: nothing between them", g.opening)));
        }
        let closed_at = g.opening;
        let up = Pose::translation(0.0, 0.0, self.params.check_lift) * t_world_tcp;
        let lift = self.motion.straight(&self.joints()?, &up, "the check lift")?;
        time += self.follow(&lift, cancelled)?;
        let expected = mass * 9.81;
        let g = self.client.gripper().ok_or(ActError::NoState)?;
        tracing::debug!(?g, "after the check lift");
        let held = Held {
            t_tcp_stone: t_world_tcp.inverse() * t_world_stone,
            expected_load: expected,
            closed_opening: g.opening,
            planned_opening: aperture,
            refined: false,
        };
        match self.params.lift_check(closed_at, g.opening, g.load, expected) {
            LiftCheck::Held => {}
            LiftCheck::Light => {
                return Err(ActError::NotHeld(format!(
                    "after the lift the load is {:.1} kN of the {:.1} kN expected",
                    g.load / 1e3,
                    expected / 1e3
                )));
            }
            LiftCheck::GaveWay(give) => {
                // Turning or sliding in the jaws, the stone is set back where it was picked,
                // not carried off to fall somewhere on the swing: down to where the jaws
                // closed, stopped as the ground takes it (it hangs lower in them than it was).
                if let Ok(down) = self.motion.straight(&self.joints()?, &t_world_tcp, "the set-back") {
                    let set =
                        || self.client.gripper().is_some_and(|g| g.load < self.params.seated_load_share * expected);
                    let ros = down.to_ros(self.motion.ik().joint_names());
                    self.execute_until(Action::Trajectory(ros), down.duration(), 0.03, &set, cancelled)?;
                }
                return Err(ActError::NotHeld(format!(
                    "on the check lift the stone gave way {:.0} mm in the jaws (at most {:.0} mm)",
                    give * 1e3,
                    self.params.lift_give * 1e3
                )));
            }
        }
        Ok((held, time))
    }

    /// Whether the stone is still in the jaws as it was: the load at least the share of the
    /// expected, and the stone within `tolerance` of where it was closed on relative to the
    /// tool — seen as the opening: the jaws close symmetrically about the TCP, so where the
    /// stone gives way each face follows it by half the change of the opening. Before the
    /// in-hand refinement has measured how the stone sits, the load alone: the refinement
    /// finds where a stone that turned in the jaws on the lift sits now, and a slip there set
    /// held stones down in front of the cabin (8 of 30 slips over fifteen builds were such, with
    /// the whole load in the jaws).
    pub fn holding(&self, held: &Held, tolerance: f64) -> bool {
        self.client.gripper().is_some_and(|g| {
            self.bears(held, g.load) && (!held.refined || (g.opening - held.closed_opening).abs() / 2.0 <= tolerance)
        })
    }

    /// Whether a load `load` (N) is enough of `held`'s expected load for the jaws to bear it:
    /// at least [`ActParams::min_load_share`] of it.
    pub fn bears(&self, held: &Held, load: f64) -> bool {
        load >= self.params.min_load_share * held.expected_load
    }

    /// The set-down's way points for the held stone's `t_world_place`, arriving along the
    /// placement direction `n`: where the TCP hovers with the stone `hover_height` above its
    /// place (reached along `n`), and where the straight descent from there ends, `overshoot`
    /// below the place. The last of the way is straight down whatever `n` is: set down along a
    /// slanted `n`, a stone held a few centimetres low met the ground short of its seat on an
    /// edge, and fell over when let go.
    fn set_down_path(&self, held: &Held, t_world_place: &Pose) -> (Pose, Pose) {
        let p = &self.params;
        let up = |h: f64| Pose::translation(0.0, 0.0, h) * t_world_place * held.t_tcp_stone.inverse();
        (up(p.hover_height), up(-p.overshoot))
    }

    /// Carries the held stone to the pre-place pose of `t_world_place`: `pre_distance` back
    /// against `placement` (the direction it moves into its slot) from the hover over it, by
    /// lift and transit.
    pub fn carry_to_pre_place(
        &self,
        held: &Held,
        t_world_place: &Pose,
        placement: Vector,
        map: &HeightMap,
        carry: Load,
        cancelled: Cancelled<'_>,
    ) -> Result<f64, ActError> {
        let n = placement.try_normalize(1e-9).unwrap_or(-Vector::z());
        let (hover, end) = self.set_down_path(held, t_world_place);
        let pre = Pose::from_parts((-n * self.motion.params.pre_distance).into(), Default::default()) * hover;
        let q0 = self.joints()?;
        // Check the final strokes are possible before carrying the stone anywhere.
        let q_pre = self.motion.solve_near(&pre, &q0, false, "the pre-place pose")?;
        let path = self.motion.line(&q_pre, &hover, "the way into the slot")?;
        self.motion.line(path.last().unwrap_or(&q_pre), &end, "the set-down")?;
        let traj = self.motion.via(&q0, &pre, Some(n), map, carry, false)?;
        self.follow(&traj, cancelled)
    }

    /// From the pre-place pose: moves the stone along the placement direction to hover over
    /// its place, then straight down, guarded: the descent runs to `overshoot` past the place
    /// and stops where the seat takes the stone's weight (set down blind, a stone that met its
    /// seat or a neighbour early was pushed on by the arm and turned 40° in the jaws); then
    /// presses it on, at most `press_depth`, until the seat bears all but `pressed_load_share`
    /// of it (a stone that slid off what it met goes on down). Then releases it and backs out;
    /// a stone the seat then bears too little of is not released ([`ActError::NoSeat`]).
    /// A stone that has met no seat by then is lowered `seek_depth` further; one the seat
    /// still does not bear is not released: [`ActError::NoSeat`], the stone still held.
    pub fn set_in_place(&self, held: &Held, t_world_place: &Pose, cancelled: Cancelled<'_>) -> Result<f64, ActError> {
        self.lower_and_release(held, t_world_place, true, cancelled)
    }

    /// A flip's release: lowered as [`Excavator::set_in_place`] lowers, but let go where the
    /// descent ends whether or not anything bears the stone. The flip's release is raised
    /// until the jaws clear the ground, and the stone drops the rest of the way into its
    /// intermediate pose; held for want of a seat there, every flip of seeds 1–12 that came
    /// to its release was set down elsewhere.
    pub fn release_in_air(
        &self,
        held: &Held,
        t_world_release: &Pose,
        cancelled: Cancelled<'_>,
    ) -> Result<f64, ActError> {
        self.lower_and_release(held, t_world_release, false, cancelled)
    }

    /// The set-down of [`Excavator::set_in_place`]; with `seat` false, without the seek.
    fn lower_and_release(
        &self,
        held: &Held,
        t_world_place: &Pose,
        seat: bool,
        cancelled: Cancelled<'_>,
    ) -> Result<f64, ActError> {
        let (hover, end) = self.set_down_path(held, t_world_place);
        let seated =
            || self.client.gripper().is_some_and(|g| g.load < self.params.seated_load_share * held.expected_load);
        if seated() {
            return Err(ActError::NotHeld("the stone is not in the jaws before the set-down".into()));
        }
        let caught = || self.client.gripper().is_some_and(|g| g.load > CAUGHT_LOAD * held.expected_load);
        let guarded = |to: &Pose, what: &'static str| -> Result<(f64, bool), ActError> {
            let q = self.joints()?;
            let stroke = self.motion.straight(&q, to, what)?;
            let ros = stroke.to_ros(self.motion.ik().joint_names());
            let (t, stopped) = self.execute_until(
                Action::Trajectory(ros),
                stroke.duration(),
                0.03,
                &|| seated() || caught(),
                cancelled,
            )?;
            if caught() {
                return Err(self.free_caught(held, &self.motion.tcp(&q)?, what, cancelled));
            }
            Ok((t, stopped))
        };
        if tracing::enabled!(tracing::Level::DEBUG) {
            let believed = self.joints().ok().and_then(|q| self.motion.tcp(&q).ok()).map(|t| t * held.t_tcp_stone);
            tracing::debug!(believed = ?believed.map(|b| xyz_rpy_degrees(&b)), "set-down begins (the stone as believed held)");
        }
        let (mut time, mut met) = guarded(&hover, "the way into the slot")?;
        let mut touched = false;
        // Down to the end, each touch pressed on; a stone that slid off what it met (its load
        // whole again after the press: an edge of a neighbour, met on the way in) goes on down.
        for _ in 0..3 {
            if !met {
                if self.motion.tcp(&self.joints()?)?.translation.z <= end.translation.z + 0.005 {
                    break;
                }
                let (t, stopped) = guarded(&end, "the set-down")?;
                time += t;
                if !stopped {
                    break;
                }
            }
            time += self.press_on_seat(held, cancelled)?;
            if seated() {
                touched = true;
                break;
            }
            tracing::debug!("the stone slid off what it met: on down");
            met = false;
        }
        if seat && !seated() {
            // Nothing bore it down to `overshoot` past its place: lower, guarded, a little
            // further, and give it up there if still nothing does.
            let deeper = Pose::translation(0.0, 0.0, -self.params.seek_depth) * end;
            let (t, stopped) = guarded(&deeper, "the seek for the seat")?;
            time += t;
            if stopped {
                time += self.press_on_seat(held, cancelled)?;
            }
            touched = seated();
            if !touched {
                let load = self.client.gripper().map_or(0.0, |g| g.load);
                return Err(ActError::NoSeat(format!(
                    "the stone met no seat down to {:.0} mm below its place (the jaws still bear {:.1} kN of \
                     {:.1} kN); it was not let go",
                    (self.params.overshoot + self.params.seek_depth) * 1e3,
                    load / 1e3,
                    held.expected_load / 1e3
                )));
            }
        }
        if seat {
            let load = self.client.gripper().map_or(0.0, |g| g.load);
            if let Some(why) = borne_too_little(load, held.expected_load, self.params.release_load_share) {
                return Err(ActError::NoSeat(why));
            }
        }
        // (A log only: a failed joint read must not keep the stone from being released.)
        let believed = self.joints().ok().and_then(|q| self.motion.tcp(&q).ok()).map(|t| t * held.t_tcp_stone);
        let off = believed.map(|b| b.translation.vector - t_world_place.translation.vector);
        tracing::debug!(
            touched,
            load = self.client.gripper().map(|g| g.load),
            above = off.map(|o| o.z),
            aside = off.map(|o| o.xy().norm()),
            turned = believed.map(|b| b.rotation.angle_to(&t_world_place.rotation).to_degrees()),
            believed = ?believed.map(|b| xyz_rpy_degrees(&b)),
            "set-down ended (the stone as believed held, against its place)"
        );
        if !seat {
            // Let go in the air, the jaws open at once and all the way: eased first, or opened
            // only by the release gap, the stone slides out along the plates and they turn it
            // as it falls. Flips flown in the simulator's world (`flip_drops_land_where_planned`
            // in tests/reorient.rs), the stone where the plan has it in the jaws, landed within
            // 10 cm and 10° of the intermediate pose in 0 of 10 scenes eased and opened by the
            // gap, 1 eased and opened all the way, 5 opened at once all the way; dropped with
            // no jaws near, in 10 of 10.
            time += self.open_and_retreat(self.machine.gripper.max_aperture.value, cancelled)?;
            return Ok(time);
        }
        let opening = self.client.gripper().map_or(0.0, |g| g.opening);
        time += self.release_and_retreat(release_opening(held, opening), cancelled)?;
        Ok(time)
    }

    /// The answer to a stone caught on `what`, a stroke from `start`: back out to `start`
    /// with it ([`ActError::Caught`]); where that cannot be done (the driver refuses to move
    /// the arm under the load, or it is still caught there), let it go where it is and back
    /// the jaws off ([`ActError::LetGo`]). Errors of the recovery itself are returned as they
    /// are (a halt stays a halt).
    fn free_caught(&self, held: &Held, start: &Pose, what: &str, cancelled: Cancelled<'_>) -> ActError {
        let load = || self.client.gripper().map_or(0.0, |g| g.load);
        let why = format!(
            "the stone caught on {what} (the jaws bore {:.0} kN, its weight {:.1} kN)",
            load() / 1e3,
            held.expected_load / 1e3
        );
        tracing::warn!("{why}");
        let backed = self
            .joints()
            .and_then(|q| Ok(self.motion.straight(&q, start, "the way back out")?))
            .and_then(|stroke| self.follow(&stroke, cancelled));
        match backed {
            Err(e) if e.interrupted() => return e,
            Ok(_) if load() <= CAUGHT_LOAD * held.expected_load => {
                return ActError::Caught(format!("{why}; backed out, still held"));
            }
            Ok(_) => tracing::debug!(load = load(), "still caught after backing out: let go"),
            Err(e) => tracing::debug!("no backing out ({e}): let go"),
        }
        let opening = self.client.gripper().map_or(0.0, |g| g.opening);
        match self.release_and_retreat(release_opening(held, opening), cancelled) {
            Ok(_) => ActError::LetGo(format!("{why}; it was let go there")),
            Err(e) => e,
        }
    }

    /// The press after the touch: straight down until the seat bears all but
    /// `pressed_load_share` of the stone over [`STEADY_READINGS`] gripper states in a row, or
    /// `press_depth` is gone. The load is read from contact forces, which flicker as the
    /// stone meets its seat: stopped by the first low reading, 38 of 264 set-downs over 40
    /// builds ended with 30 % or more of the stone still in the jaws (so stopped, 2 of 80
    /// over ten builds).
    fn press_on_seat(&self, held: &Held, cancelled: Cancelled<'_>) -> Result<f64, ActError> {
        let p = &self.params;
        let q = self.joints()?;
        let tcp = self.motion.tcp(&q)?;
        let down = Pose::from_parts((tcp.translation.vector - Vector::z() * p.press_depth).into(), tcp.rotation);
        let Ok(stroke) = self.motion.straight(&q, &down, "the press on the seat") else {
            tracing::debug!("no press: the arm cannot go straight down");
            return Ok(0.0);
        };
        let below = std::cell::Cell::new((None, 0usize));
        let borne = || {
            let Some(g) = self.client.gripper() else { return false };
            let (last, n) = below.get();
            let stamp = Some((g.stamp.sec, g.stamp.nanosec));
            if last != stamp {
                let n = if g.load < p.pressed_load_share * held.expected_load { n + 1 } else { 0 };
                below.set((stamp, n));
            }
            below.get().1 >= STEADY_READINGS
        };
        let ros = stroke.to_ros(self.motion.ik().joint_names());
        let (t, _) = self.execute_until(Action::Trajectory(ros), stroke.duration(), 0.03, &borne, cancelled)?;
        if tracing::enabled!(tracing::Level::DEBUG) {
            let depth =
                self.joints().ok().and_then(|q| self.motion.tcp(&q).ok()).map(|t| tcp.translation.z - t.translation.z);
            let load = self.client.gripper().map(|g| g.load);
            tracing::debug!(?depth, ?load, expected = held.expected_load, "pressed on the seat");
        }
        Ok(t)
    }

    /// Eases a clamp above [`ActParams::release_clamp`] down to it, the jaws still on the
    /// stone: the stone settles into its seat under its own weight before the jaws let go.
    /// Nothing is done when the jaws clamp nothing (closing them then could take hold of
    /// whatever is between them).
    fn ease_clamp(&self, cancelled: Cancelled<'_>) -> Result<f64, ActError> {
        let ease = self.params.release_clamp;
        match self.client.gripper() {
            Some(g) if g.clamp_force > 1.5 * ease => {
                tracing::debug!(from = g.clamp_force, to = ease, "clamp eased before the jaws open");
                self.execute(Action::Close { force: ease }, 5.0, cancelled)
            }
            _ => Ok(0.0),
        }
    }

    /// Opens the jaws 0.3 m wider than they are now (where nothing is known about what is
    /// beside them) and retreats.
    pub fn release_wide_and_retreat(&self, cancelled: Cancelled<'_>) -> Result<f64, ActError> {
        let opening = self.client.gripper().map_or(0.0, |g| g.opening);
        self.release_and_retreat(opening + 0.3, cancelled)
    }

    /// Eases the clamp, opens the jaws to `opening` and backs out along the approach by the
    /// pre-distance, then up.
    pub fn release_and_retreat(&self, opening: f64, cancelled: Cancelled<'_>) -> Result<f64, ActError> {
        let time = self.ease_clamp(cancelled)?;
        Ok(time + self.open_and_retreat(opening, cancelled)?)
    }

    /// Opens the jaws to `opening` and backs out along the approach by the pre-distance, then
    /// up.
    fn open_and_retreat(&self, opening: f64, cancelled: Cancelled<'_>) -> Result<f64, ActError> {
        let mut time = self.open(opening, cancelled)?;
        let reached = || self.client.gripper().map_or(0.0, |g| g.opening);
        tracing::debug!(asked = opening, reached = reached(), "opened");
        if reached() < opening.min(self.machine.gripper.max_aperture.value) - 0.03 {
            // A jaw is held (a plate pressed on the ground or against the stone): backing out
            // now drags the stone along. Lift the tool a little off what holds it and open
            // again.
            let q = self.joints()?;
            let tcp = self.motion.tcp(&q)?;
            let up = Pose::from_parts((tcp.translation.vector + Vector::z() * UNBLOCK_LIFT).into(), tcp.rotation);
            if let Ok(traj) = self.motion.straight(&q, &up, "the lift off a held jaw") {
                time += self.follow(&traj, cancelled)?;
                time += self.open(opening, cancelled)?;
            }
            tracing::debug!(asked = opening, reached = reached(), "opened again after a lift");
        }
        let q = self.joints()?;
        let tcp = self.motion.tcp(&q)?;
        let back = tcp.rotation * Vector::x() * -self.motion.params.pre_distance;
        let out = Pose::from_parts((tcp.translation.vector + back + Vector::z() * 0.3).into(), tcp.rotation);
        // Back out along the approach; where the arm cannot, straight up.
        let traj = match self.motion.straight(&q, &out, "the retreat") {
            Ok(t) => t,
            Err(_) => self.motion.raise(&q, tcp.translation.z + 0.8)?,
        };
        time += self.follow(&traj, cancelled)?;
        Ok(time)
    }

    /// The answer to a slip: what is left of `held` in the jaws is set down below the tool
    /// ([`Excavator::set_down`]); jaws the stone has left (bearing under a tenth of it) are
    /// opened where they are and backed out, not lowered. Lowered empty after a slip on the
    /// swing to the wall, they came down on it and pushed three placed stones 7–45 cm off
    /// their seats (seed 8), and the wall fell.
    pub fn let_go_after_slip(
        &self,
        held: &Held,
        lowest_below_tcp: f64,
        ground_z: f64,
        cancelled: Cancelled<'_>,
    ) -> Result<f64, ActError> {
        if self.client.gripper().is_some_and(|g| g.load < EMPTY_SHARE * held.expected_load) {
            tracing::debug!("the stone has left the jaws: opened where they are");
            return self.release_wide_and_retreat(cancelled);
        }
        self.set_down(lowest_below_tcp, ground_z, cancelled)
    }

    /// Lowers the held stone straight down until it rests near the ground (`ground_z` below
    /// its lowest point) and releases it: the answer to a slip or a failed placement.
    pub fn set_down(&self, lowest_below_tcp: f64, ground_z: f64, cancelled: Cancelled<'_>) -> Result<f64, ActError> {
        let tcp = self.motion.tcp(&self.joints()?)?;
        let z = ground_z + lowest_below_tcp + 0.03;
        let mut time = 0.0;
        if tcp.translation.z > z {
            let down =
                Pose::from_parts(nalgebra::Translation3::new(tcp.translation.x, tcp.translation.y, z), tcp.rotation);
            if let Ok(traj) = self.motion.straight(&self.joints()?, &down, "the set-down") {
                match self.follow(&traj, cancelled) {
                    Ok(t) => time += t,
                    // Under more than the machine's payload (the stone caught on something)
                    // the driver moves no arm: let it go where it is rather than hold it
                    // there for good.
                    Err(e) if self.refused_for_overload(&e) => {
                        tracing::warn!("the set-down was refused ({e}): let go where it is");
                    }
                    Err(e) => return Err(e),
                }
            }
        }
        time += self.release_wide_and_retreat(cancelled)?;
        Ok(time)
    }

    /// Whether the jaws bear more than the machine's payload (its driver then refuses every
    /// arm motion).
    pub fn overloaded(&self) -> bool {
        self.client.gripper().is_some_and(|g| g.load > self.machine.payload_max.value * 9.81)
    }

    /// Whether `e` is the driver refusing a motion while the jaws bear more than the payload:
    /// no arm motion will be taken until the load is let go.
    pub fn refused_for_overload(&self, e: &ActError) -> bool {
        matches!(e, ActError::Machine(ClientError::Rejected { .. })) && self.overloaded()
    }

    /// Stops the machine now (a halted skill).
    pub fn stop(&self) {
        if let Ok(h) = self.client.send(Action::Stop) {
            let _ = h.wait(Duration::from_millis(500));
        }
    }

    /// Whether the driver answers: a fresh clock within `timeout`.
    pub fn alive(&self, timeout: Duration) -> bool {
        let t = self.now();
        self.client.acknowledge(t + 0.2);
        self.client.wait_until(t + 0.01, timeout).is_ok()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_stone_that_gives_way_on_the_check_lift_is_not_held() {
        let p = super::ActParams::default();
        let w = 10_000.0;
        use super::LiftCheck::*;
        // Jaws that close 1.2 cm on the lift (each face 6 mm): held, as 157 of 169 lifts were.
        assert_eq!(p.lift_check(0.700, 0.688, w, w), Held);
        assert_eq!(p.lift_check(0.700, 0.712, 0.6 * w, w), Held);
        // 4 cm a face, either way: given way, though the jaws bear it all.
        let GaveWay(give) = p.lift_check(0.958, 0.878, w, w) else { panic!() };
        assert!((give - 0.04).abs() < 1e-9);
        assert!(matches!(p.lift_check(0.60, 0.70, 1.2 * w, w), GaveWay(_)));
        // Too light is too light, however the jaws moved.
        assert_eq!(p.lift_check(0.958, 0.5, 0.3 * w, w), Light);
        assert_eq!(p.lift_check(0.7, 0.7, 0.0, w), Light);
    }

    use super::*;

    #[test]
    fn a_stone_is_let_go_only_where_the_seat_bears_most_of_it() {
        let share = ActParams::default().release_load_share;
        assert_eq!(borne_too_little(0.0, 10_000.0, share), None);
        assert_eq!(borne_too_little(4_900.0, 10_000.0, share), None);
        let why = borne_too_little(7_000.0, 10_000.0, share).unwrap();
        assert!(
            why.contains("bears only 30 %") && why.contains("7.0 kN of 10.0 kN") && why.contains("not let go"),
            "{why}"
        );
        // A load above the weight (the press read high): nothing borne, not let go.
        assert!(borne_too_little(12_000.0, 10_000.0, share).unwrap().contains("bears only 0 %"));
    }

    #[test]
    fn a_release_opens_a_little_and_never_wider_than_planned() {
        let held = |planned| Held {
            t_tcp_stone: Pose::identity(),
            expected_load: 1.0,
            closed_opening: 1.0,
            planned_opening: planned,
            refined: true,
        };
        assert!((release_opening(&held(1.8), 1.0) - 1.15).abs() < 1e-12, "not to the planned 1.8 m");
        assert!((release_opening(&held(1.1), 1.0) - 1.1).abs() < 1e-12, "no wider than planned");
        assert!((release_opening(&held(0.9), 1.0) - 1.05).abs() < 1e-12, "always a little");
    }
}
