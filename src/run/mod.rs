//! The out-of-core run behind `xsect run`: the [`Job`] that joins the
//! stages (`docs/run.md`).
//!
//! ```text
//! PointSource --point chunk (Vec<DVec3>)--> binning (+ spill)
//!   --FinishedSlice--> workers (SliceProcessor) --SliceResult--> writer --> CurveSink(s)
//! ```
//!
//! * [`crate::plan`]: passes 0 and 1 (the slicing plan).
//! * [`crate::binning`] (pass 2): routes points into per-slice buffers and
//!   hands a slice to the workers the moment its last point arrives
//!   (count-based completion); its `spill` moves partial slices to disk to
//!   stay under the memory budget ([`crate::memory`]).
//! * [`workers`]: N threads running a [`SliceProcessor`] per slice; a failure
//!   (error or panic) becomes a failed record, and the run goes on.
//! * [`writer`]: a reorder buffer that emits records in slice order to every
//!   sink and checkpoints them into the [`journal`] for `--resume`; before
//!   writing, it passes each record through the [`crate::carry`] (holes an
//!   occluder hid in some slices, carried over from the slices that saw them).
//! * [`crate::source::cache`]: the raw decoded-point file, so LAZ / text
//!   inputs are decoded once.
//! * [`crate::progress`], [`summary`]: what the user sees.
//! * [`outdir`]: which files in OUTDIR xsect wrote (only those are ever
//!   deleted or overwritten) and the lock that keeps a second command out.
//! * [`crate::signals`]: SIGINT / SIGTERM stop the run at the next checkpoint.
//!
//! Every channel between stages is a bounded `crossbeam-channel`.

mod budget;
pub mod journal;
pub mod outdir;
mod stages;
mod start;
pub mod summary;
pub mod workers;
pub mod writer;

pub use budget::{required_memory, FACE_SLICE_RATIO, WORKER_BYTES_PER_POINT};
pub use workers::{plane_extent_overflow, GeometryProcessor, SliceProcessor, SliceResult};

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use glam::DVec3;

use crate::binning::spill::Spill;
use crate::binning::{BinPlan, BinStats};
use crate::carry::CarryParams;
use crate::geometry::ExtractParams;
use crate::memory::{default_budget, peak_rss, AnonPeakSampler};
use crate::output::{self, OutputFormat, OutputOptions};
pub use crate::plan::Slicing;
use crate::plan::{Plan, Planner};
use crate::progress::Progress;
use crate::slicing::array::SliceArray;
use crate::slicing::{Axis, Tiling};
use crate::source::cache::{open_input, RawPointFile};
use crate::source::hash::content_hash;
use crate::source::PointSource;
use crate::{Error, Result};
use journal::{journal_path, Fingerprint, JobParams, Journal};
use outdir::{Found, OutdirLock, Ownership};
use stages::Pass2;
use start::{RemoveOnDrop, ScratchDir, Start};
use summary::Summary;

/// Default seconds between checkpoints (`XSECT_CHECKPOINT_MS` overrides, for tests).
pub const CHECKPOINT_EVERY: Duration = Duration::from_secs(1);

/// A fully specified run (the library entry point; the CLI builds one from
/// its `RunArgs`, `cli::run`).
#[derive(Debug, Clone)]
pub struct Job {
    /// Input file.
    pub input: PathBuf,
    /// Output directory.
    pub outdir: PathBuf,
    /// How to slice.
    pub slicing: Slicing,
    /// Worker threads.
    pub threads: usize,
    /// Memory budget in bytes.
    pub memory: u64,
    /// Continue an earlier run.
    pub resume: bool,
    /// Discard an earlier run.
    pub force: bool,
    /// Output formats.
    pub formats: Vec<OutputFormat>,
    /// Writer options.
    pub output: OutputOptions,
    /// Geometry parameters.
    pub extract: ExtractParams,
    /// Hole continuation across slices.
    pub carry: CarryParams,
    /// Time between checkpoints.
    pub checkpoint_every: Duration,
    /// Worker memory charged per point in flight.
    pub worker_bytes_per_point: u64,
}

