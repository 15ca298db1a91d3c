"""The wire test's sample messages, serialized by rosbags (PyPI), one `name hex` line each.

tests/wire.rs builds the same messages with our types and compares the bytes. Keep the two
lists in step.
"""

import numpy as np
from rosbags.typesys import Stores, get_typestore

ts = get_typestore(Stores.ROS2_HUMBLE)
T = ts.types
Time = T["builtin_interfaces/msg/Time"]
Duration = T["builtin_interfaces/msg/Duration"]
Header = T["std_msgs/msg/Header"]
f64 = lambda v: np.array(v, dtype=np.float64)

samples = {}
samples["joint_state"] = T["sensor_msgs/msg/JointState"](
    header=Header(stamp=Time(sec=12, nanosec=500000000), frame_id="base"),
    name=["turn", "boom", "dipper", "tele", "ee_pitch", "ee_roll", "ee_yaw"],
    position=f64([0.1, -0.2, 0.3, 0.4, -0.5, 0.6, 0.7]),
    velocity=f64([]),
    effort=f64([1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5]),
)
PointField = T["sensor_msgs/msg/PointField"]
pts = np.array([[1.0, -2.0, 0.5], [0.25, 0.0, 3.0], [-7.5, 8.0, 1e-3]], dtype="<f4")
samples["point_cloud2"] = T["sensor_msgs/msg/PointCloud2"](
    header=Header(stamp=Time(sec=3, nanosec=250000000), frame_id="arm_lidar"),
    height=1,
    width=3,
    fields=[PointField(name=n, offset=o, datatype=7, count=1) for n, o in (("x", 0), ("y", 4), ("z", 8))],
    is_bigendian=False,
    point_step=12,
    row_step=36,
    data=np.frombuffer(pts.tobytes(), dtype=np.uint8),
    is_dense=True,
)
samples["pose_stamped"] = T["geometry_msgs/msg/PoseStamped"](
    header=Header(stamp=Time(sec=1, nanosec=2), frame_id="world"),
    pose=T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=3.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.6, w=0.8),
    ),
)
JTP = T["trajectory_msgs/msg/JointTrajectoryPoint"]
samples["joint_trajectory"] = T["trajectory_msgs/msg/JointTrajectory"](
    header=Header(stamp=Time(sec=0, nanosec=0), frame_id=""),
    joint_names=["turn", "boom"],
    points=[
        JTP(positions=f64([0.0, 0.1]), velocities=f64([0.2, 0.3]), accelerations=f64([]), effort=f64([]),
            time_from_start=Duration(sec=0, nanosec=500000000)),
        JTP(positions=f64([0.1, 0.2]), velocities=f64([]), accelerations=f64([]), effort=f64([]),
            time_from_start=Duration(sec=2, nanosec=0)),
    ],
)
samples["clock"] = T["rosgraph_msgs/msg/Clock"](clock=Time(sec=42, nanosec=7))

# control_msgs (not in rosbags' stores) from its .msg/.action text (ROS 2 Humble/Jazzy), and
# the action's wire wrappers as the ROS 2 action design defines them.
from rosbags.typesys import get_types_from_msg

defs = {
    "control_msgs/msg/JointTolerance": "string name\nfloat64 position\nfloat64 velocity\nfloat64 acceleration",
    "control_msgs/msg/JointComponentTolerance": "string joint_name\nuint16 component\nfloat64 position\nfloat64 velocity\nfloat64 acceleration",
    "control_msgs/msg/GripperCommand": "float64 position\nfloat64 max_effort",
    "control_msgs/action/FollowJointTrajectory_Goal": """trajectory_msgs/JointTrajectory trajectory
trajectory_msgs/MultiDOFJointTrajectory multi_dof_trajectory
control_msgs/JointTolerance[] path_tolerance
control_msgs/JointComponentTolerance[] component_path_tolerance
control_msgs/JointTolerance[] goal_tolerance
control_msgs/JointComponentTolerance[] component_goal_tolerance
builtin_interfaces/Duration goal_time_tolerance""",
    "control_msgs/action/FollowJointTrajectory_Result": "int32 error_code\nstring error_string",
    "control_msgs/action/FollowJointTrajectory_Feedback": """std_msgs/Header header
string[] joint_names
trajectory_msgs/JointTrajectoryPoint desired
trajectory_msgs/JointTrajectoryPoint actual
trajectory_msgs/JointTrajectoryPoint error
string[] multi_dof_joint_names
trajectory_msgs/MultiDOFJointTrajectoryPoint multi_dof_desired
trajectory_msgs/MultiDOFJointTrajectoryPoint multi_dof_actual
trajectory_msgs/MultiDOFJointTrajectoryPoint multi_dof_error""",
    "cairn_test/msg/SendGoalRequest": "unique_identifier_msgs/UUID goal_id\ncontrol_msgs/action/FollowJointTrajectory_Goal goal",
    "cairn_test/msg/SendGoalResponse": "bool accepted\nbuiltin_interfaces/Time stamp",
    "cairn_test/msg/GetResultRequest": "unique_identifier_msgs/UUID goal_id",
    "cairn_test/msg/GetResultResponse": "int8 status\ncontrol_msgs/action/FollowJointTrajectory_Result result",
    "cairn_test/msg/CancelGoalRequest": "action_msgs/GoalInfo goal_info",
    "cairn_test/msg/CancelGoalResponse": "int8 return_code\naction_msgs/GoalInfo[] goals_canceling",
    "cairn_test/msg/FeedbackMessage": "unique_identifier_msgs/UUID goal_id\ncontrol_msgs/action/FollowJointTrajectory_Feedback feedback",
}
for name, text in defs.items():
    ts.register(get_types_from_msg(text, name))
