//! SIGINT / SIGTERM during `xsect run`: stop at the next checkpoint.
//!
//! [`install`] (called by the CLI, not by library users of
//! [`Job::run`](crate::run::Job::run)) sets a handler that only records the
//! signal in an atomic. The run polls it ([`pending`], [`check`]): the
//! read passes stop at the next chunk, pass 2 stops its stages, the writer
//! checkpoints what it has written (whole records; the sinks' `.part`
//! spools stay as a `kill -9` would leave them, so `--resume` continues
//! byte-identically) and the run returns [`Error::Interrupted`], which the
//! CLI turns into the exit code 128 + the signal: **130** for SIGINT,
//! **143** for SIGTERM, after printing the command that resumes.
//!
//! A second signal while the first is handled ends the process at once
//! (`_exit(128 + signal)`): everything on disk is then what a `kill -9`
//! would have left, which `--resume` handles too.

use std::sync::atomic::{AtomicI32, Ordering};

use crate::{Error, Result};

/// The first SIGINT/SIGTERM received (0: none).
static SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_signal(sig: libc::c_int) {
    // async-signal-safe: an atomic swap, and _exit
    if SIGNAL.swap(sig, Ordering::SeqCst) != 0 {
        // SAFETY: _exit is async-signal-safe; a second signal means "now"
        unsafe { libc::_exit(128 + sig) };
    }
}

/// Installs the SIGINT and SIGTERM handlers (idempotent).
pub fn install() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: a plain sigaction with a handler that only touches an
        // atomic (and calls _exit); SA_RESTART so blocking calls resume
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
            sa.sa_flags = libc::SA_RESTART;
            libc::sigemptyset(&mut sa.sa_mask);
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
}

/// The signal received, if any.
pub fn pending() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// The exit code for a run stopped by `signal`: 128 + its number (130 for
/// SIGINT, 143 for SIGTERM).
pub fn exit_code(signal: i32) -> u8 {
    (128 + signal).clamp(0, 255) as u8
}

/// The signal's name.
pub fn name(signal: i32) -> &'static str {
    match signal {
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

/// Quotes `s` for a POSIX shell when it needs it.
fn shell_quote(s: &str) -> String {
    let safe = !s.is_empty()
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"-_./=:,+@%^".contains(&b));
    if safe {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// This process's command line, quoted for a shell; with `resume`, with
/// `--force` left out and `--resume` added (once).
pub fn command_line(resume: bool) -> String {
    let mut args: Vec<String> = std::env::args().collect();
    if resume {
        args.retain(|a| a != "--force" && a != "--resume");
        args.push("--resume".into());
    }
    args.iter()
        .map(|a| shell_quote(a))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The error of a run stopped by `signal`. `resumable`: OUTDIR holds a
/// checkpoint (pass 2 had started) that `--resume` continues; otherwise
/// nothing was written yet and the same command starts again.
pub fn interrupted(signal: i32, resumable: bool, written: Option<(u64, u64)>) -> Error {
    let what = match written {
        Some((w, n)) => format!(
            "interrupted by {}: stopped at a checkpoint, {w} of {n} slices saved",
            name(signal)
        ),
        None if resumable => format!("interrupted by {}: stopped at a checkpoint", name(signal)),
        None => format!(
            "interrupted by {} before any slice was written; nothing in the output directory changed",
            name(signal)
        ),
    };
    let hint = if resumable {
        format!("to continue, run: {}", command_line(true))
    } else {
        format!("to start again, run: {}", command_line(false))
    };
    Error::Interrupted { signal, what, hint }
}

/// `Err(Error::Interrupted)` once a signal arrived (for the read passes,
/// which run before anything is written).
pub fn check() -> Result<()> {
    match pending() {
        Some(s) => Err(interrupted(s, false, None)),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quoting_and_codes() {
        assert_eq!(shell_quote("run"), "run");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), "'it'\\''s'");
        assert_eq!(exit_code(libc::SIGINT), 130);
        assert_eq!(exit_code(libc::SIGTERM), 143);
    }
}
