//! `curves.dxf`: ASCII DXF, AutoCAD 2000 (AC1015).
//!
//! * One `SPLINE` per loop, in world coordinates, exactly converted to the
//!   clamped form (see [`super::cad`]); flags: closed (1) and planar (8) with
//!   the slice normal as extrusion direction. The periodic flag (2) is not
//!   set: the knot vector is written clamped, which every reader evaluates
//!   alike.
//! * Layers: `SLICE_000012` holds every loop of slice 12. Outer loops have
//!   colour 1 (red), holes colour 5 (blue), holes carried over from another
//!   slice (not measured in this one; `carried` in the record) colour 30
//!   (orange).
//! * With [`OutputOptions::feature_polylines`], each loop's feature points as a
//!   closed 3D `POLYLINE` on layer `FEATURES` (colour 8, grey).
//!
//! Streaming: the entities go to `curves.dxf.part` as slices arrive; the
//! header (handle seed, extents) and the layer table are only known at the
//! end, so `finish` writes them and copies the entities after them. Layers are
//! declared for every slice index between the first and the last seen, so
//! nothing per slice is kept in memory.

use std::path::{Path, PathBuf};

use glam::{DVec2, DVec3};

use super::cad::{cad_form, real, Curve3};
use super::spool::{decode_state, discard_files, rename_into_place, with_suffix, Spool};
use super::units::LengthUnit;
use super::{invalid_loop, CurveSink, OutputOptions, SinkState};
use crate::record::{LoopKind, SliceRecord};
use crate::{Error, Result};

/// First handle given to entities; the fixed table/block handles are below it.
const FIRST_ENTITY_HANDLE: u64 = 0x100;
/// Handle of the `*Model_Space` block record, owner of every entity.
const MODEL_SPACE: u64 = 0x1F;
/// Colour of outer loops (red).
pub const OUTER_COLOUR: u32 = 1;
/// Colour of holes (blue).
pub const HOLE_COLOUR: u32 = 5;
/// Colour of holes carried over from another slice (orange).
pub const CARRIED_COLOUR: u32 = 30;
/// Colour of feature polylines (grey).
pub const FEATURE_COLOUR: u32 = 8;
/// The layer of the feature polylines.
pub const FEATURE_LAYER: &str = "FEATURES";

/// The layer name of slice `i`.
pub fn slice_layer(i: u64) -> String {
    format!("SLICE_{i:06}")
}

/// Counters carried across a resume.
#[derive(Debug, Clone, Default, PartialEq, bincode::Encode, bincode::Decode)]
struct DxfState {
    next_handle: u64,
    /// First and last slice index seen (None before the first slice).
    slices: Option<(u64, u64)>,
    /// Extents of every control point written.
    ext_min: [f64; 3],
    ext_max: [f64; 3],
}

/// The DXF writer (see the module doc).
pub struct DxfSink {
    path: PathBuf,
    entities: Spool,
    st: DxfState,
    unit: LengthUnit,
    features: bool,
    buf: String,
    finished: bool,
}

impl DxfSink {
    /// Starts `path` (spooling entities to `path.part`), or resumes it.
    pub fn open(path: &Path, options: &OutputOptions, resume: Option<&SinkState>) -> Result<Self> {
        let unit = LengthUnit::parse(&options.units)?;
        let spool_path = with_suffix(path, ".part");
        let st = match resume {
            Some(s) => {
                let st: DxfState = decode_state(&s.state, path)?;
                if st.slices.is_some_and(|(first, last)| first > last) {
                    return Err(Error::Resume {
                        what: format!(
                            "the checkpoint of {} is damaged (its first slice is after its last)",
                            path.display()
                        ),
                        hint: "rerun with --force to start over".into(),
                    });
                }
                st
            }
            None => DxfState {
                next_handle: FIRST_ENTITY_HANDLE,
                slices: None,
                ext_min: [f64::INFINITY; 3],
                ext_max: [f64::NEG_INFINITY; 3],
            },
        };
        if resume.is_some() && !spool_path.exists() && path.exists() {
            // a crash after `finish` removed the spool but before the run
            // recorded that it was done: take the entities back from the file
            respool_entities(path, &spool_path)?;
        }
        let entities = Spool::open(&spool_path, resume.map(|s| s.bytes))?;
        Ok(DxfSink {
            path: path.to_path_buf(),
            entities,
            st,
            unit,
            features: options.feature_polylines,
            buf: String::new(),
            finished: false,
        })
    }

