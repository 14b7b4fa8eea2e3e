//! Every readable real file gives the same point count, bounds and coordinate
//! checksum as an independent reader (laspy + lazrs, plyfile, numpy), as
//! recorded in fixtures/expected_sources.json by tools/expected_sources.py;
//! files the reference marks as bad get a clear error from xsect.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use glam::DVec3;
use serde_json::Value;
use xsect::source::{self, PointSource};

fn data_dir() -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!(
            "SKIP: {} is absent (clone the shared data beside the repo)",
            d.display()
        );
        None
    }
}

/// n and sums [x, y, z, xy, yz, zx] of a chunk stream.
#[derive(Default, Clone)]
struct Check {
    n: u64,
    sums: [f64; 6],
    max_abs: f64,
}

impl Check {
    fn add(&mut self, c: &[DVec3]) {
        for p in c {
            self.n += 1;
            let t = [p.x, p.y, p.z, p.x * p.y, p.y * p.z, p.z * p.x];
            for (s, v) in self.sums.iter_mut().zip(t) {
                *s += v;
            }
            self.max_abs = self.max_abs.max(p.abs().max_element());
        }
    }

    /// The scale a checksum's rounding error is measured against.
    fn scale(&self, i: usize) -> f64 {
        let n = self.n.max(1) as f64;
        if i < 3 {
            n * self.max_abs
        } else {
            n * self.max_abs * self.max_abs
        }
    }
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= 1e-9 * scale + 1e-12
}

fn check_points(src: &dyn PointSource, e: &Value, rel: &str) {
    let count = e["count"].as_u64().unwrap();
    let nonfinite = e["nonfinite"].as_u64().unwrap();
    let mut c = Check::default();
    let stats = src
        .read(4096, &mut |chunk: &[DVec3]| {
            c.add(chunk);
            Ok(())
        })
        .unwrap_or_else(|err| panic!("{rel}: expected points, got error: {err}"));
    assert_eq!(stats.points, count - nonfinite, "{rel}: finite point count");
    assert_eq!(
        stats.skipped_nonfinite, nonfinite,
        "{rel}: non-finite count"
    );
    assert_eq!(c.n, stats.points, "{rel}: points handed to the sink");
    let want: Vec<f64> = e["sums"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    for (i, &w) in want.iter().enumerate() {
        assert!(
            close(c.sums[i], w, c.scale(i)),
            "{rel}: checksum {i}: xsect {} vs reference {}",
            c.sums[i],
            w
        );
    }
    match (&e["bounds"], stats.bounds) {
        (Value::Null, None) => {}
        (b, Some(got)) if !b.is_null() => {
            for k in 0..3 {
                let (wmin, wmax) = (b["min"][k].as_f64().unwrap(), b["max"][k].as_f64().unwrap());
                assert!(
                    close(got.min[k], wmin, c.max_abs) && close(got.max[k], wmax, c.max_abs),
                    "{rel}: bounds axis {k}: {got:?} vs {b}"
                );
            }
        }
        (b, got) => panic!("{rel}: bounds {got:?} vs reference {b}"),
    }
    // The parallel read sees the same points.
    let pc = Mutex::new(Check::default());
    let pstats = src
        .read_parallel(1000, 4, &|chunk: &[DVec3]| {
            pc.lock().unwrap().add(chunk);
            Ok(())
        })
        .unwrap();
    let pc = pc.into_inner().unwrap();
    assert_eq!(pstats.points, stats.points, "{rel}: parallel count");
    assert_eq!(
        pc.n, stats.points,
        "{rel}: parallel points handed to the sink"
    );
    for (i, &w) in want.iter().enumerate() {
        assert!(
            close(pc.sums[i], w, c.scale(i)),
            "{rel}: parallel checksum {i}"
        );
    }
}

#[test]
fn readers_match_independent_reference() {
    let Some(data) = data_dir() else { return };
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/expected_sources.json");
    let j: Value = serde_json::from_str(&std::fs::read_to_string(&fixture).unwrap()).unwrap();
    let files = j["files"].as_array().unwrap();
    assert!(files.len() > 100, "fixture lists {} files", files.len());
    let (mut ok, mut refused) = (0, 0);
    for e in files {
        let rel = e["path"].as_str().unwrap();
        let path = data.join(rel);
        let opened = source::open(&path);
        match e["expect"].as_str().unwrap() {
            "points" => {
                let src = opened
                    .unwrap_or_else(|err| panic!("{rel}: expected points, open failed: {err}"));
                check_points(src.as_ref(), e, rel);
                ok += 1;
            }
            "error" => {
                let err = match opened {
                    Err(err) => err,
                    Ok(src) => match src.read(4096, &mut |_c: &[DVec3]| Ok(())) {
                        Err(err) => err,
                        Ok(s) => panic!(
                            "{rel}: expected an error ({}), read {} points",
                            e["why"], s.points
                        ),
                    },
                };
                let msg = err.to_string();
                let name = rel.rsplit('/').next().unwrap();
                assert!(msg.contains(name), "{rel}: error must name the file: {msg}");
                assert!(
                    msg.contains("hint:"),
                    "{rel}: error must say what to do: {msg}"
                );
                if rel.ends_with(".pcd") {
                    assert!(
                        msg.contains("unsupported format: PCD") && msg.contains("convert"),
                        "{rel}: {msg}"
                    );
                }
                refused += 1;
            }
            other => panic!("{rel}: unknown expectation {other}"),
        }
    }
    eprintln!("{ok} files matched the reference, {refused} refused as expected");
}
