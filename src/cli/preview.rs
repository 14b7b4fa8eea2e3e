//! `xsect preview`: render one slice to SVG without running the whole job —
//! the quick look before a long run, and the paper's interactive choice of
//! direction and thickness made scriptable.
//!
//! One streaming pass over the cloud keeps the points of the slab
//! `[at - thickness/2, at + thickness/2)` along the axis (only those are held
//! in memory), runs the feature extraction on them (with each point's height
//! above the mid-plane, so cap faces inside the slab are dropped) and
//! draws the result with the SVG writer. Without `--thickness`, the slab is
//! 1/100 of the cloud's extent along the axis (from the header bounds, or
//! from an extra pass when the file has none).

use std::path::PathBuf;

use glam::{DVec2, DVec3};

use super::Outcome;
use crate::geometry::{extract_outline_slab, ExtractParams};
use crate::numfmt::num;
use crate::output::svg::render_slice;
use crate::output::units::LengthUnit;
use crate::progress::stderr_line;
use crate::record::SliceRecord;
use crate::slicing::SliceFrame;
use crate::source::Bounds;
use crate::{Error, Result};

/// Arguments of `xsect preview`.
#[derive(Debug, clap::Args)]
pub struct PreviewArgs {
    /// The point-cloud file.
    pub input: PathBuf,
    /// Height of the slice's mid-plane along the axis (t = p · axis).
    #[arg(long, allow_hyphen_values = true, required_unless_present = "slice")]
    pub at: Option<f64>,
    /// Slice index of a finished run: its axis and range are read from
    /// `--run OUTDIR`'s curves.jsonl (instead of --at/--thickness/--axis).
    #[arg(long, requires = "run", conflicts_with_all = ["at", "thickness"])]
    pub slice: Option<u64>,
    /// Output directory of the run `--slice` refers to.
    #[arg(long)]
    pub run: Option<PathBuf>,
    /// Slab thickness (default: 1/100 of the cloud's extent along the axis).
    #[arg(long)]
    pub thickness: Option<f64>,
    /// Slicing direction: x, y, z or NX,NY,NZ.
    #[arg(long, default_value = "z", allow_hyphen_values = true)]
    pub axis: String,
    /// Output SVG file.
    #[arg(short = 'o', long = "out", default_value = "slice.svg")]
    pub out: PathBuf,
    /// Most slice points drawn (an even subsample of the slab).
    #[arg(long, default_value_t = 20_000)]
    pub max_points: usize,
    /// Length unit of the coordinates, for the labels.
    #[arg(long, default_value = "mm")]
    pub units: String,
}

/// Parses `x`, `y`, `z` or `NX,NY,NZ` into a unit direction.
pub fn parse_axis(text: &str) -> Result<DVec3> {
    let t = text.trim().to_ascii_lowercase();
    let v = match t.as_str() {
        "x" => DVec3::X,
        "y" => DVec3::Y,
        "z" => DVec3::Z,
        _ => {
            let parts: Vec<&str> = t.split(',').collect();
            let nums: Vec<f64> = parts
                .iter()
                .filter_map(|p| p.trim().parse::<f64>().ok())
                .collect();
            if parts.len() != 3 || nums.len() != 3 {
                return Err(Error::usage(
                    format!("--axis {text:?} is not x, y, z or NX,NY,NZ"),
                    "e.g. --axis z or --axis 0,0.5,1",
                ));
            }
            DVec3::new(nums[0], nums[1], nums[2])
        }
    };
    // scaled by the largest component first: 1e300,0,1 is a direction
    let u = crate::slicing::direction::unit(v);
    if !u.is_finite() {
        return Err(Error::usage(
            format!("--axis {text:?} has no direction (zero or non-finite length)"),
            "give a non-zero vector, e.g. --axis 0,0,1",
        ));
    }
    Ok(u)
}

/// Extent `[min, max]` of `t = p · n` over a box.
fn extent_along(b: &Bounds, n: DVec3) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for i in 0..8 {
        let p = DVec3::new(
            if i & 1 == 0 { b.min[0] } else { b.max[0] },
            if i & 2 == 0 { b.min[1] } else { b.max[1] },
            if i & 4 == 0 { b.min[2] } else { b.max[2] },
        );
        let t = p.dot(n);
        lo = lo.min(t);
        hi = hi.max(t);
    }
    (lo, hi)
}

/// The normal and range `[t0, t1)` of slice `k` in a run's curves.jsonl.
fn slice_of_run(dir: &std::path::Path, k: u64) -> Result<(DVec3, f64, f64)> {
    use std::io::BufRead;
    let path = dir.join("curves.jsonl");
    let file = std::fs::File::open(&path).map_err(|e| Error::io(&path, e))?;
    for (i, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.map_err(|e| Error::io(&path, e))?;
        if line.trim().is_empty() {
            continue;
        }
        let r = crate::output::export::parse_record(&line).map_err(|e| {
            Error::bad_input(
                &path,
                Some(crate::error::Location::Line(i as u64 + 1)),
                format!("not a curves.jsonl record: {e}"),
                "give the output directory of an `xsect run`",
            )
        })?;
        if r.slice == k {
            return Ok((DVec3::from_array(r.plane.normal), r.range[0], r.range[1]));
        }
    }
    Err(Error::usage(
        format!("slice {k} is not in {}", path.display()),
        "choose a slice index the run wrote (see its summary.json)",
    ))
}