    fn handle(&mut self) -> u64 {
        let h = self.st.next_handle;
        self.st.next_handle += 1;
        h
    }

    fn point(buf: &mut String, code: u32, p: DVec3) {
        tag(buf, code, &real(p.x));
        tag(buf, code + 10, &real(p.y));
        tag(buf, code + 20, &real(p.z));
    }

    fn spline(&mut self, c: &Curve3, closed: bool, normal: DVec3, layer: &str, colour: u32) {
        let h = self.handle();
        let b = &mut self.buf;
        tag(b, 0, "SPLINE");
        tag(b, 5, &format!("{h:X}"));
        tag(b, 330, &format!("{MODEL_SPACE:X}"));
        tag(b, 100, "AcDbEntity");
        tag(b, 8, layer);
        tag(b, 62, &colour.to_string());
        tag(b, 100, "AcDbSpline");
        Self::point(b, 210, normal);
        let flags = 8 + u32::from(closed);
        tag(b, 70, &flags.to_string());
        tag(b, 71, &c.degree.to_string());
        tag(b, 72, &c.knots.len().to_string());
        tag(b, 73, &c.control_points.len().to_string());
        tag(b, 74, "0");
        tag(b, 42, "0.0000000001");
        tag(b, 43, "0.0000000001");
        for k in &c.knots {
            tag(b, 40, &real(*k));
        }
        for p in &c.control_points {
            Self::point(b, 10, *p);
        }
        for p in &c.control_points {
            for i in 0..3 {
                self.st.ext_min[i] = self.st.ext_min[i].min(p[i]);
                self.st.ext_max[i] = self.st.ext_max[i].max(p[i]);
            }
        }
    }

    fn polyline(&mut self, points: &[[f64; 3]]) {
        let h = self.handle();
        let hs = format!("{h:X}");
        {
            let b = &mut self.buf;
            tag(b, 0, "POLYLINE");
            tag(b, 5, &hs);
            tag(b, 330, &format!("{MODEL_SPACE:X}"));
            tag(b, 100, "AcDbEntity");
            tag(b, 8, FEATURE_LAYER);
            tag(b, 62, &FEATURE_COLOUR.to_string());
            tag(b, 100, "AcDb3dPolyline");
            tag(b, 66, "1");
            Self::point(b, 10, DVec3::ZERO);
            tag(b, 70, "9");
        }
        for p in points {
            let vh = self.handle();
            let b = &mut self.buf;
            tag(b, 0, "VERTEX");
            tag(b, 5, &format!("{vh:X}"));
            tag(b, 330, &hs);
            tag(b, 100, "AcDbEntity");
            tag(b, 8, FEATURE_LAYER);
            tag(b, 100, "AcDbVertex");
            tag(b, 100, "AcDb3dPolylineVertex");
            Self::point(b, 10, DVec3::from_array(*p));
            tag(b, 70, "32");
        }
        let sh = self.handle();
        let b = &mut self.buf;
        tag(b, 0, "SEQEND");
        tag(b, 5, &format!("{sh:X}"));
        tag(b, 330, &hs);
        tag(b, 100, "AcDbEntity");
        tag(b, 8, FEATURE_LAYER);
    }

    fn header(&self, next_handle: u64) -> String {
        let mut b = String::new();
        let (lo, hi) = if self.st.ext_min[0].is_finite() {
            (self.st.ext_min, self.st.ext_max)
        } else {
            ([0.0; 3], [0.0; 3])
        };
        tag(&mut b, 0, "SECTION");
        tag(&mut b, 2, "HEADER");
        tag(&mut b, 9, "$ACADVER");
        tag(&mut b, 1, "AC1015");
        tag(&mut b, 9, "$DWGCODEPAGE");
        tag(&mut b, 3, "ANSI_1252");
        tag(&mut b, 9, "$INSBASE");
        Self::point(&mut b, 10, DVec3::ZERO);
        tag(&mut b, 9, "$EXTMIN");
        Self::point(&mut b, 10, DVec3::from_array(lo));
        tag(&mut b, 9, "$EXTMAX");
        Self::point(&mut b, 10, DVec3::from_array(hi));
        tag(&mut b, 9, "$HANDSEED");
        tag(&mut b, 5, &format!("{next_handle:X}"));
        let (insunits, metric) = match self.unit {
            LengthUnit::Inch => (1, 0),
            LengthUnit::Foot => (2, 0),
            LengthUnit::Millimetre => (4, 1),
            LengthUnit::Centimetre => (5, 1),
            LengthUnit::Metre => (6, 1),
            LengthUnit::Kilometre => (7, 1),
            LengthUnit::Micrometre => (13, 1),
        };
        tag(&mut b, 9, "$INSUNITS");
        tag(&mut b, 70, &insunits.to_string());
        tag(&mut b, 9, "$MEASUREMENT");
        tag(&mut b, 70, &metric.to_string());
        tag(&mut b, 0, "ENDSEC");
        tag(&mut b, 0, "SECTION");
        tag(&mut b, 2, "CLASSES");
        tag(&mut b, 0, "ENDSEC");
        b
    }

