//! `xsect export` streams a curves.jsonl through the same writers (the files
//! equal those written directly), reports bad records with file and line,
//! and each SVG slice drawing holds what it promises.

mod common;

use std::path::Path;
use std::process::Command;

use common::*;
use glam::DVec3;
use xsect::output::{OutputFormat, OutputOptions};

fn xsect() -> Command {
    Command::new(env!("CARGO_BIN_EXE_xsect"))
}

fn write_jsonl(dir: &Path) -> (std::path::PathBuf, Vec<xsect::record::SliceRecord>) {
    let scene = plate_scene(5, DVec3::new(10.0, 20.0, 0.0));
    let path = dir.join("curves.jsonl");
    let text: String = scene.iter().map(|(r, _)| r.to_json_line()).collect();
    std::fs::write(&path, text).unwrap();
    (path, scene.into_iter().map(|(r, _)| r).collect())
}

#[test]
fn export_writes_the_same_files_as_the_writers() {
    let dir = tempfile::tempdir().unwrap();
    let (jsonl, records) = write_jsonl(dir.path());
    let out = dir.path().join("cad");
    let st = xsect()
        .arg("export")
        .arg(&jsonl)
        .args([
            "--format",
            "dxf,step,iges,svg,html",
            "--units",
            "m",
            "--out",
        ])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    let direct = dir.path().join("direct");
    std::fs::create_dir_all(&direct).unwrap();
    let options = OutputOptions {
        units: "m".into(),
        feature_polylines: false,
    };
    let scene: Vec<_> = records.iter().map(|r| (r.clone(), Vec::new())).collect();
    for f in [
        OutputFormat::Dxf,
        OutputFormat::Step,
        OutputFormat::Iges,
        OutputFormat::Html,
    ] {
        write_all(f, &direct, &options, &scene);
        let name = f.file_name();
        let same =
            std::fs::read(out.join(name)).unwrap() == std::fs::read(direct.join(name)).unwrap();
        assert!(same, "{name} differs between export and the direct writer");
    }
    for r in &records {
        let svg = out
            .join("svg")
            .join(xsect::output::svg::slice_file_name(r.slice));
        assert!(svg.exists(), "{}", svg.display());
    }
    // no spools or temporaries left behind
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".part") || n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn export_names_the_line_of_a_bad_record() {
    let dir = tempfile::tempdir().unwrap();
    let (jsonl, _) = write_jsonl(dir.path());
    let mut text = std::fs::read_to_string(&jsonl).unwrap();
    // line 3: a loop whose knot vector is one short
    let lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut v: serde_json::Value = serde_json::from_str(&lines[2]).unwrap();
    v["loops"][1]["knots"].as_array_mut().unwrap().pop();
    text = format!("{}\n{}\n{}\n{}\n", lines[0], lines[1], v, lines[3]);
    std::fs::write(&jsonl, &text).unwrap();
    let o = xsect()
        .arg("export")
        .arg(&jsonl)
        .args(["--format", "step", "--out"])
        .arg(dir.path().join("o"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("curves.jsonl") && err.contains("line 3") && err.contains("loop 1"),
        "{err}"
    );
    // not JSON at all
    std::fs::write(&jsonl, "{\"slice\": 0}\nnot json\n").unwrap();
    let o = xsect()
        .arg("export")
        .arg(&jsonl)
        .args(["--format", "dxf"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("line 1"), "{err}");
    // unknown unit: usage error
    let o = xsect()
        .arg("export")
        .arg(&jsonl)
        .args(["--format", "dxf", "--units", "furlong"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("furlong"));
}

#[test]
fn svg_slice_shows_points_features_loops_scale_and_range() {
    let scene = plate_scene(3, DVec3::ZERO);
    let (r, pts) = &scene[1];
    let svg =
        xsect::output::svg::render_slice(r, pts, xsect::output::units::LengthUnit::Millimetre)
            .unwrap();
    if let Ok(keep) = std::env::var("XSECT_KEEP") {
        std::fs::write(Path::new(&keep).join("slice.svg"), &svg).unwrap();
    }
    assert!((r.range[0] - 20.0 / 3.0).abs() < 1e-12 && (r.range[1] - 40.0 / 3.0).abs() < 1e-12);
    let title =
        "xsect slice 1 \u{2014} t in [6.66667, 13.3333) mm \u{2014} 5000 points, 5 loops (4 holes)";
    assert!(svg.contains(&format!("<title>{title}")), "{svg:.400}");
    assert_eq!(svg.matches("class=\"outer\"").count(), 1);
    assert_eq!(svg.matches("class=\"hole\"").count(), 4);
    assert_eq!(svg.matches("class=\"features\"").count(), 5);
    assert!(svg.contains("id=\"scale-bar\""));
    assert!(svg.contains(">20 mm</text>"), "100-wide plate: a 20 mm bar");
    let points_path = svg.split("id=\"points\"").nth(1).unwrap();
    let dots = points_path
        .split("\"/>")
        .next()
        .unwrap()
        .matches('M')
        .count();
    assert_eq!(dots, pts.len());
    // holes in another colour than the outer loop
    assert!(
        svg.contains(xsect::output::svg::HOLE_COLOUR)
            && svg.contains(xsect::output::svg::OUTER_COLOUR)
    );
}
