//! The hardware bridge end to end over real zenoh sessions: a commander (our client), the
//! bridge, and the scripted fake controllers speaking the ROS 2 messages zenoh-bridge-ros2dds
//! carries (FollowJointTrajectory goals, GripperCommand, JointState, PointCloud2).

use cairn_drivers::client::{ClientError, MachineClient, Pacing};
use cairn_drivers::format::Document;
use cairn_drivers::format::hardware::HardwareConfig;
use cairn_drivers::hardware::HardwareBridge;
use cairn_drivers::hardware::fake::{FakeController, FakeMachine};
use cairn_drivers::link::{LinkConfig, Session, Wait, free_loopback_endpoint};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::sim::carry_pose;
use cairn_drivers::wire::messages::{Action, Mode};
use cairn_drivers::wire::ros::JointTrajectory;
use std::time::{Duration, Instant};

const T: Duration = Duration::from_secs(20);

fn config(machine: &str, listen: &str) -> HardwareConfig {
    let yaml = format!(
        "version: 1
machine: {machine}
link: {{listen: [{listen}]}}
controller:
  arm_action: {machine}/arm_controller/follow_joint_trajectory
  joint_states: {machine}/joint_states
  joint_names: {{turn: slew_joint, boom: boom_joint}}
  gripper_command: {machine}/gripper/command
  gripper_state: {machine}/gripper/joint_states
  gripper_joint: jaw_joint
  load: {machine}/gripper/load
  estop: {machine}/estop
  lidars: {{arm: {machine}/arm_lidar/points, cabin_left: {machine}/cabin_left/points}}
"
    );
    HardwareConfig::from_yaml(&yaml, "test.yaml").unwrap()
}

struct Rig {
    fake: FakeController,
    _bridge: HardwareBridge,
    commander: Session,
    _sessions: [Session; 2],
}

fn rig(machine: &str, tweak: impl FnOnce(&mut FakeMachine)) -> Rig {
    let ep = free_loopback_endpoint().unwrap();
    let heap = MachineDescription::heap().unwrap();
    let cfg = config(machine, &ep);
    let bridge_session = cfg.link.to_link().open().unwrap();
    let bridge = HardwareBridge::spawn(&bridge_session, heap.clone(), cfg.clone()).unwrap();
    let fake_session = LinkConfig::connecting(&ep).open().unwrap();
    let mut m = FakeMachine::new(&heap, &cfg, &carry_pose().0);
    tweak(&mut m);
    let fake = FakeController::spawn(&fake_session, &cfg.controller, m).unwrap();
    let commander = LinkConfig::connecting(&ep).open().unwrap();
    Rig { fake, _bridge: bridge, commander, _sessions: [bridge_session, fake_session] }
}

fn client(r: &Rig, machine: &str) -> MachineClient {
    let c = MachineClient::connect(&r.commander, machine, Pacing::Free, T).unwrap();
    // The machine's joint states have come through the bridge.
    let t0 = Instant::now();
    while c.joints().is_none() {
        assert!(t0.elapsed() < T, "no joint states through the bridge");
        std::thread::sleep(Duration::from_millis(20));
    }
    c
}

fn turn(to: f64, secs: f64) -> Action {
    Action::Trajectory(JointTrajectory::to(&["turn"], &[to], secs))
}

