//! `svg/slice_000012.svg`: one drawing per slice, in the slice's plane
//! coordinates (u to the right, v up).
//!
//! Each drawing shows the slice's points (a bounded subsample, grey), the
//! feature points (black dots), each loop's spline as exact cubic Bézier
//! path segments (outer loops red, holes blue, holes carried over from
//! another slice purple, open loops dashed), a scale bar, and the slice
//! index and range `[t0, t1)` in the title.
//!
//! Each file is written whole (to a temporary name, then renamed), so a
//! resumed run simply rewrites the slices after the checkpoint.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::{DVec2, DVec3};

use super::cad::{cubic_chain, Curve3};
use super::spool::rename_into_place;
use super::units::LengthUnit;
use super::{invalid_loop, CurveSink, SinkState};
use crate::record::{LoopKind, SliceRecord};
use crate::{Error, Result};

/// Stroke colour of outer loops.
pub const OUTER_COLOUR: &str = "#d62728";
/// Stroke colour of holes.
pub const HOLE_COLOUR: &str = "#1f77b4";
/// Stroke colour of holes carried over from another slice (`carried` in the
/// record: not measured, or not all round, in this one).
pub const CARRIED_COLOUR: &str = "#9467bd";
/// Fill colour of the slice's points.
pub const POINT_COLOUR: &str = "#9a9a9a";

/// The file name of slice `i` inside the `svg/` directory.
pub fn slice_file_name(i: u64) -> String {
    format!("slice_{i:06}.svg")
}

/// The per-slice SVG writer (see the module doc).
pub struct SvgSink {
    dir: PathBuf,
    unit: LengthUnit,
}

impl SvgSink {
    /// Creates the directory `dir` (kept as is on resume).
    pub fn open(dir: &Path, unit: LengthUnit, _resume: Option<&SinkState>) -> Result<Self> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        Ok(SvgSink {
            dir: dir.to_path_buf(),
            unit,
        })
    }
}

/// One loop as drawn: its spline as a cubic Bézier chain and its feature
/// points, in plane coordinates.
struct Drawn {
    chain: Vec<DVec2>,
    feats: Vec<DVec2>,
    kind: LoopKind,
    closed: bool,
}

