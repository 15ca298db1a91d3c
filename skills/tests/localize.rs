//! Global alignment + ICP from a segment alone: a stone lying in an arbitrary orientation,
//! seen from one side, is localized — or the result says it is not confident.

use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::{Point, Pose, Rotation, UnitVector, Vector, random_unit_vector};
use cairn_drivers::mesh::sample::sample_surface;
use cairn_drivers::stone::procedural::{BoulderParams, boulder};
use cairn_skills::perception::icp::IcpParams;
use cairn_skills::perception::index::PointIndex;
use cairn_skills::perception::localize::localize;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn localizes_from_a_segment_or_says_it_cannot() {
    let coarse = IcpParams { max_iterations: 25, end_distance: 0.05, ..IcpParams::default() };
    let fine = IcpParams::default();
    let (mut good, mut unsure, mut wrong) = (0, 0, 0);
    let cases = 20;
    for seed in 0..cases {
        let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
        let stone = boulder("s".parse().unwrap(), 500 + seed, &BoulderParams::default()).unwrap();
        let model = sample_surface(stone.mesh(), 8000, &mut rng);
        let index = PointIndex::new(&model.points).unwrap();
        let t_world_stone = Pose::from_parts(
            Vector::new(rng.random_range(3.0..6.0), rng.random_range(-4.0..-2.0), 0.5).into(),
            Rotation::from_scaled_axis(random_unit_vector(&mut rng) * rng.random_range(0.0..std::f64::consts::PI)),
        );
        // The sensor sits high above the machine; what faces it is seen.
        let sensor = Point::new(0.0, 0.0, 4.0);
        let raw = sample_surface(stone.mesh(), 6000, &mut rng);
        let pts: Vec<Point> = raw
            .points
            .iter()
            .zip(raw.normals.as_ref().unwrap())
            .map(|(p, n)| (t_world_stone * p, t_world_stone.rotation * n))
            .filter(|(p, n)| n.dot(&(sensor - p)) > 0.0)
            .map(|(p, _)| {
                let ray = UnitVector::new_normalize(p - sensor);
                p + ray.into_inner() * (0.005 * (rng.random::<f64>() - 0.5))
            })
            .collect();
        let segment = PointCloud { points: pts, normals: None, labels: None };
        let loc = localize(&segment, &model, &index, &coarse, &fine).unwrap();
        let e = loc.icp.t_target_source * t_world_stone;
        let ok = e.translation.vector.norm() < 0.01 && e.rotation.angle() < 1f64.to_radians();
        match (ok, loc.is_confident(0.8)) {
            (true, _) => good += 1,
            (false, false) => unsure += 1,
            (false, true) => {
                wrong += 1;
                eprintln!(
                    "case {seed}: confident but wrong: {:.3} m, {:.1}°, fitness {:.2}",
                    e.translation.vector.norm(),
                    e.rotation.angle().to_degrees(),
                    loc.icp.fitness
                );
            }
        }
    }
    eprintln!("{good} localized, {unsure} reported unsure, {wrong} confidently wrong of {cases}");
    assert!(good * 10 >= cases * 9, "{good} of {cases}");
    assert_eq!(wrong, 0);
}
