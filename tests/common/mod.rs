//! Shared fixtures of the output tests: generated scenes with known geometry,
//! xsect's own evaluation of every loop, and running the Python checkers.
#![allow(dead_code)]

use std::f64::consts::TAU;
use std::path::Path;
use std::process::Command;

use glam::{DVec2, DVec3};
use serde_json::{json, Value};
use xsect::geometry::spline::{interpolate_closed, BSpline2, Parametrization};
use xsect::geometry::{Loop2, SliceOutline};
use xsect::record::SliceRecord;
use xsect::slicing::SliceFrame;

/// Parameters per curve at which readers are compared with xsect.
pub const N_PARAMS: usize = 1000;

fn circle(c: DVec2, r: f64, n: usize, cw: bool) -> Vec<DVec2> {
    (0..n)
        .map(|i| {
            let a = TAU * i as f64 / n as f64;
            let a = if cw { -a } else { a };
            c + DVec2::new(a.cos(), a.sin()) * r
        })
        .collect()
}

fn loop2(points: Vec<DVec2>, corners: &[bool], hole: bool) -> Loop2 {
    let spline = interpolate_closed(&points, corners, Parametrization::Centripetal)
        .expect("test loop interpolates");
    Loop2 {
        closed: true,
        hole,
        points: points.len() * 10,
        feature_points: points,
        spline,
        gaps: Vec::new(),
    }
}

/// The z-slices of a 100 × 80 × 20 plate with four holes (r = 6, growing a
/// little with height so every slice differs), offset to `origin`:
/// the outer rectangle has corners (exact straight edges, multiplicity-3
/// knots), the holes are periodic C² splines with unclamped knot vectors.
/// Returns the records and a preview-point set per slice.
pub fn plate_scene(slices: usize, origin: DVec3) -> Vec<(SliceRecord, Vec<DVec2>)> {
    let thickness = 20.0 / slices as f64;
    (0..slices)
        .map(|i| {
            let t = origin.z + (i as f64 + 0.5) * thickness;
            let mut frame = SliceFrame::new(DVec3::Z, t);
            frame.origin = DVec3::new(origin.x, origin.y, t);
            let r = 6.0 + 0.05 * i as f64;
            let rect = vec![
                DVec2::new(0.0, 0.0),
                DVec2::new(50.0, 0.0),
                DVec2::new(100.0, 0.0),
                DVec2::new(100.0, 80.0),
                DVec2::new(0.0, 80.0),
            ];
            let corners = [true, false, true, true, true];
            let mut loops = vec![loop2(rect, &corners, false)];
            for c in [(20.0, 20.0), (80.0, 20.0), (80.0, 60.0), (20.0, 60.0)] {
                loops.push(loop2(circle(DVec2::from(c), r, 24, true), &[], true));
            }
            let outline = SliceOutline {
                loops,
                outlier_points: 0,
                epsilon: 0.5,
                notes: Vec::new(),
            };
            let rec = SliceRecord::from_outline(
                i as u64,
                &frame,
                [t - thickness / 2.0, t + thickness / 2.0],
                5000,
                &outline,
            );
            // preview points: on the outline
            let mut pts = Vec::new();
            for k in 0..400 {
                let s = k as f64 / 400.0 * 360.0;
                pts.push(if s < 100.0 {
                    DVec2::new(s, 0.0)
                } else if s < 180.0 {
                    DVec2::new(100.0, s - 100.0)
                } else if s < 280.0 {
                    DVec2::new(280.0 - s, 80.0)
                } else {
                    DVec2::new(0.0, 360.0 - s)
                });
            }
            for c in [(20.0, 20.0), (80.0, 20.0), (80.0, 60.0), (20.0, 60.0)] {
                pts.extend(circle(DVec2::from(c), r, 60, false));
            }
            (rec, pts)
        })
        .collect()
}

/// Slices of a smooth squashed blob along an oblique axis: periodic
/// splines with non-uniform (centripetal) knots in tilted planes.
pub fn oblique_scene(slices: usize) -> Vec<(SliceRecord, Vec<DVec2>)> {
    let n = DVec3::new(0.3, -0.2, 1.0).normalize();
    (0..slices)
        .map(|i| {
            let t = 5.0 + 3.0 * i as f64;
            let frame = SliceFrame::new(n, t);
            let pts: Vec<DVec2> = (0..37)
                .map(|k| {
                    let a = TAU * (k as f64 + 0.3 * (k as f64 * 1.7).sin()) / 37.0;
                    let r = 30.0 + 6.0 * (3.0 * a).sin() + i as f64;
                    DVec2::new(a.cos() * r * 1.4, a.sin() * r)
                })
                .collect();
            let outline = SliceOutline {
                loops: vec![loop2(pts.clone(), &[], false)],
                outlier_points: 0,
                epsilon: 0.5,
                notes: Vec::new(),
            };
            let rec =
                SliceRecord::from_outline(i as u64 + 7, &frame, [t - 1.5, t + 1.5], 3000, &outline);
            (rec, pts)
        })
        .collect()
}

