//! Independent check of `BSpline2::eval` against `scipy.interpolate.BSpline`.
//!
//! Writes a few interpolated loops (smooth, cornered, far from the origin) as
//! JSON, evaluates them with scipy on `[t_k, t_{m-k-1}]` at 1000 parameters
//! (the way `../shared/eval/contract.py` and the scorer read a curve) and
//! compares with our de Boor evaluation within `1e-9 ×` the loop's size.
//! When `../shared/eval/contract.py` is present it also validates each loop
//! as a `curves.jsonl` record (no `E-*`, `W-MULT` or `W-SELFX`).
//! Needs `$XSECT_PYTHON` (default `python3`) with numpy and scipy; skips with
//! a printed message otherwise.

use std::f64::consts::{PI, TAU};
use std::path::Path;
use std::process::Command;

use glam::DVec2;
use serde_json::{json, Value};
use xsect::geometry::spline::{interpolate_closed, BSpline2, Parametrization};

const N_PARAMS: usize = 1000;

const SCRIPT: &str = r#"
import json, os, sys
import numpy as np
from scipy.interpolate import BSpline
cases = json.load(open(sys.argv[1]))
contract_dir = sys.argv[3]
contract = None
if os.path.isfile(os.path.join(contract_dir, "contract.py")):
    sys.path.insert(0, contract_dir)
    import contract
out = []
for c in cases:
    t = np.asarray(c["knots"], dtype=float)
    P = np.asarray(c["control_points"], dtype=float)
    k = int(c["degree"])
    a, b = t[k], t[len(t) - k - 1]
    u = np.asarray(c["params"], dtype=float)
    assert u[0] == a and u[-1] == b
    spl = BSpline(t, P, k, extrapolate=False)
    codes = None
    if contract is not None:
        # The loop as a curves.jsonl record in the z = 0 plane.
        rec = {"slice": 0,
               "plane": {"origin": [0, 0, 0], "normal": [0, 0, 1], "u": [1, 0, 0], "v": [0, 1, 0]},
               "range": [-0.5, 0.5], "points": 100,
               "loops": [{"closed": True, "hole": False, "degree": k, "knots": t.tolist(),
                          "control_points": [[x, y, 0.0] for x, y in P.tolist()],
                          "feature_points": [[x, y, 0.0] for x, y in c["feature_points"]]}]}
        viol = []
        pr = contract.check_record(json.loads(json.dumps(rec)), 1, viol)
        try:
            import shapely  # noqa: F401
            ring = spl(np.linspace(a, b, 2001))[:-1]
            contract.check_slice_geometry(pr, [ring], viol)
        except ImportError:
            pass
        codes = [v.code + " " + v.message for v in viol]
    out.append({"values": spl(u).tolist(), "contract": codes})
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

fn cases() -> Vec<(&'static str, Vec<DVec2>, BSpline2)> {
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
            circle.clone(),
            ok(interpolate_closed(&circle, &[], c)),
        ),
        (
            "circle chord",
            circle.clone(),
            ok(interpolate_closed(&circle, &[], l)),
        ),
        (
            "uneven star smooth",
            uneven_star.clone(),
            ok(interpolate_closed(&uneven_star, &[], c)),
        ),
        (
            "uneven star with corners",
            uneven_star.clone(),
            ok(interpolate_closed(&uneven_star, &star_corners, l)),
        ),
        (
            "rectangle",
            rect.clone(),
            ok(interpolate_closed(&rect, &[true; 4], c)),
        ),
        (
            "d shape",
            d_shape.clone(),
            ok(interpolate_closed(&d_shape, &d_corners, c)),
        ),
        (
            "far from origin",
            far.clone(),
            ok(interpolate_closed(&far, &[], c)),
        ),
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

/// What the script returns per case: scipy's values and contract.py's findings
/// (`None` when `../shared/eval/contract.py` is absent).
#[derive(serde::Deserialize)]
struct Checked {
    values: Vec<[f64; 2]>,
    contract: Option<Vec<String>>,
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
        .map(|(_, feature, s)| {
            json!({
                "feature_points": feature.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>(),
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
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/eval"))
        .output()
        .expect("run python");
    assert!(
        run.status.success(),
        "scipy evaluation failed: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(&output).expect("read scipy output");
    let theirs: Vec<Checked> = serde_json::from_str(&text).expect("parse scipy output");
    assert_eq!(theirs.len(), cases.len());
    let mut contract_checked = false;
    for ((name, _, s), checked) in cases.iter().zip(&theirs) {
        let pts = &checked.values;
        if let Some(codes) = &checked.contract {
            contract_checked = true;
            // No contract error, no knot multiplicity above the degree, no self-crossing.
            let bad: Vec<&String> = codes
                .iter()
                .filter(|c| {
                    c.starts_with("E-") || c.starts_with("W-MULT") || c.starts_with("W-SELFX")
                })
                .collect();
            assert!(bad.is_empty(), "{name}: contract.py reports {bad:?}");
        }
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
    if contract_checked {
        println!("contract.py: no E-*, W-MULT or W-SELFX on any case");
    } else {
        println!("contract.py not found beside the repo (../shared/eval): contract not checked");
    }
}
