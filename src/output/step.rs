//! `curves.step`: ISO 10303-21 exchange file, AP214 (automotive_design).
//!
//! * One `B_SPLINE_CURVE_WITH_KNOTS` per loop, world coordinates, exactly
//!   converted to the clamped form (see [`super::cad`]), `closed_curve` set
//!   for closed loops, named `slice 12 loop 0 outer|hole`.
//! * Per slice (with at least one loop): a `GEOMETRIC_CURVE_SET` named
//!   `slice 12` with that slice's curves, in its own
//!   `GEOMETRICALLY_BOUNDED_WIREFRAME_SHAPE_REPRESENTATION`, attached to the
//!   one product (`xsect`) by a `SHAPE_DEFINITION_REPRESENTATION`. Each slice
//!   is thus written with the slice, and nothing lists all curves at the end.
//! * Length unit: the input unit (`--units`, default mm) — SI units, or a
//!   conversion-based unit for inches and feet.
//!
//! Streaming: the file is written front to back into `curves.step.part`
//! and renamed over `curves.step` by `finish`, once the trailer is written
//! ([`super::spool::Staged`]): a failed or interrupted command never leaves
//! a truncated `curves.step`, nor replaces a previous one.
//!
//! No wall-clock time is written (the header's time stamp is fixed), so a
//! resumed run is byte-identical to an uninterrupted one.

use std::fmt::Write as _;
use std::path::Path;

use glam::DVec2;

use super::cad::{ascii_name, cad_form, knot_multiplicities, real, Curve3};
use super::spool::{decode_state, Staged};
use super::units::LengthUnit;
use super::{invalid_loop, CurveSink, SinkState};
use crate::record::SliceRecord;
use crate::Result;

/// Entity id of the product definition shape every slice attaches to.
const PDS: u64 = 9;
/// Entity id of the geometric representation context.
const CONTEXT: u64 = 20;
/// First id available to the slices.
const FIRST_SLICE_ID: u64 = 100;

#[derive(Debug, Clone, PartialEq, bincode::Encode, bincode::Decode)]
struct StepState {
    next_id: u64,
}

/// The STEP writer (see the module doc).
pub struct StepSink {
    out: Staged,
    st: StepState,
    buf: String,
}

impl StepSink {
    /// Starts `path` (streaming into `path.part`) with the header and the
    /// context entities, or resumes at a checkpoint.
    pub fn open(path: &Path, unit: LengthUnit, resume: Option<&SinkState>) -> Result<Self> {
        let st = match resume {
            Some(s) => decode_state(&s.state, path)?,
            None => StepState {
                next_id: FIRST_SLICE_ID,
            },
        };
        let mut out = Staged::open(path, resume.map(|s| s.bytes))?;
        if resume.is_none() {
            // a STEP string: ASCII, quotes doubled
            let name = path
                .file_name()
                .map(|n| ascii_name(&n.to_string_lossy(), 200).replace('\'', "''"))
                .unwrap_or_default();
            out.write(&preamble(&name, unit))?;
        }
        Ok(StepSink {
            out,
            st,
            buf: String::new(),
        })
    }

    fn id(&mut self) -> u64 {
        let i = self.st.next_id;
        self.st.next_id += 1;
        i
    }

    fn curve(&mut self, c: &Curve3, closed: bool, name: &str) -> u64 {
        let mut pts = Vec::with_capacity(c.control_points.len());
        for p in &c.control_points {
            let id = self.id();
            let _ = writeln!(
                self.buf,
                "#{id}=CARTESIAN_POINT('',({},{},{}));",
                real(p.x),
                real(p.y),
                real(p.z)
            );
            pts.push(id);
        }
        let (values, mults) = knot_multiplicities(&c.knots);
        let id = self.id();
        let _ = writeln!(
            self.buf,
            "#{id}=B_SPLINE_CURVE_WITH_KNOTS('{name}',{},({}),.UNSPECIFIED.,{},.F.,({}),({}),.UNSPECIFIED.);",
            c.degree,
            join(pts.iter().map(|i| format!("#{i}"))),
            if closed { ".T." } else { ".F." },
            join(mults.iter().map(|m| m.to_string())),
            join(values.iter().map(|v| real(*v))),
        );
        id
    }
}

fn join(items: impl Iterator<Item = String>) -> String {
    items.collect::<Vec<_>>().join(",")
}

