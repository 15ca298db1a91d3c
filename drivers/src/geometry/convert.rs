//! The one seam between Cairn's f64 nalgebra types and the f32 glam types of parry3d and
//! rapier3d (`parry3d::math`). Nothing else in the workspace converts; go through here.
//!
//! Naming rule: `to_glam_*` narrows to f32, `from_glam_*` widens to f64.

use super::{Point, Pose, Rotation, Vector};
use parry3d::math as pm;

/// A point as parry's f32 vector.
pub fn to_glam_point(p: &Point) -> pm::Vec3 {
    pm::Vec3::new(p.x as f32, p.y as f32, p.z as f32)
}

/// A vector as parry's f32 vector.
pub fn to_glam_vector(v: &Vector) -> pm::Vec3 {
    pm::Vec3::new(v.x as f32, v.y as f32, v.z as f32)
}

/// A parry f32 vector as a point.
pub fn from_glam_point(v: pm::Vec3) -> Point {
    Point::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

/// A parry f32 vector as a vector.
pub fn from_glam_vector(v: pm::Vec3) -> Vector {
    Vector::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

/// A rotation as glam's f32 quaternion (renormalised after narrowing).
pub fn to_glam_rotation(r: &Rotation) -> pm::Rot3 {
    let q = r.quaternion();
    pm::Rot3::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize()
}

/// A glam f32 quaternion as a rotation (renormalised after widening).
pub fn from_glam_rotation(q: pm::Rot3) -> Rotation {
    Rotation::from_quaternion(nalgebra::Quaternion::new(f64::from(q.w), f64::from(q.x), f64::from(q.y), f64::from(q.z)))
}

/// A pose as parry's f32 pose.
pub fn to_glam_pose(t: &Pose) -> pm::Pose3 {
    pm::Pose3::from_parts(to_glam_vector(&t.translation.vector), to_glam_rotation(&t.rotation))
}

/// A parry f32 pose as a pose.
pub fn from_glam_pose(t: &pm::Pose3) -> Pose {
    Pose::from_parts(nalgebra::Translation3::from(from_glam_vector(t.translation)), from_glam_rotation(t.rotation))
}

/// Points as parry f32 vectors (for building shapes from a mesh or cloud).
pub fn to_glam_points(points: &[Point]) -> Vec<pm::Vec3> {
    points.iter().map(to_glam_point).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::pose_xyz_rpy;

    #[test]
    fn pose_round_trips_within_f32_precision() {
        let t = pose_xyz_rpy([3.5, -2.25, 1.0], [0.3, -1.1, 2.9]);
        let back = from_glam_pose(&to_glam_pose(&t));
        assert!((back.translation.vector - t.translation.vector).norm() < 1e-6);
        assert!(back.rotation.angle_to(&t.rotation) < 1e-6);
    }

    #[test]
    fn glam_and_nalgebra_act_alike() {
        let t = pose_xyz_rpy([1.0, 2.0, 3.0], [0.4, 0.5, -0.6]);
        let p = Point::new(0.7, -0.1, 0.2);
        let g = to_glam_pose(&t);
        let moved = from_glam_point(g.transform_point(to_glam_point(&p)));
        assert!((moved - t * p).norm() < 1e-5);
    }
}
