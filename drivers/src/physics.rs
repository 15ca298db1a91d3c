//! Rapier shapes and worlds, built in one place for everyone: the simulator's stones and the
//! planners' settling use the same colliders, so a pose that settles for the planner settles
//! in the simulator.
//!
//! A stone's collider is a compound of convex parts from V-HACD over its mesh (concave stones
//! rest and are gripped on their real faces, not on their hull), with the stone's true mass;
//! decompositions are cached by mesh hash because V-HACD costs a large fraction of a second.
//! Worlds are z-up.

use crate::format::scenario::Terrain;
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
    let body = RigidBodyBuilder::fixed().translation(to_glam_point(&crate::geometry::Point::new(0.0, 0.0, z)));
    (body, ColliderBuilder::new(SharedShape::halfspace(Vector::Z)).friction(STONE_FRICTION))
}

/// The ground of a scenario as a fixed body and its collider: a plane, or a height field as
/// a triangle mesh (two triangles per grid cell, facing up, internal edges fixed so that
/// stones slide over them smoothly). Not parry's `HeightField`: exactly vertical rays pass
/// through it (dimforge/rapier#165), and the planners cast those.
pub fn ground(terrain: &Terrain) -> Result<(RigidBodyBuilder, ColliderBuilder), String> {
    let (origin, spacing, heights) = match terrain {
        Terrain::Flat { height } => return Ok(flat_ground(*height)),
        Terrain::Heightfield { origin, spacing, heights } => (origin, spacing.value, &heights.value),
    };
    let (rows, cols) = (heights.len(), heights.first().map_or(0, Vec::len));
    if rows < 2 || cols < 2 || heights.iter().any(|r| r.len() != cols) {
        return Err(format!("a height field needs at least 2 × 2 samples in equal rows (got {rows} rows)"));
    }
    if !(spacing.is_finite() && spacing > 0.0) || heights.iter().flatten().any(|h| !h.is_finite()) {
        return Err("a height field needs a positive spacing and finite heights".into());
    }
    let mut vertices = Vec::with_capacity(rows * cols);
    for (i, row) in heights.iter().enumerate() {
        for (j, h) in row.iter().enumerate() {
            let p = crate::geometry::Point::new(origin[0] + j as f64 * spacing, origin[1] + i as f64 * spacing, *h);
            vertices.push(to_glam_point(&p));
        }
    }
    let at = |i: usize, j: usize| (i * cols + j) as u32;
    let mut triangles = Vec::with_capacity(2 * (rows - 1) * (cols - 1));
    for i in 0..rows - 1 {
        for j in 0..cols - 1 {
            // Counter-clockwise seen from above: normals up.
            triangles.push([at(i, j), at(i, j + 1), at(i + 1, j + 1)]);
            triangles.push([at(i, j), at(i + 1, j + 1), at(i + 1, j)]);
        }
    }
    let collider = ColliderBuilder::trimesh_with_flags(vertices, triangles, TriMeshFlags::FIX_INTERNAL_EDGES)
        .map_err(|e| format!("height field: {e}"))?;
    Ok((RigidBodyBuilder::fixed(), collider.friction(STONE_FRICTION)))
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
    fn a_height_field_lies_where_the_scenario_puts_it() {
        // A slope h = 0.1 x + 0.05 y over x in [2, 6], y in [-1, 3], sampled every 0.5 m.
        let (ox, oy, s) = (2.0, -1.0, 0.5);
        let heights: Vec<Vec<f64>> =
            (0..9).map(|i| (0..9).map(|j| 0.1 * (ox + j as f64 * s) + 0.05 * (oy + i as f64 * s)).collect()).collect();
        let terrain = Terrain::Heightfield {
            origin: [ox, oy],
            spacing: crate::format::At::new(s),
            heights: crate::format::At::new(heights),
        };
        let mut w = world(1.0 / 240.0, 4);
        let (b, c) = ground(&terrain).unwrap();
        let g = w.insert_body(b);
        w.insert_collider(c, Some(g));
        w.step();
        for (x, y) in [(2.1, -0.9), (5.9, 2.9), (3.3, 1.7), (4.0, 0.0)] {
            let ray = Ray::new(Vector::new(x as f32, y as f32, 5.0), Vector::new(0.0, 0.0, -1.0));
            let (_, d) = w.cast_ray(&ray, 10.0, true, QueryFilter::default()).expect("hit the ground");
            let z = 5.0 - d as f64;
            assert!((z - (0.1 * x + 0.05 * y)).abs() < 1e-4, "({x}, {y}): {z}");
        }
        // Outside the grid there is no ground.
        let ray = Ray::new(Vector::new(7.0, 0.0, 5.0), Vector::new(0.0, 0.0, -1.0));
        assert!(w.cast_ray(&ray, 10.0, true, QueryFilter::default()).is_none());
        let bad = Terrain::Heightfield {
            origin: [0.0, 0.0],
            spacing: crate::format::At::new(1.0),
            heights: crate::format::At::new(vec![vec![0.0, 1.0]]),
        };
        assert!(ground(&bad).is_err());
    }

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
