//! Pass 2: route points into per-slice buffers and hand each slice to the
//! workers the moment its last point arrives (count-based completion, using
//! the counts of [`crate::plan::histogram`]).
//!
//! Memory: the binner keeps `resident` (bytes of point buffers it holds)
//! plus the [`Ledger`]'s bytes in flight (slices queued for or inside the
//! workers, each charged `points × (16 + worker_bytes_per_point)`) under the
//! budget. When it would go over, it spills the largest buffers to disk
//! ([`Spill`]) until they hold at most half of the room the slices in
//! flight leave; when a finished slice does not fit
//! next to the slices in flight, it waits for workers to finish (the reader
//! waits behind it: back-pressure all the way to the file). Finished slices
//! are dispatched in index order, so the writer's reorder buffer stays short.
//!
//! **Direct mode**: when every point still to bin fits in half the budget
//! (`points × POINT_BYTES ≤ budget / 2`: the common case of a cloud that
//! fits in memory), each slice gets its final point and height vectors at
//! its exact count when its first point arrives and points go straight into
//! them: no blocks, no copy at dispatch, never a spill. Otherwise the blocks
//! above.

mod blocks;
mod direct;
pub mod spill;

pub use direct::{fits_direct, spread_over_parts};

use std::collections::BTreeSet;
use std::mem::MaybeUninit;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use crossbeam_channel::Sender;
use glam::{DVec2, DVec3};

use crate::binning::spill::Spill;
use crate::memory::Ledger;
use crate::slicing::array::SliceArray;
use crate::slicing::{SliceFrame, Tiling};
use crate::source::PointSource;
use crate::{Error, Result};
use blocks::block_points;

/// A slice whose last point has arrived: the unit of work for the workers.
#[derive(Debug, Clone, PartialEq)]
pub struct FinishedSlice {
    /// Slice index along the axis, from 0.
    pub index: u64,
    /// The slice's mid-plane frame.
    pub frame: SliceFrame,
    /// The slab `[t0, t1)` (the last slab closed).
    pub range: [f64; 2],
    /// The slice's points in plane coordinates (`frame.project`), in file order.
    pub points: Vec<DVec2>,
    /// Each point's height above the mid-plane (`t - mid`, within `range`).
    pub heights: Vec<f64>,
}

/// Bytes of one buffered point (u, v and the height t as f64).
pub const POINT_BYTES: u64 = 24;

/// What the binner needs to know.
#[derive(Debug, Clone)]
pub struct BinPlan {
    /// Unit slicing direction.
    pub normal: DVec3,
    /// The slabs (shared: the binning loops hold it while they change the binner).
    pub tiling: Arc<Tiling>,
    /// Points per slab, from the histogram pass.
    pub counts: SliceArray<u64>,
    /// Heights outside the tiling go to the end slabs (whole-cloud tilings).
    pub clamp: bool,
    /// Slices below this index are already written (resume): their points are dropped.
    pub skip_below: u64,
    /// The memory budget for buffers plus slices in flight, in bytes (the
    /// run's `--memory` less its [`reserved_bytes`]).
    pub budget: u64,
    /// Worker working memory charged per point of a slice in flight.
    pub worker_bytes_per_point: u64,
    /// A slice is handed to the workers only while its index is below the
    /// writer's next index ([`Ledger::writer_next`]) plus this many (0: no
    /// limit), so records never pile up in the writer's reorder buffer
    /// (e.g. millions of empty slices ahead of one that is still filling).
    pub window: u64,
}

/// Bytes of per-slice bookkeeping charged for every slice that receives
/// points (its entry while it fills, its place among the finished slices,
/// small allocations): part of [`reserved_bytes`].
pub const OPEN_SLICE_BYTES: u64 = 192;
/// Bytes per part and slice of [`Binner::bin_parts`]'s stretches.
pub const PART_SLICE_BYTES: u64 = 40;

/// Bytes charged per point of a slice in flight: the slice's points and
/// heights, the reload buffer they are assembled from (spilled slices), and
/// the worker's working memory.
pub fn inflight_bytes_per_point(worker_bytes_per_point: u64) -> u64 {
    2 * POINT_BYTES + worker_bytes_per_point
}

/// Memory a run sets aside from `--memory` for per-slice bookkeeping, given
/// how many slices receive points (`occupied`) and how many parts bin in
/// parallel (0 or 1: one binning thread). Every other per-slice array is
/// mapped from a scratch file (`slicing::array`) or bounded by
/// [`BinPlan::window`].
pub fn reserved_bytes(occupied: u64, parts: u64) -> u64 {
    let parts = if parts > 1 { parts } else { 0 };
    occupied.saturating_mul(OPEN_SLICE_BYTES + parts * PART_SLICE_BYTES)
}

