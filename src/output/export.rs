//! Converting an existing `curves.jsonl` through the same streaming
//! writers as `xsect run` (one record in memory at a time): the library
//! side of `xsect export` (the command, with its refusal of an unfinished
//! run's file, is `cli::export`).
//!
//! A failed export leaves its directory as it was: the single-file writers
//! stream into temporaries renamed into place only when complete, and their
//! temporaries are removed on an error; when SVG or JSONL (written under
//! their final names) are among the formats, the whole file is checked
//! first. [`export_prefix`] converts only the records before a byte limit
//! (the last checkpoint of an unfinished run, `export --partial`).

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

use crate::error::Location;
use crate::output::cad::Curve3;
use crate::output::{create, CurveSink, OutputFormat, OutputOptions, INVALID_LOOP_HINT};
use crate::record::SliceRecord;
use crate::{Error, Result};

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

/// The slice indices of the records of a curves.jsonl read so far, one bit
/// per index of their span (kept within [`MAX_SLICE_SPREAD_PER_RECORD`] per
/// record by [`SliceSpan`], so at most 125 bytes per record and 1.25 MB for
/// a run of 10 million slices): a curves.jsonl holds one record per slice,
/// and a second record for a slice is refused, whatever the order.
#[derive(Debug, Default, Clone)]
pub struct SeenSlices {
    /// The first index read; `up` holds it and those above, `down` those below.
    base: Option<u64>,
    up: Vec<u64>,
    down: Vec<u64>,
}

impl SeenSlices {
    /// Marks `slice` as read; false when it was already. Call it only for
    /// an index [`SliceSpan::add`] accepted (that bounds the bitmap).
    pub fn insert(&mut self, slice: u64) -> bool {
        let base = *self.base.get_or_insert(slice);
        let (bits, k) = if slice >= base {
            (&mut self.up, slice - base)
        } else {
            (&mut self.down, base - 1 - slice)
        };
        let word = usize::try_from(k / 64).unwrap_or(usize::MAX);
        if bits.len() <= word {
            bits.resize(word.saturating_add(1), 0);
        }
        let mask = 1u64 << (k % 64);
        let new = bits[word] & mask == 0;
        bits[word] |= mask;
        new
    }
}

/// The line (1-based) of the first record of `curves` (its first `limit`
/// bytes) whose slice index is `slice`: where a duplicate's twin is, for
/// the message. None when it cannot be found again.
fn first_line_of(curves: &Path, limit: Option<u64>, slice: u64) -> Option<u64> {
    #[derive(serde::Deserialize)]
    struct Index {
        slice: u64,
    }
    let file = std::fs::File::open(curves).ok()?;
    let reader = BufReader::with_capacity(1 << 20, file.take(limit.unwrap_or(u64::MAX)));
    for (k, line) in reader.lines().enumerate() {
        let line = line.ok()?;
        if serde_json::from_str::<Index>(&line).is_ok_and(|r| r.slice == slice) {
            return Some(k as u64 + 1);
        }
    }
    None
}

/// Streams every record of `curves` into a writer per format in `dir`.
/// Returns each writer's main path and the number of slices written. On
/// an error, the writers' temporaries are removed and no file of `dir` has
/// changed (see the module doc).
pub fn export(
    curves: &Path,
    dir: &Path,
    formats: &[OutputFormat],
    options: &OutputOptions,
) -> Result<Vec<(PathBuf, u64)>> {
    export_prefix(curves, None, dir, formats, options)
}

/// [`export`] of the first `limit` bytes of `curves` (all of it with None;
/// an unfinished run's curves.jsonl up to its checkpoint).
pub fn export_prefix(
    curves: &Path,
    limit: Option<u64>,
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
    // a missing or unreadable input fails before any writer starts
    std::fs::File::open(curves).map_err(|e| Error::io(curves, e))?;
    // SVG and JSONL write under their final names as they go: check every
    // record before anything is written
    if formats
        .iter()
        .any(|f| matches!(f, OutputFormat::Svg | OutputFormat::Jsonl))
    {
        for_each_record(curves, limit, |_| Ok(()))?;
    }
    let mut sinks: Vec<Box<dyn CurveSink>> = Vec::with_capacity(formats.len());
    let written = formats
        .iter()
        .try_for_each(|f| {
            sinks.push(create(*f, dir, options, None)?);
            Ok(())
        })
        .and_then(|()| {
            for_each_record(curves, limit, |record| {
                sinks
                    .iter_mut()
                    .try_for_each(|s| s.write_slice(record, &[]))
            })
        })
        .and_then(|slices| {
            sinks.iter_mut().try_for_each(|s| s.finish())?;
            Ok(slices)
        });
    match written {
        Ok(slices) => Ok(sinks
            .iter()
            .map(|s| (s.path().to_path_buf(), slices))
            .collect()),
        Err(e) => {
            for s in sinks.iter_mut() {
                s.discard();
            }
            Err(e)
        }
    }
}

/// Reads the records of `curves` (its first `limit` bytes), checks each
/// (JSON, the slice span, every loop's B-spline) and hands it to `f`;
/// returns the number of records. The first bad record is an error naming
/// the file, the line and the field.
fn for_each_record(
    curves: &Path,
    limit: Option<u64>,
    mut f: impl FnMut(&SliceRecord) -> Result<()>,
) -> Result<u64> {
    let file = std::fs::File::open(curves).map_err(|e| Error::io(curves, e))?;
    let mut reader = BufReader::with_capacity(1 << 20, file.take(limit.unwrap_or(u64::MAX)));
    let mut line = String::new();
    let mut line_no = 0u64;
    let mut slices = 0u64;
    let mut span = SliceSpan::default();
    let mut seen = SeenSlices::default();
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
                "the file must be a curves.jsonl (one JSON object per line, described in docs/formats.md), as `xsect run` writes it",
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
        if !seen.insert(record.slice) {
            let twin = first_line_of(curves, limit, record.slice)
                .filter(|&l| l < line_no)
                .map_or_else(
                    || "an earlier record holds it already".to_string(),
                    |l| format!("line {l} holds it already"),
                );
            return Err(Error::bad_input(
                curves,
                Some(Location::Line(line_no)),
                format!(
                    "field \"slice\": a second record for slice {} ({twin}); a curves.jsonl holds one record per slice",
                    record.slice
                ),
                "keep one of the two records (or rerun `xsect run`, which writes each slice once); the format is described in docs/formats.md",
            ));
        }
        for (li, l) in record.loops.iter().enumerate() {
            Curve3::from_loop(l).map_err(|e| {
                Error::bad_input(
                    curves,
                    Some(Location::Line(line_no)),
                    format!(
                        "slice {} loop {li} (field \"loops\"[{li}]): invalid B-spline: {e}",
                        record.slice
                    ),
                    INVALID_LOOP_HINT,
                )
            })?;
        }
        f(&record)?;
        slices += 1;
    }
    Ok(slices)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seen_slices_finds_a_second_record_in_any_order() {
        let mut seen = SeenSlices::default();
        for k in [500u64, 501, 499, 0, 563, 1000] {
            assert!(seen.insert(k), "{k}");
        }
        for k in [500u64, 501, 499, 0, 563, 1000] {
            assert!(!seen.insert(k), "{k}");
        }
        assert!(seen.insert(498) && seen.insert(64) && seen.insert(1));
        assert!(!seen.insert(64));
    }
}
