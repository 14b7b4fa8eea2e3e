//! Height-aware filtering of a slab's points before the 2D extraction.
//!
//! A slab of thickness T holds more than the mid-plane section: faces
//! parallel to the plane (a cap or a step inside the slab) and walls that
//! end inside the slab without reaching the mid-plane. Both pull the 2D
//! outline away from the mid-plane section. Given each point's height `h`
//! above the mid-plane, two local tests (within radius `r` of the point's
//! thinning cell) drop them:
//!
//! * **cap face**: the local heights have a standard deviation below
//!   `face_std · s_wall`, where `s_wall = (h_max − h_min)/√12` is the spread
//!   of a wall crossing the whole slab (a face's heights are concentrated
//!   within the noise), and a least-squares plane through them has no slope
//!   beyond [`SLOPE_Z`] standard errors (a face is flat);
//! * **shallow surface**: where the local heights are such a plane but with
//!   a slope `g` (a dome, a cap, a cylinder near its silhouette: the slab
//!   holds a band `T/|g|` wide whose mid-height contour is the section), the
//!   points whose plane height is beyond `|g| · r` — farther than `r` from
//!   where the plane crosses the mid-plane — are dropped, inside the surface
//!   and in the cells beside it where it meets a wall
//!   (`drop_off_surfaces`). A steep surface keeps its whole band, a shallow
//!   one a strip about `2r` wide along its crossing;
//! * **not crossing**: fewer than `cross_fraction` of the local points lie on
//!   one side of the mid-plane (the wall ends before reaching it);
//! * **beyond a face**: near a face lying wholly on one side of the
//!   mid-plane, the points farther out than the face where they make up
//!   most of their cell (a wall ending at the face; see
//!   `drop_beyond_faces`).
//!
//! The walls that cross the mid-plane remain; they carry the section.

use glam::DVec2;

use super::components::CURVE_SCATTER;
use super::refine::lane_sums;

/// What the filter did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SlabFilter {
    /// Points dropped as part of a face parallel to the plane.
    pub face_points: usize,
    /// Points dropped because their wall does not reach the mid-plane.
    pub non_crossing_points: usize,
    /// Points of a surface at a shallow angle to the plane farther from its
    /// mid-plane crossing than the neighbourhood radius.
    pub shallow_points: usize,
}

