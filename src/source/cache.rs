//! The raw decoded-point file: `XSECTPT1`, a little-endian u64 point count,
//! then x, y, z as little-endian f64 per point.
//!
//! The run writes it during its first pass over a source that is expensive
//! to decode (LAZ, text), so later passes read raw doubles instead of decoding
//! again: LAZ is decompressed once. [`RawPointFile`] reads it with plain
//! buffered reads (no mapping), so reading it does not grow the resident set.
//! `xsect run` also accepts such a file as input (handy for tests and tools).

use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::error::Location;
use crate::source::{Bounds, ChunkSink, Format, PointSource, ReadStats, SourceInfo};
use crate::{Error, Result};

/// The file's first eight bytes.
pub const MAGIC: &[u8; 8] = b"XSECTPT1";
/// Header length: magic + count.
pub const HEADER_LEN: u64 = 16;
/// Bytes per point.
pub const RECORD_LEN: u64 = 24;

/// Writes a raw point file, streaming.
pub struct RawPointWriter {
    path: PathBuf,
    out: BufWriter<File>,
    count: u64,
}

impl RawPointWriter {
    /// Creates `path` (truncating it).
    pub fn create(path: &Path) -> Result<Self> {
        let f = File::create(path).map_err(|e| Error::io(path, e))?;
        let mut out = BufWriter::with_capacity(1 << 20, f);
        out.write_all(MAGIC)
            .and_then(|_| out.write_all(&0u64.to_le_bytes()))
            .map_err(|e| Error::io(path, e))?;
        Ok(RawPointWriter {
            path: path.to_path_buf(),
            out,
            count: 0,
        })
    }

    /// Appends points.
    pub fn write(&mut self, points: &[DVec3]) -> Result<()> {
        let mut buf = [0u8; 24 * 256];
        for block in points.chunks(256) {
            for (k, p) in block.iter().enumerate() {
                buf[k * 24..k * 24 + 8].copy_from_slice(&p.x.to_le_bytes());
                buf[k * 24 + 8..k * 24 + 16].copy_from_slice(&p.y.to_le_bytes());
                buf[k * 24 + 16..k * 24 + 24].copy_from_slice(&p.z.to_le_bytes());
            }
            self.out
                .write_all(&buf[..block.len() * 24])
                .map_err(|e| Error::io(&self.path, e))?;
        }
        self.count += points.len() as u64;
        Ok(())
    }

    /// Writes the count into the header and closes the file.
    pub fn finish(self) -> Result<PathBuf> {
        use std::io::{Seek, SeekFrom};
        let path = self.path;
        let mut f = self
            .out
            .into_inner()
            .map_err(|e| Error::io(&path, e.into_error()))?;
        f.seek(SeekFrom::Start(8))
            .and_then(|_| f.write_all(&self.count.to_le_bytes()))
            .map_err(|e| Error::io(&path, e))?;
        Ok(path)
    }
}

/// Writes `points` to `path` as a raw point file (tests and tools).
pub fn write_raw_points(path: &Path, points: &[DVec3]) -> Result<()> {
    let mut w = RawPointWriter::create(path)?;
    w.write(points)?;
    w.finish().map(|_| ())
}

/// True when the file at `path` starts with [`MAGIC`].
pub fn is_raw_point_file(path: &Path) -> bool {
    let mut m = [0u8; 8];
    File::open(path)
        .and_then(|mut f| f.read_exact(&mut m))
        .is_ok()
        && &m == MAGIC
}

/// A raw point file as a [`PointSource`].
pub struct RawPointFile {
    info: SourceInfo,
    count: u64,
}

impl RawPointFile {
    /// Opens and validates `path` (the header count must match the file length).
    pub fn open(path: &Path) -> Result<Self> {
        let mut f = File::open(path).map_err(|e| Error::io(path, e))?;
        let size = f.metadata().map_err(|e| Error::io(path, e))?.len();
        let mut head = [0u8; 16];
        f.read_exact(&mut head).map_err(|_| {
            Error::bad_input(
                path,
                Some(Location::Byte(0)),
                format!("raw point file too short ({size} bytes) for its 16-byte header"),
                "the file is truncated; regenerate it",
            )
        })?;
        if &head[..8] != MAGIC {
            return Err(Error::bad_input(
                path,
                Some(Location::Byte(0)),
                "not a raw xsect point file (magic XSECTPT1 missing)",
                "pass a LAS/LAZ/PLY/XYZ file or a file written by xsect",
            ));
        }
        let mut c = [0u8; 8];
        c.copy_from_slice(&head[8..16]);
        let count = u64::from_le_bytes(c);
        let expected = count
            .checked_mul(RECORD_LEN)
            .and_then(|b| b.checked_add(HEADER_LEN));
        if expected != Some(size) {
            return Err(Error::bad_input(
                path,
                Some(Location::Byte(8)),
                format!(
                    "header says {count} points ({} bytes) but the file has {size} bytes",
                    expected.map_or("overflowing".to_string(), |e| e.to_string())
                ),
                "the file is truncated or was not finished; regenerate it",
            ));
        }
        Ok(RawPointFile {
            info: SourceInfo {
                path: path.to_path_buf(),
                format: Format::Xyz,
                version: Some("xsect raw points 1".into()),
                point_format: None,
                point_count: Some(count),
                bounds: None,
                scale: None,
                offset: None,
                attributes: vec!["x".into(), "y".into(), "z".into()],
                crs: None,
                file_size: size,
            },
            count,
        })
    }
}

