//! The neighbourhood radius ε from the slice's own nearest-neighbour spacing.
//!
//! Formula: let `d_k(p)` be the distance from `p` to its `k`-th nearest
//! neighbour (`k = ExtractParams::knn`, default 6), measured on up to
//! `SAMPLE` points spread evenly through the input. Then
//!
//! ```text
//! ε = max(factor · median d_k,  factor/2 · p90 d_k)
//! ```
//!
//! with `factor = ExtractParams::eps_factor` (default 6), both statistics
//! taken within an even subset of at most [`MAX_POINTS`] points. Using the k-th
//! rather than the first neighbour makes ε follow the *linear* spacing of a
//! thin band of wall points (where the first neighbour is much closer than
//! the gaps along the wall), and the p90 term keeps sparse parts of a slice
//! (far from a scanner) connected. ε is the one length scale of the
//! extraction: every other distance is a multiple of it, so a uniformly
//! scaled slice gives the uniformly scaled result.

use glam::DVec2;

use super::grid::SortedGrid;

/// Points sampled for the spacing statistics.
pub const SAMPLE: usize = 2048;

/// The statistics are taken over at most this many points spread evenly
/// through the input (every `n / MAX_POINTS`-th): above that density ε stops
/// shrinking, so that it stays above the noise scale of a very dense slice
/// (a wall band must stay a band, not become a filled strip).
pub const MAX_POINTS: usize = 32_768;

/// Spacing statistics of one slice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spacing {
    /// Median k-th-neighbour distance over the sample.
    pub median_knn: f64,
    /// 90th percentile of the same.
    pub p90_knn: f64,
    /// The neighbourhood radius ε derived from them.
    pub epsilon: f64,
}

/// Estimates ε (see the module doc). `None` for fewer than `k + 1` points or
/// when all sampled points coincide with their neighbours (ε would be 0).
pub fn estimate(points: &[DVec2], k: usize, factor: f64) -> Option<Spacing> {
    estimate_capped(points, k, factor, MAX_POINTS)
}

/// [`estimate`] over an even subset of at most `cap` points (`usize::MAX`:
/// all points, the raw sampling scale).
pub fn estimate_capped(points: &[DVec2], k: usize, factor: f64, cap: usize) -> Option<Spacing> {
    let sub: Vec<DVec2>;
    let points = if points.len() > cap.max(1) {
        let stride = points.len().div_ceil(cap.max(1));
        sub = points.iter().step_by(stride).copied().collect();
        &sub[..]
    } else {
        points
    };
    let n = points.len();
    if k == 0 || n <= k {
        return None;
    }
    let (lo, hi) = super::grid::bounds(points);
    let area = ((hi.x - lo.x) * (hi.y - lo.y)).max(0.0);
    let ext = (hi - lo).max_element();
    // a cell holding ~1/2 point of a uniform fill (the grid caps the
    // count): where the points lie along walls, as in most slices, a cell
    // then holds a few dozen instead of a hundred and a query reads fewer
    // candidates; the k-th distance itself does not depend on the cell
    let cell = if area > 0.0 {
        (0.5 * area / n as f64).sqrt()
    } else {
        ext / n as f64
    };
    if cell.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let step = (n / SAMPLE).max(1);
    let queries: Vec<usize> = (0..n).step_by(step).collect();
    let mut d: Vec<f64> = if n >= LOCAL_MIN_POINTS {
        kth_nearest_local(points, &queries, cell, k)
    } else {
        let grid = SortedGrid::new(points, cell);
        queries
            .iter()
            .filter_map(|&i| grid.kth_nearest(points[i], i, k))
            .collect()
    };
    if d.is_empty() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    let median_knn = d[d.len() / 2];
    let p90_knn = d[(d.len() * 9 / 10).min(d.len() - 1)];
    let epsilon = (factor * median_knn).max(0.5 * factor * p90_knn);
    (epsilon > 0.0 && epsilon.is_finite()).then_some(Spacing {
        median_knn,
        p90_knn,
        epsilon,
    })
}

/// From this many points on, [`estimate_capped`] finds the sampled points'
/// k-th neighbours among the points near them only (see
/// [`kth_nearest_local`]) instead of indexing the whole slice.
const LOCAL_MIN_POINTS: usize = 1 << 18;

/// Cells of margin around a query's cell in [`kth_nearest_local`].
const LOCAL_REACH: usize = 2;

