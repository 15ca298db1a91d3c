//! The set-down against the simulator behind zenoh: a stone is let go where something bears
//! it, and never where nothing does (there it stays in the jaws, and the skill says why).

use cairn_drivers::client::{MachineClient, Pacing};
use cairn_drivers::geometry::{Point, Pose, Rotation, Vector};
use cairn_drivers::link::{LinkConfig, free_loopback_endpoint};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::sim::{SimDriver, SimOptions};
use cairn_drivers::stone::Stone;
use cairn_skills::excavator::{ActError, Excavator};
use cairn_skills::kinematics::ArmIk;
use cairn_skills::motion::HeightMap;
use cairn_skills::wall::truth::TruthWatch;
use std::sync::Arc;
use std::time::Duration;

/// A 0.8 × 0.6 × 0.6 m granite block (0.78 t) on flat ground at (5.5, 0.5), its long side
/// along x.
fn block() -> (Stone, Pose) {
    let mesh = cairn_drivers::mesh::box_mesh([0.8, 0.6, 0.6]);
    let (stone, _) = Stone::from_mesh("blk".parse().unwrap(), mesh, 2700.0).unwrap();
    (stone, Pose::translation(5.5, 0.5, 0.3))
}

/// The simulator with the block, and the machine's skills over a loopback zenoh session.
fn site(name: &str) -> (SimDriver, cairn_drivers::link::Session, Excavator, TruthWatch) {
    site_with(name, block())
}

/// [`site`] with another stone.
fn site_with(name: &str, stone: (Stone, Pose)) -> (SimDriver, cairn_drivers::link::Session, Excavator, TruthWatch) {
    let machine = MachineDescription::heap().unwrap();
    let ep = free_loopback_endpoint().unwrap();
    let ds = LinkConfig::listening(&ep).open().unwrap();
    let opts = SimOptions { machine_name: name.into(), ..SimOptions::default() };
    let driver = SimDriver::spawn(&ds, machine.clone(), &[stone], opts).unwrap();
    let cs = LinkConfig::connecting(&ep).open().unwrap();
    let truth = TruthWatch::new(&cs, name).unwrap();
    let client = MachineClient::connect(&cs, name, Pacing::Acknowledged, Duration::from_secs(30)).unwrap();
    let ik = Arc::new(ArmIk::new(&machine).unwrap());
    let excavator = Excavator::new(client, machine, ik).unwrap();
    (driver, ds, excavator, truth)
}

/// Grips the block from above across its 0.6 m width, its TCP 10 cm above the centre (the
/// jaw tips reach 0.27 m past the TCP: 13 cm above the ground).
fn pick(ex: &Excavator) -> cairn_skills::excavator::Held {
    pick_of(ex, block(), 0.9)
}

/// [`pick`] of another stone lying as the block does, its width across the jaws `aperture`
/// minus 0.3 m.
fn pick_of(ex: &Excavator, (stone, pose): (Stone, Pose), aperture: f64) -> cairn_skills::excavator::Held {
    // Approach (x) straight down, closing (y) along world y.
    let r = Rotation::from_basis_unchecked(&[-Vector::z(), Vector::y(), Vector::x()]);
    let t_stone_grasp = Pose::from_parts(nalgebra::Translation3::new(0.0, 0.0, 0.1), r);
    let ground: Vec<Point> = (0..60)
        .flat_map(|i| (0..60).map(move |k| Point::new(3.0 + i as f64 * 0.1, -2.5 + k as f64 * 0.1, 0.0)))
        .collect();
    let map = HeightMap::new(&ground, 0.1);
    let never = || false;
    match ex.pick(&pose, &t_stone_grasp, aperture, aperture + 0.1, stone.mass(), &map, &never) {
        Ok((held, _)) => held,
        Err(e) => panic!("{e}: gripper {:?}, tcp {:?}", ex.client.gripper(), ex.motion.tcp(&ex.joints().unwrap())),
    }
}

#[test]
fn a_stone_is_not_let_go_where_nothing_bears_it_and_is_where_the_ground_does() {
    let (_driver, _ds, ex, truth) = site("place-a");
    let held = pick(&ex);
    let never = || false;
    let weight = held.expected_load;
    // Its "place" 0.8 m above the ground: nothing there to bear it.
    let (_, on_ground) = block();
    let aloft = Pose::translation(0.0, 0.0, 0.8) * on_ground;
    match ex.set_in_place(&held, &aloft, &never) {
        Err(ActError::NoSeat(why)) => assert!(why.contains("not let go"), "{why}"),
        other => panic!("{other:?}"),
    }
    let g = ex.client.gripper().unwrap();
    assert!(g.load > 0.8 * weight, "still in the jaws: load {:.0} N of {weight:.0} N", g.load);
    assert!(ex.holding(&held, 0.03));
    assert!(truth.pose("blk").is_some_and(|(_, in_jaws)| in_jaws));
    // Where it lay, the ground bears it: let go there, it stays.
    ex.set_in_place(&held, &on_ground, &never).unwrap();
    let g = ex.client.gripper().unwrap();
    assert!(g.load < 0.05 * weight, "released: load {:.0} N", g.load);
    std::thread::sleep(Duration::from_millis(300));
    let (now, in_jaws) = truth.pose("blk").unwrap();
    assert!(!in_jaws);
    let d = (now.translation.vector - on_ground.translation.vector).norm();
    assert!(d < 0.05 && now.rotation.angle_to(&on_ground.rotation) < 3f64.to_radians(), "{d:.3} m off");
}