#[test]
fn trajectories_run_on_the_controller_in_its_joint_names_and_report_back() {
    let r = rig("hw-a", |_| {});
    let c = client(&r, "hw-a");
    let q0 = c.joints().unwrap();
    assert_eq!(q0.name[0], "turn", "our names on our side");
    let h = c.send(turn(0.3, 1.0)).unwrap();
    h.wait(T).unwrap();
    let log = r.fake.log();
    let (_, _, goal) = log.goals.last().unwrap();
    // The whole checked plan, every joint named as the controller names it.
    assert_eq!(goal.joint_names[..3], ["slew_joint", "boom_joint", "dipper"]);
    assert_eq!(goal.joint_names.len(), 7);
    assert!((goal.points.last().unwrap().positions[0] - 0.3).abs() < 1e-12);
    assert!((log.q[0] - 0.3).abs() < 1e-9, "{:?}", log.q);
    std::thread::sleep(Duration::from_millis(100));
    assert!((c.joints().unwrap().position[0] - 0.3).abs() < 1e-9);
    // A replaced goal is cancelled on the controller and aborted here.
    let first = c.send(turn(0.0, 3.0)).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let second = c.send(turn(0.1, 1.0)).unwrap();
    assert!(matches!(first.wait(T), Err(ClientError::Aborted { reason, .. }) if reason.contains("replaced")));
    second.wait(T).unwrap();
    assert_eq!(r.fake.log().cancels.len(), 1);
}

#[test]
fn refused_commands_never_reach_the_controller() {
    let r = rig("hw-b", |_| {});
    let c = client(&r, "hw-b");
    let rejected = |a: Action, why: &str| match c.run(a, T) {
        Err(ClientError::Rejected { reason, .. }) => assert!(reason.contains(why), "{reason}"),
        other => panic!("not rejected: {other:?}"),
    };
    rejected(turn(2.5, 0.5), "rate limit");
    rejected(turn(f64::NAN, 2.0), "");
    rejected(Action::Trajectory(JointTrajectory::to(&["boom"], &[3.0], 20.0)), "limit");
    rejected(Action::Trajectory(JointTrajectory::to(&["shovel"], &[0.0], 2.0)), "no joint named");
    rejected(Action::Close { force: 1e9 }, "clamp force");
    rejected(Action::Open { aperture: -0.2 }, "aperture");
    std::thread::sleep(Duration::from_millis(200));
    let log = r.fake.log();
    assert!(log.goals.is_empty() && log.gripper.is_empty(), "{log:?}");
    assert_eq!(log.last_motion, None);
}

