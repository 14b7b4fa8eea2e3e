//! Independent checks of the spline module against scipy.
//!
//! Writes a few interpolated loops (smooth, cornered, far from the origin) as
//! JSON and runs `$XSECT_PYTHON` (default `python3`) on them:
//! * **evaluation**: `scipy.interpolate.BSpline` on `[t_k, t_{m-k-1}]` at 1000
//!   parameters (the way `../shared/eval/contract.py` and the scorer read a
//!   curve) must match our de Boor evaluation within `1e-9 ×` the loop's size;
//! * **construction**: scipy's own interpolant through the same points at the
//!   same parameters (`make_interp_spline`, periodic for smooth loops; per
//!   corner-to-corner piece with Bessel end derivatives, written in Lagrange
//!   form there, for cornered ones) must trace the same curve, within the
//!   same tolerance;
//! * **contract**: when `../shared/eval/contract.py` is present, each loop as a
//!   `curves.jsonl` record gets no `E-*`, `W-MULT` or `W-SELFX`.
//!
//! Needs numpy and scipy (shapely for the self-crossing check); skips with a
//! printed message when they are missing.

use std::f64::consts::{PI, TAU};
use std::path::Path;
use std::process::Command;

use glam::DVec2;
use serde_json::{json, Value};
use xsect::geometry::spline::{
    interpolate_closed_with_params, ClosedInterpolation, Parametrization,
};

const N_PARAMS: usize = 1000;

const SCRIPT: &str = r#"
import json, os, sys
import numpy as np
from scipy.interpolate import BSpline, make_interp_spline

cases = json.load(open(sys.argv[1]))
contract_dir = sys.argv[3]
contract = None
if os.path.isfile(os.path.join(contract_dir, "contract.py")):
    sys.path.insert(0, contract_dir)
    import contract


def parabola_slope(xs, ys, x):
    """Derivative at x of the parabola through 3 points (Lagrange form)."""
    x0, x1, x2 = xs
    l0 = ((x - x1) + (x - x2)) / ((x0 - x1) * (x0 - x2))
    l1 = ((x - x0) + (x - x2)) / ((x1 - x0) * (x1 - x2))
    l2 = ((x - x0) + (x - x1)) / ((x2 - x0) * (x2 - x1))
    return l0 * ys[0] + l1 * ys[1] + l2 * ys[2]


def reference(c, ts):
    """scipy's interpolant through the same points at the same parameters."""
    P = np.asarray(c["points"], dtype=float)
    u = np.asarray(c["point_params"], dtype=float)
    corner = np.asarray(c["corners"], dtype=bool) if c["corners"] else np.zeros(len(P), bool)
    L = float(c["period"])
    order = np.argsort(u, kind="stable")
    P, u, corner = P[order], u[order], corner[order]
    if not corner.any():
        x = np.r_[u, L]
        y = np.vstack([P, P[:1]])
        return make_interp_spline(x, y, k=3, bc_type="periodic")(ts)
    assert u[0] == 0.0 and corner[0]
    idx = list(np.flatnonzero(corner)) + [len(u)]
    out = np.full((len(ts), 2), np.nan)
    for a, b in zip(idx[:-1], idx[1:]):
        xs = np.r_[u[a:b], L if b == len(u) else u[b]]
        ys = np.vstack([P[a:b], P[b % len(u)]])
        mask = (ts >= xs[0]) & (ts <= xs[-1])
        if len(xs) == 2:
            s = (ts[mask] - xs[0]) / (xs[1] - xs[0])
            out[mask] = ys[0] + s[:, None] * (ys[1] - ys[0])
            continue
        d0 = parabola_slope(xs[:3], ys[:3], xs[0])
        d1 = parabola_slope(xs[-3:], ys[-3:], xs[-1])
        spl = make_interp_spline(xs, ys, k=3, bc_type=([(1, d0)], [(1, d1)]))
        out[mask] = spl(ts[mask])
    return out


out = []
for c in cases:
    t = np.asarray(c["knots"], dtype=float)
    C = np.asarray(c["control_points"], dtype=float)
    k = int(c["degree"])
    a, b = t[k], t[len(t) - k - 1]
    ts = np.asarray(c["params"], dtype=float)
    assert ts[0] == a and ts[-1] == b
    spl = BSpline(t, C, k, extrapolate=False)
    codes = None
    if contract is not None:
        # The loop as a curves.jsonl record in the z = 0 plane.
        rec = {"slice": 0,
               "plane": {"origin": [0, 0, 0], "normal": [0, 0, 1], "u": [1, 0, 0], "v": [0, 1, 0]},
               "range": [-0.5, 0.5], "points": 100,
               "loops": [{"closed": True, "hole": False, "degree": k, "knots": t.tolist(),
                          "control_points": [[x, y, 0.0] for x, y in C.tolist()],
                          "feature_points": [[x, y, 0.0] for x, y in c["points"]]}]}
        viol = []
        pr = contract.check_record(json.loads(json.dumps(rec)), 1, viol)
        try:
            import shapely  # noqa: F401
            ring = spl(np.linspace(a, b, 2001))[:-1]
            contract.check_slice_geometry(pr, [ring], viol)
        except ImportError:
            pass
        codes = [v.code + " " + v.message for v in viol]
    out.append({"values": spl(ts).tolist(), "reference": reference(c, ts).tolist(),
                "contract": codes})
json.dump(out, open(sys.argv[2], "w"))
"#;

