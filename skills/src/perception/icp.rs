//! Point-to-plane ICP with a robust kernel and a shrinking correspondence distance.
//!
//! Each iteration pairs every source point (moved by the current estimate) with its nearest
//! target point, keeps pairs closer than the current correspondence distance, weights the
//! point-to-plane residuals `nᵀ(T·p − q)` by the kernel, and solves the linearised 6×6 system
//! for a small motion (rotation ω, translation v) applied on the left. The distance shrinks
//! geometrically from `start_distance` to `end_distance`, and jumps to `end_distance` as soon
//! as the estimate has settled at the current one; the loop stops when the step is below the
//! thresholds at the final distance, or after `max_iterations`.

use super::PerceptionError;
use super::index::PointIndex;
use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::Point;
use cairn_drivers::geometry::{Pose, Rotation, Vector};
use nalgebra::{Matrix3, Matrix6, Vector6};

/// Robust kernels on the point-to-plane residual (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kernel {
    /// Quadratic within `delta`, linear beyond.
    Huber(f64),
    /// Smoothly down-weighted to zero at `c`.
    Tukey(f64),
    /// Plain least squares.
    None,
}

impl Kernel {
    pub(crate) fn weight(self, r: f64) -> f64 {
        let a = r.abs();
        match self {
            Kernel::Huber(d) => {
                if a <= d {
                    1.0
                } else {
                    d / a
                }
            }
            Kernel::Tukey(c) => {
                if a >= c {
                    0.0
                } else {
                    let u = 1.0 - (a / c).powi(2);
                    u * u
                }
            }
            Kernel::None => 1.0,
        }
    }
}

/// ICP settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpParams {
    /// Most iterations.
    pub max_iterations: usize,
    /// First correspondence distance, m.
    pub start_distance: f64,
    /// Final correspondence distance, m.
    pub end_distance: f64,
    /// Factor the distance shrinks by per iteration.
    pub shrink: f64,
    /// The robust kernel.
    pub kernel: Kernel,
    /// Stop when a step moves less than this, m …
    pub translation_tolerance: f64,
    /// … and turns less than this, rad.
    pub rotation_tolerance: f64,
    /// Fewest correspondences an iteration may use.
    pub min_correspondences: usize,
    /// A source point is an inlier (for fitness and RMSE) within this distance, m.
    pub inlier_distance: f64,
}

impl Default for IcpParams {
    fn default() -> Self {
        IcpParams {
            max_iterations: 60,
            start_distance: 0.3,
            end_distance: 0.03,
            shrink: 0.8,
            kernel: Kernel::Huber(0.01),
            translation_tolerance: 1e-4,
            rotation_tolerance: 1e-4,
            min_correspondences: 12,
            inlier_distance: 0.02,
        }
    }
}

/// What ICP found.
#[derive(Debug, Clone, PartialEq)]
pub struct IcpResult {
    /// The estimate `T_target_source`.
    pub t_target_source: Pose,
    /// Share of source points within `inlier_distance` of the target after registration.
    pub fitness: f64,
    /// RMS of the point-to-plane residuals of the inliers, m.
    pub rmse: f64,
    /// Iterations run.
    pub iterations: usize,
    /// Whether the step tolerance was reached (rather than the iteration limit).
    pub converged: bool,
}

/// The normal equations of one pass: `H`, `g` and the pairs used.
type Sums = (Matrix6<f64>, Vector6<f64>, usize);