impl BinPlan {
    /// Bytes charged while slice `i` is in flight.
    pub fn inflight_cost(&self, i: usize) -> u64 {
        self.counts[i] * inflight_bytes_per_point(self.worker_bytes_per_point)
    }

    /// The largest slice, and the memory it needs in flight.
    pub fn largest_slice(&self) -> (usize, u64) {
        let mut best = 0;
        for (i, &c) in self.counts.iter().enumerate() {
            if c > self.counts[best] {
                best = i;
            }
        }
        (best, self.inflight_cost(best))
    }

    /// Slices at or after `skip_below` that receive points.
    pub fn occupied(&self) -> u64 {
        self.counts
            .iter()
            .skip(self.skip_below as usize)
            .filter(|&&c| c > 0)
            .count() as u64
    }
}

/// What binning did (reported in the summary).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BinStats {
    /// Points routed into slices this run.
    pub points: u64,
    /// Bytes written to spill files.
    pub spilled_bytes: u64,
    /// Buffer writes to spill files.
    pub spill_writes: u64,
    /// Largest bytes of point buffers held at once.
    pub peak_resident: u64,
    /// Slices handed to the workers.
    pub dispatched: u64,
    /// Parts of the file binned on their own threads ([`Binner::bin_parts`];
    /// 0: one binning thread).
    pub parallel_parts: u64,
}

/// [`Binner`]'s slot of a slice that has been handed to the workers.
const HANDED_OVER: u64 = u64::MAX;

/// A slice that has received points and is not handed over yet.
#[derive(Debug, Default)]
struct Open {
    /// Its index.
    slice: usize,
    /// Points received so far.
    received: u64,
    /// Its resident points in fixed-size blocks, file order (block mode).
    blocks: Vec<Vec<DVec3>>,
    /// Its points in its spill file (block mode).
    on_disk: u64,
    /// Its final points and heights (direct mode).
    direct: (Vec<DVec2>, Vec<f64>),
}

/// The binning stage; feed it chunks with [`Binner::push`], then call [`Binner::finish`].
pub struct Binner<'a> {
    plan: BinPlan,
    u: DVec3,
    v: DVec3,
    /// Per slice: 0 (no point yet), 1 + its entry in `open`, or
    /// [`HANDED_OVER`] (a mapped array when there are many slices: the only
    /// per-slice state besides the counts).
    slot: SliceArray<u64>,
    /// The slices that hold points (see [`Open`]); entries are reused.
    open: Vec<Open>,
    free: Vec<usize>,
    /// Direct mode (see the module doc).
    direct: bool,
    /// Bytes of every block held (in buffers and in the pool), or of the
    /// direct vectors.
    resident: u64,
    /// Empty full-size blocks kept for reuse (counted in `resident`).
    pool: Vec<Vec<DVec3>>,
    pool_max: usize,
    block: usize,
    spill: Spill,
    ledger: &'a Ledger,
    /// Slices with points whose last point arrived, not yet handed over.
    ready: BTreeSet<usize>,
    /// Slices with no points below this are handed over (or skipped).
    empty_next: usize,
    tx: Sender<FinishedSlice>,
    cancel: &'a AtomicBool,
    stats: BinStats,
}

/// Returned when the downstream stages stopped (their error is reported by them).
#[derive(Debug)]
pub struct Stopped;

impl<'a> Binner<'a> {
    /// A binner for `plan`, spilling into `spill`, sending finished slices on `tx`.
    pub fn new(
        plan: BinPlan,
        spill: Spill,
        ledger: &'a Ledger,
        tx: Sender<FinishedSlice>,
        cancel: &'a AtomicBool,
    ) -> Result<Self> {
        let n = plan.counts.len();
        let frame = SliceFrame::new(plan.normal, 0.0);
        let pending: u64 = plan.counts.iter().skip(plan.skip_below as usize).sum();
        let direct = fits_direct(pending, plan.budget);
        ledger.advance_writer(plan.skip_below);
        Ok(Binner {
            u: frame.u,
            v: frame.v,
            slot: SliceArray::zeros(n)?,
            open: Vec::new(),
            free: Vec::new(),
            direct,
            resident: 0,
            pool: Vec::new(),
            pool_max: (plan.budget / 8 / (block_points(&plan) as u64 * POINT_BYTES)).max(1)
                as usize,
            block: block_points(&plan),
            spill,
            ledger,
            ready: BTreeSet::new(),
            empty_next: plan.skip_below as usize,
            tx,
            cancel,
            stats: BinStats::default(),
            plan,
        })
    }

