//! The plain baseline of Euclidean cluster extraction (PCL's region growing, i.e. connected
//! components of the radius graph): a k-d tree radius search per point and a union-find.

use crate::spatial::KdIndex;

/// Disjoint sets with path halving and union by size.
pub struct UnionFind {
    parent: Vec<u32>,
    size: Vec<u32>,
}

impl UnionFind {
    pub fn new(n: usize) -> Self {
        UnionFind {
            parent: (0..n as u32).collect(),
            size: vec![1; n],
        }
    }

    pub fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let grand = self.parent[self.parent[x as usize] as usize];
            self.parent[x as usize] = grand;
            x = grand;
        }
        x
    }

    pub fn union(&mut self, a: u32, b: u32) {
        let (mut a, mut b) = (self.find(a), self.find(b));
        if a == b {
            return;
        }
        if self.size[a as usize] < self.size[b as usize] {
            std::mem::swap(&mut a, &mut b);
        }
        self.parent[b as usize] = a;
        self.size[a as usize] += self.size[b as usize];
    }
}

/// Clusters of `points` (indices, each cluster sorted, clusters ordered by their smallest
/// index): connected components of the graph joining points within `tolerance`, keeping
/// those with `min_size <= size <= max_size`. Non-finite points belong to no cluster.
pub fn euclidean_clusters(
    points: &[[f64; 3]],
    tolerance: f64,
    min_size: usize,
    max_size: usize,
) -> Vec<Vec<usize>> {
    let finite: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].iter().all(|v| v.is_finite()))
        .collect();
    let compact: Vec<[f64; 3]> = finite.iter().map(|&i| points[i]).collect();
    let index = KdIndex::new(&compact);
    let mut sets = UnionFind::new(compact.len());
    for (i, p) in compact.iter().enumerate() {
        index.within(p, tolerance, |j| {
            if j > i {
                sets.union(i as u32, j as u32);
            }
        });
    }
    group(
        &finite,
        |k| sets.find(k as u32) as usize,
        min_size,
        max_size,
    )
}

/// Groups `members[k]` by `root(k)`, size-filtered, ordered by smallest member.
pub fn group(
    members: &[usize],
    mut root: impl FnMut(usize) -> usize,
    min_size: usize,
    max_size: usize,
) -> Vec<Vec<usize>> {
    let mut by_root: std::collections::BTreeMap<usize, Vec<usize>> =
        std::collections::BTreeMap::new();
    for (k, &m) in members.iter().enumerate() {
        by_root.entry(root(k)).or_default().push(m);
    }
    let mut clusters: Vec<Vec<usize>> = by_root
        .into_values()
        .filter(|c| c.len() >= min_size && c.len() <= max_size)
        .map(|mut c| {
            c.sort_unstable();
            c
        })
        .collect();
    clusters.sort_by_key(|c| c[0]);
    clusters
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chains_join_and_sizes_filter() {
        let pts = [
            [0.0, 0.0, 0.0],
            [0.01, 0.0, 0.0],
            [0.02, 0.0, 0.0], // chain of three
            [1.0, 0.0, 0.0],
            [1.0, 0.01, 0.0], // pair
            [5.0, 5.0, 5.0],  // single
            [f64::NAN, 0.0, 0.0],
        ];
        assert_eq!(
            euclidean_clusters(&pts, 0.015, 1, 100),
            vec![vec![0, 1, 2], vec![3, 4], vec![5]]
        );
        assert_eq!(euclidean_clusters(&pts, 0.015, 2, 2), vec![vec![3, 4]]);
        assert!(euclidean_clusters(&[], 0.1, 1, 10).is_empty());
    }
}
