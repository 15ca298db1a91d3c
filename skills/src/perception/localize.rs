//! Localizing a stone from a segment alone: a coarse global alignment (the segment's
//! principal axes against the model's, tried in every proper axis permutation and sign flip,
//! with the centroids matched), each candidate refined by ICP and scored by fitness. The best
//! is returned with its fitness, so that a caller can report "not found" instead of a
//! confident wrong pose (see [`Localization::is_confident`]).

use super::PerceptionError;
use super::cloud::voxel_downsample;
use super::icp::{IcpParams, IcpResult, point_to_plane};
use super::index::PointIndex;
use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::{Point, Pose, Rotation, Vector};
use nalgebra::{Matrix3, Rotation3};

/// The fitness a localization needs to be trusted, as [`Localization::is_confident`] is
/// usually asked: right poses of partly seen stones in a dump score 0.92 and up in the
/// seeded tests, confidently wrong ones came in at 0.80.
pub const MIN_FITNESS: f64 = 0.9;

/// Localization settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalizeParams {
    /// Voxel the segment is thinned to for the coarse stage, m (0: not thinned).
    pub coarse_voxel: f64,
    /// ICP settings of the coarse stage, run from each of the 24 axis candidates.
    pub coarse: IcpParams,
    /// ICP settings of the refinement, on the whole segment.
    pub fine: IcpParams,
    /// How many of the best distinct coarse results are refined.
    pub refine: usize,
    /// Two poses are distinct when they differ by more than this angle (rad) …
    pub distinct_angle: f64,
    /// … or this distance (m).
    pub distinct_distance: f64,
    /// A distinct runner-up within this fitness of the best makes the result ambiguous.
    pub margin: f64,
}

impl Default for LocalizeParams {
    fn default() -> Self {
        LocalizeParams {
            coarse_voxel: 0.02,
            coarse: IcpParams { max_iterations: 25, end_distance: 0.05, ..IcpParams::default() },
            fine: IcpParams::default(),
            refine: 3,
            distinct_angle: 10f64.to_radians(),
            distinct_distance: 0.05,
            margin: 0.01,
        }
    }
}

/// The outcome of localizing one segment against one model.
#[derive(Debug, Clone, PartialEq)]
pub struct Localization {
    /// The refined registration: `t_target_source` = `T_model_scan`.
    pub icp: IcpResult,
    /// Candidates tried.
    pub candidates: usize,
    /// The best refined pose distinct from [`Self::icp`]'s, if any.
    pub runner_up: Option<IcpResult>,
    /// Whether the runner-up fits within the margin: the segment does not tell the two
    /// poses apart (a nearly symmetric stone seen from one side).
    pub ambiguous: bool,
}

impl Localization {
    /// Whether the result deserves trust: enough of the segment lies on the model, and no
    /// distinct pose fits about as well.
    pub fn is_confident(&self, min_fitness: f64) -> bool {
        self.icp.fitness >= min_fitness && !self.ambiguous
    }
}

fn distinct(a: &Pose, b: &Pose, p: &LocalizeParams) -> bool {
    let d = a * b.inverse();
    d.rotation.angle() > p.distinct_angle || d.translation.vector.norm() > p.distinct_distance
}

/// Better first: higher fitness, then lower RMSE.
fn ranking(a: &IcpResult, b: &IcpResult) -> std::cmp::Ordering {
    b.fitness.total_cmp(&a.fitness).then(a.rmse.total_cmp(&b.rmse))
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
/// stone frame, `index` built on them): every axis candidate is registered by coarse ICP on
/// the thinned segment, the best distinct results are refined on the whole segment, and the
/// best refined one is returned with its distinct runner-up.
pub fn localize(
    segment: &PointCloud,
    model: &PointCloud,
    index: &PointIndex,
    p: &LocalizeParams,
) -> Result<Localization, PerceptionError> {
    segment.validate().map_err(|e| PerceptionError::Invalid(format!("segment: {e}")))?;
    if segment.len() < 12 {
        return Err(PerceptionError::TooFewPoints { what: "segment", got: segment.len(), need: 12 });
    }
    let thinned = if p.coarse_voxel > 0.0 { voxel_downsample(segment, p.coarse_voxel)? } else { segment.clone() };
    let coarse_seg = if thinned.len() >= 50 { &thinned } else { segment };
    let (seg_c, seg_axes) = principal_axes(&coarse_seg.points);
    let (model_c, model_axes) = principal_axes(&model.points);
    let cands = candidates(&seg_axes, &model_axes);
    let mut coarse: Vec<IcpResult> = cands
        .iter()
        .filter_map(|r| {
            let initial = Pose::from_parts((model_c.coords - r * seg_c.coords).into(), *r);
            point_to_plane(coarse_seg, model, index, &initial, &p.coarse).ok()
        })
        .collect();
    coarse.sort_by(ranking);
    let mut seeds: Vec<&IcpResult> = Vec::new();
    for c in &coarse {
        if seeds.len() < p.refine.max(1) && seeds.iter().all(|s| distinct(&s.t_target_source, &c.t_target_source, p)) {
            seeds.push(c);
        }
    }
    let mut refined: Vec<IcpResult> = seeds
        .iter()
        .map(|s| point_to_plane(segment, model, index, &s.t_target_source, &p.fine).unwrap_or_else(|_| (*s).clone()))
        .collect();
    refined.sort_by(ranking);
    let mut refined = refined.into_iter();
    let Some(best) = refined.next() else {
        return Err(PerceptionError::Invalid("no candidate pose found any correspondence".into()));
    };
    let runner_up = refined.find(|r| distinct(&r.t_target_source, &best.t_target_source, p));
    let ambiguous = runner_up.as_ref().is_some_and(|r| r.fitness >= best.fitness - p.margin);
    Ok(Localization { icp: best, candidates: cands.len(), runner_up, ambiguous })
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
