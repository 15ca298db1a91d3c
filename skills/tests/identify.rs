//! Identification picks the right stone among ten.

use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::{Point, Pose, Rotation, UnitVector, Vector, random_unit_vector};
use cairn_drivers::mesh::sample::sample_surface;
use cairn_drivers::stone::procedural::{BoulderParams, boulder};
use cairn_skills::perception::identify::{IdentifyParams, Model, Verdict, identify};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn picks_the_right_stone_among_ten() {
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let stones: Vec<_> = (0..10)
        .map(|k| boulder(format!("s{k}").parse().unwrap(), 900 + k, &BoulderParams::default()).unwrap())
        .collect();
    let models: Vec<Model> =
        stones.iter().map(|s| Model::new(sample_surface(s.mesh(), 8000, &mut rng)).unwrap()).collect();
    let sensor = Point::new(0.0, 0.0, 4.0);
    let mut right = 0;
    for (k, s) in stones.iter().enumerate() {
        let t = Pose::from_parts(
            Vector::new(rng.random_range(3.0..6.0), rng.random_range(-4.0..-2.0), 0.5).into(),
            Rotation::from_scaled_axis(random_unit_vector(&mut rng) * rng.random_range(0.0..std::f64::consts::PI)),
        );
        let raw = sample_surface(s.mesh(), 4000, &mut rng);
        let pts: Vec<Point> = raw
            .points
            .iter()
            .zip(raw.normals.as_ref().unwrap())
            .map(|(p, n)| (t * p, t.rotation * n))
            .filter(|(p, n)| n.dot(&(sensor - p)) > 0.0)
            .map(|(p, _)| {
                p + UnitVector::new_normalize(p - sensor).into_inner() * (0.005 * (rng.random::<f64>() - 0.5))
            })
            .collect();
        let seg = PointCloud { points: pts, normals: None, labels: None };
        match identify(&seg, &models, &IdentifyParams::default()).unwrap() {
            Verdict::Identified { model, .. } if model == k => right += 1,
            other => eprintln!("stone {k}: {other:?}"),
        }
    }
    eprintln!("{right} of 10 identified");
    assert!(right >= 10 * 95 / 100, "{right} of 10");
}