/// The header section and the fixed entities #1..#99: application context,
/// product, units and the representation context.
fn preamble(file_name: &str, unit: LengthUnit) -> String {
    let mut s = String::new();
    s.push_str("ISO-10303-21;\nHEADER;\n");
    s.push_str("FILE_DESCRIPTION(('xsect cross-section curves'),'2;1');\n");
    let _ = writeln!(
        s,
        "FILE_NAME('{file_name}','1970-01-01T00:00:00',(''),(''),'xsect {}','xsect','');",
        env!("CARGO_PKG_VERSION")
    );
    s.push_str("FILE_SCHEMA(('AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }'));\nENDSEC;\nDATA;\n");
    s.push_str(
        "#1=APPLICATION_CONTEXT('core data for automotive mechanical design processes');\n\
         #2=APPLICATION_PROTOCOL_DEFINITION('international standard','automotive_design',2000,#1);\n\
         #3=PRODUCT_CONTEXT('',#1,'mechanical');\n\
         #4=PRODUCT_DEFINITION_CONTEXT('part definition',#1,'design');\n\
         #5=PRODUCT('xsect','xsect cross-section curves','',(#3));\n\
         #6=PRODUCT_RELATED_PRODUCT_CATEGORY('part',$,(#5));\n\
         #7=PRODUCT_DEFINITION_FORMATION('','',#5);\n\
         #8=PRODUCT_DEFINITION('design','',#7,#4);\n\
         #9=PRODUCT_DEFINITION_SHAPE('','',#8);\n",
    );
    let length = match unit.step_si_prefix() {
        Some(prefix) => {
            let _ = writeln!(
                s,
                "#10=(LENGTH_UNIT()NAMED_UNIT(*)SI_UNIT({prefix},.METRE.));"
            );
            10
        }
        None => {
            let (name, factor) = match unit {
                LengthUnit::Foot => ("FOOT", 304.8),
                _ => ("INCH", 25.4),
            };
            let _ = writeln!(
                s,
                "#10=(LENGTH_UNIT()NAMED_UNIT(*)SI_UNIT(.MILLI.,.METRE.));\n\
                 #14=LENGTH_MEASURE_WITH_UNIT(LENGTH_MEASURE({}),#10);\n\
                 #15=DIMENSIONAL_EXPONENTS(1.,0.,0.,0.,0.,0.,0.);\n\
                 #16=(CONVERSION_BASED_UNIT('{name}',#14)LENGTH_UNIT()NAMED_UNIT(#15));",
                real(factor)
            );
            16
        }
    };
    let _ = writeln!(
        s,
        "#11=(NAMED_UNIT(*)PLANE_ANGLE_UNIT()SI_UNIT($,.RADIAN.));\n\
         #12=(NAMED_UNIT(*)SI_UNIT($,.STERADIAN.)SOLID_ANGLE_UNIT());\n\
         #13=UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE(1.E-07),#{length},'distance_accuracy_value','confusion accuracy');\n\
         #{CONTEXT}=(GEOMETRIC_REPRESENTATION_CONTEXT(3)GLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT((#13))GLOBAL_UNIT_ASSIGNED_CONTEXT((#{length},#11,#12))REPRESENTATION_CONTEXT('xsect','3D'));"
    );
    s
}

impl CurveSink for StepSink {
    /// The temporary (`curves.step.part`) while the file is written,
    /// `curves.step` once finished.
    fn path(&self) -> &Path {
        self.out.path()
    }

    fn write_slice(&mut self, record: &SliceRecord, _preview_points: &[DVec2]) -> Result<()> {
        if record.loops.is_empty() {
            return Ok(());
        }
        self.buf.clear();
        let mut curves = Vec::with_capacity(record.loops.len());
        for (li, l) in record.loops.iter().enumerate() {
            let curve = Curve3::from_loop(l).map_err(|e| invalid_loop(record, li, &e))?;
            let (c, closed) = cad_form(&curve);
            let kind = if l.hole { "hole" } else { "outer" };
            let name = format!("slice {} loop {li} {kind}", record.slice);
            curves.push(self.curve(&c, closed, &name));
        }
        let set = self.id();
        let rep = self.id();
        let sdr = self.id();
        let _ = writeln!(
            self.buf,
            "#{set}=GEOMETRIC_CURVE_SET('slice {}',({}));\n\
             #{rep}=GEOMETRICALLY_BOUNDED_WIREFRAME_SHAPE_REPRESENTATION('slice {}',(#{set}),#{CONTEXT});\n\
             #{sdr}=SHAPE_DEFINITION_REPRESENTATION(#{PDS},#{rep});",
            record.slice,
            join(curves.iter().map(|i| format!("#{i}"))),
            record.slice,
        );
        let text = std::mem::take(&mut self.buf);
        self.out.write(&text)?;
        self.buf = text;
        Ok(())
    }

    fn checkpoint(&mut self) -> Result<SinkState> {
        self.out.checkpoint(&self.st)
    }

    fn finish(&mut self) -> Result<()> {
        self.out.write("ENDSEC;\nEND-ISO-10303-21;\n")?;
        self.out.finish()
    }

    fn discard(&mut self) {
        self.out.discard();
    }
}
