//! How a run starts in its OUTDIR, decided before anything there changes:
//! a fresh run (deleting an earlier run's files only once its plan stands)
//! or a resumed one (the journal checked against the input and the
//! options), and a finished run's outputs checked against the lengths and
//! hashes it recorded.

use std::path::{Path, PathBuf};

use super::journal::{journal_path, Fingerprint, JobParams, Journal, OutputHash, Totals, VERSION};
use super::outdir::{self, Found, Ownership};
use super::Job;
use crate::output::{self, OutputFormat};
use crate::progress::Progress;
use crate::source::hash::{content_hash, content_hash_of};
use crate::{Error, Result};

/// How a run starts, decided before anything in OUTDIR changes.
pub(super) enum Start {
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

/// Sets the scratch directory of the per-slice arrays
/// ([`crate::slicing::array`]) while it lives.
pub(super) struct ScratchDir;

impl ScratchDir {
    pub(super) fn set(dir: &Path) -> Self {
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
pub(super) struct RemoveOnDrop {
    pub dir: PathBuf,
    pub file: PathBuf,
}

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
        let _ = std::fs::remove_file(&self.file);
    }
}

impl Job {
    pub(super) fn state_dir(&self) -> PathBuf {
        self.outdir.join(".xsect")
    }

    pub(super) fn tmp_dir(&self) -> PathBuf {
        self.state_dir().join("tmp")
    }

    /// Refuses an input inside OUTDIR's state directory (whose temporary
    /// files xsect deletes).
    pub(super) fn check_input_outside_state_dir(&self) -> Result<()> {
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
    pub(super) fn prepare_outdir(&self) -> Result<()> {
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
    pub(super) fn clear_and_probe(&self) -> Result<()> {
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

    pub(super) fn output_paths(&self) -> Vec<PathBuf> {
        self.formats
            .iter()
            .map(|f| self.outdir.join(f.file_name()))
            .collect()
    }

    /// Decides between a fresh run and a resumed one, touching nothing:
    /// refuses an OUTDIR holding files with xsect's names that xsect did not
    /// write (whatever the flags), and lists the files of an earlier xsect
    /// run or export that a fresh run deletes once its plan stands.
    pub(super) fn open_journal(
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
    pub(super) fn verify_finished_sizes(&self, j: &Journal) -> Result<()> {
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
    pub(super) fn outputs_changed(&self, problems: Vec<String>) -> Result<()> {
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
    pub(super) fn output_names(&self, j: &Journal) -> Vec<String> {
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
    pub(super) fn file_hash(&self, path: &Path) -> Result<(u64, u64)> {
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
    pub(super) fn hash_outputs(&self, j: &Journal) -> Result<Vec<OutputHash>> {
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
    pub(super) fn verify_finished(&self, j: &Journal) -> Result<()> {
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
    pub(super) fn resumed_formats_order(&self) -> Option<Vec<OutputFormat>> {
        if !self.resume {
            return None;
        }
        let j = Journal::load(&journal_path(&self.outdir)).ok()??;
        let theirs = &j.params.formats;
        let same_set =
            theirs.len() == self.formats.len() && theirs.iter().all(|f| self.formats.contains(f));
        (same_set && *theirs != self.formats).then(|| theirs.clone())
    }
}
