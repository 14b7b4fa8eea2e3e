//! Thinning to the ε scale, and connected components of the ε-graph.
//!
//! Two points are neighbours when they are at most ε apart (paper, Def. 1).
//! The components of that graph are the separate pieces of a slice (two
//! posts, a bore inside a hub, ...). A component is an *outlier* on the
//! evidence of its points: fewer than `max(min_points, min_fraction · n)`
//! (defaults 10 and 0.1 % of the slice), or, when it is smaller than 2ε
//! (too small for the ε-scale steps to read its shape), points scattered
//! over an area rather than along curves ([`scatter`] of at least
//! [`CURVE_SCATTER`]): a slab beyond the part holding only outliers, whose
//! own ε is as wide as their spread. Its size alone is no evidence: a small
//! part in a sparse slice (a shaft's section of 100 points, where ε is as
//! wide as the part) is smaller than 2ε and still a sampled curve. Nor is
//! its density against the slice's: a wall seen at a grazing angle by a
//! scanner holds one point per thinning cell where the rest of the slice
//! holds six. An outlier gives no loop and its points are counted in
//! [`SliceOutline::outlier_points`](super::SliceOutline::outlier_points).

use glam::DVec2;

use super::grid::{Grid, SortedGrid};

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

/// Cell side of [`components`]' grid, × ε: just under 1/√2, so that any
/// two points of one cell are less than ε apart (the margin covers the
/// rounding of the cell assignment).
const SAME_CELL: f64 = std::f64::consts::FRAC_1_SQRT_2 * (1.0 - 1e-6);

/// Connected components of the ε-graph over `points`: a label per point
/// (`0..count`, in order of first appearance) and the number of components.
///
/// On a grid of cells [`SAME_CELL`] ε wide, the points of a cell are all
/// neighbours, so each cell is joined at once; a pair of cells up to two
/// apart is then searched for one neighbour pair only while the two are
/// not joined yet. The partition is the ε-graph's (it does not depend on
/// which edges join it), at a cost that no longer grows with the number of
/// points per ε-disc. A grid the cell cap of [`Grid::new`] had to coarsen
/// (far outliers) takes the pairwise search instead.
pub fn components(points: &[DVec2], eps: f64) -> (Vec<u32>, usize) {
    let want = eps * SAME_CELL;
    if want > 0.0 && want.is_finite() && points.len() > 1 {
        let grid = Grid::new(points, want);
        if grid.cell() <= want {
            return components_by_cell(points, eps, &grid);
        }
    }
    components_pairwise(points, eps)
}

/// [`components`] over a grid of cells at most [`SAME_CELL`] ε wide.
fn components_by_cell(points: &[DVec2], eps: f64, grid: &Grid) -> (Vec<u32>, usize) {
    let mut uf = UnionFind::new(points.len());
    let r2 = eps * eps;
    let (nx, ny) = grid.dims();
    for c in 0..nx * ny {
        let m = grid.cell_members(c);
        for &j in m.iter().skip(1) {
            uf.union(m[0] as usize, j as usize);
        }
    }
    // the cells after this one within two in either direction (ε is
    // 1.414 cells, so no neighbour pair lies farther apart)
    const AHEAD: [(isize, isize); 12] = [
        (1, 0),
        (2, 0),
        (-2, 1),
        (-1, 1),
        (0, 1),
        (1, 1),
        (2, 1),
        (-2, 2),
        (-1, 2),
        (0, 2),
        (1, 2),
        (2, 2),
    ];
    for cy in 0..ny {
        for cx in 0..nx {
            let a = grid.cell_members(cy * nx + cx);
            let Some(&a0) = a.first() else {
                continue;
            };
            for (dx, dy) in AHEAD {
                let (bx, by) = (cx as isize + dx, cy as isize + dy);
                if bx < 0 || bx >= nx as isize || by >= ny as isize {
                    continue;
                }
                let b = grid.cell_members(by as usize * nx + bx as usize);
                let Some(&b0) = b.first() else {
                    continue;
                };
                if uf.find(a0 as usize) == uf.find(b0 as usize) {
                    continue;
                }
                'pair: for &i in a {
                    let p = points[i as usize];
                    for &j in b {
                        if p.distance_squared(points[j as usize]) <= r2 {
                            uf.union(i as usize, j as usize);
                            break 'pair;
                        }
                    }
                }
            }
        }
    }
    relabel(&mut uf, points.len())
}