#[test]
fn a_controller_that_refuses_goals_gets_them_rejected_with_the_reason() {
    let r = rig("hw-c", |m| m.refuse_goals = true);
    let c = client(&r, "hw-c");
    match c.run(turn(0.2, 1.0), T) {
        Err(ClientError::Rejected { reason, .. }) => assert!(reason.contains("refused"), "{reason}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_jaws_close_on_an_object_open_and_scans_come_with_their_pose() {
    let heap = MachineDescription::heap().unwrap();
    let stall = heap.gripper.angle_for_aperture(0.8).unwrap();
    let r = rig("hw-d", |m| {
        m.object_at = Some(stall);
        m.load = 9000.0;
    });
    let c = client(&r, "hw-d");
    c.run(Action::Close { force: 40_000.0 }, T).unwrap();
    std::thread::sleep(Duration::from_millis(100));
    let g = c.gripper().unwrap();
    assert!((g.opening - 0.8).abs() < 1e-6 && g.clamp_force == 40_000.0 && g.load == 9000.0, "{g:?}");
    c.run(Action::Open { aperture: 1.5 }, T).unwrap();
    std::thread::sleep(Duration::from_millis(100));
    assert!((c.gripper().unwrap().opening - 1.5).abs() < 1e-3);
    // The next cloud of the arm LiDAR, in the world frame by the sensor pose at the joint state.
    let (cloud, t_world_sensor, _) = c.scan("arm", T).unwrap();
    let fk = heap.kinematics().unwrap();
    let expected = fk.sensor_pose(&carry_pose(), "arm").unwrap();
    assert!((t_world_sensor.translation.vector - expected.translation.vector).norm() < 1e-9);
    assert_eq!(cloud.len(), 100);
    // A LiDAR without a topic answers with an error, not silence.
    assert!(c.scan("cabin_right", Duration::from_secs(5)).is_err());
}

#[test]
fn e_stop_cancels_latches_and_reaches_the_machine() {
    let r = rig("hw-e", |_| {});
    let c = client(&r, "hw-e");
    let h = c.send(turn(1.0, 5.0)).unwrap();
    std::thread::sleep(Duration::from_millis(500));
    c.run(Action::EStop, T).unwrap();
    assert!(matches!(h.wait(T), Err(ClientError::Aborted { reason, .. }) if reason == "e-stop"));
    assert!(matches!(c.run(turn(0.0, 5.0), T), Err(ClientError::Rejected { .. })));
    std::thread::sleep(Duration::from_millis(250));
    assert_eq!(c.driver_state().unwrap().mode, Mode::EStopped);
    let log = r.fake.log();
    assert_eq!(log.cancels.len(), 1);
    assert_eq!(log.estop.iter().map(|e| e.1).collect::<Vec<_>>(), [true]);
    let stopped_at = log.q[0];
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(r.fake.log().q[0], stopped_at, "the arm holds");
    c.run(Action::Resume, T).unwrap();
    c.run(turn(0.0, 2.0), T).unwrap();
    assert_eq!(r.fake.log().estop.last().map(|e| e.1), Some(false));
}

#[test]
fn a_lost_commander_cancels_the_goal_within_bounds() {
    let r = rig("hw-f", |_| {});
    let c = client(&r, "hw-f");
    let h = c.send(turn(1.0, 6.0)).unwrap();
    std::thread::sleep(Duration::from_millis(800));
    assert!(!h.is_done());
    // The commander vanishes (its heartbeat stops, its token goes).
    let gone = Instant::now();
    drop(c);
    std::thread::sleep(Duration::from_millis(800));
    let log = r.fake.log();
    let (cancelled, _) = log.cancels.first().expect("the goal was cancelled");
    let stopped = log.last_motion.unwrap();
    eprintln!(
        "commander gone → cancel on the controller after {:?}, last motion after {:?}",
        cancelled.duration_since(gone),
        stopped.saturating_duration_since(gone)
    );
    assert!(stopped.saturating_duration_since(gone) <= Duration::from_millis(250));
    assert!(log.q[0] < 0.5, "the arm stopped part way: {:?}", log.q);
}

#[test]
fn killing_the_commander_process_stops_the_machine_through_the_bridge_process() {
    // The fake machine here; the bridge and the commander as their own processes.
    let ep = free_loopback_endpoint().unwrap();
    let dir = std::env::temp_dir().join(format!("cairn-hw-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg_file = dir.join("hw.yaml");
    let cfg = config("hw-g", &ep);
    std::fs::write(&cfg_file, cfg.to_yaml()).unwrap();
    let mut bridge = std::process::Command::new(env!("CARGO_BIN_EXE_cairn"))
        .args(["hardware", "--config"])
        .arg(&cfg_file)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let fake_session = LinkConfig::connecting(&ep);
    let t0 = Instant::now();
    let fake_session = loop {
        // The bridge process may not be listening yet.
        match fake_session.open() {
            Ok(s) => break s,
            Err(e) => assert!(t0.elapsed() < T, "{e}"),
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let heap = MachineDescription::heap().unwrap();
    let fake =
        FakeController::spawn(&fake_session, &cfg.controller, FakeMachine::new(&heap, &cfg, &carry_pose().0)).unwrap();
    // The bridge is up when the machine's joint states come out on our side.
    let (tx, rx) = std::sync::mpsc::channel();
    let _joints = fake_session
        .declare_subscriber("cairn/hw-g/state/joints")
        .callback(move |_| {
            let _ = tx.send(());
        })
        .wait()
        .unwrap();
    rx.recv_timeout(T).expect("joint states through the bridge process");
    let mut commander = std::process::Command::new(env!("CARGO_BIN_EXE_cairn"))
        .args(["move", "--connect", &ep, "--machine", "hw-g", "--to", "turn=1.5", "--seconds", "8"])
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while fake.log().last_motion.is_none() {
        assert!(t0.elapsed() < Duration::from_secs(30), "the arm never moved");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(1000));
    let killed = Instant::now();
    commander.kill().unwrap();
    let _ = commander.wait();
    std::thread::sleep(Duration::from_millis(1000));
    let log = fake.log();
    let _ = bridge.kill();
    let _ = bridge.wait();
    let _ = std::fs::remove_dir_all(&dir);
    let stopped = log.last_motion.unwrap().saturating_duration_since(killed);
    eprintln!("commander killed → last motion of the machine after {stopped:?}; cancels {}", log.cancels.len());
    assert_eq!(log.cancels.len(), 1);
    assert!(stopped <= Duration::from_millis(250), "{stopped:?}");
    assert!(log.q[0] > 0.05 && log.q[0] < 1.0, "{:?}", log.q);
}

#[test]
fn the_shipped_configuration_reads_and_fits_heap() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("drivers/config/heap-hardware.yaml");
    let cfg = HardwareConfig::read(&path).unwrap();
    let mut c = cairn_drivers::format::Checker::new("heap-hardware.yaml");
    cfg.check_machine(&MachineDescription::heap().unwrap(), &mut c);
    c.finish(()).unwrap();
    assert_eq!(cfg.controller_joint("ee_yaw"), "rotator_joint");
}

#[test]
fn a_bad_configuration_is_refused_with_its_line_and_column() {
    let dir = std::env::temp_dir().join(format!("cairn-hw-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("bad.yaml");
    let good = config("hw-h", "tcp/127.0.0.1:1").to_yaml();
    std::fs::write(&f, good.replace("jaw_joint", "\"\"").replace("hw-h/joint_states", "hw-h/joint_states/")).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cairn"))
        .args(["hardware", "--config"])
        .arg(&f)
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("bad.yaml:") && err.contains("controller.joint_states") && err.contains("gripper_joint"),
        "{err}"
    );
}

#[test]
fn a_hung_commander_whose_token_stays_is_noticed_by_its_stale_heartbeat() {
    use cairn_drivers::wire::encode;
    use cairn_drivers::wire::keys::Keys;
    use cairn_drivers::wire::messages::{Command, Heartbeat, VERSION};
    use cairn_drivers::wire::ros::Time;
    let r = rig("hw-i", |_| {});
    // A commander by hand: its token, heartbeats at 20 Hz, one command; then the heartbeat
    // stops while the token stays (a hung process).
    let keys = Keys::new("hw-i").unwrap();
    let s = &r.commander;
    let _token = s.liveliness().declare_token(keys.commander_alive()).wait().unwrap();
    let beat = |seq: u64| {
        let hb = Heartbeat { version: VERSION, seq, stamp: Time::from_secs(seq as f64 * 0.05) };
        s.put(keys.heartbeat(), encode(&hb)).wait().unwrap();
    };
    let joints = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let j = joints.clone();
    let _sub = s
        .declare_subscriber(keys.joint_states())
        .callback(move |_| j.store(true, std::sync::atomic::Ordering::SeqCst))
        .wait()
        .unwrap();
    let mut seq = 0;
    while seq < 20 || !joints.load(std::sync::atomic::Ordering::SeqCst) {
        beat(seq);
        seq += 1;
        std::thread::sleep(Duration::from_millis(50));
    }
    let cmd = Command { version: VERSION, id: 1, action: turn(1.0, 6.0) };
    s.put(keys.command(), encode(&cmd)).wait().unwrap();
    for _ in 0..16 {
        beat(seq);
        seq += 1;
        std::thread::sleep(Duration::from_millis(50));
    }
    beat(seq);
    let last_beat = Instant::now();
    std::thread::sleep(Duration::from_millis(700));
    let log = r.fake.log();
    let (cancelled, _) = *log.cancels.first().expect("the goal was cancelled");
    let stopped = log.last_motion.unwrap().saturating_duration_since(last_beat);
    eprintln!(
        "last heartbeat → cancel on the controller after {:?}, last motion after {stopped:?}",
        cancelled.duration_since(last_beat)
    );
    assert!(log.goals.len() == 1 && log.q[0] > 0.05);
    assert!(stopped <= Duration::from_millis(250) + Duration::from_millis(30), "{stopped:?}");
}
