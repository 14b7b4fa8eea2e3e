//! Writers: `curves.jsonl` and the CAD / visual formats.
//!
//! All writers implement [`CurveSink`]: the pipeline pushes finished slice
//! records into it in slice order, one at a time, so memory does not grow with
//! the number of slices. After each record the pipeline may ask for a
//! [`CurveSink::checkpoint`]: the byte length up to which the file is final,
//! plus whatever small opaque state the writer needs to go on (entity
//! counters, …). A resumed run reopens each writer with [`create`] and that
//! state; the writer truncates its file to the recorded length and continues,
//! which makes resumed outputs byte-identical to uninterrupted ones.
//!
//! The writers (one module each; docs/formats.md for users):
//! * [`jsonl`] — `curves.jsonl`, the native record;
//! * [`dxf`] — `curves.dxf`, a SPLINE per loop, a layer per slice;
//! * [`step`] — `curves.step`, a B_SPLINE_CURVE_WITH_KNOTS per loop, a
//!   GEOMETRIC_CURVE_SET per slice;
//! * [`iges`] — `curves.igs`, an entity 126 per loop;
//! * [`svg`] — `svg/slice_000012.svg`, one drawing per slice;
//! * [`html`] — `curves.html`, a self-contained 3D viewer.
//!
//! [`cad`] converts xsect's (often unclamped) B-splines exactly into the
//! clamped and Bézier forms the formats need; [`spool`] holds the resumable
//! append files (DXF and IGES stream their sections into spools and assemble
//! the final file in `finish`, since their tables come first; STEP and HTML
//! stream into a temporary renamed into place in `finish`: no single-file
//! writer leaves a truncated file under its final name); [`units`]
//! names the length units. No writer keeps anything per slice: their resume
//! state is a few counters (bincode 2), and no file holds a wall-clock time.

pub mod cad;
pub mod dxf;
pub mod export;
pub mod html;
pub mod iges;
pub mod jsonl;
pub mod spool;
pub mod step;
pub mod svg;
pub mod units;

use std::path::{Path, PathBuf};

use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::record::SliceRecord;
use crate::Result;

/// What a writer needs to resume: its file length and opaque state.
#[derive(
    Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize, bincode::Encode, bincode::Decode,
)]
pub struct SinkState {
    /// Bytes of the output file that are final.
    pub bytes: u64,
    /// Writer-specific state (counters), opaque to the pipeline.
    pub state: Vec<u8>,
}

/// A destination for finished slices, fed in slice order.
pub trait CurveSink: Send {
    /// The main file this sink writes (for messages and the summary).
    fn path(&self) -> &Path;

    /// Writes one slice's record. `preview_points` is a bounded subsample of
    /// the slice's points in plane coordinates (may be empty); visual formats
    /// draw it, CAD formats ignore it.
    fn write_slice(&mut self, record: &SliceRecord, preview_points: &[DVec2]) -> Result<()>;

    /// Flushes and returns what is needed to resume after this slice.
    fn checkpoint(&mut self) -> Result<SinkState>;

    /// Writes any trailer and flushes; called once after the last slice.
    fn finish(&mut self) -> Result<()>;

    /// True when this sink draws preview points (so the pipeline keeps them).
    fn wants_points(&self) -> bool {
        false
    }

    /// After an error, before [`CurveSink::finish`]: removes the spools and
    /// temporaries this sink created, so a failed `xsect export` leaves its
    /// directory as it was (best effort; never fails). A finished sink keeps
    /// its file; writers that only write whole files under their final
    /// names (JSONL, SVG) have nothing to remove.
    fn discard(&mut self) {}
}

/// The error of a loop whose B-spline is not valid (`what`, from
/// [`cad::Curve3::from_loop`]): names the slice, the loop and the fields of
/// the record involved, and where the format is described.
pub fn invalid_loop(record: &SliceRecord, loop_index: usize, what: &str) -> crate::Error {
    crate::Error::usage(
        format!(
            "slice {} loop {loop_index}: invalid B-spline: {what}",
            record.slice
        ),
        INVALID_LOOP_HINT,
    )
}

/// What to do about an invalid loop of a curves.jsonl record.
pub const INVALID_LOOP_HINT: &str = "the loop's \"degree\", \"knots\" and \"control_points\" must form a valid B-spline (docs/formats.md describes the curves.jsonl record); fix the record, or rerun `xsect run` to regenerate the file";

