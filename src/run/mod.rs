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

pub mod journal;
pub mod outdir;
pub mod summary;
pub mod workers;
pub mod writer;

pub use workers::{plane_extent_overflow, GeometryProcessor, SliceProcessor, SliceResult};

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use crossbeam_channel::bounded;
use glam::DVec3;

use crate::binning::spill::Spill;
use crate::binning::{BinPlan, BinStats, Binner};
use crate::carry::{CarryParams, HoleCarry};
use crate::error::stopped;
use crate::geometry::ExtractParams;
use crate::memory::{
    default_budget, human_bytes, peak_rss, thread_cpu_seconds, AnonPeakSampler, Ledger,
};
use crate::output::{self, OutputFormat, OutputOptions};
use crate::plan::Planner;
use crate::progress::Progress;
use crate::slicing::array::SliceArray;
use crate::slicing::{Axis, AxisRange, Tiling};
use crate::source::cache::{open_input, RawPointFile};
use crate::source::hash::{content_hash, content_hash_of};
use crate::source::PointSource;
use crate::source::CHUNK_POINTS;
use crate::{Error, Result};
use journal::{journal_path, Fingerprint, JobParams, Journal, OutputHash, Totals, VERSION};
use outdir::{Found, OutdirLock, Ownership};
use summary::Summary;
use workers::{run_worker, WorkerCtx};
use writer::Writer;

/// Working memory a worker is charged per point of a slice it holds, on top
/// of the 24 bytes of the point itself (triangulation, graphs, copies).
/// Measured: with 240 the anonymous peak exceeded the budget by about
/// 200–400 B per point in flight on top of the fixed overhead (20M points /
/// 64 MiB: +19 MiB; 100M / 256 MiB: +83 MiB), so the geometry's working set is
/// about 450–650 B per point.
pub const WORKER_BYTES_PER_POINT: u64 = 640;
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

/// How a run starts, decided before anything in OUTDIR changes.
enum Start {
    /// A new run; `delete`: the files of an earlier xsect run or export that
    /// it removes once its plan stands.
    Fresh {
        journal: Journal,
        delete: Vec<Found>,
    },
    /// Continue this journal.
    Resume(Journal),
}

/// Counts the newline bytes of `path` (streamed).
fn count_lines(path: &Path) -> Result<u64> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut buf = vec![0u8; 1 << 16];
    let mut n = 0u64;
    loop {
        let k = f.read(&mut buf).map_err(|e| Error::io(path, e))?;
        if k == 0 {
            return Ok(n);
        }
        n += buf[..k].iter().filter(|&&b| b == b'\n').count() as u64;
    }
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

/// Timing of one stage, summed over its threads: wall time busy (not
/// waiting on a channel) and thread CPU time.
#[derive(Default)]
struct StageClock(AtomicU64, AtomicU64);

impl StageClock {
    fn add(&self, d: Duration) {
        self.0.fetch_add(d.as_nanos() as u64, Ordering::Relaxed);
    }
    fn add_cpu(&self, secs: f64) {
        self.1.fetch_add((secs * 1e9) as u64, Ordering::Relaxed);
    }
    fn secs(&self) -> f64 {
        self.0.load(Ordering::Relaxed) as f64 * 1e-9
    }
    fn cpu(&self) -> f64 {
        self.1.load(Ordering::Relaxed) as f64 * 1e-9
    }
}

/// The first real error of any stage, plus the cancel flag the stages poll.
#[derive(Default)]
struct Failure {
    first: Mutex<Option<Error>>,
    cancel: AtomicBool,
}

impl Failure {
    fn set(&self, e: Error) {
        if let Ok(mut f) = self.first.lock() {
            if f.is_none() {
                *f = Some(e);
            }
        }
        self.cancel.store(true, Ordering::SeqCst);
    }
    fn take(&self) -> Option<Error> {
        self.first.lock().ok().and_then(|mut f| f.take())
    }
}

/// A slice with more than this many times the points of each neighbour
/// holds a face across the slicing axis: the memory hint does not suggest
/// thinner slices for it (they would not make it smaller).
pub const FACE_SLICE_RATIO: u64 = 4;

/// `x` (> 0) rounded down to `digits` significant digits, so that a
/// suggested thickness is never above the one computed.
fn round_down(x: f64, digits: i32) -> f64 {
    let e = x.abs().log10().floor() as i32 - (digits - 1);
    let p = 10f64.powi(e);
    let r = (x / p).floor() * p;
    if r > 0.0 && r.is_finite() {
        r
    } else {
        x
    }
}

