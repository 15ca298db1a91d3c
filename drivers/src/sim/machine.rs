//! The simulated machine, stepped in simulated time: the arm as a kinematic chain following a
//! checked trajectory exactly (the safety check has bounded its rates), in a physical world
//! ([`super::world::SimWorld`]) where the jaws are motors and the stones are bodies. Commands
//! come in through [`SimMachine::apply`] and their outcomes go out as feedback. No zenoh, no
//! threads.

use super::world::{JawDrive, Part, SimWorld, Surroundings};
use crate::geometry::Pose;
use crate::machine::{JointState, Kinematics, MachineDescription};
use crate::safety::{self, ArmPlan, Workspace};
use crate::stone::Stone;
use crate::wire::messages::{Action, Mode, Status};

/// Longest a jaw command runs, s.
const JAW_TIME_LIMIT: f64 = 6.0;

/// A jaw command ends once the jaws have been still this long (s).
const SETTLE: f64 = 0.15;

/// An opening stopped short of the opening asked ends once the jaws have been still this
/// long (s).
const BLOCKED: f64 = 1.0;

/// A command being executed.
#[derive(Debug, Clone)]
struct Running<T> {
    id: u64,
    started: f64,
    what: T,
}

/// The simulated machine.
pub struct SimMachine {
    machine: MachineDescription,
    kin: Kinematics,
    workspace: Workspace,
    /// Joint positions.
    pub q: JointState,
    /// The physical world.
    pub world: SimWorld,
    arm: Option<Running<ArmPlan>>,
    jaws: Option<Running<JawDrive>>,
    /// Since when the jaws have been still (s), while a jaw command runs.
    still_since: Option<f64>,
    estopped: bool,
    commander_lost: bool,
    /// What of the machine touched which stone or the ground at the last step (logged when
    /// it changes: [`SimWorld::machine_contacts`]).
    touching: Vec<(Part, Option<usize>)>,
    /// What the held stones touched at the last step ([`SimWorld::held_contacts`]).
    held_touching: Vec<(usize, Option<usize>)>,
}

/// A snapshot of the simulated machine and its world, to resume from: the clock, the joint
/// state, the physical world whole (bodies, contacts, joints, solver state), the e-stop latch.
/// Running commands are not kept: a restarted driver starts idle.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct Snapshot {
    /// [`crate::wire::messages::VERSION`] of the build that wrote it.
    pub version: u16,
    /// Simulated time, s.
    pub now: f64,
    /// The joint state.
    pub q: Vec<f64>,
    /// The e-stop latch.
    pub estopped: bool,
    /// The world.
    pub world: SimWorld,
}

/// [`Snapshot`] by reference, for writing without a copy of the world.
#[derive(serde::Serialize)]
struct SnapshotRef<'a> {
    version: u16,
    now: f64,
    q: &'a [f64],
    estopped: bool,
    world: &'a SimWorld,
}

/// Feedback to send: (command id, status).
pub type Said = Vec<(u64, Status)>;

impl SimMachine {
    /// The machine at rest in `q` with the jaws open, in `around` among `stones` (at their
    /// poses), stepping `dt` seconds.
    pub fn new(
        machine: MachineDescription,
        q: JointState,
        around: &Surroundings,
        stones: &[(Stone, Pose)],
        dt: f64,
    ) -> Result<Self, String> {
        let kin = machine.kinematics().map_err(|e| e.to_string())?;
        kin.check_limits(&q).map_err(|e| format!("initial state: {e}"))?;
        let open = machine.gripper.angle_for_aperture(machine.gripper.max_aperture.value * 0.95).unwrap_or(0.0);
        let world = SimWorld::new(&machine, &kin, around, stones, &q, open, dt)?;
        Ok(SimMachine {
            machine,
            kin,
            workspace: Workspace::default(),
            q,
            world,
            arm: None,
            jaws: None,
            still_since: None,
            estopped: false,
            commander_lost: false,
            touching: Vec::new(),
            held_touching: Vec::new(),
        })
    }

