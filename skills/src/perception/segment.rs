//! Segmentation of a map into object candidates: the ground plane by RANSAC (or a known
//! plane), then Euclidean clustering of what stands above it. Each segment carries its
//! indices into the cloud, centroid, bounding box and point count.

use super::PerceptionError;
use super::index::PointIndex;
use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::{Aabb, Point, UnitVector, Vector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;

/// A plane `n·p = offset` with unit normal `n` (pointing up for the ground).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal.
    pub normal: UnitVector,
    /// Signed distance of the plane from the origin along `normal`, m.
    pub offset: f64,
}

impl Plane {
    /// Height of `p` above the plane (negative below), m.
    pub fn height(&self, p: &Point) -> f64 {
        self.normal.dot(&p.coords) - self.offset
    }
}

/// An object candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Indices of its points in the segmented cloud.
    pub indices: Vec<usize>,
    /// Mean of its points.
    pub centroid: Point,
    /// Its bounding box (world axes).
    pub aabb: Aabb,
}

impl Segment {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.indices.len()
    }
    /// Whether it has no points (never, for a segment returned here).
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }
    /// Its points, as a cloud (normals and labels kept).
    pub fn cloud(&self, from: &PointCloud) -> PointCloud {
        let keep: std::collections::HashSet<usize> = self.indices.iter().copied().collect();
        from.filtered(|i, _| keep.contains(&i))
    }
}

