//! LAZ writer through the `las` crate (laz feature): same header choices and
//! point attributes as the LAS writer; the crate computes bounds and counts
//! and rewrites the header on close.

use std::io::BufWriter;
use std::path::{Path, PathBuf};

use las::point::Format;
use las::{Builder, Point, Transform, Vector};
use xsect::{Error, Result};

use super::las::version_for;
use super::{classification, color8, create, gps_time, intensity, source_id, PointWriter};
use crate::sampling::GenPoint;

/// Streams a LAZ file.
pub struct LazWriter {
    path: PathBuf,
    writer: las::Writer<BufWriter<std::fs::File>>,
    pf: u8,
}

fn las_err(path: &Path, e: las::Error) -> Error {
    Error::usage(
        format!("{}: LAZ writer: {e}", path.display()),
        "check the point format (LAZ supports 0..10 here) and that the disk is writable",
    )
}

impl LazWriter {
    /// Creates `path` as LAZ with point format `pf`.
    pub fn create(path: &Path, pf: u8, scale: [f64; 3], offset: [f64; 3]) -> Result<LazWriter> {
        let mut format = Format::new(pf).map_err(|e| {
            Error::usage(
                format!("point format {pf}: {e}"),
                "use --point-format 0..10",
            )
        })?;
        format.is_compressed = true;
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
            writer,
            pf,
        })
    }
}

impl PointWriter for LazWriter {
    fn write(&mut self, points: &[GenPoint], first_index: u64) -> Result<()> {
        let pf = self.pf;
        for (k, p) in points.iter().enumerate() {
            let c = color8(p);
            let point = Point {
                x: p.pos[0],
                y: p.pos[1],
                z: p.pos[2],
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
            self.writer
                .write_point(point)
                .map_err(|e| las_err(&self.path, e))?;
        }
        Ok(())
    }

    fn finish(mut self: Box<Self>) -> Result<u64> {
        self.writer.close().map_err(|e| las_err(&self.path, e))?;
        std::fs::metadata(&self.path)
            .map(|m| m.len())
            .map_err(|e| Error::io(&self.path, e))
    }
}
