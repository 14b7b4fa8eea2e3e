//! The writer: a reorder buffer that emits records in slice order, as soon
//! as they are ready, into every [`CurveSink`], and checkpoints them.
//!
//! Records arrive from the workers in completion order; the writer keeps
//! the ones ahead of the next index in a `BTreeMap` (records only — curves,
//! kilobytes each — since the binner dispatches slices in index order) and
//! writes each run of consecutive records. Every `checkpoint_every` it asks
//! each sink for its checkpoint (which flushes whole records), fsyncs the
//! files, and then replaces the journal: a reader of `curves.jsonl` mid-run
//! sees only whole lines, and a crash loses at most the records after the
//! last checkpoint, which `--resume` recomputes.
//!
//! Each record passes through the [`HoleCarry`] just before it is written
//! (in slice order, so the continuation sees the slices in order); its
//! state is checkpointed with the sinks'. When holes are carried, the last
//! [`LOOK_AHEAD`] records in order wait in a window before they are
//! written: a fresh continuation runs backwards over them into the record
//! being written, so a hole hidden in the slices before the ones that
//! measure it is restored too. The window is not journaled: a resumed run
//! recomputes those slices anyway.

use std::collections::{BTreeMap, VecDeque};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use crate::carry::{HoleCarry, LOOK_AHEAD};
use crate::memory::Ledger;
use crate::output::CurveSink;
use crate::progress::Progress;
use crate::run::journal::Journal;
use crate::run::SliceResult;
use crate::{Error, Result};

/// Syncs a sink's file (or directory) to disk so the journal never points
/// past bytes that are durable. A sink that writes under a temporary name
/// until it finishes (e.g. `curves.dxf.part`) has no file at `path` yet;
/// its data is then only flushed (enough for a killed process; a power cut
/// may need `--force`).
fn sync_path(p: &std::path::Path) -> Result<()> {
    match std::fs::File::open(p) {
        Ok(f) => f.sync_data().map_err(|e| Error::io(p, e)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Error::io(p, e)),
    }
}

/// Heap bytes a result holds while the writer keeps it (an estimate from
/// its lengths: the record's loops, the preview points, the occupancy grid).
pub fn held_bytes(r: &SliceResult) -> u64 {
    let loops: usize = r
        .record
        .loops
        .iter()
        .map(|l| {
            std::mem::size_of_val(l)
                + 8 * l.knots.len()
                + 24 * (l.control_points.len() + l.feature_points.len())
                + 32 * l.gaps.len()
        })
        .sum();
    let notes: usize = r.record.notes.iter().map(|n| n.len() + 24).sum();
    (std::mem::size_of::<SliceResult>()
        + loops
        + notes
        + r.record.error.as_ref().map_or(0, String::len)
        + 16 * r.preview.len()
        + r.occupancy.as_ref().map_or(0, |o| o.heap_bytes())
        + 64) as u64
}

/// The writer stage.
pub struct Writer<'a> {
    sinks: Vec<Box<dyn CurveSink>>,
    journal: Journal,
    journal_path: PathBuf,
    /// Records ahead of the next index, with the bytes each is charged.
    pending: BTreeMap<u64, (SliceResult, u64)>,
    total: u64,
    last_checkpoint: Instant,
    checkpoint_every: Duration,
    progress: &'a Progress,
    carry: HoleCarry,
    /// Records in order, not yet written: the look-ahead of the backward
    /// hole continuation (empty when it is off).
    window: VecDeque<(SliceResult, u64)>,
    /// Where the records held are charged (as retained memory: they never
    /// make the binner wait when no slice is in flight), and where the
    /// binner learns how far the writer is.
    ledger: Option<&'a Ledger>,
    /// The next slice index to move from `pending` into `window`.
    next_in: u64,
    /// Most records held out of order at once.
    pub peak_pending: usize,
}

impl<'a> Writer<'a> {
    /// A writer continuing `journal` (slices `0..journal.written` are already
    /// in the sinks, and `carry` continues from them) up to `total` slices.
    pub fn new(
        sinks: Vec<Box<dyn CurveSink>>,
        journal: Journal,
        journal_path: PathBuf,
        total: u64,
        checkpoint_every: Duration,
        progress: &'a Progress,
        carry: HoleCarry,
    ) -> Self {
        let next_in = journal.written;
        Writer {
            next_in,
            sinks,
            journal,
            journal_path,
            pending: BTreeMap::new(),
            total,
            last_checkpoint: Instant::now(),
            checkpoint_every,
            progress,
            carry,
            window: VecDeque::new(),
            ledger: None,
            peak_pending: 0,
        }
    }

