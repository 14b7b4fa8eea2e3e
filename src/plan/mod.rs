//! Passes 0 and 1 of a run: the slicing plan.
//!
//! [`Planner::make`] turns the options of a run (axis, thickness or slice
//! count, range, adaptive) and its input into a [`Plan`]: the unit slicing
//! direction, the slab edges, the points of every slab, and what the user is
//! told about how they were chosen.
//!
//! * [`stats`] (pass 0, only when needed): bounds, moments for `--axis pca`,
//!   a sample for the default thickness.
//! * [`histogram`] (pass 1): how many points each slice receives; with
//!   several threads, one histogram per part of the file, kept for the
//!   parallel binning of pass 2 ([`Planned::part_counts`]).
//! * When the header's bounds planned the slabs and the points disagree
//!   with them, the plan is made again from the measured extent and counted
//!   again (a warning says so).
//! * LAZ and text inputs are decoded once: pass 0 or 1 tees the decoded
//!   points into a raw cache the later passes read ([`Planned::reread`]).

pub mod histogram;
mod passes;
pub mod stats;

use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::DVec3;

use histogram::Histogram;
use stats::CloudStats;

use crate::numfmt::num;
use crate::progress::Progress;
use crate::slicing::array::SliceArray;
use crate::slicing::{Axis, AxisRange, Tiling};
use crate::source::cache::{RawPointFile, RawPointWriter};
use crate::source::{Bounds, Format, PointSample, PointSource, SourceInfo};
use crate::{Error, Result};

/// The default thickness never gives more slices than this.
pub const MAX_DEFAULT_SLICES: f64 = 10_000.0;

/// The header's bounds plan the slices unless the points, counted over
/// them, span less than this fraction of the header's extent along the
/// slicing axis (x, y or z: along an oblique one, the corners of the
/// header's box reach beyond any cloud): then the plan is made again from the measured extent (a
/// header widened to −1000..1000 around data in 0..100 would otherwise give
/// `--slices 20` one occupied slice).
pub const HEADER_NARROWER: f64 = 0.9;

/// A cloud whose extent is below this many units in the last place of its
/// coordinates' magnitude has lost its shape to rounding ([`precision_lost`]).
pub const PRECISION_ULPS: f64 = 4096.0;

/// Why the cloud in `b` cannot be sliced for lack of precision, if so: its
/// largest extent spans fewer than [`PRECISION_ULPS`] steps between
/// adjacent doubles at the coordinates' magnitude (e.g. a part 100 units
/// wide offset by 1e39, where adjacent doubles are 1.4e23 apart). A cloud
/// whose points all coincide counts only at magnitudes of 1e15 and more
/// (nearer the origin it is simply a single point).
pub fn precision_lost(b: &Bounds) -> Option<String> {
    if b.is_empty() {
        return None;
    }
    let mag = (0..3)
        .map(|i| b.min[i].abs().max(b.max[i].abs()))
        .fold(0.0, f64::max);
    let size = (0..3).map(|i| b.max[i] - b.min[i]).fold(0.0, f64::max);
    let step = mag * f64::EPSILON;
    let lost = size < PRECISION_ULPS * step && (size > 0.0 || mag >= crate::numfmt::EXP_ABOVE);
    if !lost || !mag.is_finite() {
        return None;
    }
    let num = crate::numfmt::approx;
    let ext = ["x", "y", "z"]
        .iter()
        .enumerate()
        .map(|(i, a)| format!("{a} {}", num(b.max[i] - b.min[i], 3)))
        .collect::<Vec<_>>()
        .join(", ");
    Some(format!(
        "the coordinates lie near {}, where adjacent doubles are about {} apart, but the cloud spans only {ext}: rounding has erased its shape (fewer than {PRECISION_ULPS} representable steps across it)",
        num(mag, 3),
        num(step, 2)
    ))
}

