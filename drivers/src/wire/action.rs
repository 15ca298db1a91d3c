//! The ROS 2 messages the hardware bridge speaks to a machine's controllers through
//! zenoh-bridge-ros2dds: control_msgs/action/FollowJointTrajectory as the bridge maps an
//! action (queries on `<action>/_action/send_goal`, `get_result`, `cancel_goal`; the feedback
//! topic `<action>/_action/feedback`), control_msgs/msg/GripperCommand, and the std_msgs
//! scalars. Layouts are those of ROS 2 Humble/Jazzy (control_msgs 4.x with the component
//! tolerances), checked byte for byte against rosbags in tests/wire.rs.

use super::ros::{Duration, Header, JointTrajectory, JointTrajectoryPoint, Quaternion, RosPoint, Time};
use serde::{Deserialize, Serialize};

/// unique_identifier_msgs/UUID: 16 bytes, a fixed array on the wire (no length).
pub type Uuid = [u8; 16];

/// action_msgs/GoalStatus values (the `status` of a get_result reply).
pub mod goal_status {
    /// Unknown goal.
    pub const UNKNOWN: i8 = 0;
    /// Accepted, not yet executing.
    pub const ACCEPTED: i8 = 1;
    /// Executing.
    pub const EXECUTING: i8 = 2;
    /// Cancel requested, still running.
    pub const CANCELING: i8 = 3;
    /// Finished successfully.
    pub const SUCCEEDED: i8 = 4;
    /// Canceled.
    pub const CANCELED: i8 = 5;
    /// Aborted by the server.
    pub const ABORTED: i8 = 6;
}

/// action_msgs/GoalInfo.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GoalInfo {
    /// The goal.
    pub goal_id: Uuid,
    /// When it was accepted (zero in a cancel request: cancel this goal whatever its time).
    pub stamp: Time,
}

/// control_msgs/JointTolerance.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JointTolerance {
    /// Joint.
    pub name: String,
    /// Position tolerance (0: the controller's default, -1: none).
    pub position: f64,
    /// Velocity tolerance.
    pub velocity: f64,
    /// Acceleration tolerance.
    pub acceleration: f64,
}

/// control_msgs/JointComponentTolerance (for multi-DOF joints).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JointComponentTolerance {
    /// Joint.
    pub joint_name: String,
    /// Component (X_AXIS = 1 … TRANSLATION = 7, ROTATION = 8).
    pub component: u16,
    /// Position tolerance.
    pub position: f64,
    /// Velocity tolerance.
    pub velocity: f64,
    /// Acceleration tolerance.
    pub acceleration: f64,
}

/// geometry_msgs/Transform.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Transform {
    /// Translation (geometry_msgs/Vector3, the same layout as Point).
    pub translation: RosPoint,
    /// Rotation.
    pub rotation: Quaternion,
}

/// geometry_msgs/Twist.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity.
    pub linear: RosPoint,
    /// Angular velocity.
    pub angular: RosPoint,
}

/// trajectory_msgs/MultiDOFJointTrajectoryPoint.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MultiDofPoint {
    /// Transforms, one per joint.
    pub transforms: Vec<Transform>,
    /// Velocities.
    pub velocities: Vec<Twist>,
    /// Accelerations.
    pub accelerations: Vec<Twist>,
    /// From the trajectory's start.
    pub time_from_start: Duration,
}

/// trajectory_msgs/MultiDOFJointTrajectory (we send it empty).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MultiDofTrajectory {
    /// Stamp and frame.
    pub header: Header,
    /// Joints.
    pub joint_names: Vec<String>,
    /// Points.
    pub points: Vec<MultiDofPoint>,
}

/// control_msgs/action/FollowJointTrajectory goal.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FollowJointTrajectoryGoal {
    /// The trajectory, in the controller's joint names.
    pub trajectory: JointTrajectory,
    /// Multi-DOF part (empty).
    pub multi_dof_trajectory: MultiDofTrajectory,
    /// Tolerances while moving (empty: the controller's defaults).
    pub path_tolerance: Vec<JointTolerance>,
    /// Per-component path tolerances.
    pub component_path_tolerance: Vec<JointComponentTolerance>,
    /// Tolerances at the end.
    pub goal_tolerance: Vec<JointTolerance>,
    /// Per-component goal tolerances.
    pub component_goal_tolerance: Vec<JointComponentTolerance>,
    /// Extra time allowed to reach the goal.
    pub goal_time_tolerance: Duration,
}

