//! The wire: our CDR bytes against PyPI's rosbags serializer (byte for byte, where the
//! .cairn/py venv from scripts/setup exists), and decoders that never panic.

use cairn_drivers::geometry::{Point, Pose, Rotation};
use cairn_drivers::wire::action::{
    Bool, CancelGoalRequest, CancelGoalResponse, FeedbackMessage, Float64, FollowJointTrajectoryFeedback,
    FollowJointTrajectoryGoal, FollowJointTrajectoryResult, GetResultRequest, GetResultResponse, GoalInfo,
    GripperCommand, JointTolerance, SendGoalRequest, SendGoalResponse,
};
use cairn_drivers::wire::messages::{self, Command, Feedback, GripperState, Heartbeat, Truth};
use cairn_drivers::wire::ros::{
    Clock, Header, JointState, JointTrajectory, JointTrajectoryPoint, PointCloud2, PoseStamped, RosPose, Time,
};
use cairn_drivers::wire::{decode, encode};
use std::collections::BTreeMap;
use std::path::Path;

/// The same messages as tests/wire/rosbags_samples.py, encoded by us.
fn samples() -> BTreeMap<&'static str, Vec<u8>> {
    let mut m = BTreeMap::new();
    let names = ["turn", "boom", "dipper", "tele", "ee_pitch", "ee_roll", "ee_yaw"].map(String::from).to_vec();
    m.insert(
        "joint_state",
        encode(&JointState {
            header: Header { stamp: Time { sec: 12, nanosec: 500_000_000 }, frame_id: "base".into() },
            name: names,
            position: vec![0.1, -0.2, 0.3, 0.4, -0.5, 0.6, 0.7],
            velocity: vec![],
            effort: vec![1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5],
        }),
    );
    let pts = [Point::new(1.0, -2.0, 0.5), Point::new(0.25, 0.0, 3.0), Point::new(-7.5, 8.0, 1e-3)];
    m.insert("point_cloud2", encode(&PointCloud2::from_points(Header::new(3.25, "arm_lidar"), &pts)));
    // z = 0.6, w = 0.8: a unit quaternion exact in binary, so both sides write the same bits.
    let q = Rotation::from_quaternion(nalgebra::Quaternion::new(0.8, 0.0, 0.0, 0.6));
    let ros_pose = RosPose::from(&Pose::from_parts(nalgebra::Translation3::new(1.0, 2.0, 3.0), q));
    m.insert(
        "pose_stamped",
        encode(&PoseStamped {
            header: Header { stamp: Time { sec: 1, nanosec: 2 }, frame_id: "world".into() },
            pose: ros_pose,
        }),
    );
    m.insert(
        "joint_trajectory",
        encode(&JointTrajectory {
            header: Header::default(),
            joint_names: vec!["turn".into(), "boom".into()],
            points: vec![
                JointTrajectoryPoint {
                    positions: vec![0.0, 0.1],
                    velocities: vec![0.2, 0.3],
                    time_from_start: Time { sec: 0, nanosec: 500_000_000 },
                    ..Default::default()
                },
                JointTrajectoryPoint {
                    positions: vec![0.1, 0.2],
                    time_from_start: Time { sec: 2, nanosec: 0 },
                    ..Default::default()
                },
            ],
        }),
    );
    m.insert("clock", encode(&Clock { clock: Time { sec: 42, nanosec: 7 } }));
    action_samples(&mut m);
    m
}

