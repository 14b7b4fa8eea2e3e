//! LAS writer (hand-written for speed): LAS 1.2 for point formats 0–3, 1.3
//! for 4–5, 1.4 for 6–10; no VLRs; header bounds and counts patched at the
//! end. The creation date is fixed (2026, day 1) so output is byte-identical
//! for a seed.

use std::fs::File;
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use xsect::{Error, Result};

use super::{classification, color8, create, gps_time, intensity, source_id, PointWriter};
use crate::sampling::GenPoint;

/// Record length of each point format 0–10 (no extra bytes).
pub const RECORD_LEN: [u16; 11] = [20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67];

/// The LAS (major, minor) version used for a point format.
pub fn version_for(pf: u8) -> (u8, u8) {
    match pf {
        0..=3 => (1, 2),
        4 | 5 => (1, 3),
        _ => (1, 4),
    }
}

fn header_size(minor: u8) -> u16 {
    match minor {
        2 => 227,
        3 => 235,
        _ => 375,
    }
}

/// Streams a LAS file.
pub struct LasWriter {
    path: PathBuf,
    file: File,
    buf: Vec<u8>,
    pf: u8,
    rec_len: usize,
    scale: [f64; 3],
    offset: [f64; 3],
    count: u64,
    min: [i32; 3],
    max: [i32; 3],
    declared: u64,
}

const BUF_POINTS: usize = 1 << 15;

impl LasWriter {
    /// Creates `path`; `points` is the number that will be written (checked
    /// against the format's limits up front).
    pub fn create(
        path: &Path,
        pf: u8,
        scale: [f64; 3],
        offset: [f64; 3],
        points: u64,
    ) -> Result<LasWriter> {
        if pf > 10 {
            return Err(Error::usage(
                format!("point format {pf} does not exist"),
                "use --point-format 0..10",
            ));
        }
        if pf <= 5 && points > u64::from(u32::MAX) {
            return Err(Error::usage(
                format!("{points} points do not fit a legacy LAS point format ({pf})"),
                "use --point-format 6..10 (LAS 1.4, 64-bit counts) for more than 4294967295 points",
            ));
        }
        if scale.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(Error::usage(
                format!("bad LAS scale {scale:?}"),
                "use a positive scale such as --scale 0.0001",
            ));
        }
        let file = create(path)?;
        let rec_len = RECORD_LEN[pf as usize] as usize;
        let mut w = LasWriter {
            path: path.to_path_buf(),
            file,
            buf: Vec::with_capacity(BUF_POINTS * rec_len),
            pf,
            rec_len,
            scale,
            offset,
            count: 0,
            min: [i32::MAX; 3],
            max: [i32::MIN; 3],
            declared: points,
        };
        let header = w.header();
        w.file.write_all(&header).map_err(|e| Error::io(path, e))?;
        Ok(w)
    }

    fn header(&self) -> Vec<u8> {
        let (major, minor) = version_for(self.pf);
        let hs = header_size(minor);
        let mut h = Vec::with_capacity(hs as usize);
        h.extend_from_slice(b"LASF");
        h.extend_from_slice(&0u16.to_le_bytes()); // file source id
        let global: u16 = if self.pf >= 6 { 1 << 4 } else { 0 }; // WKT bit, required for 6..10
        h.extend_from_slice(&global.to_le_bytes());
        h.extend_from_slice(&[0u8; 16]); // GUID
        h.push(major);
        h.push(minor);
        let mut name = |s: &str| {
            let mut f = [0u8; 32];
            f[..s.len()].copy_from_slice(s.as_bytes());
            h.extend_from_slice(&f);
        };
        name("xsect-gen synthetic");
        name(concat!("xsect-gen ", env!("CARGO_PKG_VERSION")));
        h.extend_from_slice(&1u16.to_le_bytes()); // creation day of year
        h.extend_from_slice(&2026u16.to_le_bytes()); // creation year
        h.extend_from_slice(&hs.to_le_bytes());
        h.extend_from_slice(&u32::from(hs).to_le_bytes()); // offset to point data
        h.extend_from_slice(&0u32.to_le_bytes()); // number of VLRs
        h.push(self.pf);
        h.extend_from_slice(&(self.rec_len as u16).to_le_bytes());
        let legacy = if self.pf <= 5 { self.count as u32 } else { 0 };
        h.extend_from_slice(&legacy.to_le_bytes());
        h.extend_from_slice(&legacy.to_le_bytes()); // all points are return 1 of 1
        h.extend_from_slice(&[0u8; 16]);
        for s in self.scale {
            h.extend_from_slice(&s.to_le_bytes());
        }
        for o in self.offset {
            h.extend_from_slice(&o.to_le_bytes());
        }
        for i in 0..3 {
            let (lo, hi) = if self.count == 0 {
                (0.0, 0.0)
            } else {
                (
                    self.offset[i] + self.scale[i] * f64::from(self.min[i]),
                    self.offset[i] + self.scale[i] * f64::from(self.max[i]),
                )
            };
            h.extend_from_slice(&hi.to_le_bytes());
            h.extend_from_slice(&lo.to_le_bytes());
        }
        if minor >= 3 {
            h.extend_from_slice(&0u64.to_le_bytes()); // start of waveform data
        }
        if minor >= 4 {
            h.extend_from_slice(&0u64.to_le_bytes()); // start of first EVLR
            h.extend_from_slice(&0u32.to_le_bytes()); // number of EVLRs
            h.extend_from_slice(&self.count.to_le_bytes());
            h.extend_from_slice(&self.count.to_le_bytes());
            h.extend_from_slice(&[0u8; 14 * 8]);
        }
        debug_assert_eq!(h.len(), hs as usize);
        h
    }

    fn flush_buf(&mut self) -> Result<()> {
        self.file
            .write_all(&self.buf)
            .map_err(|e| Error::io(&self.path, e))?;
        self.buf.clear();
        Ok(())
    }

    fn quantize(&self, p: &GenPoint) -> Result<[i32; 3]> {
        quantize(p, self.scale, self.offset)
    }
}