/// The plane with most points within `distance` (RANSAC over `iterations` seeded samples),
/// refined by least squares on its inliers. Normals are flipped to have a positive z.
pub fn ransac_plane(
    c: &PointCloud,
    distance: f64,
    iterations: usize,
    seed: u64,
) -> Result<(Plane, Vec<usize>), PerceptionError> {
    c.validate().map_err(|e| PerceptionError::Invalid(format!("input cloud: {e}")))?;
    if c.len() < 3 {
        return Err(PerceptionError::TooFewPoints { what: "input", got: c.len(), need: 3 });
    }
    if !(distance > 0.0) {
        return Err(PerceptionError::Invalid(format!("plane distance {distance} must be positive")));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut best: Option<(Plane, usize)> = None;
    for _ in 0..iterations.max(1) {
        let (a, b, d) = (rng.random_range(0..c.len()), rng.random_range(0..c.len()), rng.random_range(0..c.len()));
        let (pa, pb, pd) = (c.points[a], c.points[b], c.points[d]);
        let Some(n) = (pb - pa).cross(&(pd - pa)).try_normalize(1e-12) else { continue };
        let n = if n.z < 0.0 { -n } else { n };
        let plane = Plane { normal: UnitVector::new_unchecked(n), offset: n.dot(&pa.coords) };
        let count = c.points.iter().filter(|p| plane.height(p).abs() <= distance).count();
        if best.as_ref().is_none_or(|(_, k)| count > *k) {
            best = Some((plane, count));
        }
    }
    let Some((plane, _)) = best else {
        return Err(PerceptionError::Invalid("the points are collinear: no plane".into()));
    };
    let inliers: Vec<usize> = (0..c.len()).filter(|&i| plane.height(&c.points[i]).abs() <= distance).collect();
    Ok((refine(c, &inliers).unwrap_or(plane), inliers))
}

/// Least-squares plane through the given points.
fn refine(c: &PointCloud, idx: &[usize]) -> Option<Plane> {
    if idx.len() < 3 {
        return None;
    }
    let mean = idx.iter().fold(Vector::zeros(), |a, &i| a + c.points[i].coords) / idx.len() as f64;
    let mut cov = nalgebra::Matrix3::zeros();
    for &i in idx {
        let d = c.points[i].coords - mean;
        cov += d * d.transpose();
    }
    let n = super::smallest_eigenvector(&cov);
    let n = if n.z < 0.0 { -n } else { n };
    Some(Plane { normal: UnitVector::new_normalize(n), offset: n.dot(&mean) })
}

/// Euclidean clusters: points closer than `tolerance` to a point of a cluster belong to it.
/// Clusters with fewer than `min_points` are dropped. Largest first.
pub fn euclidean_clusters(c: &PointCloud, tolerance: f64, min_points: usize) -> Result<Vec<Segment>, PerceptionError> {
    c.validate().map_err(|e| PerceptionError::Invalid(format!("input cloud: {e}")))?;
    if !(tolerance > 0.0) {
        return Err(PerceptionError::Invalid(format!("cluster tolerance {tolerance} must be positive")));
    }
    let Some(index) = PointIndex::new(&c.points) else { return Ok(Vec::new()) };
    let mut cluster = vec![usize::MAX; c.len()];
    let mut segments = Vec::new();
    for seed in 0..c.len() {
        if cluster[seed] != usize::MAX {
            continue;
        }
        let id = segments.len();
        cluster[seed] = id;
        let mut members = vec![seed];
        let mut queue = VecDeque::from([seed]);
        while let Some(i) = queue.pop_front() {
            for j in index.within(&c.points[i], tolerance) {
                if cluster[j] == usize::MAX {
                    cluster[j] = id;
                    members.push(j);
                    queue.push_back(j);
                }
            }
        }
        segments.push(members);
    }
    let mut out: Vec<Segment> = segments
        .into_iter()
        .filter(|m| m.len() >= min_points.max(1))
        .map(|mut indices| {
            indices.sort_unstable();
            let centroid = Point::from(
                indices.iter().fold(Vector::zeros(), |a, &i| a + c.points[i].coords) / indices.len() as f64,
            );
            let aabb =
                Aabb::around(indices.iter().map(|&i| &c.points[i])).unwrap_or(Aabb { min: centroid, max: centroid });
            Segment { indices, centroid, aabb }
        })
        .collect();
    out.sort_by_key(|s| std::cmp::Reverse(s.len()));
    Ok(out)
}

/// Object candidates of a map: points more than `clearance` above the ground plane (fitted
/// by RANSAC when `ground` is `None`), clustered with `tolerance`. Segment indices refer to
/// `map`. Returns the ground plane used and the segments, largest first.
pub fn segment_objects(
    map: &PointCloud,
    ground: Option<Plane>,
    clearance: f64,
    tolerance: f64,
    min_points: usize,
) -> Result<(Plane, Vec<Segment>), PerceptionError> {
    let plane = match ground {
        Some(p) => p,
        None => ransac_plane(map, clearance.max(0.005), 200, 1)?.0,
    };
    let above: Vec<usize> = (0..map.len()).filter(|&i| plane.height(&map.points[i]) > clearance).collect();
    let sub = PointCloud { points: above.iter().map(|&i| map.points[i]).collect(), normals: None, labels: None };
    let segs = euclidean_clusters(&sub, tolerance, min_points)?
        .into_iter()
        .map(|s| Segment { indices: s.indices.iter().map(|&k| above[k]).collect(), ..s })
        .collect();
    Ok((plane, segs))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blob(c: Point, n: usize, r: f64, rng: &mut ChaCha8Rng) -> Vec<Point> {
        (0..n)
            .map(|_| {
                let v = cairn_drivers::geometry::random_unit_vector(rng) * r * rng.random_range(0.5..1.0);
                c + v
            })
            .collect()
    }

    #[test]
    fn ground_and_three_stones() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut pts: Vec<Point> = (0..4000)
            .map(|_| {
                Point::new(rng.random_range(0.0..6.0), rng.random_range(-3.0..3.0), rng.random_range(-0.005..0.005))
            })
            .collect();
        let centres = [Point::new(1.0, -1.0, 0.5), Point::new(3.0, 1.5, 0.45), Point::new(5.0, -2.0, 0.6)];
        for c in centres {
            pts.extend(blob(c, 800, 0.35, &mut rng));
        }
        let map = PointCloud { points: pts, normals: None, labels: None };
        let (plane, segs) = segment_objects(&map, None, 0.03, 0.12, 50).unwrap();
        assert!(plane.normal.z > 0.999 && plane.offset.abs() < 0.01, "{plane:?}");
        assert_eq!(segs.len(), 3);
        for c in centres {
            assert!(segs.iter().any(|s| (s.centroid - c).norm() < 0.05), "{c}");
        }
        assert!(segs.iter().all(|s| s.len() >= 700));
    }

    #[test]
    fn bad_input() {
        assert!(ransac_plane(&PointCloud::default(), 0.01, 10, 1).is_err());
        let line = PointCloud {
            points: (0..10).map(|i| Point::new(i as f64, 0.0, 0.0)).collect(),
            normals: None,
            labels: None,
        };
        assert!(ransac_plane(&line, 0.01, 10, 1).is_err());
        assert!(euclidean_clusters(&line, 0.0, 1).is_err());
        assert_eq!(euclidean_clusters(&PointCloud::default(), 0.1, 1).unwrap(), Vec::new());
        assert_eq!(euclidean_clusters(&line, 1.5, 1).unwrap().len(), 1);
    }
}