/// The k-th-neighbour distance of each of `queries` (indices into
/// `points`; `None`s left out), exactly as a [`SortedGrid`] over all points
/// gives it, from the points in the cells (of size `cell`, capped as
/// [`Grid::new`](super::grid::Grid::new) caps them) within [`LOCAL_REACH`] cells of a query's cell:
/// every point within `LOCAL_REACH · cell` of the query is among them, so
/// a distance found below `(LOCAL_REACH − ½) · cell` is the true one. A
/// query whose neighbours lie farther away is answered from a grid over all
/// points (built only then). One pass over the points instead of sorting
/// them all into a grid: the slab test of a large face slab runs at the
/// raw sampling scale of millions of points.
fn kth_nearest_local(points: &[DVec2], queries: &[usize], cell: f64, k: usize) -> Vec<f64> {
    let (lo, hi) = super::grid::bounds(points);
    let ext = (hi - lo).max(DVec2::ZERO);
    let cell = super::grid::capped_cell(ext, cell, points.len());
    let nx = ((ext.x / cell).floor() as usize + 1).max(1);
    let ny = ((ext.y / cell).floor() as usize + 1).max(1);
    let cell_xy = |p: DVec2| {
        let q = (p - lo) / cell;
        (
            (q.x.max(0.0) as usize).min(nx - 1),
            (q.y.max(0.0) as usize).min(ny - 1),
        )
    };
    let mut mark = vec![false; nx * ny];
    for &i in queries {
        let (cx, cy) = cell_xy(points[i]);
        for y in cy.saturating_sub(LOCAL_REACH)..=(cy + LOCAL_REACH).min(ny - 1) {
            let row = y * nx;
            mark[row + cx.saturating_sub(LOCAL_REACH)..=row + (cx + LOCAL_REACH).min(nx - 1)]
                .fill(true);
        }
    }
    // the points of the marked cells, in input order; where each query is
    let mut near: Vec<DVec2> = Vec::new();
    let mut at: Vec<usize> = Vec::with_capacity(queries.len());
    let mut next = queries.iter().peekable();
    for (i, &p) in points.iter().enumerate() {
        let (cx, cy) = cell_xy(p);
        if mark[cy * nx + cx] {
            if next.peek() == Some(&&i) {
                at.push(near.len());
                next.next();
            }
            near.push(p);
        }
    }
    drop(mark);
    let grid = SortedGrid::new(&near, cell);
    let safe = (LOCAL_REACH as f64 - 0.5) * cell;
    let mut full: Option<SortedGrid> = None;
    queries
        .iter()
        .zip(&at)
        .filter_map(|(&i, &j)| match grid.kth_nearest(near[j], j, k) {
            Some(d) if d <= safe => Some(d),
            _ => full
                .get_or_insert_with(|| SortedGrid::new(points, cell))
                .kth_nearest(points[i], i, k),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_lattice_spacing() {
        // unit lattice: 4 neighbours at 1, 4 at sqrt 2 -> 6th is sqrt 2
        let mut pts = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                pts.push(DVec2::new(i as f64, j as f64));
            }
        }
        let s = estimate(&pts, 6, 4.0).unwrap();
        assert!((s.median_knn - 2f64.sqrt()).abs() < 1e-9);
        assert!((s.epsilon - 4.0 * 2f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn line_spacing_follows_the_linear_density() {
        let pts: Vec<DVec2> = (0..1000).map(|i| DVec2::new(i as f64 * 0.1, 0.0)).collect();
        let s = estimate(&pts, 6, 4.0).unwrap();
        // 6th neighbour along a line with spacing 0.1 is 0.3 away
        assert!((s.median_knn - 0.3).abs() < 1e-9, "{s:?}");
    }

    #[test]
    fn scales_with_the_input() {
        let pts: Vec<DVec2> = (0..500)
            .map(|i| {
                DVec2::new(
                    (i as f64 * 0.37).sin() * 10.0,
                    (i as f64 * 0.11).cos() * 7.0,
                )
            })
            .collect();
        let a = estimate(&pts, 6, 4.0).unwrap();
        let scaled: Vec<DVec2> = pts.iter().map(|&p| p * 3.0).collect();
        let b = estimate(&scaled, 6, 4.0).unwrap();
        assert!((b.epsilon - 3.0 * a.epsilon).abs() < 1e-9 * b.epsilon);
    }

    #[test]
    fn local_neighbours_match_the_full_grid() {
        // a dense band, a sparse scatter far from it (whose neighbours lie
        // beyond the local cells: the full-grid fallback) and duplicates
        let mut pts = Vec::new();
        let mut s = 7u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..20_000 {
            pts.push(DVec2::new(rnd() * 100.0, 0.1 * rnd()));
        }
        for _ in 0..300 {
            pts.push(DVec2::new(rnd() * 100.0, 20.0 + 80.0 * rnd()));
        }
        pts.extend_from_slice(&[DVec2::new(50.0, 0.05); 4]);
        let queries: Vec<usize> = (0..pts.len()).step_by(7).collect();
        let (lo, hi) = super::super::grid::bounds(&pts);
        let cell = (2.0 * (hi.x - lo.x) * (hi.y - lo.y) / pts.len() as f64).sqrt();
        let grid = SortedGrid::new(&pts, cell);
        let want: Vec<f64> = queries
            .iter()
            .filter_map(|&i| grid.kth_nearest(pts[i], i, 6))
            .collect();
        assert_eq!(kth_nearest_local(&pts, &queries, cell, 6), want);
    }

    #[test]
    fn degenerate_inputs() {
        assert!(estimate(&[], 6, 4.0).is_none());
        assert!(estimate(&[DVec2::ZERO; 3], 6, 4.0).is_none());
        assert!(estimate(&[DVec2::ONE; 100], 6, 4.0).is_none());
    }
}
