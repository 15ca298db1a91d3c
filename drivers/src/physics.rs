//! Rapier shapes and worlds, built in one place for everyone: the simulator's stones and the
//! planners' settling use the same colliders, so a pose that settles for the planner settles
//! in the simulator.
//!
//! A stone's collider is a compound of convex parts from V-HACD over its mesh (concave stones
//! rest and are gripped on their real faces, not on their hull), with the stone's true mass;
//! decompositions are cached by mesh hash because V-HACD costs a large fraction of a second.
//! Worlds are z-up.

use crate::geometry::convert::{to_glam_point, to_glam_points};
use crate::mesh::TriMesh;
use crate::stone::Stone;
use rapier3d::prelude::*;
use std::collections::HashMap;
use std::hash::{Hash, Hasher};
use std::sync::{Mutex, OnceLock};

/// Friction of stone on stone and on the ground (dry granite and gneiss, about 0.6).
pub const STONE_FRICTION: f32 = 0.6;

/// V-HACD settings for stones: a coarser voxel grid and at most 16 parts keep a boulder's
/// decomposition around a tenth of a second while following its concavities.
fn vhacd() -> rapier3d::parry::transformation::vhacd::VHACDParameters {
    rapier3d::parry::transformation::vhacd::VHACDParameters {
        resolution: 48,
        concavity: 0.01,
        max_convex_hulls: 16,
        ..Default::default()
    }
}

fn mesh_hash(mesh: &TriMesh) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for p in mesh.vertices() {
        for c in [p.x, p.y, p.z] {
            c.to_bits().hash(&mut h);
        }
    }
    mesh.triangles().hash(&mut h);
    h.finish()
}

/// The convex decomposition of `mesh` (in its own frame), from the cache when this mesh has
/// been decomposed before in this process.
pub fn stone_shape(mesh: &TriMesh) -> SharedShape {
    static CACHE: OnceLock<Mutex<HashMap<u64, SharedShape>>> = OnceLock::new();
    let key = mesh_hash(mesh);
    let cache = CACHE.get_or_init(Default::default);
    if let Some(s) = cache.lock().ok().and_then(|c| c.get(&key).cloned()) {
        return s;
    }
    let vertices = to_glam_points(mesh.vertices());
    let shape = SharedShape::convex_decomposition_with_params(&vertices, mesh.triangles(), &vhacd());
    if let Ok(mut c) = cache.lock() {
        c.insert(key, shape.clone());
    }
    shape
}

/// The collider of a stone: its decomposition, its mass, stone friction.
pub fn stone_collider(stone: &Stone) -> ColliderBuilder {
    ColliderBuilder::new(stone_shape(stone.mesh())).mass(stone.mass() as f32).friction(STONE_FRICTION)
}

/// Flat ground at height `z`: a fixed cuboid 200 m across, 1 m thick.
pub fn flat_ground(z: f64) -> (RigidBodyBuilder, ColliderBuilder) {
    let body = RigidBodyBuilder::fixed().translation(to_glam_point(&crate::geometry::Point::new(0.0, 0.0, z - 0.5)));
    (body, ColliderBuilder::cuboid(100.0, 100.0, 0.5).friction(STONE_FRICTION))
}

/// An empty z-up world stepping `dt` seconds with `iterations` solver iterations.
pub fn world(dt: f64, iterations: usize) -> PhysicsWorld {
    let mut w = PhysicsWorld::new();
    w.gravity = Vector::new(0.0, 0.0, -9.81);
    w.integration_parameters.dt = dt as f32;
    w.integration_parameters.num_solver_iterations = iterations.max(1);
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stone::procedural::{BoulderParams, boulder};

    #[test]
    fn a_boulder_dropped_on_the_ground_comes_to_rest_on_it() {
        let stone = boulder("b".parse().unwrap(), 11, &BoulderParams::default()).unwrap();
        let t = std::time::Instant::now();
        let shape = stone_shape(stone.mesh());
        let first = t.elapsed();
        let t = std::time::Instant::now();
        let _again = stone_shape(stone.mesh());
        assert!(t.elapsed() < first / 10, "cached");
        let mut w = world(1.0 / 240.0, 4);
        let (gb, gc) = flat_ground(0.0);
        let g = w.insert_body(gb);
        w.insert_collider(gc, Some(g));
        let b = w.insert_body(RigidBodyBuilder::dynamic().translation(Vector::new(0.0, 0.0, 1.5)));
        let c =
            w.insert_collider(ColliderBuilder::new(shape).mass(stone.mass() as f32).friction(STONE_FRICTION), Some(b));
        assert!((w.colliders[c].mass() - stone.mass() as f32).abs() < 1.0);
        for _ in 0..240 * 10 {
            w.step();
        }
        let body = &w.bodies[b];
        let lowest = stone
            .mesh()
            .vertices()
            .iter()
            .map(|p| (body.position() * to_glam_point(p)).z)
            .fold(f32::INFINITY, f32::min);
        eprintln!(
            "decomposition {first:?}; rests with lowest vertex at z = {lowest:.4}, speed {}",
            body.linvel().length()
        );
        assert!(lowest.abs() < 0.02, "{lowest}");
        assert!(body.linvel().length() < 0.01);
    }
}
