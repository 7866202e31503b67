//! A k-d tree over 3-D points (kiddo's immutable tree) for the point-cloud operators: radius
//! and k-nearest queries returning point indices.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use std::num::NonZeroUsize;

pub struct KdIndex {
    tree: Option<ImmutableKdTree<f64, 3>>,
    len: usize,
}

impl KdIndex {
    /// An index of `points` (indices into the slice). Non-finite points are not indexed.
    pub fn new(points: &[[f64; 3]]) -> Self {
        let finite = points.iter().all(|p| p.iter().all(|v| v.is_finite()));
        let tree = if points.is_empty() || !finite {
            None
        } else {
            ImmutableKdTree::new_from_slice(points).ok()
        };
        KdIndex {
            tree,
            len: points.len(),
        }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Calls `visit(index)` for every point within `radius` of `p` (inclusive, `p` itself
    /// included when it is in the index).
    pub fn within(&self, p: &[f64; 3], radius: f64, mut visit: impl FnMut(usize)) {
        if let Some(tree) = &self.tree {
            tree.query(p)
                .within::<SquaredEuclidean<f64>>(radius * radius)
                .unsorted()
                .visit(|r| visit(r.item as usize));
        }
    }

    /// The `k` nearest points of `p` as (index, distance), nearest first.
    pub fn nearest(&self, p: &[f64; 3], k: usize) -> Vec<(usize, f64)> {
        let (Some(tree), Some(k)) = (&self.tree, NonZeroUsize::new(k)) else {
            return Vec::new();
        };
        tree.query(p)
            .nearest_n::<SquaredEuclidean<f64>>(k)
            .execute()
            .into_iter()
            .map(|r| (r.item as usize, r.distance.sqrt()))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radius_and_nearest_queries() {
        let pts = [
            [0.0, 0.0, 0.0],
            [0.1, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 0.2, 0.0],
        ];
        let index = KdIndex::new(&pts);
        let mut found = Vec::new();
        index.within(&pts[0], 0.15, |i| found.push(i));
        found.sort();
        assert_eq!(found, vec![0, 1]);
        let near = index.nearest(&pts[0], 3);
        assert_eq!(near.iter().map(|n| n.0).collect::<Vec<_>>(), vec![0, 1, 3]);
        assert!((near[2].1 - 0.2).abs() < 1e-12);
    }

    #[test]
    fn duplicates_empty_and_non_finite() {
        let pile = vec![[1.0, 1.0, 1.0]; 500];
        let index = KdIndex::new(&pile);
        let mut n = 0;
        index.within(&[1.0, 1.0, 1.0], 0.0, |_| n += 1);
        assert_eq!(n, 500);
        assert!(KdIndex::new(&[]).nearest(&[0.0; 3], 2).is_empty());
        let bad = KdIndex::new(&[[f64::NAN, 0.0, 0.0]]);
        assert!(bad.nearest(&[0.0; 3], 1).is_empty());
    }
}
