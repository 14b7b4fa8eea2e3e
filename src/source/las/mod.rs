//! LAS and LAZ point sources.
//!
//! * [`raw`]: the on-disk header, VLR and EVLR layouts, parsed from bytes.
//! * [`mmap`]: uncompressed LAS, hand-parsed from the memory mapping.
//! * [`laz`]: LASzip-compressed LAS (COPC included) through the `las` crate.
//! * [`crs`]: the CRS from the WKT / GeoTIFF VLRs.
//!
//! [`LasLayout`] is the validated, friendly view of a header both readers share.

use std::path::Path;

use super::{Bounds, CrsInfo, Format, PointSource, SourceInfo};
use crate::error::Location;
use crate::source::FileBytes;
use crate::{Error, Result};

pub mod crs;
pub mod laz;
pub mod mmap;
pub mod raw;

use raw::{RawHeader, RawVlr};

/// A validated LAS header plus what the VLRs say.
#[derive(Debug, Clone)]
pub struct LasLayout {
    /// The header as stored.
    pub raw: RawHeader,
    /// Point format 0–10.
    pub point_format: u8,
    /// Declared point count (64-bit count for LAS 1.4).
    pub point_count: u64,
    /// Bytes per record.
    pub record_length: u64,
    /// Byte offset of the point data.
    pub point_offset: u64,
    /// True when the points are LASzip-compressed.
    pub compressed: bool,
    /// The VLRs and EVLRs xsect reads ([`is_used_vlr`]: the laszip, CRS
    /// and Extra Bytes records; the first of each kind, in file order). A
    /// file may hold millions of others; they are walked, not kept.
    pub vlrs: Vec<RawVlr>,
    /// How many VLRs (not EVLRs) the file really holds before its points.
    pub vlr_count: u32,
    /// The CRS, if any.
    pub crs: Option<CrsInfo>,
    /// Non-fatal oddities.
    pub warnings: Vec<String>,
    /// Names of the per-point fields of the point format plus the extra bytes.
    pub attributes: Vec<String>,
}

/// How the warning of a header whose bounds cannot be used begins
/// ([`bounds_problem`]); `xsect run` repeats it when it plans the slices
/// from a scan of the points instead.
pub const UNUSABLE_BOUNDS: &str = "the header's bounds are unusable";

/// What is wrong with the header's bounds, if anything: a NaN or infinite
/// value, a minimum above its maximum (inverted), or a value the header's
/// scale and offset cannot produce (a stored coordinate is `offset + scale
/// × i32`, so no point can lie there). Such bounds are ignored: the extent
/// is scanned from the points.
pub fn bounds_problem(raw: &RawHeader) -> Option<String> {
    let num = crate::numfmt::num;
    let axes = ["x", "y", "z"];
    for (i, ax) in axes.iter().enumerate() {
        let (lo, hi) = (raw.min[i], raw.max[i]);
        if !lo.is_finite() || !hi.is_finite() {
            return Some(format!(
                "{ax} minimum {} and maximum {} are not both finite numbers",
                num(lo),
                num(hi)
            ));
        }
        if lo > hi {
            return Some(format!(
                "{ax} minimum {} is larger than the maximum {} (inverted bounds)",
                num(lo),
                num(hi)
            ));
        }
        // a scale factor of rounding on top of the i32 range
        let s = raw.scale[i].abs();
        let reach = s * 2_147_483_649.0;
        let (can_lo, can_hi) = (raw.offset[i] - reach, raw.offset[i] + reach);
        if lo < can_lo || hi > can_hi {
            return Some(format!(
                "{ax} from {} to {} lies beyond the coordinates the header's {ax} scale {} and offset {} can store ({} to {})",
                num(lo),
                num(hi),
                num(raw.scale[i]),
                num(raw.offset[i]),
                crate::numfmt::approx(can_lo, 6),
                crate::numfmt::approx(can_hi, 6)
            ));
        }
    }
    None
}

/// True for the records xsect reads: the laszip VLR, the CRS records
/// (`LASF_Projection` 2112, 34735, 34737) and the Extra Bytes VLR.
pub fn is_used_vlr(v: &RawVlr) -> bool {
    is_laszip_vlr(v)
        || (v.user_id == "LASF_Projection" && matches!(v.record_id, 2112 | 34735 | 34737))
        || (v.user_id == "LASF_Spec" && v.record_id == 4)
}

/// True for the laszip VLR.
pub fn is_laszip_vlr(v: &RawVlr) -> bool {
    v.user_id == "laszip encoded" && v.record_id == 22204
}

