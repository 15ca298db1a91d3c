//! Perception: point-cloud processing, a kd-tree index and registration by ICP — pure
//! functions over the shared model ([`cairn_drivers::cloud::PointCloud`], poses), tested
//! without any tree, driver or network.
//!
//! Started here (the perception issue is not finished): the index ([`index`]), cloud
//! processing ([`cloud`]) and point-to-plane ICP with a robust kernel ([`icp`]). Still to come:
//! GICP, scan accumulation with self-filtering, segmentation, global alignment,
//! identification and in-hand refinement.

pub mod cloud;
pub mod icp;
pub mod index;

/// Why a perception function could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PerceptionError {
    /// The cloud has no points (or too few for the operation).
    #[error("the {what} cloud has {got} points; at least {need} are needed")]
    TooFewPoints {
        /// Which input.
        what: &'static str,
        /// How many it has.
        got: usize,
        /// How many are needed.
        need: usize,
    },
    /// A coordinate or parameter is NaN or infinite, or a parameter is out of range.
    #[error("invalid input: {0}")]
    Invalid(String),
    /// The operation needs normals the cloud does not carry.
    #[error("the {0} cloud has no normals")]
    NoNormals(&'static str),
}
