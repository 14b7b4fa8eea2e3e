//! Independent check of `BSpline2::eval` against `scipy.interpolate.BSpline`.
//!
//! Writes a few interpolated loops (smooth, cornered, far from the origin) as
//! JSON, evaluates them with scipy on `[t_k, t_{m-k-1}]` at 1000 parameters
//! (the way `../shared/eval/contract.py` and the scorer read a curve) and
//! compares with our de Boor evaluation within `1e-9 ×` the loop's size.
//! Needs `$XSECT_PYTHON` (default `python3`) with numpy and scipy; skips with
//! a printed message otherwise.

use std::f64::consts::{PI, TAU};
use std::process::Command;

use glam::DVec2;
use serde_json::{json, Value};
use xsect::geometry::spline::{interpolate_closed, BSpline2, Parametrization};

const N_PARAMS: usize = 1000;

const SCRIPT: &str = r#"
import json, sys
import numpy as np
from scipy.interpolate import BSpline
cases = json.load(open(sys.argv[1]))
out = []
for c in cases:
    t = np.asarray(c["knots"], dtype=float)
    P = np.asarray(c["control_points"], dtype=float)
    k = int(c["degree"])
    a, b = t[k], t[len(t) - k - 1]
    u = np.asarray(c["params"], dtype=float)
    assert u[0] == a and u[-1] == b
    spl = BSpline(t, P, k, extrapolate=False)
    out.append(spl(u).tolist())
json.dump(out, open(sys.argv[2], "w"))
"#;

fn python() -> String {
    std::env::var("XSECT_PYTHON").unwrap_or_else(|_| "python3".to_string())
}

fn scipy_available(py: &str) -> Result<(), String> {
    match Command::new(py)
        .args(["-c", "import numpy, scipy.interpolate"])
        .output()
    {
        Err(e) => Err(format!("cannot run {py}: {e}")),
        Ok(o) if !o.status.success() => Err(format!(
            "{py} lacks numpy/scipy: {}",
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
                .trim()
        )),
        Ok(_) => Ok(()),
    }
}

fn cases() -> Vec<(&'static str, BSpline2)> {
    let circle: Vec<DVec2> = (0..24)
        .map(|i| DVec2::from_angle(TAU * i as f64 / 24.0) * 5.0)
        .collect();
    let uneven_star: Vec<DVec2> = (0..37)
        .map(|i| {
            let a = TAU * ((i as f64) + 0.45 * (2.3 * i as f64).sin()) / 37.0;
            DVec2::from_angle(a) * (1.0 + 0.5 * (5.0 * a).cos())
        })
        .collect();
    let star_corners: Vec<bool> = (0..37).map(|i| i % 5 == 0).collect();
    let rect = vec![
        DVec2::new(-3.0, -1.0),
        DVec2::new(3.0, -1.0),
        DVec2::new(3.0, 1.0),
        DVec2::new(-3.0, 1.0),
    ];
    let mut d_shape: Vec<DVec2> = (0..=16)
        .map(|i| DVec2::from_angle(PI * i as f64 / 16.0) * 2.0)
        .collect();
    d_shape.push(DVec2::new(0.0, 0.0)); // a point along the straight diameter
    let d_corners: Vec<bool> = (0..d_shape.len()).map(|i| i == 0 || i == 16).collect();
    let far: Vec<DVec2> = circle
        .iter()
        .map(|&p| p + DVec2::new(652_000.0, 4_210_000.0))
        .collect();
    let c = Parametrization::Centripetal;
    let l = Parametrization::ChordLength;
    let ok = |r: Result<BSpline2, _>| r.expect("test loop interpolates");
    vec![
        (
            "circle centripetal",
            ok(interpolate_closed(&circle, &[], c)),
        ),
        ("circle chord", ok(interpolate_closed(&circle, &[], l))),
        (
            "uneven star smooth",
            ok(interpolate_closed(&uneven_star, &[], c)),
        ),
        (
            "uneven star with corners",
            ok(interpolate_closed(&uneven_star, &star_corners, l)),
        ),
        ("rectangle", ok(interpolate_closed(&rect, &[true; 4], c))),
        ("d shape", ok(interpolate_closed(&d_shape, &d_corners, c))),
        ("far from origin", ok(interpolate_closed(&far, &[], c))),
    ]
}

fn params(s: &BSpline2) -> Vec<f64> {
    let (a, b) = s.domain();
    (0..N_PARAMS)
        .map(|i| {
            if i == N_PARAMS - 1 {
                b
            } else {
                a + (b - a) * i as f64 / (N_PARAMS - 1) as f64
            }
        })
        .collect()
}

#[test]
fn eval_agrees_with_scipy_bspline() {
    let py = python();
    if let Err(why) = scipy_available(&py) {
        println!("SKIP spline_scipy: {why}; set XSECT_PYTHON to a python with numpy and scipy");
        return;
    }
    let cases = cases();
    let payload: Vec<Value> = cases
        .iter()
        .map(|(_, s)| {
            json!({
                "degree": s.degree,
                "knots": s.knots,
                "control_points": s.control_points.iter().map(|c| [c.x, c.y]).collect::<Vec<_>>(),
                "params": params(s),
            })
        })
        .collect();
    let dir = tempfile::tempdir().expect("temp dir");
    let input = dir.path().join("splines.json");
    let output = dir.path().join("scipy.json");
    std::fs::write(&input, serde_json::to_string(&payload).expect("json")).expect("write");
    let run = Command::new(&py)
        .arg("-c")
        .arg(SCRIPT)
        .arg(&input)
        .arg(&output)
        .output()
        .expect("run python");
    assert!(
        run.status.success(),
        "scipy evaluation failed: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(&output).expect("read scipy output");
    let theirs: Vec<Vec<[f64; 2]>> = serde_json::from_str(&text).expect("parse scipy output");
    assert_eq!(theirs.len(), cases.len());
    for ((name, s), pts) in cases.iter().zip(&theirs) {
        let (lo, hi) = s
            .control_points
            .iter()
            .fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(lo, hi), &p| {
                (lo.min(p), hi.max(p))
            });
        let size = (hi - lo).length();
        let ts = params(s);
        assert_eq!(pts.len(), ts.len(), "{name}");
        let mut worst: f64 = 0.0;
        for (t, p) in ts.iter().zip(pts) {
            let theirs = DVec2::new(p[0], p[1]);
            assert!(theirs.is_finite(), "{name}: scipy gave {theirs} at t = {t}");
            worst = worst.max(s.eval(*t).distance(theirs));
        }
        println!(
            "{name:26} max |ours - scipy| = {worst:.3e}  ({:.3e} x size)",
            worst / size
        );
        assert!(
            worst <= 1e-9 * size,
            "{name}: ours and scipy differ by {worst:e} (size {size})"
        );
        // Closure as the contract checks it (E-GAP), from scipy's own values.
        let first = DVec2::new(pts[0][0], pts[0][1]);
        let last = DVec2::new(pts[N_PARAMS - 1][0], pts[N_PARAMS - 1][1]);
        assert!(
            first.distance(last) <= 1e-12 * size.max(1.0) + 1e-9,
            "{name}: scipy sees a gap of {}",
            first.distance(last)
        );
    }
}
