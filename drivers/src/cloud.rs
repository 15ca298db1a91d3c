//! Point clouds: points in one frame, optional unit normals and optional per-point source
//! labels (which sensor or capture a point came from), all of equal length.

use crate::geometry::{Aabb, Point, Pose, Vector, is_finite_point};

/// Which capture or sensor produced a point (an index into a list the owner keeps, e.g. the
/// LiDARs of the machine description or the scans merged into a map).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct SourceLabel(pub u16);

/// Why a cloud was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CloudError {
    /// Normals or labels do not match the points in number.
    #[error("cloud has {points} points but {other} {what}")]
    LengthMismatch {
        /// Number of points.
        points: usize,
        /// Number of normals or labels.
        other: usize,
        /// "normals" or "labels".
        what: &'static str,
    },
    /// A coordinate is NaN or infinite.
    #[error("point {0} is not finite")]
    NonFinite(usize),
}

/// A point cloud. Invariant (checked by [`PointCloud::new`] and [`PointCloud::validate`]):
/// `normals` and `labels`, when present, have one entry per point.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PointCloud {
    /// The points.
    pub points: Vec<Point>,
    /// Unit normals, one per point.
    pub normals: Option<Vec<Vector>>,
    /// Source labels, one per point.
    pub labels: Option<Vec<SourceLabel>>,
}

impl PointCloud {
    /// A cloud from parts, checked.
    pub fn new(
        points: Vec<Point>,
        normals: Option<Vec<Vector>>,
        labels: Option<Vec<SourceLabel>>,
    ) -> Result<Self, CloudError> {
        let c = PointCloud { points, normals, labels };
        c.validate()?;
        Ok(c)
    }

    /// A cloud of bare points, all labelled `label`.
    pub fn labelled(points: Vec<Point>, label: SourceLabel) -> Self {
        let labels = Some(vec![label; points.len()]);
        PointCloud { points, normals: None, labels }
    }

    /// Checks lengths and finiteness.
    pub fn validate(&self) -> Result<(), CloudError> {
        let n = self.points.len();
        if let Some(v) = &self.normals
            && v.len() != n
        {
            return Err(CloudError::LengthMismatch { points: n, other: v.len(), what: "normals" });
        }
        if let Some(v) = &self.labels
            && v.len() != n
        {
            return Err(CloudError::LengthMismatch { points: n, other: v.len(), what: "labels" });
        }
        if let Some(i) = self.points.iter().position(|p| !is_finite_point(p)) {
            return Err(CloudError::NonFinite(i));
        }
        Ok(())
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The cloud mapped by `t` (`t_a_b` takes a cloud in b to a); normals are rotated.
    pub fn transformed(&self, t: &Pose) -> PointCloud {
        PointCloud {
            points: self.points.iter().map(|p| t * p).collect(),
            normals: self.normals.as_ref().map(|ns| ns.iter().map(|n| t.rotation * n).collect()),
            labels: self.labels.clone(),
        }
    }

    /// Appends `other`. Normals (labels) are kept only when both clouds have them.
    pub fn extend(&mut self, other: &PointCloud) {
        let n = self.points.len();
        self.points.extend_from_slice(&other.points);
        self.normals = match (self.normals.take(), &other.normals) {
            (Some(mut a), Some(b)) if a.len() == n => {
                a.extend_from_slice(b);
                Some(a)
            }
            (None, Some(_)) | (Some(_), None) | (None, None) | (Some(_), Some(_)) => None,
        };
        self.labels = match (self.labels.take(), &other.labels) {
            (Some(mut a), Some(b)) if a.len() == n => {
                a.extend_from_slice(b);
                Some(a)
            }
            _ => None,
        };
    }

    /// Bounding box, `None` when empty.
    pub fn aabb(&self) -> Option<Aabb> {
        Aabb::around(&self.points)
    }

    /// Mean of the points, `None` when empty.
    pub fn centroid(&self) -> Option<Point> {
        if self.points.is_empty() {
            return None;
        }
        let sum = self.points.iter().fold(Vector::zeros(), |a, p| a + p.coords);
        Some(Point::from(sum / self.points.len() as f64))
    }

    /// The points (with their normals and labels) for which `keep` is true.
    pub fn filtered(&self, mut keep: impl FnMut(usize, &Point) -> bool) -> PointCloud {
        let idx: Vec<usize> = (0..self.len()).filter(|&i| keep(i, &self.points[i])).collect();
        PointCloud {
            points: idx.iter().map(|&i| self.points[i]).collect(),
            normals: self.normals.as_ref().map(|v| idx.iter().map(|&i| v[i]).collect()),
            labels: self.labels.as_ref().map(|v| idx.iter().map(|&i| v[i]).collect()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::pose_xyz_rpy;

    #[test]
    fn lengths_are_checked() {
        let p = vec![Point::origin(); 3];
        assert!(PointCloud::new(p.clone(), Some(vec![Vector::z(); 2]), None).is_err());
        assert!(PointCloud::new(p.clone(), None, Some(vec![SourceLabel(1); 3])).is_ok());
        assert_eq!(
            PointCloud::new(vec![Point::new(0.0, f64::INFINITY, 0.0)], None, None),
            Err(CloudError::NonFinite(0))
        );
    }

    #[test]
    fn transform_moves_points_and_turns_normals() {
        let c = PointCloud::new(vec![Point::new(1.0, 0.0, 0.0)], Some(vec![Vector::x()]), None).unwrap();
        let t = pose_xyz_rpy([0.0, 0.0, 1.0], [0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let m = c.transformed(&t);
        assert!((m.points[0] - Point::new(0.0, 1.0, 1.0)).norm() < 1e-12);
        assert!((m.normals.unwrap()[0] - Vector::y()).norm() < 1e-12);
    }

    #[test]
    fn extend_keeps_labels_and_filter_keeps_alignment() {
        let mut a = PointCloud::labelled(vec![Point::origin()], SourceLabel(0));
        a.extend(&PointCloud::labelled(vec![Point::new(1.0, 0.0, 0.0); 2], SourceLabel(1)));
        assert_eq!(a.labels.as_ref().unwrap(), &[SourceLabel(0), SourceLabel(1), SourceLabel(1)]);
        let f = a.filtered(|_, p| p.x > 0.5);
        assert_eq!(f.len(), 2);
        assert_eq!(f.labels.unwrap(), vec![SourceLabel(1); 2]);
        assert_eq!(a.centroid().unwrap(), Point::new(2.0 / 3.0, 0.0, 0.0));
    }
}
