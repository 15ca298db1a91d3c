//! The wall planner's seats in the simulator: each plan stone of a generated scenario released
//! alone a little above its planned seat (as the machine lets go of it), in the simulator's
//! own world, must stay there.

use cairn_drivers::format::scenario::Source;
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::sim::world::{SimWorld, Surroundings};
use cairn_drivers::sim::{carry_pose, world_stones};
use cairn_skills::wall::scenario::{BuildParams, generate};

/// Each ground-course plan stone released 2 cm above its seat, tilted `tilt_deg` about x, in
/// the simulator's world with the arm turned away: how far it moves and turns in 5 s.
fn released(seed: u64, tilt_deg: f64) -> Vec<(String, f64, f64)> {
    let b = generate(&BuildParams { seed, ..Default::default() }).unwrap();
    let Source::Inline(plan) = &b.scenario.task.wall_plan else { unreachable!() };
    let m = MachineDescription::heap().unwrap();
    let kin = m.kinematics().unwrap();
    let mut q = carry_pose();
    q.0[0] = std::f64::consts::PI; // the arm behind the cabin, away from the wall
    let stones = world_stones(&b.scenario.world, &b.catalog).unwrap();
    let around = Surroundings { terrain: b.scenario.world.terrain.clone(), physics: b.scenario.world.physics.clone() };
    let dt = 1.0 / b.scenario.world.physics.step_hz;
    let mut out = Vec::new();
    for (k, ps) in plan.stones.iter().enumerate().filter(|(k, _)| b.wall.course[*k] == 0) {
        let _ = k;
        let Some((stone, _)) = stones.iter().find(|(s, _)| s.id() == &ps.id.value) else { continue };
        let seat = ps.t_world_stone();
        let tilt = nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::x_axis(), tilt_deg.to_radians());
        let release = cairn_drivers::geometry::Pose::from_parts(
            (seat.translation.vector + nalgebra::Vector3::z() * 0.02).into(),
            tilt * seat.rotation,
        );
        let mut w = SimWorld::new(&m, &kin, &around, &[(stone.clone(), release)], &q, 0.5, dt).unwrap();
        for _ in 0..(5.0 / dt) as usize {
            w.step();
        }
        let t = w.stone_pose(0);
        let moved = (t.translation.vector - seat.translation.vector).norm();
        let turned = t.rotation.angle_to(&seat.rotation).to_degrees();
        out.push((ps.id.value.as_str().to_string(), moved, turned));
    }
    out
}

/// `CAIRN_SEEDS=1,2,3 cargo test --release -p cairn-skills --test tests seats -- --ignored --nocapture`
#[test]
#[ignore = "a measurement (a minute)"]
fn ground_seats_released_in_the_simulator() {
    let seeds: Vec<u64> = std::env::var("CAIRN_SEEDS")
        .ok()
        .map_or(vec![1, 2, 3], |s| s.split(',').filter_map(|x| x.parse().ok()).collect());
    for seed in seeds {
        for tilt in [0.0, 2.0, -2.0] {
            for (id, moved, turned) in released(seed, tilt) {
                eprintln!("seed {seed} tilt {tilt:+.0}° {id}: moved {:.0} mm, turned {turned:.1}°", moved * 1000.0);
            }
        }
    }
}
