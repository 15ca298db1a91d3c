//! Points bucketed in cubic cells for box queries: a grasp image needs the target's points in
//! its closing region, and a centring move the points near the gripper's parts, boxes up to
//! 2 m long but a few decimetres across in the grasp frame. The cells whose centres lie near
//! such a box hold every point in it; a ball around it holds five to ten times as many, each
//! turned into the grasp frame only to be dropped.

use crate::perception::index::PointIndex;
use cairn_drivers::geometry::{Point, Pose};

/// Edge of the cells, m.
const CELL: f64 = 0.1;

/// A set of points in cells, with an index over the cells' centres.
pub struct PointCells {
    /// Each cell's centre.
    centres: Vec<Point>,
    /// Each cell's points: `start..end` in `order`.
    ranges: Vec<(u32, u32)>,
    /// Indices into the points, cell by cell.
    order: Vec<u32>,
    index: PointIndex,
}

impl PointCells {
    /// The cells of `points`; `None` when there are none.
    pub fn new(points: &[Point]) -> Option<Self> {
        let (order, cells) = bucket(points, CELL);
        let (centres, ranges): (Vec<Point>, Vec<(u32, u32)>) = cells.into_iter().unzip();
        Some(PointCells { index: PointIndex::new(&centres)?, centres, ranges, order })
    }

    /// Calls `f` with the index of every point in the cells that may reach into the box
    /// `lo..hi` of the frame `pose` (that frame → the points'): each point in the box once,
    /// and some near it; until `f` says to stop (`false`).
    #[inline]
    pub fn near_box(&self, pose: &Pose, lo: &Point, hi: &Point, mut f: impl FnMut(usize) -> bool) {
        self.ranges_near_box(pose, lo, hi, |r| self.order[r].iter().all(|&i| f(i as usize)));
    }

    /// [`PointCells::near_box`] a cell at a time: calls `f` with each such cell's range in
    /// [`PointCells::order`] (and so in anything laid out in that order), until it says to
    /// stop.
    #[inline]
    pub fn ranges_near_box(
        &self,
        pose: &Pose,
        lo: &Point,
        hi: &Point,
        mut f: impl FnMut(std::ops::Range<usize>) -> bool,
    ) {
        let rc = CELL * 3f64.sqrt() / 2.0 + 1e-9;
        let inv = pose.inverse();
        let (turn, shift) = (inv.rotation.to_rotation_matrix().into_inner(), inv.translation.vector);
        let centre = pose * Point::from((lo.coords + hi.coords) / 2.0);
        for c in self.index.within(&centre, (hi - lo).norm() / 2.0 + rc) {
            let q = turn * self.centres[c].coords + shift;
            if (0..3).all(|k| q[k] >= lo[k] - rc && q[k] <= hi[k] + rc) {
                let (a, b) = self.ranges[c];
                if !f(a as usize..b as usize) {
                    return;
                }
            }
        }
    }

    /// The points' indices, cell by cell.
    pub fn order(&self) -> &[u32] {
        &self.order
    }
}

/// A cell of [`bucket`]: its centre, and `start..end` of its points in the order.
pub(crate) type Cell = (Point, (u32, u32));

/// `points` bucketed in cubic cells of edge `edge`: the points' indices cell by cell, and each
/// cell's centre and `start..end` in them. (Each point keyed once before the sort: keyed in
/// every comparison, the sort was a tenth of grasp detection.)
pub(crate) fn bucket(points: &[Point], edge: f64) -> (Vec<u32>, Vec<Cell>) {
    let key = |p: &Point| [(p.x / edge).floor() as i64, (p.y / edge).floor() as i64, (p.z / edge).floor() as i64];
    let mut keyed: Vec<([i64; 3], u32)> = points.iter().zip(0..).map(|(p, i)| (key(p), i)).collect();
    keyed.sort_unstable();
    let mut cells = Vec::new();
    let mut start = 0;
    for k in 1..=keyed.len() {
        if k == keyed.len() || keyed[k].0 != keyed[start].0 {
            let c = keyed[start].0.map(|c| (c as f64 + 0.5) * edge);
            cells.push((Point::new(c[0], c[1], c[2]), (start as u32, k as u32)));
            start = k;
        }
    }
    (keyed.into_iter().map(|k| k.1).collect(), cells)
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_drivers::geometry::Vector;
    use rand::{Rng, SeedableRng};

    proptest::proptest! {
        /// The cells near a box hold every point in it once, wherever the box lies, however
        /// it is turned, and however far from its frame's origin.
        #[test]
        fn the_cells_near_a_box_hold_every_point_in_it(
            seed in 0u64..1000,
            axis in proptest::array::uniform3(-1.0f64..1.0),
            angle in 0.0f64..std::f64::consts::PI,
            at in proptest::array::uniform3(-0.6f64..0.6),
            lo in proptest::array::uniform3(-0.9f64..0.3),
            size in proptest::array::uniform3(0.01f64..1.2),
        ) {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let points: Vec<Point> = (0..3000)
                .map(|_| Point::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)))
                .collect();
            let cells = PointCells::new(&points).unwrap();
            let axis = nalgebra::Unit::try_new(Vector::from(axis), 1e-3).unwrap_or(Vector::z_axis());
            let pose = Pose::from_parts(
                nalgebra::Translation3::new(at[0], at[1], at[2]),
                nalgebra::UnitQuaternion::from_axis_angle(&axis, angle),
            );
            let (lo, hi) = (Point::from(lo), Point::new(lo[0] + size[0], lo[1] + size[1], lo[2] + size[2]));
            let inside = |i: usize| {
                let q = pose.inverse_transform_point(&points[i]);
                (0..3).all(|k| q[k] >= lo[k] && q[k] <= hi[k])
            };
            let mut found = Vec::new();
            cells.near_box(&pose, &lo, &hi, |i| {
                found.push(i);
                true
            });
            found.sort_unstable();
            proptest::prop_assert!(found.windows(2).all(|w| w[0] < w[1]), "a point given twice");
            let want: Vec<usize> = (0..points.len()).filter(|&i| inside(i)).collect();
            let got: Vec<usize> = found.into_iter().filter(|&i| inside(i)).collect();
            proptest::prop_assert_eq!(got, want);
        }
    }
}
