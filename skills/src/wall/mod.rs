//! The wall build: the scene model the tree's nodes share ([`model`]) and the simulator's
//! ground truth for evaluation ([`truth`]).

pub mod model;
pub mod truth;
