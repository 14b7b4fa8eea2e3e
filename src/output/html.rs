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
//! file small and exact to about 1e-7 of the model size; a relative
//! coordinate beyond the single-precision range (about 3.4e38: a cloud
//! spanning more than that, or rounding noise of coordinates near 1e300) is
//! written in double precision instead, so every number in the page is a
//! finite JavaScript number (never `inf` or `NaN`). A value that is not
//! finite at all is refused with an error naming the slice.
//!
//! The page streams into `curves.html.part`, renamed over `curves.html` by
//! `finish` ([`super::spool::Staged`]): a failed or interrupted command
//! never leaves a page without its viewer under the final name, nor
//! replaces a previous one.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::{DVec2, DVec3};

use super::cad::{cubic_chain, Curve3};
use super::spool::{decode_state, Staged};
use super::units::LengthUnit;
use super::{invalid_loop, CurveSink, SinkState};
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
    out: Staged,
    st: HtmlState,
    buf: String,
}

impl HtmlSink {
    /// Starts `path` (streaming into `path.part`) with the page head, or
    /// resumes at a checkpoint.
    pub fn open(path: &Path, unit: LengthUnit, resume: Option<&SinkState>) -> Result<Self> {
        let st = match resume {
            Some(s) => decode_state(&s.state, path)?,
            None => HtmlState { offset: None },
        };
        let mut out = Staged::open(path, resume.map(|s| s.bytes))?;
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

/// A coordinate as JavaScript source: in single precision (the shortest
/// form that reads back) when it is within the single-precision range, else
/// in double precision (the shortest form that reads back; e.g. `-4e38`).
/// `None` for a value that is not finite (no JavaScript literal).
fn js(x: f64) -> Option<String> {
    if !x.is_finite() {
        return None;
    }
    let single = x as f32;
    Some(if single.is_finite() {
        format!("{single:?}")
    } else {
        format!("{x:?}")
    })
}

/// Why a slice cannot be written into the page.
enum Unwritable {
    /// The loop with this index has an invalid B-spline (the text says why).
    Invalid(usize, String),
    /// This value (described by the text) is not a finite number.
    NotFinite(&'static str, f64),
}

/// Appends `values` to `b` as comma-separated JavaScript numbers ([`js`]),
/// a comma first unless `first`; a value that is not finite is refused as
/// `what`.
fn push_js(
    b: &mut String,
    first: bool,
    values: &[f64],
    what: &'static str,
) -> std::result::Result<(), Unwritable> {
    for (i, &x) in values.iter().enumerate() {
        if i > 0 || !first {
            b.push(',');
        }
        b.push_str(&js(x).ok_or(Unwritable::NotFinite(what, x))?);
    }
    Ok(())
}

impl HtmlSink {
    /// Appends slice `record`'s block to `b`, its coordinates relative to
    /// `offset`; with `first`, the `XO` line that sets the offset before it.
    fn render(
        b: &mut String,
        record: &SliceRecord,
        preview_points: &[DVec2],
        offset: DVec3,
        first: bool,
    ) -> std::result::Result<(), Unwritable> {
        let exact = [
            &record.range[..],
            &record.plane.origin[..],
            &record.plane.u[..],
            &record.plane.v[..],
        ];
        if let Some(&x) = exact.iter().copied().flatten().find(|x| !x.is_finite()) {
            return Err(Unwritable::NotFinite("the slice's plane or range", x));
        }
        let origin = DVec3::from_array(record.plane.origin);
        if first {
            let _ = writeln!(
                b,
                "<script>XO=[{},{},{}]</script>",
                origin.x, origin.y, origin.z
            );
        }
        let _ = write!(
            b,
            "<script>XS.push({{s:{},r:[{},{}],o:[",
            record.slice, record.range[0], record.range[1],
        );
        let o = origin - offset;
        push_js(
            b,
            true,
            &o.to_array(),
            "the plane origin relative to the first slice's",
        )?;
        let [u, v] = [record.plane.u, record.plane.v];
        let _ = write!(
            b,
            "],u:[{},{},{}],v:[{},{},{}],L:[",
            u[0], u[1], u[2], v[0], v[1], v[2],
        );
        for (li, l) in record.loops.iter().enumerate() {
            let curve = Curve3::from_loop(l).map_err(|e| Unwritable::Invalid(li, e))?;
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
                let what = "a curve coordinate relative to the first slice's origin";
                push_js(b, i == 0, &q.to_array(), what)?;
            }
            b.push_str("]}");
        }
        b.push_str("],P:[");
        for (i, p) in preview_points.iter().filter(|p| p.is_finite()).enumerate() {
            push_js(b, i == 0, &[p.x, p.y], "a preview point")?;
        }
        b.push_str("]})</script>\n");
        Ok(())
    }
}

impl CurveSink for HtmlSink {
    /// The temporary (`curves.html.part`) while the page is written,
    /// `curves.html` once finished.
    fn path(&self) -> &Path {
        self.out.path()
    }

    fn write_slice(&mut self, record: &SliceRecord, preview_points: &[DVec2]) -> Result<()> {
        if record.loops.is_empty() && preview_points.is_empty() {
            return Ok(());
        }
        let (offset, first) = match self.st.offset {
            Some(o) => (DVec3::from_array(o), false),
            None => (DVec3::from_array(record.plane.origin), true),
        };
        let mut b = std::mem::take(&mut self.buf);
        b.clear();
        let result = match Self::render(&mut b, record, preview_points, offset, first) {
            Ok(()) => self.out.write(&b),
            Err(Unwritable::Invalid(li, e)) => Err(invalid_loop(record, li, &e)),
            Err(Unwritable::NotFinite(what, x)) => Err(Error::usage(
                format!(
                    "{}: slice {}: {what} is {x}, not a finite number: the HTML viewer cannot draw it (the coordinates overflow)",
                    self.path.display(),
                    record.slice
                ),
                "the cloud holds points with absurd coordinates (near ±1e308): remove them from the input, or leave html out of the formats",
            )),
        };
        self.buf = b;
        result?;
        if first {
            self.st.offset = Some(record.plane.origin);
        }
        Ok(())
    }

    fn checkpoint(&mut self) -> Result<SinkState> {
        self.out.checkpoint(&self.st)
    }

    fn finish(&mut self) -> Result<()> {
        self.out.write("<script>\n")?;
        self.out.write(VIEWER_JS)?;
        self.out.write("</script>\n</body></html>\n")?;
        self.out.finish()
    }

    fn discard(&mut self) {
        self.out.discard();
    }

    fn wants_points(&self) -> bool {
        true
    }
}