/// The hardware bridge's ROS 2 messages, as in the second half of rosbags_samples.py.
fn action_samples(m: &mut BTreeMap<&'static str, Vec<u8>>) {
    let trajectory: JointTrajectory = decode(&m["joint_trajectory"]).unwrap();
    let goal = FollowJointTrajectoryGoal {
        trajectory,
        path_tolerance: vec![JointTolerance { name: "turn".into(), position: 0.05, ..Default::default() }],
        goal_time_tolerance: Time { sec: 1, nanosec: 0 },
        ..Default::default()
    };
    m.insert("send_goal_request", encode(&SendGoalRequest { goal_id: [7; 16], goal }));
    m.insert("send_goal_response", encode(&SendGoalResponse { accepted: true, stamp: Time { sec: 5, nanosec: 6 } }));
    m.insert("get_result_request", encode(&GetResultRequest { goal_id: [9; 16] }));
    let result = FollowJointTrajectoryResult { error_code: -4, error_string: "path".into() };
    m.insert("get_result_response", encode(&GetResultResponse { status: 6, result }));
    let info = |stamp| GoalInfo { goal_id: [3; 16], stamp };
    m.insert("cancel_goal_request", encode(&CancelGoalRequest { goal_info: info(Time::default()) }));
    let canceling = vec![info(Time { sec: 1, nanosec: 2 })];
    m.insert("cancel_goal_response", encode(&CancelGoalResponse { return_code: 0, goals_canceling: canceling }));
    let p = JointTrajectoryPoint {
        positions: vec![0.25],
        time_from_start: Time { sec: 1, nanosec: 500_000_000 },
        ..Default::default()
    };
    let feedback = FollowJointTrajectoryFeedback {
        header: Header { stamp: Time { sec: 2, nanosec: 0 }, frame_id: String::new() },
        joint_names: vec!["turn".into()],
        desired: p.clone(),
        actual: p,
        ..Default::default()
    };
    m.insert("feedback_message", encode(&FeedbackMessage { goal_id: [1; 16], feedback }));
    m.insert("gripper_command", encode(&GripperCommand { position: -0.25, max_effort: 40_000.0 }));
    m.insert("float64", encode(&Float64 { data: 9000.5 }));
    m.insert("bool", encode(&Bool { data: true }));
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

#[test]
fn standard_messages_match_rosbags_byte_for_byte() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let python = root.join(".cairn/py/bin/python");
    if !python.exists() {
        eprintln!("skipped: {} is missing (scripts/setup installs rosbags there)", python.display());
        return;
    }
    let out = std::process::Command::new(&python).arg(root.join("tests/wire/rosbags_samples.py")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let theirs: BTreeMap<String, String> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .filter_map(|l| l.split_once(' ').map(|(a, b)| (a.to_owned(), b.to_owned())))
        .collect();
    let ours = samples();
    assert_eq!(theirs.len(), ours.len(), "both sides list the same samples");
    for (name, bytes) in &ours {
        assert_eq!(&hex(bytes), theirs.get(*name).unwrap(), "{name}");
    }
}

#[test]
fn standard_messages_decode_back() {
    let s = samples();
    let js: JointState = decode(&s["joint_state"]).unwrap();
    js.validate().unwrap();
    assert_eq!(js.name[6], "ee_yaw");
    let pc: PointCloud2 = decode(&s["point_cloud2"]).unwrap();
    assert_eq!(pc.to_cloud().unwrap().len(), 3);
    let ps: PoseStamped = decode(&s["pose_stamped"]).unwrap();
    assert!((ps.pose.to_pose().unwrap().rotation.angle() - 2.0 * 0.6f64.atan2(0.8)).abs() < 1e-12);
    let jt: JointTrajectory = decode(&s["joint_trajectory"]).unwrap();
    jt.validate().unwrap();
    let c: Clock = decode(&s["clock"]).unwrap();
    assert_eq!(c.clock, Time { sec: 42, nanosec: 7 });
}

mod never_panics {
    use super::*;
    use proptest::prelude::*;

    /// Every decoder, on arbitrary bytes: an error or a value, never a panic.
    fn decode_all(bytes: &[u8]) {
        let _ = decode::<JointState>(bytes).map(|m| m.validate());
        let _ = decode::<PointCloud2>(bytes).map(|m| m.to_cloud());
        let _ = decode::<PoseStamped>(bytes).map(|m| m.pose.to_pose());
        let _ = decode::<JointTrajectory>(bytes).map(|m| m.validate());
        let _ = decode::<Clock>(bytes);
        let _ = messages::decode_versioned::<Command>(bytes);
        let _ = messages::decode_versioned::<Feedback>(bytes);
        let _ = messages::decode_versioned::<GripperState>(bytes);
        let _ = messages::decode_versioned::<Heartbeat>(bytes);
        let _ = messages::decode_versioned::<Truth>(bytes);
        let _ = decode::<SendGoalRequest<FollowJointTrajectoryGoal>>(bytes).map(|g| g.goal.trajectory.validate());
        let _ = decode::<GetResultResponse<FollowJointTrajectoryResult>>(bytes);
        let _ = decode::<CancelGoalResponse>(bytes);
        let _ = decode::<FeedbackMessage<FollowJointTrajectoryFeedback>>(bytes);
        let _ = decode::<GripperCommand>(bytes);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 4000, ..ProptestConfig::default() })]

        #[test]
        fn arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
            let mut b = vec![0x00, 0x01, 0x00, 0x00];
            b.extend_from_slice(&bytes);
            decode_all(&b);
            decode_all(&bytes);
        }

        #[test]
        fn mutated_valid_messages(which in 0usize..15, flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8), cut in any::<usize>()) {
            let s: Vec<Vec<u8>> = samples().into_values().collect();
            let mut b = s[which].clone();
            for (at, v) in flips {
                let n = b.len();
                b[at % n] = v;
            }
            decode_all(&b);
            b.truncate(cut % (b.len() + 1));
            decode_all(&b);
        }
    }
}
