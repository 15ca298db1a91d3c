//! In-hand refinement: with the stone held before the cabin LiDARs, remove the gripper's
//! points from the scan and register the stone's model to the rest, starting from the
//! believed stone-in-gripper transform; return the corrected transform and the fit.

use super::PerceptionError;
use super::accumulate::SelfFilter;
use super::icp::{IcpParams, IcpResult, point_to_plane};
use super::index::PointIndex;
use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::Pose;

/// The corrected grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct InHand {
    /// The corrected `T_gripper_stone`.
    pub t_gripper_stone: Pose,
    /// The registration behind it (`t_target_source` = `T_stone_world`).
    pub icp: IcpResult,
    /// Points left after removing the gripper.
    pub points_used: usize,
}

/// Refines `t_gripper_stone` from a world-frame `scan` of the held stone; `model`/`index` are
/// the stone's surface (stone frame, with normals); the gripper is at `t_world_gripper` with
/// jaws at `jaw_angle`.
#[allow(clippy::too_many_arguments)]
pub fn refine_in_hand(
    scan: &PointCloud,
    t_world_gripper: &Pose,
    t_gripper_stone: &Pose,
    jaw_angle: f64,
    model: &PointCloud,
    index: &PointIndex,
    filter: &SelfFilter,
    params: &IcpParams,
) -> Result<InHand, PerceptionError> {
    let stone_only = filter.without_gripper(scan, t_world_gripper, jaw_angle);
    let believed_t_stone_world = (t_world_gripper * t_gripper_stone).inverse();
    let icp = point_to_plane(&stone_only, model, index, &believed_t_stone_world, params)?;
    let t_world_stone = icp.t_target_source.inverse();
    Ok(InHand { t_gripper_stone: t_world_gripper.inverse() * t_world_stone, icp, points_used: stone_only.len() })
}
