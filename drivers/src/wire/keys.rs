//! The key expressions of one machine, all under `cairn/<machine>/`. docs/protocol.md lists
//! who publishes each, its message and its rate.

use super::WireError;

/// The keys of one machine.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    root: String,
}

impl Keys {
    /// The keys of `machine`: a name of letters, digits, `_` and `-` (one key chunk).
    pub fn new(machine: &str) -> Result<Keys, WireError> {
        if machine.is_empty() || !machine.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
            return Err(WireError::Invalid {
                what: "machine name",
                reason: format!("{machine:?}: use letters, digits, '_' and '-'"),
            });
        }
        Ok(Keys { root: format!("cairn/{machine}") })
    }

    /// `cairn/<machine>`.
    pub fn root(&self) -> &str {
        &self.root
    }

    fn key(&self, tail: &str) -> String {
        format!("{}/{tail}", self.root)
    }

    /// Commands (commander → driver): [`super::messages::Command`].
    pub fn command(&self) -> String {
        self.key("command")
    }
    /// Feedback per command id (driver → commander): [`super::messages::Feedback`].
    pub fn feedback(&self) -> String {
        self.key("feedback")
    }
    /// Joint states at 50 Hz (driver): sensor_msgs/JointState.
    pub fn joint_states(&self) -> String {
        self.key("state/joints")
    }
    /// Gripper state at 50 Hz (driver): [`super::messages::GripperState`].
    pub fn gripper_state(&self) -> String {
        self.key("state/gripper")
    }
    /// Driver mode at 10 Hz and on change (driver): [`super::messages::DriverState`].
    pub fn driver_state(&self) -> String {
        self.key("state/driver")
    }
    /// The machine clock (driver): rosgraph_msgs/Clock.
    pub fn clock(&self) -> String {
        self.key("clock")
    }
    /// The commander's heartbeat at 20 Hz: [`super::messages::Heartbeat`].
    pub fn heartbeat(&self) -> String {
        self.key("heartbeat")
    }
    /// A LiDAR's clouds (driver): sensor_msgs/PointCloud2 in the sensor frame.
    pub fn lidar_points(&self, lidar: &str) -> String {
        self.key(&format!("lidar/{lidar}/points"))
    }
    /// The pose of a LiDAR at each capture, same stamp as its cloud (driver):
    /// geometry_msgs/PoseStamped, `T_world_sensor`.
    pub fn lidar_pose(&self, lidar: &str) -> String {
        self.key(&format!("lidar/{lidar}/pose"))
    }
    /// Queryable (driver): take one scan now; the reply is the PointCloud2, its attachment
    /// the PoseStamped of the sensor at capture.
    pub fn lidar_capture(&self, lidar: &str) -> String {
        self.key(&format!("lidar/{lidar}/capture"))
    }
    /// Ground truth for evaluation only (simulation driver); skills never read it.
    pub fn truth(&self) -> String {
        self.key("eval/truth")
    }
    /// Liveliness token of the driver.
    pub fn driver_alive(&self) -> String {
        self.key("alive/driver")
    }
    /// Liveliness token of the commander.
    pub fn commander_alive(&self) -> String {
        self.key("alive/commander")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_live_under_the_machine() {
        let k = Keys::new("heap").unwrap();
        assert_eq!(k.command(), "cairn/heap/command");
        assert_eq!(k.lidar_capture("arm"), "cairn/heap/lidar/arm/capture");
        assert!(Keys::new("a/b").is_err() && Keys::new("").is_err() && Keys::new("*").is_err());
    }
}