/// What a finished job reports.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// The summary (also in `summary.json`).
    pub summary: Summary,
    /// Binning statistics of this invocation.
    pub bin: BinStats,
}

/// The cores this process may run on (`std::thread::available_parallelism`:
/// CPU affinity and cgroup quotas included; 2 when unknown).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(2, |n| n.get())
}

/// `--threads` is capped at this many worker threads per core
/// ([`max_threads`]). The workers are CPU-bound, so threads beyond the cores
/// only add memory (a stack and a slice in flight each) and switching; a
/// little oversubscription is allowed for machines whose reported core count
/// is lower than what they run (quotas, tests), not thousands of threads.
pub const MAX_THREADS_PER_CORE: usize = 4;

/// The most worker threads a run starts: [`MAX_THREADS_PER_CORE`] × [`cores`].
pub fn max_threads() -> usize {
    cores().saturating_mul(MAX_THREADS_PER_CORE).max(1)
}

impl Job {
    /// Whether the input's header promises a cloud whose points fit in half
    /// the budget (the binner's direct mode; see
    /// [`crate::memory::configure_allocator`]). False when the count is
    /// unknown or the input cannot be opened (the run reports that).
    pub fn cloud_fits_hint(&self) -> bool {
        let Ok(src) = open_input(&self.input) else {
            return false;
        };
        src.info()
            .point_count
            .is_some_and(|n| crate::binning::fits_direct(n, self.memory))
    }

    /// What plans this job's slices (passes 0 and 1).
    fn planner(&self) -> Planner {
        Planner {
            input: self.input.clone(),
            slicing: self.slicing.clone(),
            threads: self.threads,
            memory: self.memory,
            tmp_dir: self.tmp_dir(),
        }
    }

    /// A job with defaults for everything but input, output and slicing
    /// (library and test use).
    pub fn new(input: &Path, outdir: &Path, axis: Axis, thickness: Option<f64>) -> Self {
        Job {
            input: input.to_path_buf(),
            outdir: outdir.to_path_buf(),
            slicing: Slicing {
                axis,
                thickness,
                slices: None,
                adaptive: false,
                range: None,
            },
            threads: cores(),
            memory: default_budget(),
            resume: false,
            force: false,
            formats: vec![OutputFormat::Jsonl],
            output: OutputOptions::default(),
            extract: ExtractParams::default(),
            carry: CarryParams::default(),
            checkpoint_every: CHECKPOINT_EVERY,
            worker_bytes_per_point: WORKER_BYTES_PER_POINT,
        }
    }

    /// [`BinPlan::window`]: the slices the workers and the writer may hold
    /// at once above the writer's next index (the queues, the workers, the
    /// hole continuation's look-ahead, and as much again for slices that
    /// finish out of order).
    fn dispatch_window(&self) -> u64 {
        (2 * (3 * self.threads + crate::carry::LOOK_AHEAD) + 64) as u64
    }

    fn params(&self) -> JobParams {
        JobParams {
            input: self.input.display().to_string(),
            axis: self.slicing.axis.to_string(),
            thickness: self.slicing.thickness,
            slices: self.slicing.slices,
            range: self.slicing.range.map(|r| [r.lo, r.hi]),
            adaptive: self.slicing.adaptive,
            formats: self.formats.clone(),
            extract: serde_json::to_string(&self.extract).unwrap_or_default(),
            output: serde_json::to_string(&self.output).unwrap_or_default(),
            carry: serde_json::to_string(&self.carry).unwrap_or_default(),
        }
    }

    /// Runs the job with `processor` for the per-slice work.
    pub fn run(&self, processor: &dyn SliceProcessor, progress: &Progress) -> Result<RunReport> {
        if let Some(formats) = self.resumed_formats_order() {
            let job = Job {
                formats,
                ..self.clone()
            };
            return job.run_job(processor, progress);
        }
        self.run_job(processor, progress)
    }