/// Flags the points to keep (see the module doc). `cell` is the size of the
/// cells the tests are evaluated on, `radius` the neighbourhood radius.
pub fn filter(
    points: &[DVec2],
    heights: &[f64],
    cell: f64,
    radius: f64,
    face_std: f64,
    cross_fraction: f64,
) -> (Vec<bool>, SlabFilter) {
    let n = points.len().min(heights.len());
    let mut keep = vec![true; n];
    let mut stats = SlabFilter::default();
    if n < 3 || cell.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return (keep, stats);
    }
    let points = &points[..n];
    let (hmin, hmax) = heights[..n]
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &h| {
            (a.min(h), b.max(h))
        });
    let s_wall = (hmax - hmin) / 12f64.sqrt();
    if s_wall.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return (keep, stats);
    }
    let mut face_heights: Vec<f64> = Vec::new();
    let cells = Cells::new(points, heights, cell);
    let r2 = radius * radius;
    // the disk around a centroid in cell row `row` reaches rows
    // `row - reach ..= row + reach`; per row offset, cursors into `key` at
    // the first cell at or after the disk's column span and the first one
    // past it (the span only moves forward as the cells are visited in
    // order, so the cursors do too)
    let reach = (radius / cells.cell).ceil().min(1e6) as u64 + 1;
    let mut lo_cur = vec![0usize; 2 * reach as usize + 1];
    let mut hi_cur = lo_cur.clone();
    // per cell: its centroid, and for a face cell lying wholly on one side
    // of the mid-plane its far edge (NaN otherwise; see `drop_beyond_faces`)
    let mut centroid = vec![DVec2::ZERO; cells.key.len()];
    let mut face_level = vec![f64::NAN; cells.key.len()];
    // per cell: the plane of a surface rising across the mid-plane (see
    // below), for `drop_off_surfaces`
    let mut surface: Vec<Option<PlaneFit>> = Vec::new();
    surface.resize_with(cells.key.len(), || None);
    for ci in 0..cells.key.len() {
        let range = cells.start[ci] as usize..cells.start[ci + 1] as usize;
        let members = &cells.index[range.clone()];
        let mut c = DVec2::ZERO;
        for (&x, &y) in cells.x[range.clone()].iter().zip(&cells.y[range.clone()]) {
            c += DVec2::new(x, y);
        }
        let c = c / members.len() as f64;
        centroid[ci] = c;
        // every point within `radius` of the centroid: the sums of a
        // least-squares plane h = a + g·(p − c) through them
        let mut m = [0.0f64; 11];
        let (x0, y0) = cells.cell_xy(c - DVec2::splat(radius));
        let (x1, y1) = cells.cell_xy(c + DVec2::splat(radius));
        let row = cells.key[ci] >> 32;
        for r in y0..=y1 {
            let Some(d) = (r + reach).checked_sub(row).filter(|&d| d <= 2 * reach) else {
                continue;
            };
            let d = d as usize;
            let (from, to) = (r << 32 | x0, r << 32 | x1);
            let a = &mut lo_cur[d];
            while *a < cells.key.len() && cells.key[*a] < from {
                *a += 1;
            }
            let b = &mut hi_cur[d];
            *b = (*b).max(*a);
            while *b < cells.key.len() && cells.key[*b] <= to {
                *b += 1;
            }
            let span = cells.start[*a] as usize..cells.start[*b] as usize;
            let xs = &cells.x[span.clone()];
            let ys = &cells.y[span.clone()][..xs.len()];
            let hs = &cells.h[span][..xs.len()];
            // branch-free, in interleaved partial sums: about half the
            // points of the span are in
            let dm = lane_sums::<11, 2>(xs.len(), |j| {
                let (dx, dy, h) = (xs[j] - c.x, ys[j] - c.y, hs[j]);
                let w = if dx * dx + dy * dy <= r2 { 1.0 } else { 0.0 };
                let up = if h > 0.0 { w } else { 0.0 };
                let (wx, wy, wh) = (w * dx, w * dy, w * h);
                [
                    w,
                    wx,
                    wy,
                    wx * dx,
                    wx * dy,
                    wy * dy,
                    wh,
                    wh * h,
                    wh * dx,
                    wh * dy,
                    up,
                ]
            });
            for (acc, v) in m.iter_mut().zip(dm) {
                *acc += v;
            }
        }
        let (cnt, above) = (m[0], m[10]);
        let (cnt, above) = (cnt as usize, above as usize);
        if cnt < 3 {
            continue;
        }
        let mean = m[6] / cnt as f64;
        let std = (m[7] / cnt as f64 - mean * mean).max(0.0).sqrt();
        let minority = above.min(cnt - above) as f64 / cnt as f64;
        let fit = PlaneFit::new(&m);
        let sloped = fit.as_ref().is_some_and(|f| f.significant);
        let (drop, face) = if std < face_std * s_wall && !sloped {
            (true, true)
        } else if minority < cross_fraction {
            (true, false)
        } else {
            (false, false)
        };
        if face && minority < cross_fraction {
            // the face's far edge: its mean height one spread farther out
            face_level[ci] = if mean < 0.0 { mean - std } else { mean + std };
        }
        if drop {
            for &i in members {
                keep[i as usize] = false;
            }
            if face {
                stats.face_points += members.len();
                face_heights.extend_from_slice(&cells.h[range]);
            } else {
                stats.non_crossing_points += members.len();
            }
            continue;
        }
        // A surface (heights a plane within `face_std` of a crossing wall's
        // spread) rising across the mid-plane: its section is where the
        // plane crosses it. Keep the points within `radius` of that
        // crossing (fitted height within |slope| · radius of zero): the
        // whole band of a steep surface, a strip along the mid-height
        // contour of a shallow one, whose band is otherwise wider than the
        // wall the later steps expect.
        if let Some(f) = fit.filter(|f| f.significant && f.residual < face_std * s_wall) {
            let within = f.slope.length() * radius;
            for (j, &i) in members.iter().enumerate() {
                let d = DVec2::new(cells.x[range.start + j], cells.y[range.start + j]) - c;
                if f.height(d).abs() > within {
                    keep[i as usize] = false;
                    stats.shallow_points += 1;
                }
            }
            surface[ci] = Some(f);
        }
    }
    drop_off_surfaces(&cells, &centroid, &surface, radius, &mut keep, &mut stats);
    // Face remnants: the cells where a face meets a wall hold both and are
    // kept whole above; drop from every kept cell the points at the heights
    // of the detected faces (histogram bins holding at least 5 % of the face
    // points, ± 2 bins). A wall loses only that thin height band.
    if face_heights.len() >= 50.max(n / 100) {
        let bins = 50usize;
        let w = (hmax - hmin) / bins as f64;
        let bin = |h: f64| (((h - hmin) / w) as usize).min(bins - 1);
        let mut hist = vec![0usize; bins];
        for &h in &face_heights {
            hist[bin(h)] += 1;
        }
        let mut level = vec![false; bins];
        for (b, &count) in hist.iter().enumerate() {
            if count * 20 >= face_heights.len() {
                let hi = (b + 2).min(bins - 1);
                level[b.saturating_sub(2)..=hi].fill(true);
            }
        }
        for i in 0..n {
            if keep[i] && level[bin(heights[i])] {
                keep[i] = false;
                stats.face_points += 1;
            }
        }
    }
    drop_beyond_faces(
        &cells,
        &centroid,
        &face_level,
        2.0 * radius,
        &mut keep,
        &mut stats,
    );
    (keep, stats)
}

