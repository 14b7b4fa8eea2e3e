//! The worker threads: one [`SliceProcessor`] call per finished slice.
//!
//! A failure on one slice — an error or a panic (caught with
//! `catch_unwind`) — becomes that slice's [`SliceRecord::failed`] record and
//! the run goes on; the exit status then says some slices failed.

use std::panic::{catch_unwind, AssertUnwindSafe};

use crossbeam_channel::{Receiver, Sender};
use glam::DVec2;

use crate::geometry::{extract_outline_slab, ExtractParams};

use crate::binning::FinishedSlice;
use crate::carry::Occupancy;
use crate::memory::Ledger;
use crate::record::SliceRecord;
use crate::Result;

/// At most this many points of a slice travel with its record as a preview
/// for the visual sinks (an even-stride subsample, deterministic).
pub const PREVIEW_POINTS: usize = 4096;

/// What a worker hands to the writer: the record plus a bounded preview of
/// the slice's points for the visual sinks.
#[derive(Debug, Clone, PartialEq)]
pub struct SliceResult {
    /// The finished record (possibly a failed one).
    pub record: SliceRecord,
    /// At most [`PREVIEW_POINTS`] of the slice's points (empty unless a sink wants them).
    pub preview: Vec<DVec2>,
    /// Which cells of the plane hold points, for the hole continuation
    /// ([`crate::carry`]); `None` when it is off.
    pub occupancy: Option<Occupancy>,
}

/// The per-slice work. The real implementation is [`GeometryProcessor`];
/// tests plug in simpler ones.
pub trait SliceProcessor: Send + Sync {
    /// Turns one slice's points into its record.
    fn process(&self, slice: &FinishedSlice) -> Result<SliceRecord>;
}

/// The real per-slice work: [`extract_outline_slab`] (the points and their
/// heights, so faces parallel to the plane and walls that stop inside the
/// slab do not distort the mid-plane section) and [`SliceRecord::from_outline`].
#[derive(Debug, Clone, Default)]
pub struct GeometryProcessor {
    /// Extraction parameters.
    pub params: ExtractParams,
}

/// When `points` span more than f64 arithmetic can handle (their extent
/// along u or v, or the sum of both, is not finite): a sentence saying so.
/// The geometry needs finite distances between the points of a slice.
pub fn plane_extent_overflow(points: &[DVec2]) -> Option<String> {
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for p in points {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let e = hi - lo;
    if points.is_empty() || (e.x + e.y).is_finite() {
        return None;
    }
    Some(format!(
        "the points span u from {:e} to {:e}, v from {:e} to {:e}: distances between them overflow (are larger than the largest double, {:.1e}); the input's coordinates are out of range",
        lo.x,
        hi.x,
        lo.y,
        hi.y,
        f64::MAX
    ))
}

impl SliceProcessor for GeometryProcessor {
    fn process(&self, slice: &FinishedSlice) -> Result<SliceRecord> {
        if let Some(what) = plane_extent_overflow(&slice.points) {
            return Err(crate::Error::usage(
                what,
                "remove the points with absurd coordinates from the input",
            ));
        }
        let outline = extract_outline_slab(&slice.points, &slice.heights, &self.params);
        Ok(SliceRecord::from_outline(
            slice.index,
            &slice.frame,
            slice.range,
            slice.points.len() as u64,
            &outline,
        ))
    }
}

/// What one worker needs.
pub struct WorkerCtx<'a> {
    /// The per-slice work.
    pub processor: &'a dyn SliceProcessor,
    /// Where finished slices' memory is given back.
    pub ledger: &'a Ledger,
    /// Bytes per point charged in flight (the binner's figure).
    pub bytes_per_point: u64,
    /// Whether any sink draws points.
    pub want_preview: bool,
    /// When the writer continues holes across slices, it needs each slab's
    /// [`Occupancy`], with cells of this fraction of the slice's ε.
    pub occupancy_cell: Option<f64>,
}

