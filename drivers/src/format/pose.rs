//! Poses as they are written in files: a position and a unit quaternion given by its named
//! components, so that nobody has to remember whether `w` comes first.
//!
//! ```yaml
//! pose: {position: [6.0, 0.5, 0.45], rotation: {w: 1.0, x: 0.0, y: 0.0, z: 0.0}}
//! ```

use super::{At, Checker};
use crate::geometry::{Pose, Rotation, UnitVector, Vector};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// How far from 1 a quaternion's norm may be (written files round to ~1e-9).
pub const UNIT_TOLERANCE: f64 = 1e-6;

/// A unit quaternion `w + xi + yj + zk`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct QuaternionDoc {
    /// Scalar part.
    pub w: f64,
    /// i component.
    pub x: f64,
    /// j component.
    pub y: f64,
    /// k component.
    pub z: f64,
}

/// A pose in a file: position (metres) and orientation (unit quaternion).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PoseDoc {
    /// Position of the frame's origin, metres.
    pub position: At<[f64; 3]>,
    /// Orientation; its norm must be 1 within 1e-6.
    pub rotation: At<QuaternionDoc>,
}

impl PoseDoc {
    /// The document form of a pose.
    pub fn from_pose(t: &Pose) -> Self {
        let v = t.translation.vector;
        let q = t.rotation.quaternion();
        PoseDoc {
            position: At::new([v.x, v.y, v.z]),
            rotation: At::new(QuaternionDoc { w: q.w, x: q.i, y: q.j, z: q.k }),
        }
    }

    /// Checks finiteness and unit norm, recording problems under `field`.
    pub fn check(&self, c: &mut Checker<'_>, field: &str) {
        if self.position.iter().any(|v| !v.is_finite()) {
            c.error(&self.position, format!("{field}.position"), "position must be finite");
        }
        let q = &self.rotation.value;
        let norm = (q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z).sqrt();
        if !norm.is_finite() {
            c.error(&self.rotation, format!("{field}.rotation"), "quaternion must be finite");
        } else if (norm - 1.0).abs() > UNIT_TOLERANCE {
            c.error(
                &self.rotation,
                format!("{field}.rotation"),
                format!("quaternion is not unit: norm {norm:.9} (must be 1 within {UNIT_TOLERANCE:e})"),
            );
        }
    }

    /// The pose. Call after [`PoseDoc::check`] passed; renormalises the quaternion.
    pub fn to_pose(&self) -> Pose {
        let q = &self.rotation.value;
        let [x, y, z] = self.position.value;
        Pose::from_parts(
            nalgebra::Translation3::new(x, y, z),
            Rotation::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z)),
        )
    }
}

/// Checks that a direction is finite and unit within [`UNIT_TOLERANCE`] (×1000: directions are
/// often typed by hand, e.g. `[0, 0.7071, -0.7071]`).
pub fn check_direction(c: &mut Checker<'_>, v: &At<[f64; 3]>, field: &str) -> Option<UnitVector> {
    let d = Vector::from(v.value);
    let n = d.norm();
    if !n.is_finite() || (n - 1.0).abs() > UNIT_TOLERANCE * 1000.0 {
        c.error(v, field, format!("direction must be a unit vector (norm {n:.6})"));
        return None;
    }
    Some(UnitVector::new_normalize(d))
}
