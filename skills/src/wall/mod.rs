//! The wall build: the default scenario ([`scenario`]) and the wall planner ([`planner`]);
//! the scene model the tree's nodes share ([`model`]); the site whose methods are the skills'
//! work ([`site`]); the tally of what happened ([`tally`]); the run itself ([`run`]) and its
//! report ([`report`]); the simulator's ground truth, for evaluation only ([`truth`]).

pub mod model;
pub mod planner;
pub mod report;
pub mod run;
pub mod scenario;
pub mod site;
pub mod tally;
pub mod truth;
