//! Uniform grid index over 2D points for fixed-radius (ε-neighbour) queries.
//!
//! Points are bucketed into square cells in compressed-row form (one sort by
//! cell, O(n)); a radius query visits only the cells overlapping the query
//! disk. The number of cells is capped at a small multiple of the point count,
//! so a far outlier that blows up the bounding box coarsens the cells instead
//! of allocating memory proportional to the box.

use glam::DVec2;

/// A uniform bucket grid over a fixed set of points.
#[derive(Debug, Clone)]
pub struct Grid {
    origin: DVec2,
    cell: f64,
    nx: usize,
    ny: usize,
    /// `start[c]..start[c + 1]` indexes `order` for cell `c`.
    start: Vec<u32>,
    /// Point indices sorted by cell.
    order: Vec<u32>,
}

impl Grid {
    /// Builds a grid with cells of about `cell` (grown if needed to keep the
    /// cell count at most `16 * points.len() + 1024`). `cell` must be > 0.
    pub fn new(points: &[DVec2], cell: f64) -> Grid {
        let (lo, hi) = bounds(points);
        let ext = (hi - lo).max(DVec2::splat(0.0));
        let cell = capped_cell(ext, cell, points.len());
        let nx = ((ext.x / cell).floor() as usize + 1).max(1);
        let ny = ((ext.y / cell).floor() as usize + 1).max(1);
        let mut g = Grid {
            origin: lo,
            cell,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            order: vec![0; points.len()],
        };
        let cells: Vec<u32> = points.iter().map(|&p| g.cell_of(p) as u32).collect();
        for &c in &cells {
            g.start[c as usize + 1] += 1;
        }
        for i in 0..nx * ny {
            g.start[i + 1] += g.start[i];
        }
        let mut fill = g.start.clone();
        for (i, &c) in cells.iter().enumerate() {
            let slot = &mut fill[c as usize];
            g.order[*slot as usize] = i as u32;
            *slot += 1;
        }
        g
    }

    /// Cell edge length actually used.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// Cells along x and along y (cell `c` is column `c % nx`, row `c / nx`).
    pub fn dims(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// The point indices in cell `c` (ascending).
    pub fn cell_members(&self, c: usize) -> &[u32] {
        &self.order[self.start[c] as usize..self.start[c + 1] as usize]
    }

    fn cell_xy(&self, p: DVec2) -> (usize, usize) {
        let q = (p - self.origin) / self.cell;
        let cx = (q.x.max(0.0) as usize).min(self.nx - 1);
        let cy = (q.y.max(0.0) as usize).min(self.ny - 1);
        (cx, cy)
    }

    fn cell_of(&self, p: DVec2) -> usize {
        let (cx, cy) = self.cell_xy(p);
        cy * self.nx + cx
    }

    /// Calls `f(members)` with the point indices of every cell, row by row.
    pub fn for_each_cell(&self, mut f: impl FnMut(&[u32])) {
        for c in 0..self.nx * self.ny {
            f(&self.order[self.start[c] as usize..self.start[c + 1] as usize]);
        }
    }

    /// The point indices sorted by cell (row by row; ascending within a
    /// cell): what the ranges of [`Grid::for_each_span`] index.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// Calls `f(range)` for each row of cells overlapping the square of
    /// half-side `r` around `q`, `range` indexing [`Grid::order`]: the
    /// candidates of a radius query, in the order
    /// [`SortedGrid::for_each_within`] visits them (a caller holding the
    /// points in that order reads them contiguously).
    pub fn for_each_span(&self, q: DVec2, r: f64, mut f: impl FnMut(std::ops::Range<usize>)) {
        let (x0, y0) = self.cell_xy(q - DVec2::splat(r));
        let (x1, y1) = self.cell_xy(q + DVec2::splat(r));
        for cy in y0..=y1 {
            let a = self.start[cy * self.nx + x0] as usize;
            let b = self.start[cy * self.nx + x1 + 1] as usize;
            f(a..b);
        }
    }
}

/// A [`Grid`] with its points copied in cell order, for radius and
/// k-nearest queries that read each row of candidate cells as one
/// contiguous run (the grid alone reaches the points through its index
/// order: a cache miss per candidate in a large slice).
#[derive(Debug, Clone)]
pub struct SortedGrid {
    grid: Grid,
    /// `points[grid.order[j]]` at `j`.
    sorted: Vec<DVec2>,
}

impl SortedGrid {
    /// The grid of [`Grid::new`] over `points`, plus the sorted copy.
    pub fn new(points: &[DVec2], cell: f64) -> SortedGrid {
        let grid = Grid::new(points, cell);
        let sorted = gather(points, &grid.order);
        SortedGrid { grid, sorted }
    }

