//! `curves.html`: one self-contained page showing every curve in 3D.
//!
//! No network and no libraries: a canvas 2D viewer with its own orthographic
//! projection (inline JavaScript, `viewer.js`), so each cubic Bézier segment
//! of a loop projects exactly to a canvas `bezierCurveTo`. Drag rotates,
//! shift-drag or right-drag pans, the wheel zooms, hovering a curve shows its
//! slice index and range, and a selector plus a check box shows the points of
//! one slice. Outer loops are red, holes blue, holes carried over from
//! another slice purple, the hovered slice orange.
//!
//! Streaming: the page head is written at once, then one small
//! `<script>XS.push({...})</script>` block per slice as it arrives (curves
//! as cubic Bézier chains, points as plane coordinates), and the viewer
//! script and the closing tags in `finish`. Coordinates are written relative
//! to the first slice's origin (`XO`) with single precision, which keeps the
//! file small and exact to about 1e-7 of the model size.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::{DVec2, DVec3};

use super::cad::{cubic_chain, Curve3};
use super::spool::{decode_state, Spool};
use super::units::LengthUnit;
use super::{CurveSink, SinkState};
use crate::record::SliceRecord;
use crate::{Error, Result};

/// The viewer script, appended by `finish`.
const VIEWER_JS: &str = include_str!("viewer.js");

#[derive(Debug, Clone, PartialEq, bincode::Encode, bincode::Decode)]
struct HtmlState {
    /// The coordinate offset, set by the first slice written.
    offset: Option<[f64; 3]>,
}

/// The HTML viewer writer (see the module doc).
pub struct HtmlSink {
    path: PathBuf,
    out: Spool,
    st: HtmlState,
    buf: String,
}

impl HtmlSink {
    /// Creates `path` and writes the page head, or resumes at a checkpoint.
    pub fn open(path: &Path, unit: LengthUnit, resume: Option<&SinkState>) -> Result<Self> {
        let st = match resume {
            Some(s) => decode_state(&s.state, path)?,
            None => HtmlState { offset: None },
        };
        let mut out = Spool::open(path, resume.map(|s| s.bytes))?;
        if resume.is_none() {
            out.write(&head(unit))?;
        }
        Ok(HtmlSink {
            path: path.to_path_buf(),
            out,
            st,
            buf: String::new(),
        })
    }
}

fn head(unit: LengthUnit) -> String {
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>xsect curves</title>
<style>
html,body{{margin:0;height:100%;font:13px sans-serif;overflow:hidden}}
#view{{position:absolute;left:0;top:34px;width:100%;height:calc(100% - 34px);cursor:grab}}
#bar{{position:absolute;left:0;top:0;right:0;height:34px;display:flex;gap:8px;align-items:center;padding:0 8px;background:#f2f2f2;border-bottom:1px solid #ccc}}
#tip{{position:fixed;display:none;background:#222;color:#fff;padding:3px 6px;border-radius:3px;pointer-events:none;white-space:nowrap}}
#err{{color:#b00}}
</style>
<script>
window.XS=[];window.XU="{}";window.XO=null;
window.addEventListener("error",function(e){{var d=document.getElementById("err");var m="error: "+e.message;if(d)d.textContent+=m+" ";document.documentElement.setAttribute("data-xsect-error",m);}});
</script>
</head><body>
<div id="bar"><b>xsect</b>
<button id="v-iso">3D</button><button id="v-top">top</button><button id="v-front">front</button><button id="v-side">side</button>
<label><input type="checkbox" id="pts"> points of</label><select id="slice"></select>
<span id="status">loading…</span><span id="err"></span></div>
<canvas id="view"></canvas><div id="tip"></div>
"#,
        unit.short()
    )
}

/// A coordinate in single precision, the shortest form JavaScript reads back.
fn js(x: f64) -> String {
    format!("{:?}", x as f32)
}

impl CurveSink for HtmlSink {
    fn path(&self) -> &Path {
        &self.path
    }

    fn write_slice(&mut self, record: &SliceRecord, preview_points: &[DVec2]) -> Result<()> {
        if record.loops.is_empty() && preview_points.is_empty() {
            return Ok(());
        }
        self.buf.clear();
        let origin = DVec3::from_array(record.plane.origin);
        let offset = match self.st.offset {
            Some(o) => DVec3::from_array(o),
            None => {
                self.st.offset = Some(record.plane.origin);
                let _ = writeln!(
                    self.buf,
                    "<script>XO=[{},{},{}]</script>",
                    origin.x, origin.y, origin.z
                );
                origin
            }
        };
        let b = &mut self.buf;
        let o = origin - offset;
        let _ = write!(
            b,
            "<script>XS.push({{s:{},r:[{},{}],o:[{},{},{}],u:[{},{},{}],v:[{},{},{}],L:[",
            record.slice,
            record.range[0],
            record.range[1],
            js(o.x),
            js(o.y),
            js(o.z),
            record.plane.u[0],
            record.plane.u[1],
            record.plane.u[2],
            record.plane.v[0],
            record.plane.v[1],
            record.plane.v[2],
        );
        for (li, l) in record.loops.iter().enumerate() {
            let curve = Curve3::from_loop(l).map_err(|e| {
                Error::usage(
                    format!("slice {} loop {li}: invalid B-spline: {e}", record.slice),
                    "the record is malformed; check curves.jsonl with the validator",
                )
            })?;
            if li > 0 {
                b.push(',');
            }
            let _ = write!(b, "{{h:{},", u8::from(l.hole));
            if l.carried.is_some() {
                b.push_str("c:1,");
            }
            b.push_str("b:[");
            for (i, p) in cubic_chain(&curve).iter().enumerate() {
                let q = *p - offset;
                if i > 0 {
                    b.push(',');
                }
                let _ = write!(b, "{},{},{}", js(q.x), js(q.y), js(q.z));
            }
            b.push_str("]}");
        }
        b.push_str("],P:[");
        for (i, p) in preview_points.iter().filter(|p| p.is_finite()).enumerate() {
            if i > 0 {
                b.push(',');
            }
            let _ = write!(b, "{},{}", js(p.x), js(p.y));
        }
        b.push_str("]})</script>\n");
        let text = std::mem::take(&mut self.buf);
        self.out.write(&text)?;
        self.buf = text;
        Ok(())
    }

    fn checkpoint(&mut self) -> Result<SinkState> {
        self.out.checkpoint(&self.st)
    }

    fn finish(&mut self) -> Result<()> {
        self.out.write("<script>\n")?;
        self.out.write(VIEWER_JS)?;
        self.out.write("</script>\n</body></html>\n")?;
        self.out.sync()
    }

    fn wants_points(&self) -> bool {
        true
    }
}