/// xsect's own evaluation of every loop: the record's world control points
/// taken back to the slice plane, [`BSpline2::eval`] at `N_PARAMS` parameters
/// spanning the domain (ends included), lifted to world coordinates.
pub fn expected(records: &[SliceRecord]) -> Value {
    let mut curves = Vec::new();
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for r in records {
        let frame = r.plane.frame();
        for (li, l) in r.loops.iter().enumerate() {
            let s = BSpline2 {
                degree: l.degree,
                knots: l.knots.clone(),
                control_points: l
                    .control_points
                    .iter()
                    .map(|p| frame.project(DVec3::from_array(*p)))
                    .collect(),
            };
            let (a, b) = s.domain();
            let params: Vec<f64> = (0..N_PARAMS)
                .map(|i| a + (b - a) * i as f64 / (N_PARAMS - 1) as f64)
                .collect();
            let points: Vec<[f64; 3]> = params
                .iter()
                .map(|&t| {
                    let p = frame.lift(s.eval(t));
                    lo = lo.min(p);
                    hi = hi.max(p);
                    p.to_array()
                })
                .collect();
            curves.push(json!({
                "slice": r.slice, "loop": li, "hole": l.hole,
                "domain": [a, b], "params": params, "points": points,
            }));
        }
    }
    json!({ "model_size": hi.distance(lo), "curves": curves })
}

/// The Python interpreter of the checks (`$XSECT_PYTHON`, default `python3`).
pub fn python() -> String {
    std::env::var("XSECT_PYTHON").unwrap_or_else(|_| "python3".to_string())
}

/// Ok when `python` imports every module; Err(message) to print when skipping.
pub fn python_has(modules: &[&str]) -> Result<(), String> {
    let py = python();
    let code = format!("import {}", modules.join(", "));
    match Command::new(&py).args(["-c", &code]).output() {
        Err(e) => Err(format!("cannot run {py}: {e}")),
        Ok(o) if !o.status.success() => Err(format!(
            "{py} cannot import {}: {}",
            modules.join(", "),
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
        )),
        Ok(_) => Ok(()),
    }
}

/// Runs `tests/py/check_cad.py FORMAT FILE EXPECTED` and returns its JSON report.
pub fn check_cad(format: &str, file: &Path, expected: &Value, dir: &Path) -> Value {
    let exp = dir.join(format!("expected_{format}.json"));
    std::fs::write(&exp, expected.to_string()).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/check_cad.py");
    let out = Command::new(python())
        .arg(&script)
        .arg(format)
        .arg(file)
        .arg(&exp)
        .output()
        .expect("run python");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "check_cad.py {format} failed:\n{stdout}\n{stderr}"
    );
    let last = stdout.lines().last().unwrap_or("");
    serde_json::from_str(last).unwrap_or_else(|e| panic!("bad report {e}: {stdout}\n{stderr}"))
}

/// Writes every record through a fresh writer of `format` into `dir`.
pub fn write_all(
    format: xsect::output::OutputFormat,
    dir: &Path,
    options: &xsect::output::OutputOptions,
    scene: &[(SliceRecord, Vec<DVec2>)],
) -> std::path::PathBuf {
    let mut sink = xsect::output::create(format, dir, options, None).unwrap();
    for (r, p) in scene {
        sink.write_slice(r, p).unwrap();
        sink.checkpoint().unwrap();
    }
    sink.finish().unwrap();
    sink.path().to_path_buf()
}

