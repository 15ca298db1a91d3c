//! What the excavator can reach: analytic inverse kinematics over the machine description
//! ([`ik`]), the forward kinematics being `cairn_drivers::machine::Kinematics`.

pub mod ik;

pub use ik::{ArmIk, Solution, Unreachable, tool_pose};