impl LasLayout {
    /// Parses and checks the header and VLRs of `bytes`.
    pub fn parse(path: &Path, bytes: &[u8]) -> Result<LasLayout> {
        let raw = RawHeader::parse(path, bytes)?;
        let len = bytes.len() as u64;
        let bad = |at: u64, what: String, hint: &str| {
            Error::bad_input(path, Some(Location::Byte(at)), what, hint)
        };
        if u64::from(raw.header_size) > len {
            return Err(bad(
                94,
                format!(
                    "header size {} is larger than the file ({len} bytes)",
                    raw.header_size
                ),
                "the file is truncated or its header is corrupt",
            ));
        }
        if raw.offset_to_point_data < u32::from(raw.header_size) {
            return Err(bad(
                96,
                format!(
                    "offset to point data ({}) lies inside the {}-byte header",
                    raw.offset_to_point_data, raw.header_size
                ),
                "the header is corrupt; re-export the file",
            ));
        }
        let point_format = raw.point_format();
        let Some(min_len) = raw::min_record_length(point_format) else {
            return Err(bad(
                104,
                format!("unsupported point data format {point_format}"),
                "LAS defines point formats 0 to 10; the header is corrupt or from a newer LAS version",
            ));
        };
        if raw.record_length < min_len {
            return Err(bad(
                105,
                format!(
                    "point record length {} is shorter than the {min_len} bytes point format {point_format} needs",
                    raw.record_length
                ),
                "the header is corrupt; re-export the file",
            ));
        }
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            let s = raw.scale[i];
            if !s.is_finite() || s == 0.0 {
                return Err(bad(
                    131 + 8 * i as u64,
                    format!("{axis} scale factor is {s}; it must be a finite non-zero number"),
                    "the header is corrupt; re-export the file",
                ));
            }
            if !(s.abs() * 2_147_483_648.0 + raw.offset[i].abs()).is_finite() {
                return Err(bad(
                    131 + 8 * i as u64,
                    format!(
                        "{axis} scale {s} and offset {} overflow f64 for large coordinates",
                        raw.offset[i]
                    ),
                    "the header is corrupt; re-export the file",
                ));
            }
            if !raw.offset[i].is_finite() {
                return Err(bad(
                    155 + 8 * i as u64,
                    format!("{axis} offset is {}; it must be finite", raw.offset[i]),
                    "the header is corrupt; re-export the file",
                ));
            }
        }
        let mut warnings = Vec::new();
        if let Some(p) = bounds_problem(&raw) {
            warnings.push(format!(
                "{UNUSABLE_BOUNDS}: {p}; the extent is scanned from the points instead"
            ));
        }
        if raw.version_minor >= 4 && raw.header_size < raw::HEADER_SIZE_14 {
            warnings.push(format!(
                "LAS 1.4 header is only {} bytes (375 expected); 64-bit counts and EVLRs are not read",
                raw.header_size
            ));
        }
        if point_format >= 6 && raw.version_minor < 4 {
            warnings.push(format!(
                "point format {point_format} needs LAS 1.4 but the header says 1.{}",
                raw.version_minor
            ));
        }
        if let (Some(n64), n32) = (raw.point_count_64, raw.legacy_point_count) {
            if n32 != 0 && n64 != 0 && u64::from(n32) != n64 {
                warnings.push(format!(
                    "legacy point count {n32} differs from the 64-bit count {n64}; using {n64}"
                ));
            }
        }
        // only the first record of each kind that is read is kept
        let mut vlrs: Vec<RawVlr> = Vec::new();
        let mut keep = |v: RawVlr| {
            if is_used_vlr(&v)
                && !vlrs
                    .iter()
                    .any(|k| k.user_id == v.user_id && k.record_id == v.record_id)
            {
                vlrs.push(v);
            }
        };
        let vlr_count = raw::walk_vlrs(&raw, bytes, &mut warnings, &mut keep);
        raw::walk_evlrs(&raw, bytes, &mut warnings, &mut keep);
        let compressed =
            raw.compression_bits() || vlrs.iter().any(|v| is_laszip_vlr(v) && !v.extended);
        let crs = crs::find_crs(&vlrs, bytes);
        let point_offset = u64::from(raw.offset_to_point_data);
        let point_count = raw.point_count();
        let record_length = u64::from(raw.record_length);
        if !compressed {
            let need = point_count
                .checked_mul(record_length)
                .and_then(|n| n.checked_add(point_offset));
            let have = len.saturating_sub(point_offset) / record_length;
            if need.is_none_or(|n| n > len) {
                return Err(bad(
                    len.min(point_offset.max(u64::from(raw.header_size))),
                    format!(
                        "truncated point data: the header declares {point_count} points of {record_length} bytes from byte {point_offset}, but the file ({len} bytes) holds only {have} complete records"
                    ),
                    "the file is incomplete or its point count is wrong: copy or export it again",
                ));
            }
            if let (Some(start), Some(n)) = (raw.start_of_first_evlr, raw.number_of_evlrs) {
                let end = point_offset + point_count * record_length;
                if n > 0 && start < end && start >= point_offset {
                    warnings.push(format!(
                        "the first EVLR (byte {start}) starts inside the point data (ends at byte {end})"
                    ));
                }
            }
        } else if point_offset > len {
            return Err(bad(
                96,
                format!("offset to point data ({point_offset}) is past the end of the file ({len} bytes)"),
                "the file is incomplete: copy or export it again",
            ));
        }
        let mut layout = LasLayout {
            raw,
            point_format,
            point_count,
            record_length,
            point_offset,
            compressed,
            vlrs,
            vlr_count,
            crs,
            warnings,
            attributes: Vec::new(),
        };
        layout.attributes = layout.compute_attributes(bytes);
        Ok(layout)
    }

    /// The [`SourceInfo`] for this header.
    pub fn source_info(&self, path: &Path, file_size: u64) -> SourceInfo {
        let r = &self.raw;
        // bounds that no point can match are no bounds (a scan finds them)
        let bounds = bounds_problem(r).is_none().then_some(Bounds {
            min: r.min,
            max: r.max,
        });
        SourceInfo {
            path: path.to_path_buf(),
            format: if self.compressed {
                Format::Laz
            } else {
                Format::Las
            },
            version: Some(format!("{}.{}", r.version_major, r.version_minor)),
            point_format: Some(self.point_format),
            point_count: Some(self.point_count),
            bounds,
            scale: Some(r.scale),
            offset: Some(r.offset),
            attributes: self.attributes.clone(),
            crs: self.crs.as_ref().map(crs::summary),
            file_size,
        }
    }

    fn compute_attributes(&self, bytes: &[u8]) -> Vec<String> {
        let pf = self.point_format;
        let mut a: Vec<&str> = vec![
            "x",
            "y",
            "z",
            "intensity",
            "return_number",
            "number_of_returns",
        ];
        if pf >= 6 {
            a.extend(["classification_flags", "scanner_channel"]);
        }
        a.extend([
            "scan_direction_flag",
            "edge_of_flight_line",
            "classification",
        ]);
        a.push(if pf >= 6 {
            "scan_angle"
        } else {
            "scan_angle_rank"
        });
        a.extend(["user_data", "point_source_id"]);
        if matches!(pf, 1 | 3..=10) {
            a.push("gps_time");
        }
        if matches!(pf, 2 | 3 | 5 | 7 | 8 | 10) {
            a.extend(["red", "green", "blue"]);
        }
        if matches!(pf, 8 | 10) {
            a.push("nir");
        }
        if matches!(pf, 4 | 5 | 9 | 10) {
            a.extend([
                "wave_packet_descriptor_index",
                "byte_offset_to_waveform_data",
                "waveform_packet_size",
                "return_point_waveform_location",
                "x_t",
                "y_t",
                "z_t",
            ]);
        }
        let mut out: Vec<String> = a.into_iter().map(String::from).collect();
        let base = u64::from(raw::min_record_length(pf).unwrap_or(0));
        let extra = self.record_length.saturating_sub(base);
        if extra > 0 {
            let mut described = 0u64;
            if let Some(v) = self
                .vlrs
                .iter()
                .find(|v| v.user_id == "LASF_Spec" && v.record_id == 4)
            {
                // Extra Bytes VLR: 192-byte descriptors; name at offset 4 (32 bytes).
                for d in v.data(bytes).chunks_exact(192) {
                    let end = d[4..36].iter().position(|&c| c == 0).unwrap_or(32);
                    let name = String::from_utf8_lossy(&d[4..4 + end]).trim().to_string();
                    let size = extra_bytes_size(d[2], d[3]);
                    described += size;
                    out.push(if name.is_empty() {
                        "extra".into()
                    } else {
                        name
                    });
                }
            }
            if described < extra {
                out.push(format!("undescribed_extra_bytes({})", extra - described));
            }
        }
        out
    }
}

/// Bytes one Extra Bytes descriptor occupies in each record.
fn extra_bytes_size(data_type: u8, options: u8) -> u64 {
    match data_type {
        0 => u64::from(options),
        1 | 2 => 1,
        3 | 4 => 2,
        5 | 6 | 9 => 4,
        7 | 8 | 10 => 8,
        11..=30 => {
            let base = [1, 1, 2, 2, 4, 4, 8, 8, 4, 8][usize::from((data_type - 11) % 10)];
            base * (u64::from((data_type - 11) / 10) + 2)
        }
        _ => 0,
    }
}

/// Opens a LAS or LAZ file already detected by its magic.
pub fn open(path: &Path, bytes: FileBytes) -> Result<Box<dyn PointSource>> {
    let layout = LasLayout::parse(path, &bytes)?;
    if layout.compressed {
        Ok(Box::new(laz::LazSource::new(path, bytes, layout)?))
    } else {
        Ok(Box::new(mmap::LasSource::new(path, bytes, layout)))
    }
}