/// control_msgs/action/FollowJointTrajectory result.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FollowJointTrajectoryResult {
    /// 0 for success; negative codes name the failure (see [`error_code`]).
    pub error_code: i32,
    /// The controller's words.
    pub error_string: String,
}

/// FollowJointTrajectory result codes.
pub mod error_code {
    /// Success.
    pub const SUCCESSFUL: i32 = 0;
    /// Bad goal.
    pub const INVALID_GOAL: i32 = -1;
    /// Unknown joints.
    pub const INVALID_JOINTS: i32 = -2;
    /// Goal in the past.
    pub const OLD_HEADER_TIMESTAMP: i32 = -3;
    /// Path tolerance violated.
    pub const PATH_TOLERANCE_VIOLATED: i32 = -4;
    /// Goal tolerance violated.
    pub const GOAL_TOLERANCE_VIOLATED: i32 = -5;
}

/// control_msgs/action/FollowJointTrajectory feedback.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FollowJointTrajectoryFeedback {
    /// Stamp.
    pub header: Header,
    /// Joints of the points below.
    pub joint_names: Vec<String>,
    /// Where the joints should be now (its `time_from_start`: how far along).
    pub desired: JointTrajectoryPoint,
    /// Where they are.
    pub actual: JointTrajectoryPoint,
    /// The difference.
    pub error: JointTrajectoryPoint,
    /// Multi-DOF joints.
    pub multi_dof_joint_names: Vec<String>,
    /// Multi-DOF desired.
    pub multi_dof_desired: MultiDofPoint,
    /// Multi-DOF actual.
    pub multi_dof_actual: MultiDofPoint,
    /// Multi-DOF error.
    pub multi_dof_error: MultiDofPoint,
}

/// `<action>/_action/send_goal` request.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SendGoalRequest<G> {
    /// The client's id for the goal.
    pub goal_id: Uuid,
    /// The goal.
    pub goal: G,
}

/// `<action>/_action/send_goal` reply.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SendGoalResponse {
    /// Whether the server took the goal.
    pub accepted: bool,
    /// When.
    pub stamp: Time,
}

/// `<action>/_action/get_result` request (answered when the goal ends).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GetResultRequest {
    /// The goal.
    pub goal_id: Uuid,
}

/// `<action>/_action/get_result` reply.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GetResultResponse<R> {
    /// A [`goal_status`] value.
    pub status: i8,
    /// The result.
    pub result: R,
}

/// `<action>/_action/cancel_goal` request.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CancelGoalRequest {
    /// The goal (a zero id and stamp: every goal).
    pub goal_info: GoalInfo,
}

/// `<action>/_action/cancel_goal` reply.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CancelGoalResponse {
    /// 0 none, 1 rejected, 2 unknown goal, 3 goal terminated.
    pub return_code: i8,
    /// The goals being canceled.
    pub goals_canceling: Vec<GoalInfo>,
}

/// `<action>/_action/feedback` message.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FeedbackMessage<F> {
    /// The goal.
    pub goal_id: Uuid,
    /// Its feedback.
    pub feedback: F,
}

/// control_msgs/msg/GripperCommand: move the gripper joint to `position`, pushing with at
/// most `max_effort`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GripperCommand {
    /// The gripper joint's target position (the jaw angle, rad, for HEAP).
    pub position: f64,
    /// Most force the jaws may exert, N.
    pub max_effort: f64,
}

/// std_msgs/Float64.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Float64 {
    /// The value.
    pub data: f64,
}

/// std_msgs/Bool.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Bool {
    /// The value.
    pub data: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{decode, encode};

    #[test]
    fn a_goal_round_trips_and_its_id_is_sixteen_bare_bytes() {
        let g = SendGoalRequest {
            goal_id: [7; 16],
            goal: FollowJointTrajectoryGoal {
                trajectory: JointTrajectory::to(&["turn"], &[0.5], 2.0),
                ..Default::default()
            },
        };
        let b = encode(&g);
        assert_eq!(&b[4..20], &[7; 16]);
        assert_eq!(decode::<SendGoalRequest<FollowJointTrajectoryGoal>>(&b).unwrap(), g);
        let r = GetResultResponse { status: goal_status::SUCCEEDED, result: FollowJointTrajectoryResult::default() };
        assert_eq!(decode::<GetResultResponse<FollowJointTrajectoryResult>>(&encode(&r)).unwrap(), r);
    }
}
