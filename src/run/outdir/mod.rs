//! Who owns what in an output directory, and who is writing into it.
//!
//! **Ownership.** xsect only ever deletes or overwrites files it wrote
//! itself. Every command that writes into an OUTDIR (`xsect run`,
//! `xsect export`) first records the names it is about to write in
//! `OUTDIR/.xsect/outputs` (the *manifest*, replaced atomically, written
//! before any of those files is created); a run's journal
//! (`.xsect/journal.bin`) names its formats too, and both count. Before
//! anything is touched, OUTDIR is scanned for files with one of xsect's
//! output names ([`all_names`]: `curves.jsonl`, `curves.dxf` and its
//! `.part`/`.tmp` spools, …, `svg/slice_NNNNNN.svg`, `summary.json`):
//! * a non-empty one that neither the manifest nor the journal lists was
//!   written by someone else: the command is refused, whatever the flags
//!   (`--force` and `--resume` included), naming the files — `xsect run`
//!   for any final output name and for the spools of the formats it
//!   writes ([`blocks_run`]: another format's `curves.step.part` is left
//!   alone), `xsect export` for the names it writes;
//! * files with other names (the user's notes, the input itself, other
//!   files in `svg/`) are never looked at, never deleted and never block;
//! * `--force` (or a new run) deletes exactly the listed files that exist
//!   — and only after every option is validated and the new run's plan is
//!   computed ([`Ownership::owned_found`], [`remove`]).
//!
//! A tampered manifest cannot widen this: only files that have one of
//! xsect's output names are ever candidates for deletion.
//!
//! **Locking.** [`OutdirLock`] holds an exclusive `flock(2)` on
//! `OUTDIR/.xsect/lock` for the whole command, with the holder's PID written
//! into the file. A second `run` or `export` into the same OUTDIR is refused
//! at once with that PID. The kernel drops the lock when its process dies,
//! so the lock file a killed run leaves behind is simply taken over.
//!
//! **A refused command leaves nothing behind.** The lock creates
//! `OUTDIR/.xsect/` (and OUTDIR) when they are missing. When the command
//! then stops with nothing written — refused for another tool's files, a
//! plan that does not fit `--memory`, … — the state directory holds only
//! the lock, and [`OutdirLock`]'s drop removes what this process created:
//! the lock file, then `.xsect/` and OUTDIR if it created them and they are
//! empty (`rmdir`, never recursive). A lock file this process did not
//! create, or a state directory holding anything else (a journal, a
//! manifest), is left alone.
//!
//! Unlinking a lock file races with a process that opened it just before:
//! that process could then lock the unlinked file while a third creates
//! and locks a new one at the path, and both would think they hold the
//! lock. Two rules close it: the lock file is unlinked only by the process
//! that created it, while it holds the `flock` (so nobody else is writing
//! under it); and [`OutdirLock::acquire`], once it holds a `flock`, checks
//! that the file it locked is still the one at the path (same device and
//! inode) and starts over when it is not.

use std::collections::BTreeSet;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::output::spool::with_suffix;
use crate::output::OutputFormat;
use crate::run::journal::Journal;
use crate::{Error, Result};

/// xsect's own state directory inside OUTDIR (journal, manifest, lock, temporary files).
pub const STATE_DIR: &str = ".xsect";
/// The manifest of the files xsect wrote, inside [`STATE_DIR`].
pub const MANIFEST_FILE: &str = "outputs";
/// The lock file, inside [`STATE_DIR`].
pub const LOCK_FILE: &str = "lock";
/// The manifest's first line.
pub const MANIFEST_HEADER: &str = "xsect.outputs/1";
/// The manifest entry standing for the per-slice SVG drawings
/// (`svg/slice_NNNNNN.svg` and their `svg/.slice_NNNNNN.svg.tmp` temporaries).
pub const SVG_SLICES: &str = "svg/slice_*.svg";
/// The summary a run writes, and its temporary name.
pub const SUMMARY_NAMES: [&str; 2] = ["summary.json", ".summary.json.tmp"];
/// At most this many file names are listed in a refusal message.
const LISTED: usize = 8;

