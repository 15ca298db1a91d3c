//! Slip is physics: the simulator's jaws, driven by force-limited motors, hold a stone gripped
//! across its centre of mass and let one gripped far off it with a low clamp force slip.

use cairn_drivers::geometry::{Point, Pose, Rotation, Vector};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::sim::world::{JawDrive, SimWorld};
use cairn_drivers::stone::Stone;
use cairn_drivers::stone::procedural::{BoulderParams, boulder};

/// The simulator's physics step.
const DT: f64 = cairn_drivers::sim::world::PHYSICS_DT;

/// The gripper pointing down (its x axis to −z), closing along world y, with its TCP at `tcp`.
fn gripper_above(g: &MachineDescription, tcp: Point) -> Pose {
    let m = nalgebra::Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0);
    let r = Rotation::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(m));
    let t_gripper_tcp = Vector::from(g.gripper.tcp.xyz);
    Pose::from_parts((tcp.coords - r * t_gripper_tcp).into(), r)
}

/// Rests `stone` on the ground, grips it with the TCP `offset` from its centre of mass along
/// world x with `force`, lifts it 1 m in 2 s and holds it for 8 s. Returns the stone's motion
/// in the gripper frame from the end of closing to the end (m) and whether it is still held.
fn lift(stone: Stone, offset: f64, force: f64) -> (f64, bool) {
    let (creep, held, _) = lift_weighed(stone, offset, force);
    (creep, held)
}

/// [`lift`], with the gripper's load (N) clamped on the ground, lifted, and set down again,
/// and the stone's weight.
fn lift_weighed(stone: Stone, offset: f64, force: f64) -> (f64, bool, [f64; 4]) {
    let m = MachineDescription::heap().unwrap();
    // Resting as generated, turned about z so that the jaws close across its narrower side.
    let extent = |axis: usize| {
        let (lo, hi) =
            stone.mesh().vertices().iter().fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v[axis]), hi.max(v[axis])));
        hi - lo
    };
    let turn = if extent(1) > extent(0) { std::f64::consts::FRAC_PI_2 } else { 0.0 };
    let r = Rotation::from_euler_angles(0.0, 0.0, turn);
    let lowest = stone.mesh().vertices().iter().map(|v| (r * v).z).fold(f64::INFINITY, f64::min);
    let t_world_stone = Pose::from_parts(nalgebra::Translation3::new(0.0, 0.0, -lowest + 0.002), r);
    let com = Point::from(t_world_stone.translation.vector);
    let grip = gripper_above(&m, com + Vector::new(offset, 0.0, 0.0));
    let open = m.gripper.angle_for_aperture(1.7).unwrap();
    let mass = stone.mass();
    let mut w = SimWorld::gripper_only(&m, &grip, &[(stone, t_world_stone)], open, DT).unwrap();
    let run = |w: &mut SimWorld, secs: f64, mut pose: Box<dyn FnMut(f64) -> Pose>| {
        let n = (secs / DT).round() as usize;
        for k in 1..=n {
            w.set_gripper_pose(&pose(k as f64 * DT));
            w.step();
        }
    };
    run(&mut w, 0.5, Box::new(move |_| grip));
    w.drive_jaws(JawDrive::Clamp(force));
    run(&mut w, 2.5, Box::new(move |_| grip));
    let on_ground = w.load();
    let t_gripper_stone0 = w.gripper_pose().inverse() * w.stone_pose(0);
    run(
        &mut w,
        10.0,
        Box::new(move |t| {
            // A smooth lift (cosine ramp: peak acceleration 1.2 m/s², as a machine lifts).
            let up = 0.5 - 0.5 * (std::f64::consts::PI * (t / 2.0).min(1.0)).cos();
            Pose::translation(0.0, 0.0, up) * grip
        }),
    );
    let t_gripper_stone = w.gripper_pose().inverse() * w.stone_pose(0);
    let creep = (t_gripper_stone.translation.vector - t_gripper_stone0.translation.vector).norm();
    eprintln!(
        "mass {mass:.0} kg, offset {offset} m, {force} N: moved {:.2} mm in the jaws, clamp {:.0} N, load {:.0} N",
        creep * 1e3,
        w.clamp_force(),
        w.load()
    );
    let held = !w.held().is_empty() && w.load() > 0.0;
    let lifted = w.load();
    // Down again, 2 cm lower than it was lifted from: the ground takes the weight.
    run(
        &mut w,
        3.0,
        Box::new(move |t| {
            let up = 1.0 - 1.02 * (0.5 - 0.5 * (std::f64::consts::PI * (t / 2.0).min(1.0)).cos());
            Pose::translation(0.0, 0.0, up) * grip
        }),
    );
    (creep, held, [on_ground, lifted, w.load(), mass * 9.81])
}