    fn run_job(&self, processor: &dyn SliceProcessor, progress: &Progress) -> Result<RunReport> {
        let t_start = Instant::now();
        let sampler = AnonPeakSampler::start(Duration::from_millis(10));
        self.check_options()?;
        let source = open_input(&self.input)?;
        self.prepare_outdir()?;
        // held until this function returns: nobody else writes here meanwhile
        let _lock = OutdirLock::acquire(&self.outdir, "run")?;
        self.check_input_outside_state_dir()?;
        self.clear_and_probe()?;
        let fp = Fingerprint::of(&self.input)?;
        let params = self.params();
        let (mut journal, delete) = match self.open_journal(&fp, &params, progress)? {
            Start::Fresh { journal, delete } => (journal, Some(delete)),
            Start::Resume(j) => (j, None),
        };
        let jpath = journal_path(&self.outdir);
        if journal.finished {
            return self.already_finished(journal, t_start, sampler, progress);
        }
        std::fs::create_dir_all(self.tmp_dir()).map_err(|e| Error::io(&self.tmp_dir(), e))?;
        // whatever ends the run (an error, a full disk, a signal), the
        // temporary files go (and a journal temporary a failed save left):
        // no later run reads them
        let _tmp = RemoveOnDrop {
            dir: self.tmp_dir(),
            file: jpath.with_extension("bin.tmp"),
        };
        // large per-slice arrays are mapped from scratch files there
        let _scratch = ScratchDir::set(&self.tmp_dir());

        let mut stages: Vec<(String, f64)> = Vec::new();
        // the source later passes read: the original, or the decoded cache
        let (reread, part_counts) = if journal.plan.is_none() {
            let fresh = delete.is_none();
            self.plan_into(&mut journal, source.as_ref(), fresh, progress, &mut stages)?
        } else {
            (None, None)
        };
        // the plan stays in the journal (every checkpoint records it): the
        // tiling and the binner get the one copy of its arrays they own
        let Some(plan) = journal.plan.as_ref() else {
            return Err(Error::internal(
                "the run has no slicing plan",
                "after passes 0 and 1",
            ));
        };
        let mut bin_plan = self.bin_plan(plan, journal.written, progress)?;
        let fit = budget::check(&bin_plan, self.memory)?;

        // the plan stands and every option is checked: only now does OUTDIR
        // change. The names are recorded before any file is created.
        self.claim_outdir(&journal, delete.as_deref())?;
        if delete.is_some() {
            plan.save_arrays(&self.state_dir())?;
            journal.save(&jpath)?;
        }
        let sinks = self.open_sinks(&journal)?;
        let want_preview = sinks.iter().any(|s| s.wants_points());
        progress.set_slices(plan.counts.len() as u64, journal.written);

        let spill = Spill::new(&self.tmp_dir().join("spill"))?;
        let resumed_from = journal.written;
        let pass_source: &dyn PointSource = match &reread {
            Some(r) => r,
            None => source.as_ref(),
        };
        let t_pass = Instant::now();
        // parallel binning: per-part counts of this very source, nothing
        // written yet, the direct mode (with the parts' bookkeeping set
        // aside too), and slices that complete late anyway
        let parallel_reserve = crate::binning::reserved_bytes(fit.occupied, self.threads as u64);
        let parallel_budget = self.memory.saturating_sub(parallel_reserve);
        let part_counts = part_counts.filter(|parts| {
            journal.written == 0
                && reread.is_none()
                && parallel_reserve <= self.memory / 2
                && fit.largest <= parallel_budget
                && crate::binning::fits_direct(plan.counts.iter().sum(), parallel_budget)
                && crate::binning::spread_over_parts(parts)
        });
        bin_plan.budget = if part_counts.is_some() {
            parallel_budget
        } else {
            self.memory - fit.reserve
        };
        let pass = Pass2 {
            source: pass_source,
            part_counts,
            plan: bin_plan,
            spill,
            processor,
            sinks,
            journal,
            want_preview,
        };
        let (mut journal, bin) = self.bin_and_extract(pass, progress, &mut stages)?;
        stages.push((
            "pass 2 total (bin + extract + write)".into(),
            t_pass.elapsed().as_secs_f64(),
        ));
        // what a --resume of the finished run checks the outputs against
        let t = Instant::now();
        journal.outputs = self.hash_outputs(&journal)?;
        journal.save(&jpath)?;
        stages.push(("output hashes".into(), t.elapsed().as_secs_f64()));
        let _ = std::fs::remove_dir_all(self.tmp_dir());
        progress.clear();
        let mut summary = self.summary(&journal, &bin, t_start, stages, sampler.stop());
        summary.resumed_from_slice = resumed_from;
        summary.write(&self.outdir)?;
        if !progress.is_quiet() {
            for l in summary.lines() {
                crate::progress::stderr_line(&l);
            }
        }
        Ok(RunReport { summary, bin })
    }