/// The names (relative to OUTDIR) the writer of `format` may create:
/// its file plus the spools and temporaries it keeps beside it.
pub fn format_names(format: OutputFormat) -> Vec<String> {
    let main = Path::new(format.file_name());
    let with = |s: &str| with_suffix(main, s).display().to_string();
    match format {
        OutputFormat::Svg => vec![SVG_SLICES.to_string()],
        OutputFormat::Dxf => vec![format.file_name().into(), with(".part"), with(".tmp")],
        OutputFormat::Iges => vec![
            format.file_name().into(),
            with(".d.part"),
            with(".p.part"),
            with(".tmp"),
        ],
        OutputFormat::Step | OutputFormat::Html => vec![format.file_name().into(), with(".part")],
        OutputFormat::Jsonl => vec![format.file_name().into()],
    }
}

/// The names `xsect export` with `formats` may create in its directory.
pub fn export_names(formats: &[OutputFormat]) -> BTreeSet<String> {
    formats.iter().flat_map(|f| format_names(*f)).collect()
}

/// The names `xsect run` with `formats` may create in OUTDIR (the formats'
/// files and the summary).
pub fn run_names(formats: &[OutputFormat]) -> BTreeSet<String> {
    let mut s = export_names(formats);
    s.extend(SUMMARY_NAMES.iter().map(|n| n.to_string()));
    s
}

/// Every name xsect may write into an OUTDIR (outside its state directory).
pub fn all_names() -> BTreeSet<String> {
    run_names(&OutputFormat::ALL)
}

/// Whether a file xsect did not write (`f`, from [`scan`]) stops an
/// `xsect run` that writes `formats`. The run claims the whole OUTDIR as
/// one run's results (its `summary.json` describes the folder), so another
/// tool's file under any *final* output name blocks it, whatever the
/// formats: left beside the run's files, a `curves.dxf` or
/// `svg/slice_000001.svg` would pass for this run's. A spool or temporary
/// (`curves.step.part`, `curves.dxf.tmp`, `svg/.slice_N.svg.tmp`, …)
/// blocks only when the run writes that format (it would reuse, overwrite
/// or delete it): one of another format is no result anyone takes for the
/// run's, and the run never touches it.
pub fn blocks_run(f: &Found, formats: &[OutputFormat]) -> bool {
    if f.entry == SVG_SLICES {
        let temporary = f
            .path
            .file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.starts_with('.'));
        return !temporary || formats.contains(&OutputFormat::Svg);
    }
    let final_name = f.entry == SUMMARY_NAMES[0]
        || OutputFormat::ALL
            .iter()
            .any(|g| *g != OutputFormat::Svg && g.file_name() == f.entry);
    final_name || run_names(formats).contains(&f.entry)
}

/// True for `slice_<digits>.svg` and `.slice_<digits>.svg.tmp`: the names
/// the SVG writer gives the files inside `svg/`.
pub fn is_svg_slice_name(name: &str) -> bool {
    let core = name
        .strip_prefix('.')
        .and_then(|n| n.strip_suffix(".tmp"))
        .unwrap_or(name);
    core.strip_prefix("slice_")
        .and_then(|n| n.strip_suffix(".svg"))
        .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
}

/// A file inside OUTDIR that has one of xsect's output names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Found {
    /// The entry of [`all_names`] it matches (e.g. `curves.dxf`, [`SVG_SLICES`]).
    pub entry: String,
    /// Its path.
    pub path: PathBuf,
    /// Its length in bytes (0 for something that is not a regular file).
    pub len: u64,
    /// True when it is a directory (never deleted).
    pub is_dir: bool,
}

impl Found {
    /// True when the file holds data (a directory counts as holding data):
    /// an empty file with an output name has nothing to lose.
    pub fn holds_data(&self) -> bool {
        self.is_dir || self.len > 0
    }
}