    /// Charges the records the writer holds to `ledger` and reports its
    /// position there ([`Ledger::advance_writer`]).
    pub fn charge_to(mut self, ledger: &'a Ledger) -> Self {
        ledger.advance_writer(self.next_in);
        self.ledger = Some(ledger);
        self
    }

    /// Slices written so far.
    pub fn written(&self) -> u64 {
        self.journal.written
    }

    /// Takes one result; writes every record that is now in order (all
    /// but the last [`LOOK_AHEAD`] when holes are carried).
    pub fn accept(&mut self, r: SliceResult) -> Result<()> {
        let i = r.record.slice;
        if i < self.next_in || i >= self.total {
            return Err(Error::internal(
                format!("a record for slice {i} outside the pending range"),
                "the writer's reorder buffer",
            ));
        }
        let bytes = held_bytes(&r);
        if let Some(l) = self.ledger {
            l.add(bytes);
            l.retain(bytes);
        }
        self.pending.insert(i, (r, bytes));
        self.peak_pending = self.peak_pending.max(self.pending.len());
        let ahead = if self.carry.enabled() { LOOK_AHEAD } else { 0 };
        while let Some(r) = self.pending.remove(&self.next_in) {
            self.window.push_back(r);
            self.next_in += 1;
            while self.window.len() > ahead {
                self.write_next()?;
            }
        }
        if let Some(l) = self.ledger {
            l.advance_writer(self.next_in);
        }
        if self.last_checkpoint.elapsed() >= self.checkpoint_every {
            self.checkpoint()?;
        }
        Ok(())
    }

    /// Writes the first record of the window: through the forward hole
    /// continuation (whose state covers the written records), then the
    /// backward one over the records after it in the window.
    fn write_next(&mut self) -> Result<()> {
        let Some((mut r, bytes)) = self.window.pop_front() else {
            return Ok(());
        };
        self.carry.apply(&mut r.record, r.occupancy.as_ref());
        if self.carry.enabled() {
            let mut back = self.carry.fresh();
            for (w, _) in self.window.iter().rev() {
                back.observe(&w.record, w.occupancy.as_ref());
            }
            back.apply(&mut r.record, r.occupancy.as_ref());
        }
        for s in self.sinks.iter_mut() {
            s.write_slice(&r.record, &r.preview)?;
        }
        self.journal.totals.add(&r.record);
        self.journal.written += 1;
        self.progress
            .slice_done(r.record.loops.len() as u64, r.record.error.is_some());
        drop(r);
        if let Some(l) = self.ledger {
            l.unretain(bytes);
        }
        Ok(())
    }

    /// Checkpoints every sink, syncs their files, then replaces the journal.
    pub fn checkpoint(&mut self) -> Result<()> {
        let mut states = Vec::with_capacity(self.sinks.len());
        for s in self.sinks.iter_mut() {
            states.push(s.checkpoint()?);
            sync_path(s.path())?;
        }
        self.journal.sinks = states;
        self.journal.carry_state = self.carry.state();
        self.journal.save(&self.journal_path)?;
        self.last_checkpoint = Instant::now();
        Ok(())
    }

    /// After the last record: finishes the sinks and marks the journal finished.
    pub fn finish(mut self) -> Result<Journal> {
        while !self.window.is_empty() {
            self.write_next()?;
        }
        if self.journal.written != self.total {
            return Err(Error::internal(
                format!(
                    "{} of {} slices written at the end",
                    self.journal.written, self.total
                ),
                "the writer's finish",
            ));
        }
        // checkpoint first: a crash after this point resumes with nothing
        // left to write but the sinks' trailers
        self.checkpoint()?;
        for s in self.sinks.iter_mut() {
            s.finish()?;
            sync_path(s.path())?;
        }
        self.journal.finished = true;
        self.journal.save(&self.journal_path)?;
        Ok(self.journal)
    }

    /// Writes a checkpoint of what is written so far (after an error upstream).
    pub fn abandon(mut self) -> Result<Journal> {
        self.checkpoint()?;
        Ok(self.journal)
    }
}
