//! Our own messages: commands with an id, the driver's feedback per id, the gripper's and the
//! driver's state, and the commander's heartbeat. Each starts with a version field; a
//! receiver refuses a version it does not speak ([`decode_versioned`]). Enums are encoded as
//! cdr-encoding encodes serde enums: a u32 variant index, then the variant's fields.

use super::ros::{JointTrajectory, Time};
use super::{WireError, decode};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// The protocol version this build speaks.
pub const VERSION: u16 = 1;

/// A message of ours: it carries a version.
pub trait Versioned {
    /// The version field of this message.
    fn version(&self) -> u16;
}

/// Decodes one of our messages and checks its version.
pub fn decode_versioned<T: DeserializeOwned + Versioned>(bytes: &[u8]) -> Result<T, WireError> {
    let m: T = decode(bytes)?;
    if m.version() != VERSION {
        let full = std::any::type_name::<T>();
        let what = full.rsplit("::").next().unwrap_or(full);
        return Err(WireError::Version { what, got: m.version(), want: VERSION });
    }
    Ok(m)
}

macro_rules! versioned {
    ($($t:ty),*) => {$(impl Versioned for $t { fn version(&self) -> u16 { self.version } })*};
}
versioned!(Command, Feedback, GripperState, DriverState, Heartbeat, Truth);

/// A command to the machine.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Command {
    /// [`VERSION`].
    pub version: u16,
    /// Chosen by the commander, unique per commander session; feedback carries it back.
    pub id: u64,
    /// What to do.
    pub action: Action,
}

/// What a command asks for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Action {
    /// Follow a joint trajectory (arm joints by name; times from its start).
    Trajectory(JointTrajectory),
    /// Close the jaws with at most this clamp force (N), until they stall on an object or
    /// close fully.
    Close {
        /// Clamp force limit, N.
        force: f64,
    },
    /// Open the jaws to this aperture (m).
    Open {
        /// Aperture between the jaws, m.
        aperture: f64,
    },
    /// Stop the current motion and hold (not latched).
    Stop,
    /// Emergency stop: stop and hold, and refuse every command until [`Action::Resume`].
    EStop,
    /// Clear a latched e-stop.
    Resume,
}

impl Action {
    /// A short name for logs and feedback.
    pub fn name(&self) -> &'static str {
        match self {
            Action::Trajectory(_) => "trajectory",
            Action::Close { .. } => "close",
            Action::Open { .. } => "open",
            Action::Stop => "stop",
            Action::EStop => "e-stop",
            Action::Resume => "resume",
        }
    }
}

/// The driver's word on a command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Feedback {
    /// [`VERSION`].
    pub version: u16,
    /// The command's id.
    pub id: u64,
    /// The driver's clock when this was said.
    pub stamp: Time,
    /// What it says.
    pub status: Status,
}

/// A command's progress, in the order a driver reports it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Status {
    /// Checked and started.
    Accepted,
    /// Refused before anything moved, with the reason.
    Rejected(String),
    /// Share done, 0 to 1.
    Progress(f64),
    /// Finished as asked.
    Succeeded,
    /// Ended without finishing: stopped, e-stopped, commander lost, or a fault; the reason.
    Aborted(String),
}

impl Status {
    /// Whether no more feedback follows for this command.
    pub fn is_final(&self) -> bool {
        matches!(self, Status::Rejected(_) | Status::Succeeded | Status::Aborted(_))
    }
}

/// The gripper as measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GripperState {
    /// [`VERSION`].
    pub version: u16,
    /// Driver clock.
    pub stamp: Time,
    /// Aperture between the jaws, m.
    pub opening: f64,
    /// Clamp force the jaws exert, N.
    pub clamp_force: f64,
    /// Vertical load on the gripper (the weight of what it holds, and more while it
    /// accelerates), N.
    pub load: f64,
}

/// What the driver is doing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriverState {
    /// [`VERSION`].
    pub version: u16,
    /// Driver clock.
    pub stamp: Time,
    /// The mode.
    pub mode: Mode,
    /// The id of the command being executed, 0 when none.
    pub active: u64,
}

/// The driver's mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Mode {
    /// Idle, accepting commands.
    Ready,
    /// Executing a command.
    Moving,
    /// Stopped and holding because the commander is lost (heartbeat stale or liveliness
    /// gone); commands are accepted again once its heartbeat is back.
    CommanderLost,
    /// Latched emergency stop: only a resume clears it.
    EStopped,
}

impl Mode {
    /// A driver's mode: the e-stop latch first, then a lost commander, then whether a command
    /// (`active`, 0 for none) runs.
    pub fn of(estopped: bool, commander_lost: bool, active: u64) -> Mode {
        if estopped {
            Mode::EStopped
        } else if commander_lost {
            Mode::CommanderLost
        } else if active != 0 {
            Mode::Moving
        } else {
            Mode::Ready
        }
    }
}

/// Ground truth from a simulator, for evaluation only (skills never read it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// [`VERSION`].
    pub version: u16,
    /// Simulated time.
    pub stamp: Time,
    /// Every stone's true pose, `T_world_stone`.
    pub stones: Vec<StoneTruth>,
}

/// One stone's truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StoneTruth {
    /// The stone's catalog id.
    pub id: String,
    /// Its true pose in the world.
    pub pose: super::ros::RosPose,
    /// Whether both jaws touch it.
    pub in_jaws: bool,
}

/// The commander's heartbeat.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Heartbeat {
    /// [`VERSION`].
    pub version: u16,
    /// Increases by one per beat.
    pub seq: u64,
    /// The commander's reading of the machine clock when it beat.
    pub stamp: Time,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::encode;

    #[test]
    fn versions_are_checked() {
        let hb = Heartbeat { version: VERSION, seq: 7, stamp: Time::from_secs(1.25) };
        assert_eq!(decode_versioned::<Heartbeat>(&encode(&hb)).unwrap(), hb);
        let future = Heartbeat { version: VERSION + 1, ..hb };
        assert!(matches!(decode_versioned::<Heartbeat>(&encode(&future)), Err(WireError::Version { got: 2, .. })));
    }

    #[test]
    fn commands_round_trip() {
        for action in
            [Action::Close { force: 2e4 }, Action::Open { aperture: 1.2 }, Action::Stop, Action::EStop, Action::Resume]
        {
            let c = Command { version: VERSION, id: 42, action };
            assert_eq!(decode_versioned::<Command>(&encode(&c)).unwrap(), c);
        }
        let f = Feedback {
            version: VERSION,
            id: 3,
            stamp: Time::default(),
            status: Status::Rejected("boom beyond limit".into()),
        };
        assert_eq!(decode_versioned::<Feedback>(&encode(&f)).unwrap(), f);
        assert!(f.status.is_final() && !Status::Progress(0.5).is_final());
    }
}
