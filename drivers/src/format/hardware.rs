//! The hardware bridge's configuration: our side's zenoh link, and how the machine's ROS 2
//! controllers appear through zenoh-bridge-ros2dds (key names, the controller's joint names,
//! the gripper joint, the LiDAR topics), and the bridge's timeouts.
//!
//! ```yaml
//! version: 1
//! machine: heap
//! link: {mode: peer, listen: [tcp/127.0.0.1:7447], connect: [tcp/127.0.0.1:7448]}
//! controller:
//!   arm_action: heap/arm_controller/follow_joint_trajectory
//!   joint_states: heap/joint_states
//!   joint_names: {turn: slew_joint}
//!   gripper_command: heap/gripper_controller/command
//!   gripper_state: heap/gripper_controller/joint_states
//!   gripper_joint: jaw_joint
//!   load: heap/gripper/load
//!   estop: heap/estop
//!   lidars: {arm: heap/arm_lidar/points}
//! ```

use super::{At, Checker, Document, check_version};
use crate::machine::MachineDescription;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A hardware bridge configuration file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HardwareConfig {
    /// Format version, 1.
    pub version: At<u32>,
    /// The machine's name in our keys (`cairn/<machine>/...`).
    #[serde(default = "default_machine")]
    pub machine: At<String>,
    /// Our zenoh session (the ROS side is reached through it too: the bridge to ROS 2 is a
    /// zenoh peer or router it connects to).
    #[serde(default)]
    pub link: LinkDoc,
    /// The machine's ROS 2 controllers as zenoh-bridge-ros2dds shows them.
    pub controller: ControllerDoc,
    /// Timeouts.
    #[serde(default)]
    pub timing: TimingDoc,
}

fn default_machine() -> At<String> {
    At::new("heap".into())
}

/// A zenoh session's mode and endpoints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LinkDoc {
    /// `peer` or `client` (of a zenohd router).
    #[serde(default = "default_mode")]
    pub mode: At<String>,
    /// Endpoints to listen on (`tcp/HOST:PORT`).
    #[serde(default)]
    pub listen: Vec<At<String>>,
    /// Endpoints to connect to: the zenoh-bridge-ros2dds, a router.
    #[serde(default)]
    pub connect: Vec<At<String>>,
}

fn default_mode() -> At<String> {
    At::new("peer".into())
}

impl Default for LinkDoc {
    fn default() -> Self {
        LinkDoc { mode: default_mode(), listen: vec![At::new("tcp/127.0.0.1:7447".into())], connect: Vec::new() }
    }
}

impl LinkDoc {
    /// The link configuration (the mode already checked; an unknown one reads as peer).
    pub fn to_link(&self) -> crate::link::LinkConfig {
        crate::link::LinkConfig {
            mode: self.mode.value.parse().unwrap_or(crate::link::LinkMode::Peer),
            listen: self.listen.iter().map(|e| e.value.clone()).collect(),
            connect: self.connect.iter().map(|e| e.value.clone()).collect(),
            ..Default::default()
        }
    }
}

/// The controllers' keys (ROS names as zenoh-bridge-ros2dds maps them: without the leading
/// slash, with its namespace if it has one).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ControllerDoc {
    /// The arm's control_msgs/action/FollowJointTrajectory action.
    pub arm_action: At<String>,
    /// The arm's sensor_msgs/JointState topic.
    pub joint_states: At<String>,
    /// Our joint names → the controller's, where they differ.
    #[serde(default)]
    pub joint_names: BTreeMap<String, At<String>>,
    /// The gripper's control_msgs/msg/GripperCommand topic (position: jaw angle, rad).
    pub gripper_command: At<String>,
    /// The gripper's sensor_msgs/JointState topic (position: jaw angle; effort: clamp force, N).
    pub gripper_state: At<String>,
    /// The gripper joint's name in it.
    pub gripper_joint: At<String>,
    /// The gripper's vertical load, std_msgs/Float64, N (for the payload check).
    pub load: At<String>,
    /// Where a std_msgs/Bool e-stop goes (true on e-stop, false on resume), if the machine
    /// takes one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estop: Option<At<String>>,
    /// Our LiDAR names → their sensor_msgs/PointCloud2 topics (points in the sensor frame).
    #[serde(default)]
    pub lidars: BTreeMap<String, At<String>>,
    /// Clamp force for opening moves, N.
    #[serde(default = "default_open_effort")]
    pub open_effort: At<f64>,
}

