//! The out-of-core run behind `xsect run`.
//!
//! Stages, one module each, meeting through one narrow type each:
//!
//! ```text
//! PointSource --point chunk (Vec<DVec3>)--> binning (+ spill)
//!   --FinishedSlice--> workers (SliceProcessor) --SliceResult--> writer --> CurveSink(s)
//! ```
//!
//! * [`stats`] (pass 0, only when needed): bounds, moments for `--axis pca`,
//!   a sample for the default thickness.
//! * [`histogram`] (pass 1): how many points each slice receives.
//! * [`binning`] (pass 2): routes points into per-slice buffers and hands a
//!   slice to the workers the moment its last point arrives (count-based
//!   completion); [`spill`] moves partial slices to disk to stay under the
//!   memory budget ([`memory`]).
//! * [`workers`]: N threads running a [`SliceProcessor`] per slice; a failure
//!   (error or panic) becomes a failed record, and the run goes on.
//! * [`writer`]: a reorder buffer that emits records in slice order to every
//!   sink and checkpoints them into the [`journal`] for `--resume`; before
//!   writing, it passes each record through the [`carry`] (holes an
//!   occluder hid in some slices, carried over from the slices that saw them).
//! * [`cache`]: the raw decoded-point file, so LAZ / text inputs are decoded once.
//! * [`progress`], [`summary`]: what the user sees.
//! * [`outdir`]: which files in OUTDIR xsect wrote (only those are ever
//!   deleted or overwritten) and the lock that keeps a second command out.
//! * [`signals`]: SIGINT / SIGTERM stop the run at the next checkpoint.
//!
//! Every channel between stages is a bounded `crossbeam-channel`.

pub mod binning;
pub mod cache;
pub mod carry;
pub mod histogram;
pub mod journal;
pub mod memory;
pub mod outdir;
pub mod progress;
pub mod run;
pub mod signals;
pub mod spill;
pub mod stats;
pub mod summary;
pub mod workers;
pub mod writer;

use glam::DVec2;

use crate::geometry::{extract_outline_slab, ExtractParams};
use crate::record::SliceRecord;
use crate::slicing::SliceFrame;
use crate::Result;

/// Points handed from the reader to the binner in one message.
pub const CHUNK_POINTS: usize = 32 * 1024;

/// The error a stage returns when another stage failed and the run stops
/// (the other stage reports the cause).
pub(crate) fn stopped() -> crate::Error {
    crate::Error::internal(
        "a stage stopped without a reason",
        "another stage failed and its error was lost",
    )
}

/// Joins one of a pass's scoped threads: its result, or a clear internal
/// error when it panicked (`what`: "a counting thread", ...).
pub(crate) fn join_pass_thread<T>(
    h: std::thread::ScopedJoinHandle<'_, Result<T>>,
    what: &str,
) -> Result<T> {
    h.join().unwrap_or_else(|_| {
        Err(crate::Error::internal(
            format!("{what} panicked"),
            "a pass over the input; rerun with --threads 1 meanwhile",
        ))
    })
}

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

/// What a worker hands to the writer: the record plus a bounded preview of
/// the slice's points for the visual sinks.
#[derive(Debug, Clone, PartialEq)]
pub struct SliceResult {
    /// The finished record (possibly a failed one).
    pub record: SliceRecord,
    /// At most [`workers::PREVIEW_POINTS`] of the slice's points (empty unless a sink wants them).
    pub preview: Vec<DVec2>,
    /// Which cells of the plane hold points, for the hole continuation
    /// ([`carry`]); `None` when it is off.
    pub occupancy: Option<carry::Occupancy>,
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

#[cfg(test)]
mod tests {
    use super::*;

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