/// LAS integer coordinates of `p` (round half away from zero), or a clear
/// error when they do not fit an i32.
pub fn quantize(p: &GenPoint, scale: [f64; 3], offset: [f64; 3]) -> Result<[i32; 3]> {
    let mut q = [0i32; 3];
    for (i, qi) in q.iter_mut().enumerate() {
        let v = (p.pos[i] - offset[i]) / scale[i];
        // casts saturate (no libm call); inputs are finite
        let r = if v >= 0.0 {
            (v + 0.5) as i64
        } else {
            (v - 0.5) as i64
        };
        if r < i64::from(i32::MIN) || r > i64::from(i32::MAX) {
            return Err(Error::usage(
                format!(
                    "coordinate {} does not fit LAS integers with scale {} and offset {}",
                    p.pos[i], scale[i], offset[i]
                ),
                "use a larger --scale (e.g. 0.001) or a smaller --translate",
            ));
        }
        *qi = r as i32;
    }
    Ok(q)
}

impl PointWriter for LasWriter {
    fn write(&mut self, points: &[GenPoint], first_index: u64) -> Result<()> {
        let pf = self.pf;
        let mut rec = [0u8; 67];
        for (k, p) in points.iter().enumerate() {
            let q = self.quantize(p)?;
            for i in 0..3 {
                self.min[i] = self.min[i].min(q[i]);
                self.max[i] = self.max[i].max(q[i]);
                rec[4 * i..4 * i + 4].copy_from_slice(&q[i].to_le_bytes());
            }
            let inten = intensity(p);
            rec[12..14].copy_from_slice(&inten.to_le_bytes());
            let t = gps_time(first_index + k as u64).to_le_bytes();
            let c8 = color8(p);
            let rgb = [
                u16::from(c8[0]) * 257,
                u16::from(c8[1]) * 257,
                u16::from(c8[2]) * 257,
            ];
            let put_rgb = |rec: &mut [u8; 67], at: usize| {
                for (j, c) in rgb.iter().enumerate() {
                    rec[at + 2 * j..at + 2 * j + 2].copy_from_slice(&c.to_le_bytes());
                }
            };
            if pf <= 5 {
                rec[14] = 1 | (1 << 3); // return 1 of 1
                rec[15] = classification(p);
                rec[16] = 0; // scan angle rank
                rec[17] = 0; // user data
                rec[18..20].copy_from_slice(&source_id(p).to_le_bytes());
                match pf {
                    1 | 3 | 4 | 5 => rec[20..28].copy_from_slice(&t),
                    _ => {}
                }
                match pf {
                    2 => put_rgb(&mut rec, 20),
                    3 | 5 => put_rgb(&mut rec, 28),
                    _ => {}
                }
                // formats 4 and 5: wave packet fields stay zero (no waveform)
            } else {
                rec[14] = 1 | (1 << 4); // return 1 of 1
                rec[15] = 0; // class flags, channel, scan direction, edge
                rec[16] = classification(p);
                rec[17] = 0; // user data
                rec[18..20].copy_from_slice(&0i16.to_le_bytes()); // scan angle
                rec[20..22].copy_from_slice(&source_id(p).to_le_bytes());
                rec[22..30].copy_from_slice(&t);
                if matches!(pf, 7 | 8 | 10) {
                    put_rgb(&mut rec, 30);
                }
                if matches!(pf, 8 | 10) {
                    rec[36..38].copy_from_slice(&inten.to_le_bytes()); // NIR
                }
            }
            // constant-length copies (one arm per record length) inline to a
            // few moves instead of a memmove call per point
            match self.rec_len {
                20 => self.buf.extend_from_slice(&rec[..20]),
                26 => self.buf.extend_from_slice(&rec[..26]),
                28 => self.buf.extend_from_slice(&rec[..28]),
                30 => self.buf.extend_from_slice(&rec[..30]),
                34 => self.buf.extend_from_slice(&rec[..34]),
                36 => self.buf.extend_from_slice(&rec[..36]),
                38 => self.buf.extend_from_slice(&rec[..38]),
                n => self.buf.extend_from_slice(&rec[..n]),
            }
            self.count += 1;
            if self.buf.len() >= BUF_POINTS * self.rec_len {
                self.flush_buf()?;
            }
        }
        Ok(())
    }

    fn finish(mut self: Box<Self>) -> Result<u64> {
        self.flush_buf()?;
        if self.count != self.declared {
            return Err(Error::usage(
                format!(
                    "internal: wrote {} points, expected {}",
                    self.count, self.declared
                ),
                "please report this bug",
            ));
        }
        let header = self.header();
        let path = self.path.clone();
        let io = |e| Error::io(&path, e);
        let end = self.file.stream_position().map_err(io)?;
        self.file.seek(SeekFrom::Start(0)).map_err(io)?;
        self.file.write_all(&header).map_err(io)?;
        Ok(end)
    }
}