fn default_open_effort() -> At<f64> {
    At::new(20_000.0)
}

/// The bridge's timeouts, ms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TimingDoc {
    /// A heartbeat older than this means the commander is lost.
    #[serde(default = "ms250")]
    pub heartbeat_timeout_ms: At<u64>,
    /// Joint states older than this: the machine is not reporting; arm commands are refused.
    #[serde(default = "ms500")]
    pub state_timeout_ms: At<u64>,
    /// How long the controller may take to accept or refuse a goal, or to answer a cancel.
    #[serde(default = "ms2000")]
    pub goal_timeout_ms: At<u64>,
    /// How long a scan waits for the LiDAR's next cloud.
    #[serde(default = "ms2000")]
    pub capture_timeout_ms: At<u64>,
}

fn ms250() -> At<u64> {
    At::new(250)
}
fn ms500() -> At<u64> {
    At::new(500)
}
fn ms2000() -> At<u64> {
    At::new(2000)
}

impl Default for TimingDoc {
    fn default() -> Self {
        TimingDoc {
            heartbeat_timeout_ms: ms250(),
            state_timeout_ms: ms500(),
            goal_timeout_ms: ms2000(),
            capture_timeout_ms: ms2000(),
        }
    }
}

/// A key a user wrote: a valid zenoh key expression without wildcards.
fn check_key(c: &mut Checker<'_>, k: &At<String>, field: &str) {
    if k.value.is_empty() || k.value.starts_with('/') || k.value.ends_with('/') {
        c.error(k, field, format!("`{}`: a key has no leading or trailing `/` and is not empty", k.value));
    } else if k.value.contains(['*', '$', '?', '#']) {
        c.error(k, field, format!("`{}`: a key here names one topic; no wildcards", k.value));
    } else if let Err(e) = zenoh::key_expr::KeyExpr::try_from(k.value.as_str()) {
        c.error(k, field, format!("`{}` is not a key expression: {e}", k.value));
    }
}

impl Document for HardwareConfig {
    fn check(&self, c: &mut Checker<'_>) {
        check_version(c, &self.version);
        if crate::wire::keys::Keys::new(&self.machine.value).is_err() {
            c.error(&self.machine, "machine", format!("`{}` cannot be a key segment", self.machine.value));
        }
        if let Err(e) = self.link.mode.value.parse::<crate::link::LinkMode>() {
            c.error(&self.link.mode, "link.mode", e.to_string());
        }
        for (field, list) in [("link.listen", &self.link.listen), ("link.connect", &self.link.connect)] {
            for e in list {
                if let Err(why) = crate::link::check_endpoint(&e.value) {
                    c.error(e, field, why.to_string());
                }
            }
        }
        if self.link.mode.value == "client" && self.link.connect.is_empty() {
            c.error(&self.link.mode, "link.connect", "a client needs a router to connect to");
        }
        let k = &self.controller;
        let mut seen = std::collections::BTreeSet::new();
        let mut topic = |c: &mut Checker<'_>, key: &At<String>, field: String| {
            check_key(c, key, &field);
            if !seen.insert(key.value.clone()) {
                c.error(key, field, format!("`{}` is used twice", key.value));
            }
        };
        topic(c, &k.arm_action, "controller.arm_action".into());
        topic(c, &k.joint_states, "controller.joint_states".into());
        topic(c, &k.gripper_command, "controller.gripper_command".into());
        topic(c, &k.gripper_state, "controller.gripper_state".into());
        topic(c, &k.load, "controller.load".into());
        if let Some(e) = &k.estop {
            topic(c, e, "controller.estop".into());
        }
        for (name, key) in &k.lidars {
            topic(c, key, format!("controller.lidars.{name}"));
        }
        if k.gripper_joint.value.is_empty() {
            c.error(&k.gripper_joint, "controller.gripper_joint", "empty joint name");
        }
        if !(k.open_effort.value.is_finite() && k.open_effort.value > 0.0) {
            c.error(&k.open_effort, "controller.open_effort", "want a positive force, N");
        }
        let t = &self.timing;
        for (field, v) in [
            ("timing.heartbeat_timeout_ms", &t.heartbeat_timeout_ms),
            ("timing.state_timeout_ms", &t.state_timeout_ms),
            ("timing.goal_timeout_ms", &t.goal_timeout_ms),
            ("timing.capture_timeout_ms", &t.capture_timeout_ms),
        ] {
            if v.value == 0 || v.value > 600_000 {
                c.error(v, field, format!("{} ms: want 1 to 600000", v.value));
            }
        }
    }
}