    /// Every option is validated before OUTDIR is touched.
    fn check_options(&self) -> Result<()> {
        if self.formats.is_empty() {
            return Err(Error::usage(
                "no output format given",
                "use --formats jsonl[,…]",
            ));
        }
        crate::output::units::LengthUnit::parse(&self.output.units)?;
        if self.threads == 0 {
            return Err(Error::usage(
                "--threads 0: at least one worker thread is needed",
                "use --threads 1 or more (or leave it out: one per core)",
            ));
        }
        Ok(())
    }

    /// A `--resume` of a finished run: its outputs checked against what it
    /// recorded, nothing written but a missing summary.
    fn already_finished(
        &self,
        mut journal: Journal,
        t_start: Instant,
        sampler: AnonPeakSampler,
        progress: &Progress,
    ) -> Result<RunReport> {
        self.verify_finished(&journal)?;
        if journal.outputs.is_empty() {
            // finished before its outputs were hashed: from now on
            journal.outputs = self.hash_outputs(&journal)?;
            journal.save(&journal_path(&self.outdir))?;
        }
        progress.message(&format!(
            "xsect: the run in {} is already finished; nothing to do",
            self.outdir.display()
        ));
        let summary = self.summary(
            &journal,
            &BinStats::default(),
            t_start,
            Vec::new(),
            sampler.stop(),
        );
        if !self.outdir.join("summary.json").is_file() {
            // a crash between the last checkpoint and the summary
            summary.write(&self.outdir)?;
        }
        Ok(RunReport {
            summary,
            bin: BinStats::default(),
        })
    }

    /// Passes 0 and 1 into `journal` (with the whole input's hash), saved
    /// at once when the run is `fresh` in its OUTDIR (else once the earlier
    /// run's files are gone). What the passes leave for pass 2: the decoded
    /// cache and the per-part counts.
    #[allow(clippy::type_complexity)]
    fn plan_into(
        &self,
        journal: &mut Journal,
        source: &dyn PointSource,
        fresh: bool,
        progress: &Progress,
        stages: &mut Vec<(String, f64)>,
    ) -> Result<(Option<RawPointFile>, Option<Vec<SliceArray<u64>>>)> {
        let planned = self.planner().make(source, progress, stages)?;
        // the whole input's hash: from pass 1's threads, or (LAZ,
        // text, one thread) read now, its pages fresh from pass 1
        journal.fingerprint.content_hash = Some(match planned.content {
            Some(h) => h,
            None => {
                let t = Instant::now();
                let h = content_hash(&self.input, self.threads)?;
                stages.push(("input hash".into(), t.elapsed().as_secs_f64()));
                h
            }
        });
        if fresh {
            planned.plan.save_arrays(&self.state_dir())?;
        }
        journal.plan = Some(planned.plan);
        if fresh {
            journal.save(&journal_path(&self.outdir))?;
        }
        Ok((planned.reread, planned.part_counts))
    }

