//! Local reference frames at surface samples, as GPD computes them: over the points within
//! an r-ball of the sample, M(p) = Σ n nᵀ of their normals; x is the eigenvector of the
//! largest eigenvalue (the averaged normal, turned to point away from the surface), z the
//! eigenvector of the smallest (the axis of least curvature), y = z × x.

use crate::perception::index::PointIndex;
use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::{Point, Vector};
use nalgebra::{Matrix3, Rotation3, SymmetricEigen};
use rand::SeedableRng;
use rand::seq::index::sample;

/// A frame at a surface point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFrame {
    /// The sample point.
    pub origin: Point,
    /// Columns x (outward normal), y, z (least curvature) in the cloud's frame.
    pub axes: Rotation3<f64>,
}

/// The frame at `p` from the normals of `cloud` within `radius` (indexed by `index`); `None`
/// when fewer than 3 points with normals are there. On a flat patch the axis of least
/// curvature is undetermined (the two smaller eigenvalues are equal); there z is `flat_z`
/// projected onto the tangent plane (the planner passes the object's longest axis), so that
/// frames on one face agree.
pub fn local_frame(
    cloud: &PointCloud,
    index: &PointIndex,
    p: &Point,
    radius: f64,
    flat_z: Option<&Vector>,
) -> Option<LocalFrame> {
    let normals = cloud.normals.as_ref()?;
    let near = index.within(p, radius);
    if near.len() < 3 {
        return None;
    }
    let mut m = Matrix3::zeros();
    let mut sum = Vector::zeros();
    for &i in &near {
        let n = normals[i];
        m += n * n.transpose();
        sum += n;
    }
    let e = SymmetricEigen::new(m);
    let (mut big, mut small) = (0, 0);
    for k in 1..3 {
        if e.eigenvalues[k] > e.eigenvalues[big] {
            big = k;
        }
        if e.eigenvalues[k] < e.eigenvalues[small] {
            small = k;
        }
    }
    if big == small {
        return None;
    }
    let mut x: Vector = e.eigenvectors.column(big).into();
    if x.dot(&sum) < 0.0 {
        x = -x;
    }
    // z orthogonal to x exactly (the eigenvectors are, up to rounding).
    let mid = 3 - big - small;
    let flat = e.eigenvalues[mid] - e.eigenvalues[small] < 0.05 * e.eigenvalues[big];
    let z0: Vector = match flat_z {
        Some(f) if flat && (f - x * x.dot(f)).norm() > 0.1 => *f,
        _ => e.eigenvectors.column(small).into(),
    };
    let z = (z0 - x * x.dot(&z0)).try_normalize(1e-9)?;
    let y = z.cross(&x);
    Some(LocalFrame { origin: *p, axes: Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z])) })
}

/// `n` distinct sample indices among `candidates`, seeded (all of them when there are fewer).
pub fn sample_indices(candidates: &[usize], n: usize, seed: u64) -> Vec<usize> {
    if candidates.len() <= n {
        return candidates.to_vec();
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut picked: Vec<usize> = sample(&mut rng, candidates.len(), n).into_iter().map(|k| candidates[k]).collect();
    picked.sort_unstable();
    picked
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(points: Vec<Point>, normal: impl Fn(&Point) -> Vector) -> PointCloud {
        let normals = points.iter().map(|p| normal(p).normalize()).collect();
        PointCloud { points, normals: Some(normals), labels: None }
    }

    #[test]
    fn on_a_sphere_x_is_the_outward_normal() {
        // A Fibonacci lattice: evenly spread, so every r-ball is symmetric about its radial.
        let n = 7200;
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        let pts: Vec<Point> = (0..n)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let (r, a) = ((1.0 - z * z).sqrt(), golden * i as f64);
                Point::new(r * a.cos(), r * a.sin(), z) * 0.6 + Vector::new(1.0, 2.0, 0.5)
            })
            .collect();
        let c = cloud(pts, |p| p - Point::new(1.0, 2.0, 0.5));
        let index = PointIndex::new(&c.points).unwrap();
        for &s in &sample_indices(&(0..c.len()).collect::<Vec<_>>(), 50, 3) {
            let f = local_frame(&c, &index, &c.points[s], 0.1, None).unwrap();
            let radial = (c.points[s] - Point::new(1.0, 2.0, 0.5)).normalize();
            let dot = f.axes.matrix().column(0).dot(&radial);
            assert!(dot > 0.999, "{s}: {dot}");
            let m = f.axes.matrix();
            assert!((m.transpose() * m - Matrix3::identity()).norm() < 1e-9 && m.determinant() > 0.0);
        }
    }

    #[test]
    fn on_a_cylinder_z_is_the_axis() {
        let mut pts = Vec::new();
        for i in 0..80 {
            for k in 0..90 {
                let a = std::f64::consts::TAU * k as f64 / 90.0;
                pts.push(Point::new(0.4 * a.cos(), 0.4 * a.sin(), i as f64 * 0.02));
            }
        }
        let c = cloud(pts, |p| Vector::new(p.x, p.y, 0.0));
        let index = PointIndex::new(&c.points).unwrap();
        let f = local_frame(&c, &index, &c.points[40 * 90 + 7], 0.12, None).unwrap();
        assert!(f.axes.matrix().column(2).z.abs() > 0.999);
        assert!(
            f.axes
                .matrix()
                .column(0)
                .dot(&Vector::new(c.points[40 * 90 + 7].x, c.points[40 * 90 + 7].y, 0.0).normalize())
                > 0.999
        );
        // Too few points, or no normals: no frame.
        assert!(local_frame(&c, &index, &Point::new(5.0, 5.0, 5.0), 0.1, None).is_none());
        let bare = PointCloud { normals: None, ..c.clone() };
        assert!(local_frame(&bare, &index, &c.points[0], 0.1, None).is_none());
    }

    #[test]
    fn on_a_flat_patch_z_follows_the_given_axis() {
        let pts: Vec<Point> =
            (0..400).map(|i| Point::new((i % 20) as f64 * 0.02, (i / 20) as f64 * 0.02, 0.3)).collect();
        let c = cloud(pts, |_| Vector::z());
        let index = PointIndex::new(&c.points).unwrap();
        let axis = Vector::new(1.0, 1.0, 0.2).normalize();
        let f = local_frame(&c, &index, &c.points[210], 0.1, Some(&axis)).unwrap();
        let z = f.axes.matrix().column(2).into_owned();
        assert!(z.dot(&Vector::new(1.0, 1.0, 0.0).normalize()).abs() > 0.999, "{z}");
        assert!(f.axes.matrix().column(0).z > 0.999);
    }

    #[test]
    fn samples_are_distinct_seeded_and_bounded() {
        let all: Vec<usize> = (100..1100).collect();
        let a = sample_indices(&all, 200, 7);
        assert_eq!(a, sample_indices(&all, 200, 7));
        assert_ne!(a, sample_indices(&all, 200, 8));
        let mut d = a.clone();
        d.dedup();
        assert_eq!(d.len(), 200);
        assert_eq!(sample_indices(&all[..10], 200, 7).len(), 10);
    }
}
