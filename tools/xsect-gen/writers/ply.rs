//! PLY writer: `binary_little_endian`, `binary_big_endian` or `ascii`;
//! x, y, z as float32 or float64; optional extra vertex properties. The
//! vertex count is known before the first point, so the header is final.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use xsect::{Error, Result};

use super::{classification, color8, create, intensity, PointWriter};
use crate::sampling::GenPoint;

/// PLY encodings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlyEncoding {
    /// `binary_little_endian 1.0`
    BinaryLittleEndian,
    /// `binary_big_endian 1.0`
    BinaryBigEndian,
    /// `ascii 1.0`
    Ascii,
}

/// Scalar type of x, y, z.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlyScalar {
    /// 32-bit float (`float`)
    Float32,
    /// 64-bit float (`double`)
    Float64,
}

/// Extra vertex properties.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlyExtra {
    /// `float nx, ny, nz`: the surface normal (0 for outliers).
    Normals,
    /// `ushort intensity`
    Intensity,
    /// `uchar red, green, blue` (per surface patch)
    Color,
    /// `uchar class`: 1 surface, 7 outlier.
    Class,
}

/// Streams a PLY file.
pub struct PlyWriter {
    path: PathBuf,
    file: File,
    buf: Vec<u8>,
    enc: PlyEncoding,
    scalar: PlyScalar,
    extras: Vec<PlyExtra>,
    count: u64,
    declared: u64,
}

macro_rules! put {
    ($buf:expr, $enc:expr, $v:expr) => {
        match $enc {
            PlyEncoding::BinaryLittleEndian => $buf.extend_from_slice(&$v.to_le_bytes()),
            PlyEncoding::BinaryBigEndian => $buf.extend_from_slice(&$v.to_be_bytes()),
            PlyEncoding::Ascii => {
                let _ = write!($buf, "{}", $v);
            }
        }
    };
}

impl PlyWriter {
    /// Creates `path` for `points` vertices; `comment` goes into the header.
    pub fn create(
        path: &Path,
        enc: PlyEncoding,
        scalar: PlyScalar,
        extras: &[PlyExtra],
        points: u64,
        comment: &str,
    ) -> Result<PlyWriter> {
        let mut extras = extras.to_vec();
        extras.dedup();
        let mut file = create(path)?;
        let mut h = String::from("ply\n");
        h += match enc {
            PlyEncoding::BinaryLittleEndian => "format binary_little_endian 1.0\n",
            PlyEncoding::BinaryBigEndian => "format binary_big_endian 1.0\n",
            PlyEncoding::Ascii => "format ascii 1.0\n",
        };
        h += &format!("comment {}\n", comment.replace('\n', " "));
        h += &format!("element vertex {points}\n");
        let t = match scalar {
            PlyScalar::Float32 => "float",
            PlyScalar::Float64 => "double",
        };
        for c in ["x", "y", "z"] {
            h += &format!("property {t} {c}\n");
        }
        for e in &extras {
            h += match e {
                PlyExtra::Normals => "property float nx\nproperty float ny\nproperty float nz\n",
                PlyExtra::Intensity => "property ushort intensity\n",
                PlyExtra::Color => {
                    "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                }
                PlyExtra::Class => "property uchar class\n",
            };
        }
        h += "end_header\n";
        file.write_all(h.as_bytes())
            .map_err(|e| Error::io(path, e))?;
        Ok(PlyWriter {
            path: path.to_path_buf(),
            file,
            buf: Vec::with_capacity(1 << 20),
            enc,
            scalar,
            extras,
            count: 0,
            declared: points,
        })
    }
}

impl PointWriter for PlyWriter {
    fn write(&mut self, points: &[GenPoint], _first_index: u64) -> Result<()> {
        let enc = self.enc;
        let ascii = enc == PlyEncoding::Ascii;
        let sep = |buf: &mut Vec<u8>| {
            if ascii {
                buf.push(b' ');
            }
        };
        for p in points {
            let buf = &mut self.buf;
            for (i, v) in p.pos.iter().enumerate() {
                if i > 0 {
                    sep(buf);
                }
                match self.scalar {
                    PlyScalar::Float32 => put!(buf, enc, *v as f32),
                    PlyScalar::Float64 => put!(buf, enc, *v),
                }
            }
            for e in &self.extras {
                match e {
                    PlyExtra::Normals => {
                        for n in p.normal {
                            sep(buf);
                            put!(buf, enc, n);
                        }
                    }
                    PlyExtra::Intensity => {
                        sep(buf);
                        put!(buf, enc, intensity(p));
                    }
                    PlyExtra::Color => {
                        for c in color8(p) {
                            sep(buf);
                            put!(buf, enc, c);
                        }
                    }
                    PlyExtra::Class => {
                        sep(buf);
                        put!(buf, enc, classification(p));
                    }
                }
            }
            if ascii {
                buf.push(b'\n');
            }
            self.count += 1;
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
        if self.count != self.declared {
            return Err(Error::usage(
                format!(
                    "internal: wrote {} vertices, header says {}",
                    self.count, self.declared
                ),
                "please report this bug",
            ));
        }
        std::fs::metadata(&self.path)
            .map(|m| m.len())
            .map_err(|e| Error::io(&self.path, e))
    }
}