/// [`components`] by a radius query around every point.
fn components_pairwise(points: &[DVec2], eps: f64) -> (Vec<u32>, usize) {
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

/// Most cells [`encloses_empty_cells`] rasterises before it coarsens the
/// cell, per point and in all.
const HOLLOW_CELLS_PER_POINT: usize = 64;
const HOLLOW_CELLS_MIN: usize = 1 << 16;

/// The cells of side `cell` that `points` occupy, and the empty cells
/// they enclose: those that a walk from outside the points' bounding box
/// along empty cells (4-connected) cannot reach, as (occupied, enclosed).
/// Points chained by links no longer than `cell` occupy an 8-connected set
/// of cells, which a 4-connected walk cannot cross, so a closed chain
/// encloses its inside, while an open arc or a filled patch encloses at
/// most the odd empty cell between its points. The raster is coarsened to
/// at most `HOLLOW_CELLS_PER_POINT` cells per point (and at least
/// `HOLLOW_CELLS_MIN`); a coarser raster only closes more gaps. `(0, 0)`
/// for fewer than 4 points or a cell that is not positive.
pub fn enclosed_cells(points: &[DVec2], cell: f64) -> (usize, usize) {
    if points.len() < 4 || cell.is_nan() || cell <= 0.0 {
        return (0, 0);
    }
    let (lo, hi) = super::grid::bounds(points);
    let ext = hi - lo;
    let cap = (HOLLOW_CELLS_PER_POINT * points.len()).max(HOLLOW_CELLS_MIN);
    let mut cell = cell;
    // one empty cell of margin on each side
    let dims = |cell: f64| {
        (
            (ext.x / cell).floor() as usize + 3,
            (ext.y / cell).floor() as usize + 3,
        )
    };
    let (mut nx, mut ny) = dims(cell);
    while nx as f64 * ny as f64 > cap as f64 {
        cell *= ((nx as f64 * ny as f64) / cap as f64).sqrt().max(1.01);
        (nx, ny) = dims(cell);
        if !cell.is_finite() {
            return (0, 0);
        }
    }
    // 0 empty, 1 occupied, 2 reached from outside
    let mut raster = vec![0u8; nx * ny];
    for &p in points {
        let q = (p - lo) / cell;
        let x = (q.x.max(0.0) as usize + 1).min(nx - 2);
        let y = (q.y.max(0.0) as usize + 1).min(ny - 2);
        raster[y * nx + x] = 1;
    }
    let mut stack = vec![0usize];
    raster[0] = 2;
    while let Some(c) = stack.pop() {
        let (x, y) = (c % nx, c / nx);
        let mut visit = |n: usize, raster: &mut Vec<u8>| {
            if raster[n] == 0 {
                raster[n] = 2;
                stack.push(n);
            }
        };
        if x > 0 {
            visit(c - 1, &mut raster);
        }
        if x + 1 < nx {
            visit(c + 1, &mut raster);
        }
        if y > 0 {
            visit(c - nx, &mut raster);
        }
        if y + 1 < ny {
            visit(c + nx, &mut raster);
        }
    }
    let occupied = raster.iter().filter(|&&c| c == 1).count();
    let enclosed = raster.iter().filter(|&&c| c == 0).count();
    (occupied, enclosed)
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

/// Points are along curves, not scattered over an area, when the median
/// of [`scatter`] is below this. A band of width `w` seen within a radius
/// `r` along it has covariance eigenvalues `r²/4` (along; a uniform disc
/// slice, `r²/3` for a segment) and `w²/12` (across), a ratio of about
/// `w² / (3 r²)`; scattered points give about 1. Below 0.25 the band is
/// narrower than the neighbourhood is long (`w` < 0.87 r): noise up to a
/// quarter of the radius, where uniform clutter stays near 1 (its median
/// over a component of a few dozen points above 0.4).
pub const CURVE_SCATTER: f64 = 0.25;

/// How scattered `points` are at radius `r`: the median, over the points
/// with at least 3 neighbours within `r`, of the smaller over the larger
/// eigenvalue of their neighbours' covariance — near 0 along a curve, near
/// 1 for points spread over an area; 1 when no point has 3 neighbours. The
/// same whatever the points' order.
pub fn scatter(points: &[DVec2], r: f64) -> f64 {
    if points.len() < 3 || r.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return 1.0;
    }
    let grid = SortedGrid::new(points, r);
    let mut ratios: Vec<f64> = Vec::with_capacity(points.len());
    let mut near: Vec<DVec2> = Vec::new();
    for &p in points {
        near.clear();
        grid.for_each_within(p, r, |j, _| near.push(points[j]));
        if near.len() < 4 {
            // itself and fewer than 3 neighbours
            continue;
        }
        let (_, sxx, sxy, syy) = super::refine::second_moments(&near);
        let half_trace = 0.5 * (sxx + syy);
        let det = sxx * syy - sxy * sxy;
        let disc = (half_trace * half_trace - det).max(0.0).sqrt();
        let (big, small) = (half_trace + disc, (half_trace - disc).max(0.0));
        if big > 0.0 {
            ratios.push(small / big);
        }
    }
    if ratios.is_empty() {
        return 1.0;
    }
    let mid = ratios.len() / 2;
    let (_, m, _) = ratios.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

/// The outlier rule of the module doc: a component of `input_points` raw
/// points is an outlier when it has too few for a slice of `slice_points`
/// (the rest of the rule, for components under 2ε, is [`scatter`]'s).
pub fn is_outlier(
    input_points: usize,
    slice_points: usize,
    min_points: usize,
    min_fraction: f64,
) -> bool {
    let need = (min_points as f64).max(min_fraction * slice_points as f64);
    (input_points as f64) < need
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
        // too few points
        assert!(is_outlier(5, 1000, 10, 0.001));
        assert!(!is_outlier(500, 1000, 10, 0.001));
        // too few for a large slice
        assert!(is_outlier(500, 1_000_000, 10, 0.001));
    }

    #[test]
    fn scatter_tells_curves_from_clutter() {
        let mut seed = 7u64;
        let mut uniform = || {
            seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = seed;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        };
        // 60 points scattered over a unit square, judged at the radius
        // that holds about six of them
        let clutter: Vec<DVec2> = (0..60).map(|_| DVec2::new(uniform(), uniform())).collect();
        let r = (6.0 / (60.0 * std::f64::consts::PI)).sqrt() * 2.0;
        assert!(scatter(&clutter, r) > 0.4, "{}", scatter(&clutter, r));
        // 60 points on a circle of the same extent, with noise a tenth of
        // the radius
        let ring: Vec<DVec2> = (0..60)
            .map(|_| {
                let a = uniform() * std::f64::consts::TAU;
                DVec2::new(a.cos(), a.sin()) * (0.5 + 0.1 * r * (uniform() - 0.5))
            })
            .collect();
        assert!(scatter(&ring, r) < CURVE_SCATTER, "{}", scatter(&ring, r));
        // point order changes nothing but round-off
        let mut rev = ring.clone();
        rev.reverse();
        assert!((scatter(&ring, r) - scatter(&rev, r)).abs() < 1e-12);
    }
    /// The cell-wise search gives the same labels as the pairwise one, on
    /// clumps, curves and scattered points, at radii around their spacing
    /// (pairs at exactly ε included: points on a lattice of step ε).
    #[test]
    fn the_cell_search_is_the_pairwise_partition() {
        let mut rng = crate::geometry::tests::Rng::new(3);
        let mut by_cell = 0;
        for case in 0..40 {
            let n = 50 + 40 * case;
            let mut pts: Vec<DVec2> = (0..n)
                .map(|i| {
                    let t = i as f64 / n as f64 * std::f64::consts::TAU;
                    match case % 4 {
                        0 => DVec2::new(rng.uniform(), rng.uniform()) * 100.0,
                        1 => DVec2::new(t.cos(), t.sin()) * 30.0 + DVec2::splat(rng.normal() * 0.3),
                        2 => DVec2::new((i % 7) as f64, (i / 7) as f64) * 1.5,
                        _ => DVec2::new(t * 10.0, (3.0 * t).sin() * 5.0 + rng.normal()),
                    }
                })
                .collect();
            pts.push(DVec2::new(1e6, -1e6));
            for eps in [0.3, 1.0, 1.5, 2.5, 7.0] {
                assert_eq!(
                    components(&pts, eps),
                    components_pairwise(&pts, eps),
                    "case {case} eps {eps}"
                );
            }
            pts.pop();
            for eps in [0.3, 1.0, 1.5, 2.5, 7.0] {
                let grid = Grid::new(&pts, eps * SAME_CELL);
                if grid.cell() > eps * SAME_CELL {
                    continue;
                }
                by_cell += 1;
                assert_eq!(
                    components_by_cell(&pts, eps, &grid),
                    components_pairwise(&pts, eps),
                    "case {case} eps {eps}"
                );
            }
        }
        assert!(by_cell > 120, "only {by_cell} grids of the cell search");
    }
    #[test]
    fn a_closed_chain_encloses_its_inside_and_an_arc_does_not() {
        let ring: Vec<DVec2> = (0..200)
            .map(|i| {
                let a = i as f64 / 200.0 * std::f64::consts::TAU;
                DVec2::new(a.cos(), a.sin()) * 10.0
            })
            .collect();
        // links of 0.31: closed at cells of 0.4 (about π 25² cells inside),
        // an arc of 0.9 of it encloses nothing
        let (occ, inside) = enclosed_cells(&ring, 0.4);
        assert!(
            occ > 100 && inside > 1500 && inside < 2000,
            "{occ} {inside}"
        );
        assert_eq!(enclosed_cells(&ring[..180], 0.4).1, 0);
        // a filled square has no inside
        let patch: Vec<DVec2> = (0..400)
            .map(|i| DVec2::new((i % 20) as f64, (i / 20) as f64) * 0.3)
            .collect();
        assert_eq!(enclosed_cells(&patch, 0.4).1, 0);
        // degenerate input
        assert_eq!(enclosed_cells(&ring[..3], 0.4), (0, 0));
        assert_eq!(enclosed_cells(&ring, 0.0), (0, 0));
        assert_eq!(enclosed_cells(&ring, f64::NAN), (0, 0));
    }
}