/// Scans `outdir` for files with one of the names in `names` (entries of
/// [`all_names`]); everything else is ignored.
pub fn scan(outdir: &Path, names: &BTreeSet<String>) -> Result<Vec<Found>> {
    let mut found = Vec::new();
    for name in names {
        if name == SVG_SLICES {
            let dir = outdir.join("svg");
            let entries = match std::fs::read_dir(&dir) {
                Ok(e) => e,
                // absent, or not a directory: no drawings to protect
                Err(_) => continue,
            };
            for e in entries {
                let e = e.map_err(|err| Error::io(&dir, err))?;
                let file_name = e.file_name();
                let Some(n) = file_name.to_str() else {
                    continue;
                };
                if !is_svg_slice_name(n) {
                    continue;
                }
                let path = e.path();
                let meta = std::fs::metadata(&path).ok();
                found.push(Found {
                    entry: name.clone(),
                    len: meta.as_ref().map_or(0, |m| m.len()),
                    is_dir: meta.as_ref().is_some_and(|m| m.is_dir()),
                    path,
                });
            }
        } else {
            let path = outdir.join(name);
            // follows symbolic links: a link to /dev/full is an empty file
            if let Ok(m) = std::fs::metadata(&path) {
                found.push(Found {
                    entry: name.clone(),
                    len: if m.is_file() { m.len() } else { 0 },
                    is_dir: m.is_dir(),
                    path,
                });
            } else if std::fs::symlink_metadata(&path).is_ok() {
                // a dangling link: nothing behind it to lose
                found.push(Found {
                    entry: name.clone(),
                    len: 0,
                    is_dir: false,
                    path,
                });
            }
        }
    }
    Ok(found)
}

/// The names xsect wrote into an OUTDIR: the manifest's entries plus the
/// formats of the run journal there (an OUTDIR from before the manifest
/// existed has only the journal).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Ownership {
    names: BTreeSet<String>,
}

/// `OUTDIR/.xsect/outputs`.
pub fn manifest_path(outdir: &Path) -> PathBuf {
    outdir.join(STATE_DIR).join(MANIFEST_FILE)
}

impl Ownership {
    /// Reads the manifest of `outdir` (none: nothing listed) and adds the
    /// names of `journal`'s formats, if given.
    pub fn load(outdir: &Path, journal: Option<&Journal>) -> Result<Self> {
        let path = manifest_path(outdir);
        let mut names = BTreeSet::new();
        match std::fs::read_to_string(&path) {
            Ok(text) => {
                let mut lines = text.lines();
                if lines.next() != Some(MANIFEST_HEADER) {
                    return Err(Error::Outdir {
                        what: format!(
                            "{}: not a manifest of xsect's outputs (its first line is not {MANIFEST_HEADER})",
                            path.display()
                        ),
                        hint: format!(
                            "xsect cannot tell which files in {} it wrote: delete {} and the outputs yourself, or choose another -o OUTDIR",
                            outdir.display(),
                            path.display()
                        ),
                    });
                }
                // entries that are not xsect's names are ignored: the
                // manifest can never make xsect delete another file
                let all = all_names();
                names.extend(lines.filter(|l| all.contains(*l)).map(str::to_string));
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(Error::io(&path, e)),
        }
        if let Some(j) = journal {
            names.extend(run_names(&j.params.formats));
        }
        Ok(Ownership { names })
    }

    /// True when the entry `name` (of [`all_names`]) is listed.
    pub fn owns(&self, name: &str) -> bool {
        self.names.contains(name)
    }

    /// The listed names.
    pub fn names(&self) -> &BTreeSet<String> {
        &self.names
    }

    /// Checks `found` (from [`scan`]): refuses the directory when a file
    /// that holds data is not listed and `blocks` it (for `xsect run`,
    /// [`blocks_run`]; for `xsect export`, every name it writes), and
    /// returns the listed ones (what `--force` deletes). Unlisted files
    /// that do not block are left out: never touched. `input` is never
    /// among the returned: an input with one of the output names is a
    /// usage error.
    pub fn owned_found(
        &self,
        outdir: &Path,
        found: Vec<Found>,
        input: Option<&Path>,
        blocks: &dyn Fn(&Found) -> bool,
    ) -> Result<Vec<Found>> {
        let (owned, foreign): (Vec<Found>, Vec<Found>) =
            found.into_iter().partition(|f| self.owns(&f.entry));
        let foreign: Vec<&Found> = foreign
            .iter()
            .filter(|f| f.holds_data() && blocks(f))
            .collect();
        if !foreign.is_empty() {
            let mut list: Vec<String> = foreign
                .iter()
                .take(LISTED)
                .map(|f| f.path.display().to_string())
                .collect();
            if foreign.len() > LISTED {
                list.push(format!("and {} more", foreign.len() - LISTED));
            }
            return Err(Error::Outdir {
                what: format!(
                    "{} holds files with xsect's output names that xsect did not write (no xsect journal or manifest lists them): {}",
                    outdir.display(),
                    list.join(", ")
                ),
                hint: "xsect never overwrites or deletes files it did not write, --force and --resume included: move those files away (or delete them yourself), or choose another -o OUTDIR".into(),
            });
        }
        let input = input.and_then(|p| p.canonicalize().ok());
        if let Some(inp) = input {
            for f in &owned {
                if f.path.canonicalize().is_ok_and(|p| p == inp) {
                    return Err(Error::usage(
                        format!(
                            "the input {} has the name of one of xsect's outputs in {}",
                            f.path.display(),
                            outdir.display()
                        ),
                        "move the input elsewhere or choose another -o OUTDIR",
                    ));
                }
            }
        }
        Ok(owned.into_iter().filter(|f| !f.is_dir).collect())
    }

    /// Replaces the manifest of `outdir` with `names` (atomically: a
    /// temporary file, fsync, rename). Call it before creating the files.
    pub fn record(outdir: &Path, names: &BTreeSet<String>) -> Result<()> {
        let path = manifest_path(outdir);
        let tmp = with_suffix(&path, ".tmp");
        let mut text = String::from(MANIFEST_HEADER);
        text.push('\n');
        for n in names {
            text.push_str(n);
            text.push('\n');
        }
        crate::output::spool::replace_durably(&path, &tmp, text.as_bytes())
    }
}

/// Deletes the files of `found` (from [`Ownership::owned_found`]), then
/// `OUTDIR/svg/` if that left it empty.
pub fn remove(outdir: &Path, found: &[Found]) -> Result<()> {
    for f in found {
        match std::fs::remove_file(&f.path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(Error::io(&f.path, e)),
        }
    }
    if found.iter().any(|f| f.entry == SVG_SLICES) {
        // fails, as it should, when the user keeps other files there
        let _ = std::fs::remove_dir(outdir.join("svg"));
    }
    Ok(())
}

/// An exclusive lock on an OUTDIR, held until dropped (see the module doc).
#[derive(Debug)]
pub struct OutdirLock {
    file: File,
    path: PathBuf,
    /// What this process created and removes again on drop if unused.
    created: Created,
}

/// What [`OutdirLock::acquire`] created: the lock file, the state
/// directory, OUTDIR.
#[derive(Debug, Default)]
struct Created {
    lock: bool,
    state_dir: Option<PathBuf>,
    outdir: Option<PathBuf>,
}

/// `flock(LOCK_EX | LOCK_NB)` on `file`: `Ok(false)` when another open
/// file description holds it. (std's `File::try_lock` is the same call, but
/// newer than the crate's minimum Rust version.)
fn try_flock(file: &File) -> std::io::Result<bool> {
    use std::os::fd::AsRawFd;
    // SAFETY: flock takes a file descriptor that `file` keeps open for the
    // duration of the call; it touches no memory.
    let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if r == 0 {
        return Ok(true);
    }
    let e = std::io::Error::last_os_error();
    if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
        Ok(false)
    } else {
        Err(e)
    }
}

