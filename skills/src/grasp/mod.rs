//! Grasp planning (the paper's Section III), as pure functions over clouds, meshes and the
//! machine's gripper: the gripper model and its sweep ([`gripper`]), local reference frames at
//! surface samples ([`frames`]), hypothesis detection ([`detect`]), analytic force closure on
//! the mesh ([`closure`]) over 6-D wrench hulls ([`hull`]), the planning cloud and placement
//! direction ([`scene`]), ranking ([`rank`]), and the whole pipeline with collision at the
//! pick pose ([`plan`]). The learned classifier (ONNX) is still to come (issue 6).

pub mod case;
pub mod closure;
pub mod detect;
pub mod frames;
pub mod gripper;
pub mod hull;
pub mod plan;
pub mod rank;
pub mod scene;
