//! Cloud processing: voxel-grid downsampling, normal estimation, cropping, statistical
//! outlier removal. Every function keeps normals and source labels aligned with the points.

use super::PerceptionError;
use super::index::PointIndex;
use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::{Aabb, Point, UnitVector, Vector};
use nalgebra::Matrix3;
use std::collections::HashMap;

fn check(c: &PointCloud, what: &'static str, need: usize) -> Result<(), PerceptionError> {
    c.validate().map_err(|e| PerceptionError::Invalid(format!("{what} cloud: {e}")))?;
    if c.len() < need {
        return Err(PerceptionError::TooFewPoints { what, got: c.len(), need });
    }
    Ok(())
}

/// One point per occupied voxel of edge `voxel` (metres): the centroid of the voxel's points,
/// with the normalised mean of their normals and the label of the first.
pub fn voxel_downsample(c: &PointCloud, voxel: f64) -> Result<PointCloud, PerceptionError> {
    check(c, "input", 0)?;
    if !(voxel > 0.0 && voxel.is_finite()) {
        return Err(PerceptionError::Invalid(format!("voxel size {voxel} must be positive")));
    }
    let mut cells: HashMap<[i64; 3], usize, foldhash::fast::FixedState> =
        HashMap::with_capacity_and_hasher(c.len() / 4 + 1, foldhash::fast::FixedState::default());
    let mut sums: Vec<(Vector, Vector, usize, usize)> = Vec::new();
    for (i, p) in c.points.iter().enumerate() {
        let key = [(p.x / voxel).floor() as i64, (p.y / voxel).floor() as i64, (p.z / voxel).floor() as i64];
        let slot = *cells.entry(key).or_insert_with(|| {
            sums.push((Vector::zeros(), Vector::zeros(), 0, i));
            sums.len() - 1
        });
        let s = &mut sums[slot];
        s.0 += p.coords;
        if let Some(n) = &c.normals {
            s.1 += n[i];
        }
        s.2 += 1;
    }
    let points = sums.iter().map(|s| Point::from(s.0 / s.2 as f64)).collect();
    let normals =
        c.normals.as_ref().map(|_| sums.iter().map(|s| s.1.try_normalize(1e-12).unwrap_or_else(Vector::z)).collect());
    let labels = c.labels.as_ref().map(|l| sums.iter().map(|s| l[s.3]).collect());
    Ok(PointCloud { points, normals, labels })
}

/// Which way estimated normals should face.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Orientation {
    /// Towards a viewpoint (the sensor), as a scan's normals should.
    Towards(Point),
    /// Away from the cloud's centroid, as a closed object's should.
    Outward,
}

/// Normals by PCA over each point's `k` nearest neighbours (the eigenvector of the smallest
/// eigenvalue of their covariance), oriented as asked. Returns the cloud with normals.
pub fn estimate_normals(c: &PointCloud, k: usize, orient: Orientation) -> Result<PointCloud, PerceptionError> {
    check(c, "input", 3)?;
    if k < 3 {
        return Err(PerceptionError::Invalid(format!("k = {k}: normals need at least 3 neighbours")));
    }
    let index = PointIndex::new(&c.points).ok_or(PerceptionError::TooFewPoints { what: "input", got: 0, need: 3 })?;
    let centroid = c.centroid().unwrap_or_else(Point::origin);
    let normal_at = |p: &Point| {
        let nb = index.knn(p, k);
        let mean = nb.iter().fold(Vector::zeros(), |a, (j, _)| a + c.points[*j].coords) / nb.len() as f64;
        let mut cov = Matrix3::zeros();
        for (j, _) in &nb {
            let d = c.points[*j].coords - mean;
            cov += d * d.transpose();
        }
        let n = super::smallest_eigenvector(&cov);
        let toward = match orient {
            Orientation::Towards(v) => v - p,
            Orientation::Outward => p - centroid,
        };
        if n.dot(&toward) < 0.0 { -n } else { n }
    };
    let order = super::morton_order(&c.points);
    let mut normals = vec![Vector::z(); c.len()];
    let parts = crate::parallel::par_chunks(c.len(), 2048, |r| {
        order[r].iter().map(|&i| normal_at(&c.points[i])).collect::<Vec<_>>()
    });
    for (&i, n) in order.iter().zip(parts.into_iter().flatten()) {
        normals[i] = n;
    }
    Ok(PointCloud { points: c.points.clone(), normals: Some(normals), labels: c.labels.clone() })
}

