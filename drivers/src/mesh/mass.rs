//! Volume, centre of mass and inertia of a mesh.
//!
//! For a closed, consistently wound mesh the figures are exact (the divergence theorem over
//! the triangles, after Eberly, "Polyhedral Mass Properties"). For an open mesh they are
//! those of its convex hull, which bounds the true solid from outside: a documented
//! fallback, reported as [`MassMethod::ConvexHull`], never a silent guess.

use super::{MeshError, TriMesh, repair::topology};
use crate::geometry::{Point, Vector, convert};
use nalgebra::Matrix3;

/// How [`MassProperties`] were computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MassMethod {
    /// Exact, from the closed mesh.
    Exact,
    /// From the convex hull of the vertices (the mesh is open).
    ConvexHull,
}

/// Mass properties of a solid of uniform density.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    /// Volume, m³.
    pub volume: f64,
    /// Centre of mass (the centroid of the solid), in the mesh frame.
    pub center_of_mass: Point,
    /// Inertia tensor per unit density about the centre of mass, axes of the mesh frame
    /// (m⁵; multiply by the density in kg/m³ to get kg·m²).
    pub unit_inertia: Matrix3<f64>,
    /// How the figures were obtained.
    pub method: MassMethod,
}

impl MassProperties {
    /// Mass at `density` (kg/m³).
    pub fn mass(&self, density: f64) -> f64 {
        self.volume * density
    }

    /// Inertia about the centre of mass at `density`, kg·m².
    pub fn inertia(&self, density: f64) -> Matrix3<f64> {
        self.unit_inertia * density
    }

    /// Radius of gyration, sqrt(trace(I) / (2 m)) — the scale the grasp wrench space uses.
    pub fn radius_of_gyration(&self) -> f64 {
        (self.unit_inertia.trace() / (2.0 * self.volume)).max(0.0).sqrt()
    }

    /// Diameter of the sphere of equal volume, m.
    pub fn equivalent_diameter(&self) -> f64 {
        (6.0 * self.volume / std::f64::consts::PI).cbrt()
    }
}

/// Signed volume enclosed by the mesh (positive when wound outward).
pub fn signed_volume(mesh: &TriMesh) -> f64 {
    mesh.triangles()
        .iter()
        .map(|&[a, b, c]| {
            let v = mesh.vertices();
            v[a as usize].coords.dot(&v[b as usize].coords.cross(&v[c as usize].coords))
        })
        .sum::<f64>()
        / 6.0
}

/// Mass properties: exact for a closed mesh, else those of the convex hull (see module).
pub fn mass_properties(mesh: &TriMesh) -> Result<MassProperties, MeshError> {
    if topology(mesh).is_closed() {
        let m = integrate(mesh)?;
        return Ok(MassProperties { method: MassMethod::Exact, ..m });
    }
    let pts = convert::to_glam_points(mesh.vertices());
    let (hv, ht) = parry3d::transformation::try_convex_hull(&pts)
        .map_err(|e| MeshError::Rejected(format!("no convex hull for the open mesh: {e:?}")))?;
    let hull = TriMesh::new(hv.into_iter().map(convert::from_glam_point).collect(), ht)?;
    let m = integrate(&hull)?;
    Ok(MassProperties { method: MassMethod::ConvexHull, ..m })
}