T = ts.types
UUID = lambda b: T["unique_identifier_msgs/msg/UUID"](uuid=np.array([b] * 16, dtype=np.uint8))
MDT = T["trajectory_msgs/msg/MultiDOFJointTrajectory"]
MDP = T["trajectory_msgs/msg/MultiDOFJointTrajectoryPoint"]
empty_mdp = MDP(transforms=[], velocities=[], accelerations=[], time_from_start=Duration(sec=0, nanosec=0))
JTol = T["control_msgs/msg/JointTolerance"]
goal = T["control_msgs/action/FollowJointTrajectory_Goal"](
    trajectory=samples["joint_trajectory"],
    multi_dof_trajectory=MDT(header=Header(stamp=Time(sec=0, nanosec=0), frame_id=""), joint_names=[], points=[]),
    path_tolerance=[JTol(name="turn", position=0.05, velocity=0.0, acceleration=0.0)],
    component_path_tolerance=[],
    goal_tolerance=[],
    component_goal_tolerance=[],
    goal_time_tolerance=Duration(sec=1, nanosec=0),
)
samples["send_goal_request"] = T["cairn_test/msg/SendGoalRequest"](goal_id=UUID(7), goal=goal)
samples["send_goal_response"] = T["cairn_test/msg/SendGoalResponse"](accepted=True, stamp=Time(sec=5, nanosec=6))
samples["get_result_request"] = T["cairn_test/msg/GetResultRequest"](goal_id=UUID(9))
samples["get_result_response"] = T["cairn_test/msg/GetResultResponse"](
    status=6, result=T["control_msgs/action/FollowJointTrajectory_Result"](error_code=-4, error_string="path"))
GoalInfo = T["action_msgs/msg/GoalInfo"]
samples["cancel_goal_request"] = T["cairn_test/msg/CancelGoalRequest"](goal_info=GoalInfo(goal_id=UUID(3), stamp=Time(sec=0, nanosec=0)))
samples["cancel_goal_response"] = T["cairn_test/msg/CancelGoalResponse"](
    return_code=0, goals_canceling=[GoalInfo(goal_id=UUID(3), stamp=Time(sec=1, nanosec=2))])
JTP0 = JTP(positions=f64([0.25]), velocities=f64([]), accelerations=f64([]), effort=f64([]),
           time_from_start=Duration(sec=1, nanosec=500000000))
JTPe = JTP(positions=f64([]), velocities=f64([]), accelerations=f64([]), effort=f64([]),
           time_from_start=Duration(sec=0, nanosec=0))
samples["feedback_message"] = T["cairn_test/msg/FeedbackMessage"](
    goal_id=UUID(1),
    feedback=T["control_msgs/action/FollowJointTrajectory_Feedback"](
        header=Header(stamp=Time(sec=2, nanosec=0), frame_id=""), joint_names=["turn"], desired=JTP0, actual=JTP0,
        error=JTPe, multi_dof_joint_names=[], multi_dof_desired=empty_mdp, multi_dof_actual=empty_mdp,
        multi_dof_error=empty_mdp))
samples["gripper_command"] = T["control_msgs/msg/GripperCommand"](position=-0.25, max_effort=40000.0)
samples["float64"] = T["std_msgs/msg/Float64"](data=9000.5)
samples["bool"] = T["std_msgs/msg/Bool"](data=True)

for name, msg in samples.items():
    print(name, bytes(ts.serialize_cdr(msg, msg.__msgtype__)).hex())