fn stones() -> Vec<Stone> {
    (0..80)
        .filter_map(|s| boulder(format!("c{s}").parse().unwrap(), 4000 + s, &BoulderParams::default()).ok())
        .filter(|s| (850.0..1150.0).contains(&s.mass()))
        .take(6)
        .collect()
}

/// The calibration: every stone the jaws hold creeps less than 1 cm in the lift, a third of
/// what counts as a slip (the stones start as generated, not settled, and how they rock until
/// the jaws reach them moves the figure by millimetres: 2–4 mm without rolling resistance,
/// 2–6 mm with it). (A grasp
/// straight down across the centre of mass can still lose a stone whose contacts sit above it
/// — two of these six turn out of the jaws under their weight, or slip in them; choosing grasps
/// that hold is the grasp planner's part. At most two may drop or slip here.)
#[test]
fn a_grasp_across_the_centre_of_mass_of_a_tonne_holds() {
    let mut dropped = 0;
    for s in stones() {
        let (creep, held) = lift(s, 0.0, 25_000.0);
        // Turned 3 cm or more in the jaws is a slip, whether or not they still hold it.
        if held && creep < 0.03 {
            assert!(creep < 0.01, "crept {:.1} mm", creep * 1e3);
        } else {
            dropped += 1;
        }
    }
    assert!(dropped <= 2, "{dropped} of 6 dropped or slipped");
}

/// The load the gripper reports is what it carries: near nothing while the clamped stone
/// rests on the ground, its weight once lifted, and nothing again once set down (the
/// placement's guard stops the set-down on that fall).
#[test]
fn the_load_is_the_weight_the_jaws_carry() {
    let mut weighed = 0;
    for s in stones() {
        let (_, held, [on_ground, lifted, set_down, weight]) = lift_weighed(s, 0.0, 25_000.0);
        eprintln!(
            "load on the ground {on_ground:.0} N, lifted {lifted:.0} N, set down {set_down:.0} N, weight {weight:.0} N"
        );
        assert!(on_ground < 0.3 * weight && set_down < 0.3 * weight);
        if held {
            assert!((lifted - weight).abs() < 0.1 * weight);
            weighed += 1;
        }
    }
    assert!(weighed >= 4);
}

#[test]
fn far_off_the_centre_of_mass_with_a_low_force_it_slips() {
    for s in stones() {
        let (moved, held) = lift(s, 0.3, 8_000.0);
        assert!(moved > 0.05 && !held, "moved only {:.1} mm", moved * 1e3);
    }
}

