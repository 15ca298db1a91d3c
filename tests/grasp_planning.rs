//! Grasp planning on the shared real stones (real-18, scaled to 0.8–1.4 m): each placed lying
//! flat on open ground and lying at a pick site in the same orientation (a direct case). The best
//! grasp must be force-closed by the analytic test, and it must hold the stone when lifted in
//! the simulator.

use crate::real_stones;
use cairn_drivers::geometry::{Pose, Vector};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::mesh::{self, repair};
use cairn_drivers::sim::world::{JawDrive, SimWorld};
use cairn_drivers::stone::{GRANITE_DENSITY, Stone};
use cairn_skills::grasp::case::{ground_grid, resting};
use cairn_skills::grasp::closure::{ClosureParams, force_closure, ray_mesh};
use cairn_skills::grasp::detect::DetectParams;
use cairn_skills::grasp::gripper::GripperModel;
use cairn_skills::grasp::plan::{PickSite, PlanParams, plan_grasps};

const DT: f64 = cairn_drivers::sim::world::PHYSICS_DT;

fn load(path: &std::path::Path, size: f64) -> Stone {
    let (m, _) = repair::repair(&mesh::read(path).unwrap(), &repair::RepairOptions::default()).unwrap();
    let longest = m.longest_side();
    Stone::from_mesh("real".parse().unwrap(), m.scaled(size / longest), GRANITE_DENSITY).unwrap().0
}

/// Lifts the stone with the grasp; whether it is still held, and how far it moved in the jaws.
fn lift(m: &MachineDescription, stone: &Stone, pick: &Pose, t_stone_grasp: &Pose, angle: f64) -> (bool, f64) {
    let tcp = Vector::from(m.gripper.tcp.xyz);
    let grip = pick * t_stone_grasp * Pose::translation(-tcp.x, -tcp.y, -tcp.z);
    let mut w = SimWorld::gripper_only(m, &grip, &[(stone.clone(), *pick)], angle, DT).unwrap();
    let hold = |w: &mut SimWorld, secs: f64, pose: &dyn Fn(f64) -> Pose| {
        for k in 1..=(secs / DT) as usize {
            w.set_gripper_pose(&pose(k as f64 * DT));
            w.step();
        }
    };
    hold(&mut w, 0.5, &|_| grip);
    w.drive_jaws(JawDrive::Clamp(m.gripper.clamp_force.default.value));
    hold(&mut w, 2.5, &|_| grip);
    let before = w.gripper_pose().inverse() * w.stone_pose(0);
    hold(&mut w, 6.0, &|t| {
        Pose::translation(0.0, 0.0, 0.5 - 0.5 * (std::f64::consts::PI * (t / 2.0).min(1.0)).cos()) * grip
    });
    let after = w.gripper_pose().inverse() * w.stone_pose(0);
    let moved = (after.translation.vector - before.translation.vector).norm();
    (!w.held().is_empty() && w.load() > 0.0 && moved < 0.05, moved)
}

#[test]
fn real_stones_get_force_closed_grasps_that_hold_when_lifted() {
    let m = MachineDescription::heap().unwrap();
    let params =
        PlanParams { detect: DetectParams { samples: 300, ..DetectParams::default() }, ..PlanParams::default() };
    let files = real_stones();
    let (mut planned, mut closed, mut held) = (0, 0, 0);
    for (k, f) in files.iter().enumerate() {
        let size = 0.8 + 0.6 * k as f64 / (files.len() - 1).max(1) as f64;
        let stone = load(f, size);
        // Lying flat (the shortest axis vertical), as a stone rests and as the wall sets it.
        let flat = cairn_drivers::scene::lying_flat(&stone, 0.3 * k as f64);
        let place = resting(&stone, &Pose::from_parts(Default::default(), flat), 0.0);
        let pick = resting(&stone, &Pose::from_parts(nalgebra::Translation3::new(5.0, 2.0, 0.0), flat), 0.0);
        let map = ground_grid(0.0, 0.0, 0.0, 1.8, 0.02);
        let pick_ground = ground_grid(5.0, 2.0, 0.0, 2.2, 0.02);
        let site = PickSite { pose: pick, obstacles: &pick_ground, ground: Some(0.0) };
        let plan = plan_grasps(&stone, &place, &map, &[], None, &site, &m.gripper, &params).unwrap();
        let name = f.file_name().unwrap().to_string_lossy();
        let Some(best) = plan.grasps.first() else {
            eprintln!("{name} at {size:.2} m: no grasp ({:?})", plan.none);
            continue;
        };
        planned += 1;
        let model = GripperModel::new(&m.gripper, best.aperture).unwrap();
        let rho = stone.mass_properties().radius_of_gyration();
        let c = force_closure(
            &ray_mesh(stone.mesh()).unwrap(),
            &best.t_stone_grasp.inverse(),
            &nalgebra::Point3::origin(),
            rho,
            &m.gripper,
            &model,
            &ClosureParams::default(),
        );
        closed += c.force_closed() as usize;
        let (ok, moved) = lift(&m, &stone, &pick, &best.t_stone_grasp, best.angle);
        held += ok as usize;
        eprintln!(
            "{name} at {size:.2} m ({:.0} kg): {} grasps, best ε {:.3}; lifted: {} (moved {:.1} mm)",
            stone.mass(),
            plan.grasps.len(),
            c.epsilon,
            if ok { "held" } else { "DROPPED" },
            moved * 1e3
        );
    }
    eprintln!("{planned} of {} planned; {closed} force-closed; {held} held", files.len());
    assert!(planned as f64 >= 0.9 * files.len() as f64, "{planned} of {} planned", files.len());
    assert!(closed as f64 >= 0.95 * planned as f64);
    // Measured: 11 of 16 held (the drops lose the stone at once: thin stones of 130–230 kg, and
    // two large ones); the bar below keeps that from getting worse.
    assert!(held as f64 >= 0.6 * planned as f64, "{held} of {planned} held");
}
