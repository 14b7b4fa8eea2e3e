//! Hostile tests of what `xsect run` and `xsect export` may do to an output
//! directory (`pipeline::outdir`): files xsect did not write are never
//! overwritten or deleted, whatever the flags; `--force` validates and plans
//! before it deletes, and deletes only xsect's files; a finished run's
//! outputs are checked on `--resume`; a second command into a locked OUTDIR
//! is refused with the first one's PID; absurd `--threads` are capped.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Every file under `dir` (but xsect's state directory) with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    common::snapshot(dir, |p| p.file_name().is_some_and(|n| n == ".xsect"))
}

fn sample() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/sample.las")
}

fn xsect() -> Command {
    Command::new(env!("CARGO_BIN_EXE_xsect"))
}

/// `xsect run INPUT -o OUT --progress never ARGS…`, with `--slices 6` and
/// `--threads 2` unless ARGS set them.
fn run(input: &Path, out: &Path, args: &[&str]) -> Output {
    let mut c = xsect();
    c.arg("run")
        .arg(input)
        .arg("-o")
        .arg(out)
        .args(["--progress", "never"])
        .args(args);
    for (flag, value) in [("--slices", "6"), ("--threads", "2")] {
        if !args.contains(&flag) {
            c.args([flag, value]);
        }
    }
    c.output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", stderr(o));
}

/// Another tool's outputs under xsect's names, and no journal.
fn foreign_outdir(dir: &Path) -> PathBuf {
    let out = dir.join("victim");
    std::fs::create_dir_all(out.join("svg")).unwrap();
    std::fs::write(out.join("curves.jsonl"), b"{\"theirs\": true}\n").unwrap();
    std::fs::write(out.join("curves.dxf"), b"0\nSECTION\n").unwrap();
    std::fs::write(out.join("curves.html"), b"<html>theirs</html>").unwrap();
    std::fs::write(out.join("svg/slice_000001.svg"), b"<svg>theirs</svg>").unwrap();
    out
}

#[test]
fn another_tools_files_are_refused_whatever_the_flags_and_left_intact() {
    let dir = tempfile::tempdir().unwrap();
    let out = foreign_outdir(dir.path());
    let before = snapshot(&out);
    for flags in [
        &["--resume"][..],
        &["--force"][..],
        &[][..],
        &["--resume", "--formats", "jsonl,dxf,svg,html"][..],
        &["--force", "--formats", "jsonl,dxf,svg,html"][..],
    ] {
        let o = run(&sample(), &out, flags);
        assert_eq!(o.status.code(), Some(1), "{flags:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("did not write")
                && e.contains("curves.jsonl")
                && e.contains("curves.dxf")
                && e.contains("slice_000001.svg")
                && e.contains("choose another -o OUTDIR"),
            "{flags:?}: {e}"
        );
        assert_eq!(snapshot(&out), before, "{flags:?} changed the directory");
    }
    // export into it is refused as well, for the files it would write
    let run_dir = dir.path().join("mine");
    ok(&run(&sample(), &run_dir, &[]));
    let o = xsect()
        .arg("export")
        .arg(run_dir.join("curves.jsonl"))
        .args(["--format", "dxf,step", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("curves.dxf"), "{}", stderr(&o));
    assert_eq!(snapshot(&out), before);
    // files that do not have xsect's names do not block
    let other = dir.path().join("other");
    std::fs::create_dir_all(other.join("svg")).unwrap();
    std::fs::write(other.join("notes.txt"), b"mine").unwrap();
    std::fs::write(other.join("svg/drawing.svg"), b"<svg/>").unwrap();
    ok(&run(&sample(), &other, &["--formats", "jsonl,svg"]));
    assert_eq!(std::fs::read(other.join("notes.txt")).unwrap(), b"mine");
    assert_eq!(
        std::fs::read(other.join("svg/drawing.svg")).unwrap(),
        b"<svg/>"
    );
}

#[test]
fn force_deletes_only_what_xsect_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(out.join("svg")).unwrap();
    // the input lives under OUTDIR, in svg/ even, beside the user's own drawing
    let input = out.join("svg").join("scan.las");
    std::fs::copy(sample(), &input).unwrap();
    std::fs::write(out.join("svg/mine.svg"), b"<svg>mine</svg>").unwrap();
    std::fs::write(out.join("notes.txt"), b"keep me").unwrap();
    ok(&run(&input, &out, &["--formats", "jsonl,dxf,svg,step"]));
    assert!(out.join("curves.dxf").is_file() && out.join("svg/slice_000000.svg").is_file());

    // a new run without DXF, SVG or STEP: the old run's files go, nothing else
    ok(&run(&input, &out, &["--force", "--slices", "4"]));
    assert!(
        !out.join("curves.dxf").exists(),
        "the old curves.dxf stayed"
    );
    assert!(
        !out.join("curves.step").exists(),
        "the old curves.step stayed"
    );
    assert!(!out.join("svg/slice_000000.svg").exists());
    assert_eq!(
        std::fs::read(&input).unwrap(),
        std::fs::read(sample()).unwrap()
    );
    assert_eq!(
        std::fs::read(out.join("svg/mine.svg")).unwrap(),
        b"<svg>mine</svg>"
    );
    assert_eq!(std::fs::read(out.join("notes.txt")).unwrap(), b"keep me");
    let lines = std::fs::read_to_string(out.join("curves.jsonl")).unwrap();
    assert!(lines.lines().count() >= 4);

    // what `xsect export` wrote into the OUTDIR is xsect's too: --force removes it
    let o = xsect()
        .arg("export")
        .arg(out.join("curves.jsonl"))
        .args(["--format", "iges"])
        .output()
        .unwrap();
    ok(&o);
    assert!(out.join("curves.igs").is_file());
    ok(&run(&input, &out, &["--force"]));
    assert!(!out.join("curves.igs").exists());
    assert!(input.is_file() && out.join("svg/mine.svg").is_file());
}

