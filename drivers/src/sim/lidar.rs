//! Simulated LiDARs: ray casts into the physical world from a sensor's pose, one revolution
//! per capture (every beam of the description, at a fixed azimuth step), with Gaussian range
//! noise and random dropouts. Points come back in the sensor frame, as a real LiDAR reports
//! them; the machine's own links, palm and jaws are in the world, so they are seen too (the
//! perception's self-filter removes them).

use super::world::SimWorld;
use crate::format::scenario::SensorNoise;
use crate::geometry::{Point, Pose, Vector};
use crate::machine::LidarDesc;
use rand::Rng;

/// Azimuth step of a capture, rad (0.25°: 1440 columns a revolution).
pub const AZIMUTH_STEP: f64 = 0.25 * std::f64::consts::PI / 180.0;

/// One revolution of `lidar` at `t_world_sensor`: points in the sensor frame.
pub fn capture(
    world: &SimWorld,
    lidar: &LidarDesc,
    t_world_sensor: &Pose,
    noise: &SensorNoise,
    rng: &mut impl Rng,
) -> Vec<Point> {
    let [near, far] = lidar.range;
    let [lo, hi] = lidar.vertical_fov;
    let beams = lidar.beams.max(1);
    let columns = (std::f64::consts::TAU / AZIMUTH_STEP).round() as usize;
    let origin = Point::from(t_world_sensor.translation.vector);
    let mut out = Vec::new();
    for b in 0..beams {
        let el = if beams == 1 { 0.5 * (lo + hi) } else { lo + (hi - lo) * b as f64 / (beams - 1) as f64 };
        for c in 0..columns {
            let az = c as f64 * AZIMUTH_STEP;
            let dir_sensor = Vector::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
            let dir = t_world_sensor.rotation * dir_sensor;
            let Some(d) = world.cast_ray(&origin, &dir, far) else { continue };
            if d < near || rng.random::<f64>() < noise.dropout {
                continue;
            }
            let r = d + gaussian(rng) * noise.range_sigma;
            out.push(Point::from(dir_sensor * r));
        }
    }
    out
}

/// A standard normal sample (Box–Muller).
fn gaussian(rng: &mut impl Rng) -> f64 {
    let u: f64 = rng.random_range(f64::EPSILON..1.0);
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::machine::MachineDescription;
    use crate::stone::procedural::{BoulderParams, boulder};
    use rand::SeedableRng;

    #[test]
    fn a_cabin_lidar_sees_the_ground_and_a_stone_where_they_are() {
        let m = MachineDescription::heap().unwrap();
        let kin = m.kinematics().unwrap();
        let stone = boulder("b".parse().unwrap(), 3, &BoulderParams::default()).unwrap();
        let lowest = stone.mesh().vertices().iter().map(|v| v.z).fold(f64::INFINITY, f64::min);
        let t_world_stone = Pose::translation(4.0, 2.5, -lowest);
        let q = super::super::carry_pose();
        let world =
            SimWorld::new(&m, &kin, &Default::default(), &[(stone.clone(), t_world_stone)], &q, 0.5, 0.01).unwrap();
        let lidar = m.lidars.iter().find(|l| l.name.value == "cabin_left").unwrap();
        let t_world_sensor = kin.sensor_pose(&q, "cabin_left").unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let pts = capture(&world, lidar, &t_world_sensor, &SensorNoise { range_sigma: 0.0, dropout: 0.0 }, &mut rng);
        assert!(pts.len() > 1000, "{}", pts.len());
        let world_pts: Vec<Point> = pts.iter().map(|p| t_world_sensor * p).collect();
        // Ground returns lie on z = 0; returns near the stone lie on its surface.
        let ground = world_pts.iter().filter(|p| p.z.abs() < 1e-3).count();
        let on_stone: Vec<&Point> = world_pts
            .iter()
            .filter(|p| (*p - Point::from(t_world_stone.translation.vector)).norm() < 0.9)
            .filter(|p| p.z > 0.02)
            .collect();
        assert!(ground > 100 && on_stone.len() > 20, "ground {ground}, stone {}", on_stone.len());
        let mesh = stone.mesh().to_parry().unwrap();
        for p in on_stone {
            let local = t_world_stone.inverse() * p;
            let d = parry3d::query::PointQuery::distance_to_point(
                &mesh,
                &parry3d::math::Pose3::IDENTITY,
                crate::geometry::convert::to_glam_point(&local),
                true,
            );
            assert!(d < 0.05, "{d}"); // within the decomposition's tolerance of the mesh
        }
    }
}
