//! The simulation driver behind real zenoh sessions (loopback, in one process): commands are
//! checked, followed and reported; a lost commander stops the arm within the protocol's bounds.

use cairn_drivers::client::{ClientError, MachineClient, Pacing};
use cairn_drivers::geometry::{Point, Pose};
use cairn_drivers::link::Wait;
use cairn_drivers::link::{LinkConfig, free_loopback_endpoint};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::sim::{EventKind, SimDriver, SimOptions};
use cairn_drivers::stone::Stone;
use cairn_drivers::stone::procedural::{BoulderParams, boulder};
use cairn_drivers::wire::messages::{Action, Mode, Truth};
use cairn_drivers::wire::ros::JointTrajectory;
use std::time::Duration;

const T: Duration = Duration::from_secs(20);

fn start(name: &str) -> (SimDriver, cairn_drivers::link::Session, cairn_drivers::link::Session) {
    start_with(name, &[])
}

fn start_with(
    name: &str,
    stones: &[(Stone, Pose)],
) -> (SimDriver, cairn_drivers::link::Session, cairn_drivers::link::Session) {
    let ep = free_loopback_endpoint().unwrap();
    let driver_session = LinkConfig::listening(&ep).open().unwrap();
    let opts = SimOptions { machine_name: name.into(), ..SimOptions::default() };
    let driver = SimDriver::spawn(&driver_session, MachineDescription::heap().unwrap(), stones, opts).unwrap();
    let commander_session = LinkConfig::connecting(&ep).open().unwrap();
    (driver, driver_session, commander_session)
}

fn turn(to: f64, secs: f64) -> Action {
    Action::Trajectory(JointTrajectory::to(&["turn"], &[to], secs))
}

#[test]
fn commands_are_followed_refused_and_latched() {
    let (driver, _ds, cs) = start("sim-a");
    let c = MachineClient::connect(&cs, "sim-a", Pacing::Free, T).unwrap();
    // A slow turn runs to its end.
    c.run(turn(0.5, 1.0), T).unwrap();
    let start = c.clock().unwrap();
    c.wait_until(start + 0.1, T).unwrap();
    assert!((c.joints().unwrap().position[0] - 0.5).abs() < 1e-9);
    // Too fast: refused with the reason, and nothing moves.
    let err = c.run(turn(2.5, 0.5), T).unwrap_err();
    assert!(matches!(&err, ClientError::Rejected { reason, .. } if reason.contains("rate limit")), "{err}");
    let t = c.clock().unwrap();
    c.wait_until(t + 0.2, T).unwrap();
    assert!((c.joints().unwrap().position[0] - 0.5).abs() < 1e-9);
    // E-stop aborts the running command and latches until resume.
    let h = c.send(turn(0.0, 5.0)).unwrap();
    c.wait_until(c.clock().unwrap() + 0.5, T).unwrap();
    c.run(Action::EStop, T).unwrap();
    assert!(matches!(h.wait(T), Err(ClientError::Aborted { .. })));
    assert!(matches!(c.run(turn(0.0, 5.0), T), Err(ClientError::Rejected { .. })));
    let t = c.clock().unwrap();
    c.wait_until(t + 0.2, T).unwrap();
    assert_eq!(c.driver_state().unwrap().mode, Mode::EStopped);
    c.run(Action::Resume, T).unwrap();
    c.run(turn(0.0, 5.0), T).unwrap();
    // The jaws close and open.
    c.run(Action::Close { force: 20_000.0 }, T).unwrap();
    let closed = c.gripper().unwrap().opening;
    c.run(Action::Open { aperture: 1.5 }, T).unwrap();
    c.wait_until(c.clock().unwrap() + 0.1, T).unwrap();
    assert!((c.gripper().unwrap().opening - 1.5).abs() < 0.01 && closed < 0.5, "{closed}");
    drop(c);
    driver.stop();
}

#[test]
fn an_acknowledging_commander_lets_time_run_to_its_lead_and_sees_where_it_stopped() {
    let (driver, _ds, cs) = start("sim-g");
    let c = MachineClient::connect(&cs, "sim-g", Pacing::Acknowledged, T).unwrap();
    let lead = SimOptions::default().lead;
    let dt = SimOptions::default().dt;
    for k in 1..=3 {
        // Stamps off the 50 Hz at which the clock goes out with the states: the clock is
        // still seen where time stops.
        let a = c.clock().unwrap() + 0.3 + k as f64 * 0.37 * dt;
        c.acknowledge(a);
        let stopped = c.wait_until(a + lead - dt, T).unwrap();
        std::thread::sleep(Duration::from_millis(150));
        let t = c.clock().unwrap();
        assert!(t <= a + lead + 1e-6, "time ran past the lead: {t} > {a} + {lead}");
        assert!(t >= stopped, "the clock went back: {t} < {stopped}");
    }
    drop(c);
    driver.stop();
}

