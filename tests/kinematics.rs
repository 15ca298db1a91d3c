//! Forward kinematics against poses computed by hand from the HEAP figures.

use cairn_drivers::geometry::{Point, Pose};
use cairn_drivers::machine::{JointState, KinematicsError, MachineDescription};

/// The tool centre point by hand, for tilt = rotator = 0: every pitch joint turns the arm in
/// its plane (R_y(θ) maps x to (cos θ, 0, −sin θ) and z to (sin θ, 0, cos θ)); the plane is
/// then turned about z and lifted to the turn origin.
fn tcp_by_hand(turn: f64, boom: f64, dipper: f64, tele: f64, pitch: f64) -> Point {
    let x_of = |t: f64| (t.cos(), -t.sin());
    let z_of = |t: f64| (t.sin(), t.cos());
    let (b, d, f) = (boom, boom + dipper, boom + dipper + pitch);
    let mut p = (0.703, 0.5494); // boom pivot (x, z) in the cabin
    let add = |p: &mut (f64, f64), v: (f64, f64), k: f64| {
        p.0 += k * v.0;
        p.1 += k * v.1;
    };
    add(&mut p, x_of(b), 2.84);
    add(&mut p, z_of(d), 0.369);
    add(&mut p, x_of(d), tele + 2.0266);
    add(&mut p, x_of(f), 1.588);
    add(&mut p, z_of(f), 0.367);
    let y = -0.292;
    let (s, c) = turn.sin_cos();
    Point::new(c * p.0 - s * y, s * p.0 + c * y, 0.53 + 0.516 + p.1)
}

#[test]
fn tcp_matches_hand_computed_poses() {
    let heap = MachineDescription::heap().unwrap();
    let fk = heap.kinematics().unwrap();
    assert_eq!(fk.joint_names(), ["turn", "boom", "dipper", "tele", "ee_pitch", "ee_roll", "ee_yaw"]);
    for q in [
        [0.0, 0.0, 0.58, 0.0, 0.0],
        [0.7, -0.5, 1.2, 0.9, 1.0],
        [-2.0, -1.3, 2.7, 1.8, 2.2],
        [3.1, 0.4, 0.6, 0.3, -0.3],
    ] {
        let state = JointState(vec![q[0], q[1], q[2], q[3], q[4], 0.0, 0.0]);
        fk.check_limits(&state).unwrap();
        let t = fk.tcp_pose(&state).unwrap();
        let want = tcp_by_hand(q[0], q[1], q[2], q[3], q[4]);
        assert!((Point::from(t.translation.vector) - want).norm() < 1e-9, "{q:?}: {t} vs {want}");
    }
}

#[test]
fn link_heights_match_the_design_figures() {
    let fk = MachineDescription::heap().unwrap().kinematics().unwrap();
    let q = fk.zero_state();
    let boom = fk.link_pose(&q, "boom").unwrap().translation.vector;
    assert!((boom.z - 1.5954).abs() < 1e-9);
    assert!((boom.y + 0.292).abs() < 1e-12);
    let cabin = fk.link_pose(&q, "cabin").unwrap().translation.vector;
    assert!((cabin.z - 1.046).abs() < 1e-12);
}

#[test]
fn tilt_and_rotator_turn_about_their_axes() {
    let fk = MachineDescription::heap().unwrap().kinematics().unwrap();
    let mut q = JointState(vec![0.3, -0.6, 1.4, 0.5, 1.1, 0.0, 0.0]);
    let roto0 = fk.link_pose(&q, "roto").unwrap();
    q.0[5] = 0.5;
    q.0[6] = 1.3;
    let roto = fk.link_pose(&q, "roto").unwrap();
    let ee = fk.link_pose(&q, "end_effector").unwrap();
    // Tilt turns roto about roto's own z: its z axis is unchanged.
    let z0 = roto0.rotation * nalgebra::Vector3::z();
    assert!((roto.rotation * nalgebra::Vector3::z() - z0).norm() < 1e-12);
    // The rotator turns the end-effector about its x, which stays the roto's x.
    assert!((ee.rotation * nalgebra::Vector3::x() - roto.rotation * nalgebra::Vector3::x()).norm() < 1e-12);
    let t_roto_ee: Pose = roto.inverse() * ee;
    assert!((t_roto_ee.translation.vector - nalgebra::Vector3::new(0.147, 0.0, 0.0)).norm() < 1e-12);
    assert!((t_roto_ee.rotation.angle() - 1.3).abs() < 1e-12);
}

#[test]
fn arm_lidar_rides_on_the_telescope() {
    let fk = MachineDescription::heap().unwrap().kinematics().unwrap();
    let q = JointState(vec![0.0, -0.4, 1.5, 1.0, 0.8, 0.0, 0.0]);
    let tele = fk.link_pose(&q, "tele").unwrap();
    let lidar = fk.sensor_pose(&q, "arm").unwrap();
    let t_tele_lidar = tele.inverse() * lidar;
    assert!((t_tele_lidar.translation.vector - nalgebra::Vector3::new(1.57, -0.245, -0.07)).norm() < 1e-12);
    assert!((t_tele_lidar.rotation.angle() - 2.88).abs() < 1e-12);
}

#[test]
fn bad_states_are_typed_errors() {
    let fk = MachineDescription::heap().unwrap().kinematics().unwrap();
    assert_eq!(fk.tcp_pose(&JointState(vec![0.0; 3])).unwrap_err(), KinematicsError::WrongLength { got: 3, want: 7 });
    let mut q = fk.zero_state();
    q.0[1] = f64::NAN;
    assert_eq!(fk.tcp_pose(&q).unwrap_err(), KinematicsError::NonFinite("boom".into()));
    q.0[1] = 1.0;
    assert!(matches!(fk.check_limits(&q), Err(KinematicsError::OutOfLimits { joint, .. }) if joint == "boom"));
    assert!(matches!(fk.sensor_pose(&fk.zero_state(), "nope"), Err(KinematicsError::Unknown(_))));
}