/// The slicing decided by passes 0 and 1.
///
/// The two per-slice arrays (slab edges and point counts, 8 bytes per
/// slice each) are not encoded into the journal, which is replaced every
/// checkpoint: [`Plan::save_arrays`] writes them once, beside it, to
/// `plan-edges.bin` and `plan-counts.bin` (little-endian), and the journal
/// records their lengths and xxh3 digests (`run::journal::Journal::load`
/// maps them back and checks them). With millions of slices they are
/// mapped, not held in anonymous memory (`slicing::array`).
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Unit slicing direction.
    pub normal: [f64; 3],
    /// Slab edges.
    pub edges: SliceArray<f64>,
    /// Whether the tiling was uniform: `(anchor, thickness, shift)`.
    pub uniform: Option<(f64, f64, i64)>,
    /// Points per slice.
    pub counts: SliceArray<u64>,
    /// Heights outside the tiling clamp to the end slabs.
    pub clamp: bool,
    /// Points outside an explicit `--range`.
    pub outside: u64,
    /// Non-finite points the source skipped.
    pub skipped_nonfinite: u64,
    /// How the thickness was chosen (printed and summarised).
    pub thickness_note: String,
    /// Where the tiled extent came from: `"header"`, `"scanned"` or `"range"`.
    pub extent_from: String,
    /// Warnings about the input found while planning (summarised).
    pub warnings: Vec<String>,
}

/// Where [`Plan::save_arrays`] puts the edges, inside the state directory.
pub const PLAN_EDGES_FILE: &str = "plan-edges.bin";
/// Where [`Plan::save_arrays`] puts the counts, inside the state directory.
pub const PLAN_COUNTS_FILE: &str = "plan-counts.bin";

impl Plan {
    /// Writes the edges and counts beside the journal (`state_dir` is
    /// `OUTDIR/.xsect`), synced; call before the first journal that holds
    /// this plan is saved.
    pub fn save_arrays(&self, state_dir: &Path) -> Result<()> {
        self.edges.save(&state_dir.join(PLAN_EDGES_FILE))?;
        self.counts.save(&state_dir.join(PLAN_COUNTS_FILE))
    }
}

/// A run's slicing options (`--axis`, `--thickness`, `--slices`,
/// `--adaptive`, `--range`): what passes 0–1 plan the slabs from.
#[derive(Debug, Clone)]
pub struct Slicing {
    /// Slicing direction.
    pub axis: Axis,
    /// Thickness, if given.
    pub thickness: Option<f64>,
    /// Slice count, if given.
    pub slices: Option<u64>,
    /// Adaptive thickness.
    pub adaptive: bool,
    /// Range along the axis.
    pub range: Option<AxisRange>,
}

/// What a plan is made from: the run's slicing options and where it may
/// keep the decoded points.
#[derive(Debug, Clone)]
pub struct Planner {
    /// The input file (for messages, and to tell whether it is a cache).
    pub input: PathBuf,
    /// How to slice.
    pub slicing: Slicing,
    /// Threads the passes may read on.
    pub threads: usize,
    /// The memory budget (the adaptive pass keeps within it).
    pub memory: u64,
    /// Where the decoded points of LAZ and text inputs go (`decoded.pts`).
    pub tmp_dir: PathBuf,
}

/// A plan and what its passes leave for pass 2.
pub struct Planned {
    /// The plan.
    pub plan: Plan,
    /// The decoded-point cache later passes read instead of the input
    /// (LAZ and text), once it exists.
    pub reread: Option<RawPointFile>,
    /// When pass 1 counted per part ([`PointSource::read_part`], one part
    /// per thread), each part's per-slice counts, for the parallel binning
    /// of pass 2.
    pub part_counts: Option<Vec<SliceArray<u64>>>,
    /// The whole input's content hash when pass 1's threads computed it
    /// behind their readers.
    pub content: Option<u64>,
}

/// What the passes leave behind as they go ([`Planned`] without the plan).
#[derive(Default)]
struct Reading {
    reread: Option<RawPointFile>,
    part_counts: Option<Vec<SliceArray<u64>>>,
    content: Option<u64>,
}

/// The slabs a pass 1 counts into.
#[derive(Clone, Copy)]
struct Slabs<'t> {
    tiling: &'t Tiling,
    normal: DVec3,
    /// Heights outside the tiling go to the end slabs.
    clamp: bool,
}

/// The decoded-point cache while pass 0 or 1 writes it.
struct Tee {
    writer: Option<RawPointWriter>,
    path: PathBuf,
}

impl Tee {
    /// The writer, while it is still being written.
    fn writer(&mut self) -> Option<&mut RawPointWriter> {
        self.writer.as_mut()
    }

    /// After a pass that teed: closes the cache and opens it for rereading.
    fn finish_into(&mut self, reading: &mut Reading) -> Result<()> {
        if let Some(w) = self.writer.take() {
            w.finish()?;
            reading.reread = Some(RawPointFile::open(&self.path)?);
        }
        Ok(())
    }
}