    /// A snapshot at simulated time `now`. Running commands go on here; they are not in the
    /// snapshot (a driver resumed from it starts idle).
    pub fn snapshot(&self, now: f64) -> Result<Vec<u8>, String> {
        let snap = SnapshotRef {
            version: crate::wire::messages::VERSION,
            now,
            q: &self.q.0,
            estopped: self.estopped,
            world: &self.world,
        };
        // CBOR, not JSON: rapier's sets hold maps keyed by handle pairs, which JSON cannot
        // write (a snapshot taken while such a map is filled failed: "key must be a string").
        let mut out = Vec::new();
        ciborium::into_writer(&snap, &mut out).map_err(|e| format!("snapshot: {e}"))?;
        Ok(out)
    }

    /// The machine resumed from a snapshot written by [`Self::snapshot`]; returns it and the
    /// snapshot's simulated time.
    pub fn resume(machine: MachineDescription, bytes: &[u8]) -> Result<(Self, f64), String> {
        let snap: Snapshot = ciborium::from_reader(bytes).map_err(|e| format!("snapshot: {e}"))?;
        if snap.version != crate::wire::messages::VERSION {
            return Err(format!(
                "snapshot version {}; this build reads {}",
                snap.version,
                crate::wire::messages::VERSION
            ));
        }
        let kin = machine.kinematics().map_err(|e| e.to_string())?;
        let q = JointState(snap.q);
        kin.check_limits(&q).map_err(|e| format!("snapshot joint state: {e}"))?;
        let m = SimMachine {
            machine,
            kin,
            workspace: Workspace::default(),
            q,
            world: snap.world,
            arm: None,
            jaws: None,
            still_since: None,
            estopped: snap.estopped,
            commander_lost: false,
            touching: Vec::new(),
            held_touching: Vec::new(),
        };
        Ok((m, snap.now))
    }

    /// The description.
    pub fn description(&self) -> &MachineDescription {
        &self.machine
    }

    /// The kinematics.
    pub fn kinematics(&self) -> &Kinematics {
        &self.kin
    }

    /// The mode and the active command id (0 for none).
    pub fn mode(&self) -> (Mode, u64) {
        let active = self.arm.as_ref().map(|r| r.id).or(self.jaws.as_ref().map(|r| r.id)).unwrap_or(0);
        (Mode::of(self.estopped, self.commander_lost, active), active)
    }

    /// Current aperture between the jaws, m.
    pub fn aperture(&self) -> f64 {
        self.world.aperture()
    }

    /// The clamp force the jaws exert, N.
    pub fn clamp_force(&self) -> f64 {
        self.world.clamp_force()
    }

    /// The vertical load on the gripper, N.
    pub fn load(&self) -> f64 {
        self.world.load()
    }

    /// Handles a command at simulated time `now`; returns the feedback it causes.
    pub fn apply(&mut self, id: u64, action: &Action, now: f64) -> Said {
        let mut said = Vec::new();
        let reject = |why: String| vec![(id, Status::Rejected(why))];
        if tracing::enabled!(tracing::Level::DEBUG) {
            // The true pose of a held stone as each command starts: beside the commander's
            // estimate it tells an in-hand error from a stone turned in the jaws by a set-down.
            let ids = self.world.stone_ids();
            for k in self.world.held() {
                let truth = crate::geometry::xyz_rpy_degrees(&self.world.stone_pose(k));
                tracing::debug!(now, id, stone = ids[k].as_str(), ?truth, "held as a command comes in");
            }
        }
        match action {
            Action::EStop => {
                self.halt("e-stop", &mut said);
                self.estopped = true;
                said.push((id, Status::Succeeded));
                return said;
            }
            Action::Resume => {
                self.estopped = false;
                said.push((id, Status::Succeeded));
                return said;
            }
            _ if self.estopped => return reject("the machine is e-stopped; send resume first".into()),
            _ if self.commander_lost => return reject("commander lost: no recent heartbeat".into()),
            Action::Stop => {
                self.halt("stopped", &mut said);
                said.push((id, Status::Succeeded));
            }
            Action::Trajectory(t) => {
                match safety::check_trajectory(&self.machine, &self.kin, &self.workspace, &self.q, self.load(), t) {
                    Err(why) => return reject(why),
                    Ok(plan) => {
                        if let Some(old) = self.arm.take() {
                            said.push((old.id, Status::Aborted(format!("replaced by {id}"))));
                        }
                        said.push((id, Status::Accepted));
                        self.arm = Some(Running { id, started: now, what: plan });
                    }
                }
            }
            Action::Close { force } => {
                if let Err(why) = safety::check_close(&self.machine, *force) {
                    return reject(why);
                }
                self.start_jaws(id, JawDrive::Clamp(*force), now, &mut said);
            }
            Action::Open { aperture } => match safety::check_open(&self.machine, *aperture) {
                Err(why) => return reject(why),
                Ok(angle) => self.start_jaws(id, JawDrive::Angle(angle), now, &mut said),
            },
        }
        said
    }