/// The Gauss–Newton loop shared by point-to-plane ICP and GICP, over the source points
/// `points`. Each iteration visits the points in Morton order (successive kd-tree queries stay
/// in the same leaves), every `coarse_stride`-th one while correspondences are loose (coarse to
/// fine), split over the cores; `add(t, R, i, d2max, sums)` adds point `i`'s pair at the estimate
/// `t` (rotation matrix `R`) when it is closer than `sqrt(d2max)`. The loop damps and solves for a
/// small motion, applies it on the left, shrinks the correspondence distance and tests
/// convergence. Returns the pose, the iterations run and whether it converged.
pub(crate) fn gauss_newton(
    points: &[Point],
    initial: &Pose,
    p: &IcpParams,
    need: usize,
    add: impl Fn(&Pose, &Matrix3<f64>, usize, f64, &mut Sums) + Sync,
) -> Result<(Pose, usize, bool), PerceptionError> {
    let order = super::morton_order(points);
    let coarse = coarse_stride(points.len(), need);
    let normal_equations = |t: &Pose, d2max: f64| -> Sums {
        let r = t.rotation.to_rotation_matrix().into_inner();
        let stride = if d2max > (COARSE_UNTIL * p.end_distance).powi(2) { coarse } else { 1 };
        crate::parallel::par_chunks(order.len(), 1024, |range| {
            let mut sums = (Matrix6::zeros(), Vector6::zeros(), 0);
            for &i in order[range].iter().step_by(stride) {
                add(t, &r, i, d2max, &mut sums);
            }
            sums
        })
        .into_iter()
        .fold((Matrix6::zeros(), Vector6::zeros(), 0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2))
    };
    if !(p.start_distance > 0.0 && p.end_distance > 0.0 && p.shrink > 0.0 && p.shrink <= 1.0) {
        return Err(PerceptionError::Invalid("ICP distances must be positive and shrink in (0, 1]".into()));
    }
    let mut t = *initial;
    let mut distance = p.start_distance.max(p.end_distance);
    for it in 0..p.max_iterations {
        let (h, g, used) = normal_equations(&t, distance * distance);
        if used < need {
            return Err(PerceptionError::TooFewPoints { what: "corresponding", got: used, need });
        }
        // Levenberg damping keeps a degenerate geometry (a plane, a cylinder) solvable.
        let damping = 1e-9 * h.trace().max(1e-12);
        let Some(step) = (h + Matrix6::identity() * damping).cholesky().map(|c| c.solve(&(-g))) else {
            return Err(PerceptionError::Invalid("the registration problem is degenerate".into()));
        };
        let omega = Vector::new(step[0], step[1], step[2]);
        let v = Vector::new(step[3], step[4], step[5]);
        t = Pose::from_parts(v.into(), Rotation::from_scaled_axis(omega)) * t;
        let at_end = distance <= p.end_distance * 1.0001;
        if at_end && v.norm() < p.translation_tolerance && omega.norm() < p.rotation_tolerance {
            return Ok((t, it + 1, true));
        }
        // Converged at this distance: go straight to the final one rather than shrink on.
        let settled = v.norm() < 10.0 * p.translation_tolerance && omega.norm() < 10.0 * p.rotation_tolerance;
        distance = if settled { p.end_distance } else { (distance * p.shrink).max(p.end_distance) };
    }
    Ok((t, p.max_iterations, false))
}

/// Fitness (share of `points` within `inlier_distance` of the target under `t`) and the RMS of
/// `residual2(target index, moved point, squared distance)` over those inliers.
pub(crate) fn score(
    points: &[Point],
    index: &PointIndex,
    t: &Pose,
    inlier_distance: f64,
    residual2: impl Fn(usize, &Point, f64) -> f64,
) -> (f64, f64) {
    let lim2 = inlier_distance * inlier_distance;
    let (mut inliers, mut sq) = (0usize, 0.0);
    for s in points {
        let q = t * s;
        let (j, d2) = index.nearest(&q);
        if d2 <= lim2 {
            inliers += 1;
            sq += residual2(j, &q, d2);
        }
    }
    let fitness = inliers as f64 / points.len().max(1) as f64;
    let rmse = if inliers > 0 { (sq / inliers as f64).sqrt() } else { f64::INFINITY };
    (fitness, rmse)
}

/// Correspondence distances above this multiple of the final one use a subsample.
const COARSE_UNTIL: f64 = 3.0;

/// The subsampling stride of the coarse iterations: 4, or less when the source is small.
fn coarse_stride(len: usize, need: usize) -> usize {
    (len / (need * 50).max(1)).clamp(1, 4)
}

/// Registers `source` to `target` (which needs normals; `index` must be built on its points),
/// starting from `initial` = an estimate of `T_target_source`.
pub fn point_to_plane(
    source: &PointCloud,
    target: &PointCloud,
    index: &PointIndex,
    initial: &Pose,
    p: &IcpParams,
) -> Result<IcpResult, PerceptionError> {
    source.validate().map_err(|e| PerceptionError::Invalid(format!("source cloud: {e}")))?;
    target.validate().map_err(|e| PerceptionError::Invalid(format!("target cloud: {e}")))?;
    let need = p.min_correspondences.max(6);
    if source.len() < need {
        return Err(PerceptionError::TooFewPoints { what: "source", got: source.len(), need });
    }
    if index.len() != target.len() || target.len() < need {
        return Err(PerceptionError::TooFewPoints { what: "target", got: target.len(), need });
    }
    let normals = target.normals.as_ref().ok_or(PerceptionError::NoNormals("target"))?;
    let (t, iterations, converged) = gauss_newton(&source.points, initial, p, need, |t, _, i, d2max, sums| {
        let q = t * source.points[i];
        let (j, d2) = index.nearest(&q);
        if d2 > d2max {
            return;
        }
        let n = normals[j];
        let r = n.dot(&(q - target.points[j]));
        let w = p.kernel.weight(r);
        if w <= 0.0 {
            return;
        }
        let c = q.coords.cross(&n);
        let jac = Vector6::new(c.x, c.y, c.z, n.x, n.y, n.z);
        sums.0 += w * jac * jac.transpose();
        sums.1 += w * r * jac;
        sums.2 += 1;
    })?;
    let (fitness, rmse) =
        score(&source.points, index, &t, p.inlier_distance, |j, q, _| normals[j].dot(&(q - target.points[j])).powi(2));
    Ok(IcpResult { t_target_source: t, fitness, rmse, iterations, converged })
}