/// Slices of a cloud sampled by `xsect-gen` from one of its shapes, run
/// through xsect's own extraction (`extract_outline_slab`): real curves,
/// with whatever knots and corners the geometry produces.
pub fn extracted_scene(
    shape: &str,
    ats: &[f64],
    thickness: f64,
    dir: &Path,
) -> Vec<(SliceRecord, Vec<DVec2>)> {
    let las = dir.join(format!("{shape}.las"));
    let st = Command::new(env!("CARGO_BIN_EXE_xsect-gen"))
        .args([
            "cloud", "--shape", shape, "--points", "300000", "--noise", "0.02", "-q", "-o",
        ])
        .arg(&las)
        .status()
        .unwrap();
    assert!(st.success());
    let src = xsect::source::open(&las).unwrap();
    let mut slabs: Vec<(Vec<DVec2>, Vec<f64>)> = vec![(Vec::new(), Vec::new()); ats.len()];
    let frames: Vec<SliceFrame> = ats.iter().map(|&t| SliceFrame::new(DVec3::Z, t)).collect();
    src.read(1 << 16, &mut |chunk| {
        for p in chunk {
            for (i, &t) in ats.iter().enumerate() {
                if p.z >= t - thickness / 2.0 && p.z < t + thickness / 2.0 {
                    slabs[i].0.push(frames[i].project(*p));
                    slabs[i].1.push(p.z - t);
                }
            }
        }
        Ok(())
    })
    .unwrap();
    slabs
        .into_iter()
        .enumerate()
        .map(|(i, (pts, hs))| {
            let outline = xsect::geometry::extract_outline_slab(&pts, &hs, &Default::default());
            let t = ats[i];
            let rec = SliceRecord::from_outline(
                i as u64,
                &frames[i],
                [t - thickness / 2.0, t + thickness / 2.0],
                pts.len() as u64,
                &outline,
            );
            let shown = pts
                .iter()
                .step_by(pts.len().div_ceil(2000).max(1))
                .copied()
                .collect();
            (rec, shown)
        })
        .collect()
}

/// A tube (r = 40) with a narrower waist (r = 30 for z in 40..60), 100
/// high, in shuffled order: the cloud of the kill and signal tests, large
/// enough at a few 100k points that a run spans many checkpoints.
pub fn waisted_tube(n: usize) -> Vec<DVec3> {
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    (0..n)
        .map(|_| {
            let a = (next() % 1_000_000) as f64 / 1_000_000.0 * TAU;
            let z = (next() % 1_000_000) as f64 / 10_000.0; // 0..100
            let r = if z > 40.0 && z < 60.0 { 30.0 } else { 40.0 };
            DVec3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// Every file under `dir` with its bytes, leaving out the entries (files or
/// whole directories) for which `skip(path)` holds: what a test compares
/// before and after a command that must not touch a directory.
pub fn snapshot(
    dir: &Path,
    skip: impl Fn(&Path) -> bool,
) -> std::collections::BTreeMap<std::path::PathBuf, Vec<u8>> {
    let mut m = std::collections::BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if skip(&p) {
                continue;
            }
            if p.is_dir() {
                stack.push(p);
            } else {
                m.insert(p.clone(), std::fs::read(&p).unwrap());
            }
        }
    }
    m
}

/// A LAS (or LAZ) file in memory: `n` points of a spiral, in version
/// `version` and point format `pf` (GPS time and colour where the format has them).
pub fn las_bytes(version: (u8, u8), pf: u8, compressed: bool, n: usize) -> Vec<u8> {
    let mut b = las::Builder::from(version);
    b.point_format = las::point::Format::new(pf).unwrap();
    b.point_format.is_compressed = compressed;
    let header = b.into_header().unwrap();
    let mut w = las::Writer::new(std::io::Cursor::new(Vec::new()), header).unwrap();
    {
        for i in 0..n {
            let t = i as f64 * 0.37;
            let mut p = las::Point {
                x: t.cos() * 10.0,
                y: t.sin() * 10.0,
                z: i as f64 * 0.01,
                ..Default::default()
            };
            let f = las::point::Format::new(pf).unwrap();
            if f.has_gps_time {
                p.gps_time = Some(i as f64);
            }
            if f.has_color {
                p.color = Some(las::Color::new(i as u16, 7, 9));
            }
            w.write_point(p).unwrap();
        }
    }
    w.into_inner().unwrap().into_inner()
}

/// The error message of `r`, which must be an error containing every one
/// of `needles` and a hint.
pub fn expect_err<T>(r: Result<T, String>, needles: &[&str]) -> String {
    let msg = match r {
        Ok(_) => panic!("expected an error containing {needles:?}, got a successful read"),
        Err(m) => m,
    };
    for n in needles {
        assert!(msg.contains(n), "error lacks `{n}`: {msg}");
    }
    assert!(msg.contains("hint:"), "error has no hint: {msg}");
    msg
}

/// The records of `out/curves.jsonl`, as JSON values.
pub fn records(out: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(out.join("curves.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}