    fn start_jaws(&mut self, id: u64, drive: JawDrive, now: f64, said: &mut Said) {
        if let Some(old) = self.jaws.take() {
            said.push((old.id, Status::Aborted(format!("replaced by {id}"))));
        }
        said.push((id, Status::Accepted));
        self.world.drive_jaws(drive);
        self.still_since = None;
        self.jaws = Some(Running { id, started: now, what: drive });
    }

    /// Stops every motion where it is; running commands are aborted with `why`.
    pub fn halt(&mut self, why: &str, said: &mut Said) {
        if let Some(r) = self.arm.take() {
            said.push((r.id, Status::Aborted(why.into())));
        }
        if let Some(r) = self.jaws.take() {
            said.push((r.id, Status::Aborted(why.into())));
            // Hold the jaws where they are (a clamp keeps clamping: letting go is not safe).
            if let JawDrive::Angle(_) = r.what {
                self.world.drive_jaws(JawDrive::Angle(self.world.jaw_angle()));
            }
        }
    }

    /// Marks the commander lost (halting everything) or back.
    pub fn set_commander_lost(&mut self, lost: bool, said: &mut Said) {
        if lost && !self.commander_lost {
            self.halt("commander lost", said);
        }
        self.commander_lost = lost;
    }

    /// The aperture the jaws move to at jaw angle `a` (the plates stop at the rated aperture).
    fn asked_aperture(&self, a: f64) -> f64 {
        let g = &self.machine.gripper;
        g.aperture_at(a).clamp(0.0, g.max_aperture.value)
    }

    /// Logs the machine's parts that came to touch a stone since the last step.
    fn log_contacts(&mut self, now: f64) {
        let touching = self.world.machine_contacts();
        let ids = self.world.stone_ids();
        let name = |part: &Part| match part {
            Part::Link(l) => self.kin.link_names()[*l].clone(),
            Part::Palm => self.machine.gripper.link.value.clone(),
            Part::Jaw(k) => format!("jaw {k}"),
        };
        let what = |o: &Option<usize>| o.map_or("the ground", |k| ids[k].as_str());
        for (part, o) in touching.iter().filter(|c| !self.touching.contains(c)) {
            tracing::debug!(now, part = name(part), other = what(o), "the machine touches");
        }
        for (part, o) in self.touching.iter().filter(|c| matches!(c.0, Part::Jaw(_)) && !touching.contains(c)) {
            // The true pose of the stone let go of: set beside where it is localized next, it
            // tells an in-hand error from a stone that moved after its release.
            let truth = o.map(|k| crate::geometry::xyz_rpy_degrees(&self.world.stone_pose(k)));
            tracing::debug!(now, part = name(part), other = what(o), ?truth, "the machine no longer touches");
        }
        self.touching = touching;
        let held = self.world.held_contacts();
        for (stone, other) in held.iter().filter(|c| !self.held_touching.contains(c)) {
            let other = what(other);
            let (stone, t) = (ids[*stone].as_str(), self.world.stone_pose(*stone).translation.vector);
            tracing::debug!(now, stone, other, at = ?[t.x, t.y, t.z], "the held stone touches");
        }
        self.held_touching = held;
    }