/// Eberly's surface integrals of 1, x, y, z, x², y², z², xy, yz, zx over the solid.
fn integrate(mesh: &TriMesh) -> Result<MassProperties, MeshError> {
    // Work relative to a point near the mesh to keep the sums well conditioned.
    let origin = mesh.aabb().map_or(Point::origin(), |b| b.center());
    let mut s = [0.0f64; 10];
    let sub = |w0: f64, w1: f64, w2: f64| {
        let t0 = w0 + w1;
        let f1 = t0 + w2;
        let t1 = w0 * w0;
        let t2 = t1 + w1 * t0;
        let f2 = t2 + w2 * f1;
        let f3 = w0 * t1 + w1 * t2 + w2 * f2;
        let g0 = f2 + w0 * (f1 + w0);
        let g1 = f2 + w1 * (f1 + w1);
        let g2 = f2 + w2 * (f1 + w2);
        (f1, f2, f3, g0, g1, g2)
    };
    for i in 0..mesh.triangles().len() {
        let [p0, p1, p2] = mesh.corners(i).map(|p| p - origin);
        let d = (p1 - p0).cross(&(p2 - p0));
        let (f1x, f2x, f3x, g0x, g1x, g2x) = sub(p0.x, p1.x, p2.x);
        let (_, f2y, f3y, g0y, g1y, g2y) = sub(p0.y, p1.y, p2.y);
        let (_, f2z, f3z, g0z, g1z, g2z) = sub(p0.z, p1.z, p2.z);
        s[0] += d.x * f1x;
        s[1] += d.x * f2x;
        s[2] += d.y * f2y;
        s[3] += d.z * f2z;
        s[4] += d.x * f3x;
        s[5] += d.y * f3y;
        s[6] += d.z * f3z;
        s[7] += d.x * (p0.y * g0x + p1.y * g1x + p2.y * g2x);
        s[8] += d.y * (p0.z * g0y + p1.z * g1y + p2.z * g2y);
        s[9] += d.z * (p0.x * g0z + p1.x * g1z + p2.x * g2z);
    }
    let k = [
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 24.0,
        1.0 / 24.0,
        1.0 / 60.0,
        1.0 / 60.0,
        1.0 / 60.0,
        1.0 / 120.0,
        1.0 / 120.0,
        1.0 / 120.0,
    ];
    for (v, k) in s.iter_mut().zip(k) {
        *v *= k;
    }
    let vol = s[0];
    if !(vol > 0.0) || !vol.is_finite() {
        return Err(MeshError::Rejected(format!("the mesh encloses no positive volume ({vol:e} m³)")));
    }
    let c = Vector::new(s[1], s[2], s[3]) / vol;
    let ixx = s[5] + s[6] - vol * (c.y * c.y + c.z * c.z);
    let iyy = s[4] + s[6] - vol * (c.z * c.z + c.x * c.x);
    let izz = s[4] + s[5] - vol * (c.x * c.x + c.y * c.y);
    let ixy = -(s[7] - vol * c.x * c.y);
    let iyz = -(s[8] - vol * c.y * c.z);
    let ixz = -(s[9] - vol * c.z * c.x);
    Ok(MassProperties {
        volume: vol,
        center_of_mass: origin + c,
        unit_inertia: Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz),
        method: MassMethod::Exact,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::pose_xyz_rpy;
    use crate::mesh::box_mesh;

    #[test]
    fn box_is_exact_anywhere() {
        let (a, b, c) = (1.0, 2.0, 0.5);
        let t = pose_xyz_rpy([10.0, -3.0, 2.0], [0.0; 3]);
        let m = mass_properties(&box_mesh([a, b, c]).transformed(&t)).unwrap();
        assert_eq!(m.method, MassMethod::Exact);
        assert!((m.volume - 1.0).abs() < 1e-12);
        assert!((m.center_of_mass - Point::new(10.0, -3.0, 2.0)).norm() < 1e-12);
        let v = m.volume;
        let want = Matrix3::from_diagonal(
            &(Vector::new(v * (b * b + c * c), v * (a * a + c * c), v * (a * a + b * b)) / 12.0),
        );
        assert!((m.unit_inertia - want).norm() < 1e-12, "{}", m.unit_inertia);
    }

    #[test]
    fn rotated_box_inertia_rotates() {
        let t = pose_xyz_rpy([0.0; 3], [0.3, 0.2, 1.1]);
        let m0 = mass_properties(&box_mesh([1.0, 2.0, 3.0])).unwrap();
        let m1 = mass_properties(&box_mesh([1.0, 2.0, 3.0]).transformed(&t)).unwrap();
        let r = t.rotation.to_rotation_matrix();
        let want = r.matrix() * m0.unit_inertia * r.matrix().transpose();
        assert!((m1.unit_inertia - want).norm() < 1e-10);
    }

    #[test]
    fn open_mesh_falls_back_to_convex_hull() {
        let (v, mut t) = box_mesh([1.0; 3]).into_parts();
        t.pop();
        let m = mass_properties(&TriMesh::new(v, t).unwrap()).unwrap();
        assert_eq!(m.method, MassMethod::ConvexHull);
        assert!((m.volume - 1.0).abs() < 1e-5);
    }
}
