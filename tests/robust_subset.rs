//! The robustness suite's fixed-seed subset (`tools/robust/subset.json`): a
//! few cases of the randomized population (CSG parts and real meshes,
//! area-uniform, scanned and profile samplings, noise, outliers, occluders,
//! sizes from 1e-2 to 1e4), run through the `xsect` binary and scored
//! against the exact mesh sections with `../shared/eval/score.py`. Every
//! case must keep the figures recorded in the file (IoU median, Hausdorff
//! p95 relative to the part size, right loop count, within the file's
//! tolerances). This is a regression check only: decisions about the
//! geometry are made on fresh draws (`tools/robust/suite.py run`, see
//! BENCHMARKS.md).
//!
//! Needs `../shared/eval` and `$XSECT_PYTHON` with the suite's packages
//! (`tools/robust/requirements.txt`; `.ci/run` installs them); skips with a
//! message otherwise.

mod common;

use std::path::Path;
use std::process::Command;

use common::*;

#[test]
fn fixed_seed_subset_keeps_its_recorded_figures() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let eval = root.join("../shared/eval");
    if !eval.join("score.py").exists() {
        eprintln!("SKIP robustness subset: {} is absent", eval.display());
        return;
    }
    if !root.join("../shared/data/mesh").is_dir() {
        // the population's draws include the real meshes; without them the
        // same seed draws other cases
        eprintln!("SKIP robustness subset: ../shared/data/mesh is absent");
        return;
    }
    if let Err(why) = python_has(&[
        "numpy",
        "scipy",
        "shapely",
        "trimesh",
        "manifold3d",
        "embreex",
        "plyfile",
    ]) {
        eprintln!("SKIP robustness subset: {why} (pip install -r tools/robust/requirements.txt)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(python())
        .arg(root.join("tools/robust/suite.py"))
        .arg("check")
        .arg(root.join("tools/robust/subset.json"))
        .arg("--out")
        .arg(dir.path())
        .arg("--xsect")
        .arg(env!("CARGO_BIN_EXE_xsect"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    eprintln!("{err}");
    assert!(out.status.success(), "the subset regressed:\n{err}");
    // every recorded case ran and was compared
    let spec: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("tools/robust/subset.json")).unwrap(),
    )
    .unwrap();
    let cases = spec["cases"].as_array().unwrap().len();
    assert!(cases >= 6, "{cases} cases in the subset");
    assert_eq!(err.matches("IoU med").count(), cases, "{err}");
}