impl Planner {
    /// Passes 0 and 1: direction, tiling and per-slice counts (`stages`
    /// gets each pass's wall time).
    pub fn make(
        &self,
        source: &dyn PointSource,
        progress: &Progress,
        stages: &mut Vec<(String, f64)>,
    ) -> Result<Planned> {
        let info = source.info().clone();
        // warnings about the input found while planning (summarised)
        let mut warnings = Vec::new();
        if let Some(w) = self.unusable_bounds(source, &info) {
            progress.message(&format!("xsect: warning: {}: {w}", self.input.display()));
            warnings.push(w);
        }
        let decode_once = matches!(info.format, Format::Laz | Format::Xyz)
            && !crate::source::cache::is_raw_point_file(&self.input);
        let path = self.tmp_dir.join("decoded.pts");
        let mut tee = Tee {
            writer: if decode_once {
                Some(RawPointWriter::create(&path)?)
            } else {
                None
            },
            path,
        };
        let mut reading = Reading::default();
        let random_access = source.details().random_access;
        let default_thickness = self.slicing.thickness.is_none() && self.slicing.slices.is_none();
        let need_stats = matches!(self.slicing.axis, Axis::Pca)
            || (self.slicing.range.is_none() && info.bounds.is_none())
            || (default_thickness && !random_access);
        let mut stats: Option<CloudStats> = None;
        let mut skipped = 0;
        if need_stats {
            let t = Instant::now();
            let mut cs = CloudStats::default();
            let st = self.read_pass(source, "pass 0 scan", tee.writer(), progress, &mut |c| {
                cs.add(c)
            })?;
            skipped = st.skipped_nonfinite;
            stats = Some(cs);
            stages.push(("pass 0 scan".into(), t.elapsed().as_secs_f64()));
            tee.finish_into(&mut reading)?;
        }
        let normal = self.normal(stats.as_ref())?;
        let (lo, hi) = self.extent(stats.as_ref().map(|s| s.bounds).or(info.bounds), normal)?;
        let mut thickness = Thickness {
            planner: self,
            source,
            stats: stats.as_ref(),
            sample: None,
        };
        let (mut tiling, mut note) = thickness.tiling(lo, hi)?;
        // pass 1: the histogram
        let t = Instant::now();
        let clamp = self.slicing.range.is_none();
        let (mut st, mut h) = self.count_pass(
            source,
            &mut reading,
            tee.writer(),
            Slabs {
                tiling: &tiling,
                normal,
                clamp,
            },
            progress,
        )?;
        tee.finish_into(&mut reading)?;
        // The header's bounds planned the slabs: when the points reach beyond
        // them (more than the header's rounding), the plan is made again from
        // the extent pass 1 measured, and counted again.
        let mut extent_from = match (self.slicing.range.is_some(), stats.is_some()) {
            (true, _) => "range",
            (false, true) => "scanned",
            (false, false) => "header",
        };
        if extent_from == "header" && h.total() > 0 {
            if let Some(w) = header_disagrees(&info, normal, (lo, hi), h.extent) {
                progress.message(&format!(
                    "xsect: warning: {}: {w} (one more counting pass)",
                    self.input.display()
                ));
                warnings.push(w);
                extent_from = "scanned";
                let [min, max] = h.extent;
                (tiling, note) = thickness.tiling(min, max)?;
                (st, h) = self.count_pass(
                    source,
                    &mut reading,
                    None,
                    Slabs {
                        tiling: &tiling,
                        normal,
                        clamp,
                    },
                    progress,
                )?;
            }
        }
        if !need_stats {
            skipped = st.skipped_nonfinite;
        }
        stages.push(("pass 1 count".into(), t.elapsed().as_secs_f64()));
        let outside = h.outside;
        let (tiling, counts, note) =
            self.finish(source, &mut reading, h, tiling, note, normal, progress)?;
        let (edges, uniform) = tiling.into_parts();
        Ok(Planned {
            plan: Plan {
                normal: normal.to_array(),
                edges,
                uniform,
                counts,
                clamp,
                outside,
                skipped_nonfinite: skipped,
                thickness_note: note,
                extent_from: extent_from.to_string(),
                warnings,
            },
            reread: reading.reread,
            part_counts: reading.part_counts,
            content: reading.content,
        })
    }

    /// A LAS header whose bounds no point can match, when nothing else gives
    /// the extent: said, then scanned.
    fn unusable_bounds(&self, source: &dyn PointSource, info: &SourceInfo) -> Option<String> {
        if self.slicing.range.is_some() || info.bounds.is_some() {
            return None;
        }
        source
            .details()
            .warnings
            .into_iter()
            .find(|w| w.starts_with(crate::source::las::UNUSABLE_BOUNDS))
    }

