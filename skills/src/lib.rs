//! # cairn-skills: what the excavator knows how to do
//!
//! Perception (clouds, ICP, segmentation), grasp planning, reorientation, inverse kinematics
//! and motion, as pure functions over the shared model of [`cairn_drivers`], and the tree
//! nodes of [`cairn_bt`] that wrap them. Each skill arrives with its own issue; this crate
//! fixes its place in the dependency order.

pub mod excavator;
pub mod grasp;
pub mod kinematics;
pub mod motion;
pub mod nodes;
pub(crate) mod parallel;
pub mod perception;
pub mod physics;
pub mod reorient;
pub mod wall;

pub use cairn_bt as bt;
pub use cairn_drivers as drivers;
