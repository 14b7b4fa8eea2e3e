//! The whole input's content hash (issue 15, item 3): pass 1's run records
//! an xxh3 hash of every byte of the input in the journal, and `--resume`
//! refuses an input whose content changed — even in the middle, with its
//! size, modification time and first and last 64 KiB kept — before any
//! output is touched, naming the file and suggesting `--force`.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Every file under `dir`, the state directory included (but its lock), with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    common::snapshot(dir, |p| p.file_name().is_some_and(|n| n == "lock"))
}

fn run(input: &Path, out: &Path, threads: &str, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_xsect"))
        .arg("run")
        .arg(input)
        .arg("-o")
        .arg(out)
        .args(["--progress", "never", "--threads", threads, "--slices", "8"])
        .args(["--formats", "jsonl,svg"])
        .args(args)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs, resumes, changes one byte in the middle of `input` (mtime kept) and
/// checks that `--resume` refuses it and leaves OUTDIR as it was.
fn refuses_a_change_in_the_middle(input: &Path, out: &Path, threads: &str) {
    let o = run(input, out, threads, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    // the same input resumes (nothing to do): the hash pass 1 recorded is
    // the one `--resume` computes
    let o = run(input, out, threads, &["--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("already finished"), "{}", stderr(&o));
    let before = snapshot(out);

    // another process rewrites one byte in the middle of the points and
    // puts the modification time back
    let mtime = std::fs::metadata(input).unwrap().modified().unwrap();
    let mut bytes = std::fs::read(input).unwrap();
    let size = bytes.len();
    assert!(size > 4 * 65536, "{size}");
    // a digit for a digit in text, any bit elsewhere
    let at = (size / 2..size)
        .find(|&i| bytes[i].is_ascii_digit())
        .unwrap();
    bytes[at] = if bytes[at] == b'1' { b'2' } else { b'1' };
    std::fs::write(input, &bytes).unwrap();
    let f = std::fs::OpenOptions::new().write(true).open(input).unwrap();
    f.set_modified(mtime).unwrap();
    drop(f);
    assert_eq!(std::fs::metadata(input).unwrap().modified().unwrap(), mtime);
    assert_eq!(std::fs::metadata(input).unwrap().len() as usize, size);

    let o = run(input, out, threads, &["--resume"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&format!("the input {} changed in content", input.display()))
            && err.contains("hash of the whole file differs")
            && err.contains("--force"),
        "{err}"
    );
    assert_eq!(snapshot(out), before, "a refused resume touched OUTDIR");

    // --force starts over with the new content, which then resumes
    let o = run(input, out, threads, &["--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(input, out, threads, &["--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn resume_refuses_an_input_changed_in_the_middle_with_size_and_mtime_kept() {
    let dir = tempfile::tempdir().unwrap();
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/sample.las");
    // LAS on 2 threads: pass 1's counting threads hash the mapping as they
    // read it; on 1 thread, and for text, the hash is a pass of its own
    for threads in ["2", "1"] {
        let input = dir.path().join(format!("plate{threads}.las"));
        std::fs::copy(&sample, &input).unwrap();
        refuses_a_change_in_the_middle(&input, &dir.path().join(format!("las{threads}")), threads);
    }
    let xyz = dir.path().join("plate.xyz");
    let st = Command::new(env!("CARGO_BIN_EXE_xsect-gen"))
        .args([
            "cloud",
            "--shape",
            "plate_holes",
            "--points",
            "50000",
            "--seed",
            "3",
        ])
        .args(["--format", "xyz", "--quiet", "-o"])
        .arg(&xyz)
        .status()
        .unwrap();
    assert!(st.success());
    refuses_a_change_in_the_middle(&xyz, &dir.path().join("xyz"), "2");
}
