//! Grasp planning (the paper's Section III), as pure functions over clouds, meshes and the
//! machine's gripper: the gripper model and its sweep ([`gripper`]), local reference frames at
//! surface samples ([`frames`]). Detection, force closure, collision at pick and ranking
//! build on these.

pub mod frames;
pub mod gripper;
