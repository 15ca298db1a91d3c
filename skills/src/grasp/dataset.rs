//! Training data for the learned force-closure classifier: for each grasp case, the planner's
//! own hypotheses (planning cloud, detection) with their grasp images, labelled by the
//! analytic test on the mesh — the label the learned classifier learns to predict. Written as
//! NumPy `.npy` arrays (the trainer reads them with `numpy.load`), one set per directory.

use super::case::GraspCase;
use super::cells::PointCells;
use super::detect::detect;
use super::image::{CHANNELS, EXTRAS, ImageSource, SIDE};
use super::plan::{GraspError, Models, PlanParams, analytic_verdicts};
use super::scene::planning_cloud;
use cairn_drivers::machine::GripperDesc;
use std::io::Write;
use std::path::Path;

/// Labelled hypotheses, row-aligned.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Dataset {
    /// Grasp images, `n × CHANNELS × SIDE × SIDE`.
    pub images: Vec<f32>,
    /// Scalars beside them, `n × EXTRAS`.
    pub extras: Vec<f32>,
    /// Analytic epsilon (0 when not force-closed with the margin).
    pub epsilon: Vec<f32>,
    /// 1 when force-closed with the margin.
    pub label: Vec<u8>,
    /// Which case each came from (the split is by case: held-out stones, not held-out grasps).
    pub case: Vec<u32>,
}

impl Dataset {
    /// How many hypotheses.
    pub fn len(&self) -> usize {
        self.label.len()
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.label.is_empty()
    }

    /// The hypotheses of `case` (numbered `id`), labelled; at most `limit` of them, evenly
    /// spread over detection's order (which runs sample by sample).
    pub fn add_case(
        &mut self,
        id: u32,
        case: &GraspCase,
        g: &GripperDesc,
        p: &PlanParams,
        limit: usize,
    ) -> Result<usize, GraspError> {
        let refs = case.neighbour_refs();
        let cloud = planning_cloud(&case.stone, &case.place, &case.map, &refs, case.placement, &p.cloud)?;
        let d = detect(&cloud.target, &cloud.obstacles, Some(&cloud.forbidden), g, &p.detect)?;
        let step = d.kept.len().div_ceil(limit.max(1)).max(1);
        let kept: Vec<_> = d.kept.into_iter().step_by(step).collect();
        if kept.is_empty() {
            return Ok(0);
        }
        let models = Models::for_hypotheses(&kept, g, p.detect.jaws);
        let verdicts = analytic_verdicts(&case.stone, &case.place, &kept, &models, g, p)?;
        let Some(cells) = PointCells::new(&cloud.target.points) else { return Ok(0) };
        let src = ImageSource::for_plan(&cloud, &cells, &case.stone, g);
        let b = src.batch(&kept, |h| models.of(h));
        self.images.extend(b.images);
        self.extras.extend(b.extras);
        self.epsilon.extend(verdicts.iter().map(|&e| e as f32));
        self.label.extend(verdicts.iter().map(|&e| u8::from(e > 0.0)));
        self.case.extend(std::iter::repeat_n(id, kept.len()));
        Ok(kept.len())
    }

    /// Writes `images.npy`, `extras.npy`, `epsilon.npy`, `label.npy`, `case.npy` into `dir`
    /// (created if missing).
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        let n = self.len();
        let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        write_npy(&dir.join("images.npy"), "<f4", &[n, CHANNELS, SIDE, SIDE], &f32s(&self.images))?;
        write_npy(&dir.join("extras.npy"), "<f4", &[n, EXTRAS], &f32s(&self.extras))?;
        write_npy(&dir.join("epsilon.npy"), "<f4", &[n], &f32s(&self.epsilon))?;
        write_npy(&dir.join("label.npy"), "|u1", &[n], &self.label)?;
        let cases: Vec<u8> = self.case.iter().flat_map(|x| x.to_le_bytes()).collect();
        write_npy(&dir.join("case.npy"), "<u4", &[n], &cases)
    }
}

/// The `.npy` header for a C-order array of `descr` (NumPy's format version 1.0).
fn npy_header(descr: &str, shape: &[usize]) -> Vec<u8> {
    let dims = match shape {
        [one] => format!("{one},"),
        _ => shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", "),
    };
    let mut dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': ({dims}), }}");
    // Magic (6) + version (2) + length (2) + dict + newline, padded to a multiple of 64.
    let total = (10 + dict.len() + 1).div_ceil(64) * 64;
    dict.push_str(&" ".repeat(total - 10 - dict.len() - 1));
    dict.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((dict.len() as u16).to_le_bytes());
    out.extend(dict.as_bytes());
    out
}

fn write_npy(path: &Path, descr: &str, shape: &[usize], data: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension("npy.part");
    let mut f = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
    f.write_all(&npy_header(descr, shape))?;
    f.write_all(data)?;
    f.into_inner().map_err(|e| e.into_error())?.sync_all()?;
    std::fs::rename(&tmp, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_headers_are_aligned_and_say_the_shape() {
        let h = npy_header("<f4", &[7, 15, 16, 16]);
        assert_eq!(h.len() % 64, 0);
        assert_eq!(&h[..8], b"\x93NUMPY\x01\x00");
        let len = u16::from_le_bytes([h[8], h[9]]) as usize;
        assert_eq!(len + 10, h.len());
        let text = std::str::from_utf8(&h[10..]).unwrap();
        assert!(text.starts_with("{'descr': '<f4', 'fortran_order': False, 'shape': (7, 15, 16, 16), }"));
        assert!(text.ends_with('\n'));
        assert!(std::str::from_utf8(&npy_header("|u1", &[3])[10..]).unwrap().contains("'shape': (3,)"));
    }
}
