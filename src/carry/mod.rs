//! Hole continuation across slices: a hole that an occluder hides in some
//! slices is carried over from the last slice that measured it.
//!
//! A slice alone cannot know about a hole whose walls have no point in its
//! slab. Its neighbours can. The writer passes every record, in slice
//! order, through one [`HoleCarry`], which follows each well-measured hole
//! from slice to slice (a *track*) and acts when the hole stops being
//! measured:
//!
//! * A track restores nothing until its hole has been measured well in two
//!   slices in a row with the same outline (one odd loop is not carried).
//! * A hole whose walls are measured over less than
//!   [`CarryParams::replace_below`] of the track's perimeter, and whose
//!   measured points lie on the track's outline, is replaced by the track's
//!   loop (the slice's own gap fill had too little to go on).
//! * A hole missing from a slice is carried into it only when the hole was
//!   disappearing into an occlusion — the slice before measured it in part,
//!   or it was already being carried — and the slice itself has no evidence
//!   against it: the hole's outline lies inside the slice's material (an odd
//!   number of the slice's loops contain it), no loop of the slice comes
//!   within the matching tolerance of it, and almost no point of the slab
//!   lies inside it ([`Occupancy`]; a scanned bottom face ends the track).
//!   A hole whose walls stay fully measured up to the slice where they stop
//!   has ended, and is not carried.
//!
//! A carried or replaced loop says so in its record (`carried`): the slice
//! it comes from and the fraction of it measured in this slice. Nothing else
//! of the record changes.
//!
//! The writer runs one continuation forward over the records it writes,
//! and, for each record, a fresh one backward over the [`LOOK_AHEAD`]
//! records after it (it holds them back that long), so a hole hidden in the
//! slices before the ones that measure it is restored too, up to
//! [`LOOK_AHEAD`] slices back. Loops one continuation carried are not
//! measurements for the other.
//!
//! This is pure code on records: no I/O, no threads. The forward state
//! between slices ([`HoleCarry::state`]) is small (one loop per open track)
//! and is saved in the journal, so a resumed run continues it exactly.

use std::collections::HashMap;

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::geometry::grid::bounds;
use crate::geometry::hull::{contains, outline_distance, segment_distance, signed_area};
use crate::record::{CarriedFrom, LoopRecord, SliceRecord};
use crate::slicing::SliceFrame;
use crate::{Error, Result};

/// Tuning of the hole continuation. `Default` serves every scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CarryParams {
    /// Whether holes are carried at all (`xsect run --no-carry-holes`).
    pub enabled: bool,
    /// A hole whose gaps cover less than `1 - good_above` of its own
    /// outline starts a track; it renews its track when its measured walls
    /// also come within the matching tolerance of at least this fraction
    /// of the track's outline (by length: its *coverage* of the track).
    pub good_above: f64,
    /// A matched hole whose coverage is below this is replaced by the
    /// track's loop.
    pub replace_below: f64,
    /// So is one with more coverage (short of `good_above`) whose outline
    /// (gap fills and chords included) strays from the outline of a track
    /// measured all round farther than this many times the 90th percentile
    /// of its measured points' distances from it ...
    pub fill_stray: f64,
    /// ... and farther than this fraction of the track's equivalent radius.
    pub fill_floor: f64,
    /// A carried hole may hold at most this fraction of occupied cells
    /// (of those at least two cells, or half its radius, inside its outline).
    pub max_fill: f64,
    /// Matching tolerance: the larger of this many ε (1/3: twice the
    /// median 6th-neighbour distance under the default ε factor of 6; ε
    /// itself, the extraction's neighbourhood, is far wider than the
    /// walls' scatter) ...
    pub tol_eps: f64,
    /// ... and this fraction of the track's equivalent radius.
    pub tol_radius: f64,
    /// Fraction of a loop's measured feature points that must lie within
    /// the tolerance of a track's outline for the loop to be that track's.
    pub match_fraction: f64,
}

