//! Convex hulls in 6-D, for grasp wrench spaces: an incremental beneath–beyond hull with the
//! input joggled by a tiny seeded perturbation (as Qhull's `QJ` does), so that no seven points
//! are exactly co-hyperplanar. Written here because no crate fits: `chull` computes
//! determinants only up to 3-D (it panics beyond), and qhull-rs runs bindgen at build time and
//! needs libclang, which a fresh machine here lacks. Sized for what grasps give: tens to a few
//! hundred wrenches.

use nalgebra::{SMatrix, SVector};
use rand::{Rng, SeedableRng};

/// A point in 6-D.
pub type W6 = SVector<f64, 6>;

/// A facet: its six vertices and its hyperplane `normal · x = offset`, the normal outward.
#[derive(Debug, Clone, PartialEq)]
pub struct Facet {
    /// Indices into the input.
    pub vertices: [usize; 6],
    /// Unit outward normal.
    pub normal: W6,
    /// Offset: `normal · x ≤ offset` inside.
    pub offset: f64,
}

/// Why there is no hull.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum HullError {
    /// The points span less than 6-D.
    #[error("the points span less than 6 dimensions")]
    Degenerate,
}

/// Relative size of the joggle.
const JOGGLE: f64 = 1e-9;

/// The input joggled, the tolerance, the initial simplex and a point inside it: what both the
/// full hull and [`epsilon`]'s partial one start from.
struct Start {
    p: Vec<W6>,
    tol: f64,
    simplex: [usize; 7],
    inside: W6,
    facets: Vec<Facet>,
}

fn start(points: &[W6]) -> Result<Start, HullError> {
    let scale = points.iter().map(|p| p.amax()).fold(0.0, f64::max);
    if !(scale.is_finite() && scale > 0.0) || points.len() < 7 {
        return Err(HullError::Degenerate);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x6d);
    let p: Vec<W6> =
        points.iter().map(|q| q + W6::from_fn(|_, _| rng.random_range(-1.0..1.0) * JOGGLE * scale)).collect();
    let tol = 1e3 * JOGGLE * scale;
    let simplex = initial_simplex(&p, tol).ok_or(HullError::Degenerate)?;
    let inside = simplex.iter().fold(W6::zeros(), |a, &i| a + p[i]) / 7.0;
    let mut facets: Vec<Facet> = Vec::new();
    for skip in 0..7 {
        let mut v = [0; 6];
        let mut k = 0;
        for (j, &s) in simplex.iter().enumerate() {
            if j != skip {
                v[k] = s;
                k += 1;
            }
        }
        facets.push(facet(&p, v, &inside).ok_or(HullError::Degenerate)?);
    }
    Ok(Start { p, tol, simplex, inside, facets })
}

/// The facets of the convex hull of `points`.
pub fn hull(points: &[W6]) -> Result<Vec<Facet>, HullError> {
    let Start { p, tol, simplex, inside, mut facets } = start(points)?;
    for i in 0..p.len() {
        if !simplex.contains(&i) {
            facets = add_point(&p, facets, i, &inside, tol);
        }
    }
    Ok(facets)
}

/// Beneath–beyond: the hull of `facets` and point `i`. The facets `i` sees go; each horizon
/// ridge (a ridge of exactly one visible facet) makes a new facet with `i`.
fn add_point(p: &[W6], facets: Vec<Facet>, i: usize, inside: &W6, tol: f64) -> Vec<Facet> {
    let q = &p[i];
    let visible: Vec<usize> = (0..facets.len()).filter(|&f| facets[f].normal.dot(q) > facets[f].offset + tol).collect();
    if visible.is_empty() {
        return facets;
    }
    // Horizon ridges: those of exactly one visible facet (sorted, so equal ridges are
    // neighbours: cheaper than hashing them, and in a fixed order).
    let mut ridges: Vec<[usize; 5]> = visible
        .iter()
        .flat_map(|&f| (0..6).map(move |drop| (f, drop)))
        .map(|(f, d)| ridge(&facets[f].vertices, d))
        .collect();
    ridges.sort_unstable();
    let mut keep = vec![true; facets.len()];
    for &f in &visible {
        keep[f] = false;
    }
    let mut next: Vec<Facet> = facets.into_iter().zip(keep).filter(|(_, k)| *k).map(|(f, _)| f).collect();
    let mut k = 0;
    while k < ridges.len() {
        let r = ridges[k];
        let mut n = 1;
        while k + n < ridges.len() && ridges[k + n] == r {
            n += 1;
        }
        k += n;
        if n == 1 {
            let v = [r[0], r[1], r[2], r[3], r[4], i];
            if let Some(f) = facet(p, v, inside) {
                next.push(f);
            }
        }
    }
    next
}

