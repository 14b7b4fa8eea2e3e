//! `xsect preview`: one slab of a cloud rendered to SVG without a run.

use std::f64::consts::TAU;
use std::path::Path;
use std::process::{Command, Output};

fn xsect() -> Command {
    Command::new(env!("CARGO_BIN_EXE_xsect"))
}

/// A 100 × 80 plate (z in [0, 20)) with a hole of radius 6 at (30, 40): the
/// points on its side walls, written as XYZ text. Returns the z values.
/// Runs `xsect preview INPUT ARGS… OUT` (ARGS end with the flag for OUT).
fn preview(input: &Path, args: &[&str], out: &Path) -> Output {
    xsect()
        .arg("preview")
        .arg(input)
        .args(args)
        .arg(out)
        .output()
        .unwrap()
}

fn plate_xyz(path: &Path) -> Vec<f64> {
    let mut text = String::new();
    let mut zs = Vec::new();
    for k in 0..200 {
        let z = 20.0 * (k as f64 + 0.37) / 200.0;
        for i in 0..90 {
            let s = 360.0 * i as f64 / 90.0;
            let (x, y) = if s < 100.0 {
                (s, 0.0)
            } else if s < 180.0 {
                (100.0, s - 100.0)
            } else if s < 280.0 {
                (280.0 - s, 80.0)
            } else {
                (0.0, 360.0 - s)
            };
            text.push_str(&format!("{x} {y} {z}\n"));
            zs.push(z);
        }
        for i in 0..30 {
            let a = TAU * i as f64 / 30.0;
            text.push_str(&format!(
                "{} {} {z}\n",
                30.0 + 6.0 * a.cos(),
                40.0 + 6.0 * a.sin()
            ));
            zs.push(z);
        }
    }
    std::fs::write(path, text).unwrap();
    zs
}

#[test]
fn preview_renders_the_slab_of_a_generated_plate() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("plate.xyz");
    let zs = plate_xyz(&input);
    let out = dir.path().join("slice.svg");
    let o = preview(&input, &["--at", "10", "--thickness", "0.5", "-o"], &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let inside = zs.iter().filter(|&&z| (9.75..10.25).contains(&z)).count();
    assert!(inside > 0);
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(
        svg.contains(&format!("t in [9.75, 10.25) mm \u{2014} {inside} points")),
        "{svg:.300}"
    );
    let dots = svg.split("id=\"points\"").nth(1).unwrap();
    let dots = dots.split("\"/>").next().unwrap().matches('M').count();
    assert_eq!(
        dots, inside,
        "every slab point drawn (fewer than --max-points)"
    );
    assert!(
        err.contains(&format!("{inside} of {} points", zs.len())),
        "{err}"
    );
    // --max-points thins the drawing evenly
    let o = xsect()
        .arg("preview")
        .arg(&input)
        .args([
            "--at",
            "10",
            "--thickness",
            "0.5",
            "--max-points",
            "100",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success());
    let svg = std::fs::read_to_string(&out).unwrap();
    let dots = svg.split("id=\"points\"").nth(1).unwrap();
    let dots = dots.split("\"/>").next().unwrap().matches('M').count();
    assert!((50..=100).contains(&dots), "{dots}");
    // default thickness: 1/100 of the extent along the axis
    let o = preview(&input, &["--at", "50", "--axis", "x", "-o"], &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("thickness 1 "), "{err}");
}

#[test]
fn preview_errors_are_clear() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.las");
    let o = xsect()
        .arg("preview")
        .arg(&missing)
        .args(["--at", "1"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nope.las"));
    let input = dir.path().join("plate.xyz");
    plate_xyz(&input);
    let o = xsect()
        .arg("preview")
        .arg(&input)
        .args(["--at", "1", "--axis", "sideways"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("sideways"));
    let o = xsect()
        .arg("preview")
        .arg(&input)
        .args(["--at", "1", "--thickness", "-2"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn preview_reads_a_real_las_file() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/las/laspy/simple.las");
    if !data.exists() {
        eprintln!("SKIP real-file preview: {} is absent", data.display());
        return;
    }
    let src = xsect::source::open(&data).unwrap();
    let b = src.info().bounds.unwrap();
    let mid = (b.min[2] + b.max[2]) / 2.0;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.svg");
    let o = preview(&data, &["--at", &mid.to_string(), "-o"], &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(svg.contains("<title>xsect slice 0"));
    assert!(
        svg.contains("id=\"points\""),
        "the middle slab of simple.las has points"
    );
}

#[test]
fn preview_finds_the_plate_holes_of_a_generated_cloud() {
    // xsect-gen's plate: 100 x 80 x 20 with four through holes r = 6
    let dir = tempfile::tempdir().unwrap();
    let las = dir.path().join("plate.las");
    let st = Command::new(env!("CARGO_BIN_EXE_xsect-gen"))
        .args([
            "cloud",
            "--shape",
            "plate_holes",
            "--points",
            "200000",
            "--noise",
            "0.02",
            "-q",
            "-o",
        ])
        .arg(&las)
        .status()
        .unwrap();
    assert!(st.success());
    let out = dir.path().join("slice.svg");
    let o = preview(&las, &["--at", "10", "--thickness", "0.5", "-o"], &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("5 loops (4 holes)"), "{err}");
    let svg = std::fs::read_to_string(&out).unwrap();
    assert_eq!(svg.matches("class=\"hole\"").count(), 4);
    assert_eq!(svg.matches("class=\"outer\"").count(), 1);
}

#[test]
fn preview_of_a_run_slice_uses_its_axis_and_range() {
    use xsect::geometry::SliceOutline;
    use xsect::record::SliceRecord;
    use xsect::slicing::SliceFrame;
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("plate.xyz");
    let zs = plate_xyz(&input);
    // a run's curves.jsonl: slices of thickness 2 along z
    let run = dir.path().join("run");
    std::fs::create_dir_all(&run).unwrap();
    let mut text = String::new();
    for k in 0..10u64 {
        let (t0, t1) = (2.0 * k as f64, 2.0 * k as f64 + 2.0);
        let f = SliceFrame::new(glam::DVec3::Z, (t0 + t1) / 2.0);
        text.push_str(
            &SliceRecord::from_outline(k, &f, [t0, t1], 0, &SliceOutline::default()).to_json_line(),
        );
    }
    std::fs::write(run.join("curves.jsonl"), text).unwrap();
    let out = dir.path().join("s.svg");
    let o = xsect()
        .arg("preview")
        .arg(&input)
        .args(["--slice", "4", "--run"])
        .arg(&run)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let inside = zs.iter().filter(|&&z| (8.0..10.0).contains(&z)).count();
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(
        svg.contains(&format!(
            "xsect slice 4 \u{2014} t in [8, 10) mm \u{2014} {inside} points"
        )),
        "{svg:.300}"
    );
    // a slice the run does not have
    let o = preview(&input, &["--slice", "40", "--run"], &run);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("slice 40"));
}

#[test]
fn preview_of_the_bundled_sample_shows_the_plate_and_its_holes() {
    // the README picture: docs/formats.md gives the command
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/sample.las");
    if !sample.exists() {
        eprintln!(
            "SKIP bundled-sample preview: {} is absent",
            sample.display()
        );
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sample_slice.svg");
    let o = xsect()
        .arg("preview")
        .arg(&sample)
        .args([
            "--at",
            "10",
            "--thickness",
            "1",
            "--max-points",
            "2000",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("5 loops (4 holes)"), "{err}");
    assert!(
        std::fs::metadata(&out).unwrap().len() < 60_000,
        "a small picture"
    );
}
