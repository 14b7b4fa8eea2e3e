//! `xsect export`: convert an existing `curves.jsonl` through the same
//! streaming writers as `xsect run` (one record in memory at a time).

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

use crate::cli::Outcome;
use crate::error::Location;
use crate::output::cad::Curve3;
use crate::output::{create, CurveSink, OutputFormat, OutputOptions};
use crate::pipeline::journal::{journal_path, Journal};
use crate::pipeline::outdir::{self, OutdirLock, Ownership};
use crate::record::SliceRecord;
use crate::{Error, Result};

/// Arguments of `xsect export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// The `curves.jsonl` of a finished run.
    pub curves: PathBuf,
    /// Formats to write (comma-separated): dxf, step, iges, svg, html.
    #[arg(long = "format", short = 'f', value_delimiter = ',', required = true)]
    pub formats: Vec<OutputFormat>,
    /// Output directory (default: the directory of the curves file).
    #[arg(long = "out", short = 'o')]
    pub out: Option<PathBuf>,
    /// Length unit of the coordinates: um, mm, cm, m, km, in, ft.
    #[arg(long, default_value = "mm")]
    pub units: String,
    /// DXF: also write each loop's feature points as a 3D polyline (layer FEATURES).
    #[arg(long)]
    pub feature_polylines: bool,
}

/// Runs `xsect export`.
pub fn main(args: &ExportArgs) -> Result<Outcome> {
    let dir = match &args.out {
        Some(d) => d.clone(),
        None => args
            .curves
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from(".")),
    };
    let dir = if dir.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        dir
    };
    let options = OutputOptions {
        units: args.units.clone(),
        feature_polylines: args.feature_polylines,
    };
    // options first: nothing is created for a command that cannot run
    crate::output::units::LengthUnit::parse(&options.units)?;
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    // held until the files are written: no run or export writes here meanwhile
    let _lock = OutdirLock::acquire(&dir, "export")?;
    claim(&dir, &args.formats)?;
    let written = export(&args.curves, &dir, &args.formats, &options)?;
    for (path, slices) in written {
        eprintln!("xsect export: {} ({slices} slices)", path.display());
    }
    Ok(Outcome::Done)
}

/// Makes sure the files `formats` write into `dir` are xsect's to
/// overwrite (absent, empty, or listed by the manifest or a run journal
/// there; `pipeline::outdir`), then records them in the manifest.
pub fn claim(dir: &Path, formats: &[OutputFormat]) -> Result<()> {
    let names = outdir::export_names(formats);
    let journal = Journal::load(&journal_path(dir)).ok().flatten();
    let ownership = Ownership::load(dir, journal.as_ref())?;
    let found = outdir::scan(dir, &names)?;
    ownership.owned_found(dir, found, None)?;
    let mut all = ownership.names().clone();
    all.extend(names);
    Ownership::record(dir, &all)
}

/// Parses one curves.jsonl line. Records of other tools that follow the
/// curves.jsonl contract (e.g. the evaluation harness's baseline) may leave
/// out a loop's `points` (the size of its component), which the writers do
/// not need: it is read as 0 where missing.
pub fn parse_record(line: &str) -> serde_json::Result<SliceRecord> {
    let mut value: serde_json::Value = serde_json::from_str(line)?;
    if let Some(loops) = value.get_mut("loops").and_then(|l| l.as_array_mut()) {
        for l in loops.iter_mut().filter_map(|l| l.as_object_mut()) {
            l.entry("points").or_insert(serde_json::Value::from(0));
        }
    }
    serde_json::from_value(value)
}

/// How far apart, on average, the slice indices of a curves.jsonl's records
/// may lie: the indices seen so far span at most this many slices per
/// record read. Some writers declare something per index in the span (the
/// DXF layer table has a layer for every slice between the lowest and the
/// highest), so without a bound a record saying `"slice": 1000000000000`
/// would make them write without end; with it, what they hold and write is
/// proportional to the file. A run writes consecutive indices (one record
/// per slice), a subset of its records (every 10th slice, …) stays far
/// below the bound.
pub const MAX_SLICE_SPREAD_PER_RECORD: u64 = 1000;