    /// The unit slicing direction: the given axis, or pass 0's principal axis.
    fn normal(&self, stats: Option<&CloudStats>) -> Result<DVec3> {
        match self.slicing.axis.fixed_normal() {
            Some(n) => Ok(n),
            None => stats
                .and_then(|s| s.moments.principal_axis())
                .ok_or_else(|| {
                    Error::bad_input(
                        &self.input,
                        None,
                        "--axis pca needs at least two distinct points",
                        "give an explicit --axis",
                    )
                }),
        }
    }

    /// The heights `[lo, hi]` to tile along `normal`: the `--range`, or the
    /// extent of `bounds` (measured or the header's); refused when the
    /// coordinates overflow, have lost their shape to rounding, or the
    /// cloud is empty.
    fn extent(&self, bounds: Option<Bounds>, normal: DVec3) -> Result<(f64, f64)> {
        if let Some(what) = bounds.as_ref().and_then(|b| b.overflow()) {
            return Err(Error::bad_input(
                &self.input,
                None,
                what,
                "the file holds points with absurd coordinates (e.g. ±1e308): remove them, or fix the file's scale/offset",
            ));
        }
        if let Some(what) = bounds.as_ref().and_then(precision_lost) {
            return Err(Error::bad_input(
                &self.input,
                None,
                what,
                "shift the coordinates towards the origin (subtract a common offset from every point) and run again; a double holds about 16 significant digits, so a cloud far from the origin must be stored relative to a nearby offset",
            ));
        }
        match (self.slicing.range, bounds) {
            (Some(r), _) => Ok((r.lo, r.hi)),
            (None, Some(b)) if !b.is_empty() => {
                let mut lo = f64::INFINITY;
                let mut hi = f64::NEG_INFINITY;
                for k in 0..8 {
                    let c = DVec3::new(
                        if k & 1 == 0 { b.min[0] } else { b.max[0] },
                        if k & 2 == 0 { b.min[1] } else { b.max[1] },
                        if k & 4 == 0 { b.min[2] } else { b.max[2] },
                    );
                    let t = c.dot(normal);
                    lo = lo.min(t);
                    hi = hi.max(t);
                }
                Ok((lo, hi))
            }
            _ => Err(Error::bad_input(
                &self.input,
                None,
                "the cloud has no points",
                "check the file; xsect needs at least a few points to slice",
            )),
        }
    }

    /// After pass 1: refuses an empty count, trims the end slabs (and the
    /// per-part counts with them), keeps the per-part counts only when they
    /// add up, and runs the adaptive pass when asked.
    #[allow(clippy::too_many_arguments)] // the pass's results, each used once
    fn finish(
        &self,
        source: &dyn PointSource,
        reading: &mut Reading,
        h: Histogram,
        tiling: Tiling,
        note: String,
        normal: DVec3,
        progress: &Progress,
    ) -> Result<(Tiling, SliceArray<u64>, String)> {
        let clamp = h.clamp;
        if h.total() == 0 {
            return Err(Error::bad_input(
                &self.input,
                None,
                if clamp {
                    "the cloud has no (finite) points".to_string()
                } else {
                    format!(
                        "no points fall inside --range {}",
                        self.slicing
                            .range
                            .map(|r| r.to_string())
                            .unwrap_or_default()
                    )
                },
                "check the file and the --axis / --range",
            ));
        }
        // the per-part counts follow the trim of the end slabs
        let (first, last) = h.occupied();
        let (tiling, counts) = if clamp {
            h.finish_clamped(tiling)?
        } else {
            (tiling, h.counts)
        };
        let part_counts = &mut reading.part_counts;
        if let Some(parts) = part_counts.as_mut() {
            if counts.len() != parts.first().map_or(0, |p| p.len()) {
                for p in parts.iter_mut() {
                    *p = SliceArray::copy_of(p.get(first..=last).unwrap_or_default())?;
                }
            }
        }
        let consistent = part_counts.as_ref().is_some_and(|parts| {
            (0..counts.len()).all(|i| {
                parts
                    .iter()
                    .map(|p| p.get(i).copied().unwrap_or(0))
                    .sum::<u64>()
                    == counts[i]
            })
        });
        if !consistent || self.slicing.adaptive {
            *part_counts = None;
        }
        if !self.slicing.adaptive {
            return Ok((tiling, counts, note));
        }
        let src: &dyn PointSource = match reading.reread.as_ref() {
            Some(r) => r,
            None => source,
        };
        let (t, c, n) = crate::slicing::adaptive::adapt(
            src,
            &tiling,
            &counts,
            normal,
            clamp,
            self.memory,
            progress,
        )?;
        Ok((t, SliceArray::from_vec(c), format!("{note}; {n}")))
    }
}