    /// Calls `f(index, squared distance)` for every point within `r` of `q`
    /// (`index` into the input), row by row, within a row by cell and by
    /// index.
    pub fn for_each_within(&self, q: DVec2, r: f64, mut f: impl FnMut(usize, f64)) {
        let r2 = r * r;
        self.grid.for_each_span(q, r, |span| {
            let idx = &self.grid.order[span.clone()];
            for (p, &i) in self.sorted[span].iter().zip(idx) {
                let d2 = p.distance_squared(q);
                if d2 <= r2 {
                    f(i as usize, d2);
                }
            }
        });
    }

    /// Distance from `q` to its `k`-th nearest other point (the point at
    /// input index `skip` is ignored), searching rings of cells outward.
    /// `None` when fewer than `k` other points exist.
    pub fn kth_nearest(&self, q: DVec2, skip: usize, k: usize) -> Option<f64> {
        let g = &self.grid;
        if k == 0 || self.sorted.len() <= k {
            return None;
        }
        let (qx, qy) = g.cell_xy(q);
        let mut best: Vec<f64> = Vec::with_capacity(k + 1);
        let scan = |range: std::ops::Range<usize>, best: &mut Vec<f64>| {
            let pts = &self.sorted[range.clone()];
            let idx = &g.order[range][..pts.len()];
            for (p, &i) in pts.iter().zip(idx) {
                let d2 = p.distance_squared(q);
                if (best.len() < k || d2 < best[k - 1]) && i as usize != skip {
                    let pos = best.partition_point(|&b| b <= d2);
                    best.insert(pos, d2);
                    best.truncate(k);
                }
            }
        };
        let cell_range = |cx: usize, cy: usize| {
            let c = cy * g.nx + cx;
            g.start[c] as usize..g.start[c + 1] as usize
        };
        let (nx, ny) = (g.nx as isize, g.ny as isize);
        for ring in 0..=g.nx.max(g.ny) as isize {
            let (rx0, rx1) = (qx as isize - ring, qx as isize + ring);
            let (ry0, ry1) = (qy as isize - ring, qy as isize + ring);
            for cy in ry0.max(0)..=ry1.min(ny - 1) {
                if cy == ry0 || cy == ry1 {
                    // an edge row of the ring: its cells are one run
                    let (x0, x1) = (rx0.max(0), rx1.min(nx - 1));
                    if x0 <= x1 {
                        let row = cy as usize * g.nx;
                        let run = g.start[row + x0 as usize] as usize
                            ..g.start[row + x1 as usize + 1] as usize;
                        scan(run, &mut best);
                    }
                } else {
                    // an interior row: only the two edge columns
                    if rx0 >= 0 {
                        scan(cell_range(rx0 as usize, cy as usize), &mut best);
                    }
                    if rx1 < nx && rx1 != rx0 {
                        scan(cell_range(rx1 as usize, cy as usize), &mut best);
                    }
                }
            }
            // every point outside the rings searched so far is at least
            // `ring * cell` away
            if best.len() == k {
                let safe = ring as f64 * g.cell;
                if best[k - 1] <= safe * safe {
                    break;
                }
            }
        }
        (best.len() == k).then(|| best[k - 1].sqrt())
    }
}

/// The cell size [`Grid::new`] uses for `n` points spanning `ext`: `cell`
/// (1 when not positive and finite), grown until the grid has at most
/// `16 n + 1024` cells.
pub fn capped_cell(ext: DVec2, cell: f64, n: usize) -> f64 {
    let mut cell = if cell.is_finite() && cell > 0.0 {
        cell
    } else {
        1.0
    };
    let cap = 16.0 * n as f64 + 1024.0;
    loop {
        let nx = (ext.x / cell).floor() + 1.0;
        let ny = (ext.y / cell).floor() + 1.0;
        if nx * ny <= cap {
            break;
        }
        cell *= ((nx * ny) / cap).sqrt().max(1.01);
    }
    cell
}

/// Sorts `v` (stably) by its high 32 bits, which are at most `max`: least
/// significant digit first, 8–11 bits per pass.
pub(crate) fn radix_sort_high(v: &mut Vec<u64>, max: u64) {
    let bits = 64 - max.leading_zeros();
    if bits == 0 || v.len() < 2 {
        return;
    }
    let passes = bits.div_ceil(11);
    let digit = bits.div_ceil(passes);
    let mask = (1u64 << digit) - 1;
    let mut tmp = vec![0u64; v.len()];
    for pass in 0..passes {
        let shift = 32 + pass * digit;
        let mut count = vec![0u32; 1 << digit];
        for &e in v.iter() {
            count[((e >> shift) & mask) as usize] += 1;
        }
        let mut at = 0u32;
        for c in count.iter_mut() {
            (*c, at) = (at, at + *c);
        }
        for &e in v.iter() {
            let slot = &mut count[((e >> shift) & mask) as usize];
            tmp[*slot as usize] = e;
            *slot += 1;
        }
        std::mem::swap(v, &mut tmp);
    }
}

/// `v[order[j]]` for every `j`: the gather of a permutation, with the
/// items a few places ahead prefetched (a slice in file order is in random
/// spatial order, so every read of a grid's order is a cache miss that the
/// prefetch overlaps with the ones before it).
pub fn gather<T: Copy>(v: &[T], order: &[u32]) -> Vec<T> {
    let mut out = Vec::with_capacity(order.len());
    for (j, &i) in order.iter().enumerate() {
        if let Some(&a) = order.get(j + GATHER_AHEAD) {
            prefetch_item(v, a as usize);
        }
        out.push(v[i as usize]);
    }
    out
}

/// How many places ahead a gather in permutation order prefetches.
pub(crate) const GATHER_AHEAD: usize = 16;

/// Asks the CPU to bring `v[i]` into the cache (a hint; nothing when `i`
/// is out of range).
pub(crate) fn prefetch_item<T>(v: &[T], i: usize) {
    if let Some(x) = v.get(i) {
        crate::hint::prefetch(std::ptr::from_ref(x).cast());
    }
}

/// Axis-aligned bounds of a point set (`(0,0),(0,0)` when empty).
pub fn bounds(points: &[DVec2]) -> (DVec2, DVec2) {
    if points.is_empty() {
        return (DVec2::ZERO, DVec2::ZERO);
    }
    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    for &p in points {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lattice() -> Vec<DVec2> {
        let mut v = Vec::new();
        for i in 0..30 {
            for j in 0..20 {
                v.push(DVec2::new(i as f64 * 0.5, j as f64 * 0.5));
            }
        }
        v
    }

    #[test]
    fn radius_query_matches_brute_force() {
        let pts = lattice();
        let g = SortedGrid::new(&pts, 0.7);
        for &q in &[
            DVec2::new(3.1, 2.2),
            DVec2::new(-1.0, -1.0),
            DVec2::new(14.5, 9.5),
        ] {
            let mut got = Vec::new();
            g.for_each_within(q, 1.3, |i, _| got.push(i));
            got.sort();
            let want: Vec<usize> = (0..pts.len())
                .filter(|&i| pts[i].distance(q) <= 1.3)
                .collect();
            assert_eq!(got, want);
        }
    }

    #[test]
    fn spans_hold_the_radius_query_in_its_order() {
        let pts = lattice();
        let g = Grid::new(&pts, 0.7);
        let q = DVec2::new(3.1, 2.2);
        // row by row, within a row by cell, within a cell by index
        let mut want: Vec<usize> = (0..pts.len())
            .filter(|&i| pts[i].distance(q) <= 1.3)
            .collect();
        want.sort_by_key(|&i| {
            let (cx, cy) = g.cell_xy(pts[i]);
            (cy, cx, i)
        });
        let mut within = Vec::new();
        SortedGrid::new(&pts, 0.7).for_each_within(q, 1.3, |i, _| within.push(i));
        assert_eq!(within, want);
        let mut got = Vec::new();
        g.for_each_span(q, 1.3, |span| {
            for &i in &g.order()[span] {
                if pts[i as usize].distance(q) <= 1.3 {
                    got.push(i as usize);
                }
            }
        });
        assert_eq!(got, want);
    }

    #[test]
    fn kth_nearest_matches_brute_force() {
        let pts = lattice();
        let g = SortedGrid::new(&pts, 0.3);
        for (idx, k) in [(0usize, 1usize), (37, 4), (599, 8)] {
            let mut d: Vec<f64> = (0..pts.len())
                .filter(|&i| i != idx)
                .map(|i| pts[i].distance(pts[idx]))
                .collect();
            d.sort_by(f64::total_cmp);
            let got = g.kth_nearest(pts[idx], idx, k).unwrap();
            assert!((got - d[k - 1]).abs() < 1e-12, "{got} vs {}", d[k - 1]);
        }
    }

    #[test]
    fn radix_sort_orders_by_the_high_bits_stably() {
        let mut rng = super::super::tests::Rng::new(3);
        for max in [0u64, 1, 7, 2047, 2048, 1 << 21, (1 << 30) + 5] {
            let mut v: Vec<u64> = (0..5000u64)
                .map(|i| ((rng.uniform() * (max + 1) as f64) as u64).min(max) << 32 | i)
                .collect();
            let mut want = v.clone();
            want.sort_unstable();
            radix_sort_high(&mut v, max);
            assert_eq!(v, want, "max {max}");
        }
    }

    #[test]
    fn far_outlier_caps_the_cell_count() {
        let mut pts = lattice();
        pts.push(DVec2::new(1e9, 1e9));
        let g = SortedGrid::new(&pts, 0.5);
        assert!(g.grid.nx * g.grid.ny <= 16 * pts.len() + 1024);
        let mut n = 0;
        g.for_each_within(DVec2::new(1.0, 1.0), 0.6, |_, _| n += 1);
        assert!(n >= 5);
    }
}