    /// Advances to simulated time `now` (one step of the world); `progress` asks for
    /// progress feedback of running commands.
    pub fn step(&mut self, now: f64, progress: bool, said: &mut Said) {
        if let Some(r) = &self.arm {
            let t = now - r.started;
            self.q = r.what.at(t);
            let d = r.what.duration();
            if t >= d {
                said.push((r.id, Status::Succeeded));
                self.arm = None;
            } else if progress {
                said.push((r.id, Status::Progress((t / d).clamp(0.0, 1.0))));
            }
        }
        if let Err(e) = self.world.set_arm(&self.kin, &self.q) {
            tracing::error!("arm pose: {e}");
        }
        self.world.step();
        if tracing::enabled!(tracing::Level::DEBUG) {
            self.log_contacts(now);
        }
        if let Some(r) = &self.jaws {
            // A jaw command ends when the jaws have stopped: at the aperture asked, on a stone,
            // or closed — or, as a gripper controller's goal does, after a time limit (jaws
            // clamped on a stone that rocks on the ground never quite stop; the gripper state
            // says what they hold).
            let moving = self.world.jaws_moving() || now - r.started < SETTLE;
            self.still_since = if moving { None } else { self.still_since.or(Some(now)) };
            // An opening ends at the opening asked; stopped short of it (a plate held by the
            // ground or a stone), only after a longer still time: ended at the first pause, the
            // machine backed out with the plates still on the stone it had let go, and dragged it.
            let still_for = match r.what {
                JawDrive::Angle(a) if (self.world.aperture() - self.asked_aperture(a)).abs() > 0.01 => BLOCKED,
                _ => SETTLE,
            };
            if self.still_since.is_some_and(|t| now - t >= still_for) || now - r.started >= JAW_TIME_LIMIT {
                said.push((r.id, Status::Succeeded));
                self.jaws = None;
                self.still_since = None;
            } else if progress {
                said.push((r.id, Status::Progress(((now - r.started) / 3.0).clamp(0.0, 0.99))));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::ros::JointTrajectory;

    fn machine() -> SimMachine {
        let m = MachineDescription::heap().unwrap();
        SimMachine::new(m, JointState(vec![0.0, -0.8, 1.2, 0.5, 0.6, 0.0, 0.0]), &Surroundings::default(), &[], 0.01)
            .unwrap()
    }

    fn turn(to: f64, secs: f64) -> Action {
        Action::Trajectory(JointTrajectory::to(&["turn"], &[to], secs))
    }

    #[test]
    fn follows_a_trajectory_to_the_end() {
        let mut m = machine();
        assert_eq!(m.apply(1, &turn(0.5, 1.0), 0.0), vec![(1, Status::Accepted)]);
        let mut said = Vec::new();
        for k in 1..=120 {
            m.step(k as f64 * 0.01, false, &mut said);
        }
        assert_eq!(said, vec![(1, Status::Succeeded)]);
        assert!((m.q.0[0] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn refused_commands_move_nothing_and_e_stop_latches() {
        let mut m = machine();
        let q0 = m.q.clone();
        assert!(matches!(m.apply(1, &turn(3.0, 0.5), 0.0)[0].1, Status::Rejected(_)));
        m.apply(2, &turn(0.5, 1.0), 0.0);
        let mut said = Vec::new();
        for k in 1..=50 {
            m.step(k as f64 * 0.01, false, &mut said);
        }
        let said = m.apply(3, &Action::EStop, 0.5);
        assert_eq!(said[0], (2, Status::Aborted("e-stop".into())));
        assert!(matches!(m.apply(4, &turn(0.0, 2.0), 0.6)[0].1, Status::Rejected(_)));
        assert_eq!(m.mode().0, Mode::EStopped);
        m.apply(5, &Action::Resume, 0.7);
        assert_eq!(m.apply(6, &turn(0.0, 2.0), 0.7)[0], (6, Status::Accepted));
        assert_ne!(m.q, q0);
    }
}
