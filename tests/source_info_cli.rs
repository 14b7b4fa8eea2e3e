//! `xsect info` run as a binary on real files: the human form, the documented
//! JSON fields, `--scan`, the CRS, the spacing estimate, empty clouds and
//! errors.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn data_dir() -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!("SKIP: {} is absent", d.display());
        None
    }
}

fn info(args: &[&str], file: &Path) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_xsect"))
        .arg("info")
        .args(args)
        .arg(file)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

fn info_json(args: &[&str], file: &Path) -> Value {
    let mut a = vec!["--json"];
    a.extend_from_slice(args);
    let (code, out, err) = info(&a, file);
    assert_eq!(code, 0, "{}: {err}", file.display());
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("bad JSON ({e}): {out}"))
}

#[test]
fn json_has_documented_fields_and_scan_matches_header() {
    let Some(d) = data_dir() else { return };
    let f = d.join("las/pdal/autzen_trim.las");
    let j = info_json(&["--scan"], &f);
    assert_eq!(j["schema"], "xsect.info/1");
    assert_eq!(j["format"], "las");
    assert_eq!(j["version"], "1.2");
    assert_eq!(j["point_format"], 3);
    assert_eq!(j["point_count"], 110000);
    assert_eq!(j["points_read"], 110000);
    assert_eq!(j["skipped_nonfinite"], 0);
    assert_eq!(j["file_size"], std::fs::metadata(&f).unwrap().len());
    assert_eq!(j["record_length"], 34);
    assert_eq!(j["bounds_agree"], true);
    for k in 0..3 {
        let h = j["bounds"]["min"][k].as_f64().unwrap();
        let s = j["scanned_bounds"]["min"][k].as_f64().unwrap();
        assert!((h - s).abs() <= 0.01, "axis {k}: {h} vs {s}");
    }
    assert_eq!(j["scale"][0], 0.01);
    let attrs: Vec<&str> = j["attributes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert!(
        attrs.contains(&"gps_time") && attrs.contains(&"red"),
        "{attrs:?}"
    );
    let sp = j["point_spacing"].as_f64().unwrap();
    let th = j["suggested_slice_thickness"].as_f64().unwrap();
    // Autzen: ~1 pt/m² aerial lidar thinned to 110k points over ~1.3 km².
    assert!(sp > 0.3 && sp < 20.0, "spacing {sp}");
    assert!((th - 3.0 * sp).abs() < 1e-9);
    assert!(
        j["warnings"].as_array().unwrap().is_empty(),
        "{}",
        j["warnings"]
    );
}

#[test]
fn human_output_and_crs() {
    let Some(d) = data_dir() else { return };
    let f = d.join("las/laspy/file_with_both_wkt_and_geotiff_vlrs.las");
    let (code, out, _) = info(&[], &f);
    assert_eq!(code, 0);
    assert!(out.contains("format:") && out.contains("LAS"), "{out}");
    assert!(out.contains("point count (header):     25408"), "{out}");
    assert!(out.contains("crs:") && out.contains("NAD83"), "{out}");
    let j = info_json(&[], &f);
    assert_eq!(j["crs"]["source"], "wkt_vlr");
    assert!(j["crs"]["wkt"].as_str().unwrap().contains("PROJCS"));
    // GeoTIFF keys only.
    let j = info_json(&[], &d.join("las/pdal/mvk-thin.las"));
    assert_eq!(j["crs"]["source"], "geotiff_vlr");
    assert_eq!(j["crs"]["epsg"], 26995);
    let j = info_json(&[], &d.join("las/pdal/epsg_4326.las"));
    assert_eq!(j["crs"]["epsg"], 4326, "{j}");
    let j = info_json(&[], &d.join("las/pdal/autzen_trim.las"));
    assert_eq!(j["crs"]["source"], "wkt_vlr");
    assert!(
        j["crs"]["epsg"].is_null(),
        "the foot unit's EPSG code is not the CRS's: {j}"
    );
}