/// Renders one slice as an SVG document (see the module doc).
pub fn render_slice(
    record: &SliceRecord,
    preview_points: &[DVec2],
    unit: LengthUnit,
) -> Result<String> {
    let frame = record.plane.frame();
    let mut loops: Vec<Drawn> = Vec::new();
    for (li, l) in record.loops.iter().enumerate() {
        let curve = Curve3::from_loop(l).map_err(|e| invalid_loop(record, li, &e))?;
        let chain: Vec<DVec2> = cubic_chain(&curve)
            .into_iter()
            .map(|p| frame.project(p))
            .collect();
        let feats: Vec<DVec2> = l
            .feature_points
            .iter()
            .map(|p| frame.project(DVec3::from_array(*p)))
            .collect();
        loops.push(Drawn {
            chain,
            feats,
            kind: l.kind(),
            closed: l.closed,
        });
    }

    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    let all = loops
        .iter()
        .flat_map(|d| d.chain.iter().chain(d.feats.iter()))
        .chain(preview_points.iter())
        .filter(|p| p.is_finite());
    for p in all {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    if !lo.is_finite() || !hi.is_finite() {
        lo = DVec2::ZERO;
        hi = DVec2::ONE;
    }
    let ext = (hi - lo).max(DVec2::splat(((hi - lo).max_element() * 1e-3).max(1e-9)));
    let (margin, top) = (20.0, 46.0);
    let bottom = 44.0;
    let width = 800.0;
    let scale = ((width - 2.0 * margin) / ext.x).min(640.0 / ext.y);
    let draw_h = ext.y * scale;
    let height = (top + draw_h + bottom).ceil();
    let x = |p: DVec2| margin + (p.x - lo.x) * scale;
    let y = |p: DVec2| top + (hi.y - p.y) * scale;

    let holes = record.loops.iter().filter(|l| l.hole).count();
    let carried = loops
        .iter()
        .filter(|d| d.kind == LoopKind::CarriedHole)
        .count();
    let u = unit.short();
    let mut title = format!(
        "xsect slice {} \u{2014} t in [{}, {}) {u} \u{2014} {} points, {} loops ({} holes",
        record.slice,
        num(record.range[0]),
        num(record.range[1]),
        record.points,
        record.loops.len(),
        holes
    );
    if carried > 0 {
        let _ = write!(title, ", {carried} carried from other slices");
    }
    title.push(')');
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif">"#
    );
    let _ = writeln!(s, "<title>{}</title>", esc(&title));
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{margin}" y="18" font-size="14">{}</text>"#,
        esc(&title)
    );
    let _ = writeln!(
        s,
        r##"<text x="{margin}" y="36" font-size="11" fill="#555">plane u, v (u right, v up); origin ({}, {}, {}); normal ({}, {}, {})</text>"##,
        num(record.plane.origin[0]),
        num(record.plane.origin[1]),
        num(record.plane.origin[2]),
        num(record.plane.normal[0]),
        num(record.plane.normal[1]),
        num(record.plane.normal[2]),
    );
    if let Some(e) = &record.error {
        let _ = writeln!(
            s,
            r##"<text x="{margin}" y="{}" font-size="13" fill="#b00">extraction failed: {}</text>"##,
            top + 16.0,
            esc(e)
        );
    }
    // points: zero-length subpaths with round caps draw as dots
    if !preview_points.is_empty() {
        let _ = write!(
            s,
            r#"<path id="points" fill="none" stroke="{POINT_COLOUR}" stroke-width="2.2" stroke-linecap="round" d=""#
        );
        for p in preview_points.iter().filter(|p| p.is_finite()) {
            let _ = write!(s, "M{:.2} {:.2}h0", x(*p), y(*p));
        }
        s.push_str("\"/>\n");
    }
    for Drawn { feats, .. } in &loops {
        if feats.is_empty() {
            continue;
        }
        let _ = write!(
            s,
            r##"<path class="features" fill="none" stroke="#222" stroke-width="2.6" stroke-linecap="round" d=""##
        );
        for p in feats {
            let _ = write!(s, "M{:.2} {:.2}h0", x(*p), y(*p));
        }
        s.push_str("\"/>\n");
    }
    for (i, d) in loops.iter().enumerate() {
        let chain = &d.chain;
        let (class, colour) = match d.kind {
            LoopKind::Outer => ("outer", OUTER_COLOUR),
            LoopKind::Hole => ("hole", HOLE_COLOUR),
            LoopKind::CarriedHole => ("hole carried", CARRIED_COLOUR),
        };
        let dash = if d.closed {
            ""
        } else {
            r#" stroke-dasharray="6 4""#
        };
        let _ = write!(
            s,
            r#"<path class="{class}" data-loop="{i}" fill="none" stroke="{colour}" stroke-width="1.6"{dash} d="M{:.2} {:.2}"#,
            x(chain[0]),
            y(chain[0])
        );
        for c in chain[1..].chunks_exact(3) {
            let _ = write!(
                s,
                "C{:.2} {:.2} {:.2} {:.2} {:.2} {:.2}",
                x(c[0]),
                y(c[0]),
                x(c[1]),
                y(c[1]),
                x(c[2]),
                y(c[2])
            );
        }
        s.push_str("\"/>\n");
    }
    // scale bar: 1, 2 or 5 times a power of ten, at most a quarter of the width
    let bar = nice_length(ext.x / 4.0);
    let bx = margin;
    let by = height - 16.0;
    let bw = bar * scale;
    let _ = writeln!(
        s,
        r##"<g id="scale-bar" stroke="#000" stroke-width="1.5"><line x1="{bx:.2}" y1="{by:.2}" x2="{:.2}" y2="{by:.2}"/><line x1="{bx:.2}" y1="{:.2}" x2="{bx:.2}" y2="{:.2}"/><line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}"/></g>"##,
        bx + bw,
        by - 5.0,
        by + 5.0,
        bx + bw,
        by - 5.0,
        bx + bw,
        by + 5.0
    );
    let _ = writeln!(
        s,
        r#"<text x="{:.2}" y="{:.2}" font-size="12">{} {u}</text>"#,
        bx + bw + 8.0,
        by + 4.0,
        num(bar)
    );
    // legend
    let lx = width - 300.0;
    let _ = writeln!(
        s,
        r##"<g font-size="12"><line x1="{lx}" y1="{by}" x2="{}" y2="{by}" stroke="{OUTER_COLOUR}" stroke-width="2"/><text x="{}" y="{}">outer</text><line x1="{}" y1="{by}" x2="{}" y2="{by}" stroke="{HOLE_COLOUR}" stroke-width="2"/><text x="{}" y="{}">hole</text><circle cx="{}" cy="{by}" r="2" fill="#000"/><text x="{}" y="{}">feature</text><circle cx="{}" cy="{by}" r="1.5" fill="{POINT_COLOUR}"/><text x="{}" y="{}">points</text></g>"##,
        lx + 20.0,
        lx + 24.0,
        by + 4.0,
        lx + 70.0,
        lx + 90.0,
        lx + 94.0,
        by + 4.0,
        lx + 140.0,
        lx + 146.0,
        by + 4.0,
        lx + 205.0,
        lx + 211.0,
        by + 4.0,
    );
    if carried > 0 {
        let cx = lx - 130.0;
        let _ = writeln!(
            s,
            r#"<g font-size="12"><line x1="{cx}" y1="{by}" x2="{}" y2="{by}" stroke="{CARRIED_COLOUR}" stroke-width="2"/><text x="{}" y="{}">carried hole</text></g>"#,
            cx + 20.0,
            cx + 24.0,
            by + 4.0,
        );
    }
    s.push_str("</svg>\n");
    Ok(s)
}

