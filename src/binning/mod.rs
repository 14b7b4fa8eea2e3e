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

pub mod spill;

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

    /// Direct mode on all of `source`'s parts at once, one thread per part
    /// (instead of [`Binner::push`]): `part_counts[p][i]` is how many points
    /// part `p` of `part_counts.len()` ([`PointSource::read_part`]) gives
    /// slice `i`, from the histogram pass. Every slice's vectors are
    /// allocated at their final size and split into one disjoint stretch
    /// per part, so each thread writes its points where a sequential pass
    /// would have put them (file order within a slice: the output is the
    /// same). Slices are dispatched when every part is done; `on_chunk`
    /// sees each chunk's point count (progress). Returns the CPU seconds
    /// the part threads used.
    pub fn bin_parts(
        &mut self,
        source: &dyn PointSource,
        part_counts: &[SliceArray<u64>],
        chunk_points: usize,
        on_chunk: &(dyn Fn(usize) + Sync),
    ) -> Result<Result<f64, Stopped>> {
        let n = self.plan.counts.len();
        let skip = self.plan.skip_below as usize;
        let parts = part_counts.len();
        let consistent = self.is_direct()
            && self.open.is_empty()
            && parts > 0
            && part_counts.iter().all(|c| c.len() == n)
            && (skip..n)
                .all(|i| part_counts.iter().map(|c| c[i]).sum::<u64>() == self.plan.counts[i]);
        if !consistent {
            return Err(Error::internal(
                "the per-part counts do not match the slice counts",
                "pass 2's parallel binning; rerun with --threads 1 meanwhile",
            ));
        }
        // an entry with its final vectors for every slice that gets points
        for i in skip..n {
            let c = self.plan.counts[i] as usize;
            if c == 0 {
                continue;
            }
            self.open.push(Open {
                slice: i,
                direct: (Vec::with_capacity(c), Vec::with_capacity(c)),
                ..Open::default()
            });
            self.slot[i] = self.open.len() as u64;
            self.resident += c as u64 * POINT_BYTES;
        }
        self.stats.peak_resident = self.stats.peak_resident.max(self.resident);
        // one disjoint stretch of every entry's (uninitialised) capacity per
        // part; the vectors get their length only once every part has
        // written every slot of its stretch
        type Stretch<'s> = (&'s mut [MaybeUninit<DVec2>], &'s mut [MaybeUninit<f64>]);
        let entries = self.open.len();
        let mut views: Vec<Vec<Stretch<'_>>> =
            (0..parts).map(|_| Vec::with_capacity(entries)).collect();
        for e in self.open.iter_mut() {
            let c = self.plan.counts[e.slice] as usize;
            let (pts, hs) = &mut e.direct;
            let (mut pts, mut hs) = (
                &mut pts.spare_capacity_mut()[..c],
                &mut hs.spare_capacity_mut()[..c],
            );
            for (p, view) in views.iter_mut().enumerate() {
                let c = part_counts[p][e.slice] as usize;
                let (a, rest) = std::mem::take(&mut pts).split_at_mut(c);
                let (b, rest_h) = std::mem::take(&mut hs).split_at_mut(c);
                (pts, hs) = (rest, rest_h);
                view.push((a, b));
            }
        }
        let (normal, u, v) = (self.plan.normal, self.u, self.v);
        let tiling_ref: &Tiling = &self.plan.tiling;
        let (tiling, clamp, slot, cancel) = (
            tiling_ref.locator(),
            self.plan.clamp,
            &*self.slot,
            self.cancel,
        );
        let results: Vec<Result<f64>> = std::thread::scope(|s| {
            let handles: Vec<_> = views
                .into_iter()
                .enumerate()
                .map(|(p, mut view)| {
                    crate::error::spawn_scoped(s, "a binning thread", move || -> Result<f64> {
                        let cpu0 = crate::memory::thread_cpu_seconds();
                        for (pts, hs) in view.iter_mut() {
                            populate(pts);
                            populate(hs);
                        }
                        let mut at = vec![0usize; view.len()];
                        source.read_part(p, parts, chunk_points, &mut |c: &[DVec3]| {
                            if cancel.load(Ordering::Relaxed) {
                                return Err(crate::error::stopped());
                            }
                            for q in c {
                                let t = q.dot(normal);
                                let Some(i) = tiling.slab(t, clamp) else {
                                    continue;
                                };
                                if i < skip {
                                    continue;
                                }
                                let e = (slot[i] as usize).wrapping_sub(1);
                                let Some((pts, hs)) = view.get_mut(e) else {
                                    return Err(input_changed(i, Some(p), 0, 1));
                                };
                                let k = at[e];
                                if k >= pts.len() {
                                    return Err(input_changed(
                                        i,
                                        Some(p),
                                        pts.len() as u64,
                                        k as u64 + 1,
                                    ));
                                }
                                pts[k].write(DVec2::new(q.dot(u), q.dot(v)));
                                hs[k].write(t - tiling_ref.mid(i));
                                at[e] = k + 1;
                            }
                            on_chunk(c.len());
                            Ok(())
                        })?;
                        if let Some(e) = (0..view.len()).find(|&e| at[e] != view[e].0.len()) {
                            let i = (0..slot.len())
                                .find(|&i| slot[i] == e as u64 + 1)
                                .unwrap_or(0);
                            return Err(input_changed(
                                i,
                                Some(p),
                                view[e].0.len() as u64,
                                at[e] as u64,
                            ));
                        }
                        Ok(crate::memory::thread_cpu_seconds() - cpu0)
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.and_then(|h| crate::error::join_pass_thread(h, "a binning thread")))
                .collect()
        });
        if self.cancel.load(Ordering::Relaxed) {
            return Ok(Err(Stopped));
        }
        let mut cpu = 0.0;
        for r in results {
            cpu += r?;
        }
        self.stats.parallel_parts = parts as u64;
        for e in self.open.iter_mut() {
            let c = self.plan.counts[e.slice] as usize;
            let (pts, hs) = &mut e.direct;
            // SAFETY: the parts' stretches tile `0..c` of both capacities
            // (checked above: the per-part counts sum to `c`), and every
            // part returned `Ok` only after writing each slot of its
            // stretch, in order (`at[e]` reached the stretch's length)
            unsafe {
                pts.set_len(c);
                hs.set_len(c);
            }
            e.received = c as u64;
            self.stats.points += c as u64;
            self.ready.insert(e.slice);
        }
        Ok(self.dispatch_ready(false)?.map(|()| cpu))
    }

    /// Bytes of the blocks (direct mode: the vectors) entry `o` holds.
    fn held(&self, o: usize) -> u64 {
        let e = &self.open[o];
        if self.direct {
            return e.direct.0.capacity() as u64 * POINT_BYTES;
        }
        e.blocks.iter().map(|b| b.capacity() as u64).sum::<u64>() * POINT_BYTES
    }

    /// Gives entry `o` a new block: a full-size one (from the pool when
    /// possible) or, for the last few points, one of exactly `remaining`.
    /// Spills first if a new allocation would break the budget.
    fn new_block(&mut self, o: usize, remaining: usize) -> Result<()> {
        let size = remaining.min(self.block).max(1);
        if size == self.block {
            if let Some(b) = self.pool.pop() {
                self.open[o].blocks.push(b);
                return Ok(());
            }
        }
        let need = size as u64 * POINT_BYTES;
        if self.resident + need + self.ledger.inflight() > self.plan.budget {
            self.enforce_budget(Some(o), need)?;
            if size == self.block {
                if let Some(b) = self.pool.pop() {
                    self.open[o].blocks.push(b);
                    return Ok(());
                }
            }
        }
        self.open[o].blocks.push(Vec::with_capacity(size));
        self.resident += need;
        self.stats.peak_resident = self.stats.peak_resident.max(self.resident);
        Ok(())
    }

    /// Returns blocks to the pool (full-size ones, while it has room) or frees them.
    fn recycle(&mut self, blocks: Vec<Vec<DVec3>>) {
        for mut b in blocks {
            if b.capacity() == self.block && self.pool.len() < self.pool_max {
                b.clear();
                self.pool.push(b);
            } else {
                self.resident -= b.capacity() as u64 * POINT_BYTES;
            }
        }
    }

    /// When resident + in flight + `extra` exceeds the budget: frees pooled
    /// blocks, then spills buffers (largest first, never entry `keep`), until the
    /// buffers hold at most half of what the slices in flight and `extra`
    /// leave of the budget. (Half of the room, not half of the budget: with
    /// large slices in flight, and the workers' retained memory, a target
    /// below what is in flight would spill every buffer each time, and a
    /// file in slice order would spill nearly all its points.)
    fn enforce_budget(&mut self, keep: Option<usize>, extra: u64) -> Result<()> {
        let inflight = self.ledger.inflight();
        if self.resident + inflight + extra <= self.plan.budget {
            return Ok(());
        }
        let goal = self.plan.budget.saturating_sub(inflight + extra) / 2;
        let mut order: Vec<usize> = (0..self.open.len())
            .filter(|&o| Some(o) != keep && !self.open[o].blocks.is_empty())
            .collect();
        order.sort_by_key(|&o| (std::cmp::Reverse(self.held(o)), self.open[o].slice));
        let mut order = order.into_iter();
        while self.resident > goal {
            if let Some(b) = self.pool.pop() {
                self.resident -= b.capacity() as u64 * POINT_BYTES;
                continue;
            }
            let Some(o) = order.next() else { break };
            let blocks = std::mem::take(&mut self.open[o].blocks);
            let i = self.open[o].slice;
            self.open[o].on_disk += self.spill.append(i, &blocks)?;
            self.recycle(blocks);
        }
        self.stats.spilled_bytes = self.spill.bytes_written;
        self.stats.spill_writes = self.spill.writes;
        Ok(())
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

/// Asks the kernel to back the whole pages of `v` with memory now, in one
/// call (`MADV_POPULATE_WRITE`), instead of one page fault per 4 KiB page as
/// the binner's writes first touch them. A hint: ignored where unsupported.
fn populate<T>(v: &mut [MaybeUninit<T>]) {
    #[cfg(target_os = "linux")]
    {
        const PAGE: usize = 4096;
        let start = v.as_mut_ptr() as usize;
        let end = start + std::mem::size_of_val(v);
        let from = start.next_multiple_of(PAGE);
        if end >= from + PAGE {
            // SAFETY: the range lies inside `v`; populating changes no
            // contents (the pages are the vector's own, still unwritten)
            unsafe {
                libc::madvise(
                    from as *mut libc::c_void,
                    (end - from) / PAGE * PAGE,
                    libc::MADV_POPULATE_WRITE,
                );
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = v;
}

/// Whether binning the parts in parallel costs the workers little: at least
/// half of the points lie in slices that have points in more than one part
/// (`part_counts[p][i]`). Such a slice completes only in the last of its
/// parts even when the file is read in order, so handing it over once all
/// parts are done delays it little (shuffled or tile-ordered files: nearly
/// every slice). A file in slice order (scan lines along the axis, sorted)
/// has each slice within one part: it streams through the sequential binner,
/// which hands each slice over the moment its last point arrives.
pub fn spread_over_parts(part_counts: &[SliceArray<u64>]) -> bool {
    let n = part_counts.iter().map(|c| c.len()).max().unwrap_or(0);
    let (mut spread, mut total) = (0u64, 0u64);
    for i in 0..n {
        let counts = part_counts.iter().map(|c| c.get(i).copied().unwrap_or(0));
        let points: u64 = counts.clone().sum();
        total += points;
        if counts.filter(|&c| c > 0).count() > 1 {
            spread += points;
        }
    }
    total > 0 && 2 * spread >= total
}

/// Whether `points` still to bin fit the direct mode (see the module doc)
/// under `budget`.
pub fn fits_direct(points: u64, budget: u64) -> bool {
    points.saturating_mul(POINT_BYTES) <= budget / 2
}

/// Points per block: about an eighth of the budget spread over the slices,
/// within 256..=8192 (4 KiB..128 KiB), so that one partial block per slice
/// never fills the budget.
fn block_points(plan: &BinPlan) -> usize {
    let slices = plan.counts.len().max(1) as u64;
    (plan.budget / 8 / slices / POINT_BYTES).clamp(256, 8192) as usize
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
mod tests {
    use super::*;
    use crossbeam_channel::bounded;

    fn plan(counts: Vec<u64>, budget: u64) -> BinPlan {
        let n = counts.len();
        BinPlan {
            normal: DVec3::Z,
            tiling: Arc::new(Tiling::uniform(0.0, n as f64, 1.0).unwrap()),
            counts: SliceArray::from_vec(counts),
            clamp: true,
            skip_below: 0,
            budget,
            worker_bytes_per_point: 0,
            window: 0,
        }
    }

    /// A shuffled cloud: 20 slices × 500 points, interleaved.
    fn shuffled() -> Vec<DVec3> {
        let mut v = Vec::new();
        for k in 0..500 {
            for s in 0..20 {
                v.push(DVec3::new(k as f64, s as f64, s as f64 + 0.5));
            }
        }
        v
    }

    fn run(points: &[DVec3], budget: u64, skip: u64) -> (Vec<FinishedSlice>, BinStats) {
        let dir = tempfile::tempdir().unwrap();
        let mut p = plan(vec![500; 20], budget);
        p.skip_below = skip;
        let spill = Spill::new(&dir.path().join("spill")).unwrap();
        let ledger = Ledger::default();
        let cancel = AtomicBool::new(false);
        let (tx, rx) = bounded(1);
        let mut got = Vec::new();
        let stats = std::thread::scope(|s| {
            let h = s.spawn(|| {
                let mut b = Binner::new(p, spill, &ledger, tx, &cancel).unwrap();
                for c in points.chunks(333) {
                    b.push(c).unwrap().unwrap();
                }
                b.finish().unwrap().0
            });
            for sl in rx.iter() {
                ledger.release(sl.points.len() as u64 * 2 * POINT_BYTES);
                got.push(sl);
            }
            h.join().unwrap()
        });
        (got, stats)
    }

    #[test]
    fn every_slice_completes_once_in_file_order() {
        let pts = shuffled();
        let (big, s_big) = run(&pts, 1 << 30, 0);
        assert_eq!(s_big.spilled_bytes, 0);
        assert_eq!(big.len(), 20);
        // a tight budget spills but hands over identical slices
        let (small, s_small) = run(&pts, 60_000, 0);
        assert!(s_small.spilled_bytes > 0);
        assert!(s_small.peak_resident <= 60_000, "{s_small:?}");
        let mut a = big.clone();
        let mut b = small.clone();
        a.sort_by_key(|s| s.index);
        b.sort_by_key(|s| s.index);
        assert_eq!(a, b);
        for s in &a {
            assert_eq!(s.points.len(), 500);
            // file order preserved: x runs 0..500
            assert!(s.points.windows(2).all(|w| w[0].x < w[1].x));
            assert_eq!(s.range, [s.index as f64, s.index as f64 + 1.0]);
            // heights above the mid-plane: every point sits at z = index + 0.5
            assert_eq!(s.heights, vec![0.0; 500]);
        }
    }

    #[test]
    fn ordered_input_completes_slices_early() {
        let mut pts = shuffled();
        pts.sort_by(|a, b| a.z.total_cmp(&b.z));
        // 200 kB is less than the cloud (240 kB) but holds a few slices in flight
        let (got, st) = run(&pts, 200_000, 0);
        assert_eq!(st.spilled_bytes, 0, "ordered input needs no spill");
        let (_, shuffled) = run(&shuffled(), 200_000, 0);
        assert!(shuffled.spilled_bytes > 0);
        let idx: Vec<u64> = got.iter().map(|s| s.index).collect();
        assert_eq!(idx, (0..20).collect::<Vec<_>>());
    }

    #[test]
    fn window_holds_slices_until_the_writer_moves_on() {
        // many empty slices ahead of one that fills last: with a window,
        // the binner hands over at most `window` slices past the writer
        let dir = tempfile::tempdir().unwrap();
        let mut counts = vec![0u64; 1000];
        counts[0] = 2;
        let mut p = plan(counts, 1 << 30);
        p.window = 10;
        let spill = Spill::new(&dir.path().join("spill")).unwrap();
        let ledger = Ledger::default();
        let cancel = AtomicBool::new(false);
        let (tx, rx) = bounded(2000);
        let mut b = Binner::new(p, spill, &ledger, tx, &cancel).unwrap();
        b.push(&[DVec3::new(0.0, 0.0, 0.5)]).unwrap().unwrap();
        let early: Vec<u64> = rx.try_iter().map(|s| s.index).collect();
        assert_eq!(early, (1..10).collect::<Vec<_>>());
        b.push(&[DVec3::new(1.0, 0.0, 0.5)]).unwrap().unwrap();
        assert_eq!(rx.try_iter().map(|s| s.index).collect::<Vec<_>>(), vec![0]);
        ledger.advance_writer(10);
        // the writer moves on: finish waits for it and sends the rest in order
        let got = std::thread::scope(|s| {
            let h = s.spawn(|| b.finish().unwrap());
            let mut got = Vec::new();
            while got.len() < 990 {
                if let Ok(sl) = rx.recv_timeout(Duration::from_secs(10)) {
                    ledger.advance_writer(sl.index + 1);
                    got.push(sl.index);
                } else {
                    break;
                }
            }
            h.join().unwrap();
            got
        });
        assert_eq!(got, (10..1000).collect::<Vec<_>>());
    }

    #[test]
    fn resume_skips_written_slices() {
        let (got, st) = run(&shuffled(), 1 << 30, 15);
        assert_eq!(
            got.iter().map(|s| s.index).collect::<Vec<_>>(),
            vec![15, 16, 17, 18, 19]
        );
        assert_eq!(st.points, 2500);
    }

    #[test]
    fn parallel_binning_only_for_slices_spread_over_parts() {
        // shuffled: every slice in both halves
        let a = |v: Vec<u64>| SliceArray::from_vec(v);
        assert!(spread_over_parts(&[a(vec![5, 5, 5]), a(vec![5, 5, 5])]));
        // in slice order: each slice in one half (the boundary slice in both)
        assert!(!spread_over_parts(&[
            a(vec![9, 9, 2, 0, 0]),
            a(vec![0, 0, 7, 9, 9])
        ]));
        // one part, or nothing
        assert!(!spread_over_parts(&[a(vec![5, 5])]));
        assert!(!spread_over_parts(&[]));
    }

    #[test]
    fn bin_parts_matches_push_and_refuses_wrong_part_counts() {
        use crate::source::cache::{write_raw_points, RawPointFile};
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("pts.pts");
        let pts = shuffled();
        write_raw_points(&file, &pts).unwrap();
        let src = RawPointFile::open(&file).unwrap();
        let ledger = Ledger::default();
        let cancel = AtomicBool::new(false);
        let bin = |parts: &[Vec<u64>]| {
            let parts: Vec<SliceArray<u64>> = parts
                .iter()
                .map(|p| SliceArray::from_vec(p.clone()))
                .collect();
            let spill = Spill::new(&dir.path().join("spill")).unwrap();
            let (tx, rx) = bounded(64);
            let mut b =
                Binner::new(plan(vec![500; 20], 1 << 30), spill, &ledger, tx, &cancel).unwrap();
            assert!(b.is_direct());
            let r = b.bin_parts(&src, &parts, 333, &|_| {});
            drop(b);
            let got: Vec<FinishedSlice> = rx.try_iter().collect();
            for s in &got {
                ledger.release(s.points.len() as u64 * 2 * POINT_BYTES);
            }
            (r, got)
        };
        // this source reads everything as part 0: the counts say so
        let (r, mut got) = bin(&[vec![500; 20], vec![0; 20]]);
        assert!(matches!(r, Ok(Ok(_))), "{r:?}");
        let (mut want, _) = run(&pts, 1 << 30, 0);
        got.sort_by_key(|s| s.index);
        want.sort_by_key(|s| s.index);
        assert_eq!(got, want);
        // the same totals split differently: part 0 gets more than counted
        let (r, got) = bin(&[vec![499; 20], vec![1; 20]]);
        let e = r.expect_err("an error, not a panic");
        assert!(e.to_string().contains("input changed"), "{e}");
        assert!(got.is_empty());
        // totals that do not add up are refused before any read
        let (r, _) = bin(&[vec![500; 20], vec![1; 20]]);
        assert!(r.is_err());
    }

    #[test]
    fn more_points_than_counted_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let spill = Spill::new(&dir.path().join("s")).unwrap();
        let ledger = Ledger::default();
        let cancel = AtomicBool::new(false);
        let (tx, _rx) = bounded(10);
        let mut b = Binner::new(plan(vec![1, 1], 1 << 20), spill, &ledger, tx, &cancel).unwrap();
        let e = b
            .push(&[DVec3::new(0.0, 0.0, 0.5), DVec3::new(0.0, 0.0, 0.6)])
            .err()
            .unwrap();
        assert!(e.to_string().contains("input changed"), "{e}");
    }
}
