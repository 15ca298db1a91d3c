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
use nalgebra::Matrix3;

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
    let (t, iterations, converged) =
        super::icp::gauss_newton(&source.points, initial, p, need, |t, r, i, d2max, sums| {
            let q = t * source.points[i];
            let (j, d2) = index.nearest(&q);
            if d2 > d2max {
                return;
            }
            let d = q - target.points[j];
            let w = p.kernel.weight(d.norm());
            if w <= 0.0 {
                return;
            }
            let c = target_cov[j] + r * source_cov[i] * r.transpose();
            let Some(m) = c.try_inverse() else { return };
            let mut jac = nalgebra::Matrix3x6::<f64>::zeros();
            jac.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-skew(&q.coords)));
            jac.fixed_view_mut::<3, 3>(0, 3).copy_from(&Matrix3::identity());
            let jtm = jac.transpose() * m;
            sums.0 += w * jtm * jac;
            sums.1 += w * jtm * d;
            sums.2 += 1;
        })?;
    let (fitness, rmse) = super::icp::score(&source.points, index, &t, p.inlier_distance, |_, _, d2| d2);
    Ok(IcpResult { t_target_source: t, fitness, rmse, iterations, converged })
}