    /// The binner's plan from the journal's (`written` slices already
    /// done), and the slicing said on stderr.
    fn bin_plan(&self, plan: &Plan, written: u64, progress: &Progress) -> Result<BinPlan> {
        let tiling =
            Tiling::from_parts(SliceArray::copy_of(&plan.edges)?, plan.uniform).map_err(|e| {
                Error::Resume {
                    what: format!("the journal's slicing plan is unusable: {e}"),
                    hint: "rerun with --force".into(),
                }
            })?;
        let normal = DVec3::from_array(plan.normal);
        let total_slices = plan.counts.len() as u64;
        progress.message(&format!(
            "xsect: slicing along ({:.6}, {:.6}, {:.6}): {} slices over [{}, {}]; {}",
            normal.x,
            normal.y,
            normal.z,
            total_slices,
            crate::numfmt::num(tiling.span()[0]),
            crate::numfmt::num(tiling.span()[1]),
            plan.thickness_note
        ));
        if written > 0 {
            progress.message(&format!(
                "xsect: resuming: {written} of {total_slices} slices already written"
            ));
        }
        Ok(BinPlan {
            normal,
            tiling: std::sync::Arc::new(tiling),
            counts: SliceArray::copy_of(&plan.counts)?,
            clamp: plan.clamp,
            skip_below: written,
            budget: self.memory,
            worker_bytes_per_point: self.worker_bytes_per_point,
            window: self.dispatch_window(),
        })
    }

    /// Records the names this run writes in OUTDIR's manifest (a fresh run
    /// first deletes the files of the earlier one, `delete`; a resumed one
    /// keeps the names recorded already).
    fn claim_outdir(&self, journal: &Journal, delete: Option<&[Found]>) -> Result<()> {
        let mut names = outdir::run_names(&self.formats);
        match delete {
            Some(old) => outdir::remove(&self.outdir, old)?,
            None => names.extend(
                Ownership::load(&self.outdir, Some(journal))?
                    .names()
                    .iter()
                    .cloned(),
            ),
        }
        Ownership::record(&self.outdir, &names)
    }

    /// The sinks: fresh, or reopened at their checkpoints.
    fn open_sinks(&self, journal: &Journal) -> Result<Vec<Box<dyn output::CurveSink>>> {
        let mut sinks = Vec::new();
        for (k, f) in self.formats.iter().enumerate() {
            let state = if journal.sinks.len() == self.formats.len() {
                Some(&journal.sinks[k])
            } else {
                None
            };
            sinks.push(output::create(*f, &self.outdir, &self.output, state)?);
        }
        Ok(sinks)
    }

    fn summary(
        &self,
        j: &Journal,
        bin: &BinStats,
        t_start: Instant,
        stages: Vec<(String, f64)>,
        peak_anon: u64,
    ) -> Summary {
        let wall = t_start.elapsed().as_secs_f64();
        let plan = j.plan.as_ref();
        Summary {
            input: self.input.display().to_string(),
            outdir: self.outdir.display().to_string(),
            outputs: self
                .output_paths()
                .iter()
                .map(|p| p.display().to_string())
                .collect(),
            normal: plan.map_or([0.0; 3], |p| p.normal),
            thickness: plan.map_or(String::new(), |p| p.thickness_note.clone()),
            plan_extent: plan.map_or(String::new(), |p| p.extent_from.clone()),
            warnings: plan.map_or(Vec::new(), |p| p.warnings.clone()),
            points: j.totals.points,
            points_outside_range: plan.map_or(0, |p| p.outside),
            points_nonfinite: plan.map_or(0, |p| p.skipped_nonfinite),
            slices: plan.map_or(0, |p| p.counts.len() as u64),
            loops: j.totals.loops,
            holes: j.totals.holes,
            carried_holes: j.totals.carried,
            outliers_dropped: j.totals.outliers,
            failed_slices: j.totals.failed,
            failed_slice_indices: j.totals.failed_slices.clone(),
            resumed_from_slice: 0,
            wall_seconds: wall,
            points_per_second: bin.points as f64 / wall.max(1e-9),
            stage_seconds: stages,
            peak_rss_bytes: peak_rss().unwrap_or(0),
            peak_anon_rss_bytes: peak_anon,
            memory_budget_bytes: self.memory,
            spilled_bytes: bin.spilled_bytes,
            threads: self.threads,
        }
    }
}