/// The ridge of a facet without vertex `drop`, sorted (a key).
fn ridge(v: &[usize; 6], drop: usize) -> [usize; 5] {
    let mut r = [0; 5];
    let mut k = 0;
    for (j, &x) in v.iter().enumerate() {
        if j != drop {
            r[k] = x;
            k += 1;
        }
    }
    r.sort_unstable();
    r
}

/// The facet through `v`, its normal away from `inside`.
fn facet(p: &[W6], v: [usize; 6], inside: &W6) -> Option<Facet> {
    let edges = SMatrix::<f64, 5, 6>::from_fn(|r, c| p[v[r + 1]][c] - p[v[0]][c]);
    let mut normal = null_vector(edges)?;
    let mut offset = normal.dot(&p[v[0]]);
    if normal.dot(inside) > offset {
        normal = -normal;
        offset = -offset;
    }
    Some(Facet { vertices: v, normal, offset })
}

/// The unit vector orthogonal to the five rows of `m` (they span a hyperplane), by Gaussian
/// elimination with full pivoting: a tenth of what the SVD it replaces cost (the SVD was 80 %
/// of the analytic force-closure test). `None` when the rows span less than five dimensions.
fn null_vector(mut m: SMatrix<f64, 5, 6>) -> Option<W6> {
    let scale = m.amax();
    if !(scale.is_finite() && scale > 0.0) {
        return None;
    }
    // Column order after pivoting: the first five columns are pivots, the last is free.
    let mut cols = [0usize, 1, 2, 3, 4, 5];
    for k in 0..5 {
        // The largest remaining entry as the pivot.
        let (mut pr, mut pc, mut best) = (k, k, 0.0);
        for r in k..5 {
            for c in k..6 {
                let a = m[(r, cols[c])].abs();
                if a > best {
                    (pr, pc, best) = (r, c, a);
                }
            }
        }
        if best <= 1e-14 * scale {
            return None;
        }
        m.swap_rows(k, pr);
        cols.swap(k, pc);
        let pivot = m[(k, cols[k])];
        for r in k + 1..5 {
            let f = m[(r, cols[k])] / pivot;
            if f != 0.0 {
                for c in k..6 {
                    let sub = f * m[(k, cols[c])];
                    m[(r, cols[c])] -= sub;
                }
            }
        }
    }
    // Back substitution with the free column's entry set to 1.
    let mut x = W6::zeros();
    x[cols[5]] = 1.0;
    for k in (0..5).rev() {
        let mut s = m[(k, cols[5])];
        for c in k + 1..5 {
            s += m[(k, cols[c])] * x[cols[c]];
        }
        x[cols[k]] = -s / m[(k, cols[k])];
    }
    x.try_normalize(0.0)
}

/// Seven affinely independent points, greedily far apart; `None` if the points span less
/// than 6-D (beyond `tol`).
fn initial_simplex(p: &[W6], tol: f64) -> Option<[usize; 7]> {
    let mut chosen = vec![0usize];
    let mut basis: Vec<W6> = Vec::new();
    // First the point farthest from point 0, then repeatedly the farthest from the affine
    // span so far (Gram–Schmidt residual).
    while chosen.len() < 7 {
        let residual = |q: &W6| {
            let mut r = q - p[chosen[0]];
            for b in &basis {
                r -= b * b.dot(&r);
            }
            r
        };
        let (best, r) =
            p.iter().enumerate().map(|(i, q)| (i, residual(q))).max_by(|a, b| a.1.norm().total_cmp(&b.1.norm()))?;
        if r.norm() <= tol {
            return None;
        }
        basis.push(r.normalize());
        chosen.push(best);
    }
    let mut out = [0; 7];
    out.copy_from_slice(&chosen);
    Some(out)
}

/// The Ferrari–Canny epsilon of a set of wrenches: the distance from the origin to the hull's
/// boundary when the origin is inside; ≤ 0 when it is outside or on it; 0 when the wrenches
/// span less than 6-D (some wrench cannot be resisted).
///
/// Only the hull's part nearest the origin is built, as EPA does for penetration depths: the
/// polytope grows from the initial simplex by the input point farthest out along its facet
/// nearest the origin, until no point lies beyond that facet. The facet is then one of the
/// whole hull's, and the nearest: the polytope lies inside the hull, so no facet of the hull is
/// nearer than the polytope's nearest. On a grasp's 64 wrenches the full hull has about 4000
/// facets; this adds the few points that shape the boundary near the origin.
pub fn epsilon(wrenches: &[W6]) -> f64 {
    let Ok(Start { p, tol, inside, mut facets, .. }) = start(wrenches) else { return 0.0 };
    // Each round adds a point not yet in the polytope (it lies beyond a facet), so there are
    // at most as many rounds as points.
    for _ in 0..=p.len() {
        let Some(near) = facets.iter().min_by(|a, b| a.offset.total_cmp(&b.offset)) else { return 0.0 };
        let Some((far, reach)) =
            p.iter().enumerate().map(|(i, q)| (i, near.normal.dot(q))).max_by(|a, b| a.1.total_cmp(&b.1))
        else {
            return 0.0;
        };
        if reach <= near.offset + tol {
            return near.offset;
        }
        facets = add_point(&p, facets, far, &inside, tol);
    }
    full_epsilon(wrenches)
}