    /// How many layers get a handle after every entity's: the feature
    /// layer, if any, and one per slice.
    fn layer_handles(&self) -> u64 {
        u64::from(self.features) + self.st.slices.map_or(0, |(first, last)| last - first + 1)
    }

    /// Writes the TABLES and BLOCKS sections to `out`, a piece at a time
    /// (one layer per slice: millions of slices must not become one string
    /// in memory); the [`DxfSink::layer_handles`] layer handles are
    /// allocated from `next` (after every entity).
    fn write_tables(&self, mut next: u64, out: &mut Spool) -> Result<()> {
        let mut b = String::new();
        let table = |b: &mut String, name: &str, h: u64, count: usize| {
            tag(b, 0, "TABLE");
            tag(b, 2, name);
            tag(b, 5, &format!("{h:X}"));
            tag(b, 330, "0");
            tag(b, 100, "AcDbSymbolTable");
            tag(b, 70, &count.to_string());
        };
        let entry = |b: &mut String, kind: &str, h: u64, owner: u64, sub: &str, name: &str| {
            tag(b, 0, kind);
            tag(
                b,
                if kind == "DIMSTYLE" { 105 } else { 5 },
                &format!("{h:X}"),
            );
            tag(b, 330, &format!("{owner:X}"));
            tag(b, 100, "AcDbSymbolTableRecord");
            tag(b, 100, sub);
            tag(b, 2, name);
            tag(b, 70, "0");
        };
        tag(&mut b, 0, "SECTION");
        tag(&mut b, 2, "TABLES");
        // VPORT
        table(&mut b, "VPORT", 0x8, 1);
        entry(
            &mut b,
            "VPORT",
            0x29,
            0x8,
            "AcDbViewportTableRecord",
            "*Active",
        );
        let (lo, hi) = if self.st.ext_min[0].is_finite() {
            (self.st.ext_min, self.st.ext_max)
        } else {
            ([0.0; 3], [1.0; 3])
        };
        let centre = [(lo[0] + hi[0]) * 0.5, (lo[1] + hi[1]) * 0.5];
        let height = ((hi[1] - lo[1]).max(hi[0] - lo[0]) * 1.1).max(1e-9);
        for (code, v) in [
            (10, 0.0),
            (20, 0.0),
            (11, 1.0),
            (21, 1.0),
            (12, centre[0]),
            (22, centre[1]),
            (13, 0.0),
            (23, 0.0),
            (14, 1.0),
            (24, 1.0),
            (15, 1.0),
            (25, 1.0),
            (16, 0.0),
            (26, 0.0),
            (36, 1.0),
            (17, 0.0),
            (27, 0.0),
            (37, 0.0),
            (40, height),
            (41, 1.5),
            (42, 50.0),
        ] {
            tag(&mut b, code, &real(v));
        }
        tag(&mut b, 0, "ENDTAB");
        // LTYPE
        table(&mut b, "LTYPE", 0x5, 3);
        for (h, name) in [(0x14, "ByBlock"), (0x15, "ByLayer"), (0x16, "Continuous")] {
            entry(&mut b, "LTYPE", h, 0x5, "AcDbLinetypeTableRecord", name);
            tag(
                &mut b,
                3,
                if name == "Continuous" {
                    "Solid line"
                } else {
                    ""
                },
            );
            tag(&mut b, 72, "65");
            tag(&mut b, 73, "0");
            tag(&mut b, 40, "0.0");
        }
        tag(&mut b, 0, "ENDTAB");
        // LAYER
        table(&mut b, "LAYER", 0x2, 1 + self.layer_handles() as usize);
        let layer = |b: &mut String, h: u64, name: &str, colour: u32| {
            entry(b, "LAYER", h, 0x2, "AcDbLayerTableRecord", name);
            tag(b, 62, &colour.to_string());
            tag(b, 6, "Continuous");
            tag(b, 370, "-3");
            tag(b, 390, "F");
        };
        layer(&mut b, 0x10, "0", 7);
        if self.features {
            layer(&mut b, next, FEATURE_LAYER, FEATURE_COLOUR);
            next += 1;
        }
        if let Some((first, last)) = self.st.slices {
            for i in first..=last {
                layer(&mut b, next, &slice_layer(i), 7);
                next += 1;
                if b.len() >= 1 << 16 {
                    out.write(&b)?;
                    b.clear();
                }
            }
        }
        tag(&mut b, 0, "ENDTAB");
        // STYLE
        table(&mut b, "STYLE", 0x3, 1);
        entry(
            &mut b,
            "STYLE",
            0x11,
            0x3,
            "AcDbTextStyleTableRecord",
            "Standard",
        );
        for (code, v) in [
            (40, "0.0"),
            (41, "1.0"),
            (50, "0.0"),
            (71, "0"),
            (42, "2.5"),
        ] {
            tag(&mut b, code, v);
        }
        tag(&mut b, 3, "txt");
        tag(&mut b, 4, "");
        tag(&mut b, 0, "ENDTAB");
        table(&mut b, "VIEW", 0x6, 0);
        tag(&mut b, 0, "ENDTAB");
        table(&mut b, "UCS", 0x7, 0);
        tag(&mut b, 0, "ENDTAB");
        table(&mut b, "APPID", 0x9, 1);
        entry(&mut b, "APPID", 0x12, 0x9, "AcDbRegAppTableRecord", "ACAD");
        tag(&mut b, 0, "ENDTAB");
        // DIMSTYLE
        tag(&mut b, 0, "TABLE");
        tag(&mut b, 2, "DIMSTYLE");
        tag(&mut b, 5, "A");
        tag(&mut b, 330, "0");
        tag(&mut b, 100, "AcDbSymbolTable");
        tag(&mut b, 70, "1");
        tag(&mut b, 100, "AcDbDimStyleTable");
        tag(&mut b, 71, "0");
        entry(
            &mut b,
            "DIMSTYLE",
            0x27,
            0xA,
            "AcDbDimStyleTableRecord",
            "Standard",
        );
        tag(&mut b, 0, "ENDTAB");
        // BLOCK_RECORD
        table(&mut b, "BLOCK_RECORD", 0x1, 2);
        for (h, name, layout) in [(0x1F, "*Model_Space", 0x22), (0x1B, "*Paper_Space", 0x1E)] {
            tag(&mut b, 0, "BLOCK_RECORD");
            tag(&mut b, 5, &format!("{h:X}"));
            tag(&mut b, 330, "1");
            tag(&mut b, 100, "AcDbSymbolTableRecord");
            tag(&mut b, 100, "AcDbBlockTableRecord");
            tag(&mut b, 2, name);
            tag(&mut b, 340, &format!("{layout:X}"));
        }
        tag(&mut b, 0, "ENDTAB");
        tag(&mut b, 0, "ENDSEC");
        // BLOCKS
        tag(&mut b, 0, "SECTION");
        tag(&mut b, 2, "BLOCKS");
        for (bh, eh, owner, name, paper) in [
            (0x20, 0x21, 0x1F, "*Model_Space", false),
            (0x1C, 0x1D, 0x1B, "*Paper_Space", true),
        ] {
            tag(&mut b, 0, "BLOCK");
            tag(&mut b, 5, &format!("{bh:X}"));
            tag(&mut b, 330, &format!("{owner:X}"));
            tag(&mut b, 100, "AcDbEntity");
            if paper {
                tag(&mut b, 67, "1");
            }
            tag(&mut b, 8, "0");
            tag(&mut b, 100, "AcDbBlockBegin");
            tag(&mut b, 2, name);
            tag(&mut b, 70, "0");
            Self::point(&mut b, 10, DVec3::ZERO);
            tag(&mut b, 3, name);
            tag(&mut b, 1, "");
            tag(&mut b, 0, "ENDBLK");
            tag(&mut b, 5, &format!("{eh:X}"));
            tag(&mut b, 330, &format!("{owner:X}"));
            tag(&mut b, 100, "AcDbEntity");
            if paper {
                tag(&mut b, 67, "1");
            }
            tag(&mut b, 8, "0");
            tag(&mut b, 100, "AcDbBlockEnd");
        }
        tag(&mut b, 0, "ENDSEC");
        out.write(&b)
    }

