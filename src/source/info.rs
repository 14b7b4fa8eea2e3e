//! The report behind `xsect info FILE [--json] [--scan]` (the command is
//! `cli::info`): describe a point-cloud file.
//!
//! Human-readable text by default; with `--json`, one JSON object on stdout
//! (schema below, stable: fields are only ever added). `--scan` reads every
//! point and adds the measured bounds; where they disagree with the header,
//! a warning goes to stderr (and into `warnings`).
//!
//! # JSON schema (`"schema": "xsect.info/1"`)
//!
//! ```text
//! {
//!   "schema": "xsect.info/1",
//!   "path": string,
//!   "format": "las" | "laz" | "ply" | "xyz",
//!   "version": string | null,          // "1.4"; PLY: "binary_little_endian 1.0"
//!   "point_format": int | null,        // LAS point data record format 0-10
//!   "point_count": int | null,         // declared by the header (null for XYZ)
//!   "bounds": {"min": [x,y,z], "max": [x,y,z]} | null,   // header, world coords
//!   "scale": [sx,sy,sz] | null,        // LAS
//!   "offset": [ox,oy,oz] | null,       // LAS
//!   "attributes": [string],            // per-point fields present
//!   "crs": {"name": string|null, "epsg": int|null, "wkt": string|null,
//!           "source": "wkt_vlr" | "geotiff_vlr"} | null,
//!   "file_size": int,                  // bytes
//!   "record_length": int | null,       // bytes per point record (LAS, binary PLY)
//!   "point_spacing": float | null,     // estimated median nearest-neighbour spacing
//!   "suggested_slice_thickness": float | null,   // 3 x point_spacing
//!   "spacing_estimate": {"spacing": float, "sample_median_nn": float,
//!           "sample_size": int, "population": int,
//!           "dimension": float | null} | null,
//!   "warnings": [string],
//!   // only with --scan:
//!   "scanned_bounds": {"min": [..], "max": [..]} | null,  // null when 0 points
//!   "points_read": int,                // finite points read
//!   "skipped_nonfinite": int,          // points with a NaN/inf coordinate, skipped
//!   "bounds_agree": bool | null        // header bounds vs scanned (null if either missing)
//! }
//! ```
//!
//! `point_spacing` is described in [`crate::source::spacing`]: the step of a
//! regular sampling with the cloud's density (for a scanned surface,
//! `sqrt(area / N)`), estimated from a uniform random sample deliberately
//! thinned to at most 20 000 points and 1/16 of the cloud (grid-hash nearest
//! neighbours; the thinning is corrected for with the Poisson nearest-neighbour
//! law and the sample's measured dimension). On LAZ and text files it streams
//! the file once; on LAS and binary PLY it reads only the 80 000 sampled
//! records. `suggested_slice_thickness` is 3 × `point_spacing`.
//!
//! An empty cloud (a valid file with 0 points) is described normally:
//! `point_count` 0, `point_spacing` null.

use serde_json::{json, Value};

use super::spacing::{self, SpacingEstimate};
use super::{Bounds, PointSource, ReadStats};
use crate::progress::stderr_line;
use crate::Result;

fn bounds_json(b: &Option<Bounds>) -> Value {
    match b {
        Some(b) if !b.is_empty() => json!({"min": b.min, "max": b.max}),
        _ => Value::Null,
    }
}

/// Whether header and scanned bounds agree, axis by axis, within `tol[i]`.
fn disagreements(header: &Bounds, scanned: &Bounds, tol: [f64; 3]) -> Vec<String> {
    let mut out = Vec::new();
    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        let t = tol[i];
        if scanned.min[i] < header.min[i] - t || scanned.max[i] > header.max[i] + t {
            out.push(format!(
                "points lie outside the header bounds on {axis}: scanned [{}, {}], header [{}, {}]",
                scanned.min[i], scanned.max[i], header.min[i], header.max[i]
            ));
        } else if scanned.min[i] > header.min[i] + t || scanned.max[i] < header.max[i] - t {
            out.push(format!(
                "header bounds on {axis} are not tight: scanned [{}, {}], header [{}, {}]",
                scanned.min[i], scanned.max[i], header.min[i], header.max[i]
            ));
        }
    }
    out
}

/// Everything `info` reports, computed once.
pub struct Report {
    /// The JSON object (schema in the module doc).
    pub json: Value,
}