/// Standard errors a neighbourhood's height slope must exceed for it to be
/// a surface at a shallow angle to the plane rather than a face parallel to
/// it: the plane fit's explained sum of squares against `SLOPE_Z²` times the
/// residual variance (a flat face exceeds it by chance in about 1 % of its
/// neighbourhoods).
const SLOPE_Z: f64 = 3.0;

/// A least-squares plane `h = mean + slope·(d − at)` through the heights of
/// a neighbourhood (`d` a point's offset from the cell's centroid).
struct PlaneFit {
    /// Mean offset of the neighbourhood's points from the centroid.
    at: DVec2,
    /// Mean height.
    mean: f64,
    /// Height gradient.
    slope: DVec2,
    /// Whether the slope is beyond [`SLOPE_Z`] standard errors.
    significant: bool,
    /// Residual standard deviation of the heights about the plane.
    residual: f64,
}

impl PlaneFit {
    /// The fit from the sums `m` of [`filter`] (count, Σx, Σy, Σx², Σxy,
    /// Σy², Σh, Σh², Σxh, Σyh); `None` for fewer than four points or no
    /// extent. A face parallel to the plane is flat within its noise; a
    /// surface meeting the plane at a shallow angle (a dome, the side of a
    /// cylinder near its silhouette) has heights as concentrated as a
    /// face's in a small neighbourhood but rises steadily across it. `None`
    /// too where the points lie along a curve rather than over an area (the
    /// covariance's eigenvalue ratio below [`CURVE_SCATTER`], the test
    /// `components` tells curves from clutter with).
    fn new(m: &[f64; 11]) -> Option<PlaneFit> {
        let n = m[0];
        if n < 4.0 {
            return None;
        }
        let at = DVec2::new(m[1], m[2]) / n;
        let mean = m[6] / n;
        let cxx = m[3] - m[1] * at.x;
        let cxy = m[4] - m[1] * at.y;
        let cyy = m[5] - m[2] * at.y;
        let cxh = m[8] - m[1] * mean;
        let cyh = m[9] - m[2] * mean;
        let chh = (m[7] - m[6] * mean).max(0.0);
        // the points must cover an area: along a curve (a wall's band, one
        // scan line) the heights say nothing of a slope across it, and a
        // scan line crossing a wall obliquely rises along it like a slope
        let det = cxx * cyy - cxy * cxy;
        let half = 0.5 * (cxx + cyy);
        let root = (0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy).sqrt();
        let (big, small) = (half + root, half - root);
        if big.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) || small < CURVE_SCATTER * big
        {
            return None;
        }
        let gx = (cyy * cxh - cxy * cyh) / det;
        let gy = (cxx * cyh - cxy * cxh) / det;
        let (slope, dof) = (DVec2::new(gx, gy), 3.0);
        let explained = (slope.x * cxh + slope.y * cyh).clamp(0.0, chh);
        let variance = (chh - explained) / (n - dof);
        Some(PlaneFit {
            at,
            mean,
            slope,
            significant: explained > 0.0 && explained > SLOPE_Z * SLOPE_Z * variance,
            residual: variance.max(0.0).sqrt(),
        })
    }

    /// The plane's height at offset `d` from the cell's centroid.
    fn height(&self, d: DVec2) -> f64 {
        self.mean + self.slope.dot(d - self.at)
    }
}

