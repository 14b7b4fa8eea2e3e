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
    /// writing into it (`pipeline::outdir`).
    #[error("{what}\n  hint: {hint}")]
    Outdir {
        /// What is wrong.
        what: String,
        /// What the user can do about it.
        hint: String,
    },
    /// The run was stopped by SIGINT / SIGTERM at a checkpoint
    /// (`pipeline::signals`); the CLI exits with 128 + `signal`.
    #[error("{what}\n  hint: {hint}")]
    Interrupted {
        /// The signal number.
        signal: i32,
        /// What was stopped, and what is saved.
        what: String,
        /// How to continue (the exact command).
        hint: String,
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
            std::io::ErrorKind::NotFound => "check the path; the file or directory does not exist",
            std::io::ErrorKind::PermissionDenied => "check the file permissions",
            _ if source.raw_os_error() == Some(28) => {
                "the disk is full: free space (or choose another output directory) and rerun with --resume"
            }
            _ => "check that the path is a readable regular file / writable directory",
        };
        Error::Io {
            path: path.to_path_buf(),
            source,
            hint: hint.to_string(),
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
