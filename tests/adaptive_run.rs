//! `--adaptive` end to end with the real geometry: a stepped cylinder whose
//! step lies inside a uniform slab. The adaptive tiling cuts at the step, so
//! the section below it comes out as one clean circle, and merges the
//! identical slabs below into one.

use glam::DVec3;
use xsect::progress::Progress;
use xsect::run::GeometryProcessor;
use xsect::run::Job;
use xsect::slicing::{Axis, AxisRange};
use xsect::source::cache::write_raw_points;

/// r = 20 for z < 6, r = 10 above, with the annular face at z = 6.
fn stepped(n: usize) -> Vec<DVec3> {
    let mut s = 0x1234_5678u64;
    let mut u = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s % 1_000_000) as f64 / 1_000_000.0
    };
    (0..n)
        .map(|_| {
            let a = u() * std::f64::consts::TAU;
            let k = u();
            let (r, z) = if k < 0.45 {
                (20.0, u() * 6.0)
            } else if k < 0.8 {
                (10.0, 6.0 + u() * 6.0)
            } else {
                ((100.0 + u() * 300.0f64).sqrt(), 6.0) // uniform on the annulus
            };
            DVec3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

fn radii(rec: &serde_json::Value) -> Vec<f64> {
    rec["loops"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| {
            let f = l["feature_points"].as_array().unwrap();
            f.iter()
                .map(|p| p[0].as_f64().unwrap().hypot(p[1].as_f64().unwrap()))
                .sum::<f64>()
                / f.len() as f64
        })
        .collect()
}

#[test]
fn adaptive_cuts_at_a_step_inside_a_slab() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("stepped.pts");
    write_raw_points(&input, &stepped(12_000)).unwrap();
    let run = |adaptive: bool, out: &str| {
        let mut j = Job::new(&input, &dir.path().join(out), Axis::Z, Some(4.0));
        j.slicing.range = Some(AxisRange { lo: 0.0, hi: 12.0 });
        j.slicing.adaptive = adaptive;
        j.threads = 2;
        j.run(&GeometryProcessor::default(), &Progress::hidden())
            .unwrap();
        std::fs::read_to_string(dir.path().join(out).join("curves.jsonl"))
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
            .collect::<Vec<_>>()
    };
    let plain = run(false, "plain");
    let adapt = run(true, "adaptive");
    let ranges = |v: &[serde_json::Value]| -> Vec<[f64; 2]> {
        v.iter()
            .map(|r| {
                [
                    r["range"][0].as_f64().unwrap(),
                    r["range"][1].as_f64().unwrap(),
                ]
            })
            .collect()
    };
    assert_eq!(ranges(&plain), vec![[0.0, 4.0], [4.0, 8.0], [8.0, 12.0]]);
    // split at the step (6), [0,4) and [4,6) merged (same circle)
    assert_eq!(ranges(&adapt), vec![[0.0, 6.0], [6.0, 8.0], [8.0, 12.0]]);
    // the whole r = 20 stretch is one clean circle; the plain tiling has no
    // slab that holds the r = 20 section between 4 and 6 on its own
    let r0 = radii(&adapt[0]);
    assert_eq!(r0.len(), 1, "{r0:?}");
    assert!((r0[0] - 20.0).abs() < 0.5, "{r0:?}");
    let r2 = radii(&adapt[2]);
    assert_eq!(r2.len(), 1);
    assert!((r2[0] - 10.0).abs() < 0.5, "{r2:?}");
    let total =
        |v: &[serde_json::Value]| v.iter().map(|r| r["points"].as_u64().unwrap()).sum::<u64>();
    assert_eq!(total(&plain), total(&adapt));
}
