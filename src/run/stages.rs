//! Pass 2's threads: the reader, the binner, the workers and the writer,
//! joined by bounded channels; the first failure of any stage cancels the
//! others, and a signal stops them at the next checkpoint.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use crossbeam_channel::{bounded, Receiver, Sender};
use glam::DVec3;

use super::journal::{journal_path, Journal};
use super::workers::{run_worker, WorkerCtx};
use super::writer::Writer;
use super::{Job, SliceProcessor, SliceResult};
use crate::binning::spill::Spill;
use crate::binning::{BinPlan, BinStats, Binner, FinishedSlice};
use crate::carry::HoleCarry;
use crate::error::stopped;
use crate::memory::{thread_cpu_seconds, Ledger};
use crate::output::CurveSink;
use crate::progress::Progress;
use crate::slicing::array::SliceArray;
use crate::source::{PointSource, CHUNK_POINTS};
use crate::{Error, Result};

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

/// The four stages' clocks.
#[derive(Default)]
struct Clocks {
    read: StageClock,
    bin: StageClock,
    work: StageClock,
    write: StageClock,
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
    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::SeqCst)
    }
}

/// Adds the thread's CPU time since `.1` to the clock when dropped (any return path).
struct CpuOnDrop<'a>(&'a StageClock, f64);

impl Drop for CpuOnDrop<'_> {
    fn drop(&mut self) {
        self.0.add_cpu(thread_cpu_seconds() - self.1);
    }
}

/// What pass 2 reads, bins, extracts and writes.
pub(super) struct Pass2<'a> {
    /// The points: the input, or its decoded cache.
    pub source: &'a dyn PointSource,
    /// Each part's per-slice counts when the parts are binned in parallel
    /// (`Binner::bin_parts`); `None`: one reader thread.
    pub part_counts: Option<Vec<SliceArray<u64>>>,
    /// The binner's plan.
    pub plan: BinPlan,
    /// Where partial slices spill.
    pub spill: Spill,
    /// The per-slice work.
    pub processor: &'a dyn SliceProcessor,
    /// The outputs, fresh or reopened at their checkpoints.
    pub sinks: Vec<Box<dyn CurveSink>>,
    /// The journal the writer checkpoints into.
    pub journal: Journal,
    /// Whether any sink draws the slices' points.
    pub want_preview: bool,
}

/// A thread that cannot start cancels the run (the closure it was given is
/// dropped, closing its channels, so the others end).
fn started<H>(failure: &Failure, h: Result<H>) -> Option<H> {
    h.map_err(|e| failure.set(e)).ok()
}

/// The reader thread's work: `source` in chunks into `chunk_tx`, reusing
/// the buffers the binner hands back.
fn read_into(
    source: &dyn PointSource,
    chunk_tx: Sender<Vec<DVec3>>,
    recycle_rx: &Receiver<Vec<DVec3>>,
    progress: &Progress,
    clock: &StageClock,
    failure: &Failure,
) {
    let cpu0 = thread_cpu_seconds();
    let mut t = Instant::now();
    let r = source.read(CHUNK_POINTS, &mut |c: &[DVec3]| {
        let mut v = recycle_rx.try_recv().unwrap_or_default();
        v.clear();
        v.extend_from_slice(c);
        progress.advance(c.len() as u64);
        clock.add(t.elapsed());
        chunk_tx.send(v).map_err(|_| stopped())?;
        t = Instant::now();
        Ok(())
    });
    clock.add_cpu(thread_cpu_seconds() - cpu0);
    if let Err(e) = r {
        if !failure.cancelled() {
            failure.set(e);
        }
    }
}

/// What the binner thread works from.
struct BinInput<'a> {
    source: &'a dyn PointSource,
    part_counts: Option<&'a [SliceArray<u64>]>,
    chunk_rx: Receiver<Vec<DVec3>>,
    recycle_tx: Sender<Vec<DVec3>>,
}

