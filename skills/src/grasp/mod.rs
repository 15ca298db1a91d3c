//! Grasp planning (the paper's Section III), as pure functions over clouds, meshes and the
//! machine's gripper: the gripper model and its sweep ([`gripper`]), local reference frames at
//! surface samples ([`frames`]), hypothesis detection ([`detect`]) and centring between the jaws ([`centre`]), analytic force closure on
//! the mesh ([`closure`]) over 6-D wrench hulls ([`hull`]), the planning cloud and placement
//! direction ([`scene`]), ranking ([`rank`]), and the whole pipeline with the way into the
//! slot and collision at the pick pose ([`plan`]); the learned force-closure classifier: the analytic
//! test's contacts read off the cloud ([`touch`]) and, for a model that takes them, grasp images ([`image`]), its ONNX Runtime inference ([`learned`]) and its training data ([`dataset`]).

pub mod case;
pub mod cells;
pub mod centre;
pub mod closure;
pub mod dataset;
pub mod detect;
pub mod frames;
pub mod gripper;
pub mod hull;
pub mod image;
pub mod learned;
pub mod plan;
pub mod rank;
pub mod scene;
pub mod touch;

/// Fixtures shared by the grasp tests.
#[cfg(test)]
pub(crate) mod fixtures {
    use cairn_drivers::geometry::Point;
    use cairn_drivers::mesh::box_mesh;
    use cairn_drivers::stone::Stone;

    /// A box-shaped stone of edge lengths `size`.
    pub fn block(id: &str, size: [f64; 3]) -> Stone {
        Stone::from_mesh(id.parse().unwrap(), box_mesh(size), 2700.0).unwrap().0
    }

    /// Ground points every 5 cm over 6 m × 6 m around the origin at height `z`.
    pub fn ground(z: f64) -> Vec<Point> {
        (0..121)
            .flat_map(|i| (0..121).map(move |k| Point::new(-3.0 + i as f64 * 0.05, -3.0 + k as f64 * 0.05, z)))
            .collect()
    }
}
