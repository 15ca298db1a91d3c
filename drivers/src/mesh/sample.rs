//! Area-uniform sampling of a mesh surface, with the triangles' outward normals.

use super::TriMesh;
use crate::cloud::PointCloud;
use crate::geometry::{Point, Vector};
use rand::Rng;

/// `n` points drawn uniformly by area over the surface, each with its triangle's unit normal.
/// Zero-area triangles are never drawn; an empty or zero-area mesh gives an empty cloud.
pub fn sample_surface(mesh: &TriMesh, n: usize, rng: &mut impl Rng) -> PointCloud {
    let mut cumulative = Vec::with_capacity(mesh.triangles().len());
    let mut total = 0.0;
    for i in 0..mesh.triangles().len() {
        total += mesh.scaled_normal(i).norm();
        cumulative.push(total);
    }
    if total <= 0.0 || n == 0 {
        return PointCloud::default();
    }
    let mut points = Vec::with_capacity(n);
    let mut normals = Vec::with_capacity(n);
    for _ in 0..n {
        let u = rng.random::<f64>() * total;
        let t = cumulative.partition_point(|&c| c <= u).min(cumulative.len() - 1);
        let [a, b, c] = mesh.corners(t);
        // Uniform in the triangle: sqrt trick.
        let r1 = rng.random::<f64>().sqrt();
        let r2 = rng.random::<f64>();
        let p = a.coords * (1.0 - r1) + b.coords * (r1 * (1.0 - r2)) + c.coords * (r1 * r2);
        points.push(Point::from(p));
        normals.push(mesh.scaled_normal(t).try_normalize(0.0).unwrap_or_else(Vector::z));
    }
    PointCloud { points, normals: Some(normals), labels: None }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::box_mesh;
    use rand::SeedableRng;

    #[test]
    fn samples_lie_on_the_surface_in_proportion_to_area() {
        let m = box_mesh([1.0, 1.0, 4.0]);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let c = sample_surface(&m, 20_000, &mut rng);
        assert_eq!(c.len(), 20_000);
        let normals = c.normals.as_ref().unwrap();
        // Top and bottom faces hold 2 of 18 m² of area.
        let caps = normals.iter().filter(|n| n.z.abs() > 0.9).count() as f64 / 20_000.0;
        assert!((caps - 2.0 / 18.0).abs() < 0.01, "{caps}");
        for (p, n) in c.points.iter().zip(normals) {
            let on_face = (0..3).any(|i| (p[i].abs() - [0.5, 0.5, 2.0][i]).abs() < 1e-9 && n[i].abs() > 0.99);
            assert!(on_face, "{p} {n}");
        }
    }
}
