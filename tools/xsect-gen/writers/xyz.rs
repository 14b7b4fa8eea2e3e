//! XYZ text writer: one `x y z` line per point (space- or comma-separated),
//! fixed decimals, optional header line.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use xsect::{Error, Result};

use super::{create, PointWriter};
use crate::sampling::GenPoint;

/// Streams an XYZ text file.
pub struct XyzWriter {
    path: PathBuf,
    file: File,
    buf: Vec<u8>,
    decimals: usize,
    sep: char,
}

impl XyzWriter {
    /// Creates `path`; coordinates get `decimals` digits after the point and
    /// are separated by `sep`; `header` writes an `x y z` line first.
    pub fn create(path: &Path, decimals: usize, sep: char, header: bool) -> Result<XyzWriter> {
        let mut buf = Vec::with_capacity(1 << 20);
        if header {
            let _ = writeln!(buf, "x{sep}y{sep}z");
        }
        Ok(XyzWriter {
            path: path.to_path_buf(),
            file: create(path)?,
            buf,
            decimals,
            sep,
        })
    }
}

impl PointWriter for XyzWriter {
    fn write(&mut self, points: &[GenPoint], _first_index: u64) -> Result<()> {
        let (d, s) = (self.decimals, self.sep);
        for p in points {
            let [x, y, z] = p.pos;
            let _ = writeln!(self.buf, "{x:.d$}{s}{y:.d$}{s}{z:.d$}");
            if self.buf.len() >= 1 << 20 {
                self.file
                    .write_all(&self.buf)
                    .map_err(|e| Error::io(&self.path, e))?;
                self.buf.clear();
            }
        }
        Ok(())
    }

    fn finish(mut self: Box<Self>) -> Result<u64> {
        self.file
            .write_all(&self.buf)
            .map_err(|e| Error::io(&self.path, e))?;
        std::fs::metadata(&self.path)
            .map(|m| m.len())
            .map_err(|e| Error::io(&self.path, e))
    }
}