    fn objects() -> String {
        let mut b = String::new();
        tag(&mut b, 0, "SECTION");
        tag(&mut b, 2, "OBJECTS");
        // root dictionary
        tag(&mut b, 0, "DICTIONARY");
        tag(&mut b, 5, "C");
        tag(&mut b, 330, "0");
        tag(&mut b, 100, "AcDbDictionary");
        tag(&mut b, 281, "1");
        tag(&mut b, 3, "ACAD_GROUP");
        tag(&mut b, 350, "D");
        tag(&mut b, 3, "ACAD_LAYOUT");
        tag(&mut b, 350, "1A");
        tag(&mut b, 0, "DICTIONARY");
        tag(&mut b, 5, "D");
        tag(&mut b, 330, "C");
        tag(&mut b, 100, "AcDbDictionary");
        tag(&mut b, 281, "1");
        tag(&mut b, 0, "DICTIONARY");
        tag(&mut b, 5, "1A");
        tag(&mut b, 330, "C");
        tag(&mut b, 100, "AcDbDictionary");
        tag(&mut b, 281, "1");
        tag(&mut b, 3, "Layout1");
        tag(&mut b, 350, "1E");
        tag(&mut b, 3, "Model");
        tag(&mut b, 350, "22");
        for (h, name, order, block) in [(0x22, "Model", 0, 0x1F), (0x1E, "Layout1", 1, 0x1B)] {
            layout(&mut b, h, name, order, block);
        }
        tag(&mut b, 0, "ENDSEC");
        b
    }
}

