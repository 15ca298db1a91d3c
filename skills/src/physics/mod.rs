//! Physics for the planners: where a stone comes to rest ([`settle()`]), in a rapier world built
//! from the same colliders as the simulator's (`cairn_drivers::physics`).

pub mod settle;

pub use settle::{SettleError, SettleParams, Settled, settle};

use cairn_drivers::geometry::Pose;
use cairn_drivers::geometry::convert::to_glam_pose;
use cairn_drivers::physics::stone_shape;
use cairn_drivers::stone::Stone;

/// The gap between two stones at their poses, m, between the simulator's colliders: 0 where
/// they touch or overlap (or the query fails).
pub fn gap(a: &Stone, pose_a: &Pose, b: &Stone, pose_b: &Pose) -> f64 {
    parry3d::query::distance(
        &to_glam_pose(pose_a),
        stone_shape(a.mesh()).as_ref(),
        &to_glam_pose(pose_b),
        stone_shape(b.mesh()).as_ref(),
    )
    .map_or(0.0, |d| d.distance as f64)
}

/// Whether two stones at their poses come within `d` of each other: their bounding spheres
/// first (cheap), then [`gap`].
pub fn within(a: &Stone, pose_a: &Pose, b: &Stone, pose_b: &Pose, d: f64) -> bool {
    let apart = (pose_a.translation.vector - pose_b.translation.vector).norm();
    apart < a.bounding_radius() + b.bounding_radius() + d && gap(a, pose_a, b, pose_b) < d
}