/// What the script returns per case.
#[derive(serde::Deserialize)]
struct Checked {
    /// scipy's `BSpline` at our parameters.
    values: Vec<[f64; 2]>,
    /// scipy's own interpolant through the same points, at the same parameters.
    reference: Vec<[f64; 2]>,
    /// contract.py's findings (`None` when contract.py is absent).
    contract: Option<Vec<String>>,
}

struct Case {
    name: &'static str,
    points: Vec<DVec2>,
    corners: Vec<bool>,
    fit: ClosedInterpolation,
}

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

fn cases() -> Vec<Case> {
    let circle: Vec<DVec2> = (0..24)
        .map(|i| DVec2::from_angle(TAU * i as f64 / 24.0) * 5.0)
        .collect();
    let uneven_star: Vec<DVec2> = (0..37)
        .map(|i| {
            let a = TAU * ((i as f64) + 0.45 * (2.3 * i as f64).sin()) / 37.0;
            DVec2::from_angle(a) * (1.0 + 0.5 * (5.0 * a).cos())
        })
        .collect();
    let star_corners: Vec<bool> = (0..37).map(|i| i % 5 == 2).collect();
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
    let specs: Vec<(&'static str, &Vec<DVec2>, Vec<bool>, Parametrization)> = vec![
        ("circle centripetal", &circle, vec![], c),
        ("circle chord", &circle, vec![], l),
        ("uneven star smooth", &uneven_star, vec![], c),
        (
            "uneven star corners chord",
            &uneven_star,
            star_corners.clone(),
            l,
        ),
        ("uneven star corners centri", &uneven_star, star_corners, c),
        ("rectangle", &rect, vec![true; 4], c),
        ("d shape", &d_shape, d_corners, c),
        ("far from origin", &far, vec![], c),
    ];
    specs
        .into_iter()
        .map(|(name, points, corners, param)| Case {
            name,
            points: points.clone(),
            fit: interpolate_closed_with_params(points, &corners, param)
                .expect("test loop interpolates"),
            corners,
        })
        .collect()
}

fn params(case: &Case) -> Vec<f64> {
    let (a, b) = case.fit.spline.domain();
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

fn max_diff(ours: &[DVec2], theirs: &[[f64; 2]], what: &str, name: &str) -> f64 {
    assert_eq!(ours.len(), theirs.len(), "{name}: {what}");
    ours.iter()
        .zip(theirs)
        .map(|(o, t)| {
            let t = DVec2::new(t[0], t[1]);
            assert!(t.is_finite(), "{name}: scipy {what} gave {t}");
            o.distance(t)
        })
        .fold(0.0, f64::max)
}

#[test]
fn spline_agrees_with_scipy() {
    let py = python();
    if let Err(why) = scipy_available(&py) {
        println!("SKIP spline_scipy: {why}; set XSECT_PYTHON to a python with numpy and scipy");
        return;
    }
    let cases = cases();
    let payload: Vec<Value> = cases
        .iter()
        .map(|c| {
            let s = &c.fit.spline;
            json!({
                "degree": s.degree,
                "knots": s.knots,
                "control_points": s.control_points.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>(),
                "params": params(c),
                "points": c.points.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>(),
                "point_params": c.fit.params,
                "corners": c.corners,
                "period": s.domain().1 - s.domain().0,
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
        "scipy script failed: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(&output).expect("read scipy output");
    let theirs: Vec<Checked> = serde_json::from_str(&text).expect("parse scipy output");
    assert_eq!(theirs.len(), cases.len());
    let mut contract_checked = false;
    for (case, checked) in cases.iter().zip(&theirs) {
        let name = case.name;
        let s = &case.fit.spline;
        let (lo, hi) = s
            .control_points
            .iter()
            .fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(lo, hi), &p| {
                (lo.min(p), hi.max(p))
            });
        let size = (hi - lo).length();
        let ours: Vec<DVec2> = params(case).iter().map(|&t| s.eval(t)).collect();
        let eval_diff = max_diff(&ours, &checked.values, "BSpline", name);
        let interp_diff = max_diff(&ours, &checked.reference, "make_interp_spline", name);
        println!(
            "{name:27} eval vs BSpline {:.1e} x size, curve vs make_interp_spline {:.1e} x size",
            eval_diff / size,
            interp_diff / size
        );
        assert!(
            eval_diff <= 1e-9 * size,
            "{name}: our eval and scipy's BSpline differ by {eval_diff:e} (size {size})"
        );
        assert!(
            interp_diff <= 1e-9 * size,
            "{name}: our curve and scipy's interpolant differ by {interp_diff:e} (size {size})"
        );
        // Closure as the contract checks it (E-GAP), from scipy's own values.
        let first = DVec2::from(checked.values[0]);
        let last = DVec2::from(checked.values[N_PARAMS - 1]);
        assert!(
            first.distance(last) <= 1e-12 * size.max(1.0) + 1e-9,
            "{name}: scipy sees a gap of {}",
            first.distance(last)
        );
        if let Some(codes) = &checked.contract {
            contract_checked = true;
            let bad: Vec<&String> = codes
                .iter()
                .filter(|c| {
                    c.starts_with("E-") || c.starts_with("W-MULT") || c.starts_with("W-SELFX")
                })
                .collect();
            assert!(bad.is_empty(), "{name}: contract.py reports {bad:?}");
        }
    }
    if contract_checked {
        println!("contract.py: no E-*, W-MULT or W-SELFX on any case");
    } else {
        println!("contract.py not found beside the repo (../shared/eval): contract not checked");
    }
}