/// The running bounds of the slice indices of a curves.jsonl being read
/// ([`MAX_SLICE_SPREAD_PER_RECORD`]).
#[derive(Debug, Default, Clone, Copy)]
pub struct SliceSpan {
    lo: u64,
    hi: u64,
    records: u64,
}

impl SliceSpan {
    /// Takes the next record's slice index; an error message (naming the
    /// field) when the indices now span too many slices for the records read.
    pub fn add(&mut self, slice: u64) -> std::result::Result<(), String> {
        let (lo, hi) = if self.records == 0 {
            (slice, slice)
        } else {
            (self.lo.min(slice), self.hi.max(slice))
        };
        let records = self.records + 1;
        let span = (hi - lo).saturating_add(1);
        let allowed = records.saturating_mul(MAX_SLICE_SPREAD_PER_RECORD);
        if span > allowed {
            return Err(format!(
                "field \"slice\": index {slice} is too far from the others: the {records} records read so far would span slices {lo}..={hi} ({span} slices; at most {MAX_SLICE_SPREAD_PER_RECORD} per record are accepted)"
            ));
        }
        *self = SliceSpan { lo, hi, records };
        Ok(())
    }
}

/// Streams every record of `curves` into a writer per format in `dir`.
/// Returns each writer's main path and the number of slices written.
pub fn export(
    curves: &Path,
    dir: &Path,
    formats: &[OutputFormat],
    options: &OutputOptions,
) -> Result<Vec<(PathBuf, u64)>> {
    let mut formats = formats.to_vec();
    formats.dedup();
    if formats.contains(&OutputFormat::Jsonl) {
        let target = dir.join(OutputFormat::Jsonl.file_name());
        let same = match (target.canonicalize(), curves.canonicalize()) {
            (Ok(a), Ok(b)) => a == b,
            _ => false,
        };
        if same {
            return Err(Error::usage(
                format!("export would overwrite its input {}", curves.display()),
                "choose another --out directory, or leave jsonl out of --format",
            ));
        }
    }
    let file = std::fs::File::open(curves).map_err(|e| Error::io(curves, e))?;
    let mut sinks: Vec<Box<dyn CurveSink>> = formats
        .iter()
        .map(|f| create(*f, dir, options, None))
        .collect::<Result<_>>()?;
    let mut reader = BufReader::with_capacity(1 << 20, file);
    let mut line = String::new();
    let mut line_no = 0u64;
    let mut slices = 0u64;
    let mut span = SliceSpan::default();
    loop {
        line.clear();
        let n = reader
            .read_line(&mut line)
            .map_err(|e| Error::io(curves, e))?;
        if n == 0 {
            break;
        }
        line_no += 1;
        if line.trim().is_empty() {
            continue;
        }
        let bad = |e: serde_json::Error| {
            Error::bad_input(
                curves,
                Some(Location::Line(line_no)),
                format!("not a curves.jsonl record: {e}"),
                "the file must be a curves.jsonl (one JSON object per line), as `xsect run` writes it",
            )
        };
        let record = parse_record(&line).map_err(bad)?;
        span.add(record.slice).map_err(|what| {
            Error::bad_input(
                curves,
                Some(Location::Line(line_no)),
                what,
                "a curves.jsonl holds one record per slice, in slice order (indices 0, 1, 2, …), as `xsect run` writes it; fix the record's \"slice\" or rerun `xsect run`",
            )
        })?;
        for (li, l) in record.loops.iter().enumerate() {
            Curve3::from_loop(l).map_err(|e| {
                Error::bad_input(
                    curves,
                    Some(Location::Line(line_no)),
                    format!("slice {} loop {li}: invalid B-spline: {e}", record.slice),
                    "check the file with ../shared/eval/validate.py; rerun `xsect run` to regenerate it",
                )
            })?;
        }
        for s in sinks.iter_mut() {
            s.write_slice(&record, &[])?;
        }
        slices += 1;
    }
    let mut out = Vec::with_capacity(sinks.len());
    for mut s in sinks {
        s.finish()?;
        out.push((s.path().to_path_buf(), slices));
    }
    Ok(out)
}
