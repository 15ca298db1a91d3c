//! The machine description: one YAML file with the joint chain (axes, offsets, limits,
//! rates), the links' masses and collision boxes, the gripper, the LiDAR mounts and the
//! flipping zone. [`MachineDescription::heap`] is HEAP's (`drivers/machines/heap.yaml`);
//! [`kinematics`] turns a validated description into forward kinematics.

pub mod kinematics;

pub use kinematics::{JointState, Kinematics, KinematicsError};

use crate::format::{At, Checker, Document, FormatError, check_version};
use crate::geometry::{Pose, pose_xyz_rpy};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// HEAP's description, as shipped.
pub const HEAP_YAML: &str = include_str!("../../machines/heap.yaml");

/// A machine description file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MachineDescription {
    /// Format version, 1.
    pub version: At<u32>,
    /// The machine's name (used in zenoh keys: `cairn/<name>/...`).
    pub name: String,
    /// Height of the base frame's origin above flat ground, m.
    pub base_height: f64,
    /// Largest payload, kg.
    pub payload_max: At<f64>,
    /// Joints, parent before child.
    pub joints: Vec<JointDesc>,
    /// Links: masses and collision boxes.
    pub links: Vec<LinkDesc>,
    /// The gripper.
    pub gripper: GripperDesc,
    /// LiDAR mounts.
    pub lidars: Vec<LidarDesc>,
    /// Where stones are turned over.
    pub flipping_zone: ZoneDesc,
}

/// The kind of a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// Rotation about the axis within limits.
    Revolute,
    /// Rotation about the axis without limits.
    Continuous,
    /// Translation along the axis within limits.
    Prismatic,
    /// No motion.
    Fixed,
}

/// A frame offset: translation then roll-pitch-yaw (URDF convention).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Origin {
    /// Translation, m.
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw about fixed x, y, z, rad.
    #[serde(default)]
    pub rpy: [f64; 3],
}

impl Origin {
    /// The pose `T_parent_child` at joint position zero.
    pub fn pose(&self) -> Pose {
        pose_xyz_rpy(self.xyz, self.rpy)
    }
}

/// One joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JointDesc {
    /// Unique joint name.
    pub name: At<String>,
    /// Kind of motion.
    #[serde(rename = "type")]
    pub kind: JointKind,
    /// Axis in the child frame (unit); not for fixed joints.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<At<[f64; 3]>>,
    /// Parent link.
    pub parent: At<String>,
    /// Child link.
    pub child: At<String>,
    /// Child frame in the parent frame at position zero.
    pub origin: Origin,
    /// Lower and upper position limits (rad or m); required for revolute and prismatic.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limits: Option<At<[f64; 2]>>,
    /// Largest joint speed (rad/s or m/s); required for moving joints.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_rate: Option<At<f64>>,
}

/// A collision box in a link's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BoxDesc {
    /// Edge lengths, m.
    pub size: At<[f64; 3]>,
    /// Centre in the link frame, m.
    #[serde(default)]
    pub center: [f64; 3],
}

/// One link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LinkDesc {
    /// Unique link name.
    pub name: At<String>,
    /// Mass, kg.
    #[serde(default)]
    pub mass: f64,
    /// Collision boxes.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub collision: Vec<BoxDesc>,
}

/// Jaw dimensions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JawDesc {
    /// From the pivot to the tip, m.
    pub length: f64,
    /// Across the jaw (along the gripper's z), m.
    pub width: f64,
    /// Along the closing direction, m.
    pub thickness: f64,
}

/// Clamp forces, N.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ClampForce {
    /// Used when a command gives none.
    pub default: At<f64>,
    /// The largest the machine can apply.
    pub max: f64,
}

/// The 2-jaw gripper.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GripperDesc {
    /// The link the gripper frame is.
    pub link: At<String>,
    /// Tool centre point in the gripper frame.
    pub tcp: Origin,
    /// x of the jaw pivots in the gripper frame, m.
    pub pivot_x: f64,
    /// Distance between the jaw pivots along y, m.
    pub pivot_separation: f64,
    /// Jaw angle range, rad, outward positive.
    pub jaw_angle_limits: At<[f64; 2]>,
    /// Jaw box.
    pub jaw: JawDesc,
    /// Palm box in the gripper frame.
    pub palm: BoxDesc,
    /// Largest opening between the jaw tips' inner faces, m.
    pub max_aperture: At<f64>,
    /// Clamp forces.
    pub clamp_force: ClampForce,
}

impl GripperDesc {
    /// Opening between the jaw tips' inner faces at jaw angle `theta` (rad, outward positive).
    pub fn aperture_at(&self, theta: f64) -> f64 {
        let j = &self.jaw;
        2.0 * (self.pivot_separation / 2.0 + j.length * theta.sin() - j.thickness / 2.0 * theta.cos())
    }