impl PointSource for RawPointFile {
    fn info(&self) -> &SourceInfo {
        &self.info
    }

    fn read(&self, chunk_points: usize, sink: &mut ChunkSink<'_>) -> Result<ReadStats> {
        let path = &self.info.path;
        let mut f = File::open(path).map_err(|e| Error::io(path, e))?;
        let mut head = [0u8; 16];
        f.read_exact(&mut head).map_err(|e| Error::io(path, e))?;
        let chunk = chunk_points.clamp(1, 1 << 20);
        let mut bytes = vec![0u8; chunk * 24];
        let mut pts: Vec<DVec3> = Vec::with_capacity(chunk);
        let mut stats = ReadStats {
            bytes: HEADER_LEN,
            ..ReadStats::default()
        };
        let mut bounds = Bounds::empty();
        let mut left = self.count;
        while left > 0 {
            let n = (left.min(chunk as u64)) as usize;
            let at = HEADER_LEN + (self.count - left) * RECORD_LEN;
            f.read_exact(&mut bytes[..n * 24]).map_err(|e| {
                Error::bad_input(
                    path,
                    Some(Location::Byte(at)),
                    format!("cannot read points: {e}"),
                    "the file changed or was truncated while reading; regenerate it",
                )
            })?;
            pts.clear();
            for r in bytes[..n * 24].chunks_exact(24) {
                let g = |k: usize| {
                    let mut b = [0u8; 8];
                    b.copy_from_slice(&r[k..k + 8]);
                    f64::from_le_bytes(b)
                };
                let p = DVec3::new(g(0), g(8), g(16));
                if p.is_finite() {
                    bounds.include(p);
                    pts.push(p);
                } else {
                    stats.skipped_nonfinite += 1;
                }
            }
            stats.points += pts.len() as u64;
            stats.bytes += n as u64 * RECORD_LEN;
            left -= n as u64;
            if !pts.is_empty() {
                sink(&pts)?;
            }
        }
        stats.bounds = (!bounds.is_empty()).then_some(bounds);
        Ok(stats)
    }
}

/// Opens an input for `xsect run`: a raw point file, or any format
/// [`crate::source::open`] knows.
pub fn open_input(path: &Path) -> Result<Box<dyn PointSource>> {
    if path.is_file() && is_raw_point_file(path) {
        Ok(Box::new(RawPointFile::open(path)?))
    } else {
        crate::source::open(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_validation() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.pts");
        let pts: Vec<DVec3> = (0..1000)
            .map(|i| DVec3::new(i as f64, -(i as f64) * 0.5, 1e6 + i as f64 * 1e-3))
            .collect();
        let mut with_nan = pts.clone();
        with_nan.push(DVec3::new(f64::NAN, 0.0, 0.0));
        write_raw_points(&p, &with_nan).unwrap();
        assert!(is_raw_point_file(&p));
        let src = RawPointFile::open(&p).unwrap();
        let mut got = Vec::new();
        let st = src
            .read(77, &mut |c: &[DVec3]| {
                assert!(c.len() <= 77);
                got.extend_from_slice(c);
                Ok(())
            })
            .unwrap();
        assert_eq!(got, pts);
        assert_eq!(st.points, 1000);
        assert_eq!(st.skipped_nonfinite, 1);
        assert_eq!(st.bounds.unwrap().max[0], 999.0);
        // truncated file: clear error naming the byte counts
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() - 5]).unwrap();
        let e = RawPointFile::open(&p).err().unwrap().to_string();
        assert!(e.contains("a.pts") && e.contains("1001 points"), "{e}");
        std::fs::write(&p, b"XSECTPT1").unwrap();
        assert!(RawPointFile::open(&p).is_err());
    }
}
