//! Global alignment + ICP from a segment alone: a stone lying in an arbitrary orientation,
//! seen from one side, is localized — or the result says it is not confident.

use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::{Point, Pose, Rotation, UnitVector, Vector, random_unit_vector};
use cairn_drivers::mesh::sample::sample_surface;
use cairn_drivers::stone::procedural::{BoulderParams, boulder};
use cairn_skills::perception::index::PointIndex;
use cairn_skills::perception::localize::{Localization, LocalizeParams, MIN_FITNESS, localize};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn localizes_from_a_segment_or_says_it_cannot() {
    let params = LocalizeParams::default();
    let mut tally = Tally::default();
    for seed in 0..20 {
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
        let loc = localize(&segment, &model, &index, &params).unwrap();
        tally.record(&loc, &t_world_stone, &format!("case {seed}"));
    }
    tally.check("one stone alone");
}

/// Localizations scored against the truth: right (within 1 cm and 1°), reported unsure, or
/// confidently wrong.
#[derive(Default)]
struct Tally {
    good: usize,
    unsure: usize,
    wrong: usize,
    lowest_good_fitness: Option<f64>,
}

impl Tally {
    fn record(&mut self, loc: &Localization, t_world_stone: &Pose, case: &str) {
        let e = loc.icp.t_target_source * t_world_stone;
        let ok = e.translation.vector.norm() < 0.01 && e.rotation.angle() < 1f64.to_radians();
        if ok {
            self.good += 1;
            self.lowest_good_fitness = Some(self.lowest_good_fitness.unwrap_or(1.0).min(loc.icp.fitness));
        } else if loc.is_confident(MIN_FITNESS) {
            self.wrong += 1;
            eprintln!(
                "{case}: confident but wrong: {:.3} m, {:.1}°, fitness {:.3}, runner-up {:?}",
                e.translation.vector.norm(),
                e.rotation.angle().to_degrees(),
                loc.icp.fitness,
                loc.runner_up.as_ref().map(|r| r.fitness)
            );
        } else {
            self.unsure += 1;
        }
    }

    /// At least 90 % right, none confidently wrong.
    fn check(&self, what: &str) {
        let cases = self.good + self.unsure + self.wrong;
        eprintln!(
            "{what}: {} localized, {} reported unsure, {} confidently wrong of {cases}; lowest fitness of a right pose {:?}",
            self.good, self.unsure, self.wrong, self.lowest_good_fitness
        );
        assert!(self.good * 10 >= cases * 9, "{what}: {} of {cases}", self.good);
        assert_eq!(self.wrong, 0, "{what}");
    }
}

/// What LiDARs at `sensors` see of `surfaces` (dense samples, each with a label): per sensor,
/// the nearest sample in each 0.25° × 0.25° bin of azimuth and elevation (an angular z-buffer,
/// so that stones hide what lies behind them), with 5 mm range noise; merged.
fn scan(surfaces: &PointCloud, sensors: &[Point], rng: &mut ChaCha8Rng) -> PointCloud {
    let bin = 0.25f64.to_radians();
    let labels = surfaces.labels.as_ref().unwrap();
    let mut out = PointCloud { points: Vec::new(), normals: None, labels: Some(Vec::new()) };
    for s in sensors {
        let mut nearest: std::collections::BTreeMap<(i64, i64), (f64, usize)> = Default::default();
        for (i, p) in surfaces.points.iter().enumerate() {
            let d = p - s;
            let r = d.norm();
            let key = ((d.y.atan2(d.x) / bin).floor() as i64, ((d.z / r).asin() / bin).floor() as i64);
            let e = nearest.entry(key).or_insert((f64::INFINITY, i));
            if r < e.0 {
                *e = (r, i);
            }
        }
        for (_, (_, i)) in nearest {
            let p = surfaces.points[i];
            let ray = (p - s).normalize();
            out.points.push(p + ray * rng.random_range(-0.005..0.005));
            out.labels.as_mut().unwrap().push(labels[i]);
        }
    }
    out
}

#[test]
fn localizes_stones_lying_among_others_in_a_dump() {
    use cairn_drivers::cloud::SourceLabel;
    use cairn_skills::perception::cloud::voxel_downsample;
    use cairn_skills::perception::segment::segment_objects;
    let params = LocalizeParams::default();
    let mut tally = Tally::default();
    for scene in 0..6u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(70 + scene);
        // Five boulders dropped in arbitrary orientations on a 4 m × 4 m dump, resting on the
        // ground, packed as close as 5 cm between bounding spheres.
        let mut placed: Vec<(Point, f64)> = Vec::new();
        let mut stones = Vec::new();
        let mut surfaces = PointCloud { points: Vec::new(), normals: None, labels: Some(Vec::new()) };
        while stones.len() < 5 {
            let stone = boulder("s".parse().unwrap(), rng.random(), &BoulderParams::default()).unwrap();
            let r =
                Rotation::from_scaled_axis(random_unit_vector(&mut rng) * rng.random_range(0.0..std::f64::consts::PI));
            let lowest = stone.mesh().vertices().iter().map(|v| (r * v).z).fold(f64::INFINITY, f64::min);
            let c = Point::new(rng.random_range(3.0..7.0), rng.random_range(-2.0..2.0), -lowest);
            let radius = stone.bounding_radius();
            if placed.iter().any(|(q, rq)| ((c - q).xy()).norm() < radius + rq + 0.05) {
                continue;
            }
            placed.push((c, radius));
            let t_world_stone = Pose::from_parts(c.coords.into(), r);
            let samples = sample_surface(stone.mesh(), 40_000, &mut rng);
            surfaces.points.extend(samples.points.iter().map(|p| t_world_stone * p));
            surfaces.labels.as_mut().unwrap().extend(std::iter::repeat_n(SourceLabel(stones.len() as u16 + 1), 40_000));
            stones.push((stone, t_world_stone));
        }
        for i in 0..160_000 {
            let _ = i;
            surfaces.points.push(Point::new(rng.random_range(2.0..8.0), rng.random_range(-3.0..3.0), 0.0));
            surfaces.labels.as_mut().unwrap().push(SourceLabel(0));
        }
        // Two views from high on the machine, as after a scan sweep.
        let sensors = [Point::new(0.0, -1.5, 4.5), Point::new(0.5, 1.5, 4.5)];
        let map = voxel_downsample(&scan(&surfaces, &sensors, &mut rng), 0.01).unwrap();
        let (_, segments) = segment_objects(&map, None, 0.03, 0.04, 100).unwrap();
        let labels = map.labels.as_ref().unwrap();
        for (k, (stone, t_world_stone)) in stones.iter().enumerate() {
            let label = SourceLabel(k as u16 + 1);
            // The segment holding most of this stone's points.
            let Some(seg) = segments.iter().max_by_key(|s| s.indices.iter().filter(|&&i| labels[i] == label).count())
            else {
                tally.unsure += 1;
                continue;
            };
            let mut mrng = ChaCha8Rng::seed_from_u64(k as u64);
            let model = sample_surface(stone.mesh(), 8000, &mut mrng);
            let index = PointIndex::new(&model.points).unwrap();
            let loc = localize(&seg.cloud(&map), &model, &index, &params).unwrap();
            tally.record(&loc, t_world_stone, &format!("scene {scene} stone {k}"));
        }
    }
    tally.check("among others");
}