/// The output formats.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    Serialize,
    Deserialize,
    clap::ValueEnum,
    bincode::Encode,
    bincode::Decode,
)]
#[serde(rename_all = "lowercase")]
pub enum OutputFormat {
    /// `curves.jsonl`: the native record, one JSON line per slice.
    Jsonl,
    /// `curves.dxf`: ASCII DXF (AC1015), one SPLINE per loop.
    Dxf,
    /// `curves.step`: ISO 10303-21 (AP214), one B_SPLINE_CURVE_WITH_KNOTS per loop.
    Step,
    /// `curves.igs`: IGES 5.3, one rational B-spline curve (entity 126) per loop.
    Iges,
    /// `svg/`: one SVG drawing per slice.
    Svg,
    /// `curves.html`: a self-contained 3D viewer of every curve.
    Html,
}

impl OutputFormat {
    /// The file (or directory) name the format writes inside the output directory.
    pub fn file_name(self) -> &'static str {
        match self {
            OutputFormat::Jsonl => "curves.jsonl",
            OutputFormat::Dxf => "curves.dxf",
            OutputFormat::Step => "curves.step",
            OutputFormat::Iges => "curves.igs",
            OutputFormat::Svg => "svg",
            OutputFormat::Html => "curves.html",
        }
    }

    /// Every format, in the order of the documentation.
    pub const ALL: [OutputFormat; 6] = [
        OutputFormat::Jsonl,
        OutputFormat::Dxf,
        OutputFormat::Step,
        OutputFormat::Iges,
        OutputFormat::Svg,
        OutputFormat::Html,
    ];
}

/// Options shared by the writers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OutputOptions {
    /// Length unit name of the input coordinates (e.g. "mm", "m"); see
    /// [`units::LengthUnit`] for the names accepted.
    pub units: String,
    /// DXF: also write each loop's feature points as a closed 3D polyline
    /// (layer `FEATURES`).
    #[serde(default)]
    pub feature_polylines: bool,
}

impl Default for OutputOptions {
    fn default() -> Self {
        OutputOptions {
            units: "mm".to_string(),
            feature_polylines: false,
        }
    }
}

/// Opens the writer for `format` inside `dir`: a new file, or, with `resume`,
/// the existing one truncated to its checkpoint.
pub fn create(
    format: OutputFormat,
    dir: &Path,
    options: &OutputOptions,
    resume: Option<&SinkState>,
) -> Result<Box<dyn CurveSink>> {
    let path: PathBuf = dir.join(format.file_name());
    let unit = units::LengthUnit::parse(&options.units)?;
    Ok(match format {
        OutputFormat::Jsonl => Box::new(jsonl::JsonlSink::open(&path, resume)?),
        OutputFormat::Dxf => Box::new(dxf::DxfSink::open(&path, options, resume)?),
        OutputFormat::Step => Box::new(step::StepSink::open(&path, unit, resume)?),
        OutputFormat::Iges => Box::new(iges::IgesSink::open(&path, unit, resume)?),
        OutputFormat::Svg => Box::new(svg::SvgSink::open(&path, unit, resume)?),
        OutputFormat::Html => Box::new(html::HtmlSink::open(&path, unit, resume)?),
    })
}

/// Opens `path` for writing: created fresh, or (with `resume`) truncated to
/// `resume.bytes` and positioned at its end. Shared by the file writers.
pub fn open_output_file(path: &Path, resume: Option<&SinkState>) -> Result<std::fs::File> {
    use std::io::{Seek, SeekFrom};
    let err = |e| crate::Error::io(path, e);
    match resume {
        None => std::fs::File::create(path).map_err(err),
        Some(state) => {
            let mut f = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .open(path)
                .map_err(err)?;
            let len = f.metadata().map_err(err)?.len();
            if len < state.bytes {
                return Err(crate::Error::Resume {
                    what: format!(
                        "{} is shorter ({len} bytes) than its checkpoint ({} bytes)",
                        path.display(),
                        state.bytes
                    ),
                    hint: "the output was modified after the run stopped; rerun with --force to start over".into(),
                });
            }
            f.set_len(state.bytes).map_err(err)?;
            f.seek(SeekFrom::Start(state.bytes)).map_err(err)?;
            Ok(f)
        }
    }
}