    /// The jaw angle giving `aperture` (bisection over the limits; monotonic there), or `None`
    /// when the aperture is outside what the jaws and `max_aperture` allow.
    pub fn angle_for_aperture(&self, aperture: f64) -> Option<f64> {
        let [lo, hi] = self.jaw_angle_limits.value;
        let (mut a, mut b) = (lo.max(-std::f64::consts::FRAC_PI_2), hi.min(std::f64::consts::FRAC_PI_2));
        if !(aperture.is_finite()
            && aperture >= 0.0
            && aperture <= self.max_aperture.value
            && aperture >= self.aperture_at(a)
            && aperture <= self.aperture_at(b))
        {
            return None;
        }
        for _ in 0..60 {
            let m = 0.5 * (a + b);
            if self.aperture_at(m) < aperture { a = m } else { b = m }
        }
        Some(0.5 * (a + b))
    }

    /// Poses of the two jaws' frames in the gripper frame at jaw angle `theta`: each jaw
    /// frame sits at its pivot, x along the jaw, y towards the other jaw's side. Jaw 0 is on
    /// the +y side.
    pub fn jaw_poses(&self, theta: f64) -> [Pose; 2] {
        let h = self.pivot_separation / 2.0;
        [
            pose_xyz_rpy([self.pivot_x, h, self.tcp.xyz[2]], [0.0, 0.0, theta]),
            pose_xyz_rpy([self.pivot_x, -h, self.tcp.xyz[2]], [0.0, 0.0, -theta]),
        ]
    }
}

/// A LiDAR mount and its scan pattern.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LidarDesc {
    /// Unique sensor name.
    pub name: At<String>,
    /// Link it is mounted on.
    pub link: At<String>,
    /// Sensor frame in the link frame (x forward, z up of the sensor).
    pub origin: Origin,
    /// Number of beams.
    pub beams: u32,
    /// Shortest and longest range, m.
    pub range: [f64; 2],
    /// Lowest and highest beam elevation, rad.
    pub vertical_fov: [f64; 2],
    /// Revolutions per second.
    pub rate: f64,
}

/// A rectangle on the ground in the world frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ZoneDesc {
    /// Centre (x, y), m.
    pub center: [f64; 2],
    /// Edge lengths along the rectangle's own x and y, m.
    pub size: At<[f64; 2]>,
    /// Rotation about world z, rad.
    #[serde(default)]
    pub yaw: f64,
}

impl ZoneDesc {
    /// Whether the world point (x, y) lies in the zone.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let (dx, dy) = (x - self.center[0], y - self.center[1]);
        let (s, c) = self.yaw.sin_cos();
        let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
        u.abs() <= self.size.value[0] / 2.0 && v.abs() <= self.size.value[1] / 2.0
    }
}

impl MachineDescription {
    /// HEAP's shipped description.
    pub fn heap() -> Result<Self, FormatError> {
        Self::from_yaml(HEAP_YAML, "drivers/machines/heap.yaml")
    }

    /// Forward kinematics over this description.
    pub fn kinematics(&self) -> Result<Kinematics, KinematicsError> {
        Kinematics::new(self)
    }
}

impl Document for MachineDescription {
    /// Records every problem of the description in `c`.
    fn check(&self, c: &mut Checker<'_>) {
        check_version(c, &self.version);
        kinematics::check_structure(self, c);
        let g = &self.gripper;
        let [lo, hi] = g.jaw_angle_limits.value;
        if !(lo < hi) {
            c.error(&g.jaw_angle_limits, "gripper.jaw_angle_limits", "lower limit must be below upper");
        }
        let widest = g.aperture_at(hi.min(std::f64::consts::FRAC_PI_2));
        if !(g.max_aperture.value > 0.0) || g.max_aperture.value > widest + 1e-9 {
            c.error(
                &g.max_aperture,
                "gripper.max_aperture",
                format!("must be positive and at most the {widest:.3} m the jaws open to"),
            );
        }
        let clamp = &g.clamp_force;
        if !(clamp.default.value > 0.0 && clamp.default.value <= clamp.max) {
            c.error(&clamp.default, "gripper.clamp_force.default", "need 0 < default <= max");
        }
        if !(self.payload_max.value > 0.0) {
            c.error(&self.payload_max, "payload_max", "must be positive");
        }
        let s = &self.flipping_zone.size;
        if !(s.value[0] > 0.0 && s.value[1] > 0.0) {
            c.error(s, "flipping_zone.size", "edge lengths must be positive");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heap_loads_and_round_trips() {
        let m = MachineDescription::heap().unwrap();
        assert_eq!(m.joints.len(), 8);
        let back = MachineDescription::from_yaml(&m.to_yaml(), "x.yaml").unwrap();
        assert_eq!(back, m);
    }

    #[test]
    fn aperture_spans_the_paper_figure() {
        let g = MachineDescription::heap().unwrap().gripper;
        let a = g.angle_for_aperture(1.8).unwrap();
        assert!((g.aperture_at(a) - 1.8).abs() < 1e-9);
        assert!(g.angle_for_aperture(1.85).is_none());
        assert!(g.angle_for_aperture(-0.1).is_none());
        let [p0, p1] = g.jaw_poses(a);
        assert!(p0.translation.vector.y > 0.0 && p1.translation.vector.y < 0.0);
    }

    #[test]
    fn flipping_zone_is_beside_the_chassis() {
        let z = MachineDescription::heap().unwrap().flipping_zone;
        assert!(z.contains(0.0, 3.5));
        assert!(!z.contains(0.0, 0.0));
    }
}