/// When pass 1's extent `[min, max]` disagrees with the header's `[lo, hi]`
/// along `normal` (points beyond it by more than the header's rounding, or
/// along x, y or z a header much wider than the points): the warning.
fn header_disagrees(
    info: &SourceInfo,
    normal: DVec3,
    (lo, hi): (f64, f64),
    [min, max]: [f64; 2],
) -> Option<String> {
    let scale = info.scale.unwrap_or([0.0; 3]);
    let tol: f64 = (0..3)
        .map(|i| normal[i].abs() * (scale[i].abs() * 0.5 + 1e-9))
        .sum::<f64>()
        + 1e-12 * lo.abs().max(hi.abs());
    // along an oblique axis the box's corners reach beyond the points
    let axis_aligned = normal.to_array().iter().filter(|c| c.abs() == 1.0).count() == 1;
    let (was, now) = (
        format!("[{}, {}]", num(lo), num(hi)),
        format!("[{}, {}]", num(min), num(max)),
    );
    if min < lo - tol || max > hi + tol {
        Some(format!(
            "points lie outside the header's bounds: along the slicing axis they span {now}, the header says {was}; the slices are planned from the scanned extent instead"
        ))
    } else if axis_aligned && max - min < HEADER_NARROWER * (hi - lo) - tol {
        Some(format!(
            "the header's bounds are much wider than the points: along the slicing axis the points span {now}, the header says {was}; the slices are planned from the scanned extent instead"
        ))
    } else {
        None
    }
}

/// Chooses the tiling of an extent: the given thickness or slice count, or
/// the default from the estimated point spacing (its sample drawn once,
/// also when the plan is made again).
struct Thickness<'a> {
    planner: &'a Planner,
    source: &'a dyn PointSource,
    stats: Option<&'a CloudStats>,
    sample: Option<PointSample>,
}

impl Thickness<'_> {
    /// Slabs of thickness `th` from `lo`. Without `--range`, every slab gets
    /// the full thickness: the last one ends at or above the highest point
    /// instead of being cut there (a cut slab would put its mid-plane just
    /// under a top face).
    fn uniform(&self, lo: f64, hi: f64, th: f64) -> Result<Tiling> {
        let mut t = Tiling::uniform(lo, hi, th)?;
        if self.planner.slicing.range.is_none() {
            let end = lo + t.len() as f64 * th;
            t.extend_to(lo, end);
        }
        Ok(t)
    }

    /// The tiling of `[lo, hi]` and how its thickness was chosen.
    fn tiling(&mut self, lo: f64, hi: f64) -> Result<(Tiling, String)> {
        if let Some(t) = self.planner.slicing.thickness {
            return Ok((
                self.uniform(lo, hi, t)?,
                format!("thickness {} (given)", num(t)),
            ));
        }
        if let Some(n) = self.planner.slicing.slices {
            let t = Tiling::with_count(lo, hi, n)?;
            let th = (hi - lo) / n as f64;
            return Ok((t, format!("thickness {} ({n} slices given)", num(th))));
        }
        // the estimator and factor of `xsect info`'s suggested thickness
        let sample = match &mut self.sample {
            Some(s) => s,
            empty => empty.insert(match self.stats {
                Some(s) => s.sample(),
                None => self.source.sample(stats::SAMPLE_POINTS, 0x5eed)?,
            }),
        };
        let est = crate::source::spacing::estimate(sample);
        let span = (hi - lo).max(f64::MIN_POSITIVE);
        let (th, why) = match est {
            Some(e) => {
                let th = e.suggested_thickness().max(span / MAX_DEFAULT_SLICES);
                (
                    th,
                    format!(
                        "default: {} × estimated point spacing {} as `xsect info` suggests, at most {MAX_DEFAULT_SLICES} slices",
                        crate::source::spacing::THICKNESS_FACTOR,
                        crate::numfmt::fixed(e.spacing, 4)
                    ),
                )
            }
            None => (
                span / 100.0,
                "default: 100 slices (spacing unknown)".to_string(),
            ),
        };
        let th = th.max(span * 1e-12).max(f64::MIN_POSITIVE);
        Ok((
            self.uniform(lo, hi, th)?,
            format!(
                "thickness {} ({why}; set --thickness or --slices to choose)",
                crate::numfmt::fixed(th, 6)
            ),
        ))
    }
}
