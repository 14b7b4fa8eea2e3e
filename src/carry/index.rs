//! Spatial indexes of the carry: a polygon's edges in a grid ([`EdgeGrid`])
//! and a slice's loops by bounding box ([`BoxIndex`]).

use std::collections::HashMap;

use super::*;

/// A polygon's edges bucketed in a grid of cells twice the query distance,
/// so "is `q` within `tol` of the outline?" looks at a few edges instead
/// of all of them (outlines may have thousands of feature points).
pub(super) struct EdgeGrid<'a> {
    poly: &'a [DVec2],
    cell: f64,
    buckets: HashMap<(i64, i64), Vec<u32>>,
    /// Small outlines are not bucketed: their kept edges are all scanned.
    small: Option<Vec<u32>>,
}

impl EdgeGrid<'_> {
    /// Outlines up to this many edges are scanned whole.
    const SMALL: usize = 48;
}

impl<'a> EdgeGrid<'a> {
    /// The edges `i` (from point `i` to `i + 1`) of `poly` with `keep(i)`,
    /// for queries within `tol`.
    pub(super) fn new(poly: &'a [DVec2], keep: impl Fn(usize) -> bool, tol: f64) -> Self {
        // (a degenerate tolerance puts every edge in one cell)
        let cell = if tol.is_finite() && tol > 0.0 {
            2.0 * tol
        } else {
            f64::MAX / 4.0
        };
        let mut buckets: HashMap<(i64, i64), Vec<u32>> = HashMap::new();
        let n = poly.len();
        if n <= Self::SMALL {
            return EdgeGrid {
                poly,
                cell,
                buckets,
                small: Some((0..n).filter(|&i| keep(i)).map(|i| i as u32).collect()),
            };
        }
        for i in (0..n).filter(|&i| keep(i)) {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            // samples every half cell: every point of the edge is within a
            // quarter cell of one, so a query's 3 × 3 cells reach it
            let steps = ((a.distance(b) / (0.5 * cell)).ceil() as usize).min(1 << 20);
            let mut last = None;
            for k in 0..=steps {
                let q = a.lerp(b, k as f64 / steps.max(1) as f64);
                let key = ((q.x / cell).floor() as i64, (q.y / cell).floor() as i64);
                if last != Some(key) {
                    let v = buckets.entry(key).or_default();
                    if v.last() != Some(&(i as u32)) {
                        v.push(i as u32);
                    }
                    last = Some(key);
                }
            }
        }
        EdgeGrid {
            poly,
            cell,
            buckets,
            small: None,
        }
    }

    /// Whether `q` lies within `tol` (at most the `tol` given to `new`) of a kept edge.
    pub(super) fn near(&self, q: DVec2, tol: f64) -> bool {
        self.near_from(q, tol, &mut 0)
    }

    /// [`near`](Self::near), for a run of queries along an outline that
    /// follows this one: a small outline's scan starts at the edge the last
    /// query hit (`hint`), so matching outlines cost one edge per query.
    pub(super) fn near_from(&self, q: DVec2, tol: f64, hint: &mut usize) -> bool {
        let n = self.poly.len();
        let hit = |e: u32| {
            let e = e as usize;
            segment_distance(q, self.poly[e], self.poly[(e + 1) % n]) <= tol
        };
        if let Some(all) = &self.small {
            let k = all.len();
            let start = (*hint).min(k.saturating_sub(1));
            for j in 0..k {
                let idx = (start + j) % k;
                if hit(all[idx]) {
                    *hint = idx;
                    return true;
                }
            }
            return false;
        }
        let (cx, cy) = (
            (q.x / self.cell).floor() as i64,
            (q.y / self.cell).floor() as i64,
        );
        for dy in -1..=1 {
            for dx in -1..=1 {
                if let Some(v) = self.buckets.get(&(cx + dx, cy + dy)) {
                    if v.iter().any(|&e| hit(e)) {
                        return true;
                    }
                }
            }
        }
        false
    }
}

/// The loops of a slice bucketed by bounding box, so a track looks only at
/// the loops near it (a perforated sheet has thousands of holes per slice).
pub(super) struct BoxIndex {
    cell: f64,
    buckets: HashMap<(i64, i64), Vec<u32>>,
    /// Loops too large to bucket (e.g. the outer outline): always candidates.
    large: Vec<u32>,
}

impl BoxIndex {
    /// Most cells a loop's box may cover before it counts as large.
    const MAX_CELLS: i64 = 256;

    pub(super) fn new(loops: &[PlaneLoop]) -> Self {
        let mut ext: Vec<f64> = loops
            .iter()
            .map(|l| (l.hi - l.lo).max_element())
            .filter(|e| e.is_finite() && *e > 0.0)
            .collect();
        let cell = if ext.is_empty() {
            1.0
        } else {
            let k = ext.len() / 2;
            *ext.select_nth_unstable_by(k, f64::total_cmp).1
        };
        let mut ix = BoxIndex {
            cell,
            buckets: HashMap::new(),
            large: Vec::new(),
        };
        for (i, l) in loops.iter().enumerate() {
            match ix.cells(l.lo, l.hi) {
                Some((x0, y0, x1, y1)) => {
                    for y in y0..=y1 {
                        for x in x0..=x1 {
                            ix.buckets.entry((x, y)).or_default().push(i as u32);
                        }
                    }
                }
                None => ix.large.push(i as u32),
            }
        }
        ix
    }

    pub(super) fn cells(&self, lo: DVec2, hi: DVec2) -> Option<(i64, i64, i64, i64)> {
        let f = |v: f64| (v / self.cell).floor();
        let (x0, y0, x1, y1) = (f(lo.x), f(lo.y), f(hi.x), f(hi.y));
        let span = (x1 - x0 + 1.0) * (y1 - y0 + 1.0);
        let ok = [x0, y0, x1, y1].iter().all(|v| v.is_finite())
            && span <= (Self::MAX_CELLS * Self::MAX_CELLS) as f64;
        ok.then_some((x0 as i64, y0 as i64, x1 as i64, y1 as i64))
    }

    /// The loops whose boxes may meet `[lo, hi]`, in index order.
    pub(super) fn near(&self, lo: DVec2, hi: DVec2, all: usize) -> Vec<usize> {
        let mut v: Vec<usize> = self.large.iter().map(|&i| i as usize).collect();
        match self.cells(lo, hi) {
            Some((x0, y0, x1, y1)) => {
                for y in y0..=y1 {
                    for x in x0..=x1 {
                        if let Some(b) = self.buckets.get(&(x, y)) {
                            v.extend(b.iter().map(|&i| i as usize));
                        }
                    }
                }
            }
            None => return (0..all).collect(),
        }
        v.sort_unstable();
        v.dedup();
        v
    }
}

/// Whether the boxes `[lo, hi]` and `[tlo, thi]` come within `tol` of each other.
pub(super) fn boxes_meet(lo: DVec2, hi: DVec2, tlo: DVec2, thi: DVec2, tol: f64) -> bool {
    lo.x <= thi.x + tol && hi.x >= tlo.x - tol && lo.y <= thi.y + tol && hi.y >= tlo.y - tol
}
