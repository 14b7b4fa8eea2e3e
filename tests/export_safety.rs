//! What a failed or doubtful `xsect export` leaves behind, and what the HTML
//! viewer's data holds:
//! * a failed export (a bad record at line 4) leaves its directory exactly
//!   as it was: no truncated `curves.step` / `curves.html` under the final
//!   names, a previous good export untouched, no `.part` / `.tmp` left;
//! * the curves.jsonl of an unfinished run (its journal says so, or its lock
//!   is held) is refused, naming the run and how to finish it; `--partial`
//!   exports the checkpointed slices with a warning;
//! * an invalid loop's hint is for users (docs/formats.md), not a
//!   developer's script;
//! * `curves.html` holds only finite JavaScript numbers (no `inf`, `NaN`)
//!   even for coordinates beyond the single-precision range, and they are
//!   the right size.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::*;
use glam::{DVec2, DVec3};
use xsect::output::{OutputFormat, OutputOptions};
use xsect::record::SliceRecord;

fn xsect() -> Command {
    Command::new(env!("CARGO_BIN_EXE_xsect"))
}

fn export(curves: &Path, formats: &str, out: &Path, extra: &[&str]) -> Output {
    xsect()
        .arg("export")
        .arg(curves)
        .args(["--format", formats, "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A good curves.jsonl of `n` plate slices at `dir/curves.jsonl`; its lines.
fn good_jsonl(dir: &Path, n: usize) -> (PathBuf, Vec<String>) {
    let scene = plate_scene(n, DVec3::new(10.0, 20.0, 0.0));
    let lines: Vec<String> = scene
        .iter()
        .map(|(r, _)| r.to_json_line().trim_end().to_string())
        .collect();
    let path = dir.join("curves.jsonl");
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    (path, lines)
}

/// Everything in `dir` but xsect's state directory (manifest, lock).
fn files(dir: &Path) -> std::collections::BTreeMap<PathBuf, Vec<u8>> {
    snapshot(dir, |p| p.file_name().is_some_and(|n| n == ".xsect"))
}

const ALL: &str = "dxf,step,iges,svg,html";

#[test]
fn a_failed_export_leaves_the_directory_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let (jsonl, mut lines) = good_jsonl(dir.path(), 6);
    let out = dir.path().join("cad");
    let o = export(&jsonl, ALL, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let before = files(&out);
    assert!(before.keys().any(|p| p.ends_with("curves.step")));

    // line 4 claims a slice index far beyond the others
    let mut v: serde_json::Value = serde_json::from_str(&lines[3]).unwrap();
    v["slice"] = serde_json::json!(1_000_000_000_000u64);
    lines[3] = v.to_string();
    let bad = dir.path().join("bad").join("curves.jsonl");
    std::fs::create_dir_all(bad.parent().unwrap()).unwrap();
    std::fs::write(&bad, lines.join("\n") + "\n").unwrap();

    // over a previous good export, with and without the formats that write
    // under their final names, and into a fresh directory
    for formats in [ALL, "step,html", "dxf,iges", "step"] {
        let o = export(&bad, formats, &out, &[]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{formats}: {err}");
        assert!(err.contains("line 4") && err.contains("\"slice\""), "{err}");
        assert!(
            files(&out) == before,
            "{formats}: the failed export changed {}",
            out.display()
        );
    }
    let fresh = dir.path().join("fresh");
    let o = export(&bad, ALL, &fresh, &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let left: Vec<_> = files(&fresh).into_keys().collect();
    assert!(
        left.is_empty(),
        "a failed export into a new directory left {left:?}"
    );
}

#[test]
fn an_invalid_loop_gets_a_hint_for_users() {
    let dir = tempfile::tempdir().unwrap();
    let (jsonl, mut lines) = good_jsonl(dir.path(), 4);
    let mut v: serde_json::Value = serde_json::from_str(&lines[2]).unwrap();
    v["loops"][1]["knots"].as_array_mut().unwrap().pop();
    lines[2] = v.to_string();
    std::fs::write(&jsonl, lines.join("\n") + "\n").unwrap();
    let o = export(&jsonl, "step", &dir.path().join("o"), &[]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("line 3") && err.contains("loop 1") && err.contains("knots"),
        "{err}"
    );
    assert!(err.contains("docs/formats.md"), "{err}");
    assert!(
        !err.contains("validate.py") && !err.contains("../"),
        "{err}"
    );
}

/// Two records for one slice are refused, naming the file, both lines and
/// the slice, whether the twin comes right after or much later (and out of
/// order); nothing is written.
#[test]
fn duplicate_slice_indices_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (jsonl, lines) = good_jsonl(dir.path(), 6);
    // a record repeated (line 4 again as line 5), and slice 1 again at the end
    let mut twice = lines.clone();
    twice.insert(4, lines[3].clone());
    let mut later = lines.clone();
    later.push(lines[1].clone());
    // out of order but each slice once: accepted
    let mut shuffled = lines.clone();
    shuffled.swap(0, 5);
    shuffled.swap(2, 3);
    let slice_of = |l: &str| {
        serde_json::from_str::<serde_json::Value>(l).unwrap()["slice"]
            .as_u64()
            .unwrap()
    };
    for (name, text, want) in [
        ("twice", &twice, Some((5, 4, slice_of(&lines[3])))),
        ("later", &later, Some((7, 2, slice_of(&lines[1])))),
        ("shuffled", &shuffled, None),
    ] {
        std::fs::write(&jsonl, text.join("\n") + "\n").unwrap();
        for formats in ["dxf", "svg,step"] {
            let out = dir.path().join(format!("{name}-{formats}"));
            let o = export(&jsonl, formats, &out, &[]);
            let err = stderr(&o);
            match want {
                Some((line, first, slice)) => {
                    assert_eq!(o.status.code(), Some(1), "{name} {formats}: {err}");
                    assert!(
                        err.contains(&jsonl.display().to_string())
                            && err.contains(&format!("line {line}"))
                            && err.contains(&format!("line {first} holds it already"))
                            && err.contains(&format!("slice {slice}"))
                            && err.contains("one record per slice"),
                        "{name} {formats}: {err}"
                    );
                    assert!(
                        files(&out).is_empty(),
                        "{name} {formats}: wrote {:?}",
                        files(&out).keys()
                    );
                }
                None => assert!(o.status.success(), "{name} {formats}: {err}"),
            }
        }
    }
}

/// A finished run of fixtures/sample.las into `out`, then its journal
/// rewritten to say it stopped after `written` slices (its curves.jsonl
/// checkpointed after that many lines). Returns the planned slice count.
fn unfinished_run(out: &Path, written: u64) -> u64 {
    let o = xsect()
        .arg("run")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/sample.las"))
        .arg("-o")
        .arg(out)
        .args(["--formats", "jsonl,dxf", "-q"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let jpath = xsect::run::journal::journal_path(out);
    let mut j = xsect::run::journal::Journal::load(&jpath).unwrap().unwrap();
    let planned = j.plan.as_ref().unwrap().counts.len() as u64;
    assert!(planned > written, "{planned} slices");
    let text = std::fs::read_to_string(out.join("curves.jsonl")).unwrap();
    let bytes: usize = text
        .split_inclusive('\n')
        .take(written as usize)
        .map(str::len)
        .sum();
    j.finished = false;
    j.written = written;
    j.sinks[0].bytes = bytes as u64;
    j.save(&jpath).unwrap();
    planned
}

#[test]
fn an_unfinished_run_is_refused_unless_partial() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let planned = unfinished_run(&run, 3);
    let curves = run.join("curves.jsonl");
    let out = dir.path().join("cad");

    let o = export(&curves, "jsonl,step", &out, &[]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    for needle in [
        run.display().to_string(),
        format!("3 of its {planned} planned slices"),
        "--resume".to_string(),
        "--partial".to_string(),
    ] {
        assert!(err.contains(&needle), "{needle:?} missing: {err}");
    }
    assert!(!out.join("curves.step").exists(), "refused, yet wrote");

    // --partial: a warning, and exactly the checkpointed slices
    let o = export(&curves, "jsonl,step", &out, &["--partial"]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("warning")
            && err.contains(&run.display().to_string())
            && err.contains(&format!("3 of its {planned} planned slices"))
            && err.contains("--resume"),
        "{err}"
    );
    let exported = std::fs::read_to_string(out.join("curves.jsonl")).unwrap();
    assert_eq!(exported.lines().count(), 3);
    assert!(out.join("curves.step").exists());

    // still running: its lock is held
    let lock = xsect::run::outdir::OutdirLock::acquire(&run, "run").unwrap();
    let o = export(&curves, "step", &dir.path().join("cad2"), &[]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("still running"), "{err}");
    drop(lock);

    // finished: no word about it
    let mut j = xsect::run::journal::Journal::load(&xsect::run::journal::journal_path(&run))
        .unwrap()
        .unwrap();
    j.finished = true;
    j.save(&xsect::run::journal::journal_path(&run)).unwrap();
    let o = export(&curves, "step", &dir.path().join("cad3"), &[]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        !err.contains("warning") && !err.contains("unfinished"),
        "{err}"
    );
}

/// The data of a `curves.html` as JSON: each `XS.push({...})` object with
/// its keys quoted (the page writes bare keys and numbers only), parsed by
/// serde_json, which accepts only finite JSON numbers: an `inf`, `NaN` or
/// any other token fails. Also returns the `XO` origin.
fn viewer_data(html: &str) -> (Vec<f64>, Vec<serde_json::Value>) {
    let quote = |js: &str| -> String {
        let mut out = String::with_capacity(js.len() + 64);
        let b = js.as_bytes();
        let mut i = 0;
        while i < b.len() {
            let c = b[i] as char;
            if (c == '{' || c == ',') && i + 1 < b.len() && (b[i + 1] as char).is_ascii_alphabetic()
            {
                let start = i + 1;
                let mut j = start;
                while j < b.len() && (b[j] as char).is_ascii_alphanumeric() {
                    j += 1;
                }
                if j < b.len() && b[j] == b':' {
                    out.push(c);
                    out.push('"');
                    out.push_str(&js[start..j]);
                    out.push_str("\":");
                    i = j + 1;
                    continue;
                }
            }
            out.push(c);
            i += 1;
        }
        out
    };
    let mut slices = Vec::new();
    let mut origin = Vec::new();
    for block in html.split("<script>").skip(1) {
        let body = block.split("</script>").next().unwrap();
        if let Some(o) = body.strip_prefix("XO=") {
            let v: serde_json::Value = serde_json::from_str(o)
                .unwrap_or_else(|e| panic!("XO is not a list of numbers ({e}): {o}"));
            origin = v
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
        } else if let Some(d) = body.strip_prefix("XS.push(") {
            let d = d.strip_suffix(')').expect("XS.push(...)");
            let json = quote(d);
            let v: serde_json::Value = serde_json::from_str(&json).unwrap_or_else(|e| {
                panic!(
                    "slice data is not numbers only ({e}): {}",
                    &d[..d.len().min(300)]
                )
            });
            slices.push(v);
        }
    }
    (origin, slices)
}

/// Every number of the curves (`L[].b`), and the largest magnitude.
fn curve_numbers(slices: &[serde_json::Value]) -> Vec<f64> {
    slices
        .iter()
        .flat_map(|s| s["L"].as_array().unwrap().iter())
        .flat_map(|l| l["b"].as_array().unwrap().iter())
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// Runs the page's data scripts (not the viewer) in node, when it is
/// installed, and checks every number is finite there too.
fn node_check(page: &Path) {
    let ok = Command::new("node")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        eprintln!("SKIP node check: no node");
        return;
    }
    let script = r#"
const fs = require("fs");
const html = fs.readFileSync(process.argv[1], "utf8");
const blocks = html.split("<script>").slice(1).map(b => b.split("</script>")[0]);
global.window = { addEventListener() {} };
global.XS = []; global.XO = null;
for (const b of blocks) {
  if (b.startsWith("XS.push(") || b.startsWith("XO=")) eval(b);
}
let n = 0, bad = [];
function walk(v) {
  if (typeof v === "number") { n++; if (!Number.isFinite(v)) bad.push(v); }
  else if (Array.isArray(v)) v.forEach(walk);
  else if (v && typeof v === "object") Object.values(v).forEach(walk);
}
walk(XS); walk(XO);
if (bad.length) { console.log("non-finite: " + bad.slice(0, 5).join(",")); process.exit(1); }
console.log("ok " + XS.length + " slices " + n + " numbers");
"#;
    let o = Command::new("node")
        .arg("-e")
        .arg(script)
        .arg(page)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "node: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// `scene` with its slices renumbered 0, 1, 2, …
fn renumber(mut scene: Vec<(SliceRecord, Vec<DVec2>)>) -> Vec<(SliceRecord, Vec<DVec2>)> {
    for (i, (r, _)) in scene.iter_mut().enumerate() {
        r.slice = i as u64;
    }
    scene
}

#[test]
fn html_numbers_are_finite_beyond_single_precision() {
    // slices near the origin, then slices 1e39 and 1e300 away: relative
    // coordinates beyond f32 (3.4e38) that used to print as inf
    for far in [
        DVec3::new(1e39, -2e39, 5.0),
        DVec3::new(0.0, 0.0, 1e300),
        DVec3::new(-4e38, 4e38, 0.0),
    ] {
        let mut scene = plate_scene(2, DVec3::ZERO);
        scene.extend(plate_scene(2, far));
        let scene = renumber(scene);
        let dir = tempfile::tempdir().unwrap();
        let page = write_all(
            OutputFormat::Html,
            dir.path(),
            &OutputOptions::default(),
            &scene,
        );
        assert!(page.ends_with("curves.html"), "{}", page.display());
        let html = std::fs::read_to_string(&page).unwrap();
        assert!(html.ends_with("</html>\n"));
        let (origin, slices) = viewer_data(&html);
        assert_eq!(origin.len(), 3, "{origin:?}");
        assert_eq!(slices.len(), 4);
        let nums = curve_numbers(&slices);
        let max = nums.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        // drawn where they are: the far slices at their distance
        let want = far.abs().max_element();
        assert!(
            max >= want && max < want * 1.01 + 200.0,
            "{far}: largest coordinate {max}"
        );
        // the near slices keep their single-precision form
        let near = slices[0]["L"][0]["b"][0].as_f64().unwrap();
        assert!(near.abs() < 1e3, "{near}");
        node_check(&page);
    }
}

#[test]
fn html_of_a_huge_cloud_run_is_valid() {
    // a tube of radius 4e38: relative coordinates beyond f32's range
    let dir = tempfile::tempdir().unwrap();
    let mut text = String::new();
    for p in waisted_tube(20_000) {
        let q = p * 1e37;
        text.push_str(&format!("{:e} {:e} {:e}\n", q.x, q.y, q.z));
    }
    let input = dir.path().join("huge.xyz");
    std::fs::write(&input, text).unwrap();
    let out = dir.path().join("o");
    let o = xsect()
        .arg("run")
        .arg(&input)
        .arg("-o")
        .arg(&out)
        .args(["--formats", "jsonl,html", "--slices", "3", "-q"])
        .output()
        .unwrap();
    assert!(
        o.status.code().is_some_and(|c| c == 0 || c == 3),
        "{}",
        stderr(&o)
    );
    let html = std::fs::read_to_string(out.join("curves.html")).unwrap();
    assert!(!html.contains("inf,") && !html.contains(",inf") && !html.contains("NaN"));
    let (_, slices) = viewer_data(&html);
    let max = curve_numbers(&slices)
        .iter()
        .fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(max > 3.5e38, "the test should go beyond f32: {max}");
    node_check(&out.join("curves.html"));
}
