//! A hole an occluder hides in some slices is carried over from the slices
//! that measured it (`src/pipeline/carry.rs`), end to end: the project's
//! generator samples the plate with four holes (known ground truth: r = 6
//! at (±30, ±22), z 0..20) with one spherical occluder gap over the
//! (30, 22) hole, and the built `xsect run` slices it along z.
//!
//! The occluder (centre (36, 22, 18), r = 13, on the hole's wall) hides
//! part of that hole's wall above z ≈ 5 and all of it above z ≈ 13: the
//! hole is carried forward, from the slices below. Its mirror image
//! (centre z = 2) hides the wall below z ≈ 15, wholly below z ≈ 7: the hole
//! is carried backward, from the slices above (the writer's look-ahead).

mod gen_common;

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

const HOLES: [(f64, f64); 4] = [(30.0, 22.0), (-30.0, 22.0), (30.0, -22.0), (-30.0, -22.0)];
const R: f64 = 6.0;

fn run(input: &Path, out: &Path, extra: &[&str]) -> Vec<Value> {
    let o = Command::new(env!("CARGO_BIN_EXE_xsect"))
        .arg("run")
        .arg(input)
        .args([
            "--axis",
            "z",
            "--thickness",
            "1",
            "--progress",
            "never",
            "-o",
        ])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read_to_string(out.join("curves.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn mid_z(rec: &Value) -> f64 {
    rec["plane"]["origin"][2].as_f64().unwrap()
}

fn holes(rec: &Value) -> Vec<&Value> {
    rec["loops"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|l| l["hole"].as_bool() == Some(true))
        .collect()
}

/// The true hole a loop is, and its feature points' largest distance from it.
fn nearest_hole(l: &Value) -> ((f64, f64), f64) {
    let fp = l["feature_points"].as_array().unwrap();
    let xy: Vec<(f64, f64)> = fp
        .iter()
        .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect();
    let (cx, cy) = xy.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let (cx, cy) = (cx / xy.len() as f64, cy / xy.len() as f64);
    let h = *HOLES
        .iter()
        .min_by(|a, b| {
            let da = (a.0 - cx).hypot(a.1 - cy);
            let db = (b.0 - cx).hypot(b.1 - cy);
            da.total_cmp(&db)
        })
        .unwrap();
    let dev = xy
        .iter()
        .map(|p| ((p.0 - h.0).hypot(p.1 - h.1) - R).abs())
        .fold(0.0, f64::max);
    (h, dev)
}

/// The generated plate with one occluder gap (`X,Y,Z,R`), in `dir`.
fn plate_with_gap(dir: &Path, gap: &str) -> PathBuf {
    let input = dir.join("plate.las");
    gen_common::cloud(
        &input,
        "plate_holes",
        200_000,
        &["--noise", "0.02", "--gap", gap, "--seed", "5"],
    );
    input
}

/// A slice's holes with the true hole each is: there must be four, each
/// near its true circle (a carried hole is a measured outline; the slices'
/// own loops — gap fills, the last slice under the top face — are looser).
fn holes_on_truth(r: &Value) -> Vec<((f64, f64), &Value)> {
    let z = mid_z(r);
    let hs = holes(r);
    assert_eq!(hs.len(), 4, "slice at z = {z}: {} holes", hs.len());
    hs.into_iter()
        .map(|l| {
            let (h, dev) = nearest_hole(l);
            let bound = if l.get("carried").is_some() { 0.3 } else { 1.0 };
            assert!(
                dev < bound,
                "z = {z}: a hole {dev} off the true circle at {h:?}"
            );
            (h, l)
        })
        .collect()
}

#[test]
fn an_occluded_hole_is_carried_and_flagged() {
    let dir = tempfile::tempdir().unwrap();
    let input = plate_with_gap(dir.path(), "36,22,18,13");

    let recs = run(
        &input,
        &dir.path().join("carry"),
        &["--formats", "jsonl,dxf"],
    );
    let inside: Vec<&Value> = recs
        .iter()
        .filter(|r| mid_z(r) > 0.0 && mid_z(r) < 20.0)
        .collect();
    assert_eq!(inside.len(), 20);
    let mut carried_slices = 0;
    let mut unmeasured = 0;
    for r in &inside {
        let z = mid_z(r);
        let mut seen: Vec<(f64, f64)> = Vec::new();
        for (h, l) in holes_on_truth(r) {
            assert!(
                !seen.contains(&h),
                "z = {z}: two loops for the hole at {h:?}"
            );
            seen.push(h);
            if let Some(c) = l.get("carried") {
                assert_eq!(
                    h,
                    (30.0, 22.0),
                    "z = {z}: only the occluded hole is carried"
                );
                assert!(z > 5.0, "z = {z}: carried below the occluder");
                let from = c["slice"].as_u64().unwrap();
                assert!(from < r["slice"].as_u64().unwrap(), "carried forward");
                let m = c["measured"].as_f64().unwrap();
                assert!((0.0..0.9).contains(&m), "{m}");
                carried_slices += 1;
                if m == 0.0 {
                    unmeasured += 1;
                    // below z ≈ 8 more than half of the wall is measured
                    assert!(z > 8.0, "z = {z}: carried unmeasured where the wall shows");
                }
            }
        }
    }
    // the wall is fully hidden for z in 13..20
    assert!(unmeasured >= 6, "{unmeasured} carried unmeasured holes");
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("carry").join("summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(summary["carried_holes"].as_u64(), Some(carried_slices));
    // the DXF draws the carried holes in their own colour (30, orange)
    let dxf = std::fs::read_to_string(dir.path().join("carry").join("curves.dxf")).unwrap();
    let lines: Vec<&str> = dxf.lines().map(str::trim).collect();
    let colours: Vec<&str> = lines
        .windows(2)
        .filter(|w| w[0] == "62")
        .map(|w| w[1])
        .collect();
    let orange = colours.iter().filter(|c| **c == "30").count() as u64;
    assert_eq!(orange, carried_slices, "{colours:?}");
    // the SVG drawings and the HTML viewer mark them too
    let o = Command::new(env!("CARGO_BIN_EXE_xsect"))
        .arg("export")
        .arg(dir.path().join("carry").join("curves.jsonl"))
        .args(["--format", "svg,html"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut in_svg = 0u64;
    for r in &recs {
        let svg = std::fs::read_to_string(
            dir.path()
                .join("carry")
                .join("svg")
                .join(format!("slice_{:06}.svg", r["slice"].as_u64().unwrap())),
        )
        .unwrap();
        let n = r["loops"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|l| l.get("carried").is_some())
            .count();
        assert_eq!(svg.matches(r#"class="hole carried""#).count(), n);
        assert_eq!(svg.contains("carried hole"), n > 0, "the legend");
        in_svg += n as u64;
    }
    assert_eq!(in_svg, carried_slices);
    let html = std::fs::read_to_string(dir.path().join("carry").join("curves.html")).unwrap();
    assert_eq!(html.matches("c:1,").count() as u64, carried_slices);

    // without the continuation those slices miss the hole
    let plain = run(&input, &dir.path().join("plain"), &["--no-carry-holes"]);
    let missing = plain
        .iter()
        .filter(|r| mid_z(r) > 0.0 && mid_z(r) < 20.0 && holes(r).len() == 3)
        .count();
    assert!(
        missing >= 6,
        "{missing} slices miss a hole without carrying"
    );
    assert!(plain
        .iter()
        .flat_map(|r| r["loops"].as_array().unwrap())
        .all(|l| l.get("carried").is_none()));
}

#[test]
fn a_hole_hidden_in_the_first_slices_is_carried_backward() {
    let dir = tempfile::tempdir().unwrap();
    let input = plate_with_gap(dir.path(), "36,22,2,13");
    let recs = run(&input, &dir.path().join("carry"), &[]);
    let mut unmeasured = 0;
    for r in recs.iter().filter(|r| mid_z(r) > 0.0 && mid_z(r) < 20.0) {
        let z = mid_z(r);
        for (h, l) in holes_on_truth(r) {
            if let Some(c) = l.get("carried") {
                assert_eq!(h, (30.0, 22.0));
                assert!(z < 15.0, "z = {z}: carried above the occluder");
                let from = c["slice"].as_u64().unwrap();
                assert!(from > r["slice"].as_u64().unwrap(), "carried backward");
                if c["measured"].as_f64() == Some(0.0) {
                    unmeasured += 1;
                }
            }
        }
    }
    assert!(unmeasured >= 6, "{unmeasured} carried unmeasured holes");
}