/// Runs `xsect preview`.
pub fn main(args: &PreviewArgs) -> Result<Outcome> {
    let unit = LengthUnit::parse(&args.units)?;
    let source = crate::source::open(&args.input)?;
    let mut run_range = None;
    let (n, at, given_thickness) = match (args.slice, &args.run, args.at) {
        (Some(k), Some(dir), _) => {
            let (n, t0, t1) = slice_of_run(dir, k)?;
            run_range = Some((t0, t1));
            (n, (t0 + t1) / 2.0, Some(t1 - t0))
        }
        (_, _, Some(at)) => (parse_axis(&args.axis)?, at, args.thickness),
        _ => {
            return Err(Error::usage(
                "give --at T, or --slice K with --run OUTDIR",
                "e.g. xsect preview scan.las --at 10 --thickness 0.5",
            ))
        }
    };
    if !at.is_finite() {
        return Err(Error::usage("--at must be a finite number", "e.g. --at 10"));
    }
    let thickness = match given_thickness {
        Some(w) if w.is_finite() && w > 0.0 => w,
        Some(w) => {
            return Err(Error::usage(
                format!("--thickness {} must be a positive number", num(w)),
                "e.g. --thickness 0.5",
            ))
        }
        None => {
            let bounds = match source.info().bounds {
                Some(b) if !b.is_empty() => b,
                _ => source
                    .read(1 << 16, &mut |_| Ok(()))?
                    .bounds
                    .unwrap_or_else(Bounds::empty),
            };
            if bounds.is_empty() {
                return Err(Error::bad_input(
                    &args.input,
                    None,
                    "the cloud has no points",
                    "check the file",
                ));
            }
            if let Some(what) = bounds.overflow() {
                return Err(Error::bad_input(
                    &args.input,
                    None,
                    what,
                    "the file holds points with absurd coordinates (e.g. ±1e308): remove them, or give --thickness to preview a slab without them",
                ));
            }
            let (lo, hi) = extent_along(&bounds, n);
            let w = (hi - lo) / 100.0;
            if !w.is_finite() {
                return Err(Error::bad_input(
                    &args.input,
                    None,
                    format!("the cloud's extent along the axis, {lo:e} to {hi:e}, is not finite, so no default thickness exists"),
                    "give --thickness, or remove the points with absurd coordinates",
                ));
            }
            if w.is_nan() || w <= 0.0 {
                return Err(Error::usage(
                    "the cloud is flat along this axis, so no default thickness exists",
                    "give --thickness, or choose another --axis",
                ));
            }
            stderr_line(&format!(
                "xsect preview: thickness {} (1/100 of the extent along the axis)",
                num(w)
            ));
            w
        }
    };
    let (t0, t1) = run_range.unwrap_or((at - thickness / 2.0, at + thickness / 2.0));
    let frame = SliceFrame::new(n, at);
    let mut pts: Vec<DVec2> = Vec::new();
    let mut heights: Vec<f64> = Vec::new();
    let mut total = 0u64;
    source.read(1 << 16, &mut |chunk| {
        for p in chunk {
            total += 1;
            let t = p.dot(n);
            if t >= t0 && t < t1 {
                pts.push(frame.project(*p));
                heights.push(t - at);
            }
        }
        Ok(())
    })?;
    if let Some(what) = crate::run::plane_extent_overflow(&pts) {
        return Err(Error::bad_input(
            &args.input,
            None,
            format!("the slab t in [{}, {}): {what}", num(t0), num(t1)),
            "remove the points with absurd coordinates, or preview a slab without them",
        ));
    }
    let outline = extract_outline_slab(&pts, &heights, &ExtractParams::default());
    let record = SliceRecord::from_outline(
        args.slice.unwrap_or(0),
        &frame,
        [t0, t1],
        pts.len() as u64,
        &outline,
    );
    let step = pts.len().div_ceil(args.max_points.max(1)).max(1);
    let shown: Vec<DVec2> = pts.iter().step_by(step).copied().collect();
    let svg = render_slice(&record, &shown, unit)?;
    std::fs::write(&args.out, svg).map_err(|e| Error::io(&args.out, e))?;
    let holes = record.loops.iter().filter(|l| l.hole).count();
    stderr_line(&format!(
        "xsect preview: {} of {total} points in t in [{}, {}); {} loops ({holes} holes) -> {}",
        pts.len(),
        num(t0),
        num(t1),
        record.loops.len(),
        args.out.display()
    ));
    Ok(Outcome::Done)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_parse_and_normalise() {
        assert_eq!(parse_axis("Z").unwrap(), DVec3::Z);
        let a = parse_axis("0,3,4").unwrap();
        assert!((a - DVec3::new(0.0, 0.6, 0.8)).length() < 1e-15);
        assert!(parse_axis("0,0,0").is_err());
        assert!(parse_axis("up")
            .unwrap_err()
            .to_string()
            .contains("NX,NY,NZ"));
    }

    #[test]
    fn extent_of_a_box_along_a_diagonal() {
        let b = Bounds {
            min: [0.0; 3],
            max: [1.0; 3],
        };
        let (lo, hi) = extent_along(&b, DVec3::new(1.0, 1.0, 0.0).normalize());
        assert!(lo.abs() < 1e-15 && (hi - 2f64.sqrt()).abs() < 1e-12);
    }
}
