//! In-memory evaluation driver for the geometry stage (until the streaming
//! pipeline exists): reads a LAS file, tiles it into slabs exactly like the
//! evaluation baseline and writes one `curves.jsonl` record per slab.
//!
//! ```text
//! cargo run --release --example slice_mem -- INPUT.las --axis z --thickness 1.0 -o OUT/curves.jsonl
//! ```

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use glam::{DVec2, DVec3};
use las::Reader;
use xsect::geometry::{extract_outline, extract_outline_slab, ExtractParams};
use xsect::record::SliceRecord;
use xsect::slicing::SliceFrame;

fn parse_axis(s: &str) -> Result<DVec3, String> {
    let t = s.trim().to_ascii_lowercase();
    let (sign, name) = match t.strip_prefix('-') {
        Some(r) if ["x", "y", "z"].contains(&r) => (-1.0, r.to_string()),
        _ => (1.0, t.clone()),
    };
    let n = match name.as_str() {
        "x" => DVec3::X,
        "y" => DVec3::Y,
        "z" => DVec3::Z,
        _ => {
            let v: Vec<f64> = name
                .split(',')
                .map(|p| p.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|e| format!("bad --axis {s:?}: {e}"))?;
            if v.len() != 3 {
                return Err(format!("--axis must be x|y|z or nx,ny,nz, got {s:?}"));
            }
            DVec3::new(v[0], v[1], v[2])
        }
    };
    let n = n * sign;
    if !n.is_finite() || n.length() <= 0.0 {
        return Err(format!("--axis {s:?} has zero length"));
    }
    Ok(n.normalize())
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut input = None;
    let mut axis = DVec3::Z;
    let mut thickness = 1.0;
    let mut output = None;
    let mut two_d = std::env::var_os("XSECT_2D").is_some();
    let mut i = 0;
    while i < args.len() {
        let a = args[i].as_str();
        let val = |i: usize| args.get(i + 1).cloned().ok_or(format!("{a} needs a value"));
        match a {
            "--axis" => {
                axis = parse_axis(&val(i)?)?;
                i += 1;
            }
            "--thickness" | "-T" => {
                thickness = val(i)?
                    .parse::<f64>()
                    .map_err(|e| format!("bad --thickness: {e}"))?;
                i += 1;
            }
            "-o" | "--output" => {
                output = Some(PathBuf::from(val(i)?));
                i += 1;
            }
            "--2d" => two_d = true,
            _ if a.starts_with("--axis=") => axis = parse_axis(&a[7..])?,
            _ => input = Some(PathBuf::from(a)),
        }
        i += 1;
    }
    let input =
        input.ok_or("usage: slice_mem INPUT.las --axis z --thickness 1.0 -o OUT/curves.jsonl")?;
    let output = output.ok_or("-o OUT/curves.jsonl is required")?;
    if !thickness.is_finite() || thickness <= 0.0 {
        return Err("--thickness must be > 0".into());
    }
    let t0 = Instant::now();
    let mut reader = Reader::from_path(&input).map_err(|e| format!("{}: {e}", input.display()))?;
    let mut pts: Vec<DVec3> = Vec::new();
    let data = reader
        .read_all()
        .map_err(|e| format!("{}: {e}", input.display()))?;
    for p in data.points() {
        let p = p.map_err(|e| format!("{}: {e}", input.display()))?;
        let q = DVec3::new(p.x, p.y, p.z);
        if q.is_finite() {
            pts.push(q);
        }
    }
    let t_read = t0.elapsed().as_secs_f64();
    let params = ExtractParams::default();
    let ts: Vec<f64> = pts.iter().map(|p| p.dot(axis)).collect();
    let (tmin, tmax) = ts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| {
            (a.min(t), b.max(t))
        });
    let nslab = if pts.is_empty() {
        1
    } else {
        (((tmax - tmin) / thickness - 1e-12).ceil() as i64).max(1) as usize
    };
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); nslab];
    for (i, &t) in ts.iter().enumerate() {
        let mut k = ((t - tmin) / thickness).floor() as i64;
        if k == nslab as i64 && t <= tmin + nslab as f64 * thickness + 1e-9 {
            k = nslab as i64 - 1;
        }
        if k >= 0 && (k as usize) < nslab {
            bins[k as usize].push(i as u32);
        }
    }
    if let Some(dir) = output.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let mut out = std::io::BufWriter::new(
        std::fs::File::create(&output).map_err(|e| format!("{}: {e}", output.display()))?,
    );
    let start = if pts.is_empty() { 0.0 } else { tmin };
    let t1 = Instant::now();
    let mut nloops = 0;
    for (k, bin) in bins.iter().enumerate() {
        let a = start + k as f64 * thickness;
        let b = a + thickness;
        let frame = SliceFrame::new(axis, 0.5 * (a + b));
        let xy: Vec<DVec2> = bin
            .iter()
            .map(|&i| frame.project(pts[i as usize]))
            .collect();
        let tm = 0.5 * (a + b);
        let outline = if two_d {
            extract_outline(&xy, &params)
        } else {
            let hs: Vec<f64> = bin.iter().map(|&i| ts[i as usize] - tm).collect();
            extract_outline_slab(&xy, &hs, &params)
        };
        nloops += outline.loops.len();
        let rec = SliceRecord::from_outline(k as u64, &frame, [a, b], bin.len() as u64, &outline);
        out.write_all(rec.to_json_line().as_bytes())
            .map_err(|e| format!("{}: {e}", output.display()))?;
    }
    out.flush()
        .map_err(|e| format!("{}: {e}", output.display()))?;
    let t_proc = t1.elapsed().as_secs_f64();
    eprintln!(
        "slice_mem: {} points, {} slices, {} loops, read {:.2}s, extract {:.2}s ({:.0}k points/s)",
        pts.len(),
        nslab,
        nloops,
        t_read,
        t_proc,
        pts.len() as f64 / t_proc.max(1e-9) / 1e3
    );
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        eprintln!("slice_mem: {e}");
        std::process::exit(1);
    }
}
