//! Hostile inputs to the CLI (issue 15): numbers that used to make a
//! command run without end. Each command runs under a deadline; a hang or
//! an unbounded allocation fails the test instead of hanging CI.
//!
//! * `xsect export` of a curves.jsonl whose record says
//!   `"slice": 1000000000000` (the DXF layer table spans every index between
//!   the lowest and the highest): an error naming the file, the line and the
//!   field, memory and output proportional to the file;
//! * `xsect preview` / `xsect run` on an XYZ whose coordinates' extent
//!   overflows (points at ±1e308): an error naming the file and the cause,
//!   exit 1, not "thickness inf" and a spin at 100 % CPU.

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::plate_scene;
use glam::DVec3;

/// Runs `c` and kills it after `limit`: `None` when it had to be killed.
fn run_with_deadline(mut c: Command, limit: Duration) -> Option<Output> {
    let mut child = c
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return Some(child.wait_with_output().unwrap());
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn xsect() -> Command {
    Command::new(env!("CARGO_BIN_EXE_xsect"))
}

/// Dir size in bytes (files only, recursive).
fn dir_bytes(d: &Path) -> u64 {
    std::fs::read_dir(d)
        .map(|rd| {
            rd.flatten()
                .map(|e| {
                    let m = e.metadata().unwrap();
                    if m.is_dir() {
                        dir_bytes(&e.path())
                    } else {
                        m.len()
                    }
                })
                .sum()
        })
        .unwrap_or(0)
}

#[test]
fn export_refuses_a_slice_index_far_beyond_the_others_naming_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let scene = plate_scene(3, DVec3::ZERO);
    let mut lines: Vec<String> = scene.iter().map(|(r, _)| r.to_json_line()).collect();
    // the third record claims slice 10^12
    let mut r = scene[2].0.clone();
    r.slice = 1_000_000_000_000;
    lines[2] = r.to_json_line();
    let jsonl = dir.path().join("curves.jsonl");
    std::fs::write(&jsonl, lines.concat()).unwrap();
    let out = dir.path().join("cad");
    let mut c = xsect();
    c.arg("export")
        .arg(&jsonl)
        .args(["--format", "dxf,step,iges,svg,html", "--out"])
        .arg(&out);
    let o = run_with_deadline(c, Duration::from_secs(30))
        .expect("export of a record with slice 10^12 did not end within 30 s");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&*jsonl.to_string_lossy()),
        "names the file: {err}"
    );
    assert!(err.contains("line 3"), "names the line: {err}");
    assert!(err.contains("\"slice\""), "names the field: {err}");
    assert!(err.contains("1000000000000"), "{err}");
    // nothing out of proportion was written
    assert!(
        dir_bytes(&out) < 1 << 20,
        "{} bytes written",
        dir_bytes(&out)
    );

    // a lone record with a large index is fine (one layer), and so is a
    // subset of a run's records (every 10th slice)
    let mut r = scene[0].0.clone();
    r.slice = 1_000_000_000_000;
    std::fs::write(&jsonl, r.to_json_line()).unwrap();
    let mut c = xsect();
    c.arg("export")
        .arg(&jsonl)
        .args(["--format", "dxf", "--out"])
        .arg(dir.path().join("one"));
    let o = run_with_deadline(c, Duration::from_secs(30)).expect("export hung");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sparse: String = scene
        .iter()
        .enumerate()
        .map(|(i, (r, _))| {
            let mut r = r.clone();
            r.slice = 10 * i as u64;
            r.to_json_line()
        })
        .collect();
    std::fs::write(&jsonl, sparse).unwrap();
    let mut c = xsect();
    c.arg("export")
        .arg(&jsonl)
        .args(["--format", "dxf", "--out"])
        .arg(dir.path().join("sparse"));
    let o = run_with_deadline(c, Duration::from_secs(30)).expect("export hung");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Two points at ±1e308 (their extent overflows to infinity) among a
/// small cloud near the origin.
fn overflowing_xyz(dir: &Path) -> std::path::PathBuf {
    let mut text = String::from("1e308 1e308 0.25\n-1e308 -1e308 0.25\n");
    for i in 0..60 {
        let a = i as f64 * 0.37;
        text.push_str(&format!(
            "{} {} {}\n",
            5.0 * a.cos(),
            5.0 * a.sin(),
            (i % 10) as f64 * 0.1
        ));
    }
    let p = dir.join("absurd.xyz");
    std::fs::write(&p, text).unwrap();
    p
}

fn assert_overflow_error(o: Output, input: &Path, what: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{what}: {err}");
    assert!(
        err.contains(&*input.to_string_lossy()),
        "{what}: names the file: {err}"
    );
    assert!(
        err.contains("not finite") || err.contains("overflow"),
        "{what}: names the cause: {err}"
    );
    assert!(err.contains("1e308"), "{what}: {err}");
    assert!(!err.contains("thickness inf"), "{what}: {err}");
}

#[test]
fn preview_and_run_on_coordinates_whose_extent_overflows_fail_clearly_and_fast() {
    let dir = tempfile::tempdir().unwrap();
    let input = overflowing_xyz(dir.path());
    let limit = Duration::from_secs(30);
    // preview, default thickness (used to print "thickness inf" and spin)
    let mut c = xsect();
    c.arg("preview")
        .arg(&input)
        .args(["--at", "0.3", "-o"])
        .arg(dir.path().join("a.svg"));
    let o = run_with_deadline(c, limit).expect("preview hung");
    assert_overflow_error(o, &input, "preview");
    // preview with a thickness: the slab holds the two points
    let mut c = xsect();
    c.arg("preview")
        .arg(&input)
        .args(["--at", "0.3", "--thickness", "1", "-o"])
        .arg(dir.path().join("b.svg"));
    let o = run_with_deadline(c, limit).expect("preview --thickness hung");
    assert_overflow_error(o, &input, "preview --thickness");
    // run, default thickness (used to exit 2 with a bare thickness message)
    // and with a thickness (used to spin in the geometry)
    for (k, extra) in [vec![], vec!["--thickness", "1"]].iter().enumerate() {
        let mut c = xsect();
        c.arg("run")
            .arg(&input)
            .arg("-o")
            .arg(dir.path().join(format!("run{k}")))
            .args(["--progress", "never"])
            .args(extra);
        let o = run_with_deadline(c, limit).unwrap_or_else(|| panic!("run {extra:?} hung"));
        assert_overflow_error(o, &input, &format!("run {extra:?}"));
    }
}