#[test]
fn force_with_an_invalid_option_deletes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    ok(&run(&sample(), &out, &["--formats", "jsonl,dxf,svg"]));
    let before = snapshot(&out);
    let journal = std::fs::read(out.join(".xsect/journal.bin")).unwrap();
    for bad in [
        &["--memory", "1MiB"][..],
        &["--units", "parsec"][..],
        &["--formats", "jsonl,pdf"][..],
    ] {
        let mut flags = vec!["--force"];
        flags.extend_from_slice(bad);
        let o = run(&sample(), &out, &flags);
        assert!(!o.status.success(), "{bad:?} was accepted");
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {}", stderr(&o));
        assert_eq!(snapshot(&out), before, "{bad:?} changed the outputs");
        assert_eq!(
            std::fs::read(out.join(".xsect/journal.bin")).unwrap(),
            journal,
            "{bad:?} changed the journal"
        );
    }
    // and the finished run is still there to resume
    ok(&run(
        &sample(),
        &out,
        &["--resume", "--formats", "jsonl,dxf,svg"],
    ));
    assert_eq!(snapshot(&out), before);
}

#[test]
fn resuming_a_finished_run_checks_its_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let formats = ["--formats", "jsonl,svg,html"];
    ok(&run(&sample(), &out, &formats));
    let before = snapshot(&out);
    let mut resume = vec!["--resume"];
    resume.extend_from_slice(&formats);
    ok(&run(&sample(), &out, &resume)); // intact: nothing to do

    // a deleted drawing
    std::fs::remove_file(out.join("svg/slice_000003.svg")).unwrap();
    let o = run(&sample(), &out, &resume);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("slice_000003.svg") && e.contains("--force") && !e.contains("nothing to do"),
        "{e}"
    );
    // a damaged curves.jsonl: cut short, or one line replaced by another of the same length
    let jsonl = out.join("curves.jsonl");
    let full = before[&jsonl].clone();
    std::fs::write(&jsonl, &full[..full.len() / 2]).unwrap();
    let o = run(&sample(), &out, &resume);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("curves.jsonl"), "{}", stderr(&o));
    let mut same_length = full.clone();
    if let Some(p) = same_length.iter().position(|&b| b == b'\n') {
        same_length[p] = b' ';
    }
    std::fs::write(&jsonl, &same_length).unwrap();
    let o = run(&sample(), &out, &resume);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("curves.jsonl"), "{}", stderr(&o));
    // a deleted viewer
    std::fs::write(&jsonl, &full).unwrap();
    std::fs::copy(
        dir.path().join("out/svg/slice_000002.svg"),
        out.join("svg/slice_000003.svg"),
    )
    .unwrap();
    std::fs::remove_file(out.join("curves.html")).unwrap();
    let o = run(&sample(), &out, &resume);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("curves.html"), "{}", stderr(&o));
    // what the message says to do works
    let mut force = vec!["--force"];
    force.extend_from_slice(&formats);
    ok(&run(&sample(), &out, &force));
    assert_eq!(snapshot(&out).len(), before.len());
    assert_eq!(std::fs::read(&jsonl).unwrap(), full);
    assert!(out.join("curves.html").is_file());
}

