//! The final summary, printed on stderr and written to `OUTDIR/summary.json`.
//!
//! `summary.json` is a report about this invocation (wall time, peak RSS,
//! spill traffic), so it is the one file in OUTDIR that differs between an
//! interrupted-and-resumed run and an uninterrupted one; the curve outputs
//! do not.

use std::path::Path;

use serde::Serialize;

use crate::memory::human_bytes;
use crate::{Error, Result};

/// Everything the summary reports.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Summary {
    /// The input file.
    pub input: String,
    /// The output directory.
    pub outdir: String,
    /// Files written, one per format.
    pub outputs: Vec<String>,
    /// Unit slicing direction.
    pub normal: [f64; 3],
    /// How the thickness was chosen.
    pub thickness: String,
    /// Where the extent the slabs tile came from: `"header"` (the file's
    /// header bounds, confirmed by pass 1), `"scanned"` (a pass over the
    /// points: the header has no bounds, or pass 1 found points outside them)
    /// or `"range"` (`--range`).
    pub plan_extent: String,
    /// Warnings about the input (e.g. points outside the header's bounds).
    pub warnings: Vec<String>,
    /// Points in slices (all runs of a resumed job).
    pub points: u64,
    /// Points outside `--range`.
    pub points_outside_range: u64,
    /// Non-finite points skipped by the reader.
    pub points_nonfinite: u64,
    /// Slices.
    pub slices: u64,
    /// Loops found.
    pub loops: u64,
    /// Of which holes.
    pub holes: u64,
    /// Of which carried over from an earlier slice (not measured here; `carried` in the record).
    pub carried_holes: u64,
    /// Outlier points dropped by the geometry.
    pub outliers_dropped: u64,
    /// Slices whose extraction failed.
    pub failed_slices: u64,
    /// The first failed slice indices.
    pub failed_slice_indices: Vec<u64>,
    /// Slices that were already written by an earlier (interrupted) run.
    pub resumed_from_slice: u64,
    /// Wall time of this invocation, seconds.
    pub wall_seconds: f64,
    /// Points binned per second of wall time in this invocation.
    pub points_per_second: f64,
    /// Seconds per stage of this invocation: pass name → seconds.
    pub stage_seconds: Vec<(String, f64)>,
    /// Peak resident set (VmHWM), bytes; includes touched pages of a
    /// memory-mapped input file.
    pub peak_rss_bytes: u64,
    /// Peak anonymous resident memory (RssAnon, sampled every 10 ms), bytes:
    /// what `--memory` governs.
    pub peak_anon_rss_bytes: u64,
    /// The memory budget, bytes.
    pub memory_budget_bytes: u64,
    /// Bytes spilled to disk.
    pub spilled_bytes: u64,
    /// Worker threads.
    pub threads: usize,
}

impl Summary {
    /// The human-readable lines.
    pub fn lines(&self) -> Vec<String> {
        let mut v = vec![
            format!(
                "xsect: {} slices, {} loops ({} holes{}), {} points, {} outlier points dropped, {} failed slices",
                self.slices,
                self.loops,
                self.holes,
                if self.carried_holes > 0 {
                    format!(
                        ", of which {} not measured in their slice but carried from another: `carried` in the record",
                        self.carried_holes
                    )
                } else {
                    String::new()
                },
                self.points,
                self.outliers_dropped,
                self.failed_slices
            ),
            format!(
                "xsect: {:.2} s wall, {:.2} Mpts/s, peak RSS {} (anonymous {}; budget {}), spilled {}, {} threads",
                self.wall_seconds,
                self.points_per_second / 1e6,
                human_bytes(self.peak_rss_bytes),
                human_bytes(self.peak_anon_rss_bytes),
                human_bytes(self.memory_budget_bytes),
                human_bytes(self.spilled_bytes),
                self.threads
            ),
        ];
        if self.points_outside_range > 0 || self.points_nonfinite > 0 {
            v.push(format!(
                "xsect: {} points outside --range, {} non-finite points skipped",
                self.points_outside_range, self.points_nonfinite
            ));
        }
        for w in &self.warnings {
            v.push(format!("xsect: warning: {w}"));
        }
        if self.failed_slices > 0 {
            v.push(format!(
                "xsect: failed slices (their records carry the error): {:?}{}",
                self.failed_slice_indices,
                if self.failed_slices as usize > self.failed_slice_indices.len() {
                    " …"
                } else {
                    ""
                }
            ));
        }
        for o in &self.outputs {
            v.push(format!("xsect: wrote {o}"));
        }
        v.push(self.how_to_look());
        v
    }

    /// One line telling the user how to look at what was written.
    fn how_to_look(&self) -> String {
        let html = self.outputs.iter().find(|o| o.ends_with(".html"));
        let jsonl = self.outputs.iter().find(|o| o.ends_with("curves.jsonl"));
        match (html, jsonl) {
            (Some(h), _) => format!("xsect: look at the curves: open {h} in a browser (drag to rotate, wheel to zoom)"),
            (None, Some(j)) => format!(
                "xsect: look at the curves: xsect export {j} --format html (then open the .html), or --format dxf,step,iges for CAD"
            ),
            (None, None) => "xsect: look at the curves with xsect export OUTDIR/curves.jsonl --format html".to_string(),
        }
    }

    /// Writes `summary.json` into `outdir` (atomically).
    pub fn write(&self, outdir: &Path) -> Result<()> {
        let path = outdir.join("summary.json");
        let tmp = outdir.join(".summary.json.tmp");
        let mut text = serde_json::to_string_pretty(self).map_err(|e| {
            Error::internal(
                format!("cannot serialise the summary: {e}"),
                "writing summary.json",
            )
        })?;
        text.push('\n');
        std::fs::write(&tmp, text).map_err(|e| Error::io(&tmp, e))?;
        std::fs::rename(&tmp, &path).map_err(|e| Error::io(&path, e))
    }
}
