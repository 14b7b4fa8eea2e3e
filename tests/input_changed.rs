//! The input truncated by another process while `xsect run` reads its
//! memory mapping (issue 15, item 3): a clear error naming the file and
//! both sizes, exit code 1 — not a death by SIGBUS (exit 135) with no word.
//! Runs the built `xsect` and `xsect-gen` binaries.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn lines(p: &Path) -> usize {
    std::fs::read(p)
        .map(|b| b.iter().filter(|&&c| c == b'\n').count())
        .unwrap_or(0)
}

#[test]
fn truncating_the_mapped_input_during_a_run_is_an_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    // a scan-line ordered tube: pass 2 reads the file as the one worker
    // finishes slices (back-pressure), so most of the mapping is read after
    // the first records are written, seconds after the start
    for (attempt, points) in [2_000_000u64, 6_000_000].into_iter().enumerate() {
        let input = dir.path().join(format!("tube{attempt}.las"));
        let st = Command::new(env!("CARGO_BIN_EXE_xsect-gen"))
            .args(["cloud", "--shape", "tube", "--order", "scanlines"])
            .args(["--noise", "0.02", "--points", &points.to_string(), "-o"])
            .arg(&input)
            .stderr(Stdio::null())
            .status()
            .unwrap();
        assert!(st.success());
        let size = std::fs::metadata(&input).unwrap().len();
        let out = dir.path().join(format!("out{attempt}"));
        let child = Command::new(env!("CARGO_BIN_EXE_xsect"))
            .arg("run")
            .arg(&input)
            .arg("-o")
            .arg(&out)
            .args([
                "--thickness",
                "0.2",
                "--threads",
                "1",
                "--progress",
                "never",
            ])
            .env("XSECT_CHECKPOINT_MS", "15")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // pass 2 is under way once records are checkpointed
        let t = Instant::now();
        while lines(&out.join("curves.jsonl")) < 3 && t.elapsed() < Duration::from_secs(120) {
            std::thread::sleep(Duration::from_millis(5));
        }
        // another process truncates the input to its first page
        std::fs::OpenOptions::new()
            .write(true)
            .open(&input)
            .unwrap()
            .set_len(4096)
            .unwrap();
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        if o.status.success() {
            // finished before the truncation reached it: try a larger input
            println!("attempt {attempt}: the run ended before the truncation; retrying");
            continue;
        }
        assert_eq!(
            o.status.code(),
            Some(1),
            "exit status {:?} (135 is a death by SIGBUS); stderr:\n{err}",
            o.status
        );
        let want = format!(
            "the input {} changed while it was read (it is 4096 bytes now, was {size})",
            input.display()
        );
        assert!(err.contains(&want), "expected {want:?} in:\n{err}");
        return;
    }
    panic!("every run finished before the input was truncated; the test proved nothing");
}