#[test]
fn a_locked_outdir_is_refused_naming_the_holders_pid() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    ok(&run(&sample(), &out, &[]));
    let before = snapshot(&out);
    // this test process plays the first run: it holds the lock
    let lock = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(out.join(".xsect/lock"))
        .unwrap();
    // flock(2), as xsect takes it (std's File::lock is newer than the crate's MSRV)
    use std::os::fd::AsRawFd;
    // SAFETY: a plain system call on a descriptor `lock` keeps open.
    assert_eq!(unsafe { libc::flock(lock.as_raw_fd(), libc::LOCK_EX) }, 0);
    let me = std::process::id();
    std::fs::write(out.join(".xsect/lock"), format!("{me} run\n")).unwrap();
    for flags in [&["--force"][..], &["--resume"][..]] {
        let o = run(&sample(), &out, flags);
        assert_eq!(o.status.code(), Some(1), "{flags:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains(&format!("PID {me}")) && e.contains("in use"),
            "{flags:?}: {e}"
        );
    }
    let o = xsect()
        .arg("export")
        .arg(out.join("curves.jsonl"))
        .args(["--format", "dxf"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("PID {me}")), "{}", stderr(&o));
    assert_eq!(snapshot(&out), before);
    // released: the next command goes ahead and writes its own PID
    drop(lock);
    ok(&run(&sample(), &out, &["--force"]));
    let text = std::fs::read_to_string(out.join(".xsect/lock")).unwrap();
    assert!(!text.starts_with(&me.to_string()), "{text}");
}

