//! SIGINT / SIGTERM during `xsect run` (issue 15, item 6): the run stops at
//! the next checkpoint, prints the exact command that resumes, exits 130 /
//! 143, and the command it printed finishes the job with outputs
//! byte-identical to an uninterrupted run (the `.part` spools of DXF/STEP
//! included). Runs the built `xsect` binary.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::waisted_tube;
use xsect::source::cache::write_raw_points;

const FORMATS: &str = "jsonl,dxf,step";
const FILES: [&str; 3] = ["curves.jsonl", "curves.dxf", "curves.step"];

fn xsect(input: &Path, out: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_xsect"));
    c.arg("run")
        .arg(input)
        .args(["--axis", "z", "--thickness", "0.25", "-o"])
        .arg(out)
        .args([
            "--formats",
            FORMATS,
            "--progress",
            "never",
            "--threads",
            "1",
        ])
        .env("XSECT_CHECKPOINT_MS", "15")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

fn outputs(dir: &Path) -> Vec<Vec<u8>> {
    FILES
        .iter()
        .map(|f| std::fs::read(dir.join(f)).unwrap_or_default())
        .collect()
}

fn lines(p: &Path) -> usize {
    std::fs::read(p)
        .map(|b| b.iter().filter(|&&c| c == b'\n').count())
        .unwrap_or(0)
}

/// Starts a run, sends `sig` once `curves.jsonl` holds `after` records
/// (pass 2 is under way and has checkpointed), and returns its exit code
/// and stderr; `None` when the run finished before the signal landed.
fn interrupt(input: &Path, out: &Path, sig: i32, after: usize) -> Option<(i32, String)> {
    let child = xsect(input, out).spawn().unwrap();
    let t = Instant::now();
    while lines(&out.join("curves.jsonl")) < after {
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "no checkpoint after 120 s"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    // SAFETY: a signal to our own child
    unsafe { libc::kill(child.id() as i32, sig) };
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    if o.status.success() {
        return None;
    }
    Some((o.status.code().unwrap_or(-1), err))
}

fn check_signal(sig: i32, code: i32) {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("tube.pts");
    write_raw_points(&input, &waisted_tube(200_000)).unwrap();
    let reference = dir.path().join("ref");
    let o = xsect(&input, &reference).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let want = outputs(&reference);
    assert_eq!(lines(&reference.join("curves.jsonl")), 400);

    let out = dir.path().join("int");
    let (got_code, err) = interrupt(&input, &out, sig, 20)
        .expect("the run finished before the signal arrived; the test proved nothing");
    assert_eq!(got_code, code, "exit code; stderr:\n{err}");
    let name = if sig == libc::SIGINT {
        "SIGINT"
    } else {
        "SIGTERM"
    };
    assert!(err.contains(&format!("interrupted by {name}")), "{err}");
    assert!(!err.contains("error:"), "{err}");
    // stopped before the end, with whole records only, spools kept
    let jsonl = std::fs::read(out.join("curves.jsonl")).unwrap();
    let n = lines(&out.join("curves.jsonl"));
    assert!((20..400).contains(&n), "{n} records after the signal");
    assert_eq!(jsonl.last(), Some(&b'\n'));
    assert!(out.join("curves.dxf.part").exists() || out.join("curves.dxf").exists());
    assert!(!out.join("summary.json").exists());

    // the message names the exact command; run it as printed
    let cmd = err
        .lines()
        .find_map(|l| l.split("to continue, run: ").nth(1))
        .unwrap_or_else(|| panic!("no resume command in:\n{err}"))
        .to_string();
    assert!(cmd.ends_with(" --resume"), "{cmd}");
    assert!(cmd.contains(&*out.to_string_lossy()), "{cmd}");
    let o = Command::new("sh")
        .arg("-c")
        .arg(&cmd)
        .env("XSECT_CHECKPOINT_MS", "15")
        .stdout(Stdio::null())
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "`{cmd}` failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("resuming"));
    let got = outputs(&out);
    for (k, f) in FILES.iter().enumerate() {
        assert!(
            got[k] == want[k],
            "{f} after the resume differs from the uninterrupted run ({} vs {} bytes)",
            got[k].len(),
            want[k].len()
        );
    }
}

#[test]
fn sigint_stops_at_a_checkpoint_exits_130_and_the_printed_resume_is_identical() {
    check_signal(libc::SIGINT, 130);
}

#[test]
fn sigterm_stops_at_a_checkpoint_exits_143_and_the_printed_resume_is_identical() {
    check_signal(libc::SIGTERM, 143);
}

/// A signal in pass 1 (before anything is written): the same exit code,
/// and the command printed is the original one (OUTDIR did not change).
#[test]
fn sigterm_in_pass_1_names_the_command_that_starts_again() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("big.pts");
    // big enough that pass 1 outlasts the 100 ms before the signal
    write_raw_points(&input, &waisted_tube(3_000_000)).unwrap();
    let out = dir.path().join("o");
    for attempt in 0..5 {
        let child = xsect(&input, &out).spawn().unwrap();
        std::thread::sleep(Duration::from_millis(30 + 20 * attempt));
        unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        if o.status.code() == Some(143) && err.contains("before any slice was written") {
            assert!(err.contains("to start again, run: "), "{err}");
            assert!(!err.contains("--resume"), "{err}");
            assert!(!out.join("curves.jsonl").exists());
            return;
        }
        // the signal landed before the handler was installed or after pass 1
        let _ = std::fs::remove_dir_all(&out);
    }
    panic!("no SIGTERM landed in pass 1 in 5 attempts");
}
