//! `curves.jsonl`: the native record, one JSON object per line per slice.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use glam::DVec2;

use super::{open_output_file, CurveSink, SinkState};
use crate::record::SliceRecord;
use crate::{Error, Result};

/// Writes one `SliceRecord` per line. Each line is written whole before the
/// next checkpoint, so a reader of the file mid-run sees only whole lines once
/// the writer has checkpointed.
pub struct JsonlSink {
    path: PathBuf,
    out: BufWriter<std::fs::File>,
    bytes: u64,
}

impl JsonlSink {
    /// Creates `path`, or reopens it truncated to `resume`'s checkpoint.
    pub fn open(path: &Path, resume: Option<&SinkState>) -> Result<Self> {
        let file = open_output_file(path, resume)?;
        Ok(JsonlSink {
            path: path.to_path_buf(),
            out: BufWriter::with_capacity(1 << 20, file),
            bytes: resume.map_or(0, |s| s.bytes),
        })
    }
}

impl CurveSink for JsonlSink {
    fn path(&self) -> &Path {
        &self.path
    }

    fn write_slice(&mut self, record: &SliceRecord, _preview_points: &[DVec2]) -> Result<()> {
        let line = record.to_json_line();
        self.out
            .write_all(line.as_bytes())
            .map_err(|e| Error::io(&self.path, e))?;
        self.bytes += line.len() as u64;
        Ok(())
    }

    fn checkpoint(&mut self) -> Result<SinkState> {
        self.out.flush().map_err(|e| Error::io(&self.path, e))?;
        Ok(SinkState {
            bytes: self.bytes,
            state: Vec::new(),
        })
    }

    fn finish(&mut self) -> Result<()> {
        self.out.flush().map_err(|e| Error::io(&self.path, e))?;
        self.out
            .get_ref()
            .sync_all()
            .map_err(|e| Error::io(&self.path, e))
    }
}
