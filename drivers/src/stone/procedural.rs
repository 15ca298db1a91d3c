//! Procedural boulders: seeded, deterministic, irregular and not convex.
//!
//! A subdivided icosahedron is pushed in and out radially: a randomly oriented ellipsoid,
//! broad bumps and dents, and a few cleavage planes that cut flat faces, as split granite has.
//! Every ray from the centre meets the surface once, so the mesh stays closed and manifold.
//! The shape is then scaled to a mass drawn from a log-normal (median 950 kg, truncated to
//! the paper's 445–2425 kg band; mean about 1 t), so masses are in the band by construction.

use super::{GRANITE_DENSITY, Stone, StoneId};
use crate::geometry::{Point, Rotation, UnitVector, Vector};
use crate::mesh::mass::signed_volume;
use crate::mesh::{MeshError, TriMesh};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;

/// Knobs of the generator; the defaults give the paper's boulders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoulderParams {
    /// Density, kg/m³.
    pub density: f64,
    /// Median mass, kg.
    pub median_mass: f64,
    /// Standard deviation of ln(mass).
    pub log_mass_sigma: f64,
    /// Smallest and largest mass, kg.
    pub mass_range: (f64, f64),
    /// Icosphere subdivisions (3: 642 vertices, 1280 triangles).
    pub subdivisions: u32,
}

impl Default for BoulderParams {
    fn default() -> Self {
        BoulderParams {
            density: GRANITE_DENSITY,
            median_mass: 950.0,
            log_mass_sigma: 0.33,
            mass_range: (445.0, 2425.0),
            subdivisions: 3,
        }
    }
}

/// A boulder for `seed`, its mass drawn from the parameters' distribution.
pub fn boulder(id: StoneId, seed: u64, params: &BoulderParams) -> Result<Stone, MeshError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mass = draw_mass(&mut rng, params);
    boulder_shape(id, &mut rng, mass, params)
}

