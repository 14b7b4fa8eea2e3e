//! The crate's error type.
//!
//! Every error a user can cause names the file, what was wrong (and where:
//! a byte offset or a line), and what to do about it.

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in a file a problem was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    /// A byte offset from the start of the file.
    Byte(u64),
    /// A 1-based line number (text formats).
    Line(u64),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Byte(b) => write!(f, "byte {b}"),
            Location::Line(l) => write!(f, "line {l}"),
        }
    }
}

/// Everything that can go wrong in xsect.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The input file is malformed, unsupported or inconsistent.
    #[error("{}: {what}{}\n  hint: {hint}", path.display(), location.map(|l| format!(" (at {l})")).unwrap_or_default())]
    BadInput {
        /// The file.
        path: PathBuf,
        /// Where in the file, if known.
        location: Option<Location>,
        /// What is wrong.
        what: String,
        /// What the user can do about it.
        hint: String,
    },
    /// An operating-system I/O error on a named file.
    #[error("{}: {source}\n  hint: {hint}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
        /// What the user can do about it.
        hint: String,
    },
    /// Invalid parameters (command line or library call).
    #[error("{what}\n  hint: {hint}")]
    Usage {
        /// What is wrong.
        what: String,
        /// What the user can do about it.
        hint: String,
    },
    /// A resume was refused or a checkpoint is unusable.
    #[error("{what}\n  hint: {hint}")]
    Resume {
        /// What is wrong.
        what: String,
        /// What the user can do about it.
        hint: String,
    },
    /// The output directory cannot be used: it holds files with xsect's
    /// output names that xsect did not write, or another xsect process is
    /// writing into it (`run::outdir`).
    #[error("{what}\n  hint: {hint}")]
    Outdir {
        /// What is wrong.
        what: String,
        /// What the user can do about it.
        hint: String,
    },
    /// The run was stopped by SIGINT / SIGTERM at a checkpoint
    /// (`signals`); the CLI exits with 128 + `signal`.
    #[error("{what}\n  hint: {hint}")]
    Interrupted {
        /// The signal number.
        signal: i32,
        /// What was stopped, and what is saved.
        what: String,
        /// How to continue (the exact command).
        hint: String,
    },
    /// A bug in xsect: a state its own code should never reach (a thread
    /// that panicked, counts that disagree between passes, …). Exit 1 with a
    /// request to report it, never a usage error.
    #[error("internal error: {what} ({context})\n  hint: this is a bug in xsect, please report it (with the command line and this message)")]
    Internal {
        /// What went wrong.
        what: String,
        /// Where: the stage or thread, and what the run was doing.
        context: String,
    },
    /// The operating system refused something the run needs (a thread).
    #[error("{what}\n  hint: {hint}")]
    System {
        /// What was refused, and why.
        what: String,
        /// What the user can do about it.
        hint: String,
    },
}

/// Starts a scoped thread (`what` names it in the message: "a reader
/// thread"), turning the operating system's refusal (too many threads, no
/// memory for a stack) into an [`Error::System`] instead of a panic.
pub fn spawn_scoped<'scope, 'env, F, T>(
    scope: &'scope std::thread::Scope<'scope, 'env>,
    what: &str,
    f: F,
) -> Result<std::thread::ScopedJoinHandle<'scope, T>>
where
    F: FnOnce() -> T + Send + 'scope,
    T: Send + 'scope,
{
    std::thread::Builder::new()
        .spawn_scoped(scope, f)
        .map_err(|e| Error::System {
            what: format!("cannot start {what}: {e}"),
            hint:
                "use fewer --threads, or raise the limit on processes/threads (ulimit -u) or memory"
                    .into(),
        })
}

/// The error a stage returns when another stage failed and the run stops
/// (the other stage reports the cause).
pub fn stopped() -> crate::Error {
    Error::internal(
        "a stage stopped without a reason",
        "another stage failed and its error was lost",
    )
}

/// Joins one of a pass's scoped threads: its result, or a clear internal
/// error when it panicked (`what`: "a counting thread", ...).
pub fn join_pass_thread<T>(
    h: std::thread::ScopedJoinHandle<'_, Result<T>>,
    what: &str,
) -> Result<T> {
    h.join().unwrap_or_else(|_| {
        Err(Error::internal(
            format!("{what} panicked"),
            "a pass over the input; rerun with --threads 1 meanwhile",
        ))
    })
}

/// True when `e` says the file system is full (`ENOSPC`) or the user's disk
/// quota is used up (`EDQUOT`).
pub fn is_disk_full(e: &std::io::Error) -> bool {
    matches!(e.raw_os_error(), Some(libc::ENOSPC | libc::EDQUOT))
}

/// The mount point of the file system that holds `path` (or its nearest
/// existing ancestor): the last ancestor on the same device. `None` when
/// nothing of the path exists.
pub fn mount_point(path: &Path) -> Option<PathBuf> {
    use std::os::unix::fs::MetadataExt;
    let abs = std::path::absolute(path).ok()?;
    let existing = abs.ancestors().find_map(|a| a.canonicalize().ok())?;
    let dev = std::fs::metadata(&existing).ok()?.dev();
    let mut mount = existing.clone();
    for a in existing.ancestors().skip(1) {
        match std::fs::metadata(a) {
            Ok(m) if m.dev() == dev => mount = a.to_path_buf(),
            _ => break,
        }
    }
    Some(mount)
}

/// The hint of a disk-full error ([`is_disk_full`]) on `path`: which file
/// system to free space on, and to rerun with `--resume`.
pub fn disk_full_hint(path: &Path, e: &std::io::Error) -> String {
    let fs = match mount_point(path) {
        Some(m) => format!("the file system mounted at {}", m.display()),
        None => "its file system".to_string(),
    };
    let what = if e.raw_os_error() == Some(libc::EDQUOT) {
        format!("your disk quota on {fs} is used up")
    } else {
        format!("the disk is full ({fs})")
    };
    format!(
        "{what}: free space there (or choose another -o OUTDIR on another disk) and rerun with --resume"
    )
}

/// Shorthand for results with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// A malformed-input error at an optional location.
    pub fn bad_input(
        path: &Path,
        location: Option<Location>,
        what: impl Into<String>,
        hint: impl Into<String>,
    ) -> Self {
        Error::BadInput {
            path: path.to_path_buf(),
            location,
            what: what.into(),
            hint: hint.into(),
        }
    }

    /// An I/O error on `path`, with a hint chosen from the error kind unless given.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        let hint = match source.kind() {
            _ if is_disk_full(&source) => disk_full_hint(path, &source),
            std::io::ErrorKind::NotFound => {
                "check the path; the file or directory does not exist".into()
            }
            std::io::ErrorKind::PermissionDenied => "check the file permissions".into(),
            _ => "check that the path is a readable regular file / writable directory".into(),
        };
        Error::Io {
            path: path.to_path_buf(),
            source,
            hint,
        }
    }

    /// An internal error (a bug): what went wrong and where.
    pub fn internal(what: impl Into<String>, context: impl Into<String>) -> Self {
        Error::Internal {
            what: what.into(),
            context: context.into(),
        }
    }

    /// A usage error.
    pub fn usage(what: impl Into<String>, hint: impl Into<String>) -> Self {
        Error::Usage {
            what: what.into(),
            hint: hint.into(),
        }
    }
}
