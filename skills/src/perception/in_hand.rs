//! In-hand refinement: with the stone held before the cabin LiDARs, remove the gripper's
//! points from the scan and register the stone's model to the rest, starting from the
//! believed stone-in-gripper transform and from it turned ±[`TURN`] about each of the stone's
//! axes; return the best-fitting result and its fit.

use super::PerceptionError;
use super::accumulate::SelfFilter;
use super::icp::{IcpParams, IcpResult, point_to_plane};
use super::index::PointIndex;
use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::Pose;

/// How far the extra starting guesses are turned from the belief, rad (20°).
pub const TURN: f64 = 20.0 * std::f64::consts::PI / 180.0;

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
    let believed = t_world_gripper * t_gripper_stone;
    // A belief off by 17° (a dump stone localized from one side) stayed 17° off when refined
    // from itself alone, and the stone was set down 15 cm from its seat.
    let turns = std::iter::once(Pose::identity()).chain((0..3).flat_map(|k| {
        [-TURN, TURN].map(|a| {
            let axis = nalgebra::Unit::new_unchecked(nalgebra::Vector3::ith(k, 1.0));
            Pose::from_parts(Default::default(), nalgebra::UnitQuaternion::from_axis_angle(&axis, a))
        })
    }));
    let mut best: Option<IcpResult> = None;
    let mut last_error = None;
    for turn in turns {
        match point_to_plane(&stone_only, model, index, &(believed * turn).inverse(), params) {
            Ok(icp) => {
                let better = best.as_ref().is_none_or(|b| {
                    icp.fitness > b.fitness + 1e-9 || (icp.fitness > b.fitness - 1e-9 && icp.rmse < b.rmse)
                });
                if better {
                    best = Some(icp);
                }
            }
            Err(e) => last_error = Some(e),
        }
    }
    let icp = match (best, last_error) {
        (Some(icp), _) => icp,
        (None, Some(e)) => return Err(e),
        (None, None) => return Err(PerceptionError::Invalid("no registration".into())),
    };
    let t_world_stone = icp.t_target_source.inverse();
    Ok(InHand { t_gripper_stone: t_world_gripper.inverse() * t_world_stone, icp, points_used: stone_only.len() })
}