#[test]
fn a_flip_lets_its_stone_go_above_the_ground_and_it_drops_there() {
    let (_driver, _ds, ex, truth) = site("place-b");
    let held = pick(&ex);
    let never = || false;
    let weight = held.expected_load;
    // A flip's release, raised 0.15 m: nothing bears the stone, and it is let go all the same.
    let (_, on_ground) = block();
    let raised = Pose::translation(0.0, 0.0, 0.15) * on_ground;
    ex.release_in_air(&held, &raised, &never).unwrap();
    let g = ex.client.gripper().unwrap();
    assert!(g.load < 0.05 * weight, "released: load {:.0} N", g.load);
    std::thread::sleep(Duration::from_millis(500));
    let (now, in_jaws) = truth.pose("blk").unwrap();
    assert!(!in_jaws);
    // Dropped flat onto the ground under its release.
    let d = (now.translation.vector - on_ground.translation.vector).norm();
    assert!(d < 0.08 && now.rotation.angle_to(&on_ground.rotation) < 5f64.to_radians(), "{d:.3} m off");
}

#[test]
fn a_load_the_driver_will_not_move_is_let_go_where_it_is_not_held_for_good() {
    // A 1.2 × 1.0 × 1.0 m block of 3.2 t, over the machine's 3 t payload: lifted 0.3 m for the
    // hold check (the driver checks the payload when a command starts, and at the start it
    // lay on the ground), it then hangs in the jaws, and the driver refuses to move the arm.
    let mesh = cairn_drivers::mesh::box_mesh([1.2, 1.0, 1.0]);
    let (heavy, _) = Stone::from_mesh("big".parse().unwrap(), mesh, 2700.0).unwrap();
    assert!(heavy.mass() > 3000.0);
    let lying = Pose::translation(5.5, 0.5, 0.5);
    let (_driver, _ds, ex, truth) = site_with("place-c", (heavy.clone(), lying));
    let held = pick_of(&ex, (heavy, lying), 1.3);
    assert!(ex.overloaded(), "load {:?}", ex.client.gripper());
    let never = || false;
    // The set-down after a slip or a failed placement: its lowering is refused, so the stone
    // is let go where it hangs and the jaws back off.
    let below_tcp = 0.1 + 0.5;
    ex.set_down(below_tcp, 0.0, &never).unwrap();
    let g = ex.client.gripper().unwrap();
    assert!(g.load < 0.05 * held.expected_load, "released: load {:.0} N", g.load);
    assert!(!ex.overloaded());
    std::thread::sleep(Duration::from_millis(500));
    let (now, in_jaws) = truth.pose("big").unwrap();
    assert!(!in_jaws);
    assert!((now.translation.z - 0.5).abs() < 0.05, "on the ground again: z {:.3} m", now.translation.z);
}

#[test]
fn jaws_a_stone_has_left_are_not_lowered_after_the_slip() {
    let (_driver, _ds, ex, truth) = site("place-d");
    let held = pick(&ex);
    let never = || false;
    // The stone drops out of the jaws (opened under it), onto the ground below the tool.
    ex.open(1.5, &never).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let (lying, in_jaws) = truth.pose("blk").unwrap();
    assert!(!in_jaws);
    let before = ex.motion.tcp(&ex.joints().unwrap()).unwrap().translation.vector;
    // The set-down of the slip, the stone believed to reach 0.1 m below the tool centre
    // (lowered for that, the jaws would come down over the block, the palm onto it).
    let lowest = std::sync::Mutex::new(f64::INFINITY);
    let watch = || {
        if let Some(z) = ex.joints().ok().and_then(|q| ex.motion.tcp(&q).ok()).map(|t| t.translation.z) {
            let mut l = lowest.lock().unwrap();
            *l = l.min(z);
        }
        false
    };
    ex.let_go_after_slip(&held, 0.1, 0.0, &watch).unwrap();
    let low = *lowest.lock().unwrap();
    assert!(low > before.z - 0.01, "lowered from {:.2} m to {low:.2} m", before.z);
    std::thread::sleep(Duration::from_millis(300));
    let (now, _) = truth.pose("blk").unwrap();
    assert!((now.translation.vector - lying.translation.vector).norm() < 0.01, "the jaws moved the stone below them");
}