#[test]
fn a_lost_commander_stops_the_arm_within_bounds() {
    let (driver, _ds, cs) = start("sim-b");
    let c = MachineClient::connect(&cs, "sim-b", Pacing::Free, T).unwrap();
    let h = c.send(turn(1.0, 4.0)).unwrap();
    c.wait_until(c.clock().unwrap() + 1.0, T).unwrap();
    assert!(!h.is_done());
    let id = h.id;
    // The commander vanishes mid-trajectory (its heartbeat stops, its token goes).
    drop(c);
    std::thread::sleep(Duration::from_millis(800));
    let events = driver.events();
    driver.stop();
    assert_stopped_within_bounds(&events, id);
}

/// The driver noticed the commander gone within 250 ms of wall time after its last heartbeat,
/// moved the arm no more than 250 ms of simulated time past that heartbeat's stamp, and
/// aborted command `id` with "commander lost".
fn assert_stopped_within_bounds(events: &[cairn_drivers::sim::Event], id: u64) {
    let last_beat = events.iter().rev().find(|e| matches!(e.what, EventKind::Heartbeat(_))).unwrap();
    let EventKind::Heartbeat(stamp) = last_beat.what else { unreachable!() };
    let lost = events.iter().find(|e| e.what == EventKind::CommanderLost).expect("the driver noticed");
    let last_move = events.iter().rev().find(|e| e.what == EventKind::Moved).unwrap();
    let wall = lost.wall.saturating_sub(last_beat.wall);
    eprintln!(
        "last heartbeat at sim {stamp:.3} s; lost after {:?} wall; last motion at sim {:.3} s ({:.3} s after the beat)",
        wall,
        last_move.sim,
        last_move.sim - stamp
    );
    assert!(wall <= Duration::from_millis(250) + Duration::from_millis(30), "{wall:?}");
    assert!(last_move.sim - stamp <= 0.25 + 1e-9);
    assert!(events.iter().any(|e| matches!(&e.what,
        EventKind::Feedback(i, cairn_drivers::wire::messages::Status::Aborted(r)) if *i == id && r == "commander lost")));
}

#[test]
fn killing_the_commander_process_stops_the_arm_within_bounds() {
    let ep = free_loopback_endpoint().unwrap();
    let session = LinkConfig::listening(&ep).open().unwrap();
    let opts = SimOptions { machine_name: "sim-d".into(), realtime: true, ..SimOptions::default() };
    let driver = SimDriver::spawn(&session, MachineDescription::heap().unwrap(), &[], opts).unwrap();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_cairn"))
        .args(["move", "--connect", &ep, "--machine", "sim-d", "--to", "turn=1.5", "--seconds", "8"])
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Let it move for a while, then kill it (SIGKILL: no goodbye on the wire).
    let t0 = std::time::Instant::now();
    while !driver.events().iter().any(|e| e.what == EventKind::Moved) {
        assert!(t0.elapsed() < Duration::from_secs(30), "the arm never moved");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(1500));
    child.kill().unwrap();
    let _ = child.wait();
    std::thread::sleep(Duration::from_millis(1000));
    let events = driver.events();
    driver.stop();
    let id = events
        .iter()
        .find_map(|e| match e.what {
            EventKind::Command(id, "trajectory") => Some(id),
            _ => None,
        })
        .unwrap();
    assert_stopped_within_bounds(&events, id);
}

#[test]
fn a_scan_over_zenoh_sees_a_stone_where_it_lies() {
    let stone = boulder("b1".parse().unwrap(), 21, &BoulderParams::default()).unwrap();
    let lowest = stone.mesh().vertices().iter().map(|v| v.z).fold(f64::INFINITY, f64::min);
    let t_world_stone = Pose::translation(4.5, 2.5, -lowest);
    let (driver, _ds, cs) = start_with("sim-c", &[(stone, t_world_stone)]);
    let c = MachineClient::connect(&cs, "sim-c", Pacing::Free, T).unwrap();
    let (cloud, t_world_sensor, stamp) = c.scan("cabin_left", T).unwrap();
    let near = cloud
        .points
        .iter()
        .filter(|p| (*p - Point::from(t_world_stone.translation.vector)).norm() < 0.8 && p.z > 0.05)
        .count();
    eprintln!(
        "{} points at {stamp:.2} s from {:?}; {near} on the stone",
        cloud.len(),
        t_world_sensor.translation.vector.as_slice()
    );
    assert!(cloud.len() > 1000 && near > 20);
    assert!(c.scan("no_such_lidar", Duration::from_secs(1)).is_err());
    drop(c);
    driver.stop();
}

