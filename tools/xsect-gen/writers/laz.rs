//! LAZ writer through the `las` crate (laz feature): same header choices and
//! point attributes as the LAS writer; the crate computes bounds and counts
//! and rewrites the header on close.

use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use las::point::Format;
use las::{Builder, Point, Transform, Vector};
use xsect::{Error, Result};

use super::las::{quantize, version_for};
use super::{classification, color8, create, gps_time, intensity, source_id, PointWriter};
use crate::sampling::GenPoint;

/// Streams a LAZ file.
pub struct LazWriter {
    path: PathBuf,
    /// `None` once closed. The crate's writer panics when dropped unclosed
    /// after an I/O error, so on error paths it is forgotten instead (see Drop).
    writer: Option<las::Writer<BufWriter<std::fs::File>>>,
    pf: u8,
    scale: [f64; 3],
    offset: [f64; 3],
    min: [i32; 3],
    max: [i32; 3],
    count: u64,
}

fn las_err(path: &Path, e: las::Error) -> Error {
    let msg = e.to_string();
    if let las::Error::Io(io) = e {
        return Error::io(path, io);
    }
    if msg.contains("os error") || msg.contains("IoError") {
        return Error::Io {
            path: path.to_path_buf(),
            source: std::io::Error::other(msg),
            hint: "check that the disk has space and the path is writable".into(),
        };
    }
    Error::usage(
        format!("{}: LAZ writer: {msg}", path.display()),
        "check the point format (LAZ supports 0..10 here) and that the disk is writable",
    )
}

impl LazWriter {
    /// Creates `path` with point format `pf`, LAZ-compressed unless
    /// `compressed` is false (then plain LAS through the crate, kept to
    /// measure it against the hand-written LAS writer).
    pub fn create(
        path: &Path,
        pf: u8,
        scale: [f64; 3],
        offset: [f64; 3],
        compressed: bool,
    ) -> Result<LazWriter> {
        let mut format = Format::new(pf).map_err(|e| {
            Error::usage(
                format!("point format {pf}: {e}"),
                "use --point-format 0..10",
            )
        })?;
        format.is_compressed = compressed;
        let mut b = Builder::from(version_for(pf));
        b.point_format = format;
        b.system_identifier = "xsect-gen synthetic".into();
        b.generating_software = concat!("xsect-gen ", env!("CARGO_PKG_VERSION")).into();
        b.date = None; // no creation date: byte-identical output for a seed
        b.has_wkt_crs = pf >= 6;
        let t = |i: usize| Transform {
            scale: scale[i],
            offset: offset[i],
        };
        b.transforms = Vector {
            x: t(0),
            y: t(1),
            z: t(2),
        };
        let header = b.into_header().map_err(|e| las_err(path, e))?;
        let file = create(path)?;
        let writer =
            las::Writer::new(BufWriter::new(file), header).map_err(|e| las_err(path, e))?;
        Ok(LazWriter {
            path: path.to_path_buf(),
            writer: Some(writer),
            pf,
            scale,
            offset,
            min: [i32::MAX; 3],
            max: [i32::MIN; 3],
            count: 0,
        })
    }
}

impl PointWriter for LazWriter {
    fn write(&mut self, points: &[GenPoint], first_index: u64) -> Result<()> {
        let pf = self.pf;
        for (k, p) in points.iter().enumerate() {
            let c = color8(p);
            // pre-quantized, so the crate's header bounds are those of the stored points
            let q = quantize(p, self.scale, self.offset)?;
            for (i, &qi) in q.iter().enumerate() {
                self.min[i] = self.min[i].min(qi);
                self.max[i] = self.max[i].max(qi);
            }
            self.count += 1;
            let w = |i: usize| self.offset[i] + self.scale[i] * f64::from(q[i]);
            let point = Point {
                x: w(0),
                y: w(1),
                z: w(2),
                intensity: intensity(p),
                return_number: 1,
                number_of_returns: 1,
                classification: las::point::Classification::new(classification(p))
                    .unwrap_or(las::point::Classification::Unclassified),
                point_source_id: source_id(p),
                gps_time: (!matches!(pf, 0 | 2)).then(|| gps_time(first_index + k as u64)),
                color: matches!(pf, 2 | 3 | 5 | 7 | 8 | 10).then(|| las::Color {
                    red: u16::from(c[0]) * 257,
                    green: u16::from(c[1]) * 257,
                    blue: u16::from(c[2]) * 257,
                }),
                nir: matches!(pf, 8 | 10).then(|| intensity(p)),
                waveform: matches!(pf, 4 | 5 | 9 | 10).then(las::raw::point::Waveform::default),
                ..Default::default()
            };
            if let Some(w) = self.writer.as_mut() {
                w.write_point(point).map_err(|e| las_err(&self.path, e))?;
            }
        }
        Ok(())
    }

    fn finish(mut self: Box<Self>) -> Result<u64> {
        if let Some(mut w) = self.writer.take() {
            let closed = w.close();
            if closed.is_err() {
                std::mem::forget(w); // dropping an unclosed writer panics
            }
            closed.map_err(|e| las_err(&self.path, e))?;
        }
        if self.count > 0 {
            // the crate rounds header bounds outward by up to one scale step;
            // patch in the exact bounds of the stored points (header bytes 179..227)
            let mut b = Vec::with_capacity(48);
            for i in 0..3 {
                let lo = self.offset[i] + self.scale[i] * f64::from(self.min[i]);
                let hi = self.offset[i] + self.scale[i] * f64::from(self.max[i]);
                b.extend_from_slice(&hi.to_le_bytes());
                b.extend_from_slice(&lo.to_le_bytes());
            }
            let io = |e| Error::io(&self.path, e);
            let mut f = std::fs::OpenOptions::new()
                .write(true)
                .open(&self.path)
                .map_err(io)?;
            f.seek(SeekFrom::Start(179)).map_err(io)?;
            f.write_all(&b).map_err(io)?;
        }
        std::fs::metadata(&self.path)
            .map(|m| m.len())
            .map_err(|e| Error::io(&self.path, e))
    }
}

impl Drop for LazWriter {
    fn drop(&mut self) {
        // reached with Some only on an error path: the file is incomplete
        // anyway, and closing could fail again inside the crate's Drop (panic)
        if let Some(w) = self.writer.take() {
            std::mem::forget(w);
        }
    }
}