/// Where a surface at a shallow angle meets a wall (the shoulder at the end
/// of a cylinder seen near its silhouette), the neighbourhoods hold both,
/// their heights are no plane, and [`filter`] keeps them whole: the
/// surface's points there, far from its crossing, would widen the wall's
/// band into a lump at the corner. Drop from every other cell within
/// `radius` of a surface cell the kept points lying on that surface (height
/// within three residual deviations of its plane) where the plane is
/// farther than `radius` from its crossing, as [`filter`] does inside the
/// surface. A wall's point lies on the plane only by chance, at a rate of
/// about six residual deviations over the slab's height.
fn drop_off_surfaces(
    cells: &Cells,
    centroid: &[DVec2],
    surface: &[Option<PlaneFit>],
    radius: f64,
    keep: &mut [bool],
    stats: &mut SlabFilter,
) {
    if surface.iter().all(Option::is_none) {
        return;
    }
    let reach = (radius / cells.cell).ceil().min(1e6) as u64 + 1;
    let r2 = radius * radius;
    let mut near: Vec<usize> = Vec::new();
    for ci in 0..cells.key.len() {
        if surface[ci].is_some() {
            continue;
        }
        let range = cells.start[ci] as usize..cells.start[ci + 1] as usize;
        let members = &cells.index[range.clone()];
        if !members.iter().any(|&i| keep[i as usize]) {
            continue;
        }
        near.clear();
        cells.for_each_near(ci, reach, |cj| {
            if surface[cj].is_some() && centroid[cj].distance_squared(centroid[ci]) <= r2 {
                near.push(cj);
            }
        });
        if near.is_empty() {
            continue;
        }
        for (j, &i) in members.iter().enumerate() {
            if !keep[i as usize] {
                continue;
            }
            let p = DVec2::new(cells.x[range.start + j], cells.y[range.start + j]);
            let h = cells.h[range.start + j];
            let off = near.iter().any(|&cj| {
                let Some(f) = &surface[cj] else {
                    return false;
                };
                let on = f.height(p - centroid[cj]);
                (h - on).abs() <= 3.0 * f.residual && on.abs() > f.slope.length() * radius
            });
            if off {
                keep[i as usize] = false;
                stats.shallow_points += 1;
            }
        }
    }
}