/// Rewrites the entity spool from a finished `curves.dxf`: the bytes between
/// the ENTITIES section header and the OBJECTS section, as `finish` copied them.
fn respool_entities(path: &Path, spool: &Path) -> Result<()> {
    let text = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let start_tag = b"  0\nSECTION\n  2\nENTITIES\n";
    let end_tag = b"  0\nENDSEC\n  0\nSECTION\n  2\nOBJECTS\n";
    let find = |hay: &[u8], needle: &[u8]| hay.windows(needle.len()).position(|w| w == needle);
    let body = find(&text, start_tag).and_then(|a| {
        let from = a + start_tag.len();
        find(&text[from..], end_tag).map(|b| &text[from..from + b])
    });
    let Some(body) = body else {
        return Err(Error::Resume {
            what: format!(
                "{} has no ENTITIES section written by xsect, and its spool {} is gone",
                path.display(),
                spool.display()
            ),
            hint: "rerun with --force to start over".into(),
        });
    };
    std::fs::write(spool, body).map_err(|e| Error::io(spool, e))
}

/// A LAYOUT object with default plot settings.
fn layout(b: &mut String, h: u64, name: &str, order: u32, block: u64) {
    tag(b, 0, "LAYOUT");
    tag(b, 5, &format!("{h:X}"));
    tag(b, 330, "1A");
    tag(b, 100, "AcDbPlotSettings");
    tag(b, 1, "");
    tag(b, 2, "");
    tag(b, 4, "");
    tag(b, 6, "");
    for code in [40, 41, 42, 43, 44, 45, 46, 47, 48, 49] {
        tag(b, code, "0.0");
    }
    tag(b, 140, "0.0");
    tag(b, 141, "0.0");
    tag(b, 142, "1.0");
    tag(b, 143, "1.0");
    tag(b, 70, if order == 0 { "1712" } else { "688" });
    tag(b, 72, "0");
    tag(b, 73, "0");
    tag(b, 74, "5");
    tag(b, 7, "");
    tag(b, 75, "16");
    tag(b, 147, "1.0");
    tag(b, 148, "0.0");
    tag(b, 149, "0.0");
    tag(b, 100, "AcDbLayout");
    tag(b, 1, name);
    tag(b, 70, "1");
    tag(b, 71, &order.to_string());
    for (c, v) in [(10, 0.0), (20, 0.0), (11, 420.0), (21, 297.0)] {
        tag(b, c, &real(v));
    }
    for c in [12, 22, 32] {
        tag(b, c, "0.0");
    }
    for (c, v) in [
        (14, 1e20),
        (24, 1e20),
        (34, 1e20),
        (15, -1e20),
        (25, -1e20),
        (35, -1e20),
    ] {
        tag(b, c, &real(v));
    }
    tag(b, 146, "0.0");
    for c in [13, 23, 33] {
        tag(b, c, "0.0");
    }
    for (c, v) in [
        (16, 1.0),
        (26, 0.0),
        (36, 0.0),
        (17, 0.0),
        (27, 1.0),
        (37, 0.0),
    ] {
        tag(b, c, &real(v));
    }
    tag(b, 76, "0");
    tag(b, 330, &format!("{block:X}"));
}

