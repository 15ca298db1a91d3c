//! Grasp planning (the paper's Section III), as pure functions over clouds, meshes and the
//! machine's gripper: the gripper model and its sweep ([`gripper`]), local reference frames at
//! surface samples ([`frames`]), hypothesis detection ([`detect`]), analytic force closure on
//! the mesh ([`closure`]) over 6-D wrench hulls ([`hull`]). Collision at pick, ranking, the
//! planning cloud and the learned classifier are still to come (issue 6).

pub mod closure;
pub mod detect;
pub mod frames;
pub mod gripper;
pub mod hull;
