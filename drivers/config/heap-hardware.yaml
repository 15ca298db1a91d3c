# The hardware bridge for HEAP: `cairn hardware --config drivers/config/heap-hardware.yaml`.
# Keys are the ROS 2 names as zenoh-bridge-ros2dds maps them (no leading slash; its
# namespace, if it has one, in front). Schema: docs/schemas/hardware.schema.json.
version: 1
machine: heap
link:
  mode: peer
  listen: [tcp/127.0.0.1:7447]        # where the commander connects
  connect: [tcp/127.0.0.1:7448]       # the zenoh-bridge-ros2dds on the machine
controller:
  arm_action: heap/arm_controller/follow_joint_trajectory
  joint_states: heap/joint_states
  joint_names: {turn: slew_joint, boom: boom_joint, dipper: dipper_joint, tele: telescope_joint,
                ee_pitch: pitch_joint, ee_roll: tilt_joint, ee_yaw: rotator_joint}
  gripper_command: heap/gripper_controller/command
  gripper_state: heap/gripper_controller/joint_states
  gripper_joint: jaw_joint
  load: heap/gripper/load
  estop: heap/estop
  lidars: {arm: heap/arm_lidar/points, cabin_left: heap/cabin_left_lidar/points,
           cabin_right: heap/cabin_right_lidar/points}
  open_effort: 20000
timing:
  heartbeat_timeout_ms: 250
  state_timeout_ms: 500
  goal_timeout_ms: 2000
  capture_timeout_ms: 2000
