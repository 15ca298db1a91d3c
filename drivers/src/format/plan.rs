//! The wall plan: for each stone in placement order, its catalog id, its desired pose in
//! the world frame and, optionally, the placement direction (when absent, grasp planning
//! computes it by ray casting, as the paper does).
//!
//! ```yaml
//! version: 1
//! stones:
//!   - id: b003
//!     pose: {position: [6.0, -1.2, 0.42], rotation: {w: 1, x: 0, y: 0, z: 0}}
//!   - id: b007
//!     pose: {position: [6.0, 0.0, 0.40], rotation: {w: 0.7071068, x: 0, y: 0, z: 0.7071068}}
//!     placement_direction: [0, 0, -1]
//! ```

use super::pose::{PoseDoc, check_direction};
use super::{At, Checker, Document, check_version};
use crate::geometry::{Pose, UnitVector};
use crate::stone::StoneId;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;

/// A wall plan file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WallPlan {
    /// Format version, 1.
    pub version: At<u32>,
    /// The stones in placement order.
    pub stones: Vec<PlannedStone>,
}

/// One stone of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlannedStone {
    /// The stone's catalog id.
    pub id: At<StoneId>,
    /// Desired pose of the stone's frame in the world: `T_world_stone`.
    pub pose: PoseDoc,
    /// Unit direction along which the stone is lowered into place (world frame).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub placement_direction: Option<At<[f64; 3]>>,
}

impl PlannedStone {
    /// A planned stone from domain values.
    pub fn new(id: StoneId, t_world_stone: &Pose, placement_direction: Option<UnitVector>) -> Self {
        PlannedStone {
            id: At::new(id),
            pose: PoseDoc::from_pose(t_world_stone),
            placement_direction: placement_direction.map(|d| At::new([d.x, d.y, d.z])),
        }
    }

    /// The desired pose `T_world_stone`.
    pub fn t_world_stone(&self) -> Pose {
        self.pose.to_pose()
    }

    /// The placement direction, when the plan gives one.
    pub fn placement_direction(&self) -> Option<UnitVector> {
        self.placement_direction.as_ref().map(|d| UnitVector::new_normalize(d.value.into()))
    }
}

impl WallPlan {
    /// A plan of `stones` at the current version.
    pub fn new(stones: Vec<PlannedStone>) -> Self {
        WallPlan { version: At::new(super::FORMAT_VERSION), stones }
    }
}

impl Document for WallPlan {
    /// Records every problem of the plan in `c`.
    fn check(&self, c: &mut Checker<'_>) {
        check_version(c, &self.version);
        let mut seen = HashSet::new();
        for (i, s) in self.stones.iter().enumerate() {
            if !seen.insert(s.id.value.clone()) {
                c.error(&s.id, format!("stones[{i}].id"), format!("stone `{}` is planned twice", s.id.value));
            }
            s.pose.check(c, &format!("stones[{i}].pose"));
            if let Some(d) = &s.placement_direction {
                check_direction(c, d, &format!("stones[{i}].placement_direction"));
            }
        }
    }
}