/// The largest 1, 2 or 5 × 10^k not above `x` (x > 0).
fn nice_length(x: f64) -> f64 {
    if x.is_nan() || x <= 0.0 || !x.is_finite() {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&v| v <= x * (1.0 + 1e-12))
        .unwrap_or(p)
}

/// A short human-readable number (up to 6 significant digits).
fn num(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let digits = (6 - 1 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
    let s = format!("{x:.digits$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// Escapes text for XML.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

impl CurveSink for SvgSink {
    fn path(&self) -> &Path {
        &self.dir
    }

    fn write_slice(&mut self, record: &SliceRecord, preview_points: &[DVec2]) -> Result<()> {
        let doc = render_slice(record, preview_points, self.unit)?;
        let path = self.dir.join(slice_file_name(record.slice));
        let tmp = self
            .dir
            .join(format!(".{}.tmp", slice_file_name(record.slice)));
        std::fs::write(&tmp, doc).map_err(|e| Error::io(&tmp, e))?;
        rename_into_place(&tmp, &path)
    }

    fn checkpoint(&mut self) -> Result<SinkState> {
        Ok(SinkState::default())
    }

    fn finish(&mut self) -> Result<()> {
        Ok(())
    }

    fn wants_points(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_lengths_are_1_2_5_steps() {
        assert_eq!(nice_length(23.0), 20.0);
        assert_eq!(nice_length(7.0), 5.0);
        assert_eq!(nice_length(0.013), 0.01);
        assert_eq!(nice_length(100.0), 100.0);
    }

    #[test]
    fn numbers_are_short() {
        assert_eq!(num(12.5), "12.5");
        assert_eq!(num(0.000125), "0.000125");
        assert_eq!(num(-3.0), "-3");
        assert_eq!(num(123456.789), "123457");
    }
}