/// The planner's part (`CAIRN_SEEDS=A-B` for other scenes): on generated scenes (a boulder to place between built neighbours, lying
/// in the dump as it will lie in the wall — a direct case; arbitrary orientations at the pick
/// mostly need reorientation, issue 7), the best planned grasp, executed at the pick pose in
/// the simulator with the default clamp force, holds the stone through the lift.
#[test]
fn planned_grasps_hold_when_lifted_in_the_simulator() {
    use cairn_drivers::scene::{SceneParams, generate};
    use cairn_skills::grasp::case::case_from_scene;
    use cairn_skills::grasp::detect::DetectParams;
    use cairn_skills::grasp::plan::PlanParams;
    let m = MachineDescription::heap().unwrap();
    let params =
        PlanParams { detect: DetectParams { samples: 400, ..DetectParams::default() }, ..PlanParams::default() };
    let (mut planned, mut held_ok) = (0, 0);
    let seeds: Vec<u64> = std::env::var("CAIRN_SEEDS")
        .ok()
        .and_then(|v| {
            let (a, b) = v.split_once('-')?;
            Some((a.parse().ok()?..=b.parse().ok()?).collect())
        })
        .unwrap_or((1..=10).collect());
    for &seed in &seeds {
        let scene = generate(&SceneParams { seed, ..SceneParams::default() }).unwrap();
        let mut case = case_from_scene(&scene, None).unwrap();
        let lying = Pose::from_parts(case.pick.translation, case.place.rotation);
        case.pick = cairn_skills::grasp::case::resting(&case.stone, &lying, 0.0);
        let plan = case.plan(&m.gripper, &params).unwrap();
        let Some(best) = plan.grasps.first() else {
            eprintln!("seed {seed}: no grasp ({:?})", plan.none);
            continue;
        };
        planned += 1;
        let t_world_grasp = case.pick * best.t_stone_grasp;
        let tcp = Vector::from(m.gripper.tcp.xyz);
        let grip = t_world_grasp * Pose::translation(-tcp.x, -tcp.y, -tcp.z);
        let mut w = SimWorld::gripper_only(&m, &grip, &[(case.stone.clone(), case.pick)], best.angle, DT).unwrap();
        for _ in 0..(0.5 / DT) as usize {
            w.set_gripper_pose(&grip);
            w.step();
        }
        w.drive_jaws(JawDrive::Clamp(m.gripper.clamp_force.default.value));
        for _ in 0..(2.5 / DT) as usize {
            w.set_gripper_pose(&grip);
            w.step();
        }
        let before = w.gripper_pose().inverse() * w.stone_pose(0);
        let n = (8.0 / DT) as usize;
        for k in 1..=n {
            let t = k as f64 * DT;
            let up = 0.5 - 0.5 * (std::f64::consts::PI * (t / 2.0).min(1.0)).cos();
            w.set_gripper_pose(&(Pose::translation(0.0, 0.0, up) * grip));
            w.step();
        }
        let after = w.gripper_pose().inverse() * w.stone_pose(0);
        let creep = (after.translation.vector - before.translation.vector).norm();
        let held = !w.held().is_empty() && w.load() > 0.0 && creep < 0.05;
        eprintln!(
            "seed {seed}: {:.0} kg, best of {} grasps (aperture {:.2} m, ε {:?}): {} (moved {:.1} mm)",
            case.stone.mass(),
            plan.grasps.len(),
            best.aperture,
            best.epsilon,
            if held { "held" } else { "DROPPED" },
            creep * 1e3
        );
        let a = t_world_grasp.rotation * Vector::x();
        let cl = t_world_grasp.rotation * Vector::y();
        eprintln!(
            "   approach {:.2?} closing {:.2?} costs {:?} tier {:?}; stone at z {:.2}, tcp at z {:.2}",
            a.as_slice(),
            cl.as_slice(),
            best.costs,
            best.tier,
            case.pick.translation.vector.z,
            t_world_grasp.translation.vector.z
        );
        held_ok += held as usize;
    }
    eprintln!("{held_ok} of {planned} planned grasps held ({planned} of {} scenes planned)", seeds.len());
    // (Without a grasp: every force-closed one collides at the pick site, among the dump's
    // other stones — with 400 samples; the reorientation planner's case.)
    assert!(planned as f64 >= 0.7 * seeds.len() as f64, "only {planned} of {} scenes got a grasp", seeds.len());
    assert!(held_ok as f64 >= 0.8 * planned as f64, "{held_ok} of {planned} held");
}