/// Appends one group-code/value pair.
fn tag(buf: &mut String, code: u32, value: &str) {
    use std::fmt::Write;
    let _ = write!(buf, "{code:>3}\n{value}\n");
}

impl CurveSink for DxfSink {
    /// The spool (`curves.dxf.part`) while the run goes on, `curves.dxf`
    /// once finished.
    fn path(&self) -> &Path {
        if self.finished {
            &self.path
        } else {
            self.entities.path()
        }
    }

    fn write_slice(&mut self, record: &SliceRecord, _preview_points: &[DVec2]) -> Result<()> {
        let normal = DVec3::from_array(record.plane.normal);
        let layer = slice_layer(record.slice);
        self.buf.clear();
        for (li, l) in record.loops.iter().enumerate() {
            let curve = Curve3::from_loop(l).map_err(|e| invalid_loop(record, li, &e))?;
            let (c, closed) = cad_form(&curve);
            let colour = match l.kind() {
                LoopKind::Outer => OUTER_COLOUR,
                LoopKind::Hole => HOLE_COLOUR,
                LoopKind::CarriedHole => CARRIED_COLOUR,
            };
            self.spline(&c, closed, normal, &layer, colour);
            if self.features && l.feature_points.len() >= 2 {
                self.polyline(&l.feature_points);
            }
        }
        self.st.slices = Some(match self.st.slices {
            None => (record.slice, record.slice),
            Some((a, b)) => (a.min(record.slice), b.max(record.slice)),
        });
        let text = std::mem::take(&mut self.buf);
        self.entities.write(&text)?;
        self.buf = text;
        Ok(())
    }

    fn checkpoint(&mut self) -> Result<SinkState> {
        self.entities.checkpoint(&self.st)
    }

    fn finish(&mut self) -> Result<()> {
        let tmp = with_suffix(&self.path, ".tmp");
        let mut out = Spool::open(&tmp, None)?;
        out.write(&self.header(self.st.next_handle + self.layer_handles()))?;
        self.write_tables(self.st.next_handle, &mut out)?;
        let mut b = String::new();
        tag(&mut b, 0, "SECTION");
        tag(&mut b, 2, "ENTITIES");
        out.write(&b)?;
        self.entities.copy_into(&mut out)?;
        b.clear();
        tag(&mut b, 0, "ENDSEC");
        out.write(&b)?;
        out.write(&Self::objects())?;
        b.clear();
        tag(&mut b, 0, "EOF");
        out.write(&b)?;
        out.sync()?;
        drop(out);
        rename_into_place(&tmp, &self.path)?;
        // The spool stays until the final file is in place; removing it is
        // best effort (a leftover `.part` is harmless).
        let _ = std::fs::remove_file(self.entities.path());
        self.finished = true;
        Ok(())
    }

    /// Removes the entity spool and the assembly temporary (unless finished).
    fn discard(&mut self) {
        if !self.finished {
            let tmp = with_suffix(&self.path, ".tmp");
            discard_files(&[self.entities.path(), &tmp]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A checkpoint whose slice range runs backwards (a damaged journal)
    /// is refused with the `--force` hint instead of underflowing the
    /// layer count at the end.
    #[test]
    fn a_checkpoint_with_first_after_last_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let st = DxfState {
            next_handle: FIRST_ENTITY_HANDLE,
            slices: Some((5, 2)),
            ext_min: [0.0; 3],
            ext_max: [1.0; 3],
        };
        let state = bincode::encode_to_vec(&st, bincode::config::standard()).unwrap();
        let resume = SinkState { bytes: 0, state };
        let path = dir.path().join("curves.dxf");
        let e = DxfSink::open(&path, &OutputOptions::default(), Some(&resume))
            .err()
            .expect("refused")
            .to_string();
        assert!(e.contains("damaged") && e.contains("--force"), "{e}");
    }
}