/// A refused command leaves the folder as it found it: no `.xsect/lock`,
/// no empty `.xsect/`, no OUTDIR it created itself; a lock file it did not
/// create stays.
#[test]
fn a_refused_command_leaves_no_state_directory_behind() {
    let dir = tempfile::tempdir().unwrap();
    // refused for another tool's files: no .xsect appears
    let out = foreign_outdir(dir.path());
    for flags in [&[][..], &["--force"][..], &["--resume"][..]] {
        let o = run(&sample(), &out, flags);
        assert_eq!(o.status.code(), Some(1), "{flags:?}: {}", stderr(&o));
        assert!(
            !out.join(".xsect").exists(),
            "{flags:?} left {:?}",
            std::fs::read_dir(out.join(".xsect")).map(|d| d
                .filter_map(|e| e.ok())
                .map(|e| e.file_name())
                .collect::<Vec<_>>())
        );
    }
    // an export refused for them neither
    let mine = dir.path().join("mine");
    ok(&run(&sample(), &mine, &[]));
    let o = xsect()
        .arg("export")
        .arg(mine.join("curves.jsonl"))
        .args(["--format", "dxf", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(!out.join(".xsect").exists());
    // a plan that does not fit --memory, into an OUTDIR that did not
    // exist: refused after pass 1, and the OUTDIR is gone again
    let fresh = dir.path().join("fresh");
    let o = run(&sample(), &fresh, &["--memory", "1MiB", "--slices", "2"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--memory"), "{}", stderr(&o));
    assert!(!fresh.exists(), "the refused run left {}", fresh.display());
    // an existing empty OUTDIR stays, without .xsect
    std::fs::create_dir_all(&fresh).unwrap();
    let o = run(&sample(), &fresh, &["--memory", "1MiB", "--slices", "2"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(fresh.is_dir() && !fresh.join(".xsect").exists());
    // a lock file that was there before is not this command's to remove
    std::fs::create_dir_all(out.join(".xsect")).unwrap();
    std::fs::write(out.join(".xsect/lock"), b"4194300 run\n").unwrap();
    let o = run(&sample(), &out, &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(out.join(".xsect/lock").is_file());
    // and a run that finished keeps its state directory (journal, manifest, lock)
    for f in ["journal.bin", "outputs", "lock"] {
        assert!(mine.join(".xsect").join(f).is_file(), "{f}");
    }
}

#[test]
fn a_stale_lock_file_is_taken_over() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(out.join(".xsect")).unwrap();
    // left by a run that was killed: present, naming a dead PID, not locked
    std::fs::write(out.join(".xsect/lock"), b"4194300 run\n").unwrap();
    let o = run(&sample(), &out, &[]);
    ok(&o);
    assert!(out.join("curves.jsonl").is_file());
}

#[test]
fn absurd_thread_counts_are_capped_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = run(&sample(), &out, &["--threads", "100000"]);
    ok(&o);
    let e = stderr(&o);
    assert!(
        e.contains("warning") && e.contains("--threads 100000"),
        "{e}"
    );
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let threads = summary["threads"].as_u64().unwrap();
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get()) as u64;
    assert!(threads >= 1 && threads <= 4 * cores, "{threads}");
    // the same curves as a modest thread count
    let o2 = dir.path().join("o2");
    ok(&run(&sample(), &o2, &[]));
    assert_eq!(
        std::fs::read(out.join("curves.jsonl")).unwrap(),
        std::fs::read(o2.join("curves.jsonl")).unwrap()
    );
}

/// `xsect run` of `input` into `out` as the kill test runs it: many thin
/// slices of jsonl, step and html, checkpointing every 15 ms.
fn tube_run(input: &Path, out: &Path, args: &[&str]) -> Command {
    let mut c = xsect();
    c.arg("run")
        .arg(input)
        .args(["--axis", "z", "--thickness", "0.25", "-o"])
        .arg(out)
        .args(["--progress", "never", "--threads", "1"])
        .args(args)
        .env("XSECT_CHECKPOINT_MS", "15")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped());
    c
}

fn jsonl_lines(p: &Path) -> usize {
    std::fs::read(p)
        .map(|b| b.iter().filter(|&&c| c == b'\n').count())
        .unwrap_or(0)
}

/// A run killed by SIGKILL in pass 2, once `curves.jsonl` holds 20 records:
/// what it leaves is an unfinished journal and the `.part` spool of STEP.
fn killed_run(input: &Path, out: &Path) {
    let mut child = tube_run(input, out, &["--formats", "jsonl,step,html"])
        .spawn()
        .unwrap();
    let t = std::time::Instant::now();
    while jsonl_lines(&out.join("curves.jsonl")) < 20 {
        assert!(
            t.elapsed() < std::time::Duration::from_secs(120),
            "no checkpoint after 120 s"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it could be killed"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(!status.success(), "the run finished before the kill landed");
    assert!(
        out.join("curves.step.part").is_file() && !out.join("curves.step").exists(),
        "a killed run leaves curves.step.part"
    );
}

#[test]
fn a_killed_runs_part_spools_are_xsects_and_foreign_ones_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("tube.pts");
    xsect::source::cache::write_raw_points(&input, &common::waisted_tube(200_000)).unwrap();

    // --force (here without STEP or HTML) deletes the killed run's spools
    let out = dir.path().join("forced");
    killed_run(&input, &out);
    let o = tube_run(&input, &out, &["--force", "--formats", "jsonl"])
        .output()
        .unwrap();
    ok(&o);
    for f in [
        "curves.step.part",
        "curves.step",
        "curves.html.part",
        "curves.html",
    ] {
        assert!(!out.join(f).exists(), "--force left {f}");
    }
    assert_eq!(jsonl_lines(&out.join("curves.jsonl")), 400);

    // --resume carries on from it and renames it at the end
    let out = dir.path().join("resumed");
    killed_run(&input, &out);
    let o = tube_run(&input, &out, &["--resume", "--formats", "jsonl,step,html"])
        .output()
        .unwrap();
    ok(&o);
    assert!(out.join("curves.step").is_file() && out.join("curves.html").is_file());
    assert!(!out.join("curves.step.part").exists() && !out.join("curves.html.part").exists());
    let reference = dir.path().join("reference");
    ok(
        &tube_run(&input, &reference, &["--formats", "jsonl,step,html"])
            .output()
            .unwrap(),
    );
    for f in ["curves.jsonl", "curves.step", "curves.html"] {
        assert!(
            std::fs::read(out.join(f)).unwrap() == std::fs::read(reference.join(f)).unwrap(),
            "{f} differs from an uninterrupted run's"
        );
    }

    // the same names in a fresh OUTDIR, from no xsect run: refused, intact
    let victim = dir.path().join("victim");
    std::fs::create_dir_all(&victim).unwrap();
    std::fs::write(victim.join("curves.step.part"), b"ISO-10303-21; theirs").unwrap();
    std::fs::write(victim.join("curves.html.part"), b"<html>theirs").unwrap();
    let before = snapshot(&victim);
    for flags in [&[][..], &["--force"][..], &["--resume"][..]] {
        let mut args = flags.to_vec();
        args.extend_from_slice(&["--formats", "jsonl,step,html"]);
        let o = run(&sample(), &victim, &args);
        assert_eq!(o.status.code(), Some(1), "{flags:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("did not write")
                && e.contains("curves.step.part")
                && e.contains("curves.html.part"),
            "{flags:?}: {e}"
        );
        assert_eq!(snapshot(&victim), before, "{flags:?} changed the directory");
    }
    // an export of STEP into it too
    let o = xsect()
        .arg("export")
        .arg(dir.path().join("forced/curves.jsonl"))
        .args(["--format", "step", "--out"])
        .arg(&victim)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("curves.step.part"), "{}", stderr(&o));
    assert_eq!(snapshot(&victim), before);
    for (f, theirs) in [
        ("curves.step.part", &b"ISO-10303-21; theirs"[..]),
        ("curves.html.part", &b"<html>theirs"[..]),
    ] {
        assert_eq!(std::fs::read(victim.join(f)).unwrap(), theirs, "{f}");
    }
}

/// Another tool's spool of a format the run does not write is not the
/// run's to overwrite, and passes for no result of it: the run goes ahead
/// and leaves it alone (`--force` included), while one of a format it
/// writes, or a foreign file under any final output name, refuses it.
#[test]
fn a_foreign_spool_of_a_format_the_run_does_not_write_does_not_block() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(out.join("svg")).unwrap();
    let theirs: [(&str, &[u8]); 4] = [
        ("curves.step.part", b"ISO-10303-21; theirs"),
        ("curves.dxf.tmp", b"0\nSECTION theirs"),
        ("curves.igs.d.part", b"theirs"),
        ("svg/.slice_000001.svg.tmp", b"<svg>theirs"),
    ];
    for (f, bytes) in theirs {
        std::fs::write(out.join(f), bytes).unwrap();
    }
    ok(&run(&sample(), &out, &["--formats", "jsonl,html"]));
    ok(&run(&sample(), &out, &["--force", "--formats", "jsonl"]));
    ok(&run(&sample(), &out, &["--resume", "--formats", "jsonl"]));
    for (f, bytes) in theirs {
        assert_eq!(std::fs::read(out.join(f)).unwrap(), bytes, "{f}");
    }
    // a format whose spool it is: refused, naming it
    for (formats, name) in [
        ("jsonl,step", "curves.step.part"),
        ("jsonl,dxf", "curves.dxf.tmp"),
        ("jsonl,iges", "curves.igs.d.part"),
        ("jsonl,svg", ".slice_000001.svg.tmp"),
    ] {
        let o = run(&sample(), &out, &["--force", "--formats", formats]);
        assert_eq!(o.status.code(), Some(1), "{formats}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("did not write") && e.contains(name),
            "{formats}: {e}"
        );
    }
    // a foreign final output of another format still refuses the run
    std::fs::write(out.join("curves.step"), b"ISO-10303-21; theirs").unwrap();
    let o = run(&sample(), &out, &["--force", "--formats", "jsonl"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("curves.step"), "{}", stderr(&o));
    for (f, bytes) in theirs {
        assert_eq!(std::fs::read(out.join(f)).unwrap(), bytes, "{f}");
    }
}