/// Clamping and easing do not shove what the jaws hold: a block resting on the ground,
/// clamped at 60 kN, moves less than 5 mm, and eased to 5 kN, as a release does, less than
/// 3 mm. The jaw that follows the clamping one is a servo, which gives under the clamp; it
/// gave 45 mm at 60 kN, which pushed the block 23 mm across the ground as the jaws closed and
/// 26 mm back as the clamp eased, and shoved stones set on their seats in the wall 30–40 mm
/// along the closing axis as they were let go (seed 3's `b002`: 2 mm off its seat when it
/// touched down, 33 mm after the ease, then rolled off). Opening, the jaws stay centred on the
/// gripper: that servo, following jaw 0's position alone, lagged 28 mm behind it.
#[test]
fn easing_the_clamp_leaves_a_seated_stone_where_it_is() {
    let m = MachineDescription::heap().unwrap();
    let (block, _) =
        Stone::from_mesh("blk".parse().unwrap(), cairn_drivers::mesh::box_mesh([0.8, 0.6, 0.6]), 2700.0).unwrap();
    let t_world_stone = Pose::translation(0.0, 0.0, 0.301);
    let grip = gripper_above(&m, Point::new(0.0, 0.0, 0.4));
    let open = m.gripper.angle_for_aperture(0.9).unwrap();
    let mut w = SimWorld::gripper_only(&m, &grip, &[(block, t_world_stone)], open, DT).unwrap();
    // Runs for `secs`; the farthest the jaws' centre strayed from the gripper's meanwhile.
    let run = |w: &mut SimWorld, secs: f64| {
        let mut off_centre = 0.0f64;
        for _ in 0..(secs / DT).round() as usize {
            w.set_gripper_pose(&grip);
            w.step();
            off_centre = off_centre.max(w.jaws_centre().abs());
        }
        off_centre
    };
    run(&mut w, 0.5);
    w.drive_jaws(JawDrive::Clamp(60_000.0));
    run(&mut w, 2.0);
    let (clamped, force) = (w.stone_pose(0), w.clamp_force());
    w.drive_jaws(JawDrive::Clamp(5_000.0));
    run(&mut w, 1.0);
    let (eased, eased_to) = (w.stone_pose(0), w.clamp_force());
    w.drive_jaws(JawDrive::Angle(open));
    let off_centre = run(&mut w, 1.0);
    let opened_to = w.aperture();
    let (moved, opened) = (
        (eased.translation.vector - clamped.translation.vector).norm(),
        (w.stone_pose(0).translation.vector - eased.translation.vector).norm(),
    );
    let pushed = (clamped.translation.vector - t_world_stone.translation.vector).norm();
    eprintln!(
        "clamped at {force:.0} N (pushed {:.1} mm), eased to {eased_to:.0} N: moved {:.1} mm; opened to {opened_to:.3} \
         m: moved {:.2} mm, the jaws' centre at most {:.1} mm off",
        pushed * 1e3,
        moved * 1e3,
        opened * 1e3,
        off_centre * 1e3
    );
    assert!((force - 60_000.0).abs() < 3_000.0 && (eased_to - 5_000.0).abs() < 500.0, "clamp {force:.0} N");
    assert!(pushed < 0.005, "the closing pushed it {:.1} mm", pushed * 1e3);
    assert!(moved < 0.003, "the ease moved it {:.1} mm", moved * 1e3);
    assert!(opened < 0.001, "the opening moved it {:.1} mm", opened * 1e3);
    assert!((opened_to - 0.9).abs() < 0.01, "opened to {opened_to:.3} m");
    assert!(off_centre < 0.003, "the jaws' centre strayed {:.1} mm", off_centre * 1e3);
}
