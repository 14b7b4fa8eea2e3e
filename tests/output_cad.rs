//! DXF, STEP and IGES files checked by the readers users own: ezdxf (with its
//! audit) for DXF, OpenCascade (`cadquery-ocp`) for STEP and IGES. Every
//! loop must come back as a closed B-spline whose evaluation matches xsect's
//! own (`BSpline2::eval`) at 1000 parameters within 1e-9 × the model size.
//!
//! Needs `$XSECT_PYTHON` (default `python3`) with `ezdxf` + `numpy` (DXF) and
//! `OCP` from `cadquery-ocp` + `numpy` (STEP, IGES); each test skips with a
//! printed message when its modules are missing.

mod common;

use common::*;
use glam::DVec3;
use xsect::output::{OutputFormat, OutputOptions};
use xsect::record::SliceRecord;

fn scene() -> Vec<(SliceRecord, Vec<glam::DVec2>)> {
    // a plate far from the origin (survey-like coordinates) and an oblique blob
    let mut s = plate_scene(12, DVec3::new(352_000.0, 5_621_000.0, 40.0));
    s.extend(oblique_scene(4));
    s
}

fn records(s: &[(SliceRecord, Vec<glam::DVec2>)]) -> Vec<SliceRecord> {
    s.iter().map(|(r, _)| r.clone()).collect()
}

/// The curves are compared with the model size of each scene separately, so
/// the tolerance is not inflated by the distance between the two scenes.
fn run(format: OutputFormat, kind: &str, modules: &[&str], options: &OutputOptions) {
    run_scaled(format, kind, modules, options, 1.0, true)
}

/// `unit_scale`: the factor a reader that converts to millimetres applies.
fn run_scaled(
    format: OutputFormat,
    kind: &str,
    modules: &[&str],
    options: &OutputOptions,
    unit_scale: f64,
    with_extracted: bool,
) {
    if let Err(why) = python_has(modules) {
        eprintln!("SKIP {kind} reader check: {why}");
        return;
    }
    let gen = tempfile::tempdir().unwrap();
    let mut scenes = vec![
        (
            "plate",
            plate_scene(12, DVec3::new(352_000.0, 5_621_000.0, 40.0)),
        ),
        ("oblique", oblique_scene(4)),
    ];
    if with_extracted {
        scenes.push((
            "extracted plate_holes",
            extracted_scene("plate_holes", &[3.0, 10.0, 17.0], 0.5, gen.path()),
        ));
        scenes.push((
            "extracted torus",
            extracted_scene("torus", &[30.0, 48.0, 80.0], 0.5, gen.path()),
        ));
    }
    for (name, scene) in scenes {
        let loops: usize = scene.iter().map(|(r, _)| r.loops.len()).sum();
        assert!(loops >= 3, "{name}: only {loops} loops extracted");
        let dir = tempfile::tempdir().unwrap();
        let path = write_all(format, dir.path(), options, &scene);
        let mut exp = expected(&records(&scene));
        exp["unit_scale"] = unit_scale.into();
        let rep = check_cad(kind, &path, &exp, dir.path());
        eprintln!("{kind} {name} ({}): {rep}", options.units);
        let n = exp["curves"].as_array().unwrap().len() as u64;
        assert_eq!(
            rep["curves"].as_u64(),
            Some(n),
            "{kind} {name}: curve count"
        );
        assert_eq!(
            rep["closed"].as_u64(),
            Some(n),
            "{kind} {name}: closed curves"
        );
        let rel = rep["max_rel_err"].as_f64().unwrap();
        assert!(
            rel <= 1e-9,
            "{kind} {name}: reader evaluation differs by {rel:e} x model size"
        );
    }
}

#[test]
fn ezdxf_reads_every_spline_without_audit_errors() {
    if let Err(why) = python_has(&["ezdxf", "numpy"]) {
        eprintln!("SKIP DXF reader check: {why}");
        return;
    }
    let options = OutputOptions {
        units: "m".into(),
        feature_polylines: true,
    };
    run(OutputFormat::Dxf, "dxf", &["ezdxf", "numpy"], &options);
    // layers, colours, polylines, header, audit on the combined scene
    let dir = tempfile::tempdir().unwrap();
    let s = scene();
    let path = write_all(OutputFormat::Dxf, dir.path(), &options, &s);
    let exp = expected(&records(&s));
    let rep = check_cad("dxf", &path, &exp, dir.path());
    let n = exp["curves"].as_array().unwrap().len() as u64;
    assert_eq!(rep["audit_errors"].as_array().unwrap().len(), 0, "{rep}");
    assert_eq!(rep["audit_fixes"].as_array().unwrap().len(), 0, "{rep}");
    assert_eq!(rep["layer_ok"].as_u64(), Some(n), "{rep}");
    assert_eq!(rep["colour_ok"].as_u64(), Some(n), "{rep}");
    assert_eq!(rep["polylines"].as_u64(), Some(n), "{rep}");
    assert_eq!(rep["dxfversion"].as_str(), Some("AC1015"));
    assert_eq!(rep["insunits"].as_u64(), Some(6), "metres");
    // FEATURES and slices 0..=11 (plate 0..=11, blob 7..=10) are declared
    let layers: Vec<&str> = rep["layers"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|v| v.as_str())
        .collect();
    assert!(layers.contains(&"FEATURES"), "{layers:?}");
    for i in 0..12 {
        assert!(
            layers.contains(&format!("SLICE_{i:06}").as_str()),
            "{layers:?}"
        );
    }
}

#[test]
fn opencascade_reads_every_step_curve_as_a_closed_bspline() {
    run(
        OutputFormat::Step,
        "step",
        &["OCP", "numpy"],
        &OutputOptions::default(),
    );
}

#[test]
fn step_and_iges_declare_the_length_unit() {
    // OpenCascade converts to millimetres, so the declared unit shows as a scale
    for (units, scale) in [("m", 1000.0), ("in", 25.4)] {
        let options = OutputOptions {
            units: units.into(),
            feature_polylines: false,
        };
        run_scaled(
            OutputFormat::Step,
            "step",
            &["OCP", "numpy"],
            &options,
            scale,
            false,
        );
        run_scaled(
            OutputFormat::Iges,
            "iges",
            &["OCP", "numpy"],
            &options,
            scale,
            false,
        );
    }
}

#[test]
fn opencascade_reads_every_iges_curve_as_a_closed_bspline() {
    run(
        OutputFormat::Iges,
        "iges",
        &["OCP", "numpy"],
        &OutputOptions::default(),
    );
}