impl HardwareConfig {
    /// Checks the names against the machine: every renamed joint and every LiDAR exists.
    pub fn check_machine(&self, machine: &MachineDescription, c: &mut Checker<'_>) {
        let joints: Vec<&str> = machine.joints.iter().map(|j| j.name.value.as_str()).collect();
        for (ours, theirs) in &self.controller.joint_names {
            if !joints.contains(&ours.as_str()) {
                c.error(
                    theirs,
                    format!("controller.joint_names.{ours}"),
                    format!("the machine has no joint `{ours}` (joints: {})", joints.join(", ")),
                );
            }
        }
        let lidars: Vec<&str> = machine.lidars.iter().map(|l| l.name.value.as_str()).collect();
        for (ours, key) in &self.controller.lidars {
            if !lidars.contains(&ours.as_str()) {
                c.error(
                    key,
                    format!("controller.lidars.{ours}"),
                    format!("the machine has no LiDAR `{ours}` (LiDARs: {})", lidars.join(", ")),
                );
            }
        }
    }

    /// The controller's name for our joint `ours`.
    pub fn controller_joint<'a>(&'a self, ours: &'a str) -> &'a str {
        self.controller.joint_names.get(ours).map_or(ours, |t| t.value.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "version: 1
controller:
  arm_action: heap/arm_controller/follow_joint_trajectory
  joint_states: heap/joint_states
  joint_names: {turn: slew_joint}
  gripper_command: heap/gripper/command
  gripper_state: heap/gripper/joint_states
  gripper_joint: jaw
  load: heap/gripper/load
  lidars: {arm: heap/arm_lidar/points}
";

    #[test]
    fn a_good_config_reads_with_defaults() {
        let c = HardwareConfig::from_yaml(GOOD, "hw.yaml").unwrap();
        assert_eq!(c.machine.value, "heap");
        assert_eq!(c.timing.heartbeat_timeout_ms.value, 250);
        assert_eq!(c.controller_joint("turn"), "slew_joint");
        assert_eq!(c.controller_joint("boom"), "boom");
        let mut k = Checker::new("hw.yaml");
        c.check_machine(&MachineDescription::heap().unwrap(), &mut k);
        assert!(k.finish(()).is_ok());
    }

    #[test]
    fn bad_keys_names_and_timings_are_reported_where_they_are() {
        let bad = GOOD.replace("heap/gripper/load", "heap/*/load").replace("  lidars: {arm:", "  lidars: {roof:")
            + "timing: {goal_timeout_ms: 0}\n";
        let e = HardwareConfig::from_yaml(&bad, "hw.yaml").unwrap_err().to_string();
        assert!(e.contains("hw.yaml:9:9: controller.load: `heap/*/load`"), "{e}");
        assert!(e.contains("timing.goal_timeout_ms"), "{e}");
        let c: HardwareConfig = super::super::parse_yaml(&bad, "hw.yaml").unwrap();
        let mut k = Checker::new("hw.yaml");
        c.check_machine(&MachineDescription::heap().unwrap(), &mut k);
        let e = k.finish(()).unwrap_err().to_string();
        assert!(e.contains("hw.yaml:10:18: controller.lidars.roof: the machine has no LiDAR `roof`"), "{e}");
        let dup = GOOD.replace("heap/gripper/load", "heap/joint_states");
        let e = HardwareConfig::from_yaml(&dup, "hw.yaml").unwrap_err().to_string();
        assert!(e.contains("used twice"), "{e}");
    }
}