/// The binner thread's work: the parts of the file in parallel, or the
/// reader's chunks, into the slices it hands to the workers. Its
/// statistics, or `None` when it failed (the failure says why) or was
/// cancelled.
fn bin_thread(
    input: BinInput<'_>,
    mut b: Binner<'_>,
    progress: &Progress,
    clock: &StageClock,
    failure: &Failure,
) -> Option<BinStats> {
    let fail = |e| {
        failure.set(e);
        None
    };
    if let Some(parts) = input.part_counts {
        let t = Instant::now();
        let advance = |n: usize| progress.advance(n as u64);
        let r = b.bin_parts(input.source, parts, CHUNK_POINTS, &advance);
        clock.add(t.elapsed());
        match r {
            Ok(Ok(cpu)) => clock.add_cpu(cpu),
            Ok(Err(_stopped)) => return None,
            Err(e) => return fail(e),
        }
    }
    for chunk in input.chunk_rx.iter() {
        if failure.cancelled() {
            return None;
        }
        let t = Instant::now();
        let r = b.push(&chunk);
        clock.add(t.elapsed());
        match r {
            Ok(Ok(())) => {}
            Ok(Err(_stopped)) => return None,
            Err(e) => return fail(e),
        }
        let _ = input.recycle_tx.try_send(chunk);
    }
    drop(input.chunk_rx);
    if failure.cancelled() {
        return None;
    }
    match b.finish() {
        Ok((st, spill)) => {
            let _ = spill.remove();
            Some(st)
        }
        Err(e) => fail(e),
    }
}

/// The writer's loop, on the calling thread: every result into `writer`
/// until the workers are done, a write fails or a signal arrives.
fn write_all(
    writer: &mut Writer<'_>,
    result_rx: Receiver<SliceResult>,
    clock: &StageClock,
    failure: &Failure,
) {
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
        clock.add(t.elapsed());
        if let Err(e) = res {
            failure.set(e);
            break;
        }
    }
    clock.add_cpu(thread_cpu_seconds() - cpu0);
}

impl Job {
    /// Pass 2: reader → binner → workers → writer, all bounded channels.
    /// `stages` gets each stage's busy wall and thread CPU time.
    ///
    /// Longer than 120 lines on purpose: it is one `thread::scope`, whose
    /// threads borrow the channels, the ledger, the clocks and the failure
    /// that live in this frame, and whose joins decide the error; the
    /// stages' loops are the functions above.
    pub(super) fn bin_and_extract(
        &self,
        pass: Pass2<'_>,
        progress: &Progress,
        stages: &mut Vec<(String, f64)>,
    ) -> Result<(Journal, BinStats)> {
        let Pass2 {
            source,
            part_counts,
            plan,
            spill,
            processor,
            sinks,
            journal,
            want_preview,
        } = pass;
        let total = plan.counts.len() as u64;
        let threads = self.threads;
        let ledger = Ledger::default();
        let failure = Failure::default();
        let clocks = Clocks::default();
        // fixed memory: at most 2 queued + 1 being filled + 1 being binned
        // chunks (plus 3 recycled) of CHUNK_POINTS × 24 bytes = 5.25 MiB
        let (chunk_tx, chunk_rx) = bounded::<Vec<DVec3>>(2);
        let (recycle_tx, recycle_rx) = bounded::<Vec<DVec3>>(3);
        let (work_tx, work_rx) = bounded::<FinishedSlice>(threads);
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
            // reader (not with parallel binning: the binner's threads read)
            let reader = started(
                &failure,
                crate::error::spawn_scoped(s, "the reader thread", || {
                    if !parallel {
                        read_into(
                            source,
                            chunk_tx,
                            &recycle_rx,
                            progress,
                            &clocks.read,
                            &failure,
                        );
                    }
                }),
            );
            let binner = started(
                &failure,
                crate::error::spawn_scoped(s, "the binning thread", || {
                    let cpu0 = thread_cpu_seconds();
                    let _cpu = CpuOnDrop(&clocks.bin, cpu0);
                    let b = match Binner::new(plan, spill, &ledger, work_tx, &failure.cancel) {
                        Ok(b) => b,
                        Err(e) => {
                            failure.set(e);
                            return None;
                        }
                    };
                    let input = BinInput {
                        source,
                        part_counts: part_counts.as_deref(),
                        chunk_rx,
                        recycle_tx,
                    };
                    bin_thread(input, b, progress, &clocks.bin, &failure)
                }),
            );
            let mut hs = Vec::new();
            for _ in 0..threads {
                let rx = work_rx.clone();
                let tx = result_tx.clone();
                let ctx = &ctx;
                let clock = &clocks.work;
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
            write_all(&mut writer, result_rx, &clocks.write, &failure);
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
            ("pass 2 read".to_string(), &clocks.read),
            ("pass 2 bin".to_string(), &clocks.bin),
            (
                format!("pass 2 extract (sum over {threads} workers)"),
                &clocks.work,
            ),
            ("pass 2 write".to_string(), &clocks.write),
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
