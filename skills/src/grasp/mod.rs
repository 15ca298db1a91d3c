//! Grasp planning (the paper's Section III), as pure functions over clouds, meshes and the
//! machine's gripper: the gripper model and its sweep ([`gripper`]), local reference frames at
//! surface samples ([`frames`]), hypothesis detection ([`detect`]). Force closure, collision
//! at pick, ranking and the planning cloud are still to come (issue 6).

pub mod detect;
pub mod frames;
pub mod gripper;
