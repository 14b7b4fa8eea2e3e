//! Thinning to the ε scale, and connected components of the ε-graph.
//!
//! Two points are neighbours when they are at most ε apart (paper, Def. 1).
//! The components of that graph are the separate pieces of a slice (two
//! posts, a bore inside a hub, ...). A component whose points number fewer
//! than `max(min_points, min_fraction · n)` (defaults 10 and 0.1 % of the
//! slice), or whose bounding box has a diagonal below 2ε, is an *outlier*:
//! it gives no loop and its points are counted in
//! [`SliceOutline::outlier_points`](super::SliceOutline::outlier_points).

use glam::DVec2;

use super::grid::SortedGrid;

/// Points reduced to one centroid per grid cell, with the number of input
/// points each stands for.
#[derive(Debug, Clone, Default)]
pub struct Thinned {
    /// Cell centroids.
    pub points: Vec<DVec2>,
    /// Input points per centroid.
    pub weight: Vec<u32>,
    /// Per input point: the index of its centroid.
    pub centroid: Vec<u32>,
}

/// One centroid per non-empty cell of side `cell` (deterministic; one sort
/// of the cell keys, so the cell size is exact whatever the bounding box).
/// Centroids of noisy samples lie closer to the middle of the band than the
/// samples do, and their count no longer grows with the point density.
pub fn thin(points: &[DVec2], cell: f64) -> Thinned {
    let mut out = Thinned::default();
    if points.is_empty() || cell.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return out;
    }
    let (lo, _) = super::grid::bounds(points);
    let mut keys: Vec<(u64, u32)> = points
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            let q = (p - lo) / cell;
            let ix = (q.x.max(0.0) as u64).min(u32::MAX as u64);
            let iy = (q.y.max(0.0) as u64).min(u32::MAX as u64);
            ((iy << 32) | ix, i as u32)
        })
        .collect();
    keys.sort_unstable();
    out.centroid = vec![0; points.len()];
    let mut i = 0;
    while i < keys.len() {
        let mut j = i;
        let mut s = DVec2::ZERO;
        while j < keys.len() && keys[j].0 == keys[i].0 {
            s += points[keys[j].1 as usize];
            out.centroid[keys[j].1 as usize] = out.points.len() as u32;
            j += 1;
        }
        out.points.push(s / (j - i) as f64);
        out.weight.push((j - i) as u32);
        i = j;
    }
    out
}

/// Disjoint-set forest with path halving and union by size.
#[derive(Debug, Clone)]
pub struct UnionFind {
    parent: Vec<u32>,
    size: Vec<u32>,
}

impl UnionFind {
    /// `n` singletons.
    pub fn new(n: usize) -> Self {
        UnionFind {
            parent: (0..n as u32).collect(),
            size: vec![1; n],
        }
    }

    /// Representative of `x`'s set.
    pub fn find(&mut self, mut x: usize) -> usize {
        while self.parent[x] as usize != x {
            let p = self.parent[x] as usize;
            self.parent[x] = self.parent[p];
            x = self.parent[x] as usize;
        }
        x
    }

    /// Joins the sets of `a` and `b`.
    pub fn union(&mut self, a: usize, b: usize) {
        let (mut a, mut b) = (self.find(a), self.find(b));
        if a == b {
            return;
        }
        if self.size[a] < self.size[b] {
            std::mem::swap(&mut a, &mut b);
        }
        self.parent[b] = a as u32;
        self.size[a] += self.size[b];
    }
}

/// Connected components of the ε-graph over `points`: a label per point
/// (`0..count`, in order of first appearance) and the number of components.
pub fn components(points: &[DVec2], eps: f64) -> (Vec<u32>, usize) {
    // the partition does not depend on the order in which pairs are joined
    let grid = SortedGrid::new(points, eps);
    let mut uf = UnionFind::new(points.len());
    for (i, &p) in points.iter().enumerate() {
        grid.for_each_within(p, eps, |j, _| {
            if j > i {
                uf.union(i, j);
            }
        });
    }
    relabel(&mut uf, points.len())
}

/// Dense labels `0..count` for the sets of `uf`, in order of first element.
pub fn relabel(uf: &mut UnionFind, n: usize) -> (Vec<u32>, usize) {
    let mut map = vec![u32::MAX; n];
    let mut labels = vec![0u32; n];
    let mut count = 0usize;
    for (i, label) in labels.iter_mut().enumerate() {
        let r = uf.find(i);
        if map[r] == u32::MAX {
            map[r] = count as u32;
            count += 1;
        }
        *label = map[r];
    }
    (labels, count)
}

/// The outlier rule of the module doc: too few input points or too small.
pub fn is_outlier(
    input_points: usize,
    diagonal: f64,
    slice_points: usize,
    eps: f64,
    min_points: usize,
    min_fraction: f64,
) -> bool {
    let need = (min_points as f64).max(min_fraction * slice_points as f64);
    (input_points as f64) < need || diagonal < 2.0 * eps
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_clusters_and_a_stray_point() {
        let mut pts = Vec::new();
        for i in 0..50 {
            pts.push(DVec2::new(i as f64 * 0.1, 0.0));
            pts.push(DVec2::new(i as f64 * 0.1, 10.0));
        }
        pts.push(DVec2::new(50.0, 50.0));
        let (labels, count) = components(&pts, 0.25);
        assert_eq!(count, 3);
        assert_eq!(labels[0], labels[2]);
        assert_ne!(labels[0], labels[1]);
        assert_ne!(labels[100], labels[0]);
    }

    #[test]
    fn thinning_keeps_the_count_and_centroids() {
        let pts = vec![
            DVec2::new(0.1, 0.1),
            DVec2::new(0.3, 0.3),
            DVec2::new(5.1, 5.1),
        ];
        let t = thin(&pts, 1.0);
        assert_eq!(t.points.len(), 2);
        assert_eq!(t.weight.iter().sum::<u32>(), 3);
        assert!(t
            .points
            .iter()
            .any(|p| p.distance(DVec2::new(0.2, 0.2)) < 1e-12));
    }

    #[test]
    fn outlier_rule() {
        assert!(is_outlier(5, 100.0, 1000, 1.0, 10, 0.001));
        assert!(is_outlier(500, 1.5, 1000, 1.0, 10, 0.001));
        assert!(!is_outlier(500, 30.0, 1000, 1.0, 10, 0.001));
        assert!(is_outlier(500, 30.0, 1_000_000, 1.0, 10, 0.001));
    }
}
