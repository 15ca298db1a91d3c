//! In-hand refinement: with the stone held before the cabin LiDARs, remove the gripper's
//! points from the scan and register the stone's model to the rest, starting from the
//! believed stone-in-gripper transform and from it turned ±[`TURN`] about each of the stone's
//! axes, and from it turned over (half a turn about each axis); return the best-fitting
//! result and its fit, one turned over only where it fits clearly better.

use super::PerceptionError;
use super::accumulate::SelfFilter;
use super::icp::{IcpParams, IcpResult, point_to_plane};
use super::index::PointIndex;
use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::Pose;

/// How far the extra starting guesses are turned from the belief, rad (20°).
pub const TURN: f64 = 20.0 * std::f64::consts::PI / 180.0;

/// How much better a fit from the belief turned over must fit than one from the belief
/// (fitness, the share of the scan's points on the model) to be taken.
pub const OVER_MARGIN: f64 = 0.1;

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
    let about = |k: usize, a: f64| {
        let axis = nalgebra::Unit::new_unchecked(nalgebra::Vector3::ith(k, 1.0));
        Pose::from_parts(Default::default(), nalgebra::UnitQuaternion::from_axis_angle(&axis, a))
    };
    let near: Vec<Pose> =
        std::iter::once(Pose::identity()).chain((0..3).flat_map(|k| [-TURN, TURN].map(|a| about(k, a)))).collect();
    // A belief turned over (a stone seen from one side in the dump, or after a slip, fitted
    // upside down: seed 4's `b005`, held 126° off, was set down on the wall and knocked four
    // stones off it) is the belief half a turn about one of its axes: refined from there too,
    // and taken only when it fits clearly better than the belief refined.
    let over: Vec<Pose> = (0..3).map(|k| about(k, std::f64::consts::PI)).collect();
    let mut last_error = None;
    let mut best_of = |turns: &[Pose]| {
        let mut best: Option<IcpResult> = None;
        for turn in turns {
            match point_to_plane(&stone_only, model, index, &(believed * *turn).inverse(), params) {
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
        best
    };
    let (near, over) = (best_of(&near), best_of(&over));
    let icp = match (near, over) {
        (Some(n), Some(o)) => {
            if o.fitness > n.fitness + OVER_MARGIN {
                o
            } else {
                n
            }
        }
        (Some(icp), None) | (None, Some(icp)) => icp,
        (None, None) => return Err(last_error.unwrap_or_else(|| PerceptionError::Invalid("no registration".into()))),
    };
    let t_world_stone = icp.t_target_source.inverse();
    Ok(InHand { t_gripper_stone: t_world_gripper.inverse() * t_world_stone, icp, points_used: stone_only.len() })
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_drivers::geometry::Vector;
    use cairn_drivers::machine::MachineDescription;
    use cairn_drivers::stone::procedural::{BoulderParams, boulder};
    use rand::SeedableRng;

    /// The scan a sensor looking along `view` gets of `stone` at `t_world_stone`: the model's
    /// points that face it, 3 mm of noise.
    fn seen(model: &PointCloud, t_world_stone: &Pose, view: &Vector, rng: &mut impl rand::Rng) -> PointCloud {
        let normals = model.normals.as_ref().unwrap();
        let points = model
            .points
            .iter()
            .zip(normals)
            .filter(|(_, n)| (t_world_stone.rotation * *n).dot(view) < -0.2)
            .map(|(p, _)| {
                let e =
                    Vector::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
                t_world_stone * p + e * 0.003
            })
            .collect();
        PointCloud { points, normals: None, labels: None }
    }

    /// Believed turned over (half a turn about each axis in turn, and some 8° more), the stone
    /// is found as it is held; believed right, it stays so. Refined from the belief alone, the
    /// fits turned over reached fitness 0.59-0.81 (0.6 is taken) and stayed 135-179° off.
    #[test]
    fn a_held_stone_believed_turned_over_is_found_as_it_lies() {
        let machine = MachineDescription::heap().unwrap();
        let filter = SelfFilter::new(&machine, 0.05).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut failed = Vec::new();
        for seed in 0..4u64 {
            let stone = boulder("b001".parse().unwrap(), 900 + seed, &BoulderParams::default()).unwrap();
            let model = crate::perception::identify::Model::new(cairn_drivers::mesh::sample::sample_surface(
                stone.mesh(),
                6000,
                &mut rng,
            ))
            .unwrap();
            // The gripper far from the stone: nothing of the scan is the gripper's.
            let t_world_gripper = Pose::translation(0.0, 0.0, 30.0);
            let truth = Pose::translation(4.0, 1.0, 2.0)
                * Pose::from_parts(Default::default(), nalgebra::UnitQuaternion::from_euler_angles(0.3, -0.2, 0.8));
            let scan = seen(&model.cloud, &truth, &Vector::new(-1.0, -0.3, -0.4).normalize(), &mut rng);
            let params = IcpParams { max_iterations: 30, ..IcpParams::default() };
            let refine = |believed: &Pose| {
                let t_gripper_stone = t_world_gripper.inverse() * believed;
                let r = refine_in_hand(
                    &scan,
                    &t_world_gripper,
                    &t_gripper_stone,
                    0.0,
                    &model.cloud,
                    &model.index,
                    &filter,
                    &params,
                )
                .unwrap();
                let found = t_world_gripper * r.t_gripper_stone;
                (
                    (found.translation.vector - truth.translation.vector).norm(),
                    found.rotation.angle_to(&truth.rotation).to_degrees(),
                )
            };
            let off =
                Pose::from_parts(Default::default(), nalgebra::UnitQuaternion::from_euler_angles(0.1, 0.05, -0.1));
            for k in 0..3 {
                let axis = nalgebra::Unit::new_unchecked(Vector::ith(k, 1.0));
                let over = Pose::from_parts(
                    Default::default(),
                    nalgebra::UnitQuaternion::from_axis_angle(&axis, std::f64::consts::PI),
                );
                let believed = truth * over * off;
                let (d, a) = refine(&believed);
                if d > 0.03 || a > 3.0 {
                    failed.push((seed, k, d, a));
                }
            }
            let (d, a) = refine(&(truth * off));
            if d > 0.03 || a > 3.0 {
                failed.push((seed, 9, d, a));
            }
        }
        assert!(failed.is_empty(), "{failed:?}");
    }
}
