//! Generalized ICP (Segal, Haehnel, Thrun 2009), plane-to-plane: every point carries a
//! covariance that is flat along its surface, `C = I − (1 − ε) n nᵀ`, and each pair's residual
//! `d = T·p − q` is weighted by `(C_q + R C_p Rᵀ)⁻¹`. The surface normals come from the mesh for
//! a model and from [`cloud_covariances`] (PCA of neighbours) for a scan. The iteration, the
//! distance schedule, the kernel and the result are those of [`super::icp`].

use super::PerceptionError;
use super::icp::{IcpParams, IcpResult};
use super::index::PointIndex;
use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::{Pose, Vector};
use nalgebra::{Matrix3, Matrix6, Vector6};

/// Thickness of a surface covariance relative to its extent along the surface.
pub const EPSILON: f64 = 1e-3;

/// The plane-like covariance of a point with unit normal `n`.
pub fn surface_covariance(n: &Vector) -> Matrix3<f64> {
    Matrix3::identity() - (1.0 - EPSILON) * n * n.transpose()
}

/// Covariances of a cloud's points: from its normals when it has them, else from the PCA of
/// each point's `k` nearest neighbours.
pub fn cloud_covariances(c: &PointCloud, k: usize) -> Result<Vec<Matrix3<f64>>, PerceptionError> {
    let with_normals;
    let normals = match &c.normals {
        Some(n) => n,
        None => {
            with_normals = super::cloud::estimate_normals(c, k, super::cloud::Orientation::Outward)?;
            with_normals.normals.as_ref().ok_or(PerceptionError::NoNormals("estimated"))?
        }
    };
    Ok(normals.iter().map(surface_covariance).collect())
}

fn skew(v: &Vector) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Registers `source` (covariances `source_cov`) to `target` (covariances `target_cov`, `index`
/// built on its points) from `initial` ≈ `T_target_source`.
#[allow(clippy::too_many_arguments)]
pub fn gicp(
    source: &PointCloud,
    source_cov: &[Matrix3<f64>],
    target: &PointCloud,
    target_cov: &[Matrix3<f64>],
    index: &PointIndex,
    initial: &Pose,
    p: &IcpParams,
) -> Result<IcpResult, PerceptionError> {
    source.validate().map_err(|e| PerceptionError::Invalid(format!("source cloud: {e}")))?;
    target.validate().map_err(|e| PerceptionError::Invalid(format!("target cloud: {e}")))?;
    let need = p.min_correspondences.max(6);
    if source.len() < need || source_cov.len() != source.len() {
        return Err(PerceptionError::TooFewPoints { what: "source", got: source.len().min(source_cov.len()), need });
    }
    if target.len() < need || target_cov.len() != target.len() || index.len() != target.len() {
        return Err(PerceptionError::TooFewPoints { what: "target", got: target.len().min(target_cov.len()), need });
    }
    // Morton order and coarse-to-fine subsampling, as in point-to-plane ICP.
    let order = super::morton_order(&source.points);
    let coarse = super::icp::coarse_stride(source.len(), need);
    let (t, iterations, converged) = super::icp::gauss_newton(initial, p, need, |t, d2max| {
        let r = t.rotation.to_rotation_matrix().into_inner();
        let stride = if d2max > (super::icp::COARSE_UNTIL * p.end_distance).powi(2) { coarse } else { 1 };
        let parts = super::par_chunks(source.len(), 1024, |range| {
            let mut h = Matrix6::<f64>::zeros();
            let mut g = Vector6::<f64>::zeros();
            let mut used = 0usize;
            for &i in order[range].iter().step_by(stride) {
                let q = t * source.points[i];
                let (j, d2) = index.nearest(&q);
                if d2 > d2max {
                    continue;
                }
                let d = q - target.points[j];
                let w = p.kernel.weight(d.norm());
                if w <= 0.0 {
                    continue;
                }
                let c = target_cov[j] + r * source_cov[i] * r.transpose();
                let Some(m) = c.try_inverse() else { continue };
                let mut jac = nalgebra::Matrix3x6::<f64>::zeros();
                jac.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-skew(&q.coords)));
                jac.fixed_view_mut::<3, 3>(0, 3).copy_from(&Matrix3::identity());
                let jtm = jac.transpose() * m;
                h += w * jtm * jac;
                g += w * jtm * d;
                used += 1;
            }
            (h, g, used)
        });
        let (h, g, used) =
            parts.into_iter().fold((Matrix6::zeros(), Vector6::zeros(), 0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2));
        (h, g, used)
    })?;
    let lim2 = p.inlier_distance * p.inlier_distance;
    let (mut inliers, mut sq) = (0usize, 0.0);
    for s in &source.points {
        let (_, d2) = index.nearest(&(t * s));
        if d2 <= lim2 {
            inliers += 1;
            sq += d2;
        }
    }
    let fitness = inliers as f64 / source.len() as f64;
    let rmse = if inliers > 0 { (sq / inliers as f64).sqrt() } else { f64::INFINITY };
    Ok(IcpResult { t_target_source: t, fitness, rmse, iterations, converged })
}
