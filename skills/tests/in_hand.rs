//! In-hand refinement corrects a believed stone-in-gripper transform from a scan that also
//! shows the gripper.

use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::{Point, Pose, Rotation, Vector, random_unit_vector};
use cairn_drivers::machine::{JointState, MachineDescription};
use cairn_drivers::mesh::sample::sample_surface;
use cairn_drivers::stone::procedural::{BoulderParams, boulder};
use cairn_skills::perception::accumulate::SelfFilter;
use cairn_skills::perception::icp::IcpParams;
use cairn_skills::perception::in_hand::refine_in_hand;
use cairn_skills::perception::index::PointIndex;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn corrects_the_grasp_and_ignores_the_gripper() {
    let within = refined_within(5.0, 0.005, 0.5);
    assert!(within >= 7, "{within} of 8");
}

/// A belief turned 17° off (a dump stone localized from one side; seed 3's first stone) is
/// corrected too.
#[test]
fn corrects_a_grasp_believed_far_off() {
    let within = refined_within(17.0, 0.01, 1.0);
    // (From the belief alone: 7 of 8, one run off by 0.7 m and 93°.)
    assert_eq!(within, 8);
}

/// How many of eight held stones, believed 3 cm and `angle_deg` off, are refined to within
/// `metres` and `degrees`.
fn refined_within(angle_deg: f64, metres: f64, degrees: f64) -> usize {
    let desc = MachineDescription::heap().unwrap();
    let fk = desc.kinematics().unwrap();
    let filter = SelfFilter::new(&desc, 0.03).unwrap();
    let q = JointState(vec![0.2, -0.6, 1.3, 0.4, 1.2, 0.0, 0.3]);
    let gripper = desc.links.iter().position(|l| l.name.value == "gripper").unwrap();
    let t_world_gripper = fk.link_poses(&q).unwrap()[gripper];
    let jaw = 0.3;
    let mut within = 0;
    for seed in 0..8u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(40 + seed);
        let stone =
            boulder("h".parse().unwrap(), 60 + seed, &BoulderParams { median_mass: 700.0, ..BoulderParams::default() })
                .unwrap();
        let model = sample_surface(stone.mesh(), 10_000, &mut rng);
        let index = PointIndex::new(&model.points).unwrap();
        // Truth: the stone centred ahead of the palm, between the jaws.
        let t_gripper_stone = Pose::from_parts(
            Vector::new(1.05, 0.0, 0.174).into(),
            Rotation::from_scaled_axis(random_unit_vector(&mut rng) * rng.random_range(0.0..3.0)),
        );
        let believed = Pose::from_parts(
            (random_unit_vector(&mut rng) * 0.03).into(),
            Rotation::from_scaled_axis(random_unit_vector(&mut rng) * angle_deg.to_radians()),
        ) * t_gripper_stone;
        let t_world_stone = t_world_gripper * t_gripper_stone;
        let sensor = fk.sensor_pose(&q, "cabin_left").unwrap().translation.vector;
        let raw = sample_surface(stone.mesh(), 8000, &mut rng);
        let mut pts: Vec<Point> = raw
            .points
            .iter()
            .zip(raw.normals.as_ref().unwrap())
            .map(|(p, n)| (t_world_stone * p, t_world_stone.rotation * n))
            .filter(|(p, n)| n.dot(&(Point::from(sensor) - p)) > 0.0)
            .map(|(p, _)| p + random_unit_vector(&mut rng) * 0.003)
            .collect();
        let stone_points = pts.len();
        // The palm seen too: points on its face.
        for _ in 0..1500 {
            let local = Point::new(0.25 + 0.15, rng.random_range(-0.5..0.5), 0.174 + rng.random_range(-0.3..0.3));
            pts.push(t_world_gripper * local);
        }
        let scan = PointCloud { points: pts, normals: None, labels: None };
        let r = refine_in_hand(&scan, &t_world_gripper, &believed, jaw, &model, &index, &filter, &IcpParams::default())
            .unwrap();
        assert!(r.points_used <= stone_points + 50, "gripper points left: {} of {stone_points}", r.points_used);
        let e = r.t_gripper_stone * t_gripper_stone.inverse();
        if e.translation.vector.norm() < metres && e.rotation.angle() < degrees.to_radians() {
            within += 1;
        } else {
            eprintln!(
                "case {seed}: {:.1} mm {:.2}°",
                e.translation.vector.norm() * 1e3,
                e.rotation.angle().to_degrees()
            );
        }
    }
    within
}
