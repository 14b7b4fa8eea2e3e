//! Curves made by another implementation: the evaluation harness's Python
//! baseline (`../shared/eval/baseline.py`, scipy splines) on two of its
//! ground-truth scenes, converted by `xsect export` to DXF, STEP and IGES and
//! read back by ezdxf and OpenCascade. Every loop must come back closed and
//! evaluate like xsect's own `BSpline2::eval` within 1e-9 × the model size.
//!
//! Needs the harness (`../shared/eval`), its venv (`$EVAL_VENV`, default
//! `~/.cache/xsect-eval/venv`) and `$XSECT_PYTHON` with ezdxf and OCP; skips
//! with a message otherwise.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::*;
use xsect::record::SliceRecord;

fn eval_python() -> Option<PathBuf> {
    let venv = std::env::var("EVAL_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|_| {
            PathBuf::from(std::env::var("HOME").unwrap_or_default()).join(".cache/xsect-eval/venv")
        });
    let py = venv.join("bin/python");
    let ok = Command::new(&py)
        .args(["-c", "import numpy, scipy, shapely, laspy, manifold3d"])
        .output()
        .is_ok_and(|o| o.status.success());
    ok.then_some(py)
}

fn read_records(path: &Path) -> Vec<SliceRecord> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| xsect::output::export::parse_record(l).unwrap())
        .collect()
}

#[test]
fn baseline_curves_survive_export_to_every_cad_reader() {
    let harness = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/eval");
    if !harness.join("baseline.py").exists() {
        eprintln!("SKIP harness interop: {} is absent", harness.display());
        return;
    }
    let Some(epy) = eval_python() else {
        eprintln!(
            "SKIP harness interop: no eval venv (set EVAL_VENV; see ../shared/eval/README.md)"
        );
        return;
    };
    if let Err(why) = python_has(&["ezdxf", "OCP", "numpy"]) {
        eprintln!("SKIP harness interop: {why}");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let st = Command::new(&epy)
        .arg(harness.join("scenes.py"))
        .args([
            "--scenes",
            "plate_holes,flange",
            "--points",
            "60000",
            "--no-ply",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    for (scene, thickness) in [("plate_holes", "2"), ("flange", "3")] {
        let out = dir.path().join(scene);
        let curves = out.join("curves.jsonl");
        let st = Command::new(&epy)
            .arg(harness.join("baseline.py"))
            .arg(dir.path().join(format!("{scene}.las")))
            .args(["--axis", "z", "--thickness", thickness, "-o"])
            .arg(&curves)
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
        let st = Command::new(env!("CARGO_BIN_EXE_xsect"))
            .arg("export")
            .arg(&curves)
            .args(["--format", "dxf,step,iges,svg,html"])
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
        let records = read_records(&curves);
        let exp = expected(&records);
        let n = exp["curves"].as_array().unwrap().len() as u64;
        assert!(n >= 40, "{scene}: the baseline found {n} loops");
        for (kind, file) in [
            ("dxf", "curves.dxf"),
            ("step", "curves.step"),
            ("iges", "curves.igs"),
        ] {
            let rep = check_cad(kind, &out.join(file), &exp, dir.path());
            eprintln!(
                "{scene} {kind}: curves {} closed {} max_rel_err {}",
                rep["curves"], rep["closed"], rep["max_rel_err"]
            );
            assert_eq!(rep["curves"].as_u64(), Some(n), "{scene} {kind}: {rep}");
            assert_eq!(rep["closed"].as_u64(), Some(n), "{scene} {kind}: {rep}");
            assert!(
                rep["max_rel_err"].as_f64().unwrap() <= 1e-9,
                "{scene} {kind}: {rep}"
            );
            if kind == "dxf" {
                assert!(rep["audit_errors"].as_array().unwrap().is_empty(), "{rep}");
            }
        }
        let svgs = std::fs::read_dir(out.join("svg")).unwrap().count();
        assert_eq!(svgs, records.len());
    }
}