/// Builds the report for an opened source.
pub fn report(src: &dyn PointSource, scan: bool) -> Result<Report> {
    let info = src.info();
    let details = src.details();
    let mut warnings = details.warnings.clone();
    let sample = src.sample(4 * spacing::SAMPLE_POINTS, 0x5eed)?;
    let est: Option<SpacingEstimate> = spacing::estimate(&sample);
    let mut j = json!({
        "schema": "xsect.info/1",
        "path": info.path.display().to_string(),
        "format": info.format,
        "version": info.version,
        "point_format": info.point_format,
        "point_count": info.point_count,
        "bounds": bounds_json(&info.bounds),
        "scale": info.scale,
        "offset": info.offset,
        "attributes": src.all_attributes(),
        "crs": details.crs,
        "file_size": info.file_size,
        "record_length": details.record_length,
        "point_spacing": est.map(|e| e.spacing),
        "suggested_slice_thickness": est.map(|e| e.suggested_thickness()),
        "spacing_estimate": est.map(|e| json!({
            "spacing": e.spacing,
            "sample_median_nn": e.sample_median_nn,
            "sample_size": e.sample_size,
            "population": e.population,
            "dimension": if e.dimension.is_finite() { json!(e.dimension) } else { Value::Null },
        })),
    });
    if scan {
        let stats: ReadStats = src.read_parallel(1 << 16, threads(), &|_c| Ok(()))?;
        let agree = match (&info.bounds, &stats.bounds) {
            (Some(h), Some(s)) => {
                let tol = info.scale.unwrap_or([0.0; 3]).map(|v| v.abs() * 0.5 + 1e-9);
                let tol = [0, 1, 2].map(|i| tol[i] + 1e-12 * h.max[i].abs().max(h.min[i].abs()));
                let d = disagreements(h, s, tol);
                for w in &d {
                    stderr_line(&format!("xsect: warning: {}: {w}", info.path.display()));
                }
                let ok = d.is_empty();
                warnings.extend(d);
                Value::Bool(ok)
            }
            _ => Value::Null,
        };
        if let Some(n) = info.point_count {
            let total = stats.points + stats.skipped_nonfinite;
            if total != n {
                let w = format!("header declares {n} points but {total} were read");
                stderr_line(&format!("xsect: warning: {}: {w}", info.path.display()));
                warnings.push(w);
            }
        }
        j["scanned_bounds"] = bounds_json(&stats.bounds);
        j["points_read"] = json!(stats.points);
        j["skipped_nonfinite"] = json!(stats.skipped_nonfinite);
        j["bounds_agree"] = agree;
    }
    j["warnings"] = json!(warnings);
    Ok(Report { json: j })
}

fn threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn fmt_opt<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map_or_else(|| "-".to_string(), |v| v.to_string())
}

fn fmt_vec(v: &Value) -> String {
    match v.as_array() {
        Some(a) => {
            let parts: Vec<String> = a.iter().map(|x| x.to_string()).collect();
            format!("[{}]", parts.join(", "))
        }
        None => "-".into(),
    }
}

/// The human-readable form of a report.
pub fn human(j: &Value) -> String {
    let mut s = String::new();
    let mut line = |k: &str, v: String| s.push_str(&format!("{k:<26}{v}\n"));
    line("file:", j["path"].as_str().unwrap_or("").to_string());
    line("format:", j["format"].as_str().unwrap_or("").to_uppercase());
    line("version:", fmt_opt(j["version"].as_str()));
    line("point format:", fmt_opt(j["point_format"].as_u64()));
    line("point count (header):", fmt_opt(j["point_count"].as_u64()));
    line("file size:", format!("{} bytes", j["file_size"]));
    line("record length:", fmt_opt(j["record_length"].as_u64()));
    let b = |v: &Value| {
        if v.is_null() {
            "-".to_string()
        } else {
            format!("min {}  max {}", fmt_vec(&v["min"]), fmt_vec(&v["max"]))
        }
    };
    line("bounds (header):", b(&j["bounds"]));
    line("scale:", fmt_vec(&j["scale"]));
    line("offset:", fmt_vec(&j["offset"]));
    let attrs: Vec<&str> = j["attributes"]
        .as_array()
        .map(|a| a.iter().filter_map(|v| v.as_str()).collect())
        .unwrap_or_default();
    line("attributes:", attrs.join(", "));
    let crs = &j["crs"];
    line(
        "crs:",
        if crs.is_null() {
            "-".into()
        } else {
            let name = crs["name"].as_str().unwrap_or("unnamed");
            match crs["epsg"].as_u64() {
                Some(e) => format!("{name} (EPSG:{e})"),
                None => name.to_string(),
            }
        },
    );
    line(
        "point spacing (est.):",
        fmt_opt(j["point_spacing"].as_f64().map(|v| format!("{v:.6}"))),
    );
    line(
        "suggested slice thickness:",
        fmt_opt(
            j["suggested_slice_thickness"]
                .as_f64()
                .map(|v| format!("{v:.6}")),
        ),
    );
    if j.get("points_read").is_some() {
        line("bounds (scanned):", b(&j["scanned_bounds"]));
        line("points read:", j["points_read"].to_string());
        line("skipped non-finite:", j["skipped_nonfinite"].to_string());
    }
    if let Some(w) = j["warnings"].as_array() {
        for w in w {
            line("warning:", w.as_str().unwrap_or("").to_string());
        }
    }
    s
}
