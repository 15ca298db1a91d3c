//! Physics for the planners: where a stone comes to rest ([`settle()`]), in a rapier world built
//! from the same colliders as the simulator's (`cairn_drivers::physics`).

pub mod settle;

pub use settle::{SettleError, SettleParams, Settled, settle};
