//! A closed or full stdout/stderr never panics xsect (exit 101, "failed
//! printing to stdout/stderr"):
//! * messages and progress on stderr are dropped when stderr cannot be
//!   written (`2>/dev/full`, `2>&1 | head -1`): the run goes on and
//!   finishes its outputs, releasing its lock and scratch files;
//! * `xsect info`'s report on a full stdout is an error (exit 1) naming
//!   stdout; on a closed pipe (`| head -1`) it ends quietly, by SIGPIPE,
//!   as other Unix tools do.

mod common;

use std::os::fd::{FromRawFd, OwnedFd};
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn xsect() -> Command {
    Command::new(env!("CARGO_BIN_EXE_xsect"))
}

fn sample() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/sample.las")
}

/// A writable stream whose every write fails with ENOSPC.
fn full() -> Stdio {
    Stdio::from(
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .expect("/dev/full"),
    )
}

/// The write end of a pipe whose read end is already closed: every write
/// fails with EPIPE (what `| head -1` does once head has exited).
fn broken_pipe() -> Stdio {
    let mut fds = [0; 2];
    // SAFETY: pipe writes two new descriptors into the array; we own both.
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
    // SAFETY: both descriptors were just created and are owned here only.
    let (read, write) = unsafe { (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) };
    drop(read);
    Stdio::from(write)
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn assert_no_panic(o: &Output) {
    assert_ne!(o.status.code(), Some(101), "{}", text(&o.stderr));
    assert!(!text(&o.stderr).contains("panicked"), "{}", text(&o.stderr));
}

#[test]
fn info_on_a_full_stdout_is_an_error_naming_stdout() {
    for json in [false, true] {
        let mut c = xsect();
        c.arg("info").arg(sample());
        if json {
            c.arg("--json");
        }
        let o = c.stdout(full()).stderr(Stdio::piped()).output().unwrap();
        assert_no_panic(&o);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains("stdout") && err.contains("hint"), "{err}");
    }
}

#[test]
fn info_into_a_closed_pipe_ends_quietly() {
    for json in [false, true] {
        let mut c = xsect();
        c.arg("info").arg(sample());
        if json {
            c.arg("--json");
        }
        let o = c
            .stdout(broken_pipe())
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        assert_no_panic(&o);
        assert!(
            o.status.signal() == Some(libc::SIGPIPE) || o.status.success(),
            "{:?}: {}",
            o.status,
            text(&o.stderr)
        );
        assert!(o.stderr.is_empty(), "not quiet: {}", text(&o.stderr));
    }
}

#[test]
fn info_warnings_on_a_full_stderr_do_not_stop_the_report() {
    // a LAS whose header says z ends below where its points do: --scan warns
    let dir = tempfile::tempdir().unwrap();
    let mut las = common::las_bytes((1, 2), 0, false, 2000);
    let min_z = f64::from_le_bytes(las[219..227].try_into().unwrap());
    las[211..219].copy_from_slice(&min_z.to_le_bytes());
    let path = dir.path().join("shrunk.las");
    std::fs::write(&path, &las).unwrap();
    let warned = xsect()
        .args(["info", "--scan"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        text(&warned.stderr).contains("warning"),
        "the test needs a warning: {}",
        text(&warned.stderr)
    );
    for stderr in [full(), broken_pipe()] {
        let o = xsect()
            .args(["info", "--scan"])
            .arg(&path)
            .stderr(stderr)
            .output()
            .unwrap();
        assert_no_panic(&o);
        assert!(o.status.success(), "{:?}", o.status);
        assert_eq!(o.stdout, warned.stdout, "the report changed");
    }
}

/// A run of the sample with its stderr (progress log lines, messages)
/// going to `stderr`; returns its output directory's status once done.
fn run_with_stderr(out: &Path, stderr: Stdio) -> Output {
    xsect()
        .arg("run")
        .arg(sample())
        .arg("-o")
        .arg(out)
        .args(["--formats", "jsonl,step,html", "--progress", "auto"])
        .stdout(Stdio::null())
        .stderr(stderr)
        .output()
        .unwrap()
}

/// The run in `out` finished its job: journal finished, every output in
/// place, no scratch files, no spool, and its lock free.
fn assert_finished(out: &Path) {
    let j = xsect::run::journal::Journal::load(&xsect::run::journal::journal_path(out))
        .unwrap()
        .expect("a journal");
    assert!(j.finished, "the run did not finish");
    for f in ["curves.jsonl", "curves.step", "curves.html", "summary.json"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    for f in ["curves.step.part", "curves.html.part", ".xsect/tmp"] {
        assert!(!out.join(f).exists(), "{f} left behind");
    }
    // the lock is free: taking it succeeds
    xsect::run::outdir::OutdirLock::acquire(out, "test").expect("lock left held");
}

#[test]
fn a_run_with_a_full_or_closed_stderr_finishes_its_outputs() {
    let dir = tempfile::tempdir().unwrap();
    for (name, stderr) in [("full", full()), ("closed", broken_pipe())] {
        let out = dir.path().join(name);
        let o = run_with_stderr(&out, stderr);
        assert_finished(&out);
        let _ = o;
    }
}

/// The whole promise, exit status included: the summary lines and the
/// --threads warning (`pipeline/run.rs`) go through
/// `xsect::progress::stderr_line` as well, so `2>/dev/full` and
/// `2>&1 | head -1` exit 0 with complete outputs.
#[test]
fn a_run_with_a_full_or_closed_stderr_exits_as_usual() {
    let dir = tempfile::tempdir().unwrap();
    for (name, stderr) in [("full", full()), ("closed", broken_pipe())] {
        let out = dir.path().join(name);
        let o = run_with_stderr(&out, stderr);
        assert_no_panic(&o);
        assert_eq!(o.status.code(), Some(0), "{name}: {:?}", o.status);
        assert_finished(&out);
    }
    // the --threads warning is printed before anything else
    for (name, stderr) in [("threads-full", full()), ("threads-closed", broken_pipe())] {
        let out = dir.path().join(name);
        let o = xsect()
            .arg("run")
            .arg(sample())
            .arg("-o")
            .arg(&out)
            .args(["--formats", "jsonl,step,html", "--threads", "100000"])
            .stdout(Stdio::null())
            .stderr(stderr)
            .output()
            .unwrap();
        assert_no_panic(&o);
        assert_eq!(o.status.code(), Some(0), "{name}: {:?}", o.status);
        assert_finished(&out);
    }
}

/// The error line (`cli.rs`) on a stderr that cannot be written: the exit
/// code is still the error's (1), not a panic's (101).
#[test]
fn an_error_on_a_full_or_closed_stderr_keeps_its_exit_code() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-such-cloud.las");
    for (name, stderr) in [("full", full()), ("closed", broken_pipe())] {
        let o = xsect()
            .arg("run")
            .arg(&missing)
            .arg("-o")
            .arg(dir.path().join(name))
            .stdout(Stdio::null())
            .stderr(stderr)
            .output()
            .unwrap();
        assert_no_panic(&o);
        assert_eq!(o.status.code(), Some(1), "{name}: {:?}", o.status);
    }
}
