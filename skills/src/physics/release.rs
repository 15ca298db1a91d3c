//! A stone let go in the air by the jaws, as a flip lets it go: the simulator's own world with
//! the gripper alone (its jaws, their friction and speed), the jaws closed on the stone at its
//! release, opened at once and all the way, backed out along the approach, and the stone
//! stepped until still. Dropped with no jaws near, a flip's stone lands where settling says;
//! let go by jaws that close across a tilted axis, the lower jaw is under it, and it slid and
//! rolled off that jaw in 5 of 10 flips of seeds 2–13 (up to 2.4 m and 160° from its drop's
//! rest: `flip_drops_land_where_planned` in tests/reorient.rs).

use cairn_drivers::geometry::{Pose, Vector};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::sim::world::{JawDrive, PHYSICS_DT, SimWorld};
use cairn_drivers::stone::Stone;

/// Where the stone comes to rest, let go with the tool centre point at `t_world_tcp`, the
/// stone at `release` in the jaws and the ground flat at `ground_z`; `None` when the world
/// cannot be built or the stone is still moving after 20 s.
pub fn let_go_in_air(
    machine: &MachineDescription,
    stone: &Stone,
    release: &Pose,
    t_world_tcp: &Pose,
    ground_z: f64,
) -> Option<Pose> {
    let g = &machine.gripper;
    // The simulator's ground lies at z = 0.
    let down = Pose::translation(0.0, 0.0, -ground_z);
    let (release, tcp) = (down * release, down * t_world_tcp);
    let t_gripper_tcp = Pose::translation(g.tcp.xyz[0], g.tcp.xyz[1], g.tcp.xyz[2]);
    let gripper = |tcp: &Pose| tcp * t_gripper_tcp.inverse();
    let wide = g.angle_for_aperture(g.max_aperture.value)?;
    let mut w = SimWorld::gripper_only(machine, &gripper(&tcp), &[(stone.clone(), release)], wide, PHYSICS_DT).ok()?;
    // Closed on the stone, held still where it is released until the jaws stop on it.
    w.drive_jaws(JawDrive::Clamp(g.clamp_force.max));
    let steps = |secs: f64| (secs / PHYSICS_DT).round() as usize;
    for k in 0..steps(3.0) {
        w.set_stone_pose(0, &release);
        w.step();
        if k > steps(0.2) && !w.jaws_moving() {
            break;
        }
    }
    w.set_stone_pose(0, &release);
    w.drive_jaws(JawDrive::Angle(wide));
    for _ in 0..steps(1.0) {
        w.step();
    }
    // Backed out along the approach and up (the excavator's retreat), over 2 s.
    let back = Pose::from_parts(
        (tcp.translation.vector - tcp.rotation * Vector::x() * 0.6 + Vector::z() * 0.3).into(),
        tcp.rotation,
    );
    let n = steps(2.0);
    for k in 1..=n {
        let s = 0.5 - 0.5 * (std::f64::consts::PI * k as f64 / n as f64).cos();
        w.set_gripper_pose(&gripper(&tcp.lerp_slerp(&back, s)));
        w.step();
    }
    // Still: its farthest point moving under 1 cm/s for half a second.
    let reach = stone.bounding_radius();
    let (mut still, mut last) = (0.0, w.stone_pose(0));
    for _ in 0..steps(20.0) {
        w.step();
        let now = w.stone_pose(0);
        let moved =
            (now.translation.vector - last.translation.vector).norm() + now.rotation.angle_to(&last.rotation) * reach;
        still = if moved < 0.01 * PHYSICS_DT { still + PHYSICS_DT } else { 0.0 };
        last = now;
        if still >= 0.5 {
            return Some(down.inverse() * last);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_drivers::geometry::Rotation;

    /// A block held from above across its width, the jaws level, let go 0.4 m up: it drops
    /// flat onto the ground under its release, as a drop with no jaws near does.
    #[test]
    fn a_block_let_go_by_level_jaws_lands_under_its_release() {
        let m = MachineDescription::heap().unwrap();
        let (block, _) =
            Stone::from_mesh("blk".parse().unwrap(), cairn_drivers::mesh::box_mesh([0.8, 0.6, 0.6]), 2700.0).unwrap();
        let release = Pose::translation(3.0, 1.0, 0.7);
        // Approach (x) straight down, closing (y) along world y, the TCP 10 cm above the centre.
        let r = Rotation::from_basis_unchecked(&[-Vector::z(), Vector::y(), Vector::x()]);
        let tcp = Pose::from_parts(nalgebra::Translation3::new(3.0, 1.0, 0.8), r);
        for ground in [0.0, 0.25] {
            let lift = Pose::translation(0.0, 0.0, ground);
            let landed = let_go_in_air(&m, &block, &(lift * release), &(lift * tcp), ground).expect("still");
            let want = Pose::translation(3.0, 1.0, 0.3 + ground);
            let d = (landed.translation.vector - want.translation.vector).norm();
            let a = landed.rotation.angle_to(&want.rotation).to_degrees();
            assert!(d < 0.03 && a < 3.0, "ground {ground}: landed {d:.3} m and {a:.1}° off");
        }
    }
}