    /// Routes one chunk of points; dispatches slices that completed.
    pub fn push(&mut self, chunk: &[DVec3]) -> Result<Result<(), Stopped>> {
        let skip = self.plan.skip_below as usize;
        let direct = self.is_direct();
        let tiling = Arc::clone(&self.plan.tiling);
        let tiling = tiling.locator();
        for p in chunk {
            let t = p.dot(self.plan.normal);
            let Some(i) = tiling.slab(t, self.plan.clamp) else {
                continue;
            };
            if i < skip {
                continue;
            }
            let want = self.plan.counts[i];
            let o = match self.slot[i] {
                0 if want > 0 => match self.open_slice(i)? {
                    Ok(o) => o,
                    Err(s) => return Ok(Err(s)),
                },
                0 => return Err(input_changed(i, None, 0, 1)),
                HANDED_OVER => return Err(input_changed(i, None, want, want + 1)),
                k => k as usize - 1,
            };
            let got = self.open[o].received;
            if got >= want {
                return Err(input_changed(i, None, want, got + 1));
            }
            if direct {
                let mid = self.plan.tiling.mid(i);
                let (points, heights) = &mut self.open[o].direct;
                points.push(DVec2::new(p.dot(self.u), p.dot(self.v)));
                heights.push(t - mid);
            } else {
                let full = self.open[o]
                    .blocks
                    .last()
                    .is_none_or(|b| b.len() == b.capacity());
                if full {
                    self.new_block(o, (want - got) as usize)?;
                }
                if let Some(b) = self.open[o].blocks.last_mut() {
                    b.push(DVec3::new(p.dot(self.u), p.dot(self.v), t));
                }
            }
            self.open[o].received = got + 1;
            self.stats.points += 1;
            if got + 1 == want {
                self.ready.insert(i);
            }
        }
        self.stats.peak_resident = self.stats.peak_resident.max(self.resident);
        if let Err(s) = self.dispatch_ready(false)? {
            return Ok(Err(s));
        }
        // (direct mode holds no blocks: nothing to spill)
        if !direct {
            self.enforce_budget(None, 0)?;
        }
        Ok(Ok(()))
    }

    /// Whether this binner runs in direct mode (see the module doc).
    pub fn is_direct(&self) -> bool {
        self.direct
    }

    /// An entry for slice `i`, which receives its first point (direct mode:
    /// with its final vectors, first waiting for the workers while they
    /// would not fit next to the slices in flight).
    fn open_slice(&mut self, i: usize) -> Result<Result<usize, Stopped>> {
        let mut direct = (Vec::new(), Vec::new());
        if self.direct {
            let n = self.plan.counts[i] as usize;
            let need = n as u64 * POINT_BYTES;
            while self.resident + need + self.ledger.inflight() > self.plan.budget
                && self.ledger.active() > 0
            {
                if self.cancel.load(Ordering::Relaxed) {
                    return Ok(Err(Stopped));
                }
                let limit = self.plan.budget.saturating_sub(self.resident + need).max(1);
                self.ledger.wait_below(limit, Duration::from_millis(50));
            }
            direct = (Vec::with_capacity(n), Vec::with_capacity(n));
            self.resident += need;
        }
        let entry = Open {
            slice: i,
            direct,
            ..Open::default()
        };
        let o = match self.free.pop() {
            Some(o) => {
                self.open[o] = entry;
                o
            }
            None => {
                self.open.push(entry);
                self.open.len() - 1
            }
        };
        self.slot[i] = o as u64 + 1;
        Ok(Ok(o))
    }

    /// Slice `i`'s entry in `open`: `None` before its first point and
    /// after it is handed over.
    fn entry(&self, i: usize) -> Option<usize> {
        match self.slot[i] {
            0 | HANDED_OVER => None,
            k => Some(k as usize - 1),
        }
    }

    /// Takes slice `i`'s entry out (it is handed over).
    fn close_slice(&mut self, i: usize) -> Open {
        let entry = self.entry(i);
        self.slot[i] = HANDED_OVER;
        let Some(o) = entry else {
            return Open {
                slice: i,
                ..Open::default()
            };
        };
        self.free.push(o);
        std::mem::take(&mut self.open[o])
    }

    /// The lowest slice with no points that is not handed over yet.
    fn next_empty(&mut self) -> Option<usize> {
        let n = self.plan.counts.len();
        while self.empty_next < n && self.plan.counts[self.empty_next] != 0 {
            self.empty_next += 1;
        }
        (self.empty_next < n).then_some(self.empty_next)
    }