/// The least `--memory` a plan runs under: the per-slice bookkeeping of
/// its `occupied` slices ([`crate::binning::reserved_bytes`], at most half of
/// the budget) plus room for its largest slice in flight (`largest`, bytes).
/// A refusal names this figure, so following its hint is accepted.
pub fn required_memory(occupied: u64, largest: u64) -> u64 {
    let reserve = crate::binning::reserved_bytes(occupied, 1);
    reserve
        .saturating_mul(2)
        .max(reserve.saturating_add(largest))
}

/// Sets the scratch directory of the per-slice arrays
/// ([`crate::slicing::array`]) while it lives.
struct ScratchDir;

impl ScratchDir {
    fn set(dir: &Path) -> Self {
        crate::slicing::array::set_scratch_dir(Some(dir));
        ScratchDir
    }
}

impl Drop for ScratchDir {
    fn drop(&mut self) {
        crate::slicing::array::set_scratch_dir(None);
    }
}

/// Removes a directory (and everything in it) and a file when dropped.
struct RemoveOnDrop {
    dir: PathBuf,
    file: PathBuf,
}

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
        let _ = std::fs::remove_file(&self.file);
    }
}

/// Adds the thread's CPU time since `.1` to the clock when dropped (any return path).
struct CpuOnDrop<'a>(&'a StageClock, f64);