/// True when `path` still names the file `file` has open (same device and
/// inode): a lock file that its creator unlinked after we opened it is not
/// the lock any more.
fn still_at(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// `OUTDIR/.xsect/lock`.
pub fn lock_path(outdir: &Path) -> PathBuf {
    outdir.join(STATE_DIR).join(LOCK_FILE)
}

/// How often [`OutdirLock::acquire`] starts over when the lock file or its
/// directory vanished under it (a refused command removing what it
/// created): each time means another process got in between, so a few
/// suffice.
const ACQUIRE_ATTEMPTS: usize = 50;

impl OutdirLock {
    /// Takes the lock of `outdir` (creating OUTDIR and `OUTDIR/.xsect/` if
    /// needed) for `command` (`run`, `export`), or refuses at once, naming
    /// the PID of the process that holds it. A lock file left by a process
    /// that died is not locked and is taken over.
    pub fn acquire(outdir: &Path, command: &str) -> Result<Self> {
        let dir = outdir.join(STATE_DIR);
        let path = lock_path(outdir);
        let mut created = Created {
            outdir: (!outdir.exists()).then(|| outdir.to_path_buf()),
            state_dir: (!dir.exists()).then(|| dir.clone()),
            lock: false,
        };
        for _ in 0..ACQUIRE_ATTEMPTS {
            for d in [outdir, dir.as_path()] {
                std::fs::create_dir_all(d).map_err(|e| Error::Io {
                    path: d.to_path_buf(),
                    hint: format!(
                        "cannot create the output directory ({}); choose a writable -o OUTDIR",
                        e.kind()
                    ),
                    source: e,
                })?;
            }
            let mut options = std::fs::OpenOptions::new();
            options.read(true).write(true);
            let (file, new) = match options.clone().create_new(true).open(&path) {
                Ok(f) => (f, true),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    match options.open(&path) {
                        Ok(f) => (f, false),
                        // unlinked since: start over
                        Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                        Err(e) => return Err(Error::io(&path, e)),
                    }
                }
                // the directory was removed since: start over
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(Error::io(&path, e)),
            };
            match try_flock(&file) {
                Ok(true) => {
                    if !still_at(&file, &path) {
                        // its creator unlinked it before we locked it
                        continue;
                    }
                }
                Ok(false) => return Err(Self::in_use(outdir, &path, &file)),
                Err(e)
                    if matches!(
                        e.raw_os_error(),
                        Some(libc::ENOLCK | libc::ENOSYS | libc::EOPNOTSUPP)
                    ) =>
                {
                    crate::progress::stderr_line(&format!(
                        "xsect: warning: the file system of {} does not support locking; make sure no other xsect writes into it meanwhile",
                        outdir.display()
                    ));
                }
                Err(e) => return Err(Error::io(&path, e)),
            }
            created.lock = new;
            let mut lock = OutdirLock {
                file,
                path,
                created,
            };
            lock.stamp(command)?;
            return Ok(lock);
        }
        Err(Error::Outdir {
            what: format!(
                "{}: the lock file kept vanishing while xsect tried to take it",
                path.display()
            ),
            hint: "other xsect commands are starting and stopping in this directory: run this one again once they are done, or choose another -o OUTDIR".into(),
        })
    }

    /// The refusal when `file` (the lock at `path`) is held by another process.
    fn in_use(outdir: &Path, path: &Path, file: &File) -> Error {
        let mut text = String::new();
        let _ = file.take(256).read_to_string(&mut text);
        let holder = text.split_whitespace().collect::<Vec<_>>();
        let who = match holder.as_slice() {
            [pid, cmd, ..] => format!("xsect {cmd} (PID {pid})"),
            [pid] => format!("xsect (PID {pid})"),
            [] => "another xsect process (PID not yet written)".to_string(),
        };
        Error::Outdir {
            what: format!(
                "{} is in use: {who} is writing into it (it holds the lock {})",
                outdir.display(),
                path.display()
            ),
            hint: "wait until it finishes (or stop it), or choose another -o OUTDIR; two commands writing into one directory would corrupt each other's files".into(),
        }
    }

    /// Writes the holder's PID and command into the lock file, for the
    /// message of whoever comes second.
    fn stamp(&mut self, command: &str) -> Result<()> {
        let stamp = format!("{} {command}\n", std::process::id());
        let file = &mut self.file;
        file.set_len(0)
            .and_then(|_| file.seek(SeekFrom::Start(0)))
            .and_then(|_| file.write_all(stamp.as_bytes()))
            .and_then(|_| file.flush())
            .map_err(|e| Error::io(&self.path, e))
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for OutdirLock {
    /// Removes the lock file, and the state directory and OUTDIR, when this
    /// process created them and nothing else was written there (a refused
    /// command): see the module doc. The lock is still held here; it is
    /// released when the file closes, after the unlink.
    fn drop(&mut self) {
        if !self.created.lock {
            return;
        }
        let Some(dir) = self.path.parent() else {
            return;
        };
        let only_the_lock = std::fs::read_dir(dir).is_ok_and(|entries| {
            let names: Vec<_> = entries
                .filter_map(|e| e.ok())
                .map(|e| e.file_name())
                .collect();
            names.len() == 1 && names[0] == LOCK_FILE
        });
        if !only_the_lock || std::fs::remove_file(&self.path).is_err() {
            return;
        }
        // rmdir: fails, as it should, when anything else is there by now
        if let Some(d) = &self.created.state_dir {
            if std::fs::remove_dir(d).is_ok() {
                if let Some(o) = &self.created.outdir {
                    let _ = std::fs::remove_dir(o);
                }
            }
        }
        // the flock goes when `file` closes, after this
    }
}

#[cfg(test)]
mod tests;
