//! Which cells of a slice's plane hold points: the evidence that a carried
//! hole is not there.

use super::index::EdgeGrid;
use super::*;

/// Which cells of a slice's plane hold at least one point: the evidence
/// that a carried hole is not there.
#[derive(Debug, Clone, PartialEq)]
pub struct Occupancy {
    origin: DVec2,
    cell: f64,
    nx: usize,
    ny: usize,
    bits: Vec<u64>,
}

/// Most cells along either side of an [`Occupancy`] grid.
pub const OCCUPANCY_CELLS: usize = 512;

impl Occupancy {
    /// Heap bytes of the grid (the writer charges what it holds).
    pub fn heap_bytes(&self) -> usize {
        8 * self.bits.capacity()
    }

    /// The occupancy of `points` (plane coordinates) with cells of side
    /// `cell` (coarser when the slice is wider than [`OCCUPANCY_CELLS`]
    /// cells). The workers use ε / `eps_factor`, the slice's median
    /// k-th-neighbour distance: at least the spacing of a face's points, so
    /// a scanned face fills the cells it covers. `None` for no points or a
    /// bad cell.
    pub fn of(points: &[DVec2], cell: f64) -> Option<Self> {
        let (lo, hi) = bounds(points);
        if points.is_empty()
            || !cell.is_finite()
            || cell <= 0.0
            || !lo.is_finite()
            || !hi.is_finite()
        {
            return None;
        }
        let ext = hi - lo;
        let cell = cell
            .max(ext.x / OCCUPANCY_CELLS as f64)
            .max(ext.y / OCCUPANCY_CELLS as f64);
        let nx = ((ext.x / cell) as usize + 1).min(OCCUPANCY_CELLS);
        let ny = ((ext.y / cell) as usize + 1).min(OCCUPANCY_CELLS);
        let mut o = Occupancy {
            origin: lo,
            cell,
            nx,
            ny,
            bits: vec![0; (nx * ny).div_ceil(64)],
        };
        for p in points {
            if let Some(i) = o.index(*p) {
                o.bits[i / 64] |= 1 << (i % 64);
            }
        }
        Some(o)
    }

    /// The side of a cell.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    fn index(&self, p: DVec2) -> Option<usize> {
        let q = (p - self.origin) / self.cell;
        if !(q.x >= 0.0 && q.y >= 0.0) {
            return None;
        }
        let (x, y) = (q.x as usize, q.y as usize);
        (x < self.nx && y < self.ny).then_some(y * self.nx + x)
    }

    /// Of the cells whose centre lies inside `poly` and at least `margin`
    /// from its outline, the fraction that hold a point; `None` when no
    /// cell is that far inside. A cell outside the grid is empty.
    pub fn fill_inside(&self, poly: &[DVec2], margin: f64) -> Option<f64> {
        let (mut lo, mut hi) = bounds(poly);
        lo += DVec2::splat(margin);
        hi -= DVec2::splat(margin);
        if !(lo.x < hi.x && lo.y < hi.y) {
            return None;
        }
        let c0 = ((lo - self.origin) / self.cell).floor();
        let c1 = ((hi - self.origin) / self.cell).ceil();
        // at most 256 × 256 samples, however fine the grid is
        let step = ((c1 - c0).max_element() / 256.0).ceil().max(1.0) as usize;
        let near = EdgeGrid::new(poly, |_| true, margin);
        let (mut inside, mut full) = (0u64, 0u64);
        let mut crossings = Vec::new();
        let mut cy = c0.y;
        while cy <= c1.y {
            // where the row crosses the outline: inside between odd and even
            let y = self.origin.y + (cy + 0.5) * self.cell;
            row_crossings(poly, y, &mut crossings);
            let mut cx = c0.x;
            while cx <= c1.x {
                let c = self.origin + (DVec2::new(cx, cy) + 0.5) * self.cell;
                let left = crossings.partition_point(|&x| x < c.x);
                if left % 2 == 1 && !near.near(c, margin) {
                    inside += 1;
                    if self
                        .index(c)
                        .is_some_and(|i| self.bits[i / 64] >> (i % 64) & 1 == 1)
                    {
                        full += 1;
                    }
                }
                cx += step as f64;
            }
            cy += step as f64;
        }
        (inside > 0).then(|| full as f64 / inside as f64)
    }
}

/// The x where the closed polygon's edges cross the line at height `y`
/// (half-open in y, as the even-odd test counts them), sorted.
fn row_crossings(poly: &[DVec2], y: f64, out: &mut Vec<f64>) {
    out.clear();
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a.y > y) != (b.y > y) {
            out.push(a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y));
        }
    }
    out.sort_unstable_by(f64::total_cmp);
}
