//! XYZ text writer: one `x y z` line per point, fixed decimals.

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
}

impl XyzWriter {
    /// Creates `path`; coordinates get `decimals` digits after the point.
    pub fn create(path: &Path, decimals: usize) -> Result<XyzWriter> {
        Ok(XyzWriter {
            path: path.to_path_buf(),
            file: create(path)?,
            buf: Vec::with_capacity(1 << 20),
            decimals,
        })
    }
}

impl PointWriter for XyzWriter {
    fn write(&mut self, points: &[GenPoint], _first_index: u64) -> Result<()> {
        let d = self.decimals;
        for p in points {
            let [x, y, z] = p.pos;
            let _ = writeln!(self.buf, "{x:.d$} {y:.d$} {z:.d$}");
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