#[test]
fn laz_ply_xyz_and_empty() {
    let Some(d) = data_dir() else { return };
    let j = info_json(&["--scan"], &d.join("las/laspy/simple.copc.laz"));
    assert_eq!(j["format"], "laz");
    assert_eq!(j["point_count"], 1065);
    assert_eq!(j["points_read"], 1065);
    let j = info_json(
        &["--scan"],
        &d.join("pointcloud/ply_small/happly/platonic_shelf_big_endian.ply"),
    );
    assert_eq!(j["format"], "ply");
    assert_eq!(j["version"], "binary_big_endian 1.0");
    assert_eq!(j["points_read"], 50);
    assert!(j["bounds"].is_null() && j["scanned_bounds"].is_object());
    let j = info_json(
        &["--scan"],
        &d.join("pointcloud/ply_small/draco/float_inf_point_cloud.ply"),
    );
    assert_eq!(j["points_read"], 13);
    assert_eq!(j["skipped_nonfinite"], 3);
    let j = info_json(&["--scan"], &d.join("pointcloud/xyz/points_agisoft.xyz"));
    assert_eq!(j["format"], "xyz");
    assert!(j["point_count"].is_null());
    assert_eq!(j["points_read"], 100);
    // A valid empty cloud is described, with no spacing.
    let j = info_json(&["--scan"], &d.join("las_edge/pdal/no-points.las"));
    assert_eq!(j["point_count"], 0);
    assert_eq!(j["points_read"], 0);
    assert!(j["point_spacing"].is_null() && j["scanned_bounds"].is_null());
}

#[test]
fn header_bounds_disagreement_warns() {
    let Some(d) = data_dir() else { return };
    let mut b = std::fs::read(d.join("las/laspy/simple.las")).unwrap();
    // Shrink the header's max x by 100 m.
    let max_x = f64::from_le_bytes(b[179..187].try_into().unwrap());
    b[179..187].copy_from_slice(&(max_x - 100.0).to_le_bytes());
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("shrunk.las");
    std::fs::write(&f, &b).unwrap();
    let (code, out, err) = info(&["--json", "--scan"], &f);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("warning") && err.contains("outside the header bounds on x"),
        "{err}"
    );
    let j: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(j["bounds_agree"], false);
}

#[test]
fn errors_exit_1_with_a_clear_message() {
    let Some(d) = data_dir() else { return };
    let (code, out, err) = info(&[], &d.join("las_edge/pdal/garbage_nVariableLength.las"));
    assert_eq!(code, 1);
    assert!(out.is_empty());
    assert!(
        err.contains("garbage_nVariableLength.las")
            && err.contains("truncated point data")
            && err.contains("hint:"),
        "{err}"
    );
    let (code, _, err) = info(&[], &d.join("pointcloud/pcd/pcl/bunny.pcd"));
    assert_eq!(code, 1);
    assert!(err.contains("unsupported format: PCD"), "{err}");
    let (code, _, err) = info(&[], &d);
    assert_eq!(code, 1);
    assert!(err.contains("is a directory"), "{err}");
}

/// On generated clouds of known surface area the spacing estimate is the
/// regular-sampling step sqrt(area / N), whatever the format and order.
#[test]
fn spacing_matches_generated_density() {
    let dir = tempfile::tempdir().unwrap();
    let area = 25311.2; // plate_holes, from `xsect-gen list`
    for (n, file, order) in [
        (300_000u64, "plate.las", "shuffled"),
        (300_000, "plate.ply", "tiles"),
        (60_000, "plate.laz", "scanlines"),
    ] {
        let f = dir.path().join(file);
        let st = Command::new(env!("CARGO_BIN_EXE_xsect-gen"))
            .args([
                "cloud",
                "--shape",
                "plate_holes",
                "--points",
                &n.to_string(),
            ])
            .args(["--order", order, "--seed", "3", "--quiet", "-o"])
            .arg(&f)
            .status()
            .unwrap();
        assert!(st.success());
        let j = info_json(&[], &f);
        let sp = j["point_spacing"].as_f64().unwrap();
        let want = (area / n as f64).sqrt();
        assert!(
            (sp / want - 1.0).abs() < 0.15,
            "{file}: spacing {sp}, expected ~{want}: {}",
            j["spacing_estimate"]
        );
        let dim = j["spacing_estimate"]["dimension"].as_f64().unwrap();
        assert!((dim - 2.0).abs() < 0.3, "{file}: dimension {dim}");
    }
}