#[test]
fn a_resumed_driver_continues_the_same_world_and_clock() {
    let stone = boulder("b2".parse().unwrap(), 33, &BoulderParams::default()).unwrap();
    let t_world_stone = Pose::translation(4.5, -2.5, 1.5); // dropped from above the ground
    let (driver, _ds, cs) = start_with("sim-e", &[(stone, t_world_stone)]);
    let c = MachineClient::connect(&cs, "sim-e", Pacing::Free, T).unwrap();
    c.run(turn(0.3, 1.0), T).unwrap();
    c.wait_until(2.0, T).unwrap();
    let snap = driver.snapshot(T).unwrap();
    drop(c);
    driver.stop();
    let (snap_now, q) = {
        let v: cairn_drivers::sim::machine::Snapshot = ciborium::from_reader(snap.as_slice()).unwrap();
        (v.now, v.q)
    };
    assert!(snap_now >= 2.0);
    assert!((q[0] - 0.3).abs() < 1e-9);
    // A new driver from the snapshot, on a new session.
    let ep = free_loopback_endpoint().unwrap();
    let ds = LinkConfig::listening(&ep).open().unwrap();
    let opts = SimOptions { machine_name: "sim-e".into(), ..SimOptions::default() };
    let resumed = SimDriver::resume(&ds, MachineDescription::heap().unwrap(), &snap, opts).unwrap();
    let cs = LinkConfig::connecting(&ep).open().unwrap();
    let truth = std::sync::Arc::new(std::sync::Mutex::new(None));
    let t2 = truth.clone();
    let _sub = cs
        .declare_subscriber("cairn/sim-e/eval/truth")
        .callback(move |s| {
            if let Ok(t) = cairn_drivers::wire::messages::decode_versioned::<Truth>(&s.payload().to_bytes()) {
                *t2.lock().unwrap() = Some(t);
            }
        })
        .wait()
        .unwrap();
    let c = MachineClient::connect(&cs, "sim-e", Pacing::Free, T).unwrap();
    let first = c.clock().unwrap();
    assert!(first >= snap_now - 1e-9, "the clock went back: {first} < {snap_now}");
    c.wait_until(snap_now + 0.5, T).unwrap();
    let resumed_q = c.joints().unwrap().position;
    assert!(resumed_q.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-9));
    // The stone is where the snapshot left it (fallen and resting), not back in the air.
    let t = truth.lock().unwrap().clone().expect("truth published");
    let z = t.stones[0].pose.position.z;
    assert!(z < 1.0, "the stone is at z = {z}");
    c.run(turn(0.0, 1.0), T).unwrap();
    drop(c);
    resumed.stop();
}

#[test]
fn a_height_field_terrain_is_the_ground_the_lidars_see() {
    use cairn_drivers::format::At;
    use cairn_drivers::format::scenario::Terrain;
    let h = |x: f64, y: f64| 0.04 * x + 0.3 * (y / 3.0).sin();
    let (ox, oy, s) = (-14.0, -14.0, 0.5);
    let heights = (0..57).map(|i| (0..57).map(|j| h(ox + j as f64 * s, oy + i as f64 * s)).collect()).collect();
    let terrain = Terrain::Heightfield { origin: [ox, oy], spacing: At::new(s), heights: At::new(heights) };
    let ep = free_loopback_endpoint().unwrap();
    let ds = LinkConfig::listening(&ep).open().unwrap();
    let around = cairn_drivers::sim::world::Surroundings { terrain, ..Default::default() };
    let opts = SimOptions { machine_name: "sim-f".into(), around, ..SimOptions::default() };
    let driver = SimDriver::spawn(&ds, MachineDescription::heap().unwrap(), &[], opts).unwrap();
    let cs = LinkConfig::connecting(&ep).open().unwrap();
    let c = MachineClient::connect(&cs, "sim-f", Pacing::Free, T).unwrap();
    let (cloud, _, _) = c.scan("cabin_right", T).unwrap();
    // Below 1 m (the field's heights are within ±0.9 m; the arm is higher), every point lies on it.
    let low: Vec<_> = cloud.points.iter().filter(|p| p.z < 1.0).collect();
    let on = low.iter().filter(|p| (p.z - h(p.x, p.y)).abs() < 0.03).count();
    eprintln!("{on} of {} low points on the height field ({} in all)", low.len(), cloud.len());
    assert!(low.len() > 1000 && on as f64 > 0.99 * low.len() as f64);
    drop(c);
    driver.stop();
}