/// A boulder for `seed` with a given mass (kg).
pub fn boulder_with_mass(id: StoneId, seed: u64, mass: f64, params: &BoulderParams) -> Result<Stone, MeshError> {
    if !(mass > 0.0 && mass.is_finite()) {
        return Err(MeshError::Invalid(format!("boulder mass {mass} kg must be positive")));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let _ = draw_mass(&mut rng, params); // keep the shape stream the same as `boulder`'s
    boulder_shape(id, &mut rng, mass, params)
}

fn draw_mass(rng: &mut ChaCha8Rng, p: &BoulderParams) -> f64 {
    let (lo, hi) = p.mass_range;
    for _ in 0..64 {
        // Box–Muller.
        let u1: f64 = rng.random::<f64>().max(1e-300);
        let u2: f64 = rng.random();
        let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        let m = p.median_mass * (p.log_mass_sigma * z).exp();
        if (lo..=hi).contains(&m) {
            return m;
        }
    }
    p.median_mass.clamp(lo, hi)
}

fn boulder_shape(id: StoneId, rng: &mut ChaCha8Rng, mass: f64, p: &BoulderParams) -> Result<Stone, MeshError> {
    let (dirs, triangles) = icosphere(p.subdivisions.min(6));
    // Ellipsoid, randomly oriented.
    let axes = Vector::new(1.0, rng.random_range(0.65..0.95), rng.random_range(0.45..0.8));
    let orient = Rotation::from_axis_angle(
        &UnitVector::new_normalize(crate::geometry::random_unit_vector(rng)),
        rng.random_range(0.0..std::f64::consts::TAU),
    );
    let ellipsoid = |u: &Vector| {
        let l = orient.inverse() * u;
        1.0 / ((l.x / axes.x).powi(2) + (l.y / axes.y).powi(2) + (l.z / axes.z).powi(2)).sqrt()
    };
    // Bumps and dents: (direction, amplitude, angular width). At least three real dents.
    let mut bumps: Vec<(Vector, f64, f64)> = Vec::new();
    for k in 0..10 {
        let amp = if k < 3 { rng.random_range(-0.2..-0.1) } else { rng.random_range(-0.08..0.10) };
        bumps.push((crate::geometry::random_unit_vector(rng), amp, rng.random_range(0.35..0.8)));
    }
    for _ in 0..24 {
        bumps.push((
            crate::geometry::random_unit_vector(rng),
            rng.random_range(-0.025..0.025),
            rng.random_range(0.12..0.25),
        ));
    }
    // Cleavage planes: unit normal and offset as a fraction of the ellipsoid radius there.
    let n_planes = rng.random_range(3..7);
    let planes: Vec<(Vector, f64)> = (0..n_planes)
        .map(|_| {
            let n = crate::geometry::random_unit_vector(rng);
            (n, rng.random_range(0.72..0.92) * ellipsoid(&n))
        })
        .collect();
    let vertices: Vec<Point> = dirs
        .iter()
        .map(|u| {
            // Bumps first, then the cleavage planes cut flat faces, then the dents and the
            // fine roughness, so that the cuts cannot erase the concavities.
            let shape = |u: &Vector, negative: bool| {
                let mut f = 1.0;
                for (d, amp, w) in &bumps {
                    if (*amp < 0.0) == negative {
                        let ang = u.dot(d).clamp(-1.0, 1.0).acos();
                        f += amp * (-(ang / w).powi(2)).exp();
                    }
                }
                f
            };
            let mut r = ellipsoid(u) * shape(u, false);
            for (n, h) in &planes {
                let c = u.dot(n);
                if c > 1e-6 {
                    r = r.min(h / c);
                }
            }
            r *= shape(u, true).max(0.3);
            Point::from(u * r)
        })
        .collect();
    let mesh = TriMesh::new(vertices, triangles)?;
    let volume = signed_volume(&mesh);
    if !(volume > 0.0) {
        return Err(MeshError::Rejected("generated boulder has no volume".into()));
    }
    let scale = (mass / p.density / volume).cbrt();
    let (stone, _) = Stone::from_mesh(id, mesh.scaled(scale), p.density)?;
    Ok(stone)
}

/// Unit directions of a subdivided icosahedron and its outward triangles.
fn icosphere(subdivisions: u32) -> (Vec<Vector>, Vec<[u32; 3]>) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<Vector> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vector::new(x, y, z).normalize())
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut midpoint = |a: u32, b: u32, v: &mut Vec<Vector>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push((v[a as usize] + v[b as usize]).normalize());
                (v.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(f.len() * 4);
        for [a, b, c] in f {
            let ab = midpoint(a, b, &mut v);
            let bc = midpoint(b, c, &mut v);
            let ca = midpoint(c, a, &mut v);
            next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = next;
    }
    (v, f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::mass::MassMethod;
    use crate::mesh::repair::topology;

    fn id() -> StoneId {
        "b".parse().unwrap()
    }

    #[test]
    fn icosphere_is_closed_and_outward() {
        let (v, f) = icosphere(2);
        let m = TriMesh::new(v.into_iter().map(Point::from).collect(), f).unwrap();
        assert!(topology(&m).is_closed());
        assert!(signed_volume(&m) > 4.0);
    }

    #[test]
    fn boulders_are_deterministic_closed_and_not_convex() {
        for seed in 0..12 {
            let a = boulder(id(), seed, &BoulderParams::default()).unwrap();
            let b = boulder(id(), seed, &BoulderParams::default()).unwrap();
            assert_eq!(a, b);
            assert!(topology(a.mesh()).is_closed());
            assert_eq!(a.mass_properties().method, MassMethod::Exact);
            let depth = concavity_depth(a.mesh());
            assert!(depth > 0.01, "seed {seed}: deepest concavity {depth} m");
        }
        assert_ne!(
            boulder(id(), 1, &BoulderParams::default()).unwrap(),
            boulder(id(), 2, &BoulderParams::default()).unwrap()
        );
    }

    /// How far the deepest vertex lies inside the convex hull's surface, m.
    fn concavity_depth(m: &TriMesh) -> f64 {
        use crate::geometry::convert::{from_glam_point, to_glam_points};
        let (hv, ht) = parry3d::transformation::convex_hull(&to_glam_points(m.vertices()));
        let hull = TriMesh::new(hv.into_iter().map(from_glam_point).collect(), ht).unwrap();
        let planes: Vec<(Vector, f64)> = (0..hull.triangles().len())
            .filter_map(|i| {
                let n = hull.scaled_normal(i).try_normalize(1e-12)?;
                Some((n, n.dot(&hull.corners(i)[0].coords)))
            })
            .collect();
        m.vertices()
            .iter()
            .map(|p| planes.iter().map(|(n, d)| d - n.dot(&p.coords)).fold(f64::INFINITY, f64::min))
            .fold(0.0, f64::max)
    }

    #[test]
    fn a_given_mass_is_met_exactly() {
        let s = boulder_with_mass(id(), 5, 1234.0, &BoulderParams::default()).unwrap();
        assert!((s.mass() - 1234.0).abs() < 1e-6);
        assert!(boulder_with_mass(id(), 5, -1.0, &BoulderParams::default()).is_err());
    }
}
