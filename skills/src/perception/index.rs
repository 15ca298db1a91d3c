//! A kd-tree over a cloud's points, by kiddo (well kept, fast, immutable trees built once
//! and queried many times, which is how registration and normal estimation use it).

use cairn_drivers::geometry::Point;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use std::num::NonZero;

/// Nearest-neighbour queries over a fixed set of points.
pub struct PointIndex {
    tree: ImmutableKdTree<f64, 3>,
    len: usize,
}

impl PointIndex {
    /// Builds the index (points must be finite; see [`cairn_drivers::cloud::PointCloud::validate`]).
    pub fn new(points: &[Point]) -> Option<Self> {
        let coords: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        if coords.is_empty() {
            return None;
        }
        let tree = ImmutableKdTree::new_from_slice(&coords).ok()?;
        Some(PointIndex { tree, len: coords.len() })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the index is empty (never, once built).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The nearest point: (index, squared distance).
    pub fn nearest(&self, q: &Point) -> (usize, f64) {
        let n = self.tree.query(&[q.x, q.y, q.z]).nearest_one::<SquaredEuclidean<f64>>().execute();
        (n.item as usize, n.distance)
    }

    /// The `k` nearest points, nearest first: (index, squared distance).
    pub fn knn(&self, q: &Point, k: usize) -> Vec<(usize, f64)> {
        let Some(k) = NonZero::new(k.min(self.len)) else { return Vec::new() };
        self.tree
            .query(&[q.x, q.y, q.z])
            .nearest_n::<SquaredEuclidean<f64>>(k)
            .execute()
            .into_iter()
            .map(|r| (r.item as usize, r.distance))
            .collect()
    }

    /// Indices of every point within `radius` of `q` (unsorted).
    pub fn within(&self, q: &Point, radius: f64) -> Vec<usize> {
        self.tree
            .query(&[q.x, q.y, q.z])
            .within::<SquaredEuclidean<f64>>(radius * radius)
            .unsorted()
            .execute()
            .into_iter()
            .map(|r| r.item as usize)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_neighbours() {
        let pts: Vec<Point> = (0..10).map(|i| Point::new(i as f64, 0.0, 0.0)).collect();
        let idx = PointIndex::new(&pts).unwrap();
        assert_eq!(idx.nearest(&Point::new(3.2, 0.1, 0.0)).0, 3);
        let k: Vec<usize> = idx.knn(&Point::new(0.0, 0.0, 0.0), 3).into_iter().map(|x| x.0).collect();
        assert_eq!(k, vec![0, 1, 2]);
        let mut w = idx.within(&Point::new(5.0, 0.0, 0.0), 1.01);
        w.sort_unstable();
        assert_eq!(w, vec![4, 5, 6]);
        assert!(PointIndex::new(&[]).is_none());
    }
}
