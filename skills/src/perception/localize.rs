//! Localizing a stone from a segment alone: a coarse global alignment (the segment's
//! principal axes against the model's, tried in every proper axis permutation and sign flip,
//! with the centroids matched), each candidate refined by ICP and scored by fitness. The best
//! is returned with its fitness, so that a caller can report "not found" instead of a
//! confident wrong pose (see [`Localization::is_confident`]).

use super::PerceptionError;
use super::icp::{IcpParams, IcpResult, point_to_plane};
use super::index::PointIndex;
use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::{Point, Pose, Rotation, Vector};
use nalgebra::{Matrix3, Rotation3};

/// A candidate this good ends the search.
const EARLY_ACCEPT: f64 = 0.98;

/// The outcome of localizing one segment against one model.
#[derive(Debug, Clone, PartialEq)]
pub struct Localization {
    /// The refined registration: `t_target_source` = `T_model_scan`.
    pub icp: IcpResult,
    /// Candidates tried.
    pub candidates: usize,
}

impl Localization {
    /// Whether the result deserves trust: enough of the segment lies on the model.
    pub fn is_confident(&self, min_fitness: f64) -> bool {
        self.icp.fitness >= min_fitness
    }
}

fn principal_axes(points: &[Point]) -> (Point, Matrix3<f64>) {
    let c = points.iter().fold(Vector::zeros(), |a, p| a + p.coords) / points.len().max(1) as f64;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = p.coords - c;
        cov += d * d.transpose();
    }
    let eig = cov.symmetric_eigen();
    // Columns sorted by decreasing eigenvalue.
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let mut axes = Matrix3::zeros();
    for (k, &i) in order.iter().enumerate() {
        axes.set_column(k, &eig.eigenvectors.column(i));
    }
    if axes.determinant() < 0.0 {
        let flipped = -axes.column(2);
        axes.set_column(2, &flipped);
    }
    (Point::from(c), axes)
}

/// The 24 rotations mapping the segment's axes onto the model's (every proper permutation
/// and sign flip: a partial view can reorder the axes).
fn candidates(seg_axes: &Matrix3<f64>, model_axes: &Matrix3<f64>) -> Vec<Rotation> {
    let perms = [[0, 1, 2], [1, 2, 0], [2, 0, 1], [0, 2, 1], [2, 1, 0], [1, 0, 2]];
    let signs = [
        [1.0, 1.0, 1.0],
        [1.0, -1.0, -1.0],
        [-1.0, 1.0, -1.0],
        [-1.0, -1.0, 1.0],
        [-1.0, -1.0, -1.0],
        [-1.0, 1.0, 1.0],
        [1.0, -1.0, 1.0],
        [1.0, 1.0, -1.0],
    ];
    let mut out = Vec::with_capacity(24);
    for p in perms {
        for s in signs {
            let mut m = Matrix3::zeros();
            for k in 0..3 {
                let col = seg_axes.column(p[k]) * s[k];
                m.set_column(k, &col);
            }
            // Only proper rotations.
            if m.determinant() > 0.0 {
                let r = model_axes * m.transpose();
                out.push(Rotation::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)));
            }
        }
    }
    out
}

/// Localizes `segment` (points in the world) against `model` (points with normals in the
/// stone frame, `index` built on them). Every candidate is refined with `coarse` ICP settings;
/// the best is refined again with `fine` ones.
pub fn localize(
    segment: &PointCloud,
    model: &PointCloud,
    index: &PointIndex,
    coarse: &IcpParams,
    fine: &IcpParams,
) -> Result<Localization, PerceptionError> {
    segment.validate().map_err(|e| PerceptionError::Invalid(format!("segment: {e}")))?;
    if segment.len() < 12 {
        return Err(PerceptionError::TooFewPoints { what: "segment", got: segment.len(), need: 12 });
    }
    let (seg_c, seg_axes) = principal_axes(&segment.points);
    let (model_c, model_axes) = principal_axes(&model.points);
    let cands = candidates(&seg_axes, &model_axes);
    let mut best: Option<IcpResult> = None;
    for r in &cands {
        let t = model_c.coords - r * seg_c.coords;
        let initial = Pose::from_parts(t.into(), *r);
        let Ok(res) = point_to_plane(segment, model, index, &initial, coarse) else { continue };
        let better = best.as_ref().is_none_or(|b| (res.fitness, -res.rmse) > (b.fitness, -b.rmse));
        let done = res.fitness >= EARLY_ACCEPT;
        if better {
            best = Some(res);
        }
        if done {
            break; // nothing left to gain: almost every point lies on the model
        }
    }
    let Some(best) = best else {
        return Err(PerceptionError::Invalid("no candidate pose found any correspondence".into()));
    };
    let icp = point_to_plane(segment, model, index, &best.t_target_source, fine).unwrap_or(best);
    Ok(Localization { icp, candidates: cands.len() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn there_are_24_proper_candidates() {
        let c = candidates(&Matrix3::identity(), &Matrix3::identity());
        assert_eq!(c.len(), 24);
        for (i, a) in c.iter().enumerate() {
            for b in &c[i + 1..] {
                assert!(a.angle_to(b) > 0.1);
            }
        }
    }
}