/// Walls ending at a face beside the mid-plane (a leg's outer walls under a
/// hole's bottom, the larger cylinder under a step): the wall's cells next
/// to the face are kept when their neighbourhood reaches the crossing wall
/// beside them, and the face band drops only the heights of the face, so the
/// wall's points farther from the mid-plane than the face remain and can
/// join the sections on both sides of it (clean `l_bracket` along z, the
/// slab at the hole's bottom: one loop instead of two).
///
/// A face here is a face cell lying wholly on one side of the mid-plane
/// whose eight neighbouring cells all hold points (an area: a line of cells
/// along a wall, where one scan line can make the heights look like a
/// face's, is not one); its far edge is its mean height one spread farther
/// from the mid-plane (`face_level`, NaN for other cells). In a kept cell
/// within `within` of such faces, the points beyond all of them (below the
/// lowest far edge, above the highest) go — when they are at least half of
/// the cell's kept points: the cell is the wall's end under the face. A
/// wall crossing the slab beside a face keeps its few points that scatter
/// beyond it.
fn drop_beyond_faces(
    cells: &Cells,
    centroid: &[DVec2],
    face_level: &[f64],
    within: f64,
    keep: &mut [bool],
    stats: &mut SlabFilter,
) {
    // only faces that are areas: a cell whose eight neighbours all hold
    // points (a line of cells along a wall, where a scan line can make the
    // heights look like a face's, is not one); tested only for the faces
    // near a candidate cell
    let occupied = |row: u64, col: u64| cells.key.binary_search(&(row << 32 | col)).is_ok();
    // per cell: 0 not tested yet, 1 an area, 2 not
    let mut is_area = vec![0u8; cells.key.len()];
    let mut area = |ci: usize| {
        if is_area[ci] == 0 {
            let (row, col) = cells.row_col(ci);
            let inner = row > 0
                && col > 0
                && (row - 1..=row + 1).all(|r| (col - 1..=col + 1).all(|c| occupied(r, c)));
            is_area[ci] = if inner { 1 } else { 2 };
        }
        is_area[ci] == 1
    };
    // the faces nearest to the mid-plane on each side (area or not): a
    // point no farther out is beyond no face
    let (mut near_lo, mut near_hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for &m in face_level.iter().filter(|m| !m.is_nan()) {
        if m < 0.0 {
            near_lo = near_lo.max(m);
        } else {
            near_hi = near_hi.min(m);
        }
    }
    if near_lo == f64::NEG_INFINITY && near_hi == f64::INFINITY {
        return;
    }
    let reach = (within / cells.cell).ceil().min(1e6) as u64 + 1;
    let w2 = within * within;
    for ci in 0..cells.key.len() {
        let range = cells.start[ci] as usize..cells.start[ci + 1] as usize;
        let members = &cells.index[range.clone()];
        let hs = &cells.h[range];
        // a cell whose kept points are not mostly beyond the nearest faces
        // is not mostly beyond the faces near it either
        let (mut kept, mut out) = (0usize, 0usize);
        for (&i, &h) in members.iter().zip(hs) {
            if keep[i as usize] {
                kept += 1;
                out += (h < near_lo || h > near_hi) as usize;
            }
        }
        if out == 0 || 2 * out < kept {
            continue;
        }
        // the faces within `within`: the lowest below and the highest
        // above the mid-plane
        let (mut lo, mut hi): (Option<f64>, Option<f64>) = (None, None);
        cells.for_each_near(ci, reach, |cj| {
            let m = face_level[cj];
            if m.is_nan() || centroid[cj].distance_squared(centroid[ci]) > w2 || !area(cj) {
                return;
            }
            if m < 0.0 {
                lo = Some(lo.map_or(m, |l| l.min(m)));
            } else {
                hi = Some(hi.map_or(m, |h| h.max(m)));
            }
        });
        let beyond = |h: f64| lo.is_some_and(|l| h < l) || hi.is_some_and(|u| h > u);
        let out = members
            .iter()
            .zip(hs)
            .filter(|&(&i, &h)| keep[i as usize] && beyond(h))
            .count();
        if 2 * out < kept {
            continue;
        }
        for (&i, &h) in members.iter().zip(hs) {
            let i = i as usize;
            if keep[i] && beyond(h) {
                keep[i] = false;
                stats.non_crossing_points += 1;
            }
        }
    }
}

/// The points sorted by square cell (row by row; within a cell by index;
/// one radix sort), coordinates and heights copied in that order so
/// that a row's run of cells is one contiguous stretch, and the non-empty
/// cells' keys.
struct Cells {
    origin: DVec2,
    cell: f64,
    /// `row << 32 | column` of each non-empty cell, ascending.
    key: Vec<u64>,
    /// `start[c]..start[c + 1]`: cell `c`'s stretch of the arrays below.
    start: Vec<u32>,
    index: Vec<u32>,
    x: Vec<f64>,
    y: Vec<f64>,
    h: Vec<f64>,
}

impl Cells {
    fn new(points: &[DVec2], heights: &[f64], cell: f64) -> Cells {
        // the cells of a `Grid` over the points (coarser where a sparse
        // slice spans a large box)
        let (origin, hi) = super::grid::bounds(points);
        let cell = super::grid::capped_cell((hi - origin).max(DVec2::ZERO), cell, points.len());
        let mut c = Cells {
            origin,
            cell,
            key: Vec::new(),
            start: Vec::new(),
            index: Vec::new(),
            x: Vec::new(),
            y: Vec::new(),
            h: Vec::new(),
        };
        // the points sorted by (cell, index), cells row by row: an LSD radix
        // sort of `cell << 32 | index` on the cell bits (stable, from index
        // order), O(n) whatever the number of cells (a counting array over
        // the grid's cells would be up to 16 entries per point, mostly empty
        // where the points lie along walls)
        let ext = (hi - origin).max(DVec2::ZERO);
        let nx = ((ext.x / cell).floor() as usize + 1).max(1);
        let ny = ((ext.y / cell).floor() as usize + 1).max(1);
        let n = points.len();
        let mut sorted: Vec<u64> = points
            .iter()
            .enumerate()
            .map(|(i, &p)| {
                let (x, y) = c.cell_xy(p);
                let g = (y as usize).min(ny - 1) * nx + (x as usize).min(nx - 1);
                (g as u64) << 32 | i as u64
            })
            .collect();
        super::grid::radix_sort_high(&mut sorted, (nx * ny - 1) as u64);
        (c.index, c.x, c.y, c.h) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        let mut last = u64::MAX;
        for (j, &e) in sorted.iter().enumerate() {
            let (g, i) = (e >> 32, e as u32);
            if g != last {
                let g = g as usize;
                c.key.push(((g / nx) as u64) << 32 | (g % nx) as u64);
                c.start.push(c.index.len() as u32);
                last = g as u64;
            }
            // the gather of `grid::gather`, into four arrays at once
            if let Some(&a) = sorted.get(j + super::grid::GATHER_AHEAD) {
                super::grid::prefetch_item(points, a as u32 as usize);
                super::grid::prefetch_item(heights, a as u32 as usize);
            }
            let (p, h) = (points[i as usize], heights[i as usize]);
            c.index.push(i);
            c.x.push(p.x);
            c.y.push(p.y);
            c.h.push(h);
        }
        c.start.push(n as u32);
        c
    }

    /// The row and column of cell `ci` (its key is `row << 32 | col`).
    fn row_col(&self, ci: usize) -> (u64, u64) {
        (self.key[ci] >> 32, self.key[ci] & 0xffff_ffff)
    }

    /// Calls `f` with every non-empty cell within `reach` rows and columns
    /// of cell `ci` (itself included), row by row.
    fn for_each_near(&self, ci: usize, reach: u64, mut f: impl FnMut(usize)) {
        let (row, col) = self.row_col(ci);
        for r in row.saturating_sub(reach)..=row + reach {
            let from = r << 32 | col.saturating_sub(reach);
            let to = r << 32 | (col + reach).min(u32::MAX as u64);
            let a = self.key.partition_point(|&k| k < from);
            for cj in a..self.key.len() {
                if self.key[cj] > to {
                    break;
                }
                f(cj);
            }
        }
    }

    /// Column and row of the cell holding `p` (clamped to the grid's
    /// quadrant and to 32 bits).
    fn cell_xy(&self, p: DVec2) -> (u64, u64) {
        let q = (p - self.origin) / self.cell;
        let f = |v: f64| (v.max(0.0) as u64).min(u32::MAX as u64);
        (f(q.x), f(q.y))
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::Rng;
    use super::*;

    #[test]
    fn cap_face_and_short_walls_are_dropped() {
        let mut rng = Rng::new(9);
        let mut pts = Vec::new();
        let mut hs = Vec::new();
        // a wall crossing the slab along x = 0
        for _ in 0..3000 {
            pts.push(DVec2::new(rng.normal() * 0.05, rng.uniform() * 50.0));
            hs.push(rng.uniform() - 0.5);
        }
        // a wall along x = 20 ending below the mid-plane
        for _ in 0..1000 {
            pts.push(DVec2::new(20.0 + rng.normal() * 0.05, rng.uniform() * 50.0));
            hs.push(-0.5 + 0.3 * rng.uniform());
        }
        // a cap face between them at h = -0.2
        for _ in 0..20000 {
            pts.push(DVec2::new(1.0 + rng.uniform() * 18.0, rng.uniform() * 50.0));
            hs.push(-0.2 + 0.05 * rng.normal());
        }
        let (keep, st) = filter(&pts, &hs, 0.3, 0.5, 0.35, 0.05);
        let kept_wall = (0..3000).filter(|&i| keep[i]).count();
        let kept_short = (3000..4000).filter(|&i| keep[i]).count();
        let kept_face = (4000..24000).filter(|&i| keep[i]).count();
        // the wall keeps all but the thin height band at the face level
        assert!(kept_wall > 2000, "{kept_wall}");
        assert!(kept_short < 50, "{kept_short}");
        assert!(kept_face < 500, "{kept_face}");
        assert!(st.face_points > 19000);
    }

    /// A cylinder of radius 10 (axis along y) cut by a slab of thickness 1
    /// at height 9.5 above its axis, where the surface meets the plane at
    /// about 18°: the slab holds a band 2.4 wide on each side whose heights
    /// are as concentrated as a face's in a small neighbourhood. The
    /// section is the two lines x = ±√(100 − 9.5²) = ±3.12; the filter
    /// keeps a strip along each instead of dropping the band as a face, and
    /// drops the rest of the band.
    #[test]
    fn a_shallow_surface_keeps_its_mid_plane_crossing() {
        let mut rng = Rng::new(21);
        let (r, mid, t) = (10.0f64, 9.5f64, 1.0f64);
        let cross = (r * r - mid * mid).sqrt();
        let (mut pts, mut hs) = (Vec::new(), Vec::new());
        while pts.len() < 30000 {
            let x = (rng.uniform() * 2.0 - 1.0) * 4.5;
            let z = (r * r - x * x).sqrt() + 0.01 * rng.normal();
            let h = z - mid;
            if h.abs() < t / 2.0 {
                pts.push(DVec2::new(x, rng.uniform() * 40.0));
                hs.push(h);
            }
        }
        let radius = 0.3;
        let (keep, st) = filter(&pts, &hs, 0.2, radius, 0.35, 0.05);
        let near = |p: &DVec2| (p.x.abs() - cross).abs() < 0.5 * radius;
        let near_total = pts.iter().filter(|p| near(p)).count();
        let near_kept = pts
            .iter()
            .zip(&keep)
            .filter(|(p, k)| **k && near(p))
            .count();
        let far_kept = pts
            .iter()
            .zip(&keep)
            .filter(|(p, k)| **k && (p.x.abs() - cross).abs() > 3.0 * radius)
            .count();
        assert!(
            near_kept * 10 > near_total * 9,
            "{near_kept} of {near_total}"
        );
        assert_eq!(far_kept, 0);
        // the flat top (|x| < 1, heights within 0.05 of 0.5) is a face
        assert!(
            st.face_points > 0 && st.face_points < pts.len() / 5,
            "{st:?}"
        );
    }
}
