//! Frames and poses.
//!
//! **Naming rule.** A transform named `t_a_b` (written `T_a_b` in prose) maps coordinates
//! expressed in frame `b` to frame `a`: `p_a = t_a_b * p_b`. Names then chain like
//! fractions: `t_a_c = t_a_b * t_b_c`, and `t_b_a = t_a_b.inverse()`.
//!
//! **Frames.** `world`: z up, origin on the ground under the cabin's turn axis. `base`,
//! `cabin`, `boom`, ... : the machine's links (see [`crate::machine`]). A stone's frame has its
//! origin at the stone's centre of mass and the axes of its source mesh.
//!
//! **Units.** SI throughout: metres, radians, kilograms, seconds. The public API is f64;
//! parry and rapier work in f32 glam types, and [`convert`] is the only place that crosses.

pub mod convert;

/// A rigid transform (rotation then translation), f64. Name values by the rule above.
pub type Pose = nalgebra::Isometry3<f64>;
/// A point, f64.
pub type Point = nalgebra::Point3<f64>;
/// A free vector, f64.
pub type Vector = nalgebra::Vector3<f64>;
/// A unit vector, f64.
pub type UnitVector = nalgebra::Unit<nalgebra::Vector3<f64>>;
/// A rotation as a unit quaternion, f64.
pub type Rotation = nalgebra::UnitQuaternion<f64>;

/// An axis-aligned box, `min <= max` component-wise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Lower corner.
    pub min: Point,
    /// Upper corner.
    pub max: Point,
}

impl Aabb {
    /// The smallest box around `points`, or `None` when there are none.
    pub fn around<'a>(points: impl IntoIterator<Item = &'a Point>) -> Option<Aabb> {
        let mut it = points.into_iter();
        let first = *it.next()?;
        let mut b = Aabb { min: first, max: first };
        for p in it {
            b.min = b.min.inf(p);
            b.max = b.max.sup(p);
        }
        Some(b)
    }

    /// Edge lengths along x, y, z.
    pub fn extents(&self) -> Vector {
        self.max - self.min
    }

    /// The box's centre.
    pub fn center(&self) -> Point {
        nalgebra::center(&self.min, &self.max)
    }

    /// Whether `p` lies inside or on the box.
    pub fn contains(&self, p: &Point) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }
}

/// A pose from a position and a roll-pitch-yaw triple (radians, fixed axes x, y, z: the URDF
/// convention, `R = Rz(yaw) * Ry(pitch) * Rx(roll)`).
pub fn pose_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    Pose::from_parts(
        nalgebra::Translation3::new(xyz[0], xyz[1], xyz[2]),
        Rotation::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// A pose as x, y, z (m) and roll, pitch, yaw (degrees, [`pose_xyz_rpy`]'s convention): how
/// logs show one.
pub fn xyz_rpy_degrees(t: &Pose) -> [f64; 6] {
    let v = t.translation.vector;
    let (r, p, y) = t.rotation.euler_angles();
    [v.x, v.y, v.z, r.to_degrees(), p.to_degrees(), y.to_degrees()]
}

/// A direction drawn uniformly on the unit sphere (rejection sampling in the unit ball).
pub fn random_unit_vector(rng: &mut impl rand::Rng) -> Vector {
    loop {
        let v = Vector::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        let n = v.norm();
        if n > 1e-3 && n <= 1.0 {
            return v / n;
        }
    }
}

/// Whether every coordinate of `p` is finite.
pub fn is_finite_point(p: &Point) -> bool {
    p.coords.iter().all(|c| c.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poses_compose_and_invert_by_the_naming_rule() {
        let t_a_b = pose_xyz_rpy([1.0, 2.0, 3.0], [0.1, -0.4, 2.0]);
        let t_b_c = pose_xyz_rpy([-0.5, 0.25, 4.0], [1.2, 0.3, -0.7]);
        let t_a_c = t_a_b * t_b_c;
        let p_c = Point::new(0.3, -0.2, 0.9);
        let via_b = t_a_b * (t_b_c * p_c);
        assert!((t_a_c * p_c - via_b).norm() < 1e-12);
        let back = t_a_c.inverse() * (t_a_c * p_c);
        assert!((back - p_c).norm() < 1e-12);
        let identity = t_a_b * t_a_b.inverse();
        assert!(identity.translation.vector.norm() < 1e-12);
        assert!(identity.rotation.angle() < 1e-12);
    }

    #[test]
    fn rpy_is_the_urdf_convention() {
        // Pitch +90°: x turns to -z (a positive pitch turns the link's x down).
        let t = pose_xyz_rpy([0.0; 3], [0.0, std::f64::consts::FRAC_PI_2, 0.0]);
        let x = t * Vector::x();
        assert!((x - Vector::new(0.0, 0.0, -1.0)).norm() < 1e-12);
    }

    #[test]
    fn aabb_around_points() {
        let pts = [Point::new(1.0, -1.0, 0.0), Point::new(-2.0, 3.0, 0.5)];
        let b = Aabb::around(&pts).unwrap();
        assert_eq!(b.extents(), Vector::new(3.0, 4.0, 0.5));
        assert!(b.contains(&Point::new(0.0, 0.0, 0.25)));
        assert!(Aabb::around(&[]).is_none());
    }
}