/// Processes one slice, turning errors and panics into a failed record.
pub fn process_one(processor: &dyn SliceProcessor, slice: &FinishedSlice) -> SliceRecord {
    let fail = |msg: String| {
        SliceRecord::failed(
            slice.index,
            &slice.frame,
            slice.range,
            slice.points.len() as u64,
            msg,
        )
    };
    match catch_unwind(AssertUnwindSafe(|| processor.process(slice))) {
        Ok(Ok(mut r)) => {
            r.slice = slice.index;
            r
        }
        Ok(Err(e)) => fail(e.to_string()),
        Err(panic) => {
            let msg = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic payload".into());
            fail(format!(
                "internal error (panic) while extracting this slice: {msg}"
            ))
        }
    }
}

/// An even-stride subsample of at most [`PREVIEW_POINTS`] points.
pub fn preview(points: &[DVec2]) -> Vec<DVec2> {
    let stride = points.len().div_ceil(PREVIEW_POINTS).max(1);
    points.iter().step_by(stride).copied().collect()
}

/// Runs one worker until `rx` is drained or the writer is gone; returns
/// the time spent processing (not waiting).
pub fn run_worker(
    ctx: &WorkerCtx<'_>,
    rx: Receiver<FinishedSlice>,
    tx: Sender<SliceResult>,
) -> std::time::Duration {
    let mut busy = std::time::Duration::ZERO;
    // The allocator keeps a worker thread's freed working memory in that
    // thread's arena, so the resident set does not fall back after a slice:
    // the worker keeps its largest geometry charge so far in the ledger for
    // good and releases only the rest. The next slice's working memory is
    // that same arena memory: while it runs, the overlap is charged once,
    // in the slice's cost (charging both made the binner see ~2 × the
    // workers' memory and spill a file in slice order almost entirely).
    let mut retained = 0u64;
    for slice in rx.iter() {
        let t = std::time::Instant::now();
        let n = slice.points.len() as u64;
        let cost = n * crate::binning::inflight_bytes_per_point(ctx.bytes_per_point);
        let working = n * ctx.bytes_per_point;
        // the slice's working memory reuses what the arena retained: that
        // part is charged once (in the slice's cost), not twice
        let overlap = retained.min(working);
        ctx.ledger.unretain(overlap);
        let before = retained;
        retained -= overlap;
        let record = process_one(ctx.processor, &slice);
        let preview = if ctx.want_preview {
            preview(&slice.points)
        } else {
            Vec::new()
        };
        let occupancy = match ctx.occupancy_cell {
            Some(f) if record.error.is_none() => Occupancy::of(&slice.points, record.epsilon * f),
            _ => None,
        };
        drop(slice);
        // the arena now holds the largest working memory so far
        let keep = before.max(working) - retained;
        retained += keep;
        ctx.ledger.retain(keep);
        ctx.ledger.release(cost - keep);
        busy += t.elapsed();
        if tx
            .send(SliceResult {
                record,
                preview,
                occupancy,
            })
            .is_err()
        {
            break;
        }
    }
    ctx.ledger.unretain(retained);
    busy
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::slicing::SliceFrame;
    use crate::{Error, Result};
    use glam::DVec3;

    struct Picky;
    impl SliceProcessor for Picky {
        fn process(&self, s: &FinishedSlice) -> Result<SliceRecord> {
            match s.index {
                1 => Err(Error::usage("bad slice", "none")),
                2 => panic!("boom {}", s.index),
                _ => Ok(SliceRecord::failed(
                    99,
                    &s.frame,
                    s.range,
                    s.points.len() as u64,
                    "ok".into(),
                )),
            }
        }
    }

    #[test]
    fn errors_and_panics_become_failed_records() {
        let mk = |i: u64| FinishedSlice {
            index: i,
            frame: SliceFrame::new(DVec3::Z, 0.5),
            range: [0.0, 1.0],
            points: vec![DVec2::ZERO; 3],
            heights: vec![0.0; 3],
        };
        let r0 = process_one(&Picky, &mk(0));
        assert_eq!(r0.slice, 0);
        let r1 = process_one(&Picky, &mk(1));
        assert!(r1.error.as_deref().unwrap().contains("bad slice"));
        let r2 = process_one(&Picky, &mk(2));
        assert!(
            r2.error.as_deref().unwrap().contains("panic: boom 2")
                || r2.error.as_deref().unwrap().contains("boom 2")
        );
        assert_eq!(r2.points, 3);
    }

    /// Records the ledger's bytes in flight while each slice is processed.
    struct Watch<'a>(&'a Ledger, std::sync::Mutex<Vec<u64>>);
    impl SliceProcessor for Watch<'_> {
        fn process(&self, s: &FinishedSlice) -> Result<SliceRecord> {
            self.1.lock().unwrap().push(self.0.inflight());
            Ok(SliceRecord::failed(
                s.index,
                &s.frame,
                s.range,
                s.points.len() as u64,
                "ok".into(),
            ))
        }
    }

    #[test]
    fn retained_working_memory_is_charged_once() {
        let ledger = Ledger::default();
        let watch = Watch(&ledger, Default::default());
        let ctx = WorkerCtx {
            processor: &watch,
            ledger: &ledger,
            bytes_per_point: 10,
            want_preview: false,
            occupancy_cell: None,
        };
        let cost = |n: u64| n * crate::binning::inflight_bytes_per_point(10);
        let (tx, rx) = crossbeam_channel::unbounded();
        let (rtx, rrx) = crossbeam_channel::unbounded();
        let mk = |i: u64, n: usize| FinishedSlice {
            index: i,
            frame: SliceFrame::new(DVec3::Z, 0.5),
            range: [0.0, 1.0],
            points: vec![DVec2::ZERO; n],
            heights: vec![0.0; n],
        };
        // slices of 100, 50 and 200 points, one at a time in flight, each
        // charged as the binner charges it before it is sent
        let mut seen = Vec::new();
        std::thread::scope(|sc| {
            let h = sc.spawn(|| run_worker(&ctx, rx, rtx));
            for (i, n) in [100usize, 50, 200].into_iter().enumerate() {
                ledger.add(cost(n as u64));
                tx.send(mk(i as u64, n)).unwrap();
                rrx.recv().unwrap();
                seen.push(ledger.inflight());
            }
            drop(tx);
            h.join().unwrap();
        });
        let during = watch.1.lock().unwrap().clone();
        // first slice: its own cost; the second reuses the 1000 retained
        // bytes for its 500 of working memory (charged once: 50·58 + 500
        // left retained); the third needs 2000 and reuses all 1000
        assert_eq!(during, vec![cost(100), cost(50) + 500, cost(200)]);
        // after each slice: the largest working memory so far stays retained
        assert_eq!(seen, vec![1000, 1000, 2000]);
        assert_eq!(ledger.inflight(), 0, "all given back at the end");
    }

    #[test]
    fn preview_is_bounded() {
        let pts: Vec<DVec2> = (0..10_000).map(|i| DVec2::splat(i as f64)).collect();
        let p = preview(&pts);
        assert!(p.len() <= PREVIEW_POINTS && p.len() > PREVIEW_POINTS / 2);
        assert_eq!(preview(&pts[..10]).len(), 10);
    }
}

#[cfg(test)]
mod processor_tests {
    use super::*;
    use crate::slicing::SliceFrame;

    #[test]
    fn a_slice_whose_extent_overflows_fails_instead_of_reaching_the_geometry() {
        let ok = [DVec2::new(-8e307, 0.0), DVec2::new(8e307, 1.0)];
        assert_eq!(plane_extent_overflow(&ok), None);
        assert_eq!(plane_extent_overflow(&[]), None);
        let bad = [DVec2::new(-1e308, 0.0), DVec2::new(1e308, 1.0)];
        let what = plane_extent_overflow(&bad).unwrap();
        assert!(what.contains("overflow"), "{what}");
        let slice = FinishedSlice {
            index: 0,
            frame: SliceFrame::new(glam::DVec3::Z, 0.0),
            range: [-1.0, 1.0],
            points: bad.to_vec(),
            heights: vec![0.0; 2],
        };
        let e = GeometryProcessor::default().process(&slice).unwrap_err();
        assert!(e.to_string().contains("out of range"), "{e}");
    }
}
