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

for name, msg in samples.items():
    print(name, bytes(ts.serialize_cdr(msg, msg.__msgtype__)).hex())