impl Drop for CpuOnDrop<'_> {
    fn drop(&mut self) {
        self.0.add_cpu(thread_cpu_seconds() - self.1);
    }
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
            axis: self.axis,
            thickness: self.thickness,
            slices: self.slices,
            adaptive: self.adaptive,
            range: self.range,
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
            axis,
            thickness,
            slices: None,
            adaptive: false,
            range: None,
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
            axis: self.axis.to_string(),
            thickness: self.thickness,
            slices: self.slices,
            range: self.range.map(|r| [r.lo, r.hi]),
            adaptive: self.adaptive,
            formats: self.formats.clone(),
            extract: serde_json::to_string(&self.extract).unwrap_or_default(),
            output: serde_json::to_string(&self.output).unwrap_or_default(),
            carry: serde_json::to_string(&self.carry).unwrap_or_default(),
        }
    }

    fn state_dir(&self) -> PathBuf {
        self.outdir.join(".xsect")
    }

    fn tmp_dir(&self) -> PathBuf {
        self.state_dir().join("tmp")
    }

    /// Refuses an input inside OUTDIR's state directory (whose temporary
    /// files xsect deletes).
    fn check_input_outside_state_dir(&self) -> Result<()> {
        let (Ok(input), Ok(state)) = (self.input.canonicalize(), self.state_dir().canonicalize())
        else {
            return Ok(());
        };
        if input.starts_with(&state) {
            return Err(Error::usage(
                format!(
                    "the input {} lies inside xsect's state directory {}",
                    self.input.display(),
                    state.display()
                ),
                "move the input elsewhere; xsect deletes its temporary files there",
            ));
        }
        Ok(())
    }

    /// Refuses an OUTDIR that is not a directory. OUTDIR and its state
    /// directory are created by [`OutdirLock::acquire`], which removes them
    /// again when the run is refused before it writes anything.
    fn prepare_outdir(&self) -> Result<()> {
        if self.outdir.exists() && !self.outdir.is_dir() {
            return Err(Error::usage(
                format!("{} exists and is not a directory", self.outdir.display()),
                "choose another -o OUTDIR",
            ));
        }
        Ok(())
    }

    /// Under the lock: removes what an earlier run that failed or was killed
    /// left in the state directory that no later run reads (its temporary
    /// directory: spill files, the decoded-point cache, scratch arrays; a
    /// journal temporary that was never renamed), then proves OUTDIR is
    /// writable now rather than after an hour of reading. A full disk is
    /// told as such, with the file system to free space on.
    fn clear_and_probe(&self) -> Result<()> {
        let tmp = self.tmp_dir();
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        }
        let jtmp = journal_path(&self.outdir).with_extension("bin.tmp");
        match std::fs::remove_file(&jtmp) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(Error::io(&jtmp, e)),
            _ => {}
        }
        let probe = self.state_dir().join("write-test");
        std::fs::write(&probe, b"ok")
            .and_then(|_| std::fs::remove_file(&probe))
            .map_err(|e| {
                let _ = std::fs::remove_file(&probe);
                let hint = if crate::error::is_disk_full(&e) {
                    crate::error::disk_full_hint(&self.outdir, &e)
                } else {
                    "the output directory is not writable; fix its permissions or choose another -o OUTDIR".into()
                };
                Error::Io {
                    path: self.outdir.clone(),
                    hint,
                    source: e,
                }
            })
    }

    fn output_paths(&self) -> Vec<PathBuf> {
        self.formats
            .iter()
            .map(|f| self.outdir.join(f.file_name()))
            .collect()
    }

    /// Decides between a fresh run and a resumed one, touching nothing:
    /// refuses an OUTDIR holding files with xsect's names that xsect did not
    /// write (whatever the flags), and lists the files of an earlier xsect
    /// run or export that a fresh run deletes once its plan stands.
    fn open_journal(
        &self,
        fp: &Fingerprint,
        params: &JobParams,
        progress: &Progress,
    ) -> Result<Start> {
        let jpath = journal_path(&self.outdir);
        let fresh = Journal {
            version: VERSION,
            fingerprint: fp.clone(),
            params: params.clone(),
            plan: None,
            written: 0,
            sinks: Vec::new(),
            totals: Totals::default(),
            carry_state: Vec::new(),
            finished: false,
            outputs: Vec::new(),
        };
        // an unreadable journal is an error even without --resume: never
        // clobber silently; --force discards it (its outputs then count as
        // xsect's only when the manifest lists them)
        let existing = match Journal::load(&jpath) {
            Ok(j) => j,
            Err(_) if self.force => None,
            Err(e) => return Err(e),
        };
        let ownership = Ownership::load(&self.outdir, existing.as_ref())?;
        let found = outdir::scan(&self.outdir, &outdir::all_names())?;
        let owned = ownership.owned_found(&self.outdir, found, Some(&self.input), &|f| {
            outdir::blocks_run(f, &self.formats)
        })?;
        if self.force {
            return Ok(Start::Fresh {
                journal: fresh,
                delete: owned,
            });
        }
        match existing {
            Some(j) if !self.resume => {
                let total = j.plan.as_ref().map_or(0, |p| p.counts.len());
                Err(Error::Resume {
                    what: format!(
                        "{} already holds {} run of xsect ({} of {} slices written)",
                        self.outdir.display(),
                        if j.finished { "a finished" } else { "an unfinished" },
                        j.written,
                        total
                    ),
                    hint: "add --resume to continue it, or --force to discard it and start over (or choose another -o OUTDIR)".into(),
                })
            }
            Some(j) => {
                let mut changes = fp.changes(&j.fingerprint);
                changes.extend(params.changes(&j.params));
                if !changes.is_empty() {
                    return Err(Error::Resume {
                        what: format!(
                            "cannot resume the run in {}: {}",
                            self.outdir.display(),
                            changes.join("; ")
                        ),
                        hint: "resume with the same input and parameters, or use --force to start over".into(),
                    });
                }
                if j.params.formats != params.formats {
                    // [`Job::run`] adopts the journal's order first; it
                    // changed in between (another command finished a run here)
                    return Err(Error::Resume {
                        what: format!(
                            "the checkpoint in {} changed while this command started",
                            self.outdir.display()
                        ),
                        hint: "run the same command again".into(),
                    });
                }
                let same_file = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
                    (Ok(a), Ok(b)) => a == b,
                    _ => false,
                };
                if j.params.input != params.input
                    && !same_file(&self.input, Path::new(&j.params.input))
                {
                    progress.message(&format!(
                        "xsect: note: resuming with {}: the run read {}, a file of the same size, modification time and content",
                        self.input.display(),
                        j.params.input
                    ));
                }
                // the whole input, read before any output is touched: a
                // change that kept the size, the mtime and both ends shows here
                if let Some(was) = j.fingerprint.content_hash {
                    if content_hash(&self.input, self.threads)? != was {
                        return Err(Error::Resume {
                            what: format!(
                                "cannot resume the run in {}: the input {} changed in content since that run read it (the hash of the whole file differs, though its size and modification time are the same)",
                                self.outdir.display(),
                                self.input.display()
                            ),
                            hint: "resume with the input that run read, or use --force to start over with this one".into(),
                        });
                    }
                }
                Ok(Start::Resume(j))
            }
            None => {
                let used: Vec<&Found> = owned.iter().filter(|f| f.holds_data()).collect();
                if let Some(first) = used.first() {
                    return Err(Error::Resume {
                        what: format!(
                            "{} holds outputs of an earlier xsect command ({}{}) but no journal to continue",
                            self.outdir.display(),
                            first.path.display(),
                            if used.len() > 1 {
                                format!(" and {} more", used.len() - 1)
                            } else {
                                String::new()
                            }
                        ),
                        hint: "use --force to replace them, or choose another -o OUTDIR".into(),
                    });
                }
                if self.resume {
                    progress.message(&format!(
                        "xsect: no checkpoint in {}; starting a new run",
                        self.outdir.display()
                    ));
                }
                Ok(Start::Fresh {
                    journal: fresh,
                    delete: owned,
                })
            }
        }
    }

    /// The checks of a finished run whose journal has no output hashes (a
    /// crash between the last checkpoint and the hashing): every file
    /// present, `curves.jsonl` at its recorded length with one line per
    /// slice, one drawing per slice in `svg/`.
    fn verify_finished_sizes(&self, j: &Journal) -> Result<()> {
        let slices = j.plan.as_ref().map_or(0, |p| p.counts.len() as u64);
        let recorded = |k: usize| {
            (j.sinks.len() == self.formats.len())
                .then(|| j.sinks.get(k).map(|s| s.bytes))
                .flatten()
        };
        let mut problems = Vec::new();
        for (k, f) in self.formats.iter().enumerate() {
            let path = self.outdir.join(f.file_name());
            if *f == OutputFormat::Svg {
                let mut missing = 0u64;
                let mut first = None;
                for i in 0..slices {
                    let p = path.join(output::svg::slice_file_name(i));
                    if !p.is_file() {
                        missing += 1;
                        first.get_or_insert(p);
                    }
                }
                if let Some(p) = first {
                    problems.push(format!(
                        "{missing} of the {slices} drawings in {} are missing (e.g. {})",
                        path.display(),
                        p.display()
                    ));
                }
                continue;
            }
            let len = match std::fs::metadata(&path) {
                Ok(m) if m.is_file() => m.len(),
                _ => {
                    problems.push(format!("{} is missing", path.display()));
                    continue;
                }
            };
            match (f, recorded(k)) {
                (OutputFormat::Jsonl, Some(b)) if len != b => problems.push(format!(
                    "{} is {len} bytes long, the run wrote {b}",
                    path.display()
                )),
                (OutputFormat::Jsonl, _) => {
                    let lines = count_lines(&path)?;
                    if lines != slices {
                        problems.push(format!(
                            "{} holds {lines} lines, the run wrote {slices} records",
                            path.display()
                        ));
                    }
                }
                (OutputFormat::Step | OutputFormat::Html, Some(b)) if len <= b => {
                    problems.push(format!("{} is truncated ({len} bytes)", path.display()))
                }
                _ if len == 0 => problems.push(format!("{} is empty", path.display())),
                _ => {}
            }
        }
        self.outputs_changed(problems)
    }

    /// `Ok` when `problems` is empty, else the refusal that lists them.
    fn outputs_changed(&self, problems: Vec<String>) -> Result<()> {
        if problems.is_empty() {
            return Ok(());
        }
        const LISTED: usize = 8;
        let more = problems.len().saturating_sub(LISTED);
        let mut listed = problems.into_iter().take(LISTED).collect::<Vec<_>>();
        if more > 0 {
            listed.push(format!("and {more} more"));
        }
        Err(Error::Resume {
            what: format!(
                "the run in {} is finished, but its outputs were deleted or changed since: {}",
                self.outdir.display(),
                listed.join("; ")
            ),
            hint: "rerun with --force to make them again (it deletes only the files xsect wrote), or restore them".into(),
        })
    }

    /// The files a finished run wrote, relative to OUTDIR: each format's
    /// file, and one drawing per slice for SVG.
    fn output_names(&self, j: &Journal) -> Vec<String> {
        let slices = j.plan.as_ref().map_or(0, |p| p.counts.len() as u64);
        let mut names = Vec::new();
        for f in &self.formats {
            if *f == OutputFormat::Svg {
                names.extend(
                    (0..slices)
                        .map(|i| format!("{}/{}", f.file_name(), output::svg::slice_file_name(i))),
                );
            } else {
                names.push(f.file_name().to_string());
            }
        }
        names
    }

    /// The length and [`content_hash`] of the file at `path` (a small one
    /// read whole, a large one a block at a time on the job's threads: the
    /// same hash either way).
    fn file_hash(&self, path: &Path) -> Result<(u64, u64)> {
        let len = std::fs::metadata(path)
            .map_err(|e| Error::io(path, e))?
            .len();
        let hash = if len <= 4 << 20 {
            content_hash_of(&std::fs::read(path).map_err(|e| Error::io(path, e))?, 1)
        } else {
            content_hash(path, self.threads)?
        };
        Ok((len, hash))
    }

    /// Hashes every output of the finished run `j` (read once, right after
    /// the sinks are finished and synced), for [`Job::verify_finished`].
    fn hash_outputs(&self, j: &Journal) -> Result<Vec<OutputHash>> {
        self.output_names(j)
            .into_iter()
            .map(|name| {
                let (len, hash) = self.file_hash(&self.outdir.join(&name))?;
                Ok(OutputHash { name, len, hash })
            })
            .collect()
    }

    /// Checks that a finished run's outputs are still what it wrote: each
    /// file present, at its recorded length and with its recorded content
    /// hash (journals from before the hashing fall back to
    /// [`Job::verify_finished_sizes`]).
    fn verify_finished(&self, j: &Journal) -> Result<()> {
        if j.outputs.is_empty() {
            return self.verify_finished_sizes(j);
        }
        let mut problems = Vec::new();
        for o in &j.outputs {
            let path = self.outdir.join(&o.name);
            match std::fs::metadata(&path) {
                Ok(m) if m.is_file() => {
                    if m.len() != o.len {
                        problems.push(format!(
                            "{} is {} bytes long, the run wrote {}",
                            path.display(),
                            m.len(),
                            o.len
                        ));
                    } else if self.file_hash(&path)?.1 != o.hash {
                        problems.push(format!(
                            "{} changed in content (same length, but its hash differs from the one recorded when the run finished)",
                            path.display()
                        ));
                    }
                }
                _ => problems.push(format!("{} is missing", path.display())),
            }
        }
        self.outputs_changed(problems)
    }

    /// The order of `--formats` in the checkpoint this `--resume` continues,
    /// when it holds the same formats in another order (their sinks' states
    /// are kept in that order); `None` otherwise.
    fn resumed_formats_order(&self) -> Option<Vec<OutputFormat>> {
        if !self.resume {
            return None;
        }
        let j = Journal::load(&journal_path(&self.outdir)).ok()??;
        let theirs = &j.params.formats;
        let same_set =
            theirs.len() == self.formats.len() && theirs.iter().all(|f| self.formats.contains(f));
        (same_set && *theirs != self.formats).then(|| theirs.clone())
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
        if self.formats.is_empty() {
            return Err(Error::usage(
                "no output format given",
                "use --formats jsonl[,…]",
            ));
        }
        // every option is validated before OUTDIR is touched
        crate::output::units::LengthUnit::parse(&self.output.units)?;
        if self.threads == 0 {
            return Err(Error::usage(
                "--threads 0: at least one worker thread is needed",
                "use --threads 1 or more (or leave it out: one per core)",
            ));
        }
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
            self.verify_finished(&journal)?;
            if journal.outputs.is_empty() {
                // finished before its outputs were hashed: from now on
                journal.outputs = self.hash_outputs(&journal)?;
                journal.save(&jpath)?;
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
            return Ok(RunReport {
                summary,
                bin: BinStats::default(),
            });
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
        let mut reread: Option<RawPointFile> = None;
        let mut part_counts: Option<Vec<SliceArray<u64>>> = None;
        if journal.plan.is_none() {
            let planned = self
                .planner()
                .make(source.as_ref(), progress, &mut stages)?;
            let (p, content) = (planned.plan, planned.content);
            (reread, part_counts) = (planned.reread, planned.part_counts);
            // the whole input's hash: from pass 1's threads, or (LAZ,
            // text, one thread) read now, its pages fresh from pass 1
            journal.fingerprint.content_hash = Some(match content {
                Some(h) => h,
                None => {
                    let t = Instant::now();
                    let h = content_hash(&self.input, self.threads)?;
                    stages.push(("input hash".into(), t.elapsed().as_secs_f64()));
                    h
                }
            });
            if delete.is_none() {
                p.save_arrays(&self.state_dir())?;
            }
            journal.plan = Some(p);
            if delete.is_none() {
                journal.save(&jpath)?;
            }
        }
        // the plan stays in the journal (every checkpoint records it): the
        // tiling and the binner get the one copy of its arrays they own
        let Some(plan) = journal.plan.as_ref() else {
            return Err(Error::Resume {
                what: "the run has no slicing plan".into(),
                hint: "this is a bug; please report it".into(),
            });
        };
        let tiling =
            Tiling::from_parts(SliceArray::copy_of(&plan.edges)?, plan.uniform).map_err(|e| {
                Error::Resume {
                    what: format!("the journal's slicing plan is unusable: {e}"),
                    hint: "rerun with --force".into(),
                }
            })?;
        let normal = DVec3::from_array(plan.normal);
        let total_slices = plan.counts.len() as u64;
        {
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
        }
        if journal.written > 0 {
            progress.message(&format!(
                "xsect: resuming: {} of {} slices already written",
                journal.written, total_slices
            ));
        }

        let mut bin_plan = BinPlan {
            normal,
            tiling: std::sync::Arc::new(tiling),
            counts: SliceArray::copy_of(&plan.counts)?,
            clamp: plan.clamp,
            skip_below: journal.written,
            budget: self.memory,
            worker_bytes_per_point: self.worker_bytes_per_point,
            window: self.dispatch_window(),
        };
        // per-slice bookkeeping is set aside from the budget first; a plan
        // that does not fit is refused here, with a --memory that fits it
        let (big, cost) = bin_plan.largest_slice();
        let occupied = bin_plan.occupied();
        let reserve = crate::binning::reserved_bytes(occupied, 1);
        let needed = required_memory(occupied, cost);
        if self.memory < needed {
            let enough = needed.div_ceil(1 << 20);
            let what = if cost > self.memory.saturating_sub(reserve) {
                let th = bin_plan.tiling.range(big);
                let room = self.memory.saturating_sub(reserve).max(1);
                let counts = &bin_plan.counts;
                let n = counts[big];
                // thinner slices help only when the slice's points spread
                // along the axis; a slice far fuller than both neighbours
                // holds a face across it (all its points at one height),
                // which stays whole in a slice however thin
                let neighbours = [big.checked_sub(1), Some(big + 1)]
                    .into_iter()
                    .flatten()
                    .filter_map(|k| counts.get(k).copied())
                    .max()
                    .unwrap_or(0);
                let face = n > FACE_SLICE_RATIO * neighbours.max(1);
                let suggest = (th[1] - th[0]) * room as f64 / cost as f64 * 0.8;
                let thinner = if face {
                    format!(
                        " (thinner slices would not help: slice {big} holds {}× the points of its neighbours, a face across the axis)",
                        n / neighbours.max(1)
                    )
                } else if suggest.is_finite() && suggest > 0.0 {
                    format!(
                        ", or thinner slices (e.g. --thickness {})",
                        crate::numfmt::approx(round_down(suggest, 2), 2)
                    )
                } else {
                    String::new()
                };
                (
                    format!(
                        "slice {big} holds {n} points and needs about {} while it is processed, more than --memory {} leaves after {} of per-slice bookkeeping for the {occupied} slices that hold points",
                        human_bytes(cost),
                        human_bytes(self.memory),
                        human_bytes(reserve)
                    ),
                    format!("use --memory {enough}MiB or more (enough for this plan){thinner}"),
                )
            } else {
                (
                    format!(
                        "{occupied} of the {total_slices} slices hold points; their bookkeeping needs {} ({} B each), more than half of --memory {}",
                        human_bytes(reserve),
                        crate::binning::OPEN_SLICE_BYTES,
                        human_bytes(self.memory)
                    ),
                    format!("use --memory {enough}MiB or more (enough for this plan), or fewer, thicker slices"),
                )
            };
            return Err(Error::usage(what.0, what.1));
        }

        // the plan stands and every option is checked: only now does OUTDIR
        // change. The names are recorded before any file is created.
        let mut names = outdir::run_names(&self.formats);
        match &delete {
            Some(old) => outdir::remove(&self.outdir, old)?,
            None => names.extend(
                Ownership::load(&self.outdir, Some(&journal))?
                    .names()
                    .iter()
                    .cloned(),
            ),
        }
        Ownership::record(&self.outdir, &names)?;
        if delete.is_some() {
            plan.save_arrays(&self.state_dir())?;
            journal.save(&jpath)?;
        }

        // sinks: fresh, or reopened at their checkpoints
        let mut sinks = Vec::new();
        for (k, f) in self.formats.iter().enumerate() {
            let state = if journal.sinks.len() == self.formats.len() {
                Some(&journal.sinks[k])
            } else {
                None
            };
            sinks.push(output::create(*f, &self.outdir, &self.output, state)?);
        }
        let want_preview = sinks.iter().any(|s| s.wants_points());
        progress.set_slices(total_slices, journal.written);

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
        let parallel_reserve = crate::binning::reserved_bytes(occupied, self.threads as u64);
        let parallel_budget = self.memory.saturating_sub(parallel_reserve);
        let part_counts = part_counts.filter(|parts| {
            journal.written == 0
                && reread.is_none()
                && parallel_reserve <= self.memory / 2
                && cost <= parallel_budget
                && crate::binning::fits_direct(plan.counts.iter().sum(), parallel_budget)
                && crate::binning::spread_over_parts(parts)
        });
        bin_plan.budget = if part_counts.is_some() {
            parallel_budget
        } else {
            self.memory - reserve
        };
        let (mut journal, bin) = self.bin_and_extract(
            pass_source,
            part_counts,
            bin_plan,
            spill,
            processor,
            sinks,
            journal,
            want_preview,
            progress,
            &mut stages,
        )?;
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

    /// Pass 2: reader → binner → workers → writer, all bounded channels.
    #[allow(clippy::too_many_arguments)]
    fn bin_and_extract(
        &self,
        source: &dyn PointSource,
        part_counts: Option<Vec<SliceArray<u64>>>,
        plan: BinPlan,
        spill: Spill,
        processor: &dyn SliceProcessor,
        sinks: Vec<Box<dyn output::CurveSink>>,
        journal: Journal,
        want_preview: bool,
        progress: &Progress,
        stages: &mut Vec<(String, f64)>,
    ) -> Result<(Journal, BinStats)> {
        let total = plan.counts.len() as u64;
        let threads = self.threads;
        let ledger = Ledger::default();
        let failure = Failure::default();
        let (read_clock, bin_clock, work_clock, write_clock) = (
            StageClock::default(),
            StageClock::default(),
            StageClock::default(),
            StageClock::default(),
        );
        // fixed memory: at most 2 queued + 1 being filled + 1 being binned
        // chunks (plus 3 recycled) of CHUNK_POINTS × 24 bytes = 5.25 MiB
        let (chunk_tx, chunk_rx) = bounded::<Vec<DVec3>>(2);
        let (recycle_tx, recycle_rx) = bounded::<Vec<DVec3>>(3);
        let (work_tx, work_rx) = bounded(threads);
        let (result_tx, result_rx) = bounded(2 * threads);
        let info = source.info();
        let bpp = match info.point_count {
            Some(n) if n > 0 => info.file_size as f64 / n as f64,
            _ => 0.0,
        };
        progress.begin_pass("pass 2 slice", info.point_count, bpp);
        let jpath = journal_path(&self.outdir);
        let carry = HoleCarry::restore(self.carry.clone(), &journal.carry_state)?;
        let mut writer = Writer::new(
            sinks,
            journal,
            jpath,
            total,
            self.checkpoint_every,
            progress,
            carry,
        )
        .charge_to(&ledger);
        let mut bin_stats = BinStats::default();
        let ctx = WorkerCtx {
            processor,
            ledger: &ledger,
            bytes_per_point: self.worker_bytes_per_point,
            want_preview,
            occupancy_cell: self
                .carry
                .enabled
                .then(|| 1.0 / self.extract.eps_factor.max(1e-9)),
        };
        let parallel = part_counts.is_some();
        let pass_done = AtomicBool::new(false);
        std::thread::scope(|s| {
            // a thread that cannot start cancels the run (the closure it
            // was given is dropped, closing its channels, so the others end)
            fn started<H>(failure: &Failure, h: Result<H>) -> Option<H> {
                h.map_err(|e| failure.set(e)).ok()
            }
            // reader (not with parallel binning: the binner's threads read)
            let reader = started(
                &failure,
                crate::error::spawn_scoped(s, "the reader thread", || {
                    let chunk_tx = chunk_tx;
                    if parallel {
                        return;
                    }
                    let cpu0 = thread_cpu_seconds();
                    let mut t = Instant::now();
                    let r = source.read(CHUNK_POINTS, &mut |c: &[DVec3]| {
                        let mut v = recycle_rx.try_recv().unwrap_or_default();
                        v.clear();
                        v.extend_from_slice(c);
                        progress.advance(c.len() as u64);
                        read_clock.add(t.elapsed());
                        chunk_tx.send(v).map_err(|_| stopped())?;
                        t = Instant::now();
                        Ok(())
                    });
                    read_clock.add_cpu(thread_cpu_seconds() - cpu0);
                    if let Err(e) = r {
                        if !failure.cancel.load(Ordering::SeqCst) {
                            failure.set(e);
                        }
                    }
                }),
            );
            // binner
            let binner = started(
                &failure,
                crate::error::spawn_scoped(s, "the binning thread", || {
                    let work_tx = work_tx;
                    let cpu0 = thread_cpu_seconds();
                    let _cpu = CpuOnDrop(&bin_clock, cpu0);
                    let mut b = match Binner::new(plan, spill, &ledger, work_tx, &failure.cancel) {
                        Ok(b) => b,
                        Err(e) => {
                            failure.set(e);
                            return None;
                        }
                    };
                    if let Some(parts) = part_counts.as_deref() {
                        let t = Instant::now();
                        let advance = |n: usize| progress.advance(n as u64);
                        let r = b.bin_parts(source, parts, CHUNK_POINTS, &advance);
                        bin_clock.add(t.elapsed());
                        match r {
                            Ok(Ok(cpu)) => bin_clock.add_cpu(cpu),
                            Ok(Err(_stopped)) => return None,
                            Err(e) => {
                                failure.set(e);
                                return None;
                            }
                        }
                    }
                    for chunk in chunk_rx.iter() {
                        if failure.cancel.load(Ordering::SeqCst) {
                            return None;
                        }
                        let t = Instant::now();
                        let r = b.push(&chunk);
                        bin_clock.add(t.elapsed());
                        match r {
                            Ok(Ok(())) => {}
                            Ok(Err(_stopped)) => return None,
                            Err(e) => {
                                failure.set(e);
                                return None;
                            }
                        }
                        let _ = recycle_tx.try_send(chunk);
                    }
                    drop(chunk_rx);
                    if failure.cancel.load(Ordering::SeqCst) {
                        return None;
                    }
                    match b.finish() {
                        Ok((st, spill)) => {
                            let _ = spill.remove();
                            Some(st)
                        }
                        Err(e) => {
                            failure.set(e);
                            None
                        }
                    }
                }),
            );
            // workers
            let mut hs = Vec::new();
            for _ in 0..threads {
                let rx = work_rx.clone();
                let tx = result_tx.clone();
                let ctx = &ctx;
                let clock = &work_clock;
                let h = crate::error::spawn_scoped(s, "a worker thread", move || {
                    let cpu0 = thread_cpu_seconds();
                    clock.add(run_worker(ctx, rx, tx));
                    clock.add_cpu(thread_cpu_seconds() - cpu0);
                });
                match started(&failure, h) {
                    Some(h) => hs.push(h),
                    None => break,
                }
            }
            drop(work_rx);
            drop(result_tx);
            // SIGINT / SIGTERM: cancel every stage; the writer stops taking
            // records and checkpoints what it wrote (below)
            let watcher = started(
                &failure,
                crate::error::spawn_scoped(s, "the signal watcher thread", || {
                    while !pass_done.load(Ordering::SeqCst) {
                        if let Some(sig) = crate::signals::pending() {
                            failure.set(crate::signals::interrupted(sig, true, None));
                            return;
                        }
                        std::thread::sleep(Duration::from_millis(20));
                    }
                }),
            );
            // writer, on this thread
            let cpu0 = thread_cpu_seconds();
            for r in result_rx.iter() {
                if let Some(sig) = crate::signals::pending() {
                    // first, before the stages this break stops report
                    // their own "stopped"
                    failure.set(crate::signals::interrupted(sig, true, None));
                    break;
                }
                let t = Instant::now();
                let res = writer.accept(r);
                write_clock.add(t.elapsed());
                if let Err(e) = res {
                    failure.set(e);
                    break;
                }
            }
            write_clock.add_cpu(thread_cpu_seconds() - cpu0);
            drop(result_rx);
            pass_done.store(true, Ordering::SeqCst);
            if let Some(w) = watcher {
                let _ = w.join();
            }
            // the writer stopped for a signal the watcher had not seen yet
            if let Some(sig) = crate::signals::pending() {
                if writer.written() < total {
                    failure.set(crate::signals::interrupted(sig, true, None));
                }
            }
            if let Some(r) = reader {
                let _ = r.join();
            }
            if let Some(Ok(Some(st))) = binner.map(|b| b.join()) {
                bin_stats = st;
            }
            for h in hs {
                if h.join().is_err() {
                    failure.set(Error::internal(
                        "a worker thread died",
                        "pass 2 (slicing and extraction)",
                    ));
                }
            }
        });
        progress.end_pass();
        for (name, c) in [
            ("pass 2 read".to_string(), &read_clock),
            ("pass 2 bin".to_string(), &bin_clock),
            (
                format!("pass 2 extract (sum over {threads} workers)"),
                &work_clock,
            ),
            ("pass 2 write".to_string(), &write_clock),
        ] {
            stages.push((format!("{name}: busy wall"), c.secs()));
            stages.push((format!("{name}: thread CPU"), c.cpu()));
        }
        if let Some(e) = failure.take() {
            // keep what is written resumable
            let saved = writer.abandon();
            if let Error::Interrupted { signal, .. } = e {
                let written = saved.ok().map(|j| (j.written, total));
                return Err(crate::signals::interrupted(signal, true, written));
            }
            return Err(e);
        }
        let journal = writer.finish()?;
        Ok((journal, bin_stats))
    }
}