impl Default for CarryParams {
    fn default() -> Self {
        CarryParams {
            enabled: true,
            good_above: 0.9,
            replace_below: 0.5,
            fill_stray: 4.0,
            fill_floor: 0.05,
            max_fill: 0.1,
            tol_eps: 1.0 / 3.0,
            tol_radius: 0.1,
            match_fraction: 0.8,
        }
    }
}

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

/// Slices the writer holds back so that a continuation can run backwards
/// into the slice it writes: a hole hidden in the slices before the ones
/// that measure it is restored up to this many slices back.
pub const LOOK_AHEAD: usize = 16;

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

/// A polygon's edges bucketed in a grid of cells twice the query distance,
/// so "is `q` within `tol` of the outline?" looks at a few edges instead
/// of all of them (outlines may have thousands of feature points).
struct EdgeGrid<'a> {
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
    fn new(poly: &'a [DVec2], keep: impl Fn(usize) -> bool, tol: f64) -> Self {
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
    fn near(&self, q: DVec2, tol: f64) -> bool {
        self.near_from(q, tol, &mut 0)
    }

    /// [`near`](Self::near), for a run of queries along an outline that
    /// follows this one: a small outline's scan starts at the edge the last
    /// query hit (`hint`), so matching outlines cost one edge per query.
    fn near_from(&self, q: DVec2, tol: f64, hint: &mut usize) -> bool {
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
struct BoxIndex {
    cell: f64,
    buckets: HashMap<(i64, i64), Vec<u32>>,
    /// Loops too large to bucket (e.g. the outer outline): always candidates.
    large: Vec<u32>,
}

impl BoxIndex {
    /// Most cells a loop's box may cover before it counts as large.
    const MAX_CELLS: i64 = 256;

    fn new(loops: &[PlaneLoop]) -> Self {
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

    fn cells(&self, lo: DVec2, hi: DVec2) -> Option<(i64, i64, i64, i64)> {
        let f = |v: f64| (v / self.cell).floor();
        let (x0, y0, x1, y1) = (f(lo.x), f(lo.y), f(hi.x), f(hi.y));
        let span = (x1 - x0 + 1.0) * (y1 - y0 + 1.0);
        let ok = [x0, y0, x1, y1].iter().all(|v| v.is_finite())
            && span <= (Self::MAX_CELLS * Self::MAX_CELLS) as f64;
        ok.then_some((x0 as i64, y0 as i64, x1 as i64, y1 as i64))
    }

    /// The loops whose boxes may meet `[lo, hi]`, in index order.
    fn near(&self, lo: DVec2, hi: DVec2, all: usize) -> Vec<usize> {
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
fn boxes_meet(lo: DVec2, hi: DVec2, tlo: DVec2, thi: DVec2, tol: f64) -> bool {
    lo.x <= thi.x + tol && hi.x >= tlo.x - tol && lo.y <= thi.y + tol && hi.y >= tlo.y - tol
}

fn perimeter(poly: &[DVec2]) -> f64 {
    let n = poly.len();
    (0..n).map(|i| poly[i].distance(poly[(i + 1) % n])).sum()
}

/// A loop of the current slice in its plane coordinates.
struct PlaneLoop {
    poly: Vec<DVec2>,
    /// Per feature point: whether it was measured (not put in a gap).
    measured: Vec<bool>,
    /// Length of the outline between measured feature points.
    measured_len: f64,
    /// Per edge (feature point i to i + 1): whether it was measured.
    edge_measured: Vec<bool>,
    lo: DVec2,
    hi: DVec2,
}

impl PlaneLoop {
    fn of(l: &LoopRecord, frame: &SliceFrame) -> Self {
        let poly: Vec<DVec2> = l
            .feature_points
            .iter()
            .map(|p| frame.project(DVec3::from_array(*p)))
            .collect();
        let n = poly.len();
        let mut measured = vec![true; n];
        // edge i runs from feature point i to i + 1; a gap's edges are not measured
        let mut edge_measured = vec![true; n];
        for g in &l.gaps {
            for k in 0..=g.inserted {
                if n > 0 {
                    edge_measured[(g.after_feature + k) % n] = false;
                }
                if k > 0 && n > 0 {
                    measured[(g.after_feature + k) % n] = false;
                }
            }
        }
        let measured_len = (0..n)
            .filter(|&i| edge_measured[i])
            .map(|i| poly[i].distance(poly[(i + 1) % n]))
            .sum();
        let (lo, hi) = bounds(&poly);
        PlaneLoop {
            poly,
            measured,
            measured_len,
            edge_measured,
            lo,
            hi,
        }
    }

    /// Fraction of the loop's own outline, by length, that was measured.
    fn measured_fraction(&self) -> f64 {
        let own = perimeter(&self.poly);
        if own > 0.0 {
            self.measured_len / own
        } else {
            0.0
        }
    }

    /// Farthest distance of the loop's outline (every edge, sampled: a
    /// flagged gap fill, or a chord that closed a partial arc) from
    /// `track`'s outline.
    fn stray_distance(&self, track: &[DVec2]) -> f64 {
        let n = self.poly.len();
        let mut worst = 0.0f64;
        for i in 0..n {
            let (a, b) = (self.poly[i], self.poly[(i + 1) % n]);
            for k in 0..8 {
                worst = worst.max(outline_distance(track, a.lerp(b, k as f64 / 8.0)));
            }
        }
        worst
    }

    /// Fraction of this (track) loop's outline, by length, within `tol` of
    /// `other`'s measured edges: how much of the hole `other` saw.
    fn covered_by(&self, other: &PlaneLoop, tol: f64) -> f64 {
        let grid = EdgeGrid::new(&other.poly, |e| other.edge_measured[e], tol);
        let n = self.poly.len();
        let (mut near, mut all) = (0.0, 0.0);
        let mut hint = 0;
        for i in 0..n {
            let (a, b) = (self.poly[i], self.poly[(i + 1) % n]);
            let w = a.distance(b);
            all += w;
            if grid.near_from(a.lerp(b, 0.5), tol, &mut hint) {
                near += w;
            }
        }
        if all > 0.0 {
            near / all
        } else {
            0.0
        }
    }

    /// The 90th percentile of the measured feature points' distances from
    /// `track`'s outline: how closely this slice's walls follow it.
    fn measured_deviation(&self, track: &[DVec2]) -> f64 {
        let mut d: Vec<f64> = self
            .poly
            .iter()
            .zip(&self.measured)
            .filter(|(_, m)| **m)
            .map(|(p, _)| outline_distance(track, *p))
            .collect();
        if d.is_empty() {
            return 0.0;
        }
        let k = (d.len() * 9 / 10).min(d.len() - 1);
        *d.select_nth_unstable_by(k, f64::total_cmp).1
    }

    /// Fraction of measured feature points within `tol` of `track`'s outline.
    fn near_fraction(&self, track: &[DVec2], tol: f64) -> f64 {
        let grid = EdgeGrid::new(track, |_| true, tol);
        let (mut near, mut all) = (0usize, 0usize);
        let mut hint = 0;
        for (p, m) in self.poly.iter().zip(&self.measured) {
            if *m {
                all += 1;
                if grid.near_from(*p, tol, &mut hint) {
                    near += 1;
                }
            }
        }
        if all == 0 {
            0.0
        } else {
            near as f64 / all as f64
        }
    }
}

/// How a track left its last slice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
enum TrackState {
    /// Measured well in the last slice.
    Measured,
    /// Measured in part, or carried: a missing hole is carried on.
    Fading,
}

/// One hole followed across slices.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Track {
    /// The last well-measured loop, as written in `from_slice`.
    shape: LoopRecord,
    /// Slice the shape was measured in.
    from_slice: u64,
    /// That slice's mid-plane height (`dot(origin, normal)`).
    from_height: f64,
    state: TrackState,
    /// Measured well in two slices in a row with the same outline: only
    /// then does the track restore anything (one odd loop is not carried).
    confirmed: bool,
}

impl Track {
    /// The shape moved onto the plane at height `h` (along `normal`).
    fn moved(&self, normal: DVec3, h: f64) -> LoopRecord {
        let d = normal * (h - self.from_height);
        let mv = |p: &[f64; 3]| (DVec3::from_array(*p) + d).to_array();
        let mut l = self.shape.clone();
        l.feature_points = l.feature_points.iter().map(mv).collect();
        l.control_points = l.control_points.iter().map(mv).collect();
        l.points = 0;
        l
    }
}

/// The hole continuation over a run's records, in slice order.
#[derive(Debug, Clone)]
pub struct HoleCarry {
    params: CarryParams,
    tracks: Vec<Track>,
}

impl HoleCarry {
    /// A continuation with no tracks yet.
    pub fn new(params: CarryParams) -> Self {
        HoleCarry {
            params,
            tracks: Vec::new(),
        }
    }

    /// The state to save in the journal (JSON bytes).
    pub fn state(&self) -> Vec<u8> {
        serde_json::to_vec(&self.tracks).unwrap_or_default()
    }

    /// Continues from a saved [`state`](Self::state) (empty: a fresh start).
    pub fn restore(params: CarryParams, state: &[u8]) -> Result<Self> {
        if state.is_empty() {
            return Ok(HoleCarry::new(params));
        }
        let tracks: Vec<Track> = serde_json::from_slice(state).map_err(|e| {
            Error::usage(
                format!("the journal's hole-continuation state cannot be read: {e}"),
                "rerun with --force to start the job again",
            )
        })?;
        Ok(HoleCarry { params, tracks })
    }

    /// Whether the continuation is on.
    pub fn enabled(&self) -> bool {
        self.params.enabled
    }

    /// A continuation with the same parameters and no tracks.
    pub fn fresh(&self) -> Self {
        HoleCarry::new(self.params.clone())
    }

    /// Open tracks (holes being followed).
    pub fn tracks(&self) -> usize {
        self.tracks.len()
    }

    /// Passes one record (the next in slice order): replaces or adds the
    /// loops the tracks restore, and updates the tracks. `occupancy` is the
    /// slab's point occupancy in the record's plane coordinates; without it
    /// no hole is carried into a slice where it is missing. Loops already
    /// carried (by another continuation) are not measurements: they match
    /// no track, and a track does not carry a hole onto one.
    pub fn apply(&mut self, rec: &mut SliceRecord, occupancy: Option<&Occupancy>) {
        let (replaced, added) = self.step(rec, occupancy);
        for (i, l) in replaced {
            rec.loops[i] = l;
        }
        rec.loops.extend(added);
    }

    /// Updates the tracks with one record as [`apply`](Self::apply) does,
    /// without changing the record.
    pub fn observe(&mut self, rec: &SliceRecord, occupancy: Option<&Occupancy>) {
        let _ = self.step(rec, occupancy);
    }

    /// The loops to replace (index, loop) and to add, and the updated tracks.
    fn step(
        &mut self,
        rec: &SliceRecord,
        occupancy: Option<&Occupancy>,
    ) -> (Vec<(usize, LoopRecord)>, Vec<LoopRecord>) {
        if !self.params.enabled {
            return (Vec::new(), Vec::new());
        }
        if rec.error.is_some() {
            // nothing known about this slice: the tracks cannot continue across it
            self.tracks.clear();
            return (Vec::new(), Vec::new());
        }
        let p = &self.params;
        let frame = rec.plane.frame();
        let normal = frame.normal;
        let h = frame.origin.dot(normal);
        let eps = rec.epsilon.max(0.0);
        let loops: Vec<PlaneLoop> = rec.loops.iter().map(|l| PlaneLoop::of(l, &frame)).collect();
        let mut taken = vec![false; loops.len()];
        let index = BoxIndex::new(&loops);
        let mut keep = Vec::with_capacity(self.tracks.len());
        let mut added = Vec::new();
        let mut replaced = Vec::new();
        let tracks = std::mem::take(&mut self.tracks);
        for mut t in tracks {
            // the plane coordinates do not depend on the height: the shape
            // is only moved onto this plane when it is written into it
            let tloop = PlaneLoop::of(&t.shape, &frame);
            let tpoly = &tloop.poly;
            if tpoly.len() < 3 {
                continue;
            }
            let area = signed_area(tpoly).abs();
            let radius = (area / std::f64::consts::PI).sqrt();
            let tol = (p.tol_eps * eps).max(p.tol_radius * radius);
            let (tlo, thi) = bounds(tpoly);
            // the slice's hole that is this track's, if any
            let mut best: Option<(usize, f64)> = None;
            let pad = DVec2::splat(tol);
            let nearby = index.near(tlo - pad, thi + pad, loops.len());
            for &i in &nearby {
                let l = &loops[i];
                if taken[i]
                    || !rec.loops[i].hole
                    || !rec.loops[i].closed
                    || rec.loops[i].carried.is_some()
                {
                    continue;
                }
                if !boxes_meet(l.lo, l.hi, tlo, thi, tol) {
                    continue;
                }
                let f = l.near_fraction(tpoly, tol);
                if f >= p.match_fraction && best.is_none_or(|(_, bf)| f > bf) {
                    best = Some((i, f));
                }
            }
            if let Some((i, _)) = best {
                taken[i] = true;
                let l = &loops[i];
                let m = tloop.covered_by(l, tol);
                if m >= p.good_above && l.measured_fraction() >= p.good_above {
                    t.shape.clone_from(&rec.loops[i]);
                    t.shape.carried = None;
                    t.from_slice = rec.slice;
                    t.from_height = h;
                    t.state = TrackState::Measured;
                    t.confirmed = true;
                } else if !t.confirmed {
                    continue; // seen well once only: not enough to go on
                } else {
                    // too little of it measured; or, against a track measured
                    // all round, an outline that leaves the track's farther
                    // than the measured walls stray, several times over (a
                    // fill or a chord across a bore the slices before saw round)
                    let stray = t.shape.gaps.is_empty() && {
                        let limit =
                            (p.fill_stray * l.measured_deviation(tpoly)).max(p.fill_floor * radius);
                        l.stray_distance(tpoly) > limit
                    };
                    if m < p.replace_below || stray {
                        let mut r = t.moved(normal, h);
                        r.points = rec.loops[i].points;
                        r.carried = Some(CarriedFrom {
                            slice: t.from_slice,
                            measured: m.min(1.0),
                        });
                        replaced.push((i, r));
                    }
                    t.state = TrackState::Fading;
                }
                keep.push(t);
                continue;
            }
            if t.state != TrackState::Fading || !t.confirmed {
                continue; // fully measured up to here: the hole ended
            }
            // missing: carry it only where nothing in this slice contradicts it
            let Some(centre) = centroid(tpoly) else {
                continue;
            };
            let depth = index
                .near(centre, centre, loops.len())
                .into_iter()
                .filter(|&i| {
                    let l = &loops[i];
                    rec.loops[i].closed && l.poly.len() >= 3 && contains(&l.poly, centre)
                })
                .count();
            if depth % 2 == 0 {
                continue; // not inside material
            }
            let tgrid = EdgeGrid::new(tpoly, |_| true, tol);
            let clear = nearby.iter().map(|&i| &loops[i]).all(|l| {
                !boxes_meet(l.lo, l.hi, tlo, thi, tol)
                    || l.poly.iter().all(|q| {
                        !boxes_meet(*q, *q, tlo, thi, tol)
                            || (!tgrid.near(*q, tol) && !contains(tpoly, *q))
                    })
            });
            if !clear {
                continue;
            }
            // the hole's own walls lie on its outline: look two cells inside it
            let empty = occupancy
                .and_then(|o| o.fill_inside(tpoly, (2.0 * o.cell()).min(0.5 * radius)))
                .is_some_and(|f| f <= p.max_fill);
            if !empty {
                continue;
            }
            let mut r = t.moved(normal, h);
            r.carried = Some(CarriedFrom {
                slice: t.from_slice,
                measured: 0.0,
            });
            added.push(r);
            keep.push(t);
        }
        // well-measured holes no track took start tracks of their own
        for (i, l) in loops.iter().enumerate() {
            let r = &rec.loops[i];
            if taken[i] || !r.hole || !r.closed || r.carried.is_some() || l.poly.len() < 3 {
                continue;
            }
            if l.measured_fraction() >= p.good_above {
                keep.push(Track {
                    shape: r.clone(),
                    from_slice: rec.slice,
                    from_height: h,
                    state: TrackState::Measured,
                    confirmed: false,
                });
            }
        }
        self.tracks = keep;
        (replaced, added)
    }
}

fn centroid(poly: &[DVec2]) -> Option<DVec2> {
    let n = poly.len();
    let (mut a, mut c) = (0.0, DVec2::ZERO);
    for i in 0..n {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        let w = p.perp_dot(q);
        a += w;
        c += (p + q) * w;
    }
    (a.abs() > 0.0).then(|| c / (3.0 * a))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{GapFill, GapSpan};
    use crate::record::PlaneRecord;

    fn circle(c: DVec2, r: f64, n: usize, z: f64) -> Vec<[f64; 3]> {
        (0..n)
            .map(|i| {
                let a = i as f64 / n as f64 * std::f64::consts::TAU;
                [c.x + r * a.cos(), c.y + r * a.sin(), z]
            })
            .collect()
    }

    fn ring(c: DVec2, r: f64, z: f64, hole: bool) -> LoopRecord {
        let fp = circle(c, r, 48, z);
        LoopRecord {
            closed: true,
            hole,
            degree: 3,
            knots: (0..52).map(|k| k as f64).collect(),
            control_points: fp.clone(),
            feature_points: fp,
            gaps: Vec::new(),
            points: 100,
            carried: None,
        }
    }

    /// The hole of [`ring`] with only `keep` of its 48 feature points measured:
    /// a straight span (one gap) closes the arc.
    fn arc(c: DVec2, r: f64, z: f64, keep: usize) -> LoopRecord {
        let mut l = ring(c, r, z, true);
        l.feature_points.truncate(keep);
        l.control_points.truncate(keep);
        l.gaps = vec![GapSpan {
            after_feature: keep - 1,
            length: 1.0,
            fill: GapFill::Straight,
            inserted: 0,
        }];
        l
    }

    fn record(k: u64, loops: Vec<LoopRecord>) -> SliceRecord {
        let z = k as f64 + 0.5;
        SliceRecord {
            slice: k,
            plane: PlaneRecord {
                origin: [0.0, 0.0, z],
                normal: [0.0, 0.0, 1.0],
                u: [1.0, 0.0, 0.0],
                v: [0.0, 1.0, 0.0],
            },
            range: [k as f64, k as f64 + 1.0],
            points: 1000,
            loops,
            outliers: 0,
            epsilon: 0.3,
            notes: Vec::new(),
            error: None,
        }
    }

    /// Points on every loop's outline, plus (optionally) a filled disc.
    fn occupancy(rec: &SliceRecord, disc: Option<(DVec2, f64)>) -> Occupancy {
        let mut pts: Vec<DVec2> = rec
            .loops
            .iter()
            .flat_map(|l| l.feature_points.iter().map(|p| DVec2::new(p[0], p[1])))
            .collect();
        if let Some((c, r)) = disc {
            let mut y = -r;
            while y <= r {
                let mut x = -r;
                while x <= r {
                    if x * x + y * y <= r * r {
                        pts.push(c + DVec2::new(x, y));
                    }
                    x += 0.1;
                }
                y += 0.1;
            }
        }
        Occupancy::of(&pts, rec.epsilon / 6.0).unwrap()
    }

    const HOLE: DVec2 = DVec2::new(30.0, -18.0);
    const OTHER: DVec2 = DVec2::new(-30.0, 18.0);

    /// A plate (outer r = 50) with two holes; `HOLE` is measured in full in
    /// slices 0–2, in part in slice 3 and not at all in 4–6; slice 7 is a
    /// hub (r = 12) only.
    fn occluded_plate(k: u64) -> SliceRecord {
        let z = k as f64 + 0.5;
        let outer = ring(DVec2::ZERO, 50.0, z, false);
        let other = ring(OTHER, 3.0, z, true);
        match k {
            0..=2 => record(k, vec![outer, other, ring(HOLE, 3.0, z, true)]),
            3 => record(k, vec![outer, other, arc(HOLE, 3.0, z, 10)]),
            4..=6 => record(k, vec![outer, other]),
            _ => record(k, vec![ring(DVec2::ZERO, 12.0, z, false)]),
        }
    }

    fn run(carry: &mut HoleCarry, k: u64, disc: Option<(DVec2, f64)>) -> SliceRecord {
        let mut r = occluded_plate(k);
        let o = occupancy(&r, disc);
        carry.apply(&mut r, Some(&o));
        r
    }

    /// A continuation that has passed slices `0..n` of [`occluded_plate`].
    fn through(n: u64) -> HoleCarry {
        let mut c = HoleCarry::new(CarryParams::default());
        for k in 0..n {
            run(&mut c, k, None);
        }
        c
    }

    fn carried(r: &SliceRecord) -> Vec<&LoopRecord> {
        r.loops.iter().filter(|l| l.carried.is_some()).collect()
    }

    #[test]
    fn an_occluded_hole_is_carried_until_the_material_ends() {
        let mut c = HoleCarry::new(CarryParams::default());
        for k in 0..3 {
            assert!(carried(&run(&mut c, k, None)).is_empty(), "slice {k}");
        }
        // slice 3: the partial arc is replaced by slice 2's loop
        let r = run(&mut c, 3, None);
        assert_eq!(r.loops.len(), 3);
        let l = carried(&r);
        assert_eq!(l.len(), 1);
        let from = l[0].carried.unwrap();
        assert_eq!(from.slice, 2);
        assert!(from.measured > 0.1 && from.measured < 0.3, "{from:?}");
        assert_eq!(l[0].feature_points.len(), 48);
        // slices 4–6: added, on the slice's own plane
        for k in 4..7 {
            let r = run(&mut c, k, None);
            let l = carried(&r);
            assert_eq!(l.len(), 1, "slice {k}");
            assert!(l[0].hole && l[0].closed);
            assert_eq!(l[0].carried.unwrap().measured, 0.0);
            for p in &l[0].feature_points {
                assert!((p[2] - (k as f64 + 0.5)).abs() < 1e-12);
                let d = DVec2::new(p[0], p[1]).distance(HOLE);
                assert!((d - 3.0).abs() < 1e-9);
            }
        }
        // slice 7: the hole would lie outside the hub: not carried, track ends
        assert!(carried(&run(&mut c, 7, None)).is_empty());
        assert_eq!(c.tracks(), 0);
    }

    #[test]
    fn a_hole_that_ends_fully_measured_is_not_carried() {
        let mut c = through(3);
        // slice 3 without the partial arc: the hole stopped after slice 2
        let mut r = record(
            3,
            vec![
                ring(DVec2::ZERO, 50.0, 3.5, false),
                ring(OTHER, 3.0, 3.5, true),
            ],
        );
        let o = occupancy(&r, None);
        c.apply(&mut r, Some(&o));
        assert_eq!(r.loops.len(), 2);
        assert!(carried(&r).is_empty());
    }

    #[test]
    fn points_inside_the_hole_end_the_track() {
        let mut c = through(4);
        // a scanned bottom face fills the hole in slice 4
        let r = run(&mut c, 4, Some((HOLE, 3.0)));
        assert!(carried(&r).is_empty());
        assert!(carried(&run(&mut c, 5, None)).is_empty());
        // and without an occupancy grid nothing is carried either
        let mut c = through(4);
        let mut r = occluded_plate(4);
        c.apply(&mut r, None);
        assert!(carried(&r).is_empty());
    }

    #[test]
    fn a_loop_near_the_hole_stops_the_carry() {
        let mut c = through(4);
        // a bigger, well-measured hole around the old one (a counterbore)
        let mut r = occluded_plate(4);
        r.loops.push(ring(HOLE, 5.0, 4.5, true));
        let o = occupancy(&r, None);
        c.apply(&mut r, Some(&o));
        assert!(carried(&r).is_empty());
    }

    #[test]
    fn disabled_changes_nothing() {
        let mut c = HoleCarry::new(CarryParams {
            enabled: false,
            ..CarryParams::default()
        });
        for k in 0..8 {
            let r = run(&mut c, k, None);
            assert_eq!(r, occluded_plate(k));
        }
    }

    #[test]
    fn saved_state_continues_exactly() {
        let mut whole = HoleCarry::new(CarryParams::default());
        let straight: Vec<SliceRecord> = (0..8).map(|k| run(&mut whole, k, None)).collect();
        for cut in 0..8 {
            let mut c = HoleCarry::new(CarryParams::default());
            let mut out: Vec<SliceRecord> = (0..cut).map(|k| run(&mut c, k, None)).collect();
            let mut c = HoleCarry::restore(CarryParams::default(), &c.state()).unwrap();
            out.extend((cut..8).map(|k| run(&mut c, k, None)));
            assert_eq!(out, straight, "cut at {cut}");
        }
        assert!(HoleCarry::restore(CarryParams::default(), b"not json").is_err());
    }

    #[test]
    fn a_failed_slice_ends_every_track() {
        let mut c = through(4);
        let mut f = occluded_plate(4);
        f.loops.clear();
        f.error = Some("failed".into());
        c.apply(&mut f, None);
        assert!(f.loops.is_empty());
        assert!(carried(&run(&mut c, 5, None)).is_empty());
    }

    #[test]
    fn a_hole_seen_well_once_is_not_carried() {
        let mut c = HoleCarry::new(CarryParams::default());
        let z = |k: u64| k as f64 + 0.5;
        let plate = |k: u64| vec![ring(DVec2::ZERO, 50.0, z(k), false)];
        let mut seq: Vec<SliceRecord> = Vec::new();
        let mut r0 = record(0, plate(0));
        r0.loops.push(ring(HOLE, 3.0, z(0), true));
        seq.push(r0);
        let mut r1 = record(1, plate(1));
        r1.loops.push(arc(HOLE, 3.0, z(1), 10));
        seq.push(r1);
        seq.extend((2..5).map(|k| record(k, plate(k))));
        for mut r in seq {
            let o = occupancy(&r, None);
            c.apply(&mut r, Some(&o));
            assert!(carried(&r).is_empty(), "slice {}", r.slice);
        }
    }

    #[test]
    fn a_partial_arc_closed_by_a_chord_is_replaced() {
        let mut c = through(3);
        // two thirds of the wall, closed by a chord that is not flagged as a gap
        let mut r = occluded_plate(3);
        let mut l = arc(HOLE, 3.0, 3.5, 32);
        l.gaps.clear();
        r.loops[2] = l;
        let o = occupancy(&r, None);
        c.apply(&mut r, Some(&o));
        let l = carried(&r);
        assert_eq!(l.len(), 1);
        assert_eq!(l[0].feature_points.len(), 48);
        let m = l[0].carried.unwrap().measured;
        assert!(m > 0.5 && m < 0.8, "{m}");
    }

    #[test]
    fn occupancy_counts_cells_inside_only() {
        let pts: Vec<DVec2> = (0..100).map(|i| DVec2::new(i as f64 * 0.1, 0.0)).collect();
        let o = Occupancy::of(&pts, 0.1).unwrap();
        let square = [
            DVec2::new(2.0, -1.0),
            DVec2::new(4.0, -1.0),
            DVec2::new(4.0, 1.0),
            DVec2::new(2.0, 1.0),
        ];
        let f = o.fill_inside(&square, 0.2).unwrap();
        assert!(f > 0.0 && f < 0.2, "{f}");
        assert!(o.fill_inside(&square, 1.5).is_none());
        assert!(Occupancy::of(&[], 0.1).is_none());
        assert!(Occupancy::of(&pts, f64::NAN).is_none());
    }
}
