//! Identification: which catalog stone each segment of a dump area is. Every segment is
//! localized against every model whose size could produce it (coarse alignment on a
//! downsampled segment); the best fitness wins if it is confident and ahead of the runner-up
//! by a margin, otherwise the segment is reported ambiguous or unknown.

use super::PerceptionError;
use super::cloud::voxel_downsample;
use super::icp::{IcpParams, point_to_plane};
use super::index::PointIndex;
use super::localize::{Localization, LocalizeParams, localize};
use cairn_drivers::cloud::PointCloud;

/// A catalog stone prepared for matching: surface samples with normals (stone frame) and
/// their index.
pub struct Model {
    /// Its points with normals.
    pub cloud: PointCloud,
    /// The index on them.
    pub index: PointIndex,
    /// Largest distance between two of its points (bounding-box diagonal), m.
    pub diameter: f64,
}

impl Model {
    /// Prepares a model; `None` for an empty cloud.
    pub fn new(cloud: PointCloud) -> Option<Model> {
        let index = PointIndex::new(&cloud.points)?;
        let diameter = cloud.aabb().map_or(0.0, |b| b.extents().norm());
        Some(Model { cloud, index, diameter })
    }
}

/// What identification says of one segment.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// This model, localized.
    Identified {
        /// Index of the model.
        model: usize,
        /// Its localization (fine ICP on the full segment).
        localization: Localization,
        /// Fitness of the runner-up model (0 when there is none).
        runner_up: f64,
    },
    /// Two models fit about as well.
    Ambiguous {
        /// The two best models and their fitness.
        best: [(usize, f64); 2],
    },
    /// No model fits well enough.
    Unknown {
        /// The best fitness found.
        best_fitness: f64,
    },
}

/// Settings of [`identify`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifyParams {
    /// Voxel for the coarse stage's segment, m.
    pub coarse_voxel: f64,
    /// ICP settings of the coarse stage.
    pub coarse: IcpParams,
    /// ICP settings of the final refinement.
    pub fine: IcpParams,
    /// Fewest fitness a match needs.
    pub min_fitness: f64,
    /// Lead over the runner-up a match needs.
    pub margin: f64,
}

impl Default for IdentifyParams {
    fn default() -> Self {
        IdentifyParams {
            coarse_voxel: 0.03,
            coarse: IcpParams { max_iterations: 20, end_distance: 0.05, ..IcpParams::default() },
            fine: IcpParams::default(),
            min_fitness: 0.8,
            margin: 0.05,
        }
    }
}

/// Identifies one segment (points in the world) among `models`.
pub fn identify(segment: &PointCloud, models: &[Model], p: &IdentifyParams) -> Result<Verdict, PerceptionError> {
    let coarse_seg = voxel_downsample(segment, p.coarse_voxel)?;
    let seg_size = segment.aabb().map_or(0.0, |b| b.extents().norm());
    let mut scored: Vec<(usize, f64, Localization)> = Vec::new();
    for (k, m) in models.iter().enumerate() {
        if seg_size > m.diameter * 1.15 {
            continue; // the segment is larger than this stone could look
        }
        let lp =
            LocalizeParams { coarse_voxel: 0.0, coarse: p.coarse, fine: p.coarse, refine: 1, ..Default::default() };
        if let Ok(loc) = localize(&coarse_seg, &m.cloud, &m.index, &lp) {
            scored.push((k, loc.icp.fitness, loc));
        }
    }
    scored.sort_by(|a, b| b.1.total_cmp(&a.1));
    // Refine the three best on the full segment and decide on the refined fitness.
    let mut refined: Vec<(usize, f64, Localization)> = scored
        .iter()
        .take(3)
        .filter_map(|(k, _, loc)| {
            let m = &models[*k];
            let icp = point_to_plane(segment, &m.cloud, &m.index, &loc.icp.t_target_source, &p.fine).ok()?;
            Some((*k, icp.fitness, Localization { icp, ..loc.clone() }))
        })
        .collect();
    refined.sort_by(|a, b| b.1.total_cmp(&a.1));
    let Some((best, fit, localization)) = refined.first().cloned() else {
        return Ok(Verdict::Unknown { best_fitness: scored.first().map_or(0.0, |s| s.1) });
    };
    let runner_up = refined.get(1).map_or(0.0, |s| s.1);
    if fit < p.min_fitness {
        return Ok(Verdict::Unknown { best_fitness: fit });
    }
    if fit - runner_up < p.margin {
        return Ok(Verdict::Ambiguous { best: [(best, fit), (refined[1].0, runner_up)] });
    }
    Ok(Verdict::Identified { model: best, localization, runner_up })
}
