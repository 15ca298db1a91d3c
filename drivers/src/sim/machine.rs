//! The simulated machine's own state, stepped in simulated time: the arm as a kinematic chain
//! following a checked trajectory exactly (the safety check has bounded its rates), and the
//! jaws moving at their rate towards an aperture. Commands come in through [`SimMachine::apply`]
//! and their outcomes go out as feedback. Pure: no zenoh, no threads.

use crate::machine::{JointState, Kinematics, MachineDescription};
use crate::safety::{self, ArmPlan, Workspace};
use crate::wire::messages::{Action, Mode, Status};

/// Jaw angular rate, rad/s (HEAP's gripper closes in about 2 s).
pub const JAW_RATE: f64 = 0.8;

/// A command being executed.
#[derive(Debug, Clone)]
struct Running<T> {
    id: u64,
    started: f64,
    what: T,
}

/// What the jaws are doing.
#[derive(Debug, Clone, Copy, PartialEq)]
enum JawGoal {
    /// Towards this angle.
    Angle(f64),
    /// Closing with at most this clamp force, N.
    Clamp(f64),
}

/// The simulated machine.
pub struct SimMachine {
    machine: MachineDescription,
    kin: Kinematics,
    workspace: Workspace,
    /// Joint positions.
    pub q: JointState,
    /// Jaw angle, rad (outward positive).
    pub jaw: f64,
    /// Clamp force the jaws exert, N (0 without an object between them).
    pub clamp_force: f64,
    /// Vertical load on the gripper, N.
    pub load: f64,
    arm: Option<Running<ArmPlan>>,
    jaws: Option<Running<JawGoal>>,
    estopped: bool,
    commander_lost: bool,
}

/// Feedback to send: (command id, status).
pub type Said = Vec<(u64, Status)>;

impl SimMachine {
    /// The machine at rest in `q` with the jaws open.
    pub fn new(machine: MachineDescription, q: JointState) -> Result<Self, String> {
        let kin = machine.kinematics().map_err(|e| e.to_string())?;
        kin.check_limits(&q).map_err(|e| format!("initial state: {e}"))?;
        let jaw = machine.gripper.jaw_angle_limits.value[1];
        Ok(SimMachine {
            machine,
            kin,
            workspace: Workspace::default(),
            q,
            jaw,
            clamp_force: 0.0,
            load: 0.0,
            arm: None,
            jaws: None,
            estopped: false,
            commander_lost: false,
        })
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
        let mode = if self.estopped {
            Mode::EStopped
        } else if self.commander_lost {
            Mode::CommanderLost
        } else if active != 0 {
            Mode::Moving
        } else {
            Mode::Ready
        };
        (mode, active)
    }

    /// Current aperture between the jaw tips, m.
    pub fn aperture(&self) -> f64 {
        self.machine.gripper.aperture_at(self.jaw)
    }

    /// Handles a command at simulated time `now`; returns the feedback it causes.
    pub fn apply(&mut self, id: u64, action: &Action, now: f64) -> Said {
        let mut said = Vec::new();
        let reject = |why: String| vec![(id, Status::Rejected(why))];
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
                match safety::check_trajectory(&self.machine, &self.kin, &self.workspace, &self.q, self.load, t) {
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
                self.start_jaws(id, JawGoal::Clamp(*force), now, &mut said);
            }
            Action::Open { aperture } => match safety::check_open(&self.machine, *aperture) {
                Err(why) => return reject(why),
                Ok(angle) => self.start_jaws(id, JawGoal::Angle(angle), now, &mut said),
            },
        }
        said
    }

    fn start_jaws(&mut self, id: u64, goal: JawGoal, now: f64, said: &mut Said) {
        if let Some(old) = self.jaws.take() {
            said.push((old.id, Status::Aborted(format!("replaced by {id}"))));
        }
        said.push((id, Status::Accepted));
        self.jaws = Some(Running { id, started: now, what: goal });
    }

    /// Stops every motion where it is; running commands are aborted with `why`.
    pub fn halt(&mut self, why: &str, said: &mut Said) {
        if let Some(r) = self.arm.take() {
            said.push((r.id, Status::Aborted(why.into())));
        }
        if let Some(r) = self.jaws.take() {
            said.push((r.id, Status::Aborted(why.into())));
        }
    }

    /// Marks the commander lost (halting everything) or back.
    pub fn set_commander_lost(&mut self, lost: bool, said: &mut Said) {
        if lost && !self.commander_lost {
            self.halt("commander lost", said);
        }
        self.commander_lost = lost;
    }

    /// Advances to simulated time `now` (after a step of `dt`); `progress` asks for progress
    /// feedback of running commands.
    pub fn step(&mut self, now: f64, dt: f64, progress: bool, said: &mut Said) {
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
        if let Some(r) = &self.jaws {
            let [lo, _] = self.machine.gripper.jaw_angle_limits.value;
            let target = match r.what {
                JawGoal::Angle(a) => a,
                JawGoal::Clamp(_) => lo,
            };
            let step = JAW_RATE * dt;
            self.jaw += (target - self.jaw).clamp(-step, step);
            if (self.jaw - target).abs() < 1e-9 {
                said.push((r.id, Status::Succeeded));
                self.jaws = None;
            } else if progress {
                said.push((r.id, Status::Progress(((now - r.started) * JAW_RATE / 1.6).clamp(0.0, 0.99))));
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
        SimMachine::new(m, JointState(vec![0.0, -0.8, 1.2, 0.5, 0.6, 0.0, 0.0])).unwrap()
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
            m.step(k as f64 * 0.01, 0.01, false, &mut said);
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
        m.step(0.5, 0.5, false, &mut said);
        let said = m.apply(3, &Action::EStop, 0.5);
        assert_eq!(said[0], (2, Status::Aborted("e-stop".into())));
        assert!(matches!(m.apply(4, &turn(0.0, 2.0), 0.6)[0].1, Status::Rejected(_)));
        assert_eq!(m.mode().0, Mode::EStopped);
        m.apply(5, &Action::Resume, 0.7);
        assert_eq!(m.apply(6, &turn(0.0, 2.0), 0.7)[0], (6, Status::Accepted));
        assert_ne!(m.q, q0);
    }
}
