//! The grasp planning cloud (Section III-A): the target's model at its desired pose (surface
//! samples with normals), everything else there as obstacle points (the map, and the models
//! of stones already localized), the placement direction (given by the wall plan, or found by
//! casting rays from the target's centre and averaging the free ones), and the crop: a cube of
//! edge twice the aperture around the target, and the constraint plane orthogonal to the
//! placement direction at the target's lowest point along it.

use super::detect::Forbidden;
use crate::perception::cloud::voxel_downsample;
use crate::perception::index::PointIndex;
use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::{Point, Pose, Vector};
use cairn_drivers::mesh::sample::sample_surface;
use cairn_drivers::stone::Stone;
use rand::SeedableRng;

/// Settings of the planning cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct CloudParams {
    /// Voxel edge of the cloud, m (0.02).
    pub voxel: f64,
    /// Edge of the crop cube, m (3.6: twice the 1.8 m aperture).
    pub cube_edge: f64,
    /// Directions cast from the target's centre when no placement direction is given (256).
    pub rays: usize,
    /// A ray is free when no obstacle point lies within this of it, m (0.05)...
    pub ray_radius: f64,
    /// ...over this length beyond the target, m (2.0).
    pub ray_length: f64,
    /// Seed of the surface sampling.
    pub seed: u64,
}

impl Default for CloudParams {
    fn default() -> Self {
        CloudParams { voxel: 0.02, cube_edge: 3.6, rays: 256, ray_radius: 0.05, ray_length: 2.0, seed: 0 }
    }
}

/// The grasp planning cloud, world frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanningCloud {
    /// The target's surface at its desired pose, with outward normals.
    pub target: PointCloud,
    /// Everything else within the crop.
    pub obstacles: Vec<Point>,
    /// Unit direction along which the stone is lowered into place.
    pub placement: Vector,
    /// The constraint plane.
    pub forbidden: Forbidden,
    /// The target's centre of mass at its desired pose.
    pub com: Point,
}

/// Why there is no planning cloud.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CloudError {
    /// A parameter or input is out of range.
    #[error("{0}")]
    Invalid(String),
    /// No ray from the target's centre gets out: it is buried.
    #[error("the target is enclosed: none of {0} rays from its centre is free")]
    Enclosed(usize),
}

/// Surface samples of `stone` at `pose`, about one per `voxel`² of area, evened out by a voxel
/// grid.
pub fn surface_cloud(stone: &Stone, pose: &Pose, voxel: f64, seed: u64) -> Result<PointCloud, CloudError> {
    let area = stone.mesh().area();
    let n = ((2.0 * area / (voxel * voxel)).ceil() as usize).clamp(100, 400_000);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let c = sample_surface(stone.mesh(), n, &mut rng).transformed(pose);
    voxel_downsample(&c, voxel).map_err(|e| CloudError::Invalid(e.to_string()))
}

/// Unit directions spread evenly over the sphere (a Fibonacci lattice).
pub fn sphere_directions(n: usize) -> Vec<Vector> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let (r, a) = ((1.0 - z * z).max(0.0).sqrt(), golden * i as f64);
            Vector::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// The placement direction by ray casting: from `centre`, rays that leave the target (`reach`
/// from the centre bounds it) and then pass no obstacle within `radius` for `length` are
/// free; the stone is lowered against their mean.
pub fn placement_direction(
    centre: &Point,
    reach: f64,
    obstacles: &PointIndex,
    obstacle_points: &[Point],
    p: &CloudParams,
) -> Result<Vector, CloudError> {
    let step = p.ray_radius;
    let blocked = |d: &Vector| {
        let mut t = 0.0;
        while t <= reach + p.ray_length {
            let q = centre + d * t;
            // Only what lies ahead of the centre counts (the ray, not the ball behind it).
            if obstacles.within(&q, step).iter().any(|&i| (obstacle_points[i] - centre).dot(d) > 0.0) {
                return true;
            }
            t += step;
        }
        false
    };
    // The rays on both cores (thousands of neighbourhood queries), summed in order.
    let directions = sphere_directions(p.rays);
    let free_rays: Vec<bool> = crate::parallel::par_chunks(directions.len(), 16, |r| {
        directions[r].iter().map(|d| !blocked(d)).collect::<Vec<_>>()
    })
    .into_iter()
    .flatten()
    .collect();
    let mut sum = Vector::zeros();
    let mut free = 0;
    for (d, _) in directions.iter().zip(&free_rays).filter(|(_, f)| **f) {
        sum += d;
        free += 1;
    }
    if free == 0 {
        return Err(CloudError::Enclosed(p.rays));
    }
    (-sum).try_normalize(1e-9).ok_or(CloudError::Enclosed(p.rays))
}