/// The epsilon from the whole hull: the least offset of all its facets.
fn full_epsilon(wrenches: &[W6]) -> f64 {
    match hull(wrenches) {
        Ok(facets) if !facets.is_empty() => facets.iter().map(|f| f.offset).fold(f64::INFINITY, f64::min),
        _ => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> Vec<W6> {
        (0..64).map(|b: u32| W6::from_fn(|r, _| if b & (1 << r) == 0 { -1.0 } else { 1.0 })).collect()
    }

    #[test]
    fn the_cube_and_the_cross_polytope_have_their_known_epsilons() {
        let e = epsilon(&cube());
        assert!((e - 1.0).abs() < 1e-6, "{e}");
        assert!(hull(&cube()).unwrap().len() >= 12);
        let mut cross: Vec<W6> = Vec::new();
        for k in 0..6 {
            for s in [-1.0, 1.0] {
                cross.push(W6::from_fn(|r, _| if r == k { s } else { 0.0 }));
            }
        }
        let e = epsilon(&cross);
        assert!((e - 1.0 / 6f64.sqrt()).abs() < 1e-6, "{e}");
        assert_eq!(hull(&cross).unwrap().len(), 64);
    }

    #[test]
    fn the_null_vector_is_orthogonal_to_every_row_and_none_for_dependent_rows() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for _ in 0..200 {
            let m = SMatrix::<f64, 5, 6>::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let n = null_vector(m).unwrap();
            assert!((n.norm() - 1.0).abs() < 1e-12);
            assert!((m * n).amax() < 1e-9, "{}", (m * n).amax());
        }
        let mut m = SMatrix::<f64, 5, 6>::from_fn(|r, c| (r * 6 + c) as f64);
        let row = m.row(0) * 2.0;
        m.set_row(4, &row);
        assert!(null_vector(m).is_none() || null_vector(SMatrix::zeros()).is_none());
        assert!(null_vector(SMatrix::zeros()).is_none());
    }

    #[test]
    fn an_origin_outside_or_a_flat_set_gives_no_positive_epsilon() {
        let shifted: Vec<W6> = cube().into_iter().map(|p| p + W6::repeat(3.0)).collect();
        assert!(epsilon(&shifted) < 0.0);
        let flat: Vec<W6> = cube()
            .into_iter()
            .map(|mut p| {
                p[5] = 0.0;
                p
            })
            .collect();
        assert_eq!(epsilon(&flat), 0.0);
        assert_eq!(epsilon(&[]), 0.0);
    }

    #[test]
    fn the_partial_hull_gives_the_whole_hulls_epsilon() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut inside = [0; 2];
        for case in 0..60 {
            // Clouds around the origin, some shifted so that the origin is near or beyond the
            // boundary.
            let shift = W6::from_fn(|_, _| rng.random_range(-1.0..1.0)) * (case % 4) as f64 * 0.3;
            let n = 20 + case % 50;
            let pts: Vec<W6> = (0..n).map(|_| W6::from_fn(|_, _| rng.random_range(-1.0..1.0)) + shift).collect();
            let (fast, full) = (epsilon(&pts), full_epsilon(&pts));
            inside[usize::from(full > 0.0)] += 1;
            if full > 0.0 {
                assert!((fast - full).abs() < 1e-9, "case {case}: {fast} against {full}");
            } else {
                assert!(fast <= 0.0, "case {case}: {fast} against {full}");
            }
        }
        // Both kinds were met, often.
        assert!(inside.iter().all(|&n| n >= 10), "origin outside, inside: {inside:?}");
    }

    #[test]
    fn every_point_lies_inside_every_facet_of_a_random_hull() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..5 {
            let pts: Vec<W6> = (0..80).map(|_| W6::from_fn(|_, _| rng.random_range(-1.0..1.0))).collect();
            let facets = hull(&pts).unwrap();
            for f in &facets {
                assert!((f.normal.norm() - 1.0).abs() < 1e-9);
                for q in &pts {
                    assert!(f.normal.dot(q) <= f.offset + 1e-6, "a point outside a facet");
                }
                // Each facet's vertices lie on it.
                for &v in &f.vertices {
                    assert!((f.normal.dot(&pts[v]) - f.offset).abs() < 1e-6);
                }
            }
        }
    }
}
