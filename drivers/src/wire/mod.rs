//! The wire: what the tick engine and a driver say to each other over zenoh.
//!
//! - [`cdr`]: CDR little-endian encoding with the 4-byte encapsulation header ROS 2 uses, and
//!   decoding that rejects malformed bytes with an error (never a panic);
//! - [`ros`]: the standard ROS 2 messages we carry with their exact layouts
//!   (sensor_msgs/JointState, sensor_msgs/PointCloud2, geometry_msgs/PoseStamped,
//!   trajectory_msgs/JointTrajectory, rosgraph_msgs/Clock), so that zenoh-bridge-ros2dds can
//!   carry them into a ROS 2 graph;
//! - [`messages`]: our own messages (commands, feedback, gripper state, heartbeat), each with
//!   a version field;
//! - [`action`]: the ROS 2 action and controller messages the hardware bridge speaks
//!   (control_msgs/FollowJointTrajectory as zenoh-bridge-ros2dds maps actions, GripperCommand);
//! - [`keys`]: the key expressions under `cairn/<machine>/...`.
//!
//! docs/protocol.md is the reference: every key, who publishes or answers it, its message and
//! its rate.

pub mod action;
pub mod cdr;
pub mod keys;
pub mod messages;
pub mod ros;

pub use cdr::{WireError, decode, encode};