    /// Sends every ready slice (finished, or empty), lowest index first, as
    /// memory and [`BinPlan::window`] allow; with `wait`, waits for the
    /// writer to move the window on, else leaves the slices beyond it.
    fn dispatch_ready(&mut self, wait: bool) -> Result<Result<(), Stopped>> {
        loop {
            let full = self.ready.first().copied();
            let empty = self.next_empty();
            let i = match (full, empty) {
                (Some(a), Some(b)) => a.min(b),
                (Some(a), None) => a,
                (None, Some(b)) => b,
                (None, None) => return Ok(Ok(())),
            };
            if self.plan.window > 0 {
                loop {
                    if self.cancel.load(Ordering::Relaxed) {
                        return Ok(Err(Stopped));
                    }
                    let limit = self.ledger.writer_next().saturating_add(self.plan.window);
                    if (i as u64) < limit {
                        break;
                    }
                    if !wait {
                        return Ok(Ok(()));
                    }
                    self.ledger
                        .wait_writer(i as u64 + 1 - self.plan.window, Duration::from_millis(50));
                }
            }
            // (a ready slice holds points: never also the next empty one)
            let is_empty = Some(i) == empty;
            let cost = self.plan.inflight_cost(i);
            let entry = self.entry(i);
            let own = entry.map_or(0, |o| self.held(o));
            loop {
                if self.cancel.load(Ordering::Relaxed) {
                    return Ok(Err(Stopped));
                }
                let others = self.resident - own;
                let inflight = self.ledger.inflight();
                if others + inflight + cost <= self.plan.budget || self.ledger.active() == 0 {
                    break;
                }
                // make room: spill other buffers where that can make the
                // slice fit (the slices in flight leave room for it), else
                // wait for workers
                if others > 0 && inflight + cost <= self.plan.budget {
                    let before = self.resident;
                    self.enforce_budget(entry, cost)?;
                    if self.resident < before {
                        continue;
                    }
                }
                let limit = self.plan.budget.saturating_sub(cost).max(1);
                self.ledger.wait_below(limit, Duration::from_millis(50));
            }
            if is_empty {
                self.empty_next = i + 1;
            } else {
                self.ready.remove(&i);
            }
            let mid = self.plan.tiling.mid(i);
            let entry = self.close_slice(i);
            let (points, heights) = if !self.direct {
                let n = self.plan.counts[i] as usize;
                let mut spilled = Vec::new();
                self.spill.reload_into(i, entry.on_disk, &mut spilled)?;
                let mut points = Vec::with_capacity(n);
                let mut heights = Vec::with_capacity(n);
                for q in spilled.iter().chain(entry.blocks.iter().flatten()) {
                    points.push(DVec2::new(q.x, q.y));
                    heights.push(q.z - mid);
                }
                drop(spilled);
                self.recycle(entry.blocks);
                (points, heights)
            } else {
                self.resident -= own;
                entry.direct
            };
            let frame = SliceFrame::new(self.plan.normal, mid);
            let slice = FinishedSlice {
                index: i as u64,
                frame,
                range: self.plan.tiling.range(i),
                points,
                heights,
            };
            self.ledger.add(cost);
            self.stats.dispatched += 1;
            if self.tx.send(slice).is_err() {
                self.ledger.release(cost);
                return Ok(Err(Stopped));
            }
        }
    }

    /// After the last chunk: checks every slice got all its points, sends
    /// the rest, and returns the stats (and the spill area, to remove).
    pub fn finish(mut self) -> Result<(BinStats, Spill)> {
        let skip = self.plan.skip_below as usize;
        for i in skip..self.plan.counts.len() {
            let want = self.plan.counts[i];
            let got = match self.slot[i] {
                0 => 0,
                HANDED_OVER => want,
                k => self.open[k as usize - 1].received,
            };
            if got != want {
                return Err(input_changed(i, None, want, got));
            }
        }
        let _ = self.dispatch_ready(true)?;
        self.stats.spilled_bytes = self.spill.bytes_written;
        self.stats.spill_writes = self.spill.writes;
        Ok((self.stats, self.spill))
    }
}

/// The error for a slice that receives more or fewer points than pass 1
/// counted for it (in the whole file, or in one `part` of it).
fn input_changed(slice: usize, part: Option<usize>, want: u64, got: u64) -> Error {
    let within = part.map_or(String::new(), |p| format!(" in part {p} of the file"));
    Error::Resume {
        what: format!(
            "the input changed while it was read: slice {slice} was counted with {want} points{within} in the first pass but receives {got}"
        ),
        hint: "make sure nothing writes the input file during the run, then rerun with --force".into(),
    }
}

#[cfg(test)]
mod tests;