/// Builds the planning cloud for `target` at its desired pose `place`, among `map` points and
/// localized `neighbours`; `placement` is the wall plan's direction, if it gives one.
pub fn planning_cloud(
    target: &Stone,
    place: &Pose,
    map: &[Point],
    neighbours: &[(&Stone, Pose)],
    placement: Option<Vector>,
    p: &CloudParams,
) -> Result<PlanningCloud, CloudError> {
    if !(p.voxel.is_finite() && p.voxel > 0.0 && p.cube_edge > 0.0 && p.ray_radius > 0.0 && p.ray_length >= 0.0) {
        return Err(CloudError::Invalid("voxel, cube edge and ray radius must be positive".into()));
    }
    if let Some(i) = map.iter().position(|q| !q.coords.iter().all(|c| c.is_finite())) {
        return Err(CloudError::Invalid(format!("map point {i} is not finite")));
    }
    let tc = surface_cloud(target, place, p.voxel, p.seed)?;
    let com = place * Point::origin();
    let half = p.cube_edge / 2.0;
    let in_cube = |q: &Point| (q - com).amax() <= half;
    let mut obstacles: Vec<Point> = map.iter().copied().filter(in_cube).collect();
    for (k, (s, pose)) in neighbours.iter().enumerate() {
        let c = surface_cloud(s, pose, p.voxel, p.seed.wrapping_add(k as u64 + 1))?;
        obstacles.extend(c.points.into_iter().filter(in_cube));
    }
    let obstacles = voxel_downsample(&PointCloud { points: obstacles, normals: None, labels: None }, p.voxel)
        .map_err(|e| CloudError::Invalid(e.to_string()))?
        .points;
    let placement = match placement {
        Some(d) => d.try_normalize(1e-9).ok_or_else(|| CloudError::Invalid("placement direction is zero".into()))?,
        None => match PointIndex::new(&obstacles) {
            Some(index) => placement_direction(&com, target.bounding_radius(), &index, &obstacles, p)?,
            // Nothing around at all: lowered straight down.
            None => -Vector::z(),
        },
    };
    let lowest = tc.points.iter().copied().max_by(|a, b| a.coords.dot(&placement).total_cmp(&b.coords.dot(&placement)));
    let lowest = lowest.ok_or_else(|| CloudError::Invalid("the target has no surface".into()))?;
    let forbidden = Forbidden { point: lowest, normal: placement, margin: 0.03 };
    let obstacles = obstacles.into_iter().filter(|q| (q - lowest).dot(&placement) <= 0.0).collect();
    Ok(PlanningCloud { target: tc, obstacles, placement, forbidden, com })
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::grasp::fixtures::{block, ground};

    #[test]
    fn a_stone_on_the_ground_is_placed_downwards_and_the_ground_is_cropped() {
        let s = block("t", [0.8, 0.6, 0.5]);
        let place = Pose::translation(0.0, 0.0, 0.25);
        let c = planning_cloud(&s, &place, &ground(0.0), &[], None, &CloudParams::default()).unwrap();
        assert!(c.placement.z < -0.95, "{}", c.placement);
        // The ground under the stone is beyond the constraint plane at its bottom.
        assert!(c.obstacles.iter().all(|q| q.z > -1e-9 && (q - c.forbidden.point).dot(&c.placement) <= 0.0));
        assert!((c.forbidden.point.z - 0.0).abs() < 0.02);
        assert!(c.target.len() > 1000 && c.target.normals.is_some());
    }

    #[test]
    fn between_two_neighbours_the_free_rays_go_up_and_the_neighbours_are_obstacles() {
        let s = block("t", [0.8, 0.6, 0.5]);
        let n = block("n", [0.8, 0.6, 0.9]);
        let place = Pose::translation(0.0, 0.0, 0.25);
        let left = Pose::translation(0.0, 0.65, 0.45); // 5 cm gaps either side
        let right = Pose::translation(0.0, -0.65, 0.45);
        let c = planning_cloud(&s, &place, &ground(0.0), &[(&n, left), (&n, right)], None, &CloudParams::default())
            .unwrap();
        assert!(c.placement.z < -0.9, "{}", c.placement);
        assert!(c.obstacles.iter().filter(|q| q.y.abs() > 0.3 && q.z > 0.5).count() > 500);
        // A given direction wins; a zero one is an error.
        let side = planning_cloud(&s, &place, &[], &[], Some(Vector::new(1.0, 0.0, 0.0)), &CloudParams::default());
        assert!((side.unwrap().placement.x - 1.0).abs() < 1e-12);
        assert!(planning_cloud(&s, &place, &[], &[], Some(Vector::zeros()), &CloudParams::default()).is_err());
        let nan = [Point::new(f64::NAN, 0.0, 0.0)];
        assert!(planning_cloud(&s, &place, &nan, &[], None, &CloudParams::default()).is_err());
    }
}
