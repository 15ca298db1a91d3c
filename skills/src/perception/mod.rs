//! Perception: point-cloud processing, a kd-tree index and registration by ICP — pure
//! functions over the shared model ([`cairn_drivers::cloud::PointCloud`], poses), tested
//! without any tree, driver or network.
//!
//! The index ([`index`]), cloud processing ([`cloud`]), scan accumulation with
//! self-filtering ([`accumulate`]), point-to-plane ICP with a robust kernel ([`icp`]) and
//! GICP ([`gicp`]), segmentation ([`segment`]), global alignment ([`localize`]),
//! identification ([`identify`]) and in-hand refinement ([`in_hand`]). Speed and the
//! Open3D / small_gicp comparison: `skills/benches/perception.rs`, `scripts/bench-baselines`.

pub mod accumulate;
pub mod cloud;
pub mod gicp;
pub mod icp;
pub mod identify;
pub mod in_hand;
pub mod index;
pub mod localize;
pub mod segment;

/// The indices of `points` in Morton (Z-curve) order over a 2¹⁰-cell grid on their bounding
/// box, so that consecutive queries touch the same kd-tree leaves and stay in cache (about
/// a quarter off a 100k-point neighbour search). Points must be finite.
pub(crate) fn morton_order(points: &[cairn_drivers::geometry::Point]) -> Vec<usize> {
    let Some(first) = points.first() else { return Vec::new() };
    let (lo, hi) =
        points.iter().fold((first.coords, first.coords), |(lo, hi), p| (lo.inf(&p.coords), hi.sup(&p.coords)));
    let scale = 1023.0 / (hi - lo).max().max(1e-12);
    let spread = |x: f64| {
        // Interleave the 10 bits of a cell index with two zero bits each.
        let mut v = (x * scale).clamp(0.0, 1023.0) as u64;
        v = (v | (v << 16)) & 0x0300_00FF;
        v = (v | (v << 8)) & 0x0300_F00F;
        v = (v | (v << 4)) & 0x030C_30C3;
        (v | (v << 2)) & 0x0924_9249
    };
    let mut keyed: Vec<(u64, usize)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let d = p.coords - lo;
            (spread(d.x) | spread(d.y) << 1 | spread(d.z) << 2, i)
        })
        .collect();
    keyed.sort_unstable_by_key(|k| k.0);
    keyed.into_iter().map(|k| k.1).collect()
}

/// The unit eigenvector of the smallest eigenvalue of a symmetric 3×3 matrix, in closed form
/// (trigonometric eigenvalues, then the largest cross product of two rows of `A − λI`).
pub(crate) fn smallest_eigenvector(a: &nalgebra::Matrix3<f64>) -> cairn_drivers::geometry::Vector {
    use cairn_drivers::geometry::Vector;
    let p1 = a[(0, 1)].powi(2) + a[(0, 2)].powi(2) + a[(1, 2)].powi(2);
    let q = a.trace() / 3.0;
    let p2 = (a[(0, 0)] - q).powi(2) + (a[(1, 1)] - q).powi(2) + (a[(2, 2)] - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    if !(p > 1e-300) {
        return Vector::z(); // a multiple of the identity: every direction is an eigenvector
    }
    let b = (a - nalgebra::Matrix3::identity() * q) / p;
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    // Eigenvalues q + 2p cos(phi + 2πk/3); the smallest is k = 1.
    let lambda = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    let m = a - nalgebra::Matrix3::identity() * lambda;
    let (r0, r1, r2) = (m.row(0).transpose(), m.row(1).transpose(), m.row(2).transpose());
    let candidates = [r0.cross(&r1), r0.cross(&r2), r1.cross(&r2)];
    let best =
        candidates.iter().max_by(|x, y| x.norm_squared().total_cmp(&y.norm_squared())).copied().unwrap_or(Vector::z());
    best.try_normalize(1e-300).unwrap_or(Vector::z())
}

/// Why a perception function could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PerceptionError {
    /// The cloud has no points (or too few for the operation).
    #[error("the {what} cloud has {got} points; at least {need} are needed")]
    TooFewPoints {
        /// Which input.
        what: &'static str,
        /// How many it has.
        got: usize,
        /// How many are needed.
        need: usize,
    },
    /// A coordinate or parameter is NaN or infinite, or a parameter is out of range.
    #[error("invalid input: {0}")]
    Invalid(String),
    /// The operation needs normals the cloud does not carry.
    #[error("the {0} cloud has no normals")]
    NoNormals(&'static str),
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Rotation3, Vector3};

    #[test]
    fn closed_form_eigenvector_matches_nalgebra() {
        for k in 0..200 {
            let f = k as f64;
            let r = Rotation3::from_euler_angles(f * 0.37, f * 0.11, f * 0.73);
            let d = Matrix3::from_diagonal(&Vector3::new(
                3.0 + f.sin(),
                1.0 + 0.5 * f.cos(),
                0.01 * (1.0 + (f * 0.3).sin().abs()),
            ));
            let a = r.matrix() * d * r.matrix().transpose();
            let n = smallest_eigenvector(&a);
            let want = r.matrix().column(2).into_owned();
            assert!((n.dot(&want).abs() - 1.0).abs() < 1e-8, "{k}: {n} vs {want}");
        }
        assert_eq!(smallest_eigenvector(&Matrix3::identity()).norm(), 1.0);
    }

    #[test]
    fn morton_order_is_a_permutation_that_keeps_neighbours_close() {
        use cairn_drivers::geometry::Point;
        let pts: Vec<Point> =
            (0..4096).map(|i| Point::new((i % 16) as f64, ((i / 16) % 16) as f64, (i / 256) as f64)).rev().collect();
        let order = morton_order(&pts);
        let mut seen = order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..4096).collect::<Vec<_>>());
        // On a Z-curve over a full grid, eight consecutive cells form a 2×2×2 block.
        for block in order.chunks(8) {
            let (lo, hi) = block.iter().fold((f64::MAX, f64::MIN), |(lo, hi), &i| (lo.min(pts[i].x), hi.max(pts[i].x)));
            assert_eq!(hi - lo, 1.0);
        }
        assert!(morton_order(&[]).is_empty());
    }
}