/// The points inside an axis-aligned box.
pub fn crop_box(c: &PointCloud, b: &Aabb) -> PointCloud {
    c.filtered(|_, p| b.contains(p))
}

/// The points on the side of the plane through `origin` that `normal` points to.
pub fn crop_halfspace(c: &PointCloud, origin: &Point, normal: &UnitVector) -> PointCloud {
    c.filtered(|_, p| (p - origin).dot(normal) >= 0.0)
}

/// Statistical outlier removal: drops points whose mean distance to their `k` neighbours is
/// more than `std_ratio` standard deviations above the cloud's mean of that figure.
pub fn remove_statistical_outliers(c: &PointCloud, k: usize, std_ratio: f64) -> Result<PointCloud, PerceptionError> {
    check(c, "input", 2)?;
    let index = PointIndex::new(&c.points).ok_or(PerceptionError::TooFewPoints { what: "input", got: 0, need: 2 })?;
    let mean_d: Vec<f64> = c
        .points
        .iter()
        .map(|p| {
            let nb = index.knn(p, k + 1);
            nb.iter().skip(1).map(|(_, d2)| d2.sqrt()).sum::<f64>() / (nb.len().max(2) - 1) as f64
        })
        .collect();
    let n = mean_d.len() as f64;
    let mu = mean_d.iter().sum::<f64>() / n;
    let sigma = (mean_d.iter().map(|d| (d - mu).powi(2)).sum::<f64>() / n).sqrt();
    let limit = mu + std_ratio * sigma;
    Ok(c.filtered(|i, _| mean_d[i] <= limit))
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_drivers::cloud::SourceLabel;

    fn plane(n: usize) -> PointCloud {
        let pts = (0..n * n).map(|i| Point::new((i % n) as f64 * 0.01, (i / n) as f64 * 0.01, 0.0)).collect();
        PointCloud::labelled(pts, SourceLabel(3))
    }

    #[test]
    fn voxels_average_and_keep_labels() {
        let c = plane(20); // 0.2 m square at 1 cm
        let d = voxel_downsample(&c, 0.05).unwrap();
        assert_eq!(d.len(), 16);
        assert!(d.labels.unwrap().iter().all(|l| *l == SourceLabel(3)));
        assert!(voxel_downsample(&c, 0.0).is_err());
    }

    #[test]
    fn normals_of_a_plane_face_the_viewpoint() {
        let c = estimate_normals(&plane(15), 8, Orientation::Towards(Point::new(0.0, 0.0, 5.0))).unwrap();
        assert!(c.normals.unwrap().iter().all(|n| (n - Vector::z()).norm() < 1e-9));
        let c = estimate_normals(&plane(15), 8, Orientation::Towards(Point::new(0.0, 0.0, -5.0))).unwrap();
        assert!(c.normals.unwrap().iter().all(|n| (n + Vector::z()).norm() < 1e-9));
        assert!(estimate_normals(&PointCloud::default(), 8, Orientation::Outward).is_err());
    }

    #[test]
    fn outliers_and_crops() {
        let mut c = plane(20);
        c.extend(&PointCloud::labelled(vec![Point::new(0.1, 0.1, 1.0)], SourceLabel(9)));
        let f = remove_statistical_outliers(&c, 8, 2.0).unwrap();
        assert_eq!(f.len(), 400);
        let b = Aabb { min: Point::new(-1.0, -1.0, -0.1), max: Point::new(0.095, 1.0, 0.1) };
        assert_eq!(crop_box(&c, &b).len(), 200);
        let h = crop_halfspace(&c, &Point::new(0.0, 0.0, 0.5), &Vector::z_axis());
        assert_eq!(h.len(), 1);
        let bad = PointCloud { points: vec![Point::new(f64::NAN, 0.0, 0.0)], normals: None, labels: None };
        assert!(voxel_downsample(&bad, 0.1).is_err());
    }
}
